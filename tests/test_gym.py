"""The Gymnasium environment (nfgrip_cli.gym): the API checker, registration, seeding, and exact equivalence
with ``rollout`` and ``nfgrip simulate --trace`` under a fixed rule-base policy."""

from __future__ import annotations

import csv
import math
import subprocess
import sys
import warnings
from pathlib import Path
from typing import Any

import numpy as np
import pytest

gym = pytest.importorskip("gymnasium", reason="gymnasium is not installed (pip install 'nfgrip[gym]')")

from gymnasium.utils.env_checker import check_env  # noqa: E402
from typer.testing import CliRunner  # noqa: E402

from nfgrip_cli.build import mdp_from_spec, network_from_spec, setup_from_scenario  # noqa: E402
from nfgrip_cli.cli import app  # noqa: E402
from nfgrip_cli.errors import InputError  # noqa: E402
from nfgrip_cli.experiments.grid import noise_generator  # noqa: E402
from nfgrip_cli.gym import ENV_IDS, GripperEnv  # noqa: E402
from nfgrip_cli.learn.mdp import MdpReward  # noqa: E402
from nfgrip_cli.plant.gripper import GRIP_STATE_NAMES  # noqa: E402
from nfgrip_cli.resources import resolve  # noqa: E402
from nfgrip_cli.sim.controllers import NetworkController  # noqa: E402
from nfgrip_cli.sim.rollout import Sim, rollout  # noqa: E402
from nfgrip_cli.sim.trace import Trace  # noqa: E402
from nfgrip_cli.specs import load_spec  # noqa: E402

POLICY = NetworkController(network_from_spec(load_spec(resolve("table-5.1-supervised", "rulebases")).spec), "5.1 (i)")
MDP = mdp_from_spec(load_spec(resolve("mdp-gripper", "mdp"), expect="mdp").spec)
SENSORS = ("slip", "force", "acceleration")  # the observation's order
SYMMETRIC_BOX = "symmetric and normalized space"  # check_env's advice for actions; ours are volts, -5..5 V


def scenario_setup(name: str) -> Any:
    return setup_from_scenario(load_spec(resolve(name, "scenarios"), expect="scenario").spec)


def noisy_scenario(tmp_path: Path) -> Path:
    """``standard`` with a noisy force sensor from 2 s (20 mN sd), written as a scenario file."""
    text = resolve("standard", "scenarios").read_text()
    path = tmp_path / "noisy.yaml"
    path.write_text(
        text.replace("name: standard", "name: noisy")
        + "faults:\n  - {sensor: force, kind: noise, value: 20.0, start_s: 2.0}\n"
    )
    return path


def run_policy(env: Any, policy: Any, seed: int | None, *, through_termination: bool = True) -> dict[str, Any]:
    """One episode with ``policy`` reading ``info["signals"]``; per sample (reset, then each step) the
    observation and info, per step the action, reward and flags; stops at truncation (or termination)."""
    obs, info = env.reset(seed=seed)
    out: dict[str, list[Any]] = {"obs": [obs], "info": [info], "action": [], "reward": [], "term": [], "trunc": []}
    while True:
        action = policy(info["signals"])
        obs, reward, term, trunc, info = env.step(action)
        for k, v in zip(out, (obs, info, action, reward, term, trunc), strict=True):
            out[k].append(v)
        if trunc or (term and not through_termination):
            return out


def assert_same_as_trace(ep: dict[str, Any], tr: Trace) -> None:
    """Every recorded signal of the (batch-of-one) trace equals the environment's, bit for bit."""
    T = tr.t_s.shape[0]
    infos = ep["info"]
    assert len(infos) == T + 1  # the samples at t_0 .. t_T; the trace records t_0 .. t_{T-1} and the outcome
    assert [i["t_s"] for i in infos[:T]] == tr.t_s.tolist()
    assert [i["voltage_v"] for i in infos[1:]] == tr.voltage_v[0].tolist()
    assert np.array_equal(np.concatenate(ep["action"]), tr.voltage_v[0])  # the policy's voltages, unclipped
    rd = np.array([i["readings"] for i in infos[:T]])
    assert np.array_equal(rd[:, 0], tr.slip_measured_mm_s[0])
    assert np.array_equal(rd[:, 1], tr.force_measured_mn[0])
    assert np.array_equal(rd[:, 2], tr.accel_measured_m_s2[0])
    assert np.array_equal(np.array(ep["obs"][:T]), rd.astype(np.float32))
    assert [i["force_n"] * 1000.0 for i in infos[:T]] == tr.force_true_mn[0].tolist()
    assert [i["slip_position_mm"] for i in infos[:T]] == tr.slip_position_mm[0].tolist()
    assert [i["slip_path_mm"] for i in infos[:T]] == tr.slip_path_mm[0].tolist()
    assert [i["finger_travel_mm"] for i in infos[:T]] == tr.finger_travel_mm[0].tolist()
    assert [i["grip_state"] for i in infos[:T]] == [GRIP_STATE_NAMES[int(g)] for g in tr.grip_state[0]]
    last = infos[-1]
    assert last["slip_path_mm"] == float(tr.slip_total_mm[0])
    assert last["dropped"] == bool(tr.dropped[0]) and last["crushed"] == bool(tr.crushed[0])
    assert last["dropped_at_s"] == (float(tr.dropped_at_s[0]) if tr.dropped[0] else None)
    assert last["crushed_at_s"] == (float(tr.crushed_at_s[0]) if tr.crushed[0] else None)


def simulate_trace(tmp_path: Path, scenario: str, seed: int) -> list[dict[str, str]]:
    """``nfgrip simulate -s SCENARIO --seed SEED --trace FILE``: the CSV's rows."""
    dest = tmp_path / f"{Path(scenario).stem}-{seed}.csv"
    result = CliRunner().invoke(app, ["simulate", "-s", scenario, "--seed", str(seed), "--trace", str(dest)])
    assert result.exit_code == 0, result.output
    with dest.open(newline="") as f:
        return list(csv.DictReader(f))


# ----------------------------------------------------------------------------- the API checker


@pytest.mark.parametrize("env_id", ["nfgrip/Gripper-v0", "nfgrip/Gripper-SensorFailure-v0"])
def test_check_env_passes(env_id: str) -> None:
    env = gym.make(env_id)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        check_env(env.unwrapped)  # with the spec: also makes the env again with each render mode
    others = [str(w.message) for w in caught if SYMMETRIC_BOX not in str(w.message)]
    assert others == []
    env.close()


def test_check_env_passes_with_a_noise_fault_and_ansi_rendering(tmp_path: Path) -> None:
    env = GripperEnv(scenario=noisy_scenario(tmp_path), render_mode="ansi")
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        check_env(env)
    others = [str(w.message) for w in caught if SYMMETRIC_BOX not in str(w.message)]
    # without a spec the checker cannot re-make the env for the other render modes; it says so
    assert all("render modes" in m for m in others), others
    env.reset(seed=0)
    env.step(np.array([1.0], dtype=np.float32))
    line = env.render()
    assert isinstance(line, str) and line.startswith("t  0.017 s") and "mN" in line


# ----------------------------------------------------------------------------- registration and spaces


def test_registered_ids_make_the_scenarios() -> None:
    assert set(ENV_IDS) <= set(gym.registry)
    for env_id, scenario in ENV_IDS.items():
        env = gym.make(env_id)
        assert env.unwrapped.scenario_name == scenario
        assert env.unwrapped.sim.n_steps == scenario_setup(scenario).n_control_steps
    env = gym.make("nfgrip/Gripper-v0", scenario="hold")
    assert env.unwrapped.scenario_name == "hold"
    # the module:id form imports the module first
    assert gym.make("nfgrip_cli.gym:nfgrip/Gripper-SensorFailure-v0").unwrapped.scenario_name == "sensor-failure"


def test_a_setup_and_an_mdp_object_stand_for_their_files() -> None:
    named = run_policy(GripperEnv(scenario="sensor-failure", mdp="mdp-gripper"), POLICY, 1)
    given = run_policy(GripperEnv(scenario=scenario_setup("sensor-failure"), mdp=MDP), POLICY, 1)
    assert np.array_equal(np.array(named["obs"]), np.array(given["obs"])) and named["reward"] == given["reward"]


def test_spaces_are_the_sensor_ranges_and_the_motor_limit() -> None:
    env = GripperEnv()
    obs_space, act_space = env.observation_space, env.action_space
    assert obs_space.dtype == np.float32 and obs_space.shape == (3,)
    assert obs_space.low.tolist() == [0.0, 0.0, -20.0] and obs_space.high.tolist() == [80.0, 2500.0, 20.0]
    assert act_space.dtype == np.float32 and act_space.shape == (1,)
    assert act_space.low.tolist() == [-5.0] and act_space.high.tolist() == [5.0]


def test_bad_arguments_and_actions_are_refused() -> None:
    with pytest.raises(InputError, match="no shipped scenario"):
        GripperEnv(scenario="no-such-scenario")
    with pytest.raises(ValueError, match="render_mode"):
        GripperEnv(render_mode="human")
    env = GripperEnv()
    with pytest.raises(RuntimeError, match="reset"):
        env.step(np.array([0.0]))
    env.reset(seed=0)
    with pytest.raises(ValueError, match="options"):
        env.reset(options={"scenario": "hold"})
    with pytest.raises(ValueError, match="shape"):
        env.step(np.array([1.0, 2.0]))
    with pytest.raises(ValueError, match="non-finite"):
        env.step(np.array([np.nan]))
    _, _, _, _, info = env.step(np.array([9.0]))
    assert info["voltage_v"] == 5.0  # clipped to the motor limit, as in nfgrip simulate
    _, _, _, _, info = env.step(-7.5)  # a plain number is one voltage too
    assert info["voltage_v"] == -5.0


# ----------------------------------------------------------------------------- seeding


def test_same_seed_same_trajectory_other_seed_other_noise(tmp_path: Path) -> None:
    env = GripperEnv(scenario=noisy_scenario(tmp_path))
    a, b, c = (run_policy(env, POLICY, s) for s in (7, 7, 8))
    assert np.array_equal(np.array(a["obs"]), np.array(b["obs"]))
    assert a["reward"] == b["reward"] and a["action"] and np.array_equal(np.array(a["action"]), np.array(b["action"]))
    assert [i["force_n"] for i in a["info"]] == [i["force_n"] for i in b["info"]]
    force_a, force_c = (np.array([o[1] for o in ep["obs"]]) for ep in (a, c))
    t = np.array([i["t_s"] for i in a["info"]])
    assert np.array_equal(force_a[t < 2.0], force_c[t < 2.0])  # the noise starts at 2 s
    assert not np.array_equal(force_a[t >= 2.0], force_c[t >= 2.0])


def test_unseeded_reset_runs_the_next_seed(tmp_path: Path) -> None:
    env = GripperEnv(scenario=noisy_scenario(tmp_path))
    first = run_policy(env, POLICY, 3)
    second = run_policy(env, POLICY, None)  # continues: the run of seed 4
    assert first["info"][0]["run_seed"] == 3 and second["info"][0]["run_seed"] == 4
    fresh = run_policy(GripperEnv(scenario=noisy_scenario(tmp_path)), POLICY, 4)
    assert np.array_equal(np.array(second["obs"]), np.array(fresh["obs"]))
    assert second["reward"] == fresh["reward"]
    # and it is the run `rollout` makes with seed 4's noise stream
    setup = env.setup
    assert_same_as_trace(second, rollout(setup, POLICY, rng=noise_generator(4, setup)))


def test_a_policy_of_the_accelerometer_is_exact_through_info_not_through_the_float32_observation() -> None:
    """Table 5.3 reads acceleration (0.01 m/s^2 steps, not exact in float32): info["signals"] is the way."""
    policy = NetworkController(network_from_spec(load_spec(resolve("table-5.3", "rulebases")).spec), "5.3")
    assert "acceleration" in policy.model.input_names
    env = GripperEnv(scenario="standard")
    tr = rollout(env.setup, policy, rng=noise_generator(0, env.setup))
    assert_same_as_trace(run_policy(env, policy, 0), tr)

    def from_observation(obs: Any, info: dict[str, Any]) -> Any:
        return policy({**info["signals"], **{n: np.array([float(x)]) for n, x in zip(SENSORS, obs, strict=True)}})

    obs, info = env.reset(seed=0)
    volts = []
    for _ in range(env.sim.n_steps):
        obs, _, _, _, info = env.step(from_observation(obs, info))
        volts.append(info["voltage_v"])
    assert not np.array_equal(np.array(volts), tr.voltage_v[0])
    assert np.abs(np.array(volts) - tr.voltage_v[0]).max() < 1e-6  # rounding, not a different controller


def test_first_unseeded_reset_draws_its_seed_from_np_random() -> None:
    env = GripperEnv(scenario="hold")
    env.reset()
    assert isinstance(env.run_seed, int) and 0 <= env.run_seed < 2**31


# ----------------------------------------------------------------------------- exactness


@pytest.mark.parametrize("scenario", ["standard", "sensor-failure"])
def test_rule_base_policy_gives_the_rollout_trajectory_exactly(scenario: str) -> None:
    setup = scenario_setup(scenario)
    ep = run_policy(GripperEnv(scenario=scenario), POLICY, 0)
    tr = rollout(setup, POLICY, rng=noise_generator(0, setup))
    assert_same_as_trace(ep, tr)
    assert ep["trunc"][-1] and not any(ep["trunc"][:-1])
    term = np.array(ep["term"])
    if scenario == "standard":
        assert not term.any() and not tr.dropped[0]  # Table 5.1 (i) holds the standard pattern
    else:
        # the sensor failure makes it drop: terminated from the step whose period contains the drop time
        assert tr.dropped[0]
        k = int(np.argmax(term))
        assert term[k:].all() and not term[:k].any()
        t_end = ep["info"][k + 1]["t_s"]
        assert t_end - setup.control_period_s < float(tr.dropped_at_s[0]) <= t_end
        assert ep["info"][k + 1]["dropped"] and ep["info"][k + 1]["dropped_at_s"] == float(tr.dropped_at_s[0])


@pytest.mark.parametrize("scenario", ["standard", "sensor-failure"])
def test_rule_base_policy_gives_the_simulate_trace_exactly(tmp_path: Path, scenario: str) -> None:
    seed = 2
    rows = simulate_trace(tmp_path, scenario, seed)
    ep = run_policy(gym.make(ENV_IDS_BY_SCENARIO[scenario]), POLICY, seed)
    T = len(rows)
    assert len(ep["action"]) == T
    col = {  # CSV column -> the environment's value per sample
        "voltage [V]": [i["voltage_v"] for i in ep["info"][1:]],
        "force_measured [mN]": [i["readings"][1] for i in ep["info"][:T]],
        "force_true [mN]": [i["force_n"] * 1000.0 for i in ep["info"][:T]],
        "slip_measured [mm/s]": [i["readings"][0] for i in ep["info"][:T]],
        "acceleration_measured [m/s^2]": [i["readings"][2] for i in ep["info"][:T]],
        "slip_position [mm]": [i["slip_position_mm"] for i in ep["info"][:T]],
    }
    for name, values in col.items():
        assert [float(r[name]) for r in rows] == [float(v) for v in values], name  # the CSV is repr: exact
    assert [r["state"] for r in rows] == [i["grip_state"] for i in ep["info"][:T]]
    assert [float(r["t [s]"]) for r in rows] == [i["t_s"] for i in ep["info"][:T]]


ENV_IDS_BY_SCENARIO = {"standard": "nfgrip/Gripper-Standard-v0", "sensor-failure": "nfgrip/Gripper-SensorFailure-v0"}


def test_reward_is_the_mdp_files_reward() -> None:
    """The environment's rewards are those of MdpReward on the same steps, and sum to the logged transitions."""
    setup = scenario_setup("sensor-failure")
    ep = run_policy(GripperEnv(scenario="sensor-failure"), POLICY, 0)
    reward = MdpReward(MDP, setup.control_period_s)
    sim = Sim(setup, reward=reward)
    sim.reset()
    expected = []
    for a in ep["action"]:
        res = sim.step(a)
        assert res.reward is not None
        expected.append(float(res.reward[0]))
    assert ep["reward"] == expected
    assert all(math.isfinite(r) for r in ep["reward"])
    # the drop is the MDP's failure: slipping --grip--> not_touching earns -10, then 0 until reset
    k = next(i for i, info in enumerate(ep["info"][1:]) if info["mdp_failed"])
    assert ep["info"][k]["mdp_state"] == "slipping" and ep["info"][k + 1]["mdp_state"] == "not_touching"
    assert ep["reward"][k] == -10.0 and all(r == 0.0 for r in ep["reward"][k + 1 :])


def test_random_agent_runs_an_episode() -> None:
    env = gym.make("nfgrip/Gripper-v0")
    env.action_space.seed(0)
    obs, info = env.reset(seed=0)
    steps, total = 0, 0.0
    while True:
        obs, reward, terminated, truncated, info = env.step(env.action_space.sample())
        steps += 1
        total += reward
        assert obs in env.observation_space and math.isfinite(reward)
        if terminated or truncated:
            break
    assert steps <= env.unwrapped.sim.n_steps
    assert terminated == (info["dropped"] or info["crushed"])
    assert truncated == (steps == env.unwrapped.sim.n_steps)
    assert total < 0  # a random voltage never grips well: the object falls at lift-off


def test_only_the_adapter_imports_gymnasium() -> None:
    code = (
        "import sys, nfgrip_cli.cli, nfgrip_cli.experiments.grid, nfgrip_cli.learn.train, nfgrip_cli.build; "
        "assert 'gymnasium' not in sys.modules; import nfgrip_cli.gym; assert 'gymnasium' in sys.modules"
    )
    subprocess.run([sys.executable, "-c", code], check=True)
