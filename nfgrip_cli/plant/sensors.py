"""Sensors of the gripper: range, resolution and injected faults, batched over ``B``.

===== ============ ========= ============= ====================================================
name  unit         range     resolution    true value read
===== ============ ========= ============= ====================================================
slip  mm/s         0 .. 80   0.5           encoder (default): slip distance over the last control
                                           period / the period; instant: ``|u|`` (0 without contact)
force mN           0 .. 2500 2             finger normal force
accel m/s^2        -20 .. 20 0.01          end-effector vertical acceleration (positive up)
===== ============ ========= ============= ====================================================

The slip sensor is a roller on an optical shaft encoder (Section 5.2.1): it counts the distance the
object slides over the finger, so its speed is counts per sampling period — a slip shorter than the
period is seen in full, averaged over the period, where an instantaneous sample of ``|u|`` could miss it
entirely (``slip_mode: instant`` keeps that ideal sensor for comparison).

A reading is made in this order: the true value, then every active fault in list order (each acts on the
value left by the previous one), then clip to the range, then quantise to the resolution (round to the
nearest multiple, halves away from -inf: ``floor(x / res + 0.5) * res``). Readings are returned in a
dict keyed ``"slip"``, ``"force"``, ``"acceleration"``: the keys a controller reads.

Faults (:class:`Fault`), active when ``start_s <= t < end_s``:

======= ===================================================================================
kind    reading (before clip/quantise)
======= ===================================================================================
gain    ``value * x``
offset  ``x + value``
stuck   ``value``; if ``value`` is NaN, the previous reading (so it holds the last reading made
        before the fault started)
dead    ``0``
noise   ``x + N(0, value)``, independently per element, drawn from the ``Generator`` passed in
======= ===================================================================================
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from ..errors import InputError
from .gripper import FloatArray
from .ops import ARRAY, Ops

SENSOR_NAMES: tuple[str, ...] = ("slip", "force", "acceleration")
FAULT_KINDS: tuple[str, ...] = ("gain", "offset", "stuck", "dead", "noise")
SLIP_MODES: tuple[str, ...] = ("encoder", "instant")


@dataclass(frozen=True)
class SensorParams:
    """Range (lo, hi) and resolution of each sensor; resolution 0 means no quantisation."""

    slip_range_mm_s: tuple[float, float] = (0.0, 80.0)
    slip_resolution_mm_s: float = 0.5
    force_range_mn: tuple[float, float] = (0.0, 2500.0)
    force_resolution_mn: float = 2.0
    accel_range_m_s2: tuple[float, float] = (-20.0, 20.0)
    accel_resolution_m_s2: float = 0.01
    slip_mode: str = "encoder"
    """``encoder``: the slip distance over the last control period / the period (what the roller's shaft
    encoder counts); ``instant``: the object's speed ``|u|`` at the sample (an ideal velocity sensor)"""

    def __post_init__(self) -> None:
        if self.slip_mode not in SLIP_MODES:
            raise InputError(f"sensors: slip mode must be one of {', '.join(SLIP_MODES)}, got {self.slip_mode!r}")
        for name in SENSOR_NAMES:
            lo, hi, res = self.spec(name)
            if not lo < hi:
                raise InputError(f"sensors: {name} range must have lo < hi, got ({lo}, {hi})")
            if not res >= 0:
                raise InputError(f"sensors: {name} resolution must be >= 0, got {res}")

    def spec(self, sensor: str) -> tuple[float, float, float]:
        """``(lo, hi, resolution)`` of one sensor (``"slip"``, ``"force"`` or ``"acceleration"``)."""
        if sensor == "slip":
            return (*self.slip_range_mm_s, self.slip_resolution_mm_s)
        if sensor == "force":
            return (*self.force_range_mn, self.force_resolution_mn)
        if sensor == "acceleration":
            return (*self.accel_range_m_s2, self.accel_resolution_m_s2)
        raise InputError(f"unknown sensor {sensor!r}; expected one of {', '.join(SENSOR_NAMES)}")


@dataclass(frozen=True)
class Fault:
    """A sensor fault, active for ``start_s <= t < end_s`` (s); ``value`` meaning depends on ``kind``.

    gain: multiplier (dimensionless); offset, stuck: in the sensor's unit; noise: standard deviation in
    the sensor's unit; dead: ignored.
    """

    sensor: str
    kind: str
    value: float = math.nan
    start_s: float = 0.0
    end_s: float = math.inf

    def __post_init__(self) -> None:
        if self.sensor not in SENSOR_NAMES:
            known = ", ".join(SENSOR_NAMES)
            raise InputError(f"fault: unknown sensor {self.sensor!r}; expected one of {known}")
        if self.kind not in FAULT_KINDS:
            raise InputError(f"fault: unknown kind {self.kind!r}; expected one of {', '.join(FAULT_KINDS)}")
        if not self.end_s >= self.start_s:
            raise InputError(f"fault: end_s ({self.end_s}) must be >= start_s ({self.start_s})")
        if self.kind in ("gain", "offset", "noise") and not math.isfinite(self.value):
            raise InputError(f"fault: a {self.kind} fault needs a finite value, got {self.value}")
        if self.kind == "noise" and self.value < 0:
            raise InputError(f"fault: noise standard deviation must be >= 0, got {self.value}")

    def active(self, t: float) -> bool:
        return self.start_s <= t < self.end_s


def _divisor(resolution: float) -> int:
    """``round(1 / resolution)`` when that is a whole number and ``resolution < 1``, else 0."""
    if not resolution > 0:
        return 0
    inv = 1.0 / resolution
    return round(inv) if resolution < 1 and abs(inv - round(inv)) < 1e-9 else 0


def _quantise(o: Ops, a: Any, resolution: float, divisor: int) -> Any:
    if resolution <= 0:
        return a
    k = o.floor(a / resolution + 0.5)
    return k / divisor if divisor else k * resolution


def quantise(x: ArrayLike, resolution: float) -> FloatArray:
    """Round to the nearest multiple of ``resolution`` (halves round up); ``resolution <= 0``: unchanged.

    For resolutions like 0.01 the result is computed as ``k / 100`` so it is the float nearest the
    decimal (``0.07``, not ``7 * 0.01 = 0.07000000000000001``).
    """
    return np.asarray(_quantise(ARRAY, np.asarray(x, dtype=float), resolution, _divisor(resolution)))


@dataclass(frozen=True, slots=True)
class Channel:
    """One sensor with its constants and faults worked out once (what the simulator reads every period)."""

    sensor: str
    lo: float
    hi: float
    resolution: float
    divisor: int
    faults: tuple[Fault, ...]
    """the faults on this sensor, in list order"""


def channel(params: SensorParams, faults: Sequence[Fault], sensor: str) -> Channel:
    lo, hi, res = params.spec(sensor)
    mine = tuple(f for f in faults if f.sensor == sensor)
    return Channel(sensor, float(lo), float(hi), float(res), _divisor(res), mine)


def read_channel(o: Ops, ch: Channel, x: Any, t: float, noise: Any, last_reading: Any = None) -> Any:
    """:func:`read` on either backend (``x`` a float array, or a Python float on the scalar backend).

    ``noise`` is a ``numpy.random.Generator`` (noise faults draw from it as they act), or the noise
    already drawn for this reading: ``noise[j]`` is a standard normal (shaped like ``x``) for the ``j``-th
    noise fault of the channel, in list order (the simulator draws each element's noise from that
    element's own stream, so a reading does not depend on the rest of the batch).
    """
    j = 0
    for f in ch.faults:
        kind = f.kind
        if kind == "noise":
            j += 1
        if not f.start_s <= t < f.end_s:
            continue
        if kind == "gain":
            x = f.value * x
        elif kind == "offset":
            x = x + f.value
        elif kind == "stuck":
            if math.isnan(f.value):
                x = o.full_like(x, 0.0) if last_reading is None else o.broadcast_like(last_reading, x)
            else:
                x = o.full_like(x, f.value)
        elif kind == "dead":
            x = o.full_like(x, 0.0)
        elif isinstance(noise, np.random.Generator):
            x = x + o.normal(noise, f.value, x)
        else:
            x = x + f.value * noise[j - 1]
    return _quantise(o, o.minimum(o.maximum(x, ch.lo), ch.hi), ch.resolution, ch.divisor)


def n_noise(faults: Sequence[Fault], sensor: str) -> int:
    """Number of noise faults on ``sensor`` (the rows of pre-drawn noise its channel reads)."""
    return sum(1 for f in faults if f.sensor == sensor and f.kind == "noise")


def read(
    sensor: str,
    params: SensorParams,
    faults: Sequence[Fault],
    true_value: ArrayLike,
    t: float,
    rng: np.random.Generator,
    last_reading: ArrayLike | None = None,
) -> FloatArray:
    """One sensor's reading (batched): faults, then clip to range, then quantise."""
    x = np.asarray(true_value, dtype=float)  # never modified in place
    return np.asarray(read_channel(ARRAY, channel(params, faults, sensor), x, t, rng, last_reading))


def measure(
    params: SensorParams,
    faults: Sequence[Fault],
    true_slip_mm_s: ArrayLike,
    true_force_mn: ArrayLike,
    accel: ArrayLike,
    t: float,
    rng: np.random.Generator,
    last_readings: Mapping[str, ArrayLike] | None = None,
) -> dict[str, FloatArray]:
    """Readings of the three sensors at ``t`` (s): ``{"slip": mm/s, "force": mN, "acceleration": m/s^2}``.

    ``last_readings`` (the previous call's result) feeds ``stuck`` faults with a NaN value; missing
    entries count as 0. Noise is drawn from ``rng`` only for active noise faults, in list order.
    """
    last = last_readings or {}
    true = [np.asarray(v, dtype=float) for v in (true_slip_mm_s, true_force_mn, accel)]
    if not true[0].shape == true[1].shape == true[2].shape:
        true = list(np.broadcast_arrays(*true))
    return {
        name: read(name, params, faults, value, t, rng, last.get(name))
        for name, value in zip(SENSOR_NAMES, true, strict=True)
    }
