"""Closed-loop simulation: the step contract (:class:`Sim`), :func:`rollout` looping over it into a
:class:`~nfgrip_cli.sim.trace.Trace`.

What a trial is made of (:class:`~nfgrip_cli.sim.setup.SimSetup`, :class:`~nfgrip_cli.sim.setup.Action`,
the :class:`~nfgrip_cli.sim.setup.Reward` protocol) is in :mod:`nfgrip_cli.sim.setup`; what a step returns
(:class:`~nfgrip_cli.sim.observation.StepResult`) and the pure functions below in
:mod:`nfgrip_cli.sim.observation`; the precomputed time grid and inputs in :mod:`nfgrip_cli.sim.inputs`.

The step contract
-----------------
One control period is one ``Sim.step(action)``. An action (:class:`Action`, or just a voltage) is the
motor voltage held over the period and, optionally, the arm command: an acceleration limit ``|a_max|``
(m/s^2) with which the arm follows the scenario's desired acceleration ``a_d`` as
``a = min(|a_max|, |a_d|) sgn(a_d)`` (Section 5.6.4's limiter; without a limit the arm follows ``a_d``).
The scenario supplies ``a_d``; a controller passes it on or limits it.

What follows a step is computed by separate pure functions of (state, action, next state), in the
manner of Gymnasium's ``phys2d`` environments, so that every reader uses the same definitions:

* :func:`~nfgrip_cli.sim.observation.observe` — the sensor readings (through faults, range and resolution, see
  :mod:`nfgrip_cli.plant.sensors`);
* :func:`nfgrip_cli.plant.gripper.grip_code` — the MDP grip state;
* :func:`~nfgrip_cli.sim.observation.terminated` — the object is dropped or crushed (the episode is over
  for that element; in a batch the plant keeps running, the outcome is latched); ``truncated`` — the
  scenario's time is up;
* a reward (:class:`~nfgrip_cli.sim.setup.Reward`, optional): any function of (state, action, next
  state) and the readings.

Timing. The controller acts every ``control_period_s`` (default 17 ms, the chapter's sampling period);
the plant runs at ``dt_s`` (default 1 ms) inside it, so the control period must be a whole number of
physics steps. At the start of control period ``k`` (time ``t_k = k * n_sub * dt``) the sensors are read
from the plant state at ``t_k``; the action is then held (zero-order hold) for the ``n_sub`` physics
steps of the period. A trial has ``ceil(duration_s / control_period_s)`` periods, so it ends at the
first period boundary at or after ``duration_s``.

Inputs of each physics step ``[t, t + dt)``: the exact average pulse force over the step and the
desired acceleration at the step's midpoint (the exact average on linear segments of the profile),
limited by the period's arm command. The accelerometer reads the arm's acceleration at ``t_k``.

Batches. ``Sim(setup, batch=B)`` runs ``B`` copies of one setup (its parameters may be ``(B,)`` arrays);
``Sim([setup_0, ..., setup_{B-1}])`` gives every element its own setup: object, gripper parameters,
pulses, acceleration profile and faults (the timing, the sensors' ranges and the motor limit must be
shared). Elements that share a pulse train or a profile share one precomputed copy. Every element is
advanced exactly as it would be alone: the macro step is decided element by element, and each
element's sensor noise comes from its own generator.

Speed. A control period in which nothing but the motor can change for an element is advanced by the
plant's exact macro step (:func:`~nfgrip_cli.plant.gripper.advance_period_where`) instead of its physics
steps (the results agree to rounding, about 1e-12 relative), and a batch of one runs the plant and
sensors on Python floats rather than one-element arrays (:mod:`nfgrip_cli.plant.ops`; the same numbers
exactly). A batch runs its plant, and its sensors when every element shares its faults, on the compiled
kernels of :mod:`nfgrip_cli.sim.kernels` (:meth:`Sim._kernel_period`, :meth:`Sim._kernel_observe`; numba,
the numbers of the numpy code here bit for bit; ``NFGRIP_NO_JIT=1`` runs numpy, see :mod:`.jit`).

Plants. The mechanics of a period are the seam between the plant and the rest: ``SimSetup.plant``
``"nfgrip"`` (the default) runs :mod:`nfgrip_cli.plant.gripper` as above; ``"mujoco"`` hands each period
to :class:`nfgrip_cli.plant.mujoco_plant.MujocoPlant` (the voltage, the period's arm accelerations with the
arm's limit, its pulse forces and lift-off), which returns the :class:`PlantState` after it. The sensors,
faults, grip state, termination, reward, trace and metrics are this module's either way (the macro step and
the compiled kernels are the nfgrip plant's; one MuJoCo plant still runs the scalar backend).

A controller is any callable ``controller(signals) -> action``; ``signals`` maps the loop signals of
:data:`~nfgrip_cli.sim.signals.LOOP_SIGNALS` (``slip`` mm/s, ``force`` mN, ``acceleration`` m/s^2 as
measured, the ``voltage`` applied over the last period, V, and the ``desired_acceleration``, m/s^2) to
``(B,)`` arrays; the action is a voltage (V, a float or ``(B,)`` array; clipped to the motor limit, must
be finite) or an :class:`Action`. Picklable controllers (frozen dataclasses) live in
:mod:`nfgrip_cli.sim.controllers`.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import ArrayLike

from ..errors import InputError
from ..plant.gripper import (
    GRAVITY_M_S2,
    BoolArray,
    FloatArray,
    PlantState,
    StepCoeffs,
    advance,
    advance_period_where,
    grip_code,
    initial_state,
    merge_states,
    param_float,
    prepare,
    slip_reading,
)
from ..plant.ops import ARRAY, SCALAR
from ..plant.sensors import FAULT_KINDS, SENSOR_NAMES, Channel, n_noise
from .inputs import trial_inputs, unique
from .jit import sim_kernels
from .observation import StepResult, array_state, observe, scalar_state, sensor_groups, true_slip
from .setup import Action, Controller, Reward, SimSetup, combine_setups
from .signals import TRACE_SIGNALS
from .trace import Trace

if TYPE_CHECKING:
    from ..plant.mujoco_plant import MujocoPlant

_ROW_FIELDS = tuple(s.attr for s in TRACE_SIGNALS if s.attr != "voltage_v")
"""what :func:`rollout` records from a sample besides the voltage, in the order of :attr:`Sim._row`"""


class Sim:
    """Stepwise closed loop: ``reset()`` then ``step(action)`` once per control period (see the module doc).

    ``setup`` is one :class:`SimSetup` for ``batch`` plants (default 1), or a sequence of setups, one per
    element. ``rng`` feeds the sensor-noise faults: one ``numpy.random.Generator`` per element, or one
    generator (used as is for one element, split with ``Generator.spawn`` for a batch); it is needed only
    when a setup has a noise fault (there is no hidden default). ``reward``: an optional :class:`Reward`.

    Speed, without changing the results (both options exist for tests and benchmarks):

    * ``macro_steps``: a control period in which nothing but the motor can change for an element is
      advanced in one exact update instead of ``substeps`` physics steps; the two agree to rounding
      (about 1e-15 relative).
    * ``scalar``: run the plant and sensors on Python floats instead of one-element arrays; the default
      ``None`` does so when ``batch == 1``. Both backends give the same numbers.
    """

    def __init__(
        self,
        setup: SimSetup | Sequence[SimSetup],
        batch: int | None = None,
        rng: np.random.Generator | Sequence[np.random.Generator] | None = None,
        *,
        reward: Reward | None = None,
        macro_steps: bool = True,
        scalar: bool | None = None,
    ):
        setups, batch, gripper, obj = combine_setups((setup,) if isinstance(setup, SimSetup) else tuple(setup), batch)
        shared = setups[0]
        self._mj: MujocoPlant | None = None
        """the MuJoCo plant's mechanics (``plant: mujoco``), or None: this module's (the Coulomb plant's)"""
        if shared.plant == "mujoco":
            from ..plant.mujoco_plant import MujocoPlant

            macro_steps = False
            self._mj = MujocoPlant(gripper, obj, batch, shared.dt_s, [s.contact for s in setups])
        self._scalar = batch == 1 if scalar is None else bool(scalar)
        if self._scalar and batch != 1:
            raise InputError(f"the scalar backend simulates one plant, not {batch}")
        self._ops = SCALAR if self._scalar else ARRAY
        self.setup = shared
        """the first element's setup (its timing, sensors and motor limit hold for every element)"""
        self.setups: tuple[SimSetup, ...] = setups
        """one setup per element"""
        self.batch = batch
        self.gripper, self.obj = gripper, obj
        self.n_sub = shared.substeps
        self.n_steps = shared.n_control_steps
        self._set_inputs()
        self._period_s = self.n_sub * shared.dt_s
        self._set_coeffs(macro_steps)
        self._set_sensors(rng)
        self._set_kernel()
        self._set_grip_thresholds()
        self._reward = reward
        self._reward_scalar = getattr(reward, "scalar", None) if self._scalar else None
        self.macro_periods = 0
        """control periods in which every element was advanced by the exact macro step, since ``reset``"""
        self.macro_element_periods = 0
        """element-periods advanced by the exact macro step since ``reset`` (at most ``batch`` per period)"""
        self._k = 0
        self._state = self._initial()
        self._v: FloatArray | float = 0.0
        self._a_now: Any = 0.0
        self._limit: Any = None
        self._noise: tuple[list[Any], list[Any], list[Any]] = ([], [], [])
        self._last: StepResult | None = None
        self._prev: PlantState | None = None
        self._last_readings: tuple[Any, Any, Any] | None = None
        self._row_of: tuple[Any, ...] | None = None
        self._reward_states: tuple[PlantState, PlantState] | None = None
        """the scalar backend's last state after a step and its arrays, handed to the reward"""
        self._values: tuple[Any, ...] = ()

    def _set_inputs(self) -> None:
        """The time grid, the lift-off times and the per physics step inputs (see :mod:`.inputs`)."""
        inp = trial_inputs(self.setups, self.n_steps, self.n_sub, self.setup.dt_s)
        self._t: list[float] = inp.t
        self._t_sample: list[float] = inp.t_sample
        self._last_starts = inp.last_starts
        self._lift_setup = np.array([s.liftoff_s for s in self.setups])
        self._liftoff: Any = None
        self._supported: Any = None
        self._set_liftoff(self._lift_setup)
        self._shared_pulses = inp.shared_pulses
        self._shared_profile = inp.shared_profile
        self._fext: Any = inp.fext
        self._f_max: Any = inp.f_max
        self._accel: Any = inp.accel
        self._g_max: Any = inp.g_max
        self._a_sample: Any = inp.a_sample

    def _set_coeffs(self, macro_steps: bool) -> None:
        """The plant's step coefficients: a physics step's, a control period's (the macro step) and,
        for a batch, one element's."""
        gripper, obj, dt, n_sub = self.gripper, self.obj, self.setup.dt_s, self.n_sub
        self._coeffs = prepare(gripper, obj, dt, scalar=self._scalar)
        self._period = prepare(gripper, obj, n_sub * dt, scalar=self._scalar) if macro_steps and n_sub > 1 else None
        # a batch whose parameters are shared: the physics steps of the few elements the macro step cannot
        # take are run on Python floats, one element at a time (see :meth:`_substeps_of`)
        self._one_coeffs: StepCoeffs | None = None
        if not self._scalar and self._period is not None:
            try:
                self._one_coeffs = prepare(gripper, obj, dt, scalar=True)
            except InputError:  # per-element parameters: the whole batch takes the physics steps
                self._one_coeffs = None

    def _set_kernel(self) -> None:
        """The compiled plant and sensors (:func:`nfgrip_cli.sim.kernels.period`, ``observe``) for the array
        backend when :func:`.jit.sim_kernels` gives them (not with ``NFGRIP_NO_JIT=1``, without numba, or for
        a small trial in a process without numba): the coefficients and the trial's inputs as arrays (the
        last axis ``B``, or 1 when every element shares the value), the sensors' channels, work buffers."""
        self._kern = None if self._scalar or self._mj is not None else sim_kernels(self.batch * self.n_steps)
        if self._kern is None:
            return
        B = self.batch

        def rows(x: Any) -> FloatArray:  # a list of shared floats as a column, or an (n, B) array as it is
            return np.ascontiguousarray(np.array(x, dtype=float).reshape(len(x), -1))

        self._kc = kernel_coeffs(self._coeffs, B)
        self._kc_period = kernel_coeffs(self._period, B) if self._period is not None else self._kc
        self._k_inputs = (rows(self._accel), rows(self._fext), rows(self._g_max), rows(self._f_max))
        self._k_t = np.array(self._t, dtype=float)
        self._k_work = (np.zeros(B, dtype=bool), np.zeros((8, B)), np.zeros((6, B), dtype=bool))
        self._k_state: tuple[PlantState, FloatArray, BoolArray] | None = None
        """the last state the kernel made, with its two arrays (the next period starts from them)"""
        self._set_kernel_liftoff()
        self._k_observe: tuple[Any, ...] | None = None
        """the sensors' channels as the observe kernel takes them, when every element shares its faults"""
        self._k_noise: tuple[Any, tuple[FloatArray, ...]] | None = None
        if len(self._fault_sets) == 1:
            self._k_observe = _kernel_channels([groups[0][1] for groups in self._sensors])

    def _set_kernel_liftoff(self) -> None:
        if getattr(self, "_kern", None) is not None:
            self._k_lift = np.atleast_1d(np.asarray(self._liftoff, dtype=float))
            self._k_supported = np.asarray(self._supported, dtype=bool).reshape(self.n_steps, -1)

    def _set_sensors(self, rng: np.random.Generator | Sequence[np.random.Generator] | None) -> None:
        """The sensors: one channel per distinct fault list (elements that share faults share a channel)."""
        fault_sets, inv_f = unique([s.faults for s in self.setups])
        self._sensors = sensor_groups(self.setup.sensors, fault_sets, inv_f)
        self._fault_sets, self._fault_idx = fault_sets, inv_f
        self._needs_noise = any(f.kind == "noise" for fs in fault_sets for f in fs)
        self._rngs = self._generators(rng)

    def _set_grip_thresholds(self) -> None:
        """The grip-state thresholds: the slip threshold (mm/s) and the crush warning force (N)."""
        thr = self.gripper.slip_threshold_mm_s
        warn = self.obj.crush_force_n * self.gripper.crush_warning_fraction
        if self._scalar:
            thr, warn = param_float(thr, "slip_threshold_mm_s"), param_float(warn, "crush warning")
        self._slip_threshold = thr
        self._crush_warning = warn
        if getattr(self, "_kern", None) is not None:
            self._k_thresholds = tuple(np.atleast_1d(np.asarray(x, dtype=float)) for x in (thr, warn))

    @property
    def _row(self) -> tuple[Any, ...]:
        """What rollout records for the current sample (scalar backend), in the order of _ROW_FIELDS."""
        if self._row_of is None:
            return ()
        st, r_slip, r_force, a, r_accel, a_d, code = self._row_of
        force_true = st.force_N * 1000.0
        row = (slip_reading(self._ops, st.force_N, st.u_m_s), r_slip, force_true, r_force, a, r_accel, a_d)
        return row + (st.s_m * 1000.0, st.slip_path_mm, st.x_mm, code)

    def _generators(
        self, rng: np.random.Generator | Sequence[np.random.Generator] | None
    ) -> list[np.random.Generator] | None:
        if rng is None:
            return None
        if isinstance(rng, np.random.Generator):
            return [rng] if self.batch == 1 else list(rng.spawn(self.batch))
        gens = list(rng)
        if len(gens) != self.batch:
            raise InputError(f"{len(gens)} random generators given for a batch of {self.batch}: give one per element")
        return gens

    def _draw_noise(self) -> None:
        """Every element's sensor noise for the whole trial, from its own generator (see the class doc)."""
        self._noise = ([], [], [])
        if not self._needs_noise:
            for i in range(3):
                self._noise[i].extend([None] * len(self._sensors[i]))
            return
        if self._rngs is None:
            raise InputError("a sensor noise fault needs a random generator: pass rng (a numpy Generator)")
        n = self.n_steps + 1
        per_element: dict[int, FloatArray] = {}
        for b, u in enumerate(self._fault_idx.tolist()):
            m = sum(1 for f in self._fault_sets[u] if f.kind == "noise")
            if m:
                per_element[b] = self._rngs[b].standard_normal((n, m))
        for u, faults in enumerate(self._fault_sets):
            noisy = [f for f in faults if f.kind == "noise"]
            members = np.nonzero(self._fault_idx == u)[0]
            for i, name in enumerate(SENSOR_NAMES):
                if n_noise(faults, name) == 0:
                    self._noise[i].append(None)
                    continue
                cols = [j for j, f in enumerate(noisy) if f.sensor == name]
                z = np.stack([per_element[int(b)][:, cols] for b in members], axis=-1)  # (n, rows, members)
                self._noise[i].append(z[:, :, 0].tolist() if self._scalar else z)

    def _noise_at(self, k: int) -> tuple[list[Any], list[Any], list[Any]]:
        if not self._needs_noise:
            return self._noise
        return (
            [None if z is None else z[k] for z in self._noise[0]],
            [None if z is None else z[k] for z in self._noise[1]],
            [None if z is None else z[k] for z in self._noise[2]],
        )

    def _set_liftoff(self, lift: FloatArray) -> None:
        """Lift-off times per element (s): one float when they agree, else a ``(B,)`` array."""
        if np.all(lift == lift[0]):
            self._liftoff = float(lift[0])
            self._supported = (self._last_starts < self._liftoff).tolist()
        else:  # every element its own lift-off time (e.g. a re-grip after a drop)
            self._liftoff = np.array(lift, dtype=float)
            self._supported = self._last_starts[:, None] < self._liftoff[None, :]
        self._set_kernel_liftoff()

    def regrip(self, mask: ArrayLike, support_s: ArrayLike | None = None) -> StepResult:
        """The elements in ``mask`` start again now: fingers open, the object back on its support for
        ``support_s`` from now (default: the setup's ``liftoff_s``) — the operator hands it back after a
        drop or a crush.

        Returns the sample at this time read again (the restarted elements' sensors see open fingers).
        """
        if self._last is None:
            raise RuntimeError("Sim.reset() has not been called")
        m = np.broadcast_to(np.asarray(mask, dtype=bool), (self.batch,))
        if not m.any():
            return self._last
        t = self._t_sample[self._k]
        lift = np.broadcast_to(np.asarray(self._liftoff, dtype=float), (self.batch,)).copy()
        hold = self._lift_setup if support_s is None else np.broadcast_to(np.asarray(support_s, float), (self.batch,))
        lift[m] = t + hold[m]
        self._set_liftoff(lift)
        fresh = initial_state(self.batch)
        if self._scalar:
            self._state = self._prev = scalar_state(fresh)
            self._v = 0.0
            if self._mj is not None:
                self._mj.start(fresh)
        else:
            self._state = merge_states(m, fresh, self._state)
            self._prev = None if self._prev is None else merge_states(m, fresh, self._prev)
            self._v = np.where(m, 0.0, self._v)
            if self._mj is not None:
                self._mj.start(self._state, m)
        self._last = self._observe(self._prev)
        return self._last

    def _initial(self) -> PlantState:
        st = initial_state(self.batch)
        return scalar_state(st) if self._scalar else st

    # --- read-only views
    @property
    def state(self) -> PlantState:
        """True plant state now (fields ``(B,)``)."""
        return array_state(self._state) if self._scalar else self._state

    @property
    def mujoco(self) -> MujocoPlant | None:
        """The MuJoCo plant's mechanics (``plant: mujoco``; read it, do not step it), or None."""
        return self._mj

    @property
    def scalar(self) -> bool:
        """The plant and sensors run on Python floats (one plant), not on arrays."""
        return self._scalar

    @property
    def slip_path_mm(self) -> FloatArray:
        """Each plant's accumulated slip distance now (mm, ``(B,)``; do not modify it in place)."""
        return np.array([self._state.slip_path_mm]) if self._scalar else self._state.slip_path_mm

    @property
    def signal_row(self) -> tuple[Any, ...]:
        """The scalar backend's signals now as Python floats, in :data:`SIGNAL_ROW` order (one plant).

        What ``signals`` holds, without building its arrays: for a loop that reads a few numbers a step.
        """
        if not self._scalar:
            raise RuntimeError("signal_row is the scalar backend's (one plant)")
        return self._values

    @property
    def slip_path_one_mm(self) -> float:
        """The first plant's accumulated slip distance now, mm, as a Python float."""
        return self._state.slip_path_mm if self._scalar else float(self._state.slip_path_mm[0])  # type: ignore[return-value]

    @property
    def liftoff_s(self) -> FloatArray:
        """Each element's lift-off time in this trial (s): the setup's, or later after a :meth:`regrip`."""
        return np.broadcast_to(np.asarray(self._liftoff, dtype=float), (self.batch,)).copy()

    @property
    def period_s(self) -> float:
        """The control period as the simulator steps it (``substeps * dt_s``), s."""
        return self._period_s

    @property
    def k(self) -> int:
        """Index of the current control period (number of ``step`` calls since ``reset``)."""
        return self._k

    @property
    def t_s(self) -> float:
        return self._t_sample[self._k]

    @property
    def voltage(self) -> FloatArray:
        """Voltage (V, after clipping) applied during the last ``step``, ``(B,)``."""
        if self._scalar:
            return np.array([self._v])
        return self._v  # type: ignore[return-value]  # a (B,) array on the array backend

    @property
    def done(self) -> bool:
        return self._k >= self.n_steps

    @property
    def last(self) -> StepResult:
        """The result of the latest ``reset``/``step``."""
        if self._last is None:
            raise RuntimeError("Sim.reset() has not been called")
        return self._last

    def sample_times(self) -> FloatArray:
        """Times of the ``n_steps`` control samples, s."""
        return np.asarray(self._t_sample[: self.n_steps], dtype=float)

    # --- loop
    def reset(
        self,
        rng: np.random.Generator | Sequence[np.random.Generator] | None = None,
        initial: PlantState | None = None,
    ) -> StepResult:
        """Back to the start: fingers open, object supported (or ``initial``); returns the first sample.

        A new ``rng`` replaces the sensor-noise generators; each element's noise for the whole trial is
        drawn here. ``initial`` (fields ``(B,)``) starts the plants elsewhere — where an earlier trial
        left them, say (give such elements ``liftoff_s = 0``: the object is already lifted).
        """
        if rng is not None:
            self._rngs = self._generators(rng)
        self._k = 0
        self.macro_periods = 0
        self.macro_element_periods = 0
        self._set_liftoff(self._lift_setup)
        if initial is None:
            self._state = self._initial()
        else:
            if initial.batch != self.batch:
                raise InputError(f"initial state of {initial.batch} plants for a batch of {self.batch}")
            st = PlantState(*(np.array(getattr(initial, f), copy=True) for f in PlantState.__slots__))
            self._state = scalar_state(st) if self._scalar else st
        if self._mj is not None:
            self._mj.start(self.state)
        self._v = 0.0 if self._scalar else np.zeros(self.batch)
        self._limit = None
        self._draw_noise()
        if self._reward is not None:
            self._reward.reset(self.batch)
        self._last_readings = None
        self._prev = None
        self._a_now = self._a_sample[0]
        self._last = self._observe(None)
        return self._last

    def _voltage_in(self, voltage: ArrayLike) -> FloatArray | float:
        """The controller's voltage checked and clipped: a float (scalar backend) or a ``(B,)`` array."""
        lim = self.setup.gripper.voltage_limit_v
        if self._scalar:
            if type(voltage) is np.ndarray and voltage.shape == (1,):
                vf = float(voltage[0])
            elif type(voltage) is float:
                vf = voltage
            else:
                vf = float(np.broadcast_to(np.asarray(voltage, dtype=float), (1,))[0])
            if not math.isfinite(vf):
                raise ValueError(f"controller returned a non-finite voltage: {voltage!r}")
            return -lim if vf < -lim else lim if vf > lim else vf
        v = np.asarray(voltage, dtype=float)
        if not np.isfinite(v).all():
            raise ValueError(f"controller returned a non-finite voltage: {v}")
        return np.minimum(np.maximum(np.broadcast_to(v, (self.batch,)), -lim), lim)

    def _limit_in(self, limit: ArrayLike | None) -> Any:
        """The arm command ``|a_max|`` as None (no limit), a float (scalar) or a ``(B,)`` array."""
        if limit is None:
            return None
        a = np.broadcast_to(np.asarray(limit, dtype=float), (self.batch,))
        if np.isnan(a).any() or (a < 0).any():
            raise ValueError(f"controller returned an acceleration limit that is NaN or negative: {limit!r}")
        if np.isinf(a).all():
            return None
        return float(a[0]) if self._scalar else a

    def _accel_block(self, j0: int) -> tuple[Any, Any]:
        """This period's arm accelerations per physics step and its largest ``|g + a|`` (with the limit)."""
        lim, n = self._limit, self.n_sub
        if self._scalar:  # one plant: the limit and the profile are Python floats
            limited = [min(max(a, -lim), lim) for a in self._accel[j0 : j0 + n]]
            return limited, max(abs(GRAVITY_M_S2 + a) for a in limited)
        block = np.asarray(self._accel[j0 : j0 + n], dtype=float)
        if block.ndim == 1:
            block = np.broadcast_to(block[:, None], (n, self.batch))
        limited = np.clip(block, -lim, lim)
        return list(limited), np.abs(GRAVITY_M_S2 + limited).max(axis=0)

    def step(self, action: Action | ArrayLike) -> StepResult:
        """Hold ``action`` (an :class:`Action` or a voltage, V, float or ``(B,)``) for one control period.

        Returns the next sample.
        """
        if self._last is None:
            raise RuntimeError("Sim.reset() has not been called")
        if self.done:
            raise RuntimeError("the trial is over; call Sim.reset()")
        if type(action) is Action:
            v = self._v = self._voltage_in(action.voltage_v)
            self._limit = self._limit_in(action.accel_limit_m_s2)
        else:
            v = self._v = self._voltage_in(action)  # type: ignore[arg-type]
            self._limit = None
        k = self._k
        prev = self._state
        j0 = k * self.n_sub
        if self._limit is None:
            acc: Any = self._accel
            g_max = self._g_max[k]
            offset = 0
        else:
            acc, g_max = self._accel_block(j0)
            offset = j0
        if self._mj is not None:
            state = self._mj.period(prev, v, acc, offset, self._fext, self._t, j0, self.n_sub, self._liftoff)
        elif self._kern is not None:
            state = self._kernel_period(prev, v, acc, offset, g_max, k, j0)
        else:
            state = self._numpy_period(prev, v, acc, offset, g_max, k, j0)
        self._state = state
        self._prev = prev
        self._k = k + 1
        a_d = self._a_sample[k + 1]
        if self._limit is None:
            self._a_now = a_d
        elif self._scalar:
            self._a_now = min(max(a_d, -self._limit), self._limit)
        else:
            self._a_now = np.clip(a_d, -self._limit, self._limit)
        self._last = self._observe(prev)
        return self._last

    def _numpy_period(self, prev: PlantState, v: Any, acc: Any, offset: int, g_max: Any, k: int, j0: int) -> PlantState:
        """The plant over control period ``k`` (physics steps ``j0 ..``): the macro step where it is exact, the
        physics steps elsewhere (see the module doc). The numpy code, the reference of the compiled
        :meth:`_kernel_period`."""
        nxt, ok = (None, False)
        if self._period is not None:
            nxt, ok = advance_period_where(self._period, prev, v, g_max, self._f_max[k], self._supported[k])
        o = self._ops
        if nxt is not None and o.all(ok):
            self.macro_periods += 1
            self.macro_element_periods += self.batch
            return nxt
        if (
            nxt is not None
            and self._one_coeffs is not None
            and 0 < (n_bad := self.batch - int(np.count_nonzero(ok))) <= _FEW_PHYSICS_ELEMENTS
        ):
            self.macro_element_periods += self.batch - n_bad
            return self._substeps_of(prev, nxt, ok, v, acc, offset, j0)  # type: ignore[arg-type]
        coeffs, lift = self._coeffs, self._liftoff
        ts, fext = self._t, self._fext
        state = prev
        for j in range(j0, j0 + self.n_sub):
            state = advance(coeffs, state, v, acc[j - offset], fext[j], ts[j], liftoff_s=lift)
        if nxt is not None and o.any(ok):
            state = merge_states(ok, nxt, state)  # type: ignore[arg-type]  # a mask on the array backend
            self.macro_element_periods += int(np.count_nonzero(ok))
        return state

    def _kernel_period(
        self, prev: PlantState, v: Any, acc: Any, offset: int, g_max: Any, k: int, j0: int
    ) -> PlantState:
        """:meth:`_numpy_period` on the compiled kernel (:func:`nfgrip_cli.sim.kernels.period`): the same numbers.

        The state is kept as two arrays, (8, B) floats and (2, B) flags, whose rows are the fields of the
        :class:`PlantState` handed out; a state from elsewhere (the start, a re-grip) is packed first.
        """
        last = self._k_state
        if last is not None and last[0] is prev:
            prev_f, prev_b = last[1], last[2]
        else:
            prev_f = np.stack([prev.x_mm, prev.v_mm_s, prev.u_m_s, prev.s_m, prev.slip_path_mm, prev.force_N,
                               prev.dropped_at_s, prev.crushed_at_s]).astype(float)  # fmt: skip
            prev_b = np.stack([prev.dropped, prev.crushed]).astype(bool)
        acc_k, fext_k, gmax_k, fmax_k = self._k_inputs
        if self._limit is not None:  # the period's limited accelerations, (n_sub, B), from row ``offset``
            acc_k, gmax_k = np.ascontiguousarray(acc, dtype=float), np.atleast_1d(np.asarray(g_max, dtype=float))
        else:
            gmax_k = gmax_k[k]
        B = self.batch
        out_f, out_b = np.empty((8, B)), np.empty((2, B), dtype=bool)
        ok, w, m = self._k_work
        few = _FEW_PHYSICS_ELEMENTS if self._one_coeffs is not None else 0
        n_ok, _ = self._kern.period(  # type: ignore[union-attr]
            self._kc, self._kc_period, self._period is not None, few, prev_f, prev_b, out_f, out_b, v,
            acc_k, offset, fext_k, 0, self._k_t, j0, self.n_sub, self.setup.dt_s, self._k_lift, gmax_k,
            fmax_k[k], self._k_supported[k], ok, w, m,
        )  # fmt: skip
        if n_ok == B:
            self.macro_periods += 1
        self.macro_element_periods += n_ok
        f, b = out_f, out_b
        state = PlantState(f[0], f[1], f[2], f[3], f[4], f[5], b[0], f[6], b[1], f[7])
        self._k_state = (state, out_f, out_b)
        return state

    def _substeps_of(
        self, prev: PlantState, nxt: PlantState, ok: BoolArray, v: FloatArray, acc: Any, offset: int, j0: int
    ) -> PlantState:
        """``nxt`` where ``ok``; elsewhere the period's physics steps, element by element on Python floats.

        Each element's step depends on its own state and inputs only: the batch's ``any``/``all`` tests in
        :func:`~nfgrip_cli.plant.gripper.advance` only decide whether an operation that leaves the other
        elements unchanged is applied, and the scalar backend does the array backend's arithmetic (see
        :mod:`nfgrip_cli.plant.ops`). So this gives the numbers of the whole batch's physics steps, at the
        cost of one plant per element that needs them instead of ``n_sub`` batched steps (each of which
        costs several one-plant steps when only a few elements need them). The one thing a batch's branch
        could change for an element that does not need it is the sign of a zero (a ``where`` writing
        ``0.0`` over ``-0.0``), which is the same caveat as the scalar backend's and the batch's own
        ("every element is advanced exactly as it would be alone"); ``tests/golden_online.py`` holds
        the learners' numbers, plant state included, bit for bit.
        """
        c = self._one_coeffs
        assert c is not None
        names = PlantState.__slots__
        before = [getattr(prev, f) for f in names]
        out = [np.array(getattr(nxt, f)) for f in names]  # new arrays: nxt may share prev's
        ts, fext, lift = self._t, self._fext, self._liftoff
        shared_f = self._shared_pulses
        shared_a = type(acc) is list and (not acc or type(acc[0]) is float)
        for b in np.flatnonzero(~ok).tolist():
            st = PlantState(*(arr[b].item() for arr in before))
            vb = float(v[b])
            lb = lift if type(lift) is float else float(lift[b])
            for j in range(j0, j0 + self.n_sub):
                a = acc[j - offset] if shared_a else float(acc[j - offset][b])
                f = fext[j] if shared_f else float(fext[j][b])
                st = advance(c, st, vb, a, f, ts[j], liftoff_s=lb)
            for arr, f in zip(out, names, strict=True):
                arr[b] = getattr(st, f)
        return PlantState(*out)

    def _observe(self, prev: PlantState | None) -> StepResult:
        o, k, st = self._ops, self._k, self._state
        t, a, a_d = self._t_sample[k], self._a_now, self._a_sample[k]
        if self._kern is not None and self._k_observe is not None and self._k_state and self._k_state[0] is st:
            r_slip, r_force, r_accel, grip = self._kernel_observe(prev, a, t, k)
            self._last_readings = (r_slip, r_force, r_accel)
            return self._batch_result(prev, st, t, a, a_d, r_slip, r_force, r_accel, grip)
        accel = a if self._scalar else np.broadcast_to(np.asarray(a, dtype=float), (self.batch,))
        slip = true_slip(o, self.setup.sensors.slip_mode, prev, st, self._period_s)
        r_slip, r_force, r_accel = observe(o, self._sensors, slip, st, accel, t, self._noise_at(k), self._last_readings)
        self._last_readings = (r_slip, r_force, r_accel)
        code = grip_code(o, st.force_N, st.u_m_s, st.dropped, self._slip_threshold, self._crush_warning)
        truncated = k >= self.n_steps
        if self._scalar:
            values = self._values = (r_slip, r_force, r_accel, self._v, a_d)  # in SIGNAL_ROW order
            self._row_of = (st, r_slip, r_force, a, r_accel, a_d, code)  # for :attr:`_row`, built if read
            out = StepResult(
                t, None, None, None, a, a_d, None, truncated, None, raw_state=st, raw_grip=code, values=values
            )
            if self._reward is not None and prev is not None:
                if self._reward_scalar is not None:
                    out.reward = np.array([self._reward_scalar(st, r_slip, r_force)])
                else:
                    grip = np.array([code], dtype=np.int8)
                    # the state before the step was the state after the last one: its arrays are made once
                    cached = self._reward_states
                    before = cached[1] if cached is not None and cached[0] is prev else array_state(prev)
                    after = array_state(st)
                    self._reward_states = (st, after)
                    out.reward = self._reward(before, self.voltage, after, out.readings, grip)
            return out
        return self._batch_result(prev, st, t, a, a_d, r_slip, r_force, r_accel, np.asarray(code, dtype=np.int8))

    def _batch_result(
        self, prev: PlantState | None, st: PlantState, t: float, a: Any, a_d: Any, *observed: Any
    ) -> StepResult:
        """The array backend's :class:`StepResult` from the readings (slip, force, acceleration) and grip codes."""
        r_slip, r_force, r_accel, grip = observed
        readings = {"slip": r_slip, "force": r_force, "acceleration": r_accel}
        volts = self._v if isinstance(self._v, np.ndarray) else np.full(self.batch, self._v)
        desired = np.broadcast_to(np.asarray(a_d, dtype=float), (self.batch,))
        signals = {**readings, "voltage": volts, "desired_acceleration": desired}
        reward = None
        if self._reward is not None and prev is not None:
            reward = self._reward(prev, volts, st, readings, grip)
        return StepResult(t, readings, signals, grip, a, a_d, st, self._k >= self.n_steps, reward)

    def _kernel_observe(self, prev: PlantState | None, a: Any, t: float, k: int) -> tuple[Any, ...]:
        """The readings and grip codes of :meth:`_observe` on the compiled kernel
        (:func:`nfgrip_cli.sim.kernels.observe`, the same numbers), from the state the kernel made."""
        assert self._k_state is not None and self._k_observe is not None
        if self._k_noise is None or self._k_noise[0] is not self._noise:  # drawn anew by each reset
            dummy = np.zeros((1, 1, 1))
            self._k_noise = (
                self._noise,
                tuple(dummy if z[0] is None else np.ascontiguousarray(z[0]) for z in self._noise),
            )
        B = self.batch
        last = self._last_readings
        has_last = last is not None
        last_r = np.stack(last) if last is not None else np.zeros((3, B))
        readings = np.empty((3, B))
        grip = np.empty(B, dtype=np.int8)
        instant = self.setup.sensors.slip_mode == "instant"
        self._kern.observe(  # type: ignore[union-attr]
            instant, prev is not None, prev.slip_path_mm if prev is not None else last_r[0], self._k_state[1],
            self._k_state[2][0], self._period_s, np.atleast_1d(np.asarray(a, dtype=float)), t, k, *self._k_observe,
            *self._k_noise[1], last_r, has_last, self._k_thresholds[0], self._k_thresholds[1], readings, grip,
            self._k_work[1][:2],
        )  # fmt: skip
        return readings[0], readings[1], readings[2], grip


def _kernel_channels(channels: Sequence[Channel]) -> tuple[Any, ...]:
    """The slip, force and acceleration channels as :func:`nfgrip_cli.sim.kernels.observe` takes them: the
    faults' kinds (indices into ``FAULT_KINDS``), values, start and end times (3, most faults), the number
    of faults, each sensor's ``(lo, hi, resolution)`` and divisor."""
    width = max(1, *(len(ch.faults) for ch in channels))
    kinds = np.zeros((3, width), dtype=np.int64)
    values, starts, ends = np.zeros((3, width)), np.zeros((3, width)), np.zeros((3, width))
    for i, ch in enumerate(channels):
        for j, f in enumerate(ch.faults):
            kinds[i, j] = FAULT_KINDS.index(f.kind)
            values[i, j], starts[i, j], ends[i, j] = f.value, f.start_s, f.end_s
    counts = np.array([len(ch.faults) for ch in channels], dtype=np.int64)
    ranges = np.array([(ch.lo, ch.hi, ch.resolution) for ch in channels], dtype=float)
    return kinds, values, starts, ends, counts, ranges, np.array([ch.divisor for ch in channels], dtype=np.int64)


def kernel_coeffs(c: StepCoeffs, batch: int) -> FloatArray:
    """The step coefficients ``c`` as the kernels take them: one row per field of
    :data:`nfgrip_cli.sim.kernels.COEFFS`, each broadcast to ``(batch,)``."""
    from .kernels import COEFFS

    return np.stack([np.broadcast_to(np.asarray(getattr(c, f), dtype=float), (batch,)) for f in COEFFS])


#: up to this many elements of a batch that need the physics steps take them one by one on Python floats
#: (:meth:`Sim._substeps_of`); more, and the batched steps are cheaper
_FEW_PHYSICS_ELEMENTS = 6


def rollout(
    setup: SimSetup | Sequence[SimSetup],
    controller: Controller,
    batch: int | None = None,
    rng: np.random.Generator | Sequence[np.random.Generator] | None = None,
    *,
    macro_steps: bool = True,
    scalar: bool | None = None,
) -> Trace:
    """Run one trial of ``batch`` plants under ``controller`` and record it (a loop over :class:`Sim`).

    ``setup``, ``batch`` and ``rng`` are as for :class:`Sim`; ``macro_steps`` and ``scalar`` are passed to
    it (speed only; the results do not change).
    """
    sim = Sim(setup, batch, rng, macro_steps=macro_steps, scalar=scalar)
    res = sim.reset()
    T, B = sim.n_steps, sim.batch
    if sim._scalar:
        rows: list[tuple[Any, ...]] = []
        volts: list[float] = []
        for _ in range(T):
            rows.append(sim._row)
            res = sim.step(controller(res.signals))
            volts.append(sim._v)  # type: ignore[arg-type]
        data = np.array(rows, dtype=float).T.copy()  # (fields, T)
        rec = {name: data[i : i + 1] for i, name in enumerate(_ROW_FIELDS)}
        rec["voltage_v"] = np.array(volts, dtype=float)[None, :]
        gs = data[len(_ROW_FIELDS) : len(_ROW_FIELDS) + 1].astype(np.int8)
    else:
        # recorded time-major (one contiguous row per sample; writing columns of a (B, T) array
        # strides through memory), handed out as (B, T) transposed views
        cols = {name: np.zeros((T, B)) for name in (*_ROW_FIELDS, "voltage_v")}
        gst = np.zeros((T, B), dtype=np.int8)
        for k in range(T):
            st, rd = res.state, res.readings
            cols["slip_true_mm_s"][k] = slip_reading(ARRAY, st.force_N, st.u_m_s)
            cols["force_true_mn"][k] = st.force_N * 1000.0
            cols["slip_measured_mm_s"][k] = rd["slip"]
            cols["force_measured_mn"][k] = rd["force"]
            cols["accel_measured_m_s2"][k] = rd["acceleration"]
            cols["accel_m_s2"][k] = res.accel_m_s2
            cols["accel_desired_m_s2"][k] = res.accel_desired_m_s2
            cols["slip_position_mm"][k] = st.s_m * 1000.0
            cols["slip_path_mm"][k] = st.slip_path_mm
            cols["finger_travel_mm"][k] = st.x_mm
            gst[k] = res.grip_state
            res = sim.step(controller(res.signals))
            cols["voltage_v"][k] = sim.voltage
        rec = {name: c.T for name, c in cols.items()}  # (B, T) views, column-major
        gs = gst.T
    final = sim.state
    return Trace(
        t_s=sim.sample_times(),
        grip_state=gs,
        end_s=sim.t_s,
        slip_total_mm=final.slip_path_mm.copy(),
        dropped=final.dropped.copy(),
        dropped_at_s=final.dropped_at_s.copy(),
        crushed=final.crushed.copy(),
        crushed_at_s=final.crushed_at_s.copy(),
        **rec,
    )
