"""Rule confidences: the constraint every learner keeps, and the chapter's "from scratch" start.

A rule base's confidences are a (P, K) matrix ``w``: one row per antecedent cell, one column per
output set, with a boolean ``mask`` of the consequents each rule may use (the ones listed in its
file).  After every update a learner calls :func:`project`, which restores the invariant printed in
the chapter's tables:

* every entry is in [0, 1];
* entries outside the mask are 0;
* each row with at least one allowed consequent sums to 1 over its allowed consequents
  (division by the row sum after clipping; a row whose allowed entries all clip to 0 becomes uniform
  over them, so no covered rule ever goes silent);
* a row with no allowed consequent (an uncovered cell) stays all 0.

``project`` is idempotent: projecting a projected matrix returns it unchanged (up to rounding).
:func:`project_simplex` keeps the same invariant by the Euclidean (nearest-point) projection; the
supervised learner uses it by default because gradient steps followed by ``project`` can stall
(see :mod:`.supervised`).
"""

from __future__ import annotations

from typing import Literal

import numpy as np

from ..fuzzy import FuzzyNetwork
from ..fuzzy.membership import FloatArray
from ..fuzzy.network import BoolArray

Init = Literal["uniform", "random"]
Consequents = Literal["all", "listed"]


def project(weights: FloatArray, mask: BoolArray) -> FloatArray:
    """Clip to [0, 1], zero outside ``mask``, renormalise each row over its allowed entries.

    Returns a new array; the inputs are not modified.  NaN entries are treated as 0.
    """
    w = np.asarray(weights, dtype=float)
    m = np.asarray(mask, dtype=bool)
    if w.shape != m.shape:
        raise ValueError(f"weights shape {w.shape} != mask shape {m.shape}")
    w = np.where(m & ~np.isnan(w), np.clip(w, 0.0, 1.0), 0.0)
    allowed = m.sum(axis=-1, keepdims=True)
    total = w.sum(axis=-1, keepdims=True)
    uniform = np.where(m, 1.0 / np.maximum(allowed, 1), 0.0)
    with np.errstate(divide="ignore", invalid="ignore"):
        out = np.where(total > 0.0, w / np.where(total > 0.0, total, 1.0), uniform)
    result: FloatArray = out
    return result


def project_simplex(weights: FloatArray, mask: BoolArray) -> FloatArray:
    """Euclidean projection of each row onto the simplex of its allowed consequents.

    The nearest point (least squares) with entries >= 0, zero outside ``mask`` and allowed entries
    summing to 1 (rows with no allowed entry: all 0).  Unlike :func:`project` (clip, then divide
    by the row sum), a gradient step followed by this projection has exactly the constrained
    optima as fixed points (projected gradient descent); see :mod:`.supervised`.  Sort-based
    (Duchi et al., 2008), vectorised over rows; NaN entries are treated as 0, infinite ones as very
    large, and each row is shifted so its largest allowed entry is 0 first (the projection is invariant
    to the shift), so rows of huge entries are projected exactly.
    """
    w = np.asarray(weights, dtype=float)
    m = np.asarray(mask, dtype=bool)
    if w.shape != m.shape:
        raise ValueError(f"weights shape {w.shape} != mask shape {m.shape}")
    big = np.finfo(float).max / 4
    v = np.clip(np.where(np.isnan(w), 0.0, w), -big, big)
    # the projection is unchanged when a constant is added to a row: shift each row's largest allowed
    # entry to 0, so that rows of huge entries (a diverging learner) lose no precision in v - theta
    top = np.max(np.where(m, v, -np.inf), axis=-1, keepdims=True)
    v = v - np.where(np.isfinite(top), top, 0.0)
    u = -np.sort(np.where(m, -v, np.inf), axis=-1)  # allowed entries descending, then -inf
    valid = np.isfinite(u)
    css = np.cumsum(np.where(valid, u, 0.0), axis=-1)
    j = np.arange(1, w.shape[-1] + 1)
    positive = valid & (u - (css - 1.0) / j > 0.0)
    rho = np.maximum(w.shape[-1] - 1 - np.argmax(positive[..., ::-1], axis=-1), 0)  # last True
    theta = (np.take_along_axis(css, rho[..., None], axis=-1) - 1.0) / (rho[..., None] + 1.0)
    result: FloatArray = np.where(m, np.clip(v - theta, 0.0, 1.0), 0.0)  # clip: rounding only
    return result


def from_scratch(
    net: FuzzyNetwork,
    init: Init = "uniform",
    rng: np.random.Generator | None = None,
    consequents: Consequents = "all",
) -> FuzzyNetwork:
    """The chapter's condition (i) start ("from scratch"), with ``net``'s inputs and output sets.

    ``consequents="all"``: every antecedent cell may use every output set (mask all True);
    ``"listed"``: keep ``net``'s mask (the consequents its file lists) and forget only its
    confidences.  ``init="uniform"``: confidences uniform over each rule's allowed consequents.
    ``init="random"``: each row drawn from a flat Dirichlet (normalised Exp(1) draws from ``rng``,
    which is then required), then projected.  ``net`` is unchanged.

    Note: from input-output data alone only each cell's centroid sum_k w_ck a_k z_k / sum_k w_ck a_k
    is identifiable, not how it splits among more than two consequents; with ``"all"`` the
    learned confidences depend on the start point.
    """
    P, K = net.weights.shape
    if consequents == "all":
        mask = np.ones((P, K), dtype=bool)
    elif consequents == "listed":
        mask = net.mask.copy()
    else:
        raise ValueError(f'consequents must be "all" or "listed", not {consequents!r}')
    if init == "uniform":
        w = project(np.zeros((P, K)), mask)
    elif init == "random":
        if rng is None:
            raise ValueError('from_scratch(init="random") needs a numpy.random.Generator')
        w = project(rng.standard_exponential((P, K)), mask)
    else:
        raise ValueError(f'init must be "uniform" or "random", not {init!r}')
    return FuzzyNetwork(
        net.inputs,
        net.output_name,
        net.output_names,
        net.centres,
        net.areas,
        w,
        mask,
        net.output_range,
        net.output_unit,
        net.fallback,
    )
