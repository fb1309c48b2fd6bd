"""Triangular membership functions on a normalised input.

An input with physical range [lo, hi] is clipped to the range and normalised to u in [0, 1].
Each set is a triangle (a, b, c) on u with a <= b <= c; with ``shoulders`` the first set is 1 for
u <= b and the last set is 1 for u >= b.  Evenly spaced sets (peaks at i/(N-1), feet at the
neighbouring peaks) form a partition of unity.  NaN is rejected by the network, not here.
"""

from __future__ import annotations

import math
from bisect import bisect_left
from dataclasses import dataclass
from functools import cached_property

import numpy as np
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]
_SetRow = tuple[int, float, float, float, bool, bool]  # (index, a, b, c, first shoulder, last shoulder)
_THIN = 1e-300  # a side narrower than this (normalised) could overflow the fast quotient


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
            # feet at the neighbouring peaks exactly, so the grades sum to 1 to the last bit
            peaks = np.arange(n) / (n - 1)
            step = 1.0 / (n - 1)
            left = np.concatenate([[peaks[0] - step], peaks[:-1]])
            right = np.concatenate([peaks[1:], [peaks[-1] + step]])
            pts = np.stack([left, peaks, right], axis=1)
        return Partition(name, float(lo), float(hi), tuple(names), pts, True, unit)

    @staticmethod
    def explicit(
        name: str,
        lo: float,
        hi: float,
        names: tuple[str, ...],
        points_phys: FloatArray,
        shoulders: bool,
        unit: str = "",
    ) -> Partition:
        pts = (np.asarray(points_phys, dtype=float) - lo) / (hi - lo)
        return Partition(name, float(lo), float(hi), tuple(names), pts, shoulders, unit)

    @property
    def size(self) -> int:
        return len(self.names)

    def normalise(self, x: FloatArray) -> FloatArray:
        # min(max()) is np.clip's arithmetic without its dispatch overhead (called every control step)
        return (np.minimum(np.maximum(x, self.lo), self.hi) - self.lo) / (self.hi - self.lo)

    def grades(self, x: FloatArray) -> FloatArray:
        """Membership grades, shape x.shape + (N,), of physical values x (clipped to the range).

        mu = clip(min(L, R), 0, 1) with L = (u - a) / (b - a) and R = (c - u) / (c - b): for u <= b,
        R >= 1 >= L (rounding is monotone), so this is exactly the left side there and the right side
        beyond the peak.  A shoulder's outer side is +inf (a = -inf or c = +inf, denominator 1).  Sets
        with a vertical inner side (a == b or b == c, not a shoulder) take the general formula.
        """
        u = self.normalise(np.asarray(x, dtype=float))[..., None]
        a, da, c, dc, irregular = self._kernel
        if irregular:
            return self._grades_general(u)
        mu = np.subtract(u, a)
        mu /= da
        right = np.subtract(c, u)
        right /= dc
        np.minimum(mu, right, out=mu)
        np.maximum(mu, 0.0, out=mu)
        np.minimum(mu, 1.0, out=mu)
        return mu

    def grades_list(self, x: float) -> list[float] | None:
        """:meth:`grades` of one Python float as a list of N floats, bit for bit (None: an irregular set).

        The same operations as the array kernel, element by element, with numpy's ``minimum``/``maximum``
        conventions (on a tie the second argument: ``np.maximum(-0.0, 0.0)`` is ``0.0``); for a learner
        that evaluates one point per step, where a dozen numpy calls on one-element arrays cost more than
        the arithmetic.
        """
        a, da, c, dc, irregular = self._kernel_lists
        if irregular:
            return None
        lo, hi = self.lo, self.hi
        x = x if x > lo else lo
        u = ((x if x < hi else hi) - lo) / (hi - lo)
        out = []
        for aj, daj, cj, dcj in zip(a, da, c, dc, strict=True):
            left = (u - aj) / daj
            right = (cj - u) / dcj
            m = left if left < right else right
            m = m if m > 0.0 else 0.0
            out.append(m if m < 1.0 else 1.0)
        return out

    @cached_property
    def _kernel_lists(self) -> tuple[list[float], list[float], list[float], list[float], bool]:
        """:attr:`_kernel` as Python lists (for :meth:`grades_list`)."""
        a, da, c, dc, irregular = self._kernel
        return a.tolist(), da.tolist(), c.tolist(), dc.tolist(), irregular

    def _grades_general(self, u: FloatArray) -> FloatArray:
        """The definition, case by case (any triangles): u is normalised, shape (..., 1)."""
        a, b, c = self.points[:, 0], self.points[:, 1], self.points[:, 2]
        with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
            left = np.where(b > a, (u - a) / np.where(b > a, b - a, 1.0), (u >= b).astype(float))
            right = np.where(c > b, (c - u) / np.where(c > b, c - b, 1.0), (u <= b).astype(float))
        mu = np.where(u <= b, left, right)
        if self.shoulders:
            mu[..., 0] = np.where(u[..., 0] <= b[0], 1.0, mu[..., 0])
            mu[..., -1] = np.where(u[..., 0] >= b[-1], 1.0, mu[..., -1])
        result: FloatArray = np.clip(mu, 0.0, 1.0)
        return result

    @cached_property
    def _kernel(self) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray, bool]:
        """(a, b - a, c, c - b) per set, shoulders' outer sides at infinity; whether a set is irregular."""
        a, b, c = (self.points[:, i].astype(float) for i in range(3))
        da, dc = b - a, c - b
        first = np.zeros(self.size, dtype=bool)
        last = np.zeros(self.size, dtype=bool)
        if self.shoulders:
            first[0] = last[-1] = True
        # a vertical or near-vertical inner side (not a shoulder) takes the general formula
        irregular = bool(((da < _THIN) & ~first).any() or ((dc < _THIN) & ~last).any())
        a = np.where(first, -np.inf, a)
        da = np.where(first, 1.0, da)
        c = np.where(last, np.inf, c)
        dc = np.where(last, 1.0, dc)
        return a, da, c, dc, irregular

    def grades_scalar(self, x: float) -> list[tuple[int, float]]:
        """Non-zero grades of one physical value as (set index, grade), in set order: the fast path.

        Only the sets whose support can contain u are looked at (found by bisection among the feet).
        """
        lo, hi = self.lo, self.hi
        u = (min(max(x, lo), hi) - lo) / (hi - lo)
        breaks, at_break, in_gap = self._scalar_index
        k = bisect_left(breaks, u)
        candidates = at_break[k] if k < len(breaks) and breaks[k] == u else in_gap[k]
        out: list[tuple[int, float]] = []
        for j, a, b, c, first, last in candidates:
            if u <= b:
                if first:
                    m = 1.0
                elif b > a:
                    m = (u - a) / (b - a)
                else:
                    m = 1.0 if u >= b else 0.0
            else:
                if last:
                    m = 1.0
                elif c > b:
                    m = (c - u) / (c - b)
                else:
                    m = 0.0
            if m > 0.0:
                out.append((j, m if m < 1.0 else 1.0))
        return out

    @cached_property
    def _scalar_index(self) -> tuple[list[float], list[list[_SetRow]], list[list[_SetRow]]]:
        """(feet, sets at each foot, sets over each gap): which sets may be nonzero where.

        A set's support is [a, c] ((-inf, c] for a first shoulder, [a, inf) for a last one); ``feet``
        are the finite ends, sorted.  ``at_break[k]`` lists the sets whose support holds feet[k],
        ``in_gap[k]`` those that cover the open gap (feet[k-1], feet[k]) (k = 0 and k = len(feet) are
        the unbounded gaps).  Each list keeps set order.
        """
        last_j = self.size - 1
        rows: list[_SetRow] = [
            (j, float(a), float(b), float(c), self.shoulders and j == 0, self.shoulders and j == last_j)
            for j, (a, b, c) in enumerate(self.points)
        ]
        support = [(-math.inf if r[4] else r[1], math.inf if r[5] else r[3]) for r in rows]
        feet = sorted({v for s in support for v in s if math.isfinite(v)})
        spans = list(zip(rows, support, strict=True))
        at_break = [[r for r, (s0, s1) in spans if s0 <= p <= s1] for p in feet]
        bounds = [-math.inf, *feet, math.inf]
        gaps = zip(bounds[:-1], bounds[1:], strict=True)
        in_gap = [[r for r, (s0, s1) in spans if s0 <= g0 and s1 >= g1] for g0, g1 in gaps]
        return feet, at_break, in_gap
