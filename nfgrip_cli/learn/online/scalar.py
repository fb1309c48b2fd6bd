r"""One learner's interaction on Python floats: :func:`~.loop.run_interaction`'s loop for ``B = 1``, GARIC.

Everything that is one number per learner — the SAM, the critic (a few inputs, fewer than 8 hidden units),
r̂, the bookkeeping — is computed on Python floats, the plant's signals read as floats
(``sim.signal_row``), and the actor's ``(P, K)`` arrays are worked by
:func:`~.actor.one_actor` (the compiled kernels, or numpy): the same IEEE operations in the same order as
the batched loop, with numpy's conventions where Python's differ (:func:`np_max`/:func:`np_min`/
:func:`np_sign`; sums start from ``0.0`` and add in turn, as numpy does below 8 terms; ``exp`` is numpy's,
which gives a scalar the bits it gives an array element). So it leaves what the batched loop leaves with
``B = 1``, in a fraction of the time (numpy's per-call cost dwarfs arithmetic on one-element arrays).
``tests/golden_online.py`` holds it to that: its one-learner configurations run here, and the same
configurations on the batched loop (``NFGRIP_BATCHED_ONE=1``) must give the same hashes.

It serves a learner whose action is its rule model's output on the loop signals, applied to the motor
and scored as the perturbation taken (GARIC and the hybrid: ``OnlineLearner.scalar_path``).
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from typing import Any

import numpy as np

from ...fuzzy.membership import FloatArray
from ...sim.metrics import settle_index
from ...sim.observation import SIGNAL_ROW
from ...sim.rollout import Sim
from .actor import one_actor
from .critic import NORMALISE
from .loop import LoopConstants, OnlineLearner, OnlineState, Recorder, _Tally


def np_max(a: float, b: float) -> float:
    """``np.maximum`` of two floats: the second on a tie (``-0.0`` vs ``0.0``), NaN if either is."""
    return a if (a > b or a != a) else b


def np_min(a: float, b: float) -> float:
    """``np.minimum`` of two floats: the second on a tie, NaN if either is."""
    return a if (a < b or a != a) else b


def np_sign(x: float) -> float:
    """``np.sign`` of a float (``0.0`` for either zero, NaN for NaN)."""
    return 1.0 if x > 0.0 else -1.0 if x < 0.0 else x if x != x else 0.0


def seq_sum(terms: Iterable[float]) -> float:
    """numpy's sum of fewer than 8 numbers, in a row or down a middle axis: ``0.0`` plus each in turn."""
    total = 0.0
    for t in terms:
        total += t
    return total


def learn_one(
    learner: OnlineLearner,
    state: OnlineState,
    sim: Sim,
    rew: Any,
    res: Any,
    z: list[float],
    hold: int,
    c: LoopConstants,
    lam: float,
    recorder: Recorder | None,
    regrip_support: FloatArray,
    tally: _Tally,
) -> None:
    """The learning loop of :func:`~.loop.run_interaction` for one learner (see the module docstring); leaves
    the learner in ``state`` and its sums in ``tally``.

    One function on purpose: the per-period Python calls a split would add are the cost this path removes.
    """
    actor, critic = state.actor, state.critic
    inputs = critic.inputs
    # where each actor and critic input is in ``sim.signal_row`` (the critic's voltage: the applied one, -1)
    actor_at = [SIGNAL_ROW.index(n) for n in actor.input_names]
    critic_at = [-1 if n == "voltage" else SIGNAL_ROW.index(n) for n in inputs]
    norm = [(lo, hi, hi - lo) for lo, hi in (NORMALISE[n] for n in inputs)]
    which_u = inputs.index("voltage")
    u_scale = 1.0 / (NORMALISE["voltage"][1] - NORMALISE["voltage"][0])
    # the critic on Python floats: ``caT[j][i]`` is a[i, j] (a hidden unit's input weights in a row)
    caT: list[list[float]] = critic.a[0].T.tolist()  # (H, n)
    cb: list[float] = critic.b[0].tolist()
    cc: list[float] = critic.c[0].tolist()
    H = len(cc)
    gamma, clip_r, sigma0, sigma_lo, sigma_hi = c.gamma, c.rhat_clip, c.sigma0, c.sigma_min, c.sigma_max
    sign, chapter_sgn, value_actor, current = c.sign, c.critic.chapter_sgn, c.value_rule, c.current
    beta1, beta2, eta, mom_rate = c.critic.beta1, c.critic.beta2, c.eta, c.momentum
    lo_u, hi_u = learner.bounds
    beyond = float(np.finfo(float).max)
    exp = np.exp
    diverged = bool(state.diverged[0])
    one = one_actor(state, value_actor)
    started = False
    failures, failed_at = 0, math.nan
    total_r = sum_rhat = n_rhat = slip = max_r = max_rhat = 0.0
    rhat_prev = 0.0
    path = sim.slip_path_one_mm
    prev_x: list[float] = []
    prev_y: list[float] = []
    prev_dy: list[float] = []
    prev_v = prev_s = 0.0
    one_true = np.ones(1, dtype=bool)
    settle_k = settle_index(sim.sample_times(), float(sim.sample_times()[-1]) + sim.period_s)
    with np.errstate(over="ignore", invalid="ignore"):
        for k in range(sim.n_steps):
            if k == settle_k or k == sim.n_steps - 1:
                tally.mark(sim, k, settle_k)
            sig_before = res.signals if recorder is not None else None
            row = sim.signal_row
            values = [row[i] for i in actor_at]
            f = one.forward(values)
            # the SAM
            spread = exp(-np_min(np_max(rhat_prev, -clip_r), clip_r)).item()
            sigma = sigma0 * np_min(np_max(spread, sigma_lo), sigma_hi)
            if not math.isfinite(sigma):
                sigma = beyond
            applied = np_min(np_max(f + sigma * z[k // hold], lo_u), hi_u)
            s = (applied - f) / sigma if sigma > 0.0 else 0.0
            res = sim.step(applied)
            slip += sim.slip_path_one_mm - path
            r = res.reward[0].item()
            failed = bool(rew.failed[0])
            # the critic after the step (its inputs clipped and scaled to [0, 1], as Critic.features_with)
            row = sim.signal_row
            x_now = []
            for i, (lo, hi, span) in zip(critic_at, norm, strict=True):
                raw = applied if i < 0 else row[i]
                x_now.append((np_min(np_max(raw, lo), hi) - lo) / span)
            neg = []
            for col in caT:
                h = 0.0
                for xi, a in zip(x_now, col, strict=True):
                    h += xi * a
                neg.append(-h)
            y_now = [1.0 / (1.0 + e) for e in exp(neg).tolist()]
            v_b = v_c = 0.0
            for bi, xi in zip(cb, x_now, strict=True):
                v_b += bi * xi
            for ci, yi in zip(cc, y_now, strict=True):
                v_c += ci * yi
            v_now = v_b + v_c
            if started:
                target = 0.0 if failed else gamma * v_now
                rhat = np_min(np_max(sign * r + target - prev_v, -clip_r), clip_r)
                if not math.isfinite(rhat):
                    diverged = True
                learning = not diverged
                if not learning:
                    rhat = 0.0
                # the critic's three formulas (rhat is 0 where not learning, as in Critic.update)
                if chapter_sgn:
                    hidden = [dy if ci > 0.0 else dy * 0.0 for dy, ci in zip(prev_dy, cc, strict=True)]
                else:
                    hidden = [dy * np_sign(ci) for dy, ci in zip(prev_dy, cc, strict=True)]
                r1, r2 = beta1 * rhat, beta2 * rhat
                s_paired = s if current else prev_s
                rows = zip(caT, [r1 * h for h in hidden], strict=True)
                caT = [[a + rh * xi for a, xi in zip(col, prev_x, strict=True)] for col, rh in rows]
                cb = [bi + r2 * xi for bi, xi in zip(cb, prev_x, strict=True)]
                cc = [ci + r2 * yi for ci, yi in zip(cc, prev_y, strict=True)]
                if value_actor:
                    slope = seq_sum(cc[j] * prev_y[j] * (1.0 - prev_y[j]) * caT[j][which_u] for j in range(H))
                    dvdu = (cb[which_u] + slope) * u_scale
                    finite = one.learn(0, mom_rate, rhat * s_paired * dvdu, eta, learning, current)
                else:
                    finite = one.learn(1, lam, (1.0 - lam) * s_paired, eta * rhat, learning, current)
                if learning and not finite:
                    diverged = True
                sum_rhat += rhat
                n_rhat += 1.0
                if not abs(rhat) <= max_rhat:  # NaN too (the batched loop's np.maximum keeps it)
                    max_rhat = abs(rhat)
            else:
                rhat = 0.0
            total_r += r
            if not abs(r) <= max_r:
                max_r = abs(r)
            rhat_prev = 0.0 if failed else rhat
            prev_x, prev_y, prev_v, prev_s = x_now, y_now, v_now, s
            one.shift()
            prev_dy = [y * (1.0 - y) for y in y_now]
            started = not failed
            if recorder is not None:
                recorder(np.array([values]), np.array([applied]), sig_before, np.array([failed]))
            if failed:
                if c.restart_rates is not None:  # the decay's count restarts at the failure
                    eta, beta1, beta2, sigma0 = c.restart_rates
                if failed_at != failed_at:
                    failed_at = res.t_s
                failures += 1
                if not res.truncated:  # the operator hands the object back: grip anew
                    rew.restart(one_true)
                    res = sim.regrip(one_true, regrip_support)
            path = sim.slip_path_one_mm
    one.finish()
    critic.a, critic.b, critic.c = np.array([caT]).transpose(0, 2, 1).copy(), np.array([cb]), np.array([cc])
    state.diverged[0] = diverged
    tally.failures[0], tally.failed_at[0], tally.slip[0] = failures, failed_at, slip
    tally.total_r[0], tally.sum_rhat[0], tally.n_rhat[0] = total_r, sum_rhat, n_rhat
    tally.max_abs_r[0], tally.max_abs_rhat[0] = max_r, max_rhat
