"""A Gymnasium environment of the gripper (the optional extra: ``pip install 'nfgrip[gym]'``).

Importing this module registers the environments (the only module of nfgrip that imports gymnasium):

=================================== ============================= =========================================
id                                  scenario                      what it is
=================================== ============================= =========================================
``nfgrip/Gripper-v0``               ``standard`` (the default of  any scenario: ``gymnasium.make(
                                    ``nfgrip simulate``)          "nfgrip/Gripper-v0", scenario="hold")``
``nfgrip/Gripper-Standard-v0``      ``standard``                  Section 5.6's standard pattern
``nfgrip/Gripper-SensorFailure-v0`` ``sensor-failure``            Section 5.5's protocol: the force sensor
                                                                  reads 3x the true force from 5.5 s
``nfgrip/GripperMujoco-v0``         ``standard``                  the same on the MuJoCo plant
                                                                  (``plant="mujoco"``; needs ``pip install
                                                                  'nfgrip[mujoco]'``)
=================================== ============================= =========================================

``gymnasium.make("nfgrip_cli.gym:nfgrip/Gripper-v0")`` imports the module and makes the environment in one
call. The environment is an adapter over the simulator's step contract (:class:`nfgrip_cli.sim.rollout.Sim`):
the plant, the sensors, the grip state, the termination and the MDP reward are the functions ``nfgrip
simulate`` runs; nothing of the physics is copied here.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import gymnasium
import numpy as np
from gymnasium import spaces
from numpy.typing import NDArray

from .build import mdp_from_spec, setup_from_scenario
from .learn.mdp import MDP, STATE_NAMES, MdpReward
from .plant.gripper import GRIP_STATE_NAMES
from .plant.sensors import SENSOR_NAMES
from .resources import resolve
from .seeding import streams
from .sim.observation import StepResult
from .sim.rollout import Sim
from .sim.setup import SimSetup
from .specs import load_spec

__all__ = ["ENV_IDS", "MUJOCO_ENV_IDS", "GripperEnv", "register_envs"]

ENV_IDS: dict[str, str] = {
    "nfgrip/Gripper-v0": "standard",
    "nfgrip/Gripper-Standard-v0": "standard",
    "nfgrip/Gripper-SensorFailure-v0": "sensor-failure",
}
"""registered id -> the shipped scenario it runs (on the scenario's plant)"""

MUJOCO_ENV_IDS: dict[str, str] = {"nfgrip/GripperMujoco-v0": "standard"}
"""registered id -> the shipped scenario it runs on the MuJoCo plant (:mod:`nfgrip_cli.plant.mujoco_plant`)"""

ObsType = NDArray[np.float32]
ActType = NDArray[np.floating[Any]]


class GripperEnv(gymnasium.Env[ObsType, ActType]):
    """The robotic gripper of the chapter holding an object against disturbances, one 17 ms period a step.

    ## Description

    Two fingers driven by a DC motor through a non-back-drivable worm gear grip an object lifted off its
    support at the scenario's ``liftoff_s`` (1 s); the scenario then knocks it (force pulses) and moves the
    arm (vertical accelerations), and may make a sensor fail. The agent sets the motor voltage once per
    control period from what the three sensors read. This is the plant of ``nfgrip simulate`` (README,
    "The physical model"): :class:`nfgrip_cli.sim.rollout.Sim` with a batch of one, stepped as ``rollout``
    steps it. The arm follows the scenario's desired acceleration (the limiter's arm command of Section
    5.6.4 is not part of this action).

    ## Action Space

    ``Box(-5.0, 5.0, (1,), float32)``: the motor voltage held over the next control period, V (the bounds
    are the scenario's ``gripper.voltage_limit_v``). Positive closes the fingers, negative opens them, 0 V
    holds them (the worm drive). A voltage outside the bounds is clipped to them, as in ``nfgrip
    simulate``; a non-finite one is refused (``ValueError``). The action is used in float64 without
    rounding to float32 (a float64 action is applied exactly).

    ## Observation Space

    ``Box(low, high, (3,), float32)`` with the sensors' ranges of the scenario (``sensors:``):

    === =============================== ====== ======= ======= ===========================================
    Num Observation                     Unit   Min     Max     Reading
    === =============================== ====== ======= ======= ===========================================
    0   slip                            mm/s   0       80      roller encoder: slip distance over the last
                                                               period / period, 0.5 mm/s steps
    1   force                           mN     0       2500    finger normal force, 2 mN steps
    2   acceleration                    m/s^2  -20     20      end-effector vertical (positive up),
                                                               0.01 m/s^2 steps
    === =============================== ====== ======= ======= ===========================================

    These are *measured* values: through the scenario's faults (gain, offset, stuck, dead, noise), clipped
    to the range and quantised to the resolution. The float32 observation is the float64 reading rounded;
    the readings themselves are in ``info``.

    ## Rewards

    The MDP file's reward (``mdp``, default ``mdp-gripper``; README, "``kind: mdp``"), through
    :class:`nfgrip_cli.learn.mdp.MdpReward`: the reward of the arc (state before, action, state after),
    the state classified from the measured readings (not touching: force <= 0 mN; crushing: the operator's
    flag, i.e. the true crush; slipping: measured slip > 0; else OK), the action from the applied voltage
    (grip above 0 V, else release). Held OK, it is ``20 (2500 - F)/2500 (1 + t_OK)``; a transition with no
    arc earns -16. After the MDP's failure state (the measured force falls to 0 after contact, or a crush)
    every reward is 0.

    ## Starting State

    Fingers fully open and at rest, the object on its support; the first observation is the sample at
    t = 0 (zeros, and the accelerometer's reading of the arm's acceleration).

    ## Episode End

    * ``terminated``: the object has been dropped (slid off the fingers, or the fingers lost contact after
      lift-off) or crushed (the true force exceeded the crush force) — the plant's latched outcome. The
      simulator keeps running after it: further ``step`` calls are allowed (``terminated`` stays True, the
      plant evolves as in ``nfgrip simulate``, which records the whole scenario), but an episode in the
      Gymnasium sense is over.
    * ``truncated``: the scenario's time is up: after ``ceil(duration_s / control_period_s)`` steps (618
      for ``standard``, 706 for ``sensor-failure``). Stepping further raises ``RuntimeError``; reset.

    ## Arguments

    ```python
    import gymnasium as gym
    import nfgrip_cli.gym  # registers the environments
    env = gym.make("nfgrip/Gripper-v0", scenario="standard", mdp="mdp-gripper", render_mode=None)
    ```

    * ``scenario``: a shipped scenario name (``nfgrip_cli.resources.shipped_names("scenarios")``:
      ``standard``, ``sensor-failure``, ``hold``, ``can-210g``, ...), a path to a ``kind: scenario`` file,
      or a :class:`~nfgrip_cli.sim.setup.SimSetup` (``scenario_name`` is then ``"setup"``).
    * ``mdp``: a shipped MDP name, a path to a ``kind: mdp`` file, or an :class:`~nfgrip_cli.learn.mdp.MDP`.
    * ``render_mode``: None, or ``"ansi"`` (``render()`` returns one line of text for the current sample).
    * ``plant``: None (the scenario's plant), ``"nfgrip"`` or ``"mujoco"`` (the MuJoCo model: the same
      spaces, sensors and reward on other mechanics; the simulator then runs its array backend, so the
      exactness below is the nfgrip plant's).

    ``reset(options=...)`` takes no options (a non-empty mapping is refused): the scenario is fixed for the
    environment's life, as its observation bounds depend on it.

    ## Info

    Returned by ``reset`` and ``step`` (fresh objects each call):

    * ``t_s``: time of the sample, s; ``run_seed``: the episode's seed (see Reproducibility);
    * ``readings``: the float64 readings in observation order (slip mm/s, force mN, acceleration m/s^2);
    * ``signals``: the loop signals as ``rollout`` hands them to a controller, ``(1,)`` float64 arrays keyed
      ``slip``, ``force``, ``acceleration``, ``voltage`` (applied over the last period, V) and
      ``desired_acceleration`` (m/s^2): a controller of :mod:`nfgrip_cli.sim.controllers` is called on it;
    * ``voltage_v``: the voltage applied over the last period after clipping, V;
    * the true state: ``force_n`` (N), ``slip_position_mm`` (object displacement relative to the fingers,
      positive down), ``slip_path_mm`` (slip distance so far), ``finger_travel_mm``, ``grip_state`` (the
      plant's: ``not_touching``, ``slipping``, ``crushing``, ``OK``);
    * ``mdp_state``: the MDP's state after the step (classified from the readings) and ``mdp_failed``;
    * ``dropped``, ``crushed`` (bool) and ``dropped_at_s``, ``crushed_at_s`` (s; None if not).

    ## Reproducibility

    The only random element is a scenario's sensor-noise fault. ``reset(seed=s)`` runs the episode with
    the sensor-noise stream ``seeding.streams(s, scenario seed)["sensor_noise"]`` — the run that ``nfgrip
    simulate --seed s`` makes. Each later ``reset()`` without a seed runs the next seed, ``s + 1``,
    ``s + 2``, ...: the runs of ``nfgrip simulate --seed s --seeds N`` in order. The first ``reset()``
    without any seed draws ``s`` from ``self.np_random`` (OS entropy). ``info["run_seed"]`` names the seed.

    ## Exactness

    With a batch of one the simulator runs its scalar backend, as ``nfgrip simulate`` does for each run,
    and this environment makes the same calls in the same order (``Sim.reset(rng)``, then one
    ``Sim.step(voltage)`` per period). A controller called on ``info["signals"]`` (float64, not the float32
    observation) returns the voltage it returns inside ``rollout``; passed as the action unchanged, it gives
    exactly — bit for bit — the trajectory of ``nfgrip simulate --seed s --trace`` (tested for Table 5.1 (i)
    on ``standard`` and ``sensor-failure``, and for Table 5.3 on ``standard``). The float32 observation is
    exact for slip and force (multiples of 0.5 mm/s and 2 mN) but not for acceleration (0.01 m/s^2 steps):
    a policy reading the accelerometer from the observation drifts from ``simulate`` by rounding (Table 5.3:
    about 1e-8 V on ``standard``).

    ## Version History

    * v0: the first version.
    """

    metadata: dict[str, Any] = {"render_modes": ["ansi"], "render_fps": 59}  # 1 / 17 ms

    def __init__(
        self,
        scenario: str | Path | SimSetup = "standard",
        mdp: str | Path | MDP = "mdp-gripper",
        render_mode: str | None = None,
        plant: str | None = None,
    ):
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(f"render_mode {render_mode!r}: must be None or one of {self.metadata['render_modes']}")
        self.render_mode = render_mode
        if isinstance(scenario, SimSetup):
            self.setup, self.scenario_name = scenario, "setup"
        else:
            loaded = load_spec(resolve(scenario, "scenarios"), expect="scenario")
            self.setup, self.scenario_name = setup_from_scenario(loaded.spec), str(loaded.spec.name)
        if plant is not None and plant != self.setup.plant:
            self.setup = dataclasses.replace(self.setup, plant=plant)  # checked by SimSetup
        if isinstance(mdp, MDP):
            self.mdp = mdp
        else:
            self.mdp = mdp_from_spec(load_spec(resolve(mdp, "mdp"), expect="mdp").spec)
        self._reward = MdpReward(self.mdp, self.setup.control_period_s)
        self.sim = Sim(self.setup, reward=self._reward)
        """the simulator stepped (a batch of one); read it, do not step it yourself"""
        lim = float(self.setup.gripper.voltage_limit_v)
        self.action_space = spaces.Box(-lim, lim, shape=(1,), dtype=np.float32)
        bounds = [self.setup.sensors.spec(name)[:2] for name in SENSOR_NAMES]
        self.observation_space = spaces.Box(
            low=np.array([lo for lo, _ in bounds], dtype=np.float32),
            high=np.array([hi for _, hi in bounds], dtype=np.float32),
            dtype=np.float32,
        )
        self.run_seed: int | None = None
        """the seed of the current episode (``nfgrip simulate --seed`` of the same run)"""
        self._res: StepResult | None = None

    # ------------------------------------------------------------------ Gymnasium API
    def reset(
        self, *, seed: int | None = None, options: Mapping[str, Any] | None = None
    ) -> tuple[ObsType, dict[str, Any]]:
        super().reset(seed=seed)
        if options:
            raise ValueError(f"GripperEnv.reset takes no options, got {sorted(options)}")
        if seed is not None:
            self.run_seed = int(seed)
        elif self.run_seed is None:
            self.run_seed = int(self.np_random.integers(0, 2**31))
        else:
            self.run_seed += 1
        rng = streams(self.run_seed, self.setup.seed)["sensor_noise"]
        self._res = self.sim.reset(rng=rng)
        return self._obs(), self._info()

    def step(self, action: ActType) -> tuple[ObsType, float, bool, bool, dict[str, Any]]:
        if self._res is None:
            raise RuntimeError("call reset() before step()")
        v = np.asarray(action, dtype=np.float64).reshape(-1)
        if v.shape != (1,):
            raise ValueError(f"the action is one voltage (shape (1,)), got shape {np.shape(action)}")
        res = self._res = self.sim.step(v)
        assert res.reward is not None
        return self._obs(), float(res.reward[0]), bool(res.terminated[0]), bool(res.truncated), self._info()

    def render(self) -> str | None:
        if self.render_mode != "ansi":
            return None
        if self._res is None:
            return "not reset"
        r, st = self._res.readings, self._res.state
        return (
            f"t {self._res.t_s:6.3f} s  slip {r['slip'][0]:5.1f} mm/s  force {r['force'][0]:6.0f} mN  "
            f"accel {r['acceleration'][0]:6.2f} m/s^2  V {float(self.sim.voltage[0]):+5.2f}  "
            f"{GRIP_STATE_NAMES[int(self._res.grip_state[0])]}"
            + ("  dropped" if st.dropped[0] else "")
            + ("  crushed" if st.crushed[0] else "")
        )

    # ------------------------------------------------------------------ helpers
    def _obs(self) -> ObsType:
        assert self._res is not None
        r = self._res.readings
        return np.array([r[name][0] for name in SENSOR_NAMES], dtype=np.float32)

    def _info(self) -> dict[str, Any]:
        res = self._res
        assert res is not None
        st = res.state
        return {
            "t_s": float(res.t_s),
            "run_seed": self.run_seed,
            "readings": np.array([res.readings[name][0] for name in SENSOR_NAMES], dtype=np.float64),
            "signals": {k: np.array(v, dtype=np.float64, copy=True) for k, v in res.signals.items()},
            "voltage_v": float(self.sim.voltage[0]),
            "force_n": float(st.force_N[0]),
            "slip_position_mm": float(st.s_m[0]) * 1000.0,
            "slip_path_mm": float(st.slip_path_mm[0]),
            "finger_travel_mm": float(st.x_mm[0]),
            "grip_state": GRIP_STATE_NAMES[int(res.grip_state[0])],
            "mdp_state": STATE_NAMES[int(self._reward.state[0])],
            "mdp_failed": bool(self._reward.failed[0]),
            "dropped": bool(st.dropped[0]),
            "crushed": bool(st.crushed[0]),
            "dropped_at_s": float(st.dropped_at_s[0]) if st.dropped[0] else None,
            "crushed_at_s": float(st.crushed_at_s[0]) if st.crushed[0] else None,
        }


def register_envs() -> None:
    """Register the ids of :data:`ENV_IDS` and :data:`MUJOCO_ENV_IDS` (done on import; a second call changes
    nothing)."""
    for env_id, scenario in ENV_IDS.items():
        if env_id not in gymnasium.registry:
            gymnasium.register(id=env_id, entry_point="nfgrip_cli.gym:GripperEnv", kwargs={"scenario": scenario})
    for env_id, scenario in MUJOCO_ENV_IDS.items():
        if env_id not in gymnasium.registry:
            kwargs = {"scenario": scenario, "plant": "mujoco"}
            gymnasium.register(id=env_id, entry_point="nfgrip_cli.gym:GripperEnv", kwargs=kwargs)


register_envs()
