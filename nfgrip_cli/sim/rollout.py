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

A controller is any callable ``controller(readings) -> voltage`` where ``readings`` maps ``"slip"``
(mm/s), ``"force"`` (mN) and ``"acceleration"`` (m/s^2) to ``(B,)`` arrays and the voltage (V) is a float
or a ``(B,)`` array; it is clipped to the motor limit and must be finite.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..errors import InputError
from ..plant.disturbances import Pulse, accel_at, check_accel_points, pulse_force_interval
from ..plant.gripper import (
    BoolArray,
    FloatArray,
    GripperParams,
    ObjectParams,
    PlantState,
    advance,
    grip_state,
    initial_state,
    prepare,
    true_force_mn,
    true_slip_mm_s,
)
from ..plant.sensors import Fault, SensorParams, measure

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


@dataclass(frozen=True, eq=False)
class StepResult:
    """What the loop sees at the start of a control period."""

    t_s: float
    """time of this sample, s"""
    readings: dict[str, FloatArray]
    """measured ``slip`` (mm/s), ``force`` (mN), ``acceleration`` (m/s^2), each ``(B,)``"""
    grip_state: NDArray[np.int8]
    """true MDP grip state per element (0 not_touching, 1 slipping, 2 crushing, 3 OK)"""
    accel_m_s2: float
    """true end-effector acceleration at ``t_s``"""
    state: PlantState
    """true plant state at ``t_s``"""
    done: bool
    """the trial's last control period has been simulated (no further ``step``)"""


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


class Sim:
    """Stepwise closed loop for ``batch`` plants: ``reset()`` then ``step(voltage)`` once per control period.

    ``rng`` (a ``numpy.random.Generator``) drives sensor noise only; default ``default_rng(0)``.
    """

    def __init__(self, setup: SimSetup, batch: int = 1, rng: np.random.Generator | None = None):
        if batch < 1:
            raise InputError(f"batch size must be >= 1, got {batch}")
        _check_batch(setup, batch)
        self.setup = setup
        self.batch = batch
        self.n_sub = setup.substeps
        self.n_steps = setup.n_control_steps
        dt = setup.dt_s
        n_phys = self.n_steps * self.n_sub
        t0 = np.arange(n_phys + 1) * dt
        # per physics step inputs, precomputed once (exact tiling: step j covers [t0[j], t0[j+1]])
        self._t: list[float] = t0.tolist()
        self._fext: list[float] = pulse_force_interval(setup.pulses, t0[:-1], t0[1:]).tolist()
        self._accel: list[float] = accel_at(setup.accel_points, t0[:-1] + 0.5 * dt).tolist()
        self._coeffs = prepare(setup.gripper, setup.obj, dt)
        self._rng = rng if rng is not None else np.random.default_rng(0)
        self._k = 0
        self._state = initial_state(batch)
        self._voltage = np.zeros(batch)
        self._last: StepResult | None = None

    # --- read-only views
    @property
    def state(self) -> PlantState:
        return self._state

    @property
    def k(self) -> int:
        """Index of the current control period (number of ``step`` calls since ``reset``)."""
        return self._k

    @property
    def t_s(self) -> float:
        return self._t[self._k * self.n_sub]

    @property
    def voltage(self) -> FloatArray:
        """Voltage (V, after clipping) applied during the last ``step``."""
        return self._voltage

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
        return np.asarray(self._t[: self.n_steps * self.n_sub : self.n_sub], dtype=float)

    # --- loop
    def reset(self, rng: np.random.Generator | None = None) -> StepResult:
        """Back to the initial state (fingers open, object supported); returns the first sample."""
        if rng is not None:
            self._rng = rng
        self._k = 0
        self._state = initial_state(self.batch)
        self._voltage = np.zeros(self.batch)
        self._last = self._observe(None)
        return self._last

    def step(self, voltage: ArrayLike) -> StepResult:
        """Hold ``voltage`` (V, float or ``(B,)``) for one control period; returns the next sample."""
        if self._last is None:
            raise RuntimeError("Sim.reset() has not been called")
        if self.done:
            raise RuntimeError("the trial is over; call Sim.reset()")
        s = self.setup
        lim = s.gripper.voltage_limit_v
        v = np.asarray(voltage, dtype=float)
        if not np.isfinite(v).all():
            raise ValueError(f"controller returned a non-finite voltage: {v}")
        v = np.minimum(np.maximum(np.broadcast_to(v, (self.batch,)), -lim), lim)
        self._voltage = v
        state = self._state
        coeffs, lift = self._coeffs, s.liftoff_s
        ts, fext, acc = self._t, self._fext, self._accel
        j0 = self._k * self.n_sub
        for j in range(j0, j0 + self.n_sub):
            state = advance(coeffs, state, v, acc[j], fext[j], ts[j], liftoff_s=lift)
        self._state = state
        self._k += 1
        self._last = self._observe(self._last.readings)
        return self._last

    def _observe(self, last_readings: Mapping[str, FloatArray] | None) -> StepResult:
        s = self.setup
        t = self.t_s
        a = float(accel_at(s.accel_points, t))
        st = self._state
        readings = measure(
            s.sensors,
            s.faults,
            true_slip_mm_s(st),
            true_force_mn(st),
            np.full(self.batch, a),
            t,
            self._rng,
            last_readings,
        )
        return StepResult(
            t_s=t,
            readings=readings,
            grip_state=grip_state(s.gripper, s.obj, st),
            accel_m_s2=a,
            state=st,
            done=self.done,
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
) -> Trace:
    """Run one trial of ``batch`` plants under ``controller`` and record it (a loop over :class:`Sim`)."""
    sim = Sim(setup, batch, rng)
    res = sim.reset()
    T, B = sim.n_steps, batch
    rec = {
        name: np.zeros((B, T))
        for name in (
            "slip_true_mm_s",
            "slip_measured_mm_s",
            "force_true_mn",
            "force_measured_mn",
            "voltage_v",
            "accel_m_s2",
            "accel_measured_m_s2",
            "slip_position_mm",
            "slip_path_mm",
            "finger_travel_mm",
        )
    }
    gs = np.zeros((B, T), dtype=np.int8)
    for k in range(T):
        st, rd = res.state, res.readings
        rec["slip_true_mm_s"][:, k] = true_slip_mm_s(st)
        rec["force_true_mn"][:, k] = st.force_N * 1000.0
        rec["slip_measured_mm_s"][:, k] = rd["slip"]
        rec["force_measured_mn"][:, k] = rd["force"]
        rec["accel_measured_m_s2"][:, k] = rd["acceleration"]
        rec["accel_m_s2"][:, k] = res.accel_m_s2
        rec["slip_position_mm"][:, k] = st.s_m * 1000.0
        rec["slip_path_mm"][:, k] = st.slip_path_mm
        rec["finger_travel_mm"][:, k] = st.x_mm
        gs[:, k] = res.grip_state
        res = sim.step(controller(rd))
        rec["voltage_v"][:, k] = sim.voltage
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
