"""The defuzzifier of every rule model: confidence-weighted centre of sums, written once.

Output sets k = 1..K have centres z_k and areas a_k; a rule model has P antecedent cells with
confidences w (P, K) and, for a batch of B points, firing strengths F (B, P).

=====================  ===========================================================  =============
quantity               formula                                                      method
=====================  ===========================================================  =============
per-cell tables        n_c = sum_k w_ck a_k z_k,   d_c = sum_k w_ck a_k  (P,), (P,)  ``tables``
sums (caller)          N = F n,   D = F d                                (B,), (B,)  ``F @ n``
output, unclipped      y = N / D if D > 0, else ``fallback``             (B,)        ``raw``
output                 y clipped to ``output_range`` (if given)          (B,)        ``finish``
derivative             dy/dw_ck = F_c a_k (z_k - y) / D  (0 if D = 0)    (B, P, K)   ``grad``
vector-Jacobian        sum_b v_b dy_b/dw_ck                              (P, K)      ``vjp``
                       = a_k [ (F^T (v/D))_c z_k - (F^T (v y/D))_c ]
=====================  ===========================================================  =============

The plain-Python form for one point (``N / D if D > 0 else fallback``, then the clip) is written
inline in ``FuzzyNetwork.evaluate``, the control loop's hot path, where a call would cost 2 % of
the time; tests hold it equal to ``finish``.

With equal areas and each rule's confidences summing to 1 the output is the firing-weighted mean
of the rules' centroids.  The derivatives are those of the unclipped output (the clip is treated
as the identity, as everywhere in nfgrip's learners).  ``grad`` and ``vjp`` zero the entries the
mask forbids.  Each method is the exact sequence of numpy operations the models used before it was
factored out, so results are bit-identical.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from .membership import FloatArray

BoolArray = NDArray[np.bool_]


@dataclass(frozen=True)
class Defuzzifier:
    """Centre of sums over K output sets (centres, areas), with a fallback and an optional clip."""

    centres: FloatArray  # (K,) z_k, output units
    areas: FloatArray  # (K,) a_k (all 1 unless the output sets have widths)
    fallback: float = 0.0  # the output when nothing fires (D = 0)
    output_range: tuple[float, float] | None = None  # clip of the output, or None

    def tables(self, weights: FloatArray) -> tuple[FloatArray, FloatArray]:
        """(n, d), each (P,): per cell, sum_k w a z and sum_k w a, from confidences w (P, K)."""
        wa = weights * self.areas[None, :]
        return wa @ self.centres, wa.sum(axis=1)

    def raw(self, num: FloatArray, den: FloatArray) -> FloatArray:
        """N / D where D > 0, else the fallback (no clip)."""
        with np.errstate(divide="ignore", invalid="ignore"):
            y: FloatArray = np.where(den > 0.0, num / np.where(den > 0.0, den, 1.0), self.fallback)
        return y

    def clip(self, y: FloatArray) -> FloatArray:
        return y if self.output_range is None else np.clip(y, *self.output_range)

    def finish(self, num: FloatArray, den: FloatArray) -> FloatArray:
        """The output y (B,) from the sums N = F n and D = F d: ``clip(raw(N, D))``."""
        return self.clip(self.raw(num, den))

    def grad(self, F: FloatArray, y: FloatArray, den: FloatArray, mask: BoolArray) -> FloatArray:
        """dy/dw (B, P, K) from firing F (B, P), the unclipped output y and D (B,), zero outside mask (P, K)."""
        safe = np.where(den > 0.0, den, 1.0)
        g = F[:, :, None] * (self.areas[None, None, :] * (self.centres[None, None, :] - y[:, None, None]))
        g = g / safe[:, None, None]
        out: FloatArray = np.where((den > 0.0)[:, None, None] & mask[None, :, :], g, 0.0)
        return out

    def vjp(self, F: FloatArray, y: FloatArray, den: FloatArray, v: FloatArray, mask: BoolArray) -> FloatArray:
        """sum_b v_b dy_b/dw (P, K) without forming (B, P, K): two (P,) products F^T u.

        ``y`` is the unclipped output and ``den`` the denominator D (both (B,)); rows with D = 0
        contribute nothing.  Zero outside ``mask``.
        """
        ok = den > 0.0
        u = np.where(ok, v / np.where(ok, den, 1.0), 0.0)  # v / D
        s1 = F.T @ u  # (P,)
        s2 = F.T @ (u * y)  # (P,)
        g = self.areas[None, :] * (s1[:, None] * self.centres[None, :] - s2[:, None])
        out: FloatArray = np.where(mask, g, 0.0)
        return out
