"""``kind: scenario`` — one closed-loop trial: object, gripper, sensors, disturbances, faults, duration.

Every field has a default (the chapter's figures where it gives them, documented choices elsewhere),
so a scenario file states only what differs.  Units are in the field names.
"""

from __future__ import annotations

import math
from typing import Annotated, Literal

from pydantic import Field

from ..errors import Problem
from ..plant.gripper import GripperParams, ObjectParams
from ..plant.mujoco_plant import MAX_DT_S as MUJOCO_MAX_DT_S
from ..plant.mujoco_plant import max_stiffness_n_per_mm
from ..plant.sensors import SensorParams
from .common import Int, Name, Real, Strict, Text

# Bounds (README, "Limits"): a trial is at most 10 minutes, a million physics steps and 200,000 control
# steps, so one rollout is bounded in time and memory whatever the file says; every other field has a
# physical range.
MAX_DURATION_S = 600.0
MAX_PHYSICS_STEPS = 1_000_000
MAX_CONTROL_STEPS = 200_000
MAX_MASS_KG = 10.0
MAX_FORCE_N = 1000.0
MAX_ACCEL_M_S2 = 1000.0  # about 100 g
MAX_SENSOR_VALUE = 1e6  # magnitude of a sensor range end or a fault value, in the sensor's unit

Time = Annotated[Real, Field(ge=0, le=MAX_DURATION_S)]
Accel = Annotated[Real, Field(ge=-MAX_ACCEL_M_S2, le=MAX_ACCEL_M_S2)]
SensorValue = Annotated[Real, Field(ge=-MAX_SENSOR_VALUE, le=MAX_SENSOR_VALUE)]

# One set of defaults: the simulator's parameter dataclasses (the chapter's figures, our choices).
_G, _O, _S = GripperParams(), ObjectParams(), SensorParams()
_WIDTH_MM = 70.0  # default object width; the default opening leaves the simulator's gap


def _f(value: object) -> float:
    return float(value)  # type: ignore[arg-type]  # the defaults are plain floats


class ObjectSpec(Strict):
    mass_kg: Real = Field(
        default=_f(_O.mass_kg), gt=0, le=MAX_MASS_KG, description="object mass, kg (chapter: 0.1 kg simulated)"
    )
    mu_static: Real = Field(
        default=_f(_O.mu_static), gt=0, le=5, description="static friction coefficient finger/object"
    )
    mu_kinetic: Real = Field(
        default=_f(_O.mu_kinetic), gt=0, le=5, description="kinetic friction coefficient (<= mu_static)"
    )
    crush_force_n: Real = Field(
        default=_f(_O.crush_force_n), gt=0, le=10_000, description="true finger force that crushes the object, N"
    )
    width_mm: Real = Field(default=_WIDTH_MM, gt=0, le=1000, description="object width between the fingers, mm")


class GripperSpec(Strict):
    opening_mm: Real = Field(
        default=_WIDTH_MM + _f(_G.gap_mm),
        gt=0,
        le=2000,
        description="finger opening at the start, mm (gap = opening - width)",
    )
    kv_mm_s_per_volt: Real = Field(
        default=_f(_G.kv_mm_s_per_volt), gt=0, le=1000, description="closing speed per volt, mm/s/V"
    )
    tau_s: Real = Field(default=_f(_G.tau_s), gt=0, le=10, description="motor time constant, s")
    voltage_limit_v: Real = Field(
        default=_G.voltage_limit_v, gt=0, le=100, description="motor voltage limit, V (chapter: -5..5 V)"
    )
    max_squeeze_mm: Real = Field(
        default=_f(_G.max_squeeze_mm), gt=0, le=100, description="travel past first contact to the end stop, mm"
    )
    stiffness_n_per_mm: Real = Field(
        default=_f(_G.stiffness_n_per_mm), gt=0, le=1e5, description="contact stiffness, N/mm"
    )
    finger_length_mm: Real = Field(
        default=_f(_G.finger_length_mm), gt=0, le=1000, description="slide past this and the object is dropped, mm"
    )
    slip_threshold_mm_s: Real = Field(
        default=_f(_G.slip_threshold_mm_s), ge=0, le=1000, description="grip state 'slipping' above this, mm/s"
    )
    crush_warning_fraction: Real = Field(
        default=_f(_G.crush_warning_fraction),
        gt=0,
        le=1,
        description="grip state 'crushing' above this fraction of the crush force",
    )


class SensorRange(Strict):
    range: tuple[SensorValue, SensorValue] = Field(description="[lo, hi] the sensor reads, its unit")
    resolution: Real = Field(ge=1e-9, le=MAX_SENSOR_VALUE, description="reading step, the sensor's unit")


class SensorsSpec(Strict):
    slip: SensorRange = SensorRange(range=_S.slip_range_mm_s, resolution=_S.slip_resolution_mm_s)
    force: SensorRange = SensorRange(range=_S.force_range_mn, resolution=_S.force_resolution_mn)
    acceleration: SensorRange = SensorRange(range=_S.accel_range_m_s2, resolution=_S.accel_resolution_m_s2)
    slip_mode: Literal["encoder", "instant"] = Field(
        default=_S.slip_mode,  # type: ignore[arg-type]
        description="encoder: slip distance over the last control period / period (the roller's encoder); "
        "instant: the object's speed at the sample",
    )


class PulseSpec(Strict):
    start_s: Time = Field(description="pulse start, s")
    width_s: Real = Field(
        default=0.002, gt=0, le=MAX_DURATION_S, description="pulse width, s (default 2 ms: slip scales with impulse)"
    )
    force_n: Real = Field(
        ge=-MAX_FORCE_N,
        le=MAX_FORCE_N,
        description="external force on the object, N (positive = downward, out of the grip)",
    )


class BlockSpec(Strict):
    start_s: Time
    end_s: Time
    value_m_s2: Accel = Field(description="end-effector vertical acceleration, m/s^2 (positive = up)")


class AccelerationSpec(Strict):
    points: list[tuple[Time, Accel]] = Field(
        default_factory=list, description="piecewise-linear [t s, a m/s^2] points; 0 outside"
    )
    blocks: list[BlockSpec] = Field(default_factory=list, description="constant blocks with linear ramps")
    ramp_s: Real = Field(default=0.05, ge=0, le=10, description="ramp time of each block edge, s")


class DisturbancesSpec(Strict):
    pulses: list[PulseSpec] = Field(default_factory=list)
    acceleration: AccelerationSpec = AccelerationSpec()


class FaultSpec(Strict):
    sensor: Literal["slip", "force", "acceleration"]
    kind: Literal["gain", "offset", "stuck", "dead", "noise"]
    value: SensorValue | None = Field(
        default=None,
        description="gain: factor; offset: added, sensor unit; stuck: the reading (omit: last reading); "
        "noise: standard deviation, sensor unit; dead: not used",
    )
    start_s: Time = 0.0
    end_s: Time | None = Field(default=None, description="omit for a permanent fault")


class ScenarioSpec(Strict):
    kind: Literal["scenario"]
    name: Name = Field(min_length=1)
    description: Text = ""
    duration_s: Real = Field(default=10.5, gt=0, le=MAX_DURATION_S, description="trial length, s")
    control_period_s: Real = Field(
        default=0.017, gt=0, le=1, description="controller sampling period, s (chapter: 17 ms)"
    )
    physics_step_s: Real = Field(default=0.001, ge=1e-6, le=0.1, description="physics integration step, s")
    liftoff_s: Time = Field(default=1.0, description="the object rests on a support until this time, s")
    seed: Int = Field(default=0, ge=0, lt=2**64, description="seed of the scenario's noise (combined with --seed)")
    plant: Literal["nfgrip", "mujoco"] = Field(
        default="nfgrip",
        description="the plant's mechanics: nfgrip (the one-dimensional Coulomb model) or mujoco (the MuJoCo "
        "model; needs the mujoco extra, physics steps of at most 1 ms)",
    )
    object: ObjectSpec = ObjectSpec()
    gripper: GripperSpec = GripperSpec()
    sensors: SensorsSpec = SensorsSpec()
    disturbances: DisturbancesSpec = DisturbancesSpec()
    faults: list[FaultSpec] = Field(default_factory=list)


def _check_timing(spec: ScenarioSpec, errors: list[Problem]) -> None:
    """The trial's length in physics and control steps (within the limits), the period a whole number of steps."""
    T = spec.duration_s
    n_phys = T / spec.physics_step_s
    if n_phys > MAX_PHYSICS_STEPS:
        errors.append(
            Problem(
                "duration_s",
                f"{T:g} s at physics steps of {spec.physics_step_s:g} s is {n_phys:,.0f} steps, above the limit "
                f"of {MAX_PHYSICS_STEPS:,}",
            )
        )
    n_ctrl = T / spec.control_period_s
    if n_ctrl > MAX_CONTROL_STEPS:
        errors.append(
            Problem(
                "control_period_s",
                f"{T:g} s at a control period of {spec.control_period_s:g} s is {n_ctrl:,.0f} control steps, "
                f"above the limit of {MAX_CONTROL_STEPS:,}",
            )
        )
    ratio = spec.control_period_s / spec.physics_step_s
    if abs(ratio - round(ratio)) > 1e-9 or round(ratio) < 1:
        errors.append(
            Problem(
                "control_period_s",
                f"control period {spec.control_period_s} s is not a whole number of physics steps "
                f"({spec.physics_step_s} s)",
            )
        )


def _check_plant(spec: ScenarioSpec, errors: list[Problem]) -> None:
    """The object, gripper and sensors consistent; lift-off before the end; the MuJoCo plant's step."""
    T = spec.duration_s
    if spec.plant == "mujoco" and spec.physics_step_s > MUJOCO_MAX_DT_S:
        errors.append(
            Problem(
                "physics_step_s",
                f"the mujoco plant runs at physics steps of at most {MUJOCO_MAX_DT_S:g} s, got {spec.physics_step_s:g}",
            )
        )
    elif spec.plant == "mujoco" and spec.gripper.stiffness_n_per_mm > max_stiffness_n_per_mm(spec.physics_step_s):
        limit = max_stiffness_n_per_mm(spec.physics_step_s)
        errors.append(
            Problem(
                "gripper.stiffness_n_per_mm",
                f"the mujoco plant's pads are stable up to {limit:g} N/mm at physics steps of "
                f"{spec.physics_step_s:g} s, got {spec.gripper.stiffness_n_per_mm:g}",
            )
        )
    if spec.object.mu_kinetic > spec.object.mu_static:
        errors.append(Problem("object.mu_kinetic", "kinetic friction must not exceed static friction"))
    if spec.gripper.opening_mm <= spec.object.width_mm:
        errors.append(
            Problem(
                "gripper.opening_mm",
                f"opening {spec.gripper.opening_mm} mm must exceed the object width "
                f"{spec.object.width_mm} mm (the fingers start open)",
            )
        )
    for name in ("slip", "force", "acceleration"):
        r = getattr(spec.sensors, name).range
        if not r[0] < r[1]:
            errors.append(Problem(f"sensors.{name}.range", f"range {list(r)} must have lo < hi"))
    if spec.liftoff_s >= T:
        errors.append(Problem("liftoff_s", f"lift-off at {spec.liftoff_s} s is not before the end ({T} s)"))


def _check_disturbances(spec: ScenarioSpec, errors: list[Problem], warnings: list[Problem]) -> None:
    """The pulses (a warning if one starts after the end) and the acceleration profile."""
    T = spec.duration_s
    for i, p in enumerate(spec.disturbances.pulses):
        if p.start_s >= T:
            warnings.append(Problem(f"disturbances.pulses[{i}].start_s", f"starts after the end ({T} s)"))
    acc = spec.disturbances.acceleration
    if acc.points and acc.blocks:
        errors.append(Problem("disturbances.acceleration", "give points or blocks, not both"))
    for i in range(1, len(acc.points)):
        if acc.points[i][0] <= acc.points[i - 1][0]:
            errors.append(Problem(f"disturbances.acceleration.points[{i}]", "times must increase"))
    for i, pt in enumerate(acc.points):
        if not all(math.isfinite(v) for v in pt):
            errors.append(Problem(f"disturbances.acceleration.points[{i}]", "must be finite"))
    for i, b in enumerate(acc.blocks):
        if b.end_s - b.start_s < 2 * acc.ramp_s or b.end_s <= b.start_s:
            errors.append(
                Problem(
                    f"disturbances.acceleration.blocks[{i}].end_s",
                    f"a block must last longer than its two ramps ({2 * acc.ramp_s} s)",
                )
            )
        if i and b.start_s < acc.blocks[i - 1].end_s:
            errors.append(Problem(f"disturbances.acceleration.blocks[{i}].start_s", "overlaps the previous block"))


def _check_faults(spec: ScenarioSpec, errors: list[Problem], warnings: list[Problem]) -> None:
    """Each sensor fault's times and value for its kind."""
    T = spec.duration_s
    for i, f in enumerate(spec.faults):
        loc = f"faults[{i}]"
        if f.end_s is not None and f.end_s <= f.start_s:
            errors.append(Problem(f"{loc}.end_s", "must be after start_s"))
        if f.kind in ("gain", "offset", "noise") and f.value is None:
            errors.append(Problem(f"{loc}.value", f"a {f.kind} fault needs a value"))
        if f.kind == "noise" and f.value is not None and not f.value > 0:
            errors.append(Problem(f"{loc}.value", f"noise standard deviation must be > 0, got {f.value:g}"))
        if f.kind == "dead" and f.value is not None:
            warnings.append(Problem(f"{loc}.value", "a dead sensor reads 0; the value is ignored"))
        if f.start_s >= T:
            warnings.append(Problem(f"{loc}.start_s", f"starts after the end ({T} s)"))


def check_scenario(spec: ScenarioSpec, strict: bool = False) -> tuple[list[Problem], list[Problem]]:
    """Cross-field checks; returns (errors, warnings)."""
    errors: list[Problem] = []
    warnings: list[Problem] = []
    _check_timing(spec, errors)
    _check_plant(spec, errors)
    _check_disturbances(spec, errors, warnings)
    _check_faults(spec, errors, warnings)
    return errors, warnings
