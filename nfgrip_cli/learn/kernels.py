"""Compiled kernels (numba) of one on-line learner's actor and of the supervised batch epoch: the numbers of
the numpy code, bit for bit.

One learner (``B = 1``) evaluates its rule model and updates its confidences every control period, on
arrays of a few dozen numbers, where numpy's per-call cost is most of the time. These kernels do the
same arithmetic in the same order as :class:`~nfgrip_cli.learn.online.actor.BatchedActor` and
:func:`~nfgrip_cli.learn.online.actor.project_rows`:

* sums as numpy's ``add.reduce`` does them along a contiguous axis: ``0.0`` plus the pairwise sum
  (in turn below 8 terms; eight running sums, combined as a tree, then the rest in turn, up to 128;
  halves beyond) — :func:`pairwise_sum`;
* ``np.minimum``/``np.maximum``/``np.clip`` as numpy's loops define them (on a tie the second argument;
  a NaN propagates);
* the simplex projection as the sort-based algorithm of ``project_simplex``, row by row;
* the supervised learner's batch epoch (:func:`grouped_descent`): its sums in index order from the first
  term, as ``np.add.accumulate`` adds, the order its numpy code is written in.

Each formula has its owner in the numpy code, and its kernel is the owner's compiled one-point form, named
after it: :func:`firing` (``FuzzyNetwork.firing``), :func:`output_and_grad` (the centre of sums and its
gradient, ``Defuzzifier.output_and_grad`` of :mod:`nfgrip_cli.fuzzy.defuzz`), :func:`combine` and
:func:`combine_grad` (the hierarchy's product, ``Hierarchy.combine`` / ``combine_grad``), :func:`project_row`
(``project_rows``); :func:`forward`, :func:`learn` and the batch forms put them together.

The layout is the actor's ``_KernelLayout``: the blocks' confidences stacked row-wise in one ``(R, K)``
array, narrower blocks padded with entries outside the mask (as ``RowProjector`` pads them). Every kernel
is checked against its owner byte for byte by ``tests/test_kernels.py``, and the whole by
``tests/golden_online.py``.

Importing this module imports numba (and compiles or loads the cached kernels on first call): import it
only where a learner runs.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

_BIG = np.finfo(np.float64).max / 4


@njit(cache=True, nogil=True)
def _pw_block(a, lo, n):
    """numpy's pairwise sum of ``a[lo : lo + n]`` for ``n <= 128`` (``pairwise_sum`` of ``loops_utils.h``)."""
    if n < 8:
        res = 0.0
        for i in range(lo, lo + n):
            res += a[i]
        return res
    r0 = a[lo]
    r1 = a[lo + 1]
    r2 = a[lo + 2]
    r3 = a[lo + 3]
    r4 = a[lo + 4]
    r5 = a[lo + 5]
    r6 = a[lo + 6]
    r7 = a[lo + 7]
    i = 8
    while i < n - (n % 8):
        r0 += a[lo + i]
        r1 += a[lo + i + 1]
        r2 += a[lo + i + 2]
        r3 += a[lo + i + 3]
        r4 += a[lo + i + 4]
        r5 += a[lo + i + 5]
        r6 += a[lo + i + 6]
        r7 += a[lo + i + 7]
        i += 8
    res = ((r0 + r1) + (r2 + r3)) + ((r4 + r5) + (r6 + r7))
    while i < n:
        res += a[lo + i]
        i += 1
    return res


@njit(cache=True, nogil=True)
def _pw(a, lo, n):
    """numpy's pairwise sum of ``a[lo : lo + n]``: above 128 terms, the sum of the two halves' (the first
    half a multiple of 8), each summed the same way. Written without recursion (numba's cache does not
    keep recursive functions): the halving tree is walked depth first with an explicit stack."""
    if n <= 128:
        return _pw_block(a, lo, n)
    los = np.empty(128, dtype=np.int64)
    ns = np.empty(128, dtype=np.int64)
    done = np.zeros(128, dtype=np.bool_)
    vals = np.empty(128)
    top = 0
    los[0], ns[0], done[0] = lo, n, False
    nv = 0
    while top >= 0:
        m = ns[top]
        if m <= 128:
            vals[nv] = _pw_block(a, los[top], m)
            nv += 1
            top -= 1
        elif done[top]:  # both halves summed: combine them
            vals[nv - 2] = vals[nv - 2] + vals[nv - 1]
            nv -= 1
            top -= 1
        else:
            done[top] = True
            n2 = m // 2
            n2 -= n2 % 8
            base = los[top]
            # the second half goes on the stack first, so the first half is summed first
            los[top + 1], ns[top + 1], done[top + 1] = base + n2, m - n2, False
            los[top + 2], ns[top + 2], done[top + 2] = base, n2, False
            top += 2
    return vals[0]


@njit(cache=True, nogil=True)
def pairwise_sum(a):
    """``np.add.reduce(a)`` of a 1-d float array: the identity ``0.0`` plus the pairwise sum."""
    return 0.0 + _pw(a, 0, a.shape[0])


@njit(cache=True, nogil=True)
def _max(a, b):
    """``np.maximum(a, b)`` of two floats (the second on a tie, NaN if either is)."""
    return a if (a > b or a != a) else b


@njit(cache=True, nogil=True)
def _min(a, b):
    """``np.minimum(a, b)`` of two floats (the second on a tie, NaN if either is)."""
    return a if (a < b or a != a) else b


@njit(cache=True, nogil=True)
def _clip(x, lo, hi):
    """``np.clip(x, lo, hi)`` of a float (numpy's loop: a NaN stays NaN)."""
    if x != x:
        return x
    x = x if x > lo else lo
    return x if x < hi else hi


@njit(cache=True, nogil=True)
def firing(values, first_input, n_inputs, set_a, set_da, set_c, set_dc, n_sets, in_lo, in_hi, F):
    """``FuzzyNetwork.firing`` of one point: the block's inputs ``values[first_input : first_input + n_inputs]``,
    its firing strengths into ``F[:P]`` row-major (the later input varies fastest); returns P."""
    n = 1
    for i in range(first_input, first_input + n_inputs):
        x = values[i]
        lo = in_lo[i]
        hi = in_hi[i]
        x = x if x > lo else lo
        u = ((x if x < hi else hi) - lo) / (hi - lo)
        N = n_sets[i]
        if i == first_input:
            for j in range(N):
                left = (u - set_a[i, j]) / set_da[i, j]
                right = (set_c[i, j] - u) / set_dc[i, j]
                m = left if left < right else right
                m = m if m > 0.0 else 0.0
                F[j] = m if m < 1.0 else 1.0
            n = N
        else:
            for c in range(n - 1, -1, -1):  # in place, from the back (F[c] is read before it is overwritten)
                fc = F[c]
                for j in range(N - 1, -1, -1):
                    left = (u - set_a[i, j]) / set_da[i, j]
                    right = (set_c[i, j] - u) / set_dc[i, j]
                    m = left if left < right else right
                    m = m if m > 0.0 else 0.0
                    F[c * N + j] = fc * (m if m < 1.0 else 1.0)
            n *= N
    return n


@njit(cache=True, nogil=True)
def output_and_grad(F, W, r0, r1, width, mask, areas, centres, fallback, has_clip, clip_lo, clip_hi, g, tmp):
    """``Defuzzifier.output_and_grad`` of one point: firing ``F[:P]``, confidences ``W[r0:r1, :width]``
    (P = r1 - r0); dy/dW into ``g[r0:r1, :width]``; returns y. ``tmp`` (width + 2 P) is a work buffer."""
    P = r1 - r0
    K = width
    # per cell: sum_k (w a) z and sum_k w a, then the sums over cells weighted by F
    for p in range(P):
        for k in range(K):
            tmp[k] = (W[r0 + p, k] * areas[k]) * centres[k]
        t1 = 0.0 + _pw(tmp, 0, K)
        for k in range(K):
            tmp[k] = W[r0 + p, k] * areas[k]
        t2 = 0.0 + _pw(tmp, 0, K)
        tmp[K + p] = F[p] * t1
        tmp[K + P + p] = F[p] * t2
    num = 0.0 + _pw(tmp, K, P)
    den = 0.0 + _pw(tmp, K + P, P)
    if den > 0.0:
        y = num / den
        for p in range(P):
            fp = F[p]
            for k in range(K):
                g[r0 + p, k] = (fp * (areas[k] * (centres[k] - y))) / den if mask[r0 + p, k] else 0.0
    else:
        y = fallback
        for p in range(P):
            for k in range(K):
                g[r0 + p, k] = 0.0
    if has_clip:
        y = _clip(y, clip_lo, clip_hi)
    return y


@njit(cache=True, nogil=True)
def combine(va, yb, scale, has_clip, lo, hi):
    """``Hierarchy.combine`` of one point: ``V = V_A (1 + s y_B)``, clipped to ``[lo, hi]`` if ``has_clip``."""
    v = va * (1.0 + scale * yb)
    return _clip(v, lo, hi) if has_clip else v


@njit(cache=True, nogil=True)
def combine_grad(g, rows, widths, va, yb, scale):
    """``Hierarchy.combine_grad`` of one point, in place: A's rows ``g[rows[0]:rows[1]]`` times ``1 + s y_B``,
    B's rows ``g[rows[1]:rows[2]]`` times ``V_A s``."""
    factor = 1.0 + scale * yb
    for r in range(rows[0], rows[1]):
        for k in range(widths[0]):
            g[r, k] = g[r, k] * factor
    fb = va * scale
    for r in range(rows[1], rows[2]):
        for k in range(widths[1]):
            g[r, k] = g[r, k] * fb


@njit(cache=True, nogil=True)
def _block_forward(
    values,
    first_input,
    n_inputs,
    set_a,
    set_da,
    set_c,
    set_dc,
    n_sets,
    in_lo,
    in_hi,
    W,
    r0,
    r1,
    width,
    mask,
    areas,
    centres,
    fallback,
    has_clip,
    clip_lo,
    clip_hi,
    g,
    F,
    tmp,
):
    """One flat network's output, its gradient into ``g[r0:r1]`` (the actor's ``BatchedActor._net`` of one
    learner): :func:`firing`, then :func:`output_and_grad`."""
    firing(values, first_input, n_inputs, set_a, set_da, set_c, set_dc, n_sets, in_lo, in_hi, F)
    return output_and_grad(F, W, r0, r1, width, mask, areas, centres, fallback, has_clip, clip_lo, clip_hi, g, tmp)


@njit(cache=True, nogil=True)
def forward(
    values,
    block_input,
    block_n_inputs,
    set_a,
    set_da,
    set_c,
    set_dc,
    n_sets,
    in_lo,
    in_hi,
    W,
    rows,
    widths,
    mask,
    areas,
    centres,
    fallback,
    has_clip,
    clip_lo,
    clip_hi,
    hierarchy,
    scale,
    h_clip,
    h_lo,
    h_hi,
    g,
    F,
    tmp,
):
    """The model's output at ``values``; ``g`` receives d output / d confidences (``BatchedActor.forward``).

    One block: a flat network. Two blocks: the hierarchy ``V = V_A (1 + s y_B)`` (:func:`combine`,
    :func:`combine_grad`).
    """
    nb = widths.shape[0]
    ys = np.empty(nb)
    for b in range(nb):
        ys[b] = _block_forward(
            values,
            block_input[b],
            block_n_inputs[b],
            set_a,
            set_da,
            set_c,
            set_dc,
            n_sets,
            in_lo,
            in_hi,
            W,
            rows[b],
            rows[b + 1],
            widths[b],
            mask,
            areas[b],
            centres[b],
            fallback[b],
            has_clip[b],
            clip_lo[b],
            clip_hi[b],
            g,
            F,
            tmp,
        )
    if not hierarchy:
        return ys[0]
    combine_grad(g, rows, widths, ys[0], ys[1], scale)
    return combine(ys[0], ys[1], scale, h_clip, h_lo, h_hi)


@njit(cache=True, nogil=True)
def project_row(x, m, n_valid, out, u):
    """``project_rows`` of one row ``x`` (K,) with mask ``m``, its first ``n_valid`` sorted entries valid."""
    K = x.shape[0]
    for k in range(K):
        v = x[k]
        v = 0.0 if v != v else v
        out[k] = _clip(v, -_BIG, _BIG)
    top = -np.inf
    first = True
    for k in range(K):
        cand = out[k] if m[k] else -np.inf
        if first:
            top = cand
            first = False
        else:
            top = _max(top, cand)
    shift = top if math.isfinite(top) else 0.0  # np.where(np.isfinite(top), top, 0.0)
    for k in range(K):
        out[k] -= shift
    # u: the allowed entries' -v and +inf for the others, sorted, negated
    for k in range(K):
        u[k] = -out[k] if m[k] else np.inf
    for i in range(1, K):  # insertion sort (K is small); equal values are equal numbers either way
        key = u[i]
        j = i - 1
        while j >= 0 and u[j] > key:
            u[j + 1] = u[j]
            j -= 1
        u[j + 1] = key
    # the cumulative sums of the valid entries (np.cumsum: the first entry, then each added in turn) and
    # the last index where u - (css - 1) / (j + 1) > 0 (none: the last index, as argmax of all False gives)
    css = 0.0
    rho = K - 1
    at_rho = 0.0
    found = False
    for j in range(K):
        uj = -u[j]
        valid = j < n_valid
        term = uj if valid else 0.0
        css = term if j == 0 else css + term
        if valid and uj - (css - 1.0) / (j + 1) > 0.0:
            rho = j
            at_rho = css
            found = True
    if not found:
        at_rho = css
    theta = (at_rho - 1.0) / (rho + 1.0)
    for k in range(K):
        out[k] = _clip(out[k] - theta, 0.0, 1.0) if m[k] else 0.0


@njit(cache=True, nogil=True)
def learn(W, mask, n_valid, g, memory, mode, a, b, c, learning, out, u):
    """One confidence update from the previous period's gradient ``g``; returns whether the step was finite.

    ``mode`` 0 (``actor: value``): ``memory`` is the momentum, ``memory = a memory + b g`` and the step
    ``c memory`` (a = m, b = r̂ s dv/du, c = η). ``mode`` 1 (``actor: output``): ``memory`` is the
    eligibility trace, ``memory = a memory + b g`` only while ``learning`` (a = λ, b = (1 - λ) s), the step
    ``c memory`` (c = η r̂). Then ``W`` is projected onto its rows' simplices after adding the step where
    ``learning`` and the step is finite (else after adding 0), as ``BatchedActor.update``. ``out`` (K,)
    and ``u`` (2 K,) are work buffers.
    """
    R, K = W.shape
    if mode == 0 or learning:
        for r in range(R):
            for k in range(K):
                memory[r, k] = a * memory[r, k] + b * g[r, k]
    finite = True
    for r in range(R):
        for k in range(K):
            d = c * memory[r, k]
            if not math.isfinite(d):
                finite = False
    active = learning and finite
    for r in range(R):
        for k in range(K):
            u[k] = W[r, k] + (c * memory[r, k] if active else 0.0)
        project_row(u[:K], mask[r], n_valid[r], out, u[K:])
        for k in range(K):
            W[r, k] = out[k]
    return finite


@njit(cache=True, nogil=True)
def forward_batch(
    values,
    block_input,
    block_n_inputs,
    set_a,
    set_da,
    set_c,
    set_dc,
    n_sets,
    in_lo,
    in_hi,
    W,
    rows,
    widths,
    mask,
    areas,
    centres,
    fallback,
    has_clip,
    clip_lo,
    clip_hi,
    hierarchy,
    scale,
    h_clip,
    h_lo,
    h_hi,
    g,
    F,
    tmp,
):
    """:func:`forward` of ``B`` learners: row ``b`` of ``values`` (B, n) with ``W[b]``, gradients into
    ``g[b]`` (``BatchedActor.forward``; a learner's numbers do not depend on the others)."""
    B = values.shape[0]
    out = np.empty(B)
    for b in range(B):
        out[b] = forward(
            values[b],
            block_input,
            block_n_inputs,
            set_a,
            set_da,
            set_c,
            set_dc,
            n_sets,
            in_lo,
            in_hi,
            W[b],
            rows,
            widths,
            mask,
            areas,
            centres,
            fallback,
            has_clip,
            clip_lo,
            clip_hi,
            hierarchy,
            scale,
            h_clip,
            h_lo,
            h_hi,
            g[b],
            F,
            tmp,
        )
    return out


@njit(cache=True, nogil=True)
def update_batch(W, D, active, mask, n_valid, out, u):
    """``BatchedActor.update``: learner ``b``'s confidences ``W[b]`` plus ``D[b]`` where ``active[b]`` (else
    plus 0), projected row by row onto the rules' simplices. ``out`` (K,) and ``u`` (2 K,) are work buffers."""
    B, R, K = W.shape
    for b in range(B):
        for r in range(R):
            for k in range(K):
                u[k] = W[b, r, k] + (D[b, r, k] if active[b] else 0.0)
            project_row(u[:K], mask[r], n_valid[r], out, u[K:])
            for k in range(K):
                W[b, r, k] = out[k]


# ----------------------------------------------------------------------------- the supervised learner's epoch


@njit(cache=True, nogil=True)
def descent_grad(s1, s2, areas, centres, mask, n, g):
    """``Defuzzifier.vjp``'s table from its two sums s1 = F^T u, s2 = F^T (u y), divided by ``n`` (the
    rows) as ``_Groups.descent`` divides it: ``g[c, k] = a_k (s1_c z_k - s2_c)`` inside the mask, else 0."""
    P, K = g.shape
    for c in range(P):
        for k in range(K):
            g[c, k] = (areas[k] * (s1[c] * centres[k] - s2[c]) if mask[c, k] else 0.0) / n


@njit(cache=True, nogil=True)
def grouped_descent(
    W, areas, centres, mask, FgT, count, mean, resid, square_sum, n_rows, fallback, has_clip, lo, hi, work, g
):
    """``_Groups.descent`` of :mod:`nfgrip_cli.learn.supervised`: the batch epoch's MSE (returned) and gradient
    (into ``g``, (P, K)) over the data's distinct firing rows, ``FgT`` (P, G) (one column per group), from
    each group's ``count``, ``mean`` target and ``resid`` (its targets' sum about the mean) and
    ``square_sum`` (the targets' squares about their group's mean, summed).

    Every sum runs in index order, one term at a time from the first (``np.add.accumulate``'s order, as the
    numpy code sums); the loops run independent sums side by side, each in that order. ``work`` is
    (6, max(P, G)) of scratch."""
    P, K = W.shape
    G = FgT.shape[1]
    num_c, den_c, num, den, u, uy = work[0], work[1], work[2], work[3], work[4], work[5]
    # the defuzzifier's tables: per cell, sum_k (w a) z and sum_k w a
    for c in range(P):
        wa = W[c, 0] * areas[0]
        n_c = wa * centres[0]
        d_c = wa
        for k in range(1, K):
            wa = W[c, k] * areas[k]
            n_c += wa * centres[k]
            d_c += wa
        num_c[c] = n_c
        den_c[c] = d_c
    # per group: N = sum_c F n_c and D = sum_c F d_c
    for r in range(G):
        num[r] = FgT[0, r] * num_c[0]
        den[r] = FgT[0, r] * den_c[0]
    for c in range(1, P):
        for r in range(G):
            num[r] += FgT[c, r] * num_c[c]
            den[r] += FgT[c, r] * den_c[c]
    # per group: the output, the error about the group's mean, the group's error sum and squares, u and u y
    total = 0.0
    for r in range(G):
        ok = den[r] > 0.0
        y = num[r] / den[r] if ok else fallback
        e = mean[r] - (_clip(y, lo, hi) if has_clip else y)
        es = count[r] * e + resid[r]
        sq = e * (es + resid[r])
        total = sq if r == 0 else total + sq
        ur = es / den[r] if ok else 0.0
        u[r] = ur
        uy[r] = ur * y
    total += square_sum
    # per cell: sum_g F u and sum_g F u y (into num_c, den_c), then the gradient table
    for c in range(P):
        s1 = FgT[c, 0] * u[0]
        s2 = FgT[c, 0] * uy[0]
        for r in range(1, G):
            s1 += FgT[c, r] * u[r]
            s2 += FgT[c, r] * uy[r]
        num_c[c] = s1
        den_c[c] = s2
    descent_grad(num_c, den_c, areas, centres, mask, n_rows, g)
    return total / n_rows


@njit(cache=True, nogil=True)
def delta_step(W, g, velocity, eta, momentum, mask, n_valid, W_new, v_new, x, out, u):
    """``_Step`` of :mod:`nfgrip_cli.learn.supervised` with the simplex projection: ``W_new`` = the
    projection (``project_simplex``, row by row as :func:`project_row`) of ``W + eta g + momentum velocity``
    and ``v_new = W_new - W``. ``x``, ``out`` and ``u`` (K,) are work buffers."""
    R, K = W.shape
    for r in range(R):
        for k in range(K):
            x[k] = W[r, k] + eta * g[r, k] + momentum * velocity[r, k]
        project_row(x, mask[r], n_valid[r], out, u)
        for k in range(K):
            W_new[r, k] = out[k]
            v_new[r, k] = out[k] - W[r, k]
