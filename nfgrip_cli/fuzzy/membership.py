"""Triangular membership functions on a normalised input.

An input with physical range [lo, hi] is clipped to the range and normalised to u in [0, 1].
Each set is a triangle (a, b, c) on u with a <= b <= c; with ``shoulders`` the first set is 1 for
u <= b and the last set is 1 for u >= b.  Evenly spaced sets (peaks at i/(N-1), feet at the
neighbouring peaks) form a partition of unity.  NaN is rejected by the network, not here.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class Partition:
    """The fuzzy sets of one input."""

    name: str
    lo: float
    hi: float
    names: tuple[str, ...]
    points: FloatArray  # (N, 3) normalised (a, b, c)
    shoulders: bool = True
    unit: str = ""

    @staticmethod
    def even(name: str, lo: float, hi: float, names: tuple[str, ...], unit: str = "") -> Partition:
        n = len(names)
        if n == 1:
            pts = np.array([[0.0, 0.0, 1.0]])
        else:
            peaks = np.arange(n) / (n - 1)
            step = 1.0 / (n - 1)
            pts = np.stack([peaks - step, peaks, peaks + step], axis=1)
        return Partition(name, float(lo), float(hi), tuple(names), pts, True, unit)

    @staticmethod
    def explicit(
        name: str, lo: float, hi: float, names: tuple[str, ...], points_phys: FloatArray, shoulders: bool, unit: str = ""
    ) -> Partition:
        pts = (np.asarray(points_phys, dtype=float) - lo) / (hi - lo)
        return Partition(name, float(lo), float(hi), tuple(names), pts, shoulders, unit)

    @property
    def size(self) -> int:
        return len(self.names)

    def normalise(self, x: FloatArray) -> FloatArray:
        return (np.clip(x, self.lo, self.hi) - self.lo) / (self.hi - self.lo)

    def grades(self, x: FloatArray) -> FloatArray:
        """Membership grades, shape x.shape + (N,), of physical values x (clipped to the range)."""
        u = self.normalise(np.asarray(x, dtype=float))[..., None]
        a, b, c = self.points[:, 0], self.points[:, 1], self.points[:, 2]
        with np.errstate(divide="ignore", invalid="ignore"):
            left = np.where(b > a, (u - a) / np.where(b > a, b - a, 1.0), (u >= b).astype(float))
            right = np.where(c > b, (c - u) / np.where(c > b, c - b, 1.0), (u <= b).astype(float))
        mu = np.where(u <= b, left, right)
        if self.shoulders:
            mu[..., 0] = np.where(u[..., 0] <= b[0], 1.0, mu[..., 0])
            mu[..., -1] = np.where(u[..., 0] >= b[-1], 1.0, mu[..., -1])
        result: FloatArray = np.clip(mu, 0.0, 1.0)
        return result

    def grades_scalar(self, x: float) -> list[tuple[int, float]]:
        """Non-zero grades of one physical value as (set index, grade): the fast path."""
        lo, hi = self.lo, self.hi
        u = (min(max(x, lo), hi) - lo) / (hi - lo)
        out: list[tuple[int, float]] = []
        last = len(self.names) - 1
        for j, (a, b, c) in enumerate(self._pts_list):
            if u <= b:
                if self.shoulders and j == 0:
                    m = 1.0
                elif b > a:
                    m = (u - a) / (b - a)
                else:
                    m = 1.0 if u >= b else 0.0
            else:
                if self.shoulders and j == last:
                    m = 1.0
                elif c > b:
                    m = (c - u) / (c - b)
                else:
                    m = 0.0
            if m > 0.0:
                out.append((j, m if m < 1.0 else 1.0))
        return out

    @property
    def _pts_list(self) -> list[tuple[float, float, float]]:
        cached = self.__dict__.get("_pts_cache")
        if cached is None:
            cached = [tuple(float(v) for v in row) for row in self.points]
            object.__setattr__(self, "_pts_cache", cached)
        return cached  # type: ignore[no-any-return]
