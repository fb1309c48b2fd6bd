"""Compiled kernels (numba) of the batched closed loop: the numbers of the numpy code, bit for bit.

A batch of ``B`` plants under one rule base spends its time, control period after control period, in two
places where numpy's per-call cost is most of the work: the exact batched inference (a few dozen numpy
calls on ``(B, P)`` arrays) and the plant (a few dozen more on ``(B,)`` arrays, ``n_sub`` times over when
the macro step cannot be taken). These kernels do the same IEEE operations, in the same order, as their
owners in the numpy code, which stays the reference (``NFGRIP_NO_JIT=1``, or no numba):

* :func:`exact_forward` — :func:`nfgrip_cli.sim.controllers.exact_forward` (and ``StackedForward``): each
  block's firing strengths (``FuzzyNetwork.firing``: ``Partition.grades``, then the products input by input),
  the sums of ``Defuzzifier.finish_in_order`` (running sums over the cells in order: ``add.accumulate``
  starts from the first term), ``raw`` and the clip, then the model's ``combine`` (a network: its output;
  the hierarchy: ``V_A (1 + s y_B)``, clipped);
* :func:`advance` — :func:`nfgrip_cli.plant.gripper.advance` on the array backend for the elements
  ``members``. The numpy step decides each ``where``/``minimum`` by ``any``/``all`` over the whole batch (an
  operation that leaves the other elements' values unchanged, but may turn a ``-0.0`` into ``0.0``); so
  does this kernel, over ``members`` — all elements for the batch's physics steps, one element for the
  one-plant steps of :meth:`~nfgrip_cli.sim.rollout.Sim._substeps_of` (whose Python floats follow numpy's
  conventions: :mod:`nfgrip_cli.plant.ops`);
* :func:`advance_period_where` — the exact macro step of :mod:`nfgrip_cli.plant.gripper` (element by element);
* :func:`period` — what :meth:`nfgrip_cli.sim.rollout.Sim.step` does with the plant in one control period:
  the macro step where it is exact, then all elements' physics steps and the merge, or, for up to ``few``
  elements that need them, those elements' physics steps one by one;
* :func:`observe` — the readings and grip codes of ``Sim._observe`` when every element shares its faults:
  :func:`~nfgrip_cli.sim.observation.true_slip`, :func:`read_channel` (``plant.sensors.read_channel``:
  the faults in list order, the clip, the rounding) and ``plant.gripper.grip_code``.

Conventions, as numpy's loops define them: ``minimum``/``maximum`` give the second argument on a tie and
propagate a NaN (:func:`_min`, :func:`_max`); ``clip`` keeps ``x`` on a tie (``np.clip(-0.0, 0.0, 1.0)`` is
``-0.0``) and a NaN (:func:`_clip`); ``sign(±0.0)`` is ``0.0``. Division follows IEEE (``error_model="numpy"``:
no exception where numpy would warn). No fast-math: no reassociation, no fused multiply-add.

Layouts. The plant's coefficients are a ``(15, B)`` array, one row per :class:`~nfgrip_cli.plant.gripper.StepCoeffs`
field in the order of :data:`COEFFS`; per-step inputs (arm acceleration, pulse force, their period maxima,
lift-off times) are arrays whose last axis has length ``B`` or 1 (shared by every element). The rule
model's layout is built by :func:`nfgrip_cli.sim.controllers.forward_layout`.

Every kernel is checked against its owner byte for byte by ``tests/test_sim_kernels.py`` (and the whole by
``tests/golden_online.py``, whose batches run on them). Importing this module imports numba (and compiles
or loads the cached kernels on first call): :func:`nfgrip_cli.sim.jit.sim_kernels` imports it where a batch
is simulated. Whole-array assignments (``a[:] = b``) are written as loops: numba takes seconds to compile each.
"""

from __future__ import annotations

import numpy as np
from numba import njit

GRAVITY_M_S2 = 9.81  # plant.gripper.GRAVITY_M_S2 (this module imports numpy and numba only; a test holds them equal)
MACRO_MARGIN = 1e-9  # plant.gripper.MACRO_MARGIN

COEFFS = (
    "dt_s",
    "tau_s",
    "voltage_limit_v",
    "neg_voltage_limit_v",
    "kv",
    "decay",
    "lag_s",
    "x_max_mm",
    "gap_mm",
    "stiffness",
    "finger_length_m",
    "mass_arr",
    "two_mu_s",
    "two_mu_k",
    "crush_force_n",
)
"""the rows of a coefficient array (the :class:`~nfgrip_cli.plant.gripper.StepCoeffs` fields; ``mass_kg``
has the values of ``mass_arr``)"""
(DT, TAU, VLIM, NVLIM, KV, DECAY, LAG, XMAX, GAP, STIFF, FLEN, MASS, TWO_MU_S, TWO_MU_K, CRUSH) = range(15)

# ---------------------------------------------------------------- numpy's element-wise conventions


@njit(cache=True, nogil=True, error_model="numpy")
def _max(a, b):
    """``np.maximum(a, b)`` of two floats (the second on a tie, NaN if either is)."""
    return a if (a > b or a != a) else b


@njit(cache=True, nogil=True, error_model="numpy")
def _min(a, b):
    """``np.minimum(a, b)`` of two floats (the second on a tie, NaN if either is)."""
    return a if (a < b or a != a) else b


@njit(cache=True, nogil=True, error_model="numpy")
def _clip(x, lo, hi):
    """``np.clip(x, lo, hi)`` of a float: ``x`` on a tie and when NaN, else the nearer bound."""
    if x != x:
        return x
    if x < lo:
        return lo
    if x > hi:
        return hi
    return x


@njit(cache=True, nogil=True, error_model="numpy")
def _sign(x):
    """``np.sign`` of a float (``0.0`` for either zero, NaN for NaN)."""
    if x > 0.0:
        return 1.0
    if x < 0.0:
        return -1.0
    return 0.0 if x == 0.0 else x


@njit(cache=True, nogil=True, error_model="numpy")
def _at(a, b):
    """Element ``b`` of a per-element array, or its one value when it is shared (length 1)."""
    return a[b] if a.shape[0] > 1 else a[0]


# ---------------------------------------------------------------- the exact batched inference


@njit(cache=True, nogil=True, error_model="numpy")
def grades(X, i, lo, hi, N, a, da, c, dc, G, u):
    """``Partition.grades`` of column ``i`` of ``X`` (B, n) into ``G[:N]`` (N, B): ``u = (min(max(x, lo), hi)
    - lo) / (hi - lo)`` (into ``u`` (B,)), then, set by set, ``min(max(min((u - a) / da, (c - u) / dc), 0), 1)``."""
    B = X.shape[0]
    width = hi - lo
    for r in range(B):
        u[r] = (_min(_max(X[r, i], lo), hi) - lo) / width
    for j in range(N):
        aj = a[j]
        daj = da[j]
        cj = c[j]
        dcj = dc[j]
        g = G[j]
        for r in range(B):
            g[r] = _min(_max(_min((u[r] - aj) / daj, (cj - u[r]) / dcj), 0.0), 1.0)


@njit(cache=True, nogil=True, error_model="numpy")
def firing(X, first, n_inputs, in_lo, in_hi, n_sets, set_a, set_da, set_c, set_dc, F, G, u):
    """``FuzzyNetwork.firing`` of one block, whose inputs are columns ``first ..`` of ``X`` (B, n): its firing
    strengths into ``F[:P]`` (P, B), cells in row-major order; returns P. The first input's grades as they
    are, then the products ``F[c] * mu[j]`` input by input (:func:`grades`; ``G`` (N, B) and ``u`` (B,) are
    work)."""
    i = first
    N = n_sets[i]
    grades(X, i, in_lo[i], in_hi[i], N, set_a[i], set_da[i], set_c[i], set_dc[i], F, u)
    n = N
    for i in range(first + 1, first + n_inputs):
        N = n_sets[i]
        grades(X, i, in_lo[i], in_hi[i], N, set_a[i], set_da[i], set_c[i], set_dc[i], G, u)
        for c in range(n - 1, -1, -1):  # in place, from the back (F[c] is read before it is overwritten)
            src = F[c]
            for j in range(N - 1, -1, -1):
                dst = F[c * N + j]
                g = G[j]
                for r in range(X.shape[0]):
                    dst[r] = src[r] * g[r]
        n *= N
    return n


@njit(cache=True, nogil=True, error_model="numpy")
def finish_in_order(F, P, num, den, k, fallback, has_clip, lo, hi, y, sn, sd):
    """``Defuzzifier.finish_in_order`` of block ``k`` into ``y`` (B,): per row ``N = F_0 n_0 + F_1 n_1 + ...``
    and ``D`` likewise, added in cell order from the first term; ``N / D`` if ``D > 0`` else ``fallback``;
    clipped if ``has_clip``. The tables ``num``/``den`` (T, blocks, P): one set for every row (T = 1) or
    row ``b``'s own (T = B). ``sn``, ``sd`` (B,) are work."""
    B = F.shape[1]
    if num.shape[0] == 1:
        tn = num[0, k]
        td = den[0, k]
        f0 = F[0]
        for r in range(B):
            sn[r] = f0[r] * tn[0]
            sd[r] = f0[r] * td[0]
        for c in range(1, P):
            fc = F[c]
            tnc = tn[c]
            tdc = td[c]
            for r in range(B):
                sn[r] = sn[r] + fc[r] * tnc
                sd[r] = sd[r] + fc[r] * tdc
    else:
        for r in range(B):
            sn[r] = F[0, r] * num[r, k, 0]
            sd[r] = F[0, r] * den[r, k, 0]
        for c in range(1, P):
            for r in range(B):
                sn[r] = sn[r] + F[c, r] * num[r, k, c]
                sd[r] = sd[r] + F[c, r] * den[r, k, c]
    for r in range(B):
        v = sn[r] / sd[r] if sd[r] > 0.0 else fallback
        y[r] = _clip(v, lo, hi) if has_clip else v


@njit(cache=True, nogil=True, error_model="numpy")
def exact_forward(
    X,
    in_lo,
    in_hi,
    n_sets,
    set_a,
    set_da,
    set_c,
    set_dc,
    first,
    n_inputs,
    num,
    den,
    fallback,
    has_clip,
    clip_lo,
    clip_hi,
    hierarchy,
    scale,
    h_clip,
    h_lo,
    h_hi,
):
    """:func:`nfgrip_cli.sim.controllers.exact_forward` of the rows of ``X`` (B, n): a flat network (one block)
    or the hierarchy ``V = V_A (1 + s y_B)`` (two). ``num``/``den`` (T, blocks, P) are the blocks' cell tables:
    one set (T = 1) for every row, or row ``b``'s own (T = B, ``StackedForward``).

    Each step runs over all rows at once (rows innermost, which the compiler vectorises); every row's
    operations are its own, in the numpy code's order."""
    B = X.shape[0]
    nb = first.shape[0]
    F = np.empty((num.shape[2], B))
    G = np.empty((set_a.shape[1], B))
    u = np.empty(B)
    ys = np.empty((nb, B))
    sn = np.empty(B)
    sd = np.empty(B)
    for k in range(nb):
        P = firing(X, first[k], n_inputs[k], in_lo, in_hi, n_sets, set_a, set_da, set_c, set_dc, F, G, u)
        finish_in_order(F, P, num, den, k, fallback[k], has_clip[k], clip_lo[k], clip_hi[k], ys[k], sn, sd)
    out = np.empty(B)
    for r in range(B):
        if hierarchy:
            v = ys[0, r] * (1.0 + scale * ys[1, r])
            out[r] = _clip(v, h_lo, h_hi) if h_clip else v
        else:
            out[r] = ys[0, r]
    return out


# ---------------------------------------------------------------- the plant


@njit(cache=True, nogil=True, error_model="numpy")
def advance(
    members, C, x, v, u, s, path, force, dropped, dropped_at, crushed, crushed_at, volt, acc, fext, t, dt, lift, w, m
):
    """:func:`nfgrip_cli.plant.gripper.advance` (array backend) of the elements ``members``, in place.

    The state arrays (B,) are overwritten with the state after the physics step ``[t, t + dt)``; ``volt``
    (B,) is the period's voltage, ``acc`` and ``fext`` (B or 1,) the step's arm acceleration and average
    pulse force, ``lift`` (B or 1,) the lift-off times. The batch-wide tests (``any``, ``all``) are taken over
    ``members``, as numpy's step takes them over its batch. ``w`` (8, B) float and ``m`` (6, B) bool are work.
    """
    n = members.shape[0]
    u0 = w[0]
    load = w[1]
    sgn = w[2]
    accel = w[3]
    u1 = w[4]
    sign_load = w[5]
    beyond = m[0]
    holds = m[1]
    frozen = m[2]
    reverse = m[3]
    supported = m[4]
    hit = m[5]
    # --- motor + worm drive (gripper._motor), and the flags the later blocks take over the batch
    any_beyond = False
    any_gone = False
    all_supported = True
    any_supported = False
    for i in range(n):
        b = members[i]
        v_ss = C[KV, b] * _min(_max(volt[b], C[NVLIM, b]), C[VLIM, b])
        dv0 = v[b] - v_ss
        v[b] = v_ss + dv0 * C[DECAY, b]
        xb = x[b] + (v_ss * C[DT, b] + dv0 * C[LAG, b])
        x[b] = xb
        beyond[b] = (xb > C[XMAX, b]) | (xb < 0.0)
        any_beyond |= beyond[b]
        any_gone |= dropped[b]
        supported[b] = t < _at(lift, b)
        all_supported &= supported[b]
        any_supported |= supported[b]
    some_supported = (not all_supported) and any_supported
    # --- travel limits, contact force (zero once the object is gone), the load and whether it holds
    all_frozen = True
    any_frozen = False
    for i in range(n):
        b = members[i]
        if any_beyond:
            x[b] = _min(_max(x[b], 0.0), C[XMAX, b])
            if beyond[b]:
                v[b] = 0.0
        f = C[STIFF, b] * _max(x[b] - C[GAP, b], 0.0)
        if any_gone and dropped[b]:
            f = 0.0
        force[b] = f
        u0[b] = u[b]
        if not all_supported:
            ld = C[MASS, b] * (GRAVITY_M_S2 + _at(acc, b)) + _at(fext, b)
            load[b] = ld
            holds[b] = abs(ld) <= C[TWO_MU_S, b] * f
            fr = (u[b] == 0.0) & holds[b]
            if any_gone:
                fr = fr | dropped[b]
            if some_supported:
                fr = fr | supported[b]
            frozen[b] = fr
            all_frozen &= fr
            any_frozen |= fr
    # --- stick/slip of the object (gripper._slip)
    moved = (not all_supported) and (not all_frozen)
    if moved:
        any_reverse = False
        for i in range(n):
            b = members[i]
            sl = _sign(load[b])
            sign_load[b] = sl
            sg = sl if u0[b] == 0.0 else _sign(u0[b])
            sgn[b] = sg
            a = (load[b] - sg * (C[TWO_MU_K, b] * force[b])) / C[MASS, b]
            accel[b] = a
            u1[b] = u0[b] + a * C[DT, b]
            reverse[b] = u1[b] * sg < 0.0
            any_reverse |= reverse[b]
        for i in range(n):
            b = members[i]
            dtb = C[DT, b]
            if not any_reverse:
                ub = u1[b]
                ds = 0.5 * (u0[b] + u1[b]) * dtb
                dpath = abs(ds)
            else:
                rv = reverse[b]
                t_star = -u0[b] / accel[b] if rv else dtb
                ds1 = 0.5 * (u0[b] + (0.0 if rv else u1[b])) * t_star
                rest = dtb - t_star
                acc2 = (load[b] - sign_load[b] * (C[TWO_MU_K, b] * force[b])) / C[MASS, b]
                u2 = 0.0 if holds[b] else acc2 * rest
                ds2 = 0.5 * u2 * rest
                ub = u2 if rv else u1[b]
                ds = ds1 + (ds2 if rv else 0.0)
                dpath = abs(ds1) + (abs(ds2) if rv else 0.0)
            if any_frozen and frozen[b]:
                ub = 0.0
                ds = 0.0
                dpath = 0.0
            u[b] = ub
            s[b] = s[b] + ds
            path[b] = path[b] + dpath * 1000.0
    # --- outcomes (latched); nothing can drop while supported
    t_end = t + dt
    if not all_supported:
        any_hit = False
        for i in range(n):
            b = members[i]
            h = force[b] <= 0.0
            if moved:
                h = h | (abs(s[b]) > C[FLEN, b])
            if some_supported:
                h = h & (not supported[b])
            hit[b] = h
            any_hit |= h
        if any_hit:
            any_new = False
            for i in range(n):
                b = members[i]
                gone = dropped[b]
                now = gone | hit[b]
                dropped[b] = now
                hit[b] = now ^ gone  # the new drops, from here on
                any_new |= hit[b]
            if any_new:
                for i in range(n):
                    b = members[i]
                    if hit[b]:
                        dropped_at[b] = t_end
                    if dropped[b]:
                        force[b] = 0.0
                        u[b] = 0.0
    any_squeeze = False
    for i in range(n):
        b = members[i]
        beyond[b] = force[b] > C[CRUSH, b]  # squeeze, from here on
        any_squeeze |= beyond[b]
    if any_squeeze:
        any_new = False
        for i in range(n):
            b = members[i]
            was = crushed[b]
            now = was | beyond[b]
            crushed[b] = now
            beyond[b] = now ^ was
            any_new |= beyond[b]
        if any_new:
            for i in range(n):
                b = members[i]
                if beyond[b]:
                    crushed_at[b] = t_end


@njit(cache=True, nogil=True, error_model="numpy")
def advance_period_where(C, x0, v0, u, dropped, crushed, volt, g_max, f_max, supported, x, v, force, ok):
    """:func:`nfgrip_cli.plant.gripper.advance_period_where` of every element (its answer is the element's
    own): the macro step's ``x``, ``v`` and ``force`` into those arrays, and ``ok``; ``C`` is the period's
    coefficients, ``g_max``/``f_max``/``supported`` (B or 1,) the period's bounds. Returns the count of ``ok``."""
    B = x0.shape[0]
    all_supported = True
    for b in range(B):
        all_supported &= _at(supported, b)
    n_ok = 0
    for b in range(B):
        xa = x0[b]
        va = v0[b]
        v_ss = C[KV, b] * _min(_max(volt[b], C[NVLIM, b]), C[VLIM, b])
        dv0 = va - v_ss
        vb = v_ss + dv0 * C[DECAY, b]
        xb = xa + (v_ss * C[DT, b] + dv0 * C[LAG, b])
        lo = _min(xa, xb)
        hi = _max(xa, xb)
        if va * vb < 0.0:  # v passes 0 inside the period; x0 + tau v0 bounds the extreme
            ext = xa + C[TAU, b] * va
            lo = _min(lo, ext)
            hi = _max(hi, ext)
        good = ((va == 0.0) & (v_ss == 0.0)) | ((lo > MACRO_MARGIN) & (hi < C[XMAX, b] - MACRO_MARGIN))
        gone = dropped[b]
        good = good & (gone | crushed[b] | (C[STIFF, b] * (hi - C[GAP, b]) < C[CRUSH, b] - MACRO_MARGIN))
        if not all_supported:
            f_min = C[STIFF, b] * (lo - C[GAP, b])
            ld = C[MASS, b] * _at(g_max, b) + _at(f_max, b)
            good = good & (gone | _at(supported, b) | ((u[b] == 0.0) & (ld < C[TWO_MU_S, b] * f_min - MACRO_MARGIN)))
        f = C[STIFF, b] * _max(xb - C[GAP, b], 0.0)
        x[b] = xb
        v[b] = vb
        force[b] = 0.0 if gone else f
        ok[b] = good
        if good:
            n_ok += 1
    return n_ok


@njit(cache=True, nogil=True, error_model="numpy")
def period(
    C,
    Cp,
    has_period,
    few,
    prev_f,
    prev_b,
    out_f,
    out_b,
    volt,
    acc,
    acc_row,
    fext,
    fext_row,
    ts,
    j0,
    n_sub,
    dt,
    lift,
    g_max,
    f_max,
    supported,
    ok,
    w,
    m,
):
    """The plant's part of :meth:`nfgrip_cli.sim.rollout.Sim.step` for one control period, from the state
    ``prev`` to ``out`` (``*_f`` (8, B): x, v, u, s, path, force, dropped_at, crushed_at; ``*_b`` (2, B):
    dropped, crushed).

    With ``has_period`` the macro step (:func:`advance_period_where`, coefficients ``Cp``) where it is exact
    (``ok``); the others take the ``n_sub`` physics steps (:func:`advance`, coefficients ``C``) from ``j0`` —
    one at a time when at most ``few`` need them (``few = 0``: never), else all elements together, then merged
    with the macro step where ``ok``. Physics step ``j`` reads ``acc[j - acc_row]`` and ``fext[j - fext_row]``
    (rows of length B or 1) and starts at ``ts[j]``. Returns how many elements took the macro step and whether
    they were taken one at a time (``Sim.step``'s counters)."""
    B = prev_f.shape[1]
    for f in range(8):  # (whole-array assignments cost seconds of compile time each: loops)
        for b in range(B):
            out_f[f, b] = prev_f[f, b]
    for f in range(2):
        for b in range(B):
            out_b[f, b] = prev_b[f, b]
    n_ok = 0
    macro = np.empty((3, B))  # the macro step's x, v and force
    if has_period:
        n_ok = advance_period_where(
            Cp, prev_f[0], prev_f[1], prev_f[2], prev_b[0], prev_b[1], volt, g_max, f_max, supported,
            macro[0], macro[1], macro[2], ok,
        )  # fmt: skip
    one = has_period and 0 < B - n_ok <= few
    if n_ok == B or one:  # the macro step's state; then the few others' physics steps one by one
        for b in range(B):
            out_f[0, b] = macro[0, b]
            out_f[1, b] = macro[1, b]
            out_f[5, b] = macro[2, b]
        if n_ok == B:
            return n_ok, False
        member = np.empty(1, dtype=np.int64)
        for b in range(B):
            if ok[b]:
                continue
            out_f[0, b] = prev_f[0, b]
            out_f[1, b] = prev_f[1, b]
            out_f[5, b] = prev_f[5, b]
            member[0] = b
            for j in range(j0, j0 + n_sub):
                advance(
                    member, C, out_f[0], out_f[1], out_f[2], out_f[3], out_f[4], out_f[5], out_b[0], out_f[6],
                    out_b[1], out_f[7], volt, acc[j - acc_row], fext[j - fext_row], ts[j], dt, lift, w, m,
                )  # fmt: skip
        return n_ok, True
    members = np.arange(B)
    for j in range(j0, j0 + n_sub):
        advance(
            members, C, out_f[0], out_f[1], out_f[2], out_f[3], out_f[4], out_f[5], out_b[0], out_f[6],
            out_b[1], out_f[7], volt, acc[j - acc_row], fext[j - fext_row], ts[j], dt, lift, w, m,
        )  # fmt: skip
    if n_ok > 0:  # gripper.merge_states(ok, macro step, physics steps)
        for b in range(B):
            if ok[b]:
                out_f[0, b] = macro[0, b]
                out_f[1, b] = macro[1, b]
                out_f[5, b] = macro[2, b]
                out_f[2, b] = prev_f[2, b]
                out_f[3, b] = prev_f[3, b]
                out_f[4, b] = prev_f[4, b]
                out_f[6, b] = prev_f[6, b]
                out_f[7, b] = prev_f[7, b]
                out_b[0, b] = prev_b[0, b]
                out_b[1, b] = prev_b[1, b]
    return n_ok, False


# ---------------------------------------------------------------- the sensors and the grip state

GAIN, OFFSET, STUCK, DEAD, NOISE = range(5)  # plant.sensors.FAULT_KINDS, in its order
NOT_TOUCHING, SLIPPING, CRUSHING, OK = range(4)  # plant.gripper's grip-state codes


@njit(cache=True, nogil=True, error_model="numpy")
def read_channel(x, kinds, values, starts, ends, n_faults, t, noise, k, last, has_last, lo, hi, res, divisor, out):
    """:func:`nfgrip_cli.plant.sensors.read_channel` (array backend) of one channel that every element shares:
    the true values ``x`` (B or 1,) into ``out`` (B,). The channel's faults in list order (``kinds`` as
    :data:`GAIN` ...), each where ``starts <= t < ends``; the ``j``-th noise fault adds ``value`` times
    ``noise[k, j, :]``; a stuck fault with a NaN value holds ``last`` (0 without a last reading); then the
    clip to ``[lo, hi]`` and the rounding to ``res`` (``floor(x / res + 0.5)``, over ``divisor`` when it is
    one over a whole number, else times ``res``; none when ``res <= 0``)."""
    B = out.shape[0]
    for b in range(B):
        out[b] = _at(x, b)
    j = 0
    for f in range(n_faults):
        kind = kinds[f]
        if kind == NOISE:
            j += 1
        if not (starts[f] <= t and t < ends[f]):
            continue
        value = values[f]
        for b in range(B):
            if kind == GAIN:
                out[b] = value * out[b]
            elif kind == OFFSET:
                out[b] = out[b] + value
            elif kind == STUCK:
                if value != value:
                    out[b] = last[b] if has_last else 0.0
                else:
                    out[b] = value
            elif kind == DEAD:
                out[b] = 0.0
            else:
                out[b] = out[b] + value * noise[k, j - 1, b]
    for b in range(B):
        a = _min(_max(out[b], lo), hi)
        if res > 0.0:
            q = np.floor(a / res + 0.5)
            a = q / divisor if divisor != 0 else q * res
        out[b] = a


@njit(cache=True, nogil=True, error_model="numpy")
def observe(
    instant,
    has_prev,
    prev_path,
    state_f,
    dropped,
    period_s,
    accel,
    t,
    k,
    kinds,
    values,
    starts,
    ends,
    n_faults,
    ranges,
    divisors,
    noise_slip,
    noise_force,
    noise_accel,
    last,
    has_last,
    slip_threshold,
    crush_warning,
    readings,
    grip,
    work,
):
    """:meth:`nfgrip_cli.sim.rollout.Sim._observe`'s numbers for a batch whose elements share their faults:
    the slip, force and acceleration readings into ``readings`` (3, B) and the grip-state codes into
    ``grip`` (B,) int8, from the state after the step ``state_f`` (the (8, B) rows of :func:`period`).

    The slip sensor reads :func:`~nfgrip_cli.sim.observation.true_slip` (``instant``: ``|u|`` in mm/s where
    ``F > 0``; the encoder: the slip path over the period, 0 without ``prev_path``), the force sensor
    ``1000 F``, the accelerometer ``accel`` (B or 1,); each through its channel (row ``i`` of the fault
    tables, ``ranges`` (3, 3): lo, hi, resolution). The grip code is
    :func:`nfgrip_cli.plant.gripper.grip_code`. ``last`` (3, B) are the previous readings; ``work`` (2, B)."""
    B = state_f.shape[1]
    slip = work[0]
    force = work[1]
    for b in range(B):
        f = state_f[5, b]
        if instant:
            slip[b] = abs(state_f[2, b]) * 1000.0 if f > 0.0 else 0.0
        elif has_prev:
            slip[b] = (state_f[4, b] - prev_path[b]) / period_s
        else:
            slip[b] = 0.0
        force[b] = f * 1000.0
    for i in range(3):
        x = slip if i == 0 else force if i == 1 else accel
        noise = noise_slip if i == 0 else noise_force if i == 1 else noise_accel
        read_channel(
            x, kinds[i], values[i], starts[i], ends[i], n_faults[i], t, noise, k, last[i], has_last,
            ranges[i, 0], ranges[i, 1], ranges[i, 2], divisors[i], readings[i],
        )  # fmt: skip
    for b in range(B):
        f = state_f[5, b]
        code = SLIPPING if abs(state_f[2, b]) * 1000.0 > _at(slip_threshold, b) else OK
        if f > _at(crush_warning, b):
            code = CRUSHING
        if f <= 0.0 or dropped[b]:
            code = NOT_TOUCHING
        grip[b] = code
