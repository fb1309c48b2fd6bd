"""Disturbances: external force pulses on the object and the end-effector acceleration profile.

* Force pulses (:class:`Pulse`) are rectangular: ``force_N`` (N, positive down, i.e. out of the grip)
  during ``[start_s, start_s + width_s)``. The plant takes the *exact average* force over each physics
  step (:func:`pulse_force_avg`), so the impulse a pulse delivers (``force_N * width_s``, N s) does not
  depend on how the pulse is aligned with the steps.
* The acceleration profile is piecewise linear through points ``(t_s, a_m_s2)`` sorted by time and 0
  outside ``[t_first, t_last]`` (m/s^2, positive up). :func:`accel_blocks` builds the points for
  rectangular blocks with short linear ramps.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from ..errors import InputError
from .gripper import FloatArray

AccelPoints = Sequence[tuple[float, float]]


@dataclass(frozen=True)
class Pulse:
    """Rectangular force on the object: ``force_N`` (N, + down) for ``width_s`` (s) from ``start_s`` (s)."""

    start_s: float
    width_s: float
    force_N: float  # noqa: N815  (unit spelled as in SI)

    def __post_init__(self) -> None:
        if not self.width_s > 0:
            raise InputError(f"pulse: width_s must be > 0, got {self.width_s}")
        if not np.isfinite(self.start_s) or not np.isfinite(self.force_N):
            raise InputError("pulse: start_s and force_N must be finite")

    @property
    def impulse_ns(self) -> float:
        """Impulse ``force * width``, N s."""
        return self.force_N * self.width_s


def pulse_force_interval(pulses: Sequence[Pulse], t0: ArrayLike, t1: ArrayLike) -> FloatArray:
    """Exact average pulse force (N) over ``[t0, t1]`` (``t1 > t0``; arrays broadcast)."""
    a = np.asarray(t0, dtype=float)
    b = np.asarray(t1, dtype=float)
    total = np.zeros(np.broadcast_shapes(a.shape, b.shape))
    for p in pulses:
        overlap = np.minimum(b, p.start_s + p.width_s) - np.maximum(a, p.start_s)
        total = total + np.maximum(overlap, 0.0) * p.force_N
    return np.asarray(total / (b - a))


def pulse_force_avg(pulses: Sequence[Pulse], t0: ArrayLike, dt: float) -> FloatArray:
    """Exact average pulse force (N) over ``[t0, t0 + dt]``: ``sum overlap_length * force / dt``."""
    a = np.asarray(t0, dtype=float)
    return pulse_force_interval(pulses, a, a + dt)


def check_accel_points(points: AccelPoints) -> None:
    """Raise :class:`InputError` unless the points are finite ``(t, a)`` pairs sorted by time."""
    if any(len(p) != 2 for p in points):
        raise InputError("acceleration profile: every point must be a (t_s, a_m_s2) pair")
    ts = [float(p[0]) for p in points]
    if not all(np.isfinite(v) for p in points for v in p):
        raise InputError("acceleration profile: points must be finite")
    if any(b < a for a, b in zip(ts, ts[1:], strict=False)):
        raise InputError("acceleration profile: point times must be non-decreasing")


def accel_at(points: AccelPoints, t: ArrayLike) -> FloatArray:
    """End-effector acceleration (m/s^2) at time(s) ``t``: linear between points, 0 outside them."""
    tt = np.asarray(t, dtype=float)
    if len(points) == 0:
        return np.zeros(tt.shape)
    xp = np.fromiter((p[0] for p in points), dtype=float, count=len(points))
    fp = np.fromiter((p[1] for p in points), dtype=float, count=len(points))
    return np.asarray(np.interp(tt, xp, fp, left=0.0, right=0.0))


def accel_blocks(blocks: Sequence[tuple[float, float, float]], ramp_s: float = 0.05) -> list[tuple[float, float]]:
    """Points for rectangular acceleration blocks ``(start_s, end_s, a_m_s2)`` with linear ramps.

    Each block ramps from 0 at ``start_s`` to ``a`` at ``start_s + ramp_s``, holds, and ramps back to 0
    at ``end_s`` (ramps lie inside the block). Blocks must be sorted, not overlap and be at least
    ``2 * ramp_s`` long.
    """
    if ramp_s < 0:
        raise InputError(f"acceleration blocks: ramp_s must be >= 0, got {ramp_s}")
    points: list[tuple[float, float]] = []
    last_end = -np.inf
    for start, end, a in blocks:
        if end - start < 2 * ramp_s or end <= start:
            raise InputError(f"acceleration block ({start}, {end}): must be longer than 2 * ramp_s = {2 * ramp_s}")
        if start < last_end:
            raise InputError(f"acceleration block ({start}, {end}): overlaps the previous block")
        points += [(start, 0.0), (start + ramp_s, a), (end - ramp_s, a), (end, 0.0)]
        last_end = end
    return points
