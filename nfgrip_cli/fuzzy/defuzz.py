"""The defuzzifier of every rule model: confidence-weighted centre of sums, written once.

Output sets k = 1..K have centres z_k and areas a_k; a rule model has P antecedent cells with
confidences w (P, K) and, for a batch of B points, firing strengths F (B, P).

=====================  ===========================================================  =============
quantity               formula                                                      method
=====================  ===========================================================  =============
per-cell tables        n_c = sum_k w_ck a_k z_k,   d_c = sum_k w_ck a_k  (P,), (P,)  ``tables``
sums (caller)          N = F n,   D = F d                                (B,), (B,)  ``F @ n``
sums in the scalar     N, D added cell by cell in order, as              (B,), (B,)  ``finish_in_order``
path's order           ``FuzzyNetwork.evaluate`` adds them; then ``finish``
output, unclipped      y = N / D if D > 0, else ``fallback``             (B,)        ``raw``
output                 y clipped to ``output_range`` (if given)          (B,)        ``finish``
derivative             dy/dw_ck = F_c a_k (z_k - y) / D  (0 if D = 0)    (B, P, K)   ``grad``
per-element            y and dy/dw with confidences W (B, P, K), one     (B,),       ``output_and_grad``
confidences            set per point (the on-line learners)              (B, P, K)
vector-Jacobian        sum_b v_b dy_b/dw_ck                              (P, K)      ``vjp``
                       = a_k [ (F^T (v/D))_c z_k - (F^T (v y/D))_c ]
=====================  ===========================================================  =============

The plain-Python form for one point (``N / D if D > 0 else fallback``, then the clip) is written
inline in ``FuzzyNetwork.evaluate``, the control loop's hot path, where a call would cost 2 % of
the time; tests hold it equal to ``finish``.  One point (B = 1) takes the test D > 0 once, in
Python, in ``output_and_grad`` and ``grad`` (the same numbers in fewer numpy calls: the one-learner hot path);
``learn/kernels.py`` holds the compiled one-point form of ``output_and_grad``, and ``sim/kernels.py`` the
batched simulator's of ``finish_in_order``, each tested against it byte for byte.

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
_add_reduce = np.add.reduce  # what ndarray.sum calls, without its Python wrapper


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

    def finish_in_order(self, F: FloatArray, tables: FloatArray) -> FloatArray:
        """The output y (B,) with N and D summed as the scalar path sums them, from F (B, P) and ``tables``
        ((P, 2) or (B, P, 2): n_c and d_c side by side).

        The scalar path adds each fired cell's ``F_c n_c`` and ``F_c d_c`` in row-major cell order; adding
        the cells that did not fire (exact zeros) in between changes nothing, so running sums over all
        cells in order (``add.accumulate``, left to right, one term at a time; a reduction would add
        pairwise, a BLAS product in an order that depends on B) give its sums, for any B.
        """
        sums = np.add.accumulate(F[:, :, None] * tables, axis=1)[:, -1, :]
        return self.finish(np.ascontiguousarray(sums[:, 0]), np.ascontiguousarray(sums[:, 1]))

    def output_and_grad(self, F: FloatArray, W: FloatArray, mask: BoolArray) -> tuple[FloatArray, FloatArray]:
        """(y (B,), dy/dW (B, P, K)) for firing F (B, P) and per-point confidences W (B, P, K).

        N and D are sums along the last axis of each point's own arrays (``add.reduce``), so a point's
        numbers do not depend on B; y is clipped, dy/dW is ``grad`` of the unclipped y (zero outside mask).
        """
        wa = W * self.areas
        num = _add_reduce(F * _add_reduce(wa * self.centres, axis=-1), axis=-1)
        den = _add_reduce(F * _add_reduce(wa, axis=-1), axis=-1)
        if den.shape == (1,):  # one point: ``raw``'s numbers, the test made once
            y = num / den if den[0] > 0.0 else np.full(1, self.fallback, dtype=float)
        else:
            y = self.raw(num, den)
        return self.clip(y), self.grad(F, y, den, mask)

    def grad(self, F: FloatArray, y: FloatArray, den: FloatArray, mask: BoolArray) -> FloatArray:
        """dy/dw (B, P, K) from firing F (B, P), the unclipped output y and D (B,), zero outside mask (P, K)."""
        if den.shape == (1,):  # one point: the same numbers, the test made once
            if not den[0] > 0.0:
                return np.zeros((1, *mask.shape))
            one: FloatArray = np.where(
                mask, F[:, :, None] * (self.areas * (self.centres - y[:, None, None])) / den[:, None, None], 0.0
            )
            return one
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
