"""What a closed-loop trial is made of: :class:`SimSetup` (the numbers of a trial), the controller's
:class:`Action`, the :class:`Reward` protocol, and :func:`combine_setups` (the setups of one batch,
checked and combined into per-element parameters). The step contract itself is :mod:`nfgrip_cli.sim.rollout`'s.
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
from ..plant.disturbances import Pulse, check_accel_points
from ..plant.gripper import FloatArray, GripperParams, ObjectParams, PlantState
from ..plant.sensors import Fault, SensorParams

PLANTS: tuple[str, ...] = ("nfgrip", "mujoco")
"""the plants a trial can run on (:attr:`SimSetup.plant`)"""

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
    plant: str = "nfgrip"
    """the mechanics: ``nfgrip`` (:mod:`nfgrip_cli.plant.gripper`) or ``mujoco``
    (:mod:`nfgrip_cli.plant.mujoco_plant`); the sensors, inputs and outcomes are the simulator's either way"""
    contact: tuple[tuple[str, float], ...] = ()
    """the MuJoCo plant's contact parameters, ``(name, value)`` pairs overriding its shipped values
    (:data:`nfgrip_cli.plant.mujoco_plant.CONTACT_DEFAULTS`; the calibration's search sets them); the nfgrip
    plant ignores them"""

    def __post_init__(self) -> None:
        # accept lists for the sequence fields, store tuples (keeps the setup immutable)
        object.__setattr__(self, "faults", tuple(self.faults))
        object.__setattr__(self, "pulses", tuple(self.pulses))
        object.__setattr__(self, "accel_points", tuple((float(t), float(a)) for t, a in self.accel_points))
        object.__setattr__(self, "contact", tuple(sorted((str(k), float(v)) for k, v in self.contact)))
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
        if self.plant not in PLANTS:
            raise InputError(f"simulation: plant must be one of {', '.join(PLANTS)}, got {self.plant!r}")

    @property
    def substeps(self) -> int:
        """Physics steps per control period."""
        return round(self.control_period_s / self.dt_s)

    @property
    def n_control_steps(self) -> int:
        """Control periods in a trial: ``ceil(duration / control_period)``."""
        return control_steps(self.duration_s, self.control_period_s)


def control_steps(duration_s: float, control_period_s: float) -> int:
    """Control periods in a trial of ``duration_s``: ``ceil(duration / control_period)``, at least 1."""
    return max(1, math.ceil(duration_s / control_period_s - 1e-9))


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


_SHARED = ("duration_s", "control_period_s", "dt_s", "sensors", "plant")
"""the fields every setup of one batch must share"""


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


def combine_setups(
    setups: Sequence[SimSetup], batch: int | None
) -> tuple[tuple[SimSetup, ...], int, GripperParams, ObjectParams]:
    """The setups of one batch checked and combined: ``(one setup per element, batch, gripper, obj)``.

    One setup serves ``batch`` elements (default 1; its parameters may be ``(batch,)`` arrays); several
    give one element each (``batch``, if given, must match) and must share the timing and the sensors.
    The gripper and object parameters are those of every element: a field equal for all stays a float.
    """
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
        return (shared,) * batch, batch, shared.gripper, shared.obj
    return tuple(setups), batch, _stack_params([s.gripper for s in setups]), _stack_params([s.obj for s in setups])
