"""Closed-loop simulation: the step contract (:class:`Sim`), :func:`rollout` looping over it into a :class:`Trace`.

The step contract
-----------------
One control period is one ``Sim.step(action)``. An action (:class:`Action`, or just a voltage) is the
motor voltage held over the period and, optionally, the arm command: an acceleration limit ``|a_max|``
(m/s^2) with which the arm follows the scenario's desired acceleration ``a_d`` as
``a = min(|a_max|, |a_d|) sgn(a_d)`` (Section 5.6.4's limiter; without a limit the arm follows ``a_d``).
The scenario supplies ``a_d``; a controller passes it on or limits it.

What follows a step is computed by separate pure functions of (state, action, next state), in the
manner of Gymnasium's ``phys2d`` environments, so that every reader uses the same definitions:

* :func:`observe` — the sensor readings (through faults, range and resolution, see
  :mod:`nfgrip_cli.plant.sensors`);
* :func:`nfgrip_cli.plant.gripper.grip_code` — the MDP grip state;
* :func:`terminated` — the object is dropped or crushed (the episode is over for that element; in a
  batch the plant keeps running, the outcome is latched); ``truncated`` — the scenario's time is up;
* a reward (:class:`Reward`, optional): any function of (state, action, next state) and the readings.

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
exactly).

A controller is any callable ``controller(signals) -> action``; ``signals`` maps the loop signals of
:data:`~nfgrip_cli.sim.signals.LOOP_SIGNALS` (``slip`` mm/s, ``force`` mN, ``acceleration`` m/s^2 as
measured, the ``voltage`` applied over the last period, V, and the ``desired_acceleration``, m/s^2) to
``(B,)`` arrays; the action is a voltage (V, a float or ``(B,)`` array; clipped to the motor limit, must
be finite) or an :class:`Action`. Picklable controllers (frozen dataclasses) live in
:mod:`nfgrip_cli.sim.controllers`.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any, Protocol

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..errors import InputError
from ..plant.disturbances import Pulse, accel_at, check_accel_points, pulse_force_interval
from ..plant.gripper import (
    GRAVITY_M_S2,
    BoolArray,
    FloatArray,
    GripperParams,
    ObjectParams,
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
from ..plant.ops import ARRAY, SCALAR, Ops
from ..plant.sensors import SENSOR_NAMES, Channel, Fault, SensorParams, channel, n_noise, read_channel
from .signals import TRACE_SIGNALS

Readings = Mapping[str, FloatArray]
Signals = Mapping[str, FloatArray]


@dataclass(frozen=True, slots=True)
class Action:
    """What a controller commands for one control period.

    ``voltage_v``: motor voltage, V (float or ``(B,)``), clipped to the motor limit.
    ``accel_limit_m_s2``: the arm command, ``|a_max|`` in m/s^2 (float or ``(B,)``, >= 0): the arm
    follows ``a = min(|a_max|, |a_d|) sgn(a_d)`` during the period; ``None`` (or inf) passes ``a_d`` on.
    """

    voltage_v: ArrayLike
    accel_limit_m_s2: ArrayLike | None = None


Controller = Callable[[Signals], "Action | ArrayLike"]


class Reward(Protocol):
    """A reward: a function of (state, action, next state) and what the sensors read, one value per element.

    ``reset(batch)`` is called by :meth:`Sim.reset` (a reward may keep a memory, e.g. time in a state);
    ``__call__`` after every step with the true states before and after, the voltage applied, the readings
    after the step and the grip-state codes after it; it returns a ``(B,)`` array.

    A reward may also define ``scalar(next_state, slip_mm_s, force_mn) -> float``: the same value for a
    batch of one, from the state after the step (Python numbers) and the slip and force readings. The
    scalar backend calls it instead of ``__call__`` when it exists (no arrays are built for the step).
    """

    def reset(self, batch: int) -> None: ...

    def __call__(
        self, state: PlantState, voltage: FloatArray, next_state: PlantState, readings: Readings, grip: NDArray[np.int8]
    ) -> FloatArray: ...


@dataclass(frozen=True)
class SimSetup:
    """Everything numeric a trial needs (times in s)."""

    duration_s: float = 10.0
    control_period_s: float = 0.017
    dt_s: float = 0.001
    gripper: GripperParams = field(default_factory=GripperParams)
    obj: ObjectParams = field(default_factory=ObjectParams)
    sensors: SensorParams = field(default_factory=SensorParams)
    faults: tuple[Fault, ...] = ()
    pulses: tuple[Pulse, ...] = ()
    accel_points: tuple[tuple[float, float], ...] = ()
    """piecewise-linear end-effector acceleration ``(t_s, a_m_s2)``, 0 outside (see plant.disturbances)"""
    liftoff_s: float = 1.0
    """the object rests on its support (cannot slip) until this time"""
    seed: int = 0
    """the scenario's own seed: a run's random streams are keyed by (run seed, this seed)"""

    def __post_init__(self) -> None:
        # accept lists for the sequence fields, store tuples (keeps the setup immutable)
        object.__setattr__(self, "faults", tuple(self.faults))
        object.__setattr__(self, "pulses", tuple(self.pulses))
        object.__setattr__(self, "accel_points", tuple((float(t), float(a)) for t, a in self.accel_points))
        if not self.duration_s > 0:
            raise InputError(f"simulation: duration_s must be > 0, got {self.duration_s}")
        if not self.dt_s > 0:
            raise InputError(f"simulation: dt_s must be > 0, got {self.dt_s}")
        if not self.control_period_s >= self.dt_s:
            raise InputError(f"simulation: control_period_s ({self.control_period_s}) must be >= dt_s ({self.dt_s})")
        ratio = self.control_period_s / self.dt_s
        if abs(ratio - round(ratio)) > 1e-6 * ratio:
            raise InputError(
                f"simulation: control_period_s ({self.control_period_s}) must be a whole number of "
                f"physics steps dt_s ({self.dt_s})"
            )
        check_accel_points(self.accel_points)

    @property
    def substeps(self) -> int:
        """Physics steps per control period."""
        return round(self.control_period_s / self.dt_s)

    @property
    def n_control_steps(self) -> int:
        """Control periods in a trial: ``ceil(duration / control_period)``."""
        return max(1, math.ceil(self.duration_s / self.control_period_s - 1e-9))


class StepResult:
    """What the loop sees at the start of a control period (after ``reset`` or a ``step``).

    ``state``, ``grip_state`` and ``terminated`` are built on first access when the simulator runs on
    Python floats (one plant): most loops never look at them.
    """

    __slots__ = (
        "t_s",
        "_readings",
        "_signals",
        "_values",
        "accel_m_s2",
        "accel_desired_m_s2",
        "truncated",
        "reward",
        "_state",
        "_grip",
        "_raw",
        "_raw_grip",
    )

    t_s: float
    """time of this sample, s"""
    accel_m_s2: float | FloatArray
    """true end-effector acceleration at ``t_s`` (a float when every element shares it, else ``(B,)``)"""
    accel_desired_m_s2: float | FloatArray
    """the desired acceleration a_d at ``t_s`` (float or ``(B,)``)"""
    truncated: bool
    """the trial's last control period has been simulated (time is up; no further ``step``)"""
    reward: FloatArray | None
    """the reward of the step that led here (``(B,)``), or None (after ``reset``, or without a reward)"""

    def __init__(
        self,
        t_s: float,
        readings: dict[str, FloatArray] | None,
        signals: dict[str, FloatArray] | None,
        grip_state: NDArray[np.int8] | None,
        accel_m_s2: float | FloatArray,
        accel_desired_m_s2: float | FloatArray,
        state: PlantState | None,
        truncated: bool,
        reward: FloatArray | None = None,
        *,
        raw_state: PlantState | None = None,
        raw_grip: int = 0,
        values: tuple[Any, ...] | None = None,
    ):
        self.t_s = t_s
        self._readings = readings
        self._signals = signals
        self._values = values
        self.accel_m_s2 = accel_m_s2
        self.accel_desired_m_s2 = accel_desired_m_s2
        self.truncated = truncated
        self.reward = reward
        self._state = state
        self._grip = grip_state
        self._raw = raw_state
        self._raw_grip = raw_grip

    @property
    def readings(self) -> dict[str, FloatArray]:
        """measured ``slip`` (mm/s), ``force`` (mN), ``acceleration`` (m/s^2), each ``(B,)``"""
        if self._readings is None:
            self._build_signals()
        assert self._readings is not None
        return self._readings

    @property
    def signals(self) -> dict[str, FloatArray]:
        """what a controller may read: the readings plus ``voltage`` and ``desired_acceleration`` (``(B,)``)"""
        if self._signals is None:
            self._build_signals()
        assert self._signals is not None
        return self._signals

    def _build_signals(self) -> None:
        """The dictionaries of a one-plant sample from its :data:`SIGNAL_ROW` values (on first access)."""
        assert self._values is not None
        arr = np.array(self._values)
        self._readings = {"slip": arr[0:1], "force": arr[1:2], "acceleration": arr[2:3]}
        self._signals = {**self._readings, "voltage": arr[3:4], "desired_acceleration": arr[4:5]}

    @property
    def done(self) -> bool:
        """Same as :attr:`truncated`: time is up (kept for loops written against the first contract)."""
        return self.truncated

    @property
    def state(self) -> PlantState:
        """True plant state at ``t_s`` (fields ``(B,)``)."""
        if self._state is None:
            assert self._raw is not None
            self._state = _array_state(self._raw)
        return self._state

    @property
    def grip_state(self) -> NDArray[np.int8]:
        """True MDP grip state per element (0 not_touching, 1 slipping, 2 crushing, 3 OK)."""
        if self._grip is None:
            self._grip = np.array([self._raw_grip], dtype=np.int8)
        return self._grip

    @property
    def terminated(self) -> BoolArray:
        """Per element: the object has been dropped or crushed (see :func:`terminated`)."""
        return terminated(self.state)


# ----------------------------------------------------------------------------- pure functions


def terminated(state: PlantState) -> Any:
    """The episode is over for an element: its object was dropped or crushed (latched outcomes)."""
    return state.dropped | state.crushed


SensorGroups = tuple[tuple[NDArray[np.intp] | None, Channel], ...]
"""one sensor's channels: ``(element indices or None for all, channel with those elements' faults)``"""


def observe_sensor(o: Ops, groups: SensorGroups, x: Any, t: float, noise: Sequence[Any], last: Any) -> Any:
    """One sensor's reading of the true values ``x`` at ``t`` for every element (its own faults each).

    ``noise[g]`` is group ``g``'s pre-drawn noise for this reading (rows: the channel's noise faults), or
    None when the group has none; ``last`` is the previous reading (for ``stuck`` faults).
    """
    if len(groups) == 1 and groups[0][0] is None:
        return read_channel(o, groups[0][1], x, t, noise[0], last)
    out = np.empty(np.shape(x))
    for (idx, ch), z in zip(groups, noise, strict=True):
        out[idx] = read_channel(ARRAY, ch, x[idx], t, z, None if last is None else last[idx])
    return out


def true_slip(o: Ops, mode: str, state: PlantState | None, next_state: PlantState, period_s: float) -> Any:
    """What the slip sensor measures before faults, range and resolution (mm/s).

    ``encoder``: the slip distance over the period, ``(path' - path) / period`` (0 for the first sample);
    ``instant``: ``|u|`` of the state after the step (0 without contact).
    """
    if mode == "instant":
        return slip_reading(o, next_state.force_N, next_state.u_m_s)
    if state is None:
        return o.full_like(next_state.slip_path_mm, 0.0)
    return (next_state.slip_path_mm - state.slip_path_mm) / period_s


def observe(
    o: Ops,
    sensors: tuple[SensorGroups, SensorGroups, SensorGroups],
    slip_mm_s: Any,
    next_state: PlantState,
    accel_m_s2: Any,
    t: float,
    noise: tuple[Sequence[Any], Sequence[Any], Sequence[Any]],
    last: tuple[Any, Any, Any] | None,
) -> tuple[Any, Any, Any]:
    """Sensor readings (slip mm/s, force mN, acceleration m/s^2) after a step, at ``t``.

    ``slip_mm_s`` is what the slip sensor measures (:func:`true_slip`), the force sensor reads the finger
    normal force of ``next_state``, the accelerometer the arm's acceleration ``accel_m_s2``.
    """
    prev = (None, None, None) if last is None else last
    return (
        observe_sensor(o, sensors[0], slip_mm_s, t, noise[0], prev[0]),
        observe_sensor(o, sensors[1], next_state.force_N * 1000.0, t, noise[1], prev[1]),
        observe_sensor(o, sensors[2], accel_m_s2, t, noise[2], prev[2]),
    )


# ----------------------------------------------------------------------------- batch assembly


def _array_state(st: PlantState) -> PlantState:
    """A scalar-backend state (Python numbers) as a batch-of-one state of arrays.

    The fields are one-element views of two arrays (one of floats, one of flags): two numpy calls instead
    of ten, for a state built every step for the reward. Like every state, treat it as immutable.
    """
    f = np.array((st.x_mm, st.v_mm_s, st.u_m_s, st.s_m, st.slip_path_mm, st.force_N, st.dropped_at_s, st.crushed_at_s))
    b = np.array((st.dropped, st.crushed), dtype=bool)
    return PlantState(f[0:1], f[1:2], f[2:3], f[3:4], f[4:5], f[5:6], b[0:1], f[6:7], b[1:2], f[7:8])


def _scalar_state(st: PlantState) -> PlantState:
    """A batch-of-one state of arrays as Python numbers (the scalar backend's state)."""
    return PlantState(*(getattr(st, f).item() for f in PlantState.__slots__))


def _check_batch(setup: SimSetup, batch: int) -> None:
    """Per-element parameter arrays must broadcast to ``(batch,)``."""
    for part in (setup.gripper, setup.obj):
        for f in dataclasses.fields(part):
            shape = np.shape(getattr(part, f.name))
            if shape not in ((), (1,), (batch,)):
                raise InputError(
                    f"{type(part).__name__}.{f.name} has shape {shape}; per-element parameters need "
                    f"shape ({batch},) for batch size {batch}"
                )


_SHARED = ("duration_s", "control_period_s", "dt_s", "sensors")


def _stack_params(parts: Sequence[Any]) -> Any:
    """One parameter dataclass from one per element: a field equal for all stays a float, else ``(B,)``."""
    changes: dict[str, Any] = {}
    for f in dataclasses.fields(parts[0]):
        values = [getattr(p, f.name) for p in parts]
        if any(np.ndim(v) != 0 for v in values):
            raise InputError(
                f"{type(parts[0]).__name__}.{f.name}: with one setup per element, every parameter must be one number"
            )
        if any(v != values[0] for v in values):
            if f.name == "voltage_limit_v":
                raise InputError("setups in one batch must share gripper.voltage_limit_v")
            changes[f.name] = np.array(values, dtype=float)
    return dataclasses.replace(parts[0], **changes) if changes else parts[0]


def _unique(keys: Sequence[Any]) -> tuple[list[Any], NDArray[np.intp]]:
    """The distinct keys in first-seen order and each element's index into them."""
    index: dict[Any, int] = {}
    inv = np.array([index.setdefault(k, len(index)) for k in keys], dtype=np.intp)
    return list(index), inv


def _per_element(columns: list[FloatArray], inv: NDArray[np.intp]) -> FloatArray:
    """Per-unique columns (each ``(n,)``) as an ``(n, B)`` array of the elements' values."""
    return np.ascontiguousarray(np.stack(columns, axis=1)[:, inv])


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
        setups = (setup,) if isinstance(setup, SimSetup) else tuple(setup)
        if not setups:
            raise InputError("Sim needs at least one setup")
        if batch is None:
            batch = len(setups)
        if batch < 1:
            raise InputError(f"batch size must be >= 1, got {batch}")
        if len(setups) > 1 and batch != len(setups):
            raise InputError(f"{len(setups)} setups given for a batch of {batch}: give one per element")
        shared = setups[0]
        for s in setups[1:]:
            for name in _SHARED:
                if getattr(s, name) != getattr(shared, name):
                    raise InputError(
                        f"setups in one batch must share {name} ({getattr(shared, name)!r} != {getattr(s, name)!r})"
                    )
        if len(setups) == 1:
            _check_batch(shared, batch)
            gripper, obj = shared.gripper, shared.obj
            setups = setups * batch
        else:
            gripper = _stack_params([s.gripper for s in setups])
            obj = _stack_params([s.obj for s in setups])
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
        n_sub = self.n_sub = shared.substeps
        n_steps = self.n_steps = shared.n_control_steps
        dt = shared.dt_s
        n_phys = n_steps * n_sub
        t0 = np.arange(n_phys + 1) * dt
        mid = t0[:-1] + 0.5 * dt
        self._t: list[float] = t0.tolist()
        self._t_sample: list[float] = t0[::n_sub].tolist()
        self._last_starts = t0[n_sub - 1 : n_phys : n_sub]
        self._lift_setup = np.array([s.liftoff_s for s in setups])
        self._liftoff: Any = None
        self._supported: Any = None
        self._set_liftoff(self._lift_setup)
        # per physics step inputs, precomputed once per distinct pulse train / profile
        # (exact tiling: step j covers [t0[j], t0[j+1]])
        pulses, inv_p = _unique([s.pulses for s in setups])
        profiles, inv_a = _unique([s.accel_points for s in setups])
        fext_u = [pulse_force_interval(p, t0[:-1], t0[1:]) for p in pulses]
        acc_u = [accel_at(pts, mid) for pts in profiles]
        samp_u = [accel_at(pts, t0[::n_sub]) for pts in profiles]
        gmax_u = [np.abs(GRAVITY_M_S2 + a).reshape(n_steps, n_sub).max(axis=1) for a in acc_u]
        fmax_u = [np.abs(f).reshape(n_steps, n_sub).max(axis=1) for f in fext_u]
        self._shared_pulses = len(pulses) == 1
        self._shared_profile = len(profiles) == 1
        self._fext: Any = fext_u[0].tolist() if self._shared_pulses else _per_element(fext_u, inv_p)
        self._f_max: Any = fmax_u[0].tolist() if self._shared_pulses else _per_element(fmax_u, inv_p)
        self._accel: Any = acc_u[0].tolist() if self._shared_profile else _per_element(acc_u, inv_a)
        self._g_max: Any = gmax_u[0].tolist() if self._shared_profile else _per_element(gmax_u, inv_a)
        self._a_sample: Any = samp_u[0].tolist() if self._shared_profile else _per_element(samp_u, inv_a)
        self._period_s = n_sub * dt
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
        # sensors: one channel per distinct fault list (elements that share faults share a channel)
        fault_sets, inv_f = _unique([s.faults for s in setups])
        groups: list[list[tuple[NDArray[np.intp] | None, Channel]]] = [[], [], []]
        for u, faults in enumerate(fault_sets):
            idx = None if len(fault_sets) == 1 else np.nonzero(inv_f == u)[0]
            for i, name in enumerate(SENSOR_NAMES):
                groups[i].append((idx, channel(shared.sensors, faults, name)))
        self._sensors = (tuple(groups[0]), tuple(groups[1]), tuple(groups[2]))
        self._fault_sets, self._fault_idx = fault_sets, inv_f
        self._needs_noise = any(f.kind == "noise" for fs in fault_sets for f in fs)
        self._rngs = self._generators(rng)
        thr, warn = gripper.slip_threshold_mm_s, obj.crush_force_n * gripper.crush_warning_fraction
        if self._scalar:
            thr, warn = param_float(thr, "slip_threshold_mm_s"), param_float(warn, "crush warning")
        self._slip_threshold = thr
        self._crush_warning = warn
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
            self._state = self._prev = _scalar_state(fresh)
            self._v = 0.0
        else:
            self._state = merge_states(m, fresh, self._state)
            self._prev = None if self._prev is None else merge_states(m, fresh, self._prev)
            self._v = np.where(m, 0.0, self._v)
        self._last = self._observe(self._prev)
        return self._last

    def _initial(self) -> PlantState:
        st = initial_state(self.batch)
        return _scalar_state(st) if self._scalar else st

    # --- read-only views
    @property
    def state(self) -> PlantState:
        """True plant state now (fields ``(B,)``)."""
        return _array_state(self._state) if self._scalar else self._state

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
            self._state = _scalar_state(st) if self._scalar else st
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
        nxt, ok = (None, False)
        if self._period is not None:
            nxt, ok = advance_period_where(self._period, prev, v, g_max, self._f_max[k], self._supported[k])
        o = self._ops
        if nxt is not None and o.all(ok):
            state = nxt
            self.macro_periods += 1
            self.macro_element_periods += self.batch
        elif (
            nxt is not None
            and self._one_coeffs is not None
            and 0 < (n_bad := self.batch - int(np.count_nonzero(ok))) <= _FEW_PHYSICS_ELEMENTS
        ):
            state = self._substeps_of(prev, nxt, ok, v, acc, offset, j0)  # type: ignore[arg-type]
            self.macro_element_periods += self.batch - n_bad
        else:
            coeffs, lift = self._coeffs, self._liftoff
            ts, fext = self._t, self._fext
            state = prev
            for j in range(j0, j0 + self.n_sub):
                state = advance(coeffs, state, v, acc[j - offset], fext[j], ts[j], liftoff_s=lift)
            if nxt is not None and o.any(ok):
                state = merge_states(ok, nxt, state)  # type: ignore[arg-type]  # a mask on the array backend
                self.macro_element_periods += int(np.count_nonzero(ok))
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
                    before = cached[1] if cached is not None and cached[0] is prev else _array_state(prev)
                    after = _array_state(st)
                    self._reward_states = (st, after)
                    out.reward = self._reward(before, self.voltage, after, out.readings, grip)
            return out
        readings = {"slip": r_slip, "force": r_force, "acceleration": r_accel}
        volts = self._v if isinstance(self._v, np.ndarray) else np.full(self.batch, self._v)
        desired = np.broadcast_to(np.asarray(a_d, dtype=float), (self.batch,))
        signals = {**readings, "voltage": volts, "desired_acceleration": desired}
        grip = np.asarray(code, dtype=np.int8)
        reward = None
        if self._reward is not None and prev is not None:
            reward = self._reward(prev, volts, st, readings, grip)
        return StepResult(t, readings, signals, grip, a, a_d, st, truncated, reward)


SIGNAL_ROW = ("slip", "force", "acceleration", "voltage", "desired_acceleration")
"""the order of :attr:`Sim.signal_row`"""
_ROW_FIELDS = tuple(s.attr for s in TRACE_SIGNALS if s.attr != "voltage_v")
#: up to this many elements of a batch that need the physics steps take them one by one on Python floats
#: (:meth:`Sim._substeps_of`); more, and the batched steps are cheaper
_FEW_PHYSICS_ELEMENTS = 6


@dataclass(frozen=True, eq=False)
class Trace:
    """A recorded trial: ``t_s`` has shape ``(T,)`` (control samples), signals ``(B, T)``, outcomes ``(B,)``.

    Column ``k`` holds the plant and sensors at ``t_s[k]`` and the voltage held over
    ``[t_s[k], t_s[k] + control_period_s)``. The signals are those of
    :data:`~nfgrip_cli.sim.signals.TRACE_SIGNALS` (names, units, meanings).
    """

    t_s: FloatArray
    slip_true_mm_s: FloatArray
    slip_measured_mm_s: FloatArray
    force_true_mn: FloatArray
    force_measured_mn: FloatArray
    voltage_v: FloatArray
    accel_m_s2: FloatArray
    accel_measured_m_s2: FloatArray
    accel_desired_m_s2: FloatArray
    grip_state: NDArray[np.int8]
    slip_position_mm: FloatArray
    """object displacement relative to the fingers, mm, positive down"""
    slip_path_mm: FloatArray
    """accumulated slip distance ``sum |ds|`` up to ``t_s[k]``, mm"""
    finger_travel_mm: FloatArray
    # outcomes at the end of the trial (t = T * control period)
    end_s: float
    slip_total_mm: FloatArray
    dropped: BoolArray
    dropped_at_s: FloatArray
    crushed: BoolArray
    crushed_at_s: FloatArray

    @property
    def batch(self) -> int:
        return int(self.voltage_v.shape[0])

    def select(self, idx: ArrayLike) -> Trace:
        """The trace of the elements ``idx`` (an index array or slice), in that order."""
        changes = {
            f.name: getattr(self, f.name)[idx] for f in dataclasses.fields(self) if f.name not in ("t_s", "end_s")
        }
        return dataclasses.replace(self, **changes)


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
