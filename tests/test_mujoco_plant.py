"""The MuJoCo plant (nfgrip_cli.plant.mujoco_plant): the CLI and the Gymnasium environment on it, and checks
that the model is right against hand calculations (thresholds, pulse slip, time-step convergence, a long hold).

Everything but the missing-package message needs the ``mujoco`` extra (``pip install 'nfgrip[mujoco]'``)."""

from __future__ import annotations

import dataclasses
import json
import math
import sys
import warnings
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from typer.testing import CliRunner

from nfgrip_cli.cli import app
from nfgrip_cli.plant.disturbances import Pulse
from nfgrip_cli.plant.gripper import GRAVITY_M_S2, GripperParams, ObjectParams, PlantState
from nfgrip_cli.plant.mujoco_plant import CONTACT_DEFAULTS
from nfgrip_cli.sim.rollout import Sim
from nfgrip_cli.sim.setup import Action, SimSetup

runner = CliRunner()

MU = ObjectParams().mu_static * CONTACT_DEFAULTS["friction_scale"]
"""the MuJoCo model's one friction coefficient (the scenario's mu_static times the plant's friction scale)"""
MASS = 0.1


def need_mujoco() -> Any:
    return pytest.importorskip("mujoco", reason="mujoco is not installed (pip install 'nfgrip[mujoco]')")


def hold_at(force_mn: float) -> Any:
    """A controller that closes at 5 V until the force reads ``force_mn``, then holds (0 V: the worm drive)."""
    state = {"held": False}

    def ctrl(signals: Any) -> np.ndarray:
        state["held"] = state["held"] or bool(signals["force"][0] >= force_mn)
        return np.zeros(1) if state["held"] else np.full(1, 5.0)

    return ctrl


def run(setup: SimSetup, ctrl: Any) -> tuple[Sim, list[Any]]:
    """The trial stepped by ``ctrl``; the state at every sample."""
    sim = Sim(setup)
    res = sim.reset()
    states = [res.state]
    while not sim.done:
        res = sim.step(ctrl(res.signals))
        states.append(res.state)
    return sim, states


# ----------------------------------------------------------------------------- the commands


@pytest.mark.parametrize("scenario", ["standard", "sensor-failure"])
def test_simulate_runs_on_the_mujoco_plant_with_plot_and_trace(tmp_path: Path, scenario: str) -> None:
    need_mujoco()
    pytest.importorskip("matplotlib")
    plot, trace = tmp_path / "run.png", tmp_path / "run.csv"
    args = ["simulate", "--plant", "mujoco", "-s", scenario, "--plot", str(plot), "--trace", str(trace), "--json"]
    r = runner.invoke(app, args)
    assert r.exit_code == 0, r.output
    assert plot.stat().st_size > 1000
    rows = trace.read_text().splitlines()
    assert len(rows) > 400 and "force" in rows[0]
    outcome = json.loads(r.stdout)[0]["outcome"]
    # the shipped controller holds the can on this plant; after the sensor failure it drops it, as on the
    # nfgrip plant (at 7.99 s against 7.58 s: one friction coefficient, no static-to-kinetic drop)
    assert outcome == ("held" if scenario == "standard" else "dropped")
    # the same scenario on the other plant gives other numbers: the plant was switched
    other = runner.invoke(app, ["simulate", "-s", scenario, "--json"])
    assert other.exit_code == 0 and other.output != r.output


def test_the_force_sensor_is_the_strain_gauge_and_reads_no_zeros_while_the_can_is_held(tmp_path: Path) -> None:
    """The chapter's force sensor is a strain gauge on the finger: it reads the force the pad's spring passes
    to the finger, not the contact's instantaneous normal force (which MuJoCo's elliptic cone makes bounce to
    0 for a period in a fast slip). On ``sensor-failure`` the true force has no zero from the grip until the
    drop (before this reading, 7 samples after the fault read 0 mN with the can still held)."""
    need_mujoco()
    trace = tmp_path / "run.csv"
    r = runner.invoke(app, ["simulate", "--plant", "mujoco", "-s", "sensor-failure", "--trace", str(trace), "--json"])
    assert r.exit_code == 0, r.output
    head, *rows = [line.split(",") for line in trace.read_text().splitlines()]
    t, f = head.index("t [s]"), head.index("force_true [mN]")
    first = next(k for k, row in enumerate(rows) if float(row[f]) > 100.0)
    dropped_at = json.loads(r.stdout)[0]["dropped_at_s"]
    held = [float(row[f]) for row in rows[first:] if float(row[t]) < dropped_at - 0.05]
    assert len(held) > 300 and min(held) > 0.0, min(held)


def test_the_force_sensor_reads_nothing_before_the_pad_touches_the_can() -> None:
    """The fingers start to close at 5 V: until a pad touches the can the gauge reads 0 (the pad's spring
    stretches under the pad's own inertia as the finger accelerates, 6 mN at 17 ms: the learners read a
    positive force as a touch and its return to 0 as a drop, so before this every learner failed at once in
    its first interaction); from the touch on it reads the grip."""
    need_mujoco()
    _, states = run(SimSetup(duration_s=0.6, plant="mujoco"), hold_at(1e9))
    forces = [float(s.force_N[0]) for s in states]
    travel = [float(s.x_mm[0]) for s in states]
    gap = float(GripperParams().gap_mm)  # each finger's travel to the can
    before = [f for f, x in zip(forces, travel, strict=True) if x < gap - 0.2]
    after = [f for f, x in zip(forces, travel, strict=True) if x > gap + 0.2]
    assert len(before) > 10 and max(before) == 0.0, max(before)
    assert after and min(after) > 0.0


def test_a_scenario_chooses_its_plant_and_the_flag_overrides_it(tmp_path: Path) -> None:
    need_mujoco()
    f = tmp_path / "mj.yaml"
    f.write_text("kind: scenario\nname: mj\nduration_s: 2.0\nplant: mujoco\n")
    on_file = runner.invoke(app, ["simulate", "-s", str(f), "--json"])
    flagged = runner.invoke(app, ["simulate", "-s", str(f), "--json", "--plant", "mujoco"])
    coulomb = runner.invoke(app, ["simulate", "-s", str(f), "--json", "--plant", "nfgrip"])
    assert on_file.exit_code == flagged.exit_code == coulomb.exit_code == 0
    assert on_file.output == flagged.output != coulomb.output


def test_bad_plant_and_a_step_too_long_for_mujoco_are_one_line_errors(tmp_path: Path) -> None:
    r = runner.invoke(app, ["simulate", "--plant", "bullet"])
    assert r.exit_code == 2 and "--plant 'bullet': one of nfgrip, mujoco" in r.output
    f = tmp_path / "coarse.yaml"
    f.write_text("kind: scenario\nname: coarse\nphysics_step_s: 0.017\nplant: mujoco\n")
    r = runner.invoke(app, ["simulate", "-s", str(f)])
    assert r.exit_code == 2 and "physics_step_s" in r.output and "at most 0.001 s" in r.output
    assert len(r.output.strip().splitlines()) == 1
    f.write_text("kind: scenario\nname: stiff\nplant: mujoco\ngripper: {stiffness_n_per_mm: 50}\n")
    r = runner.invoke(app, ["simulate", "-s", str(f)])
    assert r.exit_code == 2 and "gripper.stiffness_n_per_mm" in r.output and "up to 20 N/mm" in r.output
    f.write_text("kind: scenario\nname: stiff\nphysics_step_s: 0.0005\ngripper: {stiffness_n_per_mm: 50}\n")
    assert runner.invoke(app, ["simulate", "-s", str(f), "--plant", "mujoco", "--json"]).exit_code == 0  # 80 N/mm
    f.write_text("kind: scenario\nname: coarse\nphysics_step_s: 0.017\n")  # the flag chooses the plant
    r = runner.invoke(app, ["simulate", "-s", str(f), "--plant", "mujoco"])
    assert r.exit_code == 2 and f"{f} (--plant mujoco): " in r.output and "physics steps of at most 0.001 s" in r.output


@pytest.mark.parametrize(
    "command",
    [
        ["simulate"],
        ["sweep", "friction-mass", "--jobs", "1"],
        ["reproduce", "figure-5.10", "--quick", "--jobs", "1"],
        ["calibrate", "--quick"],
    ],
)
def test_without_mujoco_the_plant_is_an_exit_2_message(
    monkeypatch: pytest.MonkeyPatch, tmp_path: Path, command: list[str]
) -> None:
    monkeypatch.setitem(sys.modules, "mujoco", None)  # import mujoco raises ImportError
    monkeypatch.chdir(tmp_path)
    r = runner.invoke(app, [*command, "--plant", "mujoco"])
    assert r.exit_code == 2, r.output
    assert "pip install 'nfgrip[mujoco]'" in r.output and "Traceback" not in r.output
    assert list(tmp_path.iterdir()) == []  # nothing written


def test_the_gymnasium_environment_on_mujoco_passes_the_checker() -> None:
    need_mujoco()
    gym = pytest.importorskip("gymnasium")
    from gymnasium.utils.env_checker import check_env

    import nfgrip_cli.gym  # noqa: F401  (registers the ids)

    env = gym.make("nfgrip/GripperMujoco-v0")
    assert env.unwrapped.sim.setup.plant == "mujoco"
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        check_env(env.unwrapped)
    assert [str(w.message) for w in caught if "symmetric" not in str(w.message)] == []
    obs, info = env.reset(seed=3)
    for _ in range(80):  # close for 80 periods (1.36 s): the can is gripped and lifted
        obs, _, terminated, _, info = env.step(np.array([5.0 if info["force_n"] < 1.5 else 0.0], dtype=np.float32))
    assert not terminated and info["force_n"] > 1.0 and obs[1] > 1000


def test_results_are_deterministic_and_batches_equal_single_runs() -> None:
    need_mujoco()
    base = SimSetup(duration_s=2.0, plant="mujoco", pulses=(Pulse(1.5, 0.003, 10.0),))
    heavier = dataclasses.replace(base, obj=ObjectParams(mass_kg=0.15))
    a = Sim([base, heavier])
    b = Sim([base, heavier])
    ra, rb = a.reset(), b.reset()
    singles = [Sim(s) for s in (base, heavier)]
    for s in singles:
        s.reset()
    for _ in range(a.n_steps):
        v = np.where(ra.signals["force"] < 1600, 5.0, 0.0)
        ra, rb = a.step(v), b.step(v)
        for i, s in enumerate(singles):
            s.step(v[i : i + 1])
    for f in ("x_mm", "s_m", "force_N", "slip_path_mm"):
        assert np.array_equal(getattr(ra.state, f), getattr(rb.state, f)), f
        one = np.array([getattr(s.state, f)[0] for s in singles])
        assert np.array_equal(getattr(ra.state, f), one), f
    assert min(ra.state.s_m) > 0.0005 and ra.state.s_m[0] != ra.state.s_m[1]  # both slipped, each its own way


# ----------------------------------------------------------------------------- the model against hand calculations

THRESHOLD_TOLERANCE = 0.02
"""the acceleration at which slip begins is within 2 % of 2 mu F / m - g"""


def test_the_friction_limited_acceleration_is_the_hand_threshold() -> None:
    need_mujoco()
    # hold at about 1.6 N, then ramp the arm's acceleration up at 5 m/s^2 per second from 1.5 s
    ramp = ((0.0, 0.0), (1.5, 0.0), (7.5, 30.0))
    sim, states = run(SimSetup(duration_s=7.5, plant="mujoco", accel_points=ramp), hold_at(1100.0))
    t = np.arange(len(states)) * sim.period_s
    k0 = int(np.searchsorted(t, 1.5))
    force = states[k0].force_N[0]
    s = np.array([st.s_m[0] for st in states])
    onset = k0 + int(np.argmax(s[k0:] - s[k0] > 50e-6))  # slid 0.05 mm since the ramp began
    a_onset = 5.0 * (t[onset] - 1.5)
    hand = 2 * MU * force / MASS - GRAVITY_M_S2
    assert 15.0 < hand < 25.0  # the grip is what the test means it to be
    print(f"threshold: F {force:.4f} N, onset {a_onset:.3f} m/s^2, hand {hand:.3f} m/s^2")
    assert abs(a_onset - hand) <= THRESHOLD_TOLERANCE * hand, (a_onset, hand)


PULSE_TOLERANCE = 0.10
"""the slip of a 10 N x 3 ms pulse is within 10 % of the rigid Coulomb hand calculation (MuJoCo's soft
contact presses harder for the first milliseconds of a fast slip, so it slips less)"""


def pulse_slip(force_n: float, pulse_n: float = 10.0, width_s: float = 0.003, m: float = MASS) -> float:
    """Rigid Coulomb slip of a pulse, m: kinetic friction 2 mu F during the pulse and after it until it stops."""
    fric = 2 * MU * force_n
    a1 = (m * GRAVITY_M_S2 + pulse_n - fric) / m
    u1 = a1 * width_s
    a2 = (fric - m * GRAVITY_M_S2) / m
    return 0.5 * a1 * width_s**2 + u1 * u1 / (2 * a2)


def test_the_slip_of_a_pulse_is_the_hand_calculation() -> None:
    need_mujoco()
    setup = SimSetup(duration_s=3.5, plant="mujoco", pulses=(Pulse(3.0, 0.003, 10.0),))
    sim, states = run(setup, hold_at(1100.0))
    k = int(3.0 / sim.period_s)
    before = states[k]
    slip = states[-1].s_m[0] - before.s_m[0]
    hand = pulse_slip(before.force_N[0])
    assert 1.0e-3 < hand < 3.0e-3
    print(f"pulse: F {before.force_N[0]:.4f} N, slip {slip * 1000:.4f} mm, hand {hand * 1000:.4f} mm")
    assert abs(slip - hand) <= PULSE_TOLERANCE * hand, (slip, hand)
    assert not states[-1].dropped[0]


STEP_SLIP_TOLERANCE = 0.05
"""halving the physics step changes the slip of the standard pattern by less than 5 % (and not the outcome)"""


def test_halving_the_time_step_changes_hold_and_slip_little() -> None:
    need_mujoco()
    from nfgrip_cli.build import load_controller, setup_from_scenario
    from nfgrip_cli.cli.common import load_scenario
    from nfgrip_cli.sim.rollout import rollout

    ctrl = load_controller("table-5.1-supervised").controller
    base = dataclasses.replace(setup_from_scenario(load_scenario("standard").spec), plant="mujoco")
    traces = [rollout(dataclasses.replace(base, dt_s=dt), ctrl) for dt in (0.001, 0.0005)]
    coarse, fine = traces
    print(f"time step: slip {coarse.slip_total_mm[0]:.4f} mm at 1 ms, {fine.slip_total_mm[0]:.4f} mm at 0.5 ms")
    assert coarse.dropped[0] == fine.dropped[0] and coarse.crushed[0] == fine.crushed[0]
    assert abs(coarse.slip_total_mm[0] - fine.slip_total_mm[0]) <= STEP_SLIP_TOLERANCE * fine.slip_total_mm[0], (
        coarse.slip_total_mm,
        fine.slip_total_mm,
    )


HOLD_PENETRATION_MM = 0.2
"""a 60 s hold at rest: the pads sink into the can by less than 0.2 mm"""
HOLD_DRIFT_MM = 0.01
"""... the can creeps by less than 0.01 mm after lift-off, and never moves faster than 0.01 mm/s"""


def test_a_minute_held_at_rest_neither_sinks_in_nor_gains_energy() -> None:
    need_mujoco()
    setup = SimSetup(duration_s=61.0, plant="mujoco")
    sim = Sim(setup)
    res = sim.reset()
    ctrl = hold_at(1600.0)
    depth, speeds, s_after = [], [], []
    while not sim.done:
        res = sim.step(ctrl(res.signals))
        if res.t_s > 1.5:
            assert sim.mujoco is not None
            depth.append(sim.mujoco.penetration_mm()[0])
            speeds.append(abs(res.state.u_m_s[0]))
            s_after.append(res.state.s_m[0])
    drift = (s_after[-1] - s_after[0]) * 1000
    print(f"hold: depth {max(depth):.4f} mm, speed {max(speeds) * 1000:.2e} mm/s, drift {drift:.2e} mm")
    assert not res.state.dropped[0] and res.state.force_N[0] > 1.5
    assert max(depth) < HOLD_PENETRATION_MM, max(depth)
    assert max(speeds) * 1000 < 0.01, max(speeds)
    assert abs(s_after[-1] - s_after[0]) * 1000 < HOLD_DRIFT_MM, (s_after[0], s_after[-1])
    # the relative kinetic energy at the end is no more than at the start of the hold (no energy gain)
    assert 0.5 * MASS * speeds[-1] ** 2 <= 0.5 * MASS * max(speeds[:10]) ** 2 + 1e-15
    assert math.isfinite(res.state.x_mm[0])


def test_sweep_runs_on_the_mujoco_plant(tmp_path: Path) -> None:
    need_mujoco()
    (tmp_path / "short.yaml").write_text(
        "kind: scenario\nname: short\nduration_s: 3.5\n"
        "disturbances: {pulses: [{start_s: 3.0, width_s: 0.003, force_n: 10.0}]}\n"
    )
    (tmp_path / "sw.yaml").write_text(
        "kind: sweep\nname: sw\nscenario: short.yaml\ncontrollers: [table-5.1-supervised]\n"
        "parameters: [{path: object.mu_kinetic, values: [0.71, 0.91]}]\nmetrics: [held, slip_total_mm]\n"
    )
    outs = {}
    for plant in ("mujoco", "nfgrip"):
        out = tmp_path / f"{plant}.csv"
        r = runner.invoke(app, ["sweep", str(tmp_path / "sw.yaml"), "--plant", plant, "--jobs", "1", "--out", str(out)])
        assert r.exit_code == 0, r.output
        rows = out.read_text().splitlines()[1:]
        outs[plant] = [float(row.split(",")[-1]) for row in rows]
    # MuJoCo has one friction coefficient (mu_static): the kinetic one changes nothing there, and the other
    # plant, at mu_kinetic = mu_static, slips about as far (within 10 %)
    mj, nf = outs["mujoco"], outs["nfgrip"]
    assert mj[0] == mj[1] and nf[0] > nf[1]
    assert abs(mj[1] - nf[1]) <= 0.1 * nf[1], (mj, nf)


def test_reproduce_plans_every_trial_on_the_chosen_plant_with_keys_of_its_own() -> None:
    # planning only (no mujoco needed): the default's keys are as without the flag, mujoco's are others
    from nfgrip_cli.repro.plan import build_plan, experiment_files
    from nfgrip_cli.specs import load_spec

    # figure-5.16 judges a grid of thresholds besides its conditions
    loaded = [load_spec(f, expect="experiment") for f in experiment_files(["figure-5.10", "figure-5.16"])]
    default = build_plan(loaded, quick=True, seeds=2)
    nfgrip = build_plan(loaded, quick=True, seeds=2, plant="nfgrip")
    mj = build_plan(loaded, quick=True, seeds=2, plant="mujoco")
    assert list(default.train) == list(nfgrip.train) and list(default.judge) == list(nfgrip.judge)
    assert not set(mj.train) & set(default.train) and not set(mj.judge) & set(default.judge)
    for job in mj.judge.values():
        assert {setup.plant for _, setup in job.conditions} == {"mujoco"}
    for job in mj.train.values():
        source = job.config.source
        assert getattr(source, "setup", None) is None or source.setup.plant == "mujoco"
    for job in default.judge.values():
        assert {setup.plant for _, setup in job.conditions} == {"nfgrip"}


def test_a_batch_with_its_own_pulses_and_profiles_per_element() -> None:
    need_mujoco()
    one = SimSetup(duration_s=2.0, plant="mujoco", pulses=(Pulse(1.5, 0.003, 10.0),))
    two = dataclasses.replace(one, pulses=(Pulse(1.6, 0.003, -10.0),), accel_points=((1.2, 0.0), (1.4, 5.0)))
    sim = Sim([one, two])
    res = sim.reset()
    while not sim.done:
        res = sim.step(np.where(res.signals["force"] < 1600, 5.0, 0.0))
    alone = []
    for setup in (one, two):
        s = Sim(setup)
        r = s.reset()
        while not s.done:
            r = s.step(np.where(r.signals["force"] < 1600, 5.0, 0.0))
        alone.append(r.state.s_m[0])
    assert res.state.s_m.tolist() == alone


def _runs_by_search(acc: list[float], fext: list[float], ts: list[float], lift: float) -> list[tuple[Any, ...]]:
    """The runs of equal inputs of a period, found step by step (the reference of ``_runs``'s shortcut)."""
    out, i = [], 0
    while i < len(acc):
        j = i + 1
        while j < len(acc) and (acc[j], fext[j], ts[j] < lift) == (acc[i], fext[i], ts[i] < lift):
            j += 1
        out.append((i, j, acc[i], fext[i], ts[i] < lift))
        i = j
    return out


@settings(max_examples=300, deadline=None)
@given(
    st.lists(st.tuples(st.sampled_from([0.0, -0.0, 2.5, -9.0]), st.sampled_from([0.0, 10.0, 3.3])), max_size=20),
    st.floats(-0.01, 0.03),
)
def test_a_periods_runs_of_equal_inputs_are_those_a_step_by_step_search_finds(
    inputs: list[tuple[float, float]], lift: float
) -> None:
    from nfgrip_cli.plant.mujoco_plant import _runs

    acc, fext = [a for a, _ in inputs], [f for _, f in inputs]
    ts = [0.001 * j for j in range(len(inputs))]
    assert _runs(acc, fext, ts, lift) == _runs_by_search(acc, fext, ts, lift)


def test_every_field_of_a_mixed_batch_is_what_each_element_gives_alone() -> None:
    """Elements with shared and their own inputs (a ramp, pulses, a lift-off inside a period), the arm limited,
    the drives run into their end stops: the batch's every state field equals each element's alone."""
    need_mujoco()
    base = SimSetup(duration_s=1.6, plant="mujoco", liftoff_s=0.8055)
    setups = [
        base,
        dataclasses.replace(base, pulses=(Pulse(1.2, 0.003, 10.0), Pulse(1.4, 0.0105, -8.0))),
        dataclasses.replace(base, accel_points=((0.9, 0.0), (1.3, 20.0), (1.6, -15.0))),
        dataclasses.replace(base, obj=ObjectParams(mass_kg=0.15)),
    ]

    FIELDS = [f.name for f in dataclasses.fields(PlantState)]

    def trial(sim: Sim, b: Any) -> list[np.ndarray]:
        res, k, rows = sim.reset(), 0, []
        while not sim.done:
            v = np.where(res.signals["force"] < 1600, 5.0, 0.0) - (8.0 if k % 40 > 34 else 0.0)
            res = sim.step(Action(v, np.full(v.shape, 15.0 + k % 5)) if k % 3 else v)
            rows.append(np.array([np.asarray(getattr(res.state, f), dtype=float)[b] for f in FIELDS]))
            k += 1
        return rows

    batch = trial(Sim(setups), slice(None))
    for i, setup in enumerate(setups):
        alone = trial(Sim(setup), 0)
        assert all(np.array_equal(r[:, i], a, equal_nan=True) for r, a in zip(batch, alone, strict=True)), i


def test_study_plans_every_trial_on_the_chosen_plant_with_keys_of_its_own() -> None:
    from nfgrip_cli.repro.study import plan_study
    from nfgrip_cli.resources import resolve
    from nfgrip_cli.specs import load_spec

    lo = load_spec(resolve("fault-onset", "studies"), expect="study")
    default, mj = plan_study(lo), plan_study(lo, "mujoco")
    assert not set(mj.train) & set(default.train)
    plants = {job.config.source.setup.plant for job in mj.train.values()}
    assert plants == {"mujoco"}
    assert {job.config.source.setup.plant for job in default.train.values()} == {"nfgrip"}


def test_a_can_let_go_is_dropped_within_the_stated_time() -> None:
    need_mujoco()
    from nfgrip_cli.plant.mujoco_plant import DROP_AFTER_S

    hold = hold_at(1100.0)

    def release(signals: Any) -> np.ndarray:  # grip, lift, then open the fingers at 2 s
        v = hold(signals)
        return np.full(1, -5.0) if sim.k * sim.period_s >= 2.0 else v

    sim = Sim(SimSetup(duration_s=3.0, plant="mujoco"))
    res = sim.reset()
    first_zero = None
    while not sim.done:
        res = sim.step(release(res.signals))
        if first_zero is None and res.t_s > 2.0 and res.state.force_N[0] == 0.0:
            first_zero = res.t_s
    assert first_zero is not None and res.state.dropped[0]
    late = res.state.dropped_at_s[0] - first_zero
    assert 0.0 <= late <= DROP_AFTER_S + sim.period_s, late
    # never closed: dropped within the same time of lift-off
    sim = Sim(SimSetup(duration_s=1.5, plant="mujoco"))
    sim.reset()
    while not sim.done:
        res = sim.step(np.zeros(1))
    assert res.state.dropped[0] and 1.0 < res.state.dropped_at_s[0] <= 1.0 + DROP_AFTER_S + sim.period_s


def test_a_diverged_simulation_is_an_error_not_a_silent_restart(tmp_path: Path, monkeypatch: Any) -> None:
    """MuJoCo resets an element whose speed or acceleration blows up (and carries on from the model's start);
    the plant says so instead of returning the restarted trial's numbers."""
    need_mujoco()
    from nfgrip_cli.errors import InputError

    monkeypatch.chdir(tmp_path)  # MuJoCo writes its warning to MUJOCO_LOG.TXT in the working directory
    sim = Sim(SimSetup(duration_s=2.0, plant="mujoco"))
    sim.reset()
    sim.step(np.full(1, 5.0))
    sim._mj._data[0].qvel[:] = 1e30  # the state of a diverged step (beyond MuJoCo's bound of 1e10)
    with pytest.raises(InputError, match=r"diverged by t = 0\.0\d+ s .*friction_scale 0\.95"):
        while not sim.done:
            sim.step(np.full(1, 5.0))
    # a fresh trial of the same plant runs again (the start clears MuJoCo's warnings)
    sim.reset()
    while not sim.done:
        res = sim.step(np.full(1, 5.0))
    assert not res.state.dropped[0]
