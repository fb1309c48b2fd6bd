r"""When an on-line learner's critic has diverged: the bound on ``|r̂|`` and on the critic's weights.

Numpy only. The one owner of the rule; both interaction loops (:mod:`.loop`, :mod:`.scalar`) call
:func:`crossed` at the end of every learning interaction.

A critic that converges estimates the discounted return, whose size can not exceed ``V = R / (1 - gamma)``
with ``R`` the largest ``|r|`` of one step. Then ``|r̂| = |r + gamma v(t) - v(t-1)|`` can not exceed
``R + (1 + gamma) V``. The critic's weights bound what it can say: with its inputs and hidden outputs in
[0, 1], ``|v| <= sum_i |b_i| + sum_j |c_j|`` (its *reach*) over its whole input range. A learner has
**diverged** once, with a margin of :data:`MARGIN`,

* the largest ``|r̂|`` of an interaction exceeds ``MARGIN * (R + (1 + gamma) V)``, or
* the critic's reach after it exceeds ``MARGIN * V``, or
* a value turned non-finite (then learning stops there, as before).

``R`` is the larger of the reward's declared bound (``r_max``: :class:`~.reward.SlipReward`'s is its failure
reward or a full-range slip reading times the period, whichever is larger; 10 by default), the largest
``|r|`` the learner received in the interaction (what a learner adds, the limiter's path cost, counts), and
1 (one reward unit). With the chapter's constants (gamma 0.47, R 10) the bounds are |r̂| <= 377 and a reach
of 189; with the eligibility constants (gamma = exp(-17 ms / 0.5 s), |r̂| clipped to 2) the reach bound is
about 3,000. The flag stays set for the rest of the trial; it reports, it does not stop learning (only a
non-finite value does), so the learned numbers are what they would be without it.
"""

from __future__ import annotations

import math

import numpy as np

from ...fuzzy.defuzz import BoolArray
from ...fuzzy.membership import FloatArray

MARGIN = 10.0
"""how far beyond the bound of a converging critic a learner may go before it is flagged"""


def reward_bound(reward: object, largest_seen: FloatArray) -> FloatArray:
    """``R`` per learner: the reward's declared ``r_max`` (if any), the largest ``|r|`` seen, at least 1."""
    declared = float(getattr(reward, "r_max", 0.0) or 0.0)
    return np.maximum(np.maximum(np.nan_to_num(largest_seen, nan=0.0, posinf=0.0), declared), 1.0)


def bounds(r_max: FloatArray, gamma: float) -> tuple[FloatArray, FloatArray]:
    """(the bound on ``|r̂|``, the bound on the critic's reach) for ``R = r_max`` (``inf`` for gamma >= 1)."""
    r = np.asarray(r_max, dtype=float)
    if gamma >= 1.0:
        inf = np.full_like(r, math.inf)
        return inf, inf
    v = r / (1.0 - gamma)
    return MARGIN * (r + (1.0 + gamma) * v), MARGIN * v


def reach(b: FloatArray, c: FloatArray) -> FloatArray:
    """The largest ``|v|`` the critics' weights allow (``(B, n)`` direct and ``(B, H)`` output weights): ``(B,)``."""
    with np.errstate(invalid="ignore", over="ignore"):
        return np.asarray(np.abs(b).sum(axis=-1) + np.abs(c).sum(axis=-1))


def crossed(max_abs_rhat: FloatArray, critic_reach: FloatArray, r_max: FloatArray, gamma: float) -> BoolArray:
    """Which learners are beyond either bound (NaN counts as beyond): ``(B,)``."""
    rb, wb = bounds(r_max, gamma)
    with np.errstate(invalid="ignore"):
        return np.asarray(~(np.asarray(max_abs_rhat) <= rb) | ~(np.asarray(critic_reach) <= wb))
