"""Closed-loop simulation: a stepwise :class:`Sim`; :func:`rollout` loops over it, recording a :class:`Trace`.

Timing. The controller acts every ``control_period_s`` (default 17 ms, the chapter's sampling period);
the plant runs at ``dt_s`` (default 1 ms) inside it, so the control period must be a whole number of
physics steps. At the start of control period ``k`` (time ``t_k = k * n_sub * dt``) the sensors are read
from the plant state at ``t_k``; the controller's voltage is then held (zero-order hold) for the
``n_sub`` physics steps of the period. A trial has ``ceil(duration_s / control_period_s)`` periods, so
it ends at the first period boundary at or after ``duration_s``.

Inputs of each physics step ``[t, t + dt)``: the exact average pulse force over the step and the
acceleration profile at the step's midpoint (the exact average on linear segments of the profile).
The accelerometer reads the profile at ``t_k``.

Speed. A control period in which nothing but the motor can change for any element is advanced by the
plant's exact macro step (:func:`~nfgrip_cli.plant.gripper.advance_period`) instead of its physics steps
(the results agree to rounding, about 1e-12 relative), and a batch of one runs the plant and sensors on
Python floats rather than one-element arrays (:mod:`nfgrip_cli.plant.ops`; the same numbers exactly).

A controller is any callable ``controller(readings) -> voltage`` where ``readings`` maps ``"slip"``
(mm/s), ``"force"`` (mN) and ``"acceleration"`` (m/s^2) to ``(B,)`` arrays and the voltage (V) is a float
or a ``(B,)`` array; it is clipped to the motor limit and must be finite.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import Any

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
    advance,
    advance_period,
    grip_code,
    initial_state,
    prepare,
    slip_reading,
    true_slip_mm_s,
)
from ..plant.ops import ARRAY, SCALAR
from ..plant.sensors import SENSOR_NAMES, Fault, SensorParams, channel, read_channel

Readings = Mapping[str, FloatArray]
Controller = Callable[[Readings], ArrayLike]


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
            raise InputError(
                f"simulation: control_period_s ({self.control_period_s}) must be >= dt_s ({self.dt_s})"
            )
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
    """What the loop sees at the start of a control period.

    ``state`` and ``grip_state`` are built on first access when the simulator runs on Python floats
    (one plant): most loops never look at them.
    """

    __slots__ = ("t_s", "readings", "accel_m_s2", "done", "_state", "_grip", "_raw", "_raw_grip")

    t_s: float
    """time of this sample, s"""
    readings: dict[str, FloatArray]
    """measured ``slip`` (mm/s), ``force`` (mN), ``acceleration`` (m/s^2), each ``(B,)``"""
    accel_m_s2: float
    """true end-effector acceleration at ``t_s``"""
    done: bool
    """the trial's last control period has been simulated (no further ``step``)"""

    def __init__(
        self,
        t_s: float,
        readings: dict[str, FloatArray],
        grip_state: NDArray[np.int8] | None,
        accel_m_s2: float,
        state: PlantState | None,
        done: bool,
        *,
        raw_state: PlantState | None = None,
        raw_grip: int = 0,
    ):
        self.t_s = t_s
        self.readings = readings
        self.accel_m_s2 = accel_m_s2
        self.done = done
        self._state = state
        self._grip = grip_state
        self._raw = raw_state
        self._raw_grip = raw_grip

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


def _array_state(st: PlantState) -> PlantState:
    """A scalar-backend state (Python numbers) as a batch-of-one state of arrays."""
    return PlantState(
        x_mm=np.array([st.x_mm]),
        v_mm_s=np.array([st.v_mm_s]),
        u_m_s=np.array([st.u_m_s]),
        s_m=np.array([st.s_m]),
        slip_path_mm=np.array([st.slip_path_mm]),
        force_N=np.array([st.force_N]),
        dropped=np.array([st.dropped], dtype=bool),
        dropped_at_s=np.array([st.dropped_at_s]),
        crushed=np.array([st.crushed], dtype=bool),
        crushed_at_s=np.array([st.crushed_at_s]),
    )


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


def _scalar_param(x: object) -> object:
    a = np.asarray(x, dtype=float)
    return float(a.item()) if a.size == 1 else a


class Sim:
    """Stepwise closed loop for ``batch`` plants: ``reset()`` then ``step(voltage)`` once per control period.

    ``rng`` (a ``numpy.random.Generator``) drives sensor noise only; default ``default_rng(0)``.

    Speed, without changing the results (both options exist for tests and benchmarks):

    * ``macro_steps``: a control period in which nothing but the motor can change for any element
      (see :func:`~nfgrip_cli.plant.gripper.advance_period`) is advanced in one exact update instead of
      ``substeps`` physics steps; the two agree to rounding (about 1e-15 relative).
    * ``scalar``: run the plant and sensors on Python floats instead of one-element arrays; the
      default ``None`` does so when ``batch == 1``. Both backends give the same numbers.
    """

    def __init__(
        self,
        setup: SimSetup,
        batch: int = 1,
        rng: np.random.Generator | None = None,
        *,
        macro_steps: bool = True,
        scalar: bool | None = None,
    ):
        if batch < 1:
            raise InputError(f"batch size must be >= 1, got {batch}")
        _check_batch(setup, batch)
        self._scalar = batch == 1 if scalar is None else bool(scalar)
        if self._scalar and batch != 1:
            raise InputError(f"the scalar backend simulates one plant, not {batch}")
        self._ops = SCALAR if self._scalar else ARRAY
        self.setup = setup
        self.batch = batch
        n_sub = self.n_sub = setup.substeps
        n_steps = self.n_steps = setup.n_control_steps
        dt = setup.dt_s
        n_phys = n_steps * n_sub
        t0 = np.arange(n_phys + 1) * dt
        fext = pulse_force_interval(setup.pulses, t0[:-1], t0[1:])
        accel = accel_at(setup.accel_points, t0[:-1] + 0.5 * dt)
        # per physics step inputs, precomputed once (exact tiling: step j covers [t0[j], t0[j+1]])
        self._t: list[float] = t0.tolist()
        self._fext: list[float] = fext.tolist()
        self._accel: list[float] = accel.tolist()
        # per control period: sample time and true acceleration there, and the macro step's inputs
        self._t_sample: list[float] = t0[::n_sub].tolist()
        self._a_sample: list[float] = accel_at(setup.accel_points, t0[::n_sub]).tolist()
        self._g_max: list[float] = np.abs(GRAVITY_M_S2 + accel).reshape(n_steps, n_sub).max(axis=1).tolist()
        self._f_max: list[float] = np.abs(fext).reshape(n_steps, n_sub).max(axis=1).tolist()
        self._supported: list[bool] = (t0[n_sub - 1 : n_phys : n_sub] < setup.liftoff_s).tolist()
        g, o = setup.gripper, setup.obj
        self._coeffs = prepare(g, o, dt, scalar=self._scalar)
        self._period = prepare(g, o, n_sub * dt, scalar=self._scalar) if macro_steps and n_sub > 1 else None
        # constants of the observation
        sens, faults = setup.sensors, setup.faults
        self._channels = tuple(channel(sens, faults, name) for name in SENSOR_NAMES)
        thr, warn = g.slip_threshold_mm_s, o.crush_force_n * g.crush_warning_fraction
        if self._scalar:
            thr, warn = _scalar_param(thr), _scalar_param(warn)  # type: ignore[assignment]
        self._slip_threshold = thr
        self._crush_warning = warn
        self._rng = rng if rng is not None else np.random.default_rng(0)
        self.macro_periods = 0
        """control periods advanced by the exact macro step since ``reset``"""
        self._k = 0
        self._state = self._initial()
        self._v: FloatArray | float = 0.0
        self._last: StepResult | None = None
        self._last_readings: tuple[object, ...] | None = None
        self._row: tuple[Any, ...] = ()

    def _initial(self) -> PlantState:
        st = initial_state(self.batch)
        return _scalar_state(st) if self._scalar else st

    # --- read-only views
    @property
    def state(self) -> PlantState:
        """True plant state now (fields ``(B,)``)."""
        return _array_state(self._state) if self._scalar else self._state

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
    def reset(self, rng: np.random.Generator | None = None) -> StepResult:
        """Back to the initial state (fingers open, object supported); returns the first sample."""
        if rng is not None:
            self._rng = rng
        self._k = 0
        self.macro_periods = 0
        self._state = self._initial()
        self._v = 0.0 if self._scalar else np.zeros(self.batch)
        self._last_readings = None
        self._last = self._observe()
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

    def step(self, voltage: ArrayLike) -> StepResult:
        """Hold ``voltage`` (V, float or ``(B,)``) for one control period; returns the next sample."""
        if self._last is None:
            raise RuntimeError("Sim.reset() has not been called")
        if self.done:
            raise RuntimeError("the trial is over; call Sim.reset()")
        v = self._v = self._voltage_in(voltage)
        k = self._k
        state = self._state
        nxt = None
        if self._period is not None:
            nxt = advance_period(self._period, state, v, self._g_max[k], self._f_max[k], self._supported[k])
        if nxt is None:
            coeffs, lift = self._coeffs, self.setup.liftoff_s
            ts, fext, acc = self._t, self._fext, self._accel
            j0 = k * self.n_sub
            for j in range(j0, j0 + self.n_sub):
                state = advance(coeffs, state, v, acc[j], fext[j], ts[j], liftoff_s=lift)
        else:
            state = nxt
            self.macro_periods += 1
        self._state = state
        self._k = k + 1
        self._last = self._observe()
        return self._last

    def _observe(self) -> StepResult:
        o, k, st = self._ops, self._k, self._state
        t, a = self._t_sample[k], self._a_sample[k]
        force, u = st.force_N, st.u_m_s
        slip_true = slip_reading(o, force, u)
        force_true = force * 1000.0
        accel = a if self._scalar else np.full(self.batch, a)
        rng, last = self._rng, self._last_readings
        ch_slip, ch_force, ch_accel = self._channels
        r_slip = read_channel(o, ch_slip, slip_true, t, rng, None if last is None else last[0])
        r_force = read_channel(o, ch_force, force_true, t, rng, None if last is None else last[1])
        r_accel = read_channel(o, ch_accel, accel, t, rng, None if last is None else last[2])
        self._last_readings = (r_slip, r_force, r_accel)
        code = grip_code(o, force, u, st.dropped, self._slip_threshold, self._crush_warning)
        done = k >= self.n_steps
        if self._scalar:
            arr = np.array((r_slip, r_force, r_accel))
            readings = {"slip": arr[0:1], "force": arr[1:2], "acceleration": arr[2:3]}
            # what rollout records for this sample, in the order of _ROW_FIELDS
            self._row = (slip_true, r_slip, force_true, r_force, a, r_accel)
            self._row += (st.s_m * 1000.0, st.slip_path_mm, st.x_mm, code)
            return StepResult(t, readings, None, a, None, done, raw_state=st, raw_grip=code)
        readings = {"slip": r_slip, "force": r_force, "acceleration": r_accel}
        return StepResult(t, readings, np.asarray(code, dtype=np.int8), a, st, done)


_ROW_FIELDS = (
    "slip_true_mm_s",
    "slip_measured_mm_s",
    "force_true_mn",
    "force_measured_mn",
    "accel_m_s2",
    "accel_measured_m_s2",
    "slip_position_mm",
    "slip_path_mm",
    "finger_travel_mm",
)


@dataclass(frozen=True, eq=False)
class Trace:
    """A recorded trial: ``t_s`` has shape ``(T,)`` (control samples), signals ``(B, T)``, outcomes ``(B,)``.

    Column ``k`` holds the plant and sensors at ``t_s[k]`` and the voltage held over
    ``[t_s[k], t_s[k] + control_period_s)``.
    """

    t_s: FloatArray
    slip_true_mm_s: FloatArray
    slip_measured_mm_s: FloatArray
    force_true_mn: FloatArray
    force_measured_mn: FloatArray
    voltage_v: FloatArray
    accel_m_s2: FloatArray
    accel_measured_m_s2: FloatArray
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


def rollout(
    setup: SimSetup,
    controller: Controller,
    batch: int = 1,
    rng: np.random.Generator | None = None,
    *,
    macro_steps: bool = True,
    scalar: bool | None = None,
) -> Trace:
    """Run one trial of ``batch`` plants under ``controller`` and record it (a loop over :class:`Sim`).

    ``macro_steps`` and ``scalar`` are passed to :class:`Sim` (speed only; the results do not change).
    """
    sim = Sim(setup, batch, rng, macro_steps=macro_steps, scalar=scalar)
    res = sim.reset()
    T, B = sim.n_steps, batch
    if sim._scalar:
        rows: list[tuple[Any, ...]] = []
        volts: list[float] = []
        for _ in range(T):
            rows.append(sim._row)
            res = sim.step(controller(res.readings))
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
            cols["slip_true_mm_s"][k] = true_slip_mm_s(st)
            cols["force_true_mn"][k] = st.force_N * 1000.0
            cols["slip_measured_mm_s"][k] = rd["slip"]
            cols["force_measured_mn"][k] = rd["force"]
            cols["accel_measured_m_s2"][k] = rd["acceleration"]
            cols["accel_m_s2"][k] = res.accel_m_s2
            cols["slip_position_mm"][k] = st.s_m * 1000.0
            cols["slip_path_mm"][k] = st.slip_path_mm
            cols["finger_travel_mm"][k] = st.x_mm
            gst[k] = res.grip_state
            res = sim.step(controller(rd))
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
