r"""On-line reinforcement learning of the rule confidences: GARIC (Section 5.4.2, Figures 5.5–5.7).

Numpy only. ``B`` learners run side by side (one per seed, say): each has its own confidences, critic,
exploration stream and plant; they share nothing, and a learner's numbers do not depend on how many
run beside it (every reduction is per element).

The parts, per learner and control period ``t`` (17 ms):

* **ASN** (actor): the rule model (a :class:`~nfgrip_cli.fuzzy.FuzzyNetwork`, or a
  :class:`~nfgrip_cli.fuzzy.hierarchy.Hierarchy`); its output ``f(t)`` is the provisional voltage and its
  confidences are the learned parameters, kept on each rule's simplex of listed consequents after every
  update (:func:`~nfgrip_cli.learn.confidences.project_simplex`).
* **SAM** (stochastic action modifier): the applied voltage is ``y'(t) ~ N(f(t), sigma(t))`` clipped to
  the motor's ±5 V, ``sigma(t) = sigma0 * clip(exp(-r̂(t-1)), sigma_min, sigma_max)`` (V), and
  ``s(t) = (y'(t) - f(t)) / sigma(t)``; a draw may be held for ``hold_s``.
* **AEN** (critic, Figure 5.7): inputs ``x`` = normalised slip (/80 mm/s), force (/2500 mN), applied
  voltage ((V + 5)/10) and, when the actor reads it, acceleration ((a + 20)/40); ``H`` = 5 sigmoid hidden
  units ``y_j = sig(sum_i a_ij x_i)`` and direct input–output weights: ``v = sum_i b_i x_i + sum_j c_j y_j``.
* **internal reinforcement** (eq. 2): ``r̂ = 0`` at the start; ``sign*r(t) - v(t-1)`` on failure;
  ``sign*r(t) + gamma v(t) - v(t-1)`` otherwise, with ``sign = -1`` as printed (``reinforcement_sign:
  chapter``) or ``+1`` (``garic``, the consistent sign for a reward to be maximised).
* **AEN update** (the chapter's three formulas, ``beta1``, ``beta2``, with ``sgn(c) in {0, 1}`` as printed
  or ``{-1, 1}``, ``sgn: chapter | garic``), with the previous step's inputs and hidden outputs.
* **ASN update** (eq. 1): ``Δw(n) = eta sum_k m^(n-k) r̂(k) s(k) dv(k)/dw``, i.e. a running sum
  ``e = m e + r̂ s dv/dw`` and ``Δw = eta e`` (``actor: value``, ``dv/dw = dv/du · du/dw`` through the
  critic's voltage input). The alternative ``actor: output`` is the eligibility rule
  ``Δw = eta r̂ e``, ``e = lambda e + s du/dw`` with ``lambda = exp(-period / trace_s)``: credit goes to
  the perturbation actually taken, not to the critic's opinion of the voltage.

Credit assignment: the TD error computed after period ``k``'s step, ``r(k) + gamma v(x(k+1)) - v(x(k))``,
scores the action of period ``k``. With ``pairing: current`` the actor's update made then uses that
action's ``s`` and ``du/dw``; with ``previous`` (the default, as nfgrip always did) those of period
``k - 1``, one period before the action scored — the trace rule's 0.3 s spreads the credit over earlier
periods anyway. The chapter's eq. (1) pairs ``r̂(k)`` with ``s(k)``; the limiter's learner pairs the TD
error with period ``k``'s own draw.

A **trial** is a sequence of interactions (Section 5.5: about 6 s each, each with the experimenter's
disturbances); the weights carry over and so does the plant: a learner that still holds its object
goes on holding it (no support), one whose object was dropped or crushed re-grips from open fingers
(the object supported until lift-off). On a **failure** (the measured force falls to zero after
contact — how the chapter's system detects a drop — or a crush, which the chapter's operator signals)
the update with the failure branch of eq. (2) is made, the gripper grips anew at once (fingers open, the
object on its support for the scenario's lift-off time: the operator hands it back) and the next step
is a start state (r̂ = 0). The encoder's first reading of an interaction is 0 (it starts counting
there).

Across interactions (issue 9, "GARIC drift"; both off by default): the rates may decay
(``decay_interactions``: interaction ``i`` runs with eta, beta1, beta2 times ``1 / (1 + i / N)``;
``exploration_decay_interactions``: sigma0 likewise; :func:`params_at`), and a stop rule may deploy a
learner (``stop_after_held = K``: after ``K`` held interactions in a row it runs greedy and frozen, as
``learn=False``, until an interaction with a failure — what the chapter's system sees — then learns
again). Both live in :func:`train_garic`; the step loop receives the constants of the interaction
unchanged, and a batch with deployed and learning learners runs as two sub-batches (:func:`_run_split`).

Speed, without changing a bit of any result (``tests/golden_online.py`` holds the hashes of every
learned array, the critic, the plant state and the logs over flat and hierarchical actors, one learner
and batches): the confidences are projected only where a row's input changed, all blocks in one call
(:class:`~nfgrip_cli.learn.online.actor.RowProjector`); one learner runs :func:`_learn_one`, the same loop
with its scalars on Python floats and its actor on the compiled kernels of :mod:`.kernels` (numba;
``NFGRIP_NO_JIT=1`` or no numba: numpy, the same numbers; :func:`~nfgrip_cli.learn.online.actor.one_actor`);
the simulator steps only the plants that need their physics steps (:class:`~nfgrip_cli.sim.rollout.Sim`).
"""

from __future__ import annotations

import functools
import math
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass, field, fields, replace
from typing import Any, Literal

import numpy as np
from numpy.typing import NDArray

from ..errors import InputError
from ..fuzzy import FuzzyNetwork
from ..fuzzy.defuzz import BoolArray
from ..fuzzy.hierarchy import Hierarchy
from ..fuzzy.membership import FloatArray
from ..plant.gripper import PlantState, initial_state, merge_states
from ..sim.rollout import SIGNAL_ROW, Sim, SimSetup
from .online.actor import BatchedActor, one_actor

Sign = Literal["chapter", "garic"]
Actor = Literal["value", "output"]
Pairing = Literal["previous", "current"]


@dataclass(frozen=True)
class GaricParams:
    """GARIC's constants; the defaults are the chapter's where it gives them."""

    gamma: float = 0.47
    """discount per control period (chapter: 0.47)"""
    beta1: float = 0.68
    """critic's hidden-layer rate (chapter)"""
    beta2: float = 0.45
    """critic's output-layer rate (chapter)"""
    eta: float = 0.75
    """actor's learning rate (chapter)"""
    momentum: float = 0.75
    """m of eq. (1) (chapter); used by ``actor: value``"""
    hidden: int = 5
    """critic hidden units (chapter: 5)"""
    reinforcement_sign: Sign = "chapter"
    """eq. (2) as printed (-r) or GARIC's (+r)"""
    sgn: Sign = "chapter"
    """sgn(c) in the critic update: 1 if positive else 0 (chapter) or ±1 (GARIC)"""
    sigma0_v: float = 1.0
    """exploration scale, V (the chapter's sigma = exp(-r̂) is in volts: 1)"""
    sigma_min: float = 0.0
    """clip of exp(-r̂) from below"""
    sigma_max: float = math.inf
    """clip of exp(-r̂) from above"""
    rhat_clip: float = math.inf
    """|r̂| is clipped to this before it is used"""
    actor: Actor = "value"
    """``value``: eq. (1) with dv/dw (chapter); ``output``: eligibility trace of s du/dw"""
    trace_s: float = 0.3
    """eligibility time constant of ``actor: output``, s"""
    hold_s: float = 0.0
    """an exploration draw is held this long, s (0: a new draw every period)"""
    pairing: Pairing = "previous"
    """the actor's update after period k's step (the TD error of period k's action) uses the SAM's s and
    du/dw of period k - 1 (``previous``, as nfgrip has always done) or of period k (``current``)"""
    critic_init: float = 0.1
    """the critic's weights start uniform in [-critic_init, critic_init]"""
    decay_interactions: float = math.inf
    """across interactions: in interaction ``i`` (from 0) eta, beta1 and beta2 are scaled by
    ``1 / (1 + i / decay_interactions)`` (inf: no decay, the chapter)"""
    exploration_decay_interactions: float = math.inf
    """the same schedule for the SAM's sigma0 (inf: no decay)"""
    stop_after_held: int = 0
    """the stop rule: a learner that has held this many interactions in a row is deployed (greedy, not
    learning) until its next failure, after which it learns again (0: never stop)"""

    def __post_init__(self) -> None:
        problems = []
        for name in ("decay_interactions", "exploration_decay_interactions"):
            v = getattr(self, name)
            if not v > 0.0:
                problems.append(f"{name} must be > 0 (inf: no decay), not {v}")
        if int(self.stop_after_held) != self.stop_after_held or self.stop_after_held < 0:
            problems.append(f"stop_after_held must be a whole number >= 0 (0: never), not {self.stop_after_held}")
        for name in ("gamma",):
            v = getattr(self, name)
            if not (math.isfinite(v) and 0.0 <= v <= 1.0):
                problems.append(f"{name} must be in [0, 1], not {v}")
        for name in ("beta1", "beta2", "eta", "sigma0_v", "trace_s", "critic_init"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v >= 0.0):
                problems.append(f"{name} must be a finite number >= 0, not {v}")
        if not (math.isfinite(self.momentum) and 0.0 <= self.momentum < 1.0):
            problems.append(f"momentum must be in [0, 1), not {self.momentum}")
        if not (self.sigma_min >= 0.0 and self.sigma_max >= self.sigma_min):
            problems.append("sigma_min must be >= 0 and sigma_max >= sigma_min")
        if not self.rhat_clip > 0.0:
            problems.append(f"rhat_clip must be > 0, not {self.rhat_clip}")
        if not (math.isfinite(self.hold_s) and self.hold_s >= 0.0):
            problems.append(f"hold_s must be >= 0, not {self.hold_s}")
        if int(self.hidden) != self.hidden or self.hidden < 1:
            problems.append(f"hidden must be a whole number >= 1, not {self.hidden}")
        if self.reinforcement_sign not in ("chapter", "garic") or self.sgn not in ("chapter", "garic"):
            problems.append('reinforcement_sign and sgn are "chapter" or "garic"')
        if self.pairing not in ("previous", "current"):
            problems.append(f'pairing must be "previous" or "current", not {self.pairing!r}')
        if self.actor not in ("value", "output"):
            problems.append(f'actor must be "value" or "output", not {self.actor!r}')
        if problems:
            raise InputError("; ".join(problems))


# ----------------------------------------------------------------------------- the critic, batched

_NORMALISE = {
    "slip": (0.0, 80.0),
    "force": (0.0, 2500.0),
    "voltage": (-5.0, 5.0),
    "acceleration": (-20.0, 20.0),
}


@functools.cache
def _ranges(inputs: tuple[str, ...]) -> tuple[FloatArray, FloatArray, FloatArray]:
    """(lo, hi, hi - lo) of the critic's inputs, ``(n,)`` each."""
    lo = np.array([_NORMALISE[n][0] for n in inputs])
    hi = np.array([_NORMALISE[n][1] for n in inputs])
    return lo, hi, hi - lo


def _sigmoid(z: FloatArray) -> FloatArray:
    with np.errstate(over="ignore"):  # exp(-z) overflows to inf for z << 0: the sigmoid is then 0
        return np.asarray(1.0 / (1.0 + np.exp(-z)))


@dataclass
class Critic:
    """``B`` action evaluation networks (Figure 5.7): ``v = b·x + c·sig(a^T x)``."""

    inputs: tuple[str, ...]
    a: FloatArray  # (B, n, H)
    b: FloatArray  # (B, n)
    c: FloatArray  # (B, H)

    @staticmethod
    def new(inputs: tuple[str, ...], hidden: int, init: float, rngs: Sequence[np.random.Generator]) -> Critic:
        n = len(inputs)
        draws = [g.uniform(-init, init, size=n * hidden + n + hidden) for g in rngs]
        w = np.stack(draws) if draws else np.zeros((0, n * hidden + n + hidden))
        return Critic(
            inputs,
            w[:, : n * hidden].reshape(-1, n, hidden).copy(),
            w[:, n * hidden : n * hidden + n].copy(),
            w[:, n * hidden + n :].copy(),
        )

    def features(self, signals: dict[str, FloatArray]) -> FloatArray:
        """The normalised inputs x (B, n), each in [0, 1]."""
        cols = []
        for name in self.inputs:
            lo, hi = _NORMALISE[name]
            cols.append((np.minimum(np.maximum(signals[name], lo), hi) - lo) / (hi - lo))
        return np.stack(cols, axis=1)

    def features_with(self, signals: Mapping[str, FloatArray], voltage: FloatArray) -> FloatArray:
        """:meth:`features` of ``signals`` with ``voltage`` for its voltage: the columns stacked first, then
        clipped and normalised together (the same element-wise arithmetic, a few numpy calls instead of
        three per input)."""
        lo, hi, span = _ranges(self.inputs)
        S = np.stack([voltage if name == "voltage" else signals[name] for name in self.inputs], axis=1)
        x: FloatArray = (np.minimum(np.maximum(S, lo), hi) - lo) / span
        return x

    def value(self, x: FloatArray) -> tuple[FloatArray, FloatArray]:
        """(v (B,), hidden outputs y (B, H))."""
        y = _sigmoid((x[:, :, None] * self.a).sum(axis=1))
        return (self.b * x).sum(axis=-1) + (self.c * y).sum(axis=-1), y

    def value_unchecked(self, x: FloatArray) -> tuple[FloatArray, FloatArray]:
        """:meth:`value` for a caller that already ignores overflow (no ``errstate`` of its own)."""
        y = 1.0 / (1.0 + np.exp(-(x[:, :, None] * self.a).sum(axis=1)))
        return (self.b * x).sum(axis=-1) + (self.c * y).sum(axis=-1), y

    def dv_du(self, x: FloatArray, y: FloatArray, which: int, scale: float) -> FloatArray:
        """d v / d (input ``which``, in its physical unit) ``(B,)``; ``scale`` is 1 / (hi - lo)."""
        return (self.b[:, which] + (self.c * y * (1.0 - y) * self.a[:, which, :]).sum(axis=-1)) * scale

    def update(
        self, rhat: FloatArray, x_prev: FloatArray, y_prev: FloatArray, p: GaricParams, active: BoolArray
    ) -> None:
        """The chapter's three formulas with the previous step's x and y, where ``active``."""
        r = np.where(active, rhat, 0.0)
        sg = (self.c > 0.0).astype(float) if p.sgn == "chapter" else np.sign(self.c)
        hidden = (y_prev * (1.0 - y_prev) * sg)[:, None, :]
        self.a = self.a + p.beta1 * r[:, None, None] * hidden * x_prev[:, :, None]
        self.b = self.b + p.beta2 * r[:, None] * x_prev
        self.c = self.c + p.beta2 * r[:, None] * y_prev


# ----------------------------------------------------------------------------- rewards


class SlipReward:
    """``r = -(measured slip distance over the period, mm)`` each step; ``failure_reward`` on a failure.

    A :class:`~nfgrip_cli.sim.rollout.Reward` that knows only what the chapter's system could know: the
    slip sensor's reading times the period, and a drop seen as the measured force falling to zero after
    contact; a crush is the operator's flag (the true crush stands in for it). Like
    :class:`~nfgrip_cli.learn.mdp.MdpReward` it exposes ``failed`` (``(B,)``, latched: afterwards the element
    earns 0) and ``restart(mask)`` (those elements grip anew).
    """

    def __init__(self, control_period_s: float, failure_reward: float = -10.0):
        if not control_period_s > 0:
            raise InputError(f"control_period_s must be > 0, got {control_period_s}")
        self.control_period_s = float(control_period_s)
        self.failure_reward = float(failure_reward)
        self.reset(1)

    def reset(self, batch: int) -> None:
        self.touched = np.zeros(batch, dtype=bool)
        self.failed = np.zeros(batch, dtype=bool)

    def restart(self, mask: BoolArray) -> None:
        """The elements in ``mask`` grip anew (no contact seen yet, not failed)."""
        self.touched = self.touched & ~mask
        self.failed = self.failed & ~mask

    def __call__(
        self, state: PlantState, voltage: FloatArray, next_state: PlantState, readings: Any, grip: Any
    ) -> FloatArray:
        if self.failed.shape == (1,):
            return self._one(readings, next_state)
        force = np.asarray(readings["force"], dtype=float)
        new = ~self.failed & ((self.touched & (force <= 0.0)) | np.asarray(next_state.crushed))
        r = np.where(new, self.failure_reward, -np.asarray(readings["slip"], dtype=float) * self.control_period_s)
        r = np.where(self.failed, 0.0, r)
        self.failed = self.failed | new
        self.touched = self.touched | (force > 0.0)
        return np.asarray(r)

    def _one(self, readings: Any, next_state: PlantState) -> FloatArray:
        """:meth:`__call__` of one learner (the same numbers)."""
        crushed = bool(next_state.crushed[0])
        return np.array([self._scalar(crushed, float(readings["slip"][0]), float(readings["force"][0]))])

    def scalar(self, next_state: PlantState, slip_mm_s: float, force_mn: float) -> float:
        """The reward of one learner from Python numbers (see :class:`~nfgrip_cli.sim.rollout.Reward`)."""
        return self._scalar(bool(next_state.crushed), slip_mm_s, force_mn)

    def _scalar(self, crushed: bool, slip: float, force: float) -> float:
        failed, touched = bool(self.failed[0]), bool(self.touched[0])
        new = not failed and ((touched and force <= 0.0) or crushed)
        r = 0.0 if failed else self.failure_reward if new else -slip * self.control_period_s
        if new:  # the flags change rarely: new arrays only then
            self.failed = np.array([True])
        if not touched and force > 0.0:
            self.touched = np.array([True])
        return r


# ----------------------------------------------------------------------------- interactions


@dataclass(frozen=True, eq=False)
class InteractionLog:
    """What happened to each learner in one interaction (arrays ``(B,)``)."""

    index: int
    held: BoolArray
    """no failure (drop or crush) during the interaction"""
    failures: NDArray[np.int64]
    """failures during the interaction (after each the gripper grips anew)"""
    failed_at_s: FloatArray
    """time of the first failure in the interaction (NaN if none), s"""
    slip_mm: FloatArray
    """true slip distance over the interaction, mm"""
    reward: FloatArray
    """sum of the rewards"""
    mean_rhat: FloatArray
    largest_change: FloatArray
    """largest absolute confidence change over the interaction"""
    diverged: BoolArray
    """the learner's critic has produced non-finite values (its learning stopped there)"""
    weights: tuple[FloatArray, ...] = ()
    """the confidences after the interaction, one ``(B, P, K)`` array per block"""


@dataclass(eq=False)
class GaricState:
    """What carries over from one interaction to the next: the learners and their plants."""

    actor: BatchedActor
    critic: Critic
    trace: list[FloatArray]
    plant: PlantState | None = None
    """where each plant was left (None: every plant starts with open fingers)"""
    regrip: BoolArray | None = None
    """which plants failed (dropped or crushed) and start again with open fingers"""
    support_s: FloatArray | None = None
    """how long each continuing plant's object stays on its support at the next interaction's start, s"""
    diverged: BoolArray = field(default_factory=lambda: np.zeros(0, dtype=bool))
    """learners whose critic produced non-finite values: they stopped learning there"""
    held_run: NDArray[np.int64] | None = None
    """the stop rule's counter (``(B,)``): interactions held in a row so far; a learner whose count has
    reached ``stop_after_held`` is deployed (None: no stop rule)"""


@dataclass(frozen=True, eq=False)
class GaricResult:
    models: tuple[Any, ...]
    """each learner's rule model with its learned confidences"""
    logs: tuple[InteractionLog, ...]
    state: GaricState = field(repr=False)


def critic_inputs(model: FuzzyNetwork | Hierarchy) -> tuple[str, ...]:
    """Slip, force and voltage (Figure 5.7), plus acceleration when the actor reads it (Figure 5.14)."""
    names = ("slip", "force", "voltage")
    return (*names, "acceleration") if "acceleration" in model.input_names else names


def new_state(
    model: FuzzyNetwork | Hierarchy, params: GaricParams, critic_rngs: Sequence[np.random.Generator]
) -> GaricState:
    actor = BatchedActor(model, len(critic_rngs))
    critic = Critic.new(critic_inputs(model), params.hidden, params.critic_init, critic_rngs)
    diverged = np.zeros(len(critic_rngs), dtype=bool)
    return GaricState(actor, critic, [np.zeros_like(w) for w in actor.W], diverged=diverged)


def _np_max(a: float, b: float) -> float:
    """``np.maximum`` of two floats: the second on a tie (``-0.0`` vs ``0.0``), NaN if either is."""
    return a if (a > b or a != a) else b


def _np_min(a: float, b: float) -> float:
    """``np.minimum`` of two floats: the second on a tie, NaN if either is."""
    return a if (a < b or a != a) else b


def _np_sign(x: float) -> float:
    """``np.sign`` of a float (``0.0`` for either zero, NaN for NaN)."""
    return 1.0 if x > 0.0 else -1.0 if x < 0.0 else x if x != x else 0.0


def _seq_sum(terms: Iterable[float]) -> float:
    """numpy's sum of fewer than 8 numbers, in a row or down a middle axis: ``0.0`` plus each in turn."""
    total = 0.0
    for t in terms:
        total += t
    return total


def _learn_one(
    state: GaricState,
    sim: Sim,
    rew: Any,
    res: Any,
    z: list[float],
    hold: int,
    p: GaricParams,
    lam: float,
    recorder: Callable[[FloatArray, FloatArray, Any, BoolArray], None] | None,
    regrip_support: FloatArray,
) -> tuple[NDArray[np.int64], FloatArray, FloatArray, FloatArray, FloatArray, FloatArray]:
    """The learning loop of :func:`run_interaction` for one learner, its scalars on Python floats.

    Everything that is one number per learner — the SAM, the critic (a few inputs, fewer than 8 hidden
    units), r̂, the bookkeeping — is computed on Python floats, the plant's signals read as floats
    (``sim.signal_row``), and the actor's ``(P, K)`` arrays are worked by :func:`.online.actor.one_actor` (the compiled
    kernels, or numpy): the same IEEE operations in the same order as the batched loop, with numpy's
    conventions where Python's differ (``_np_max``/``_np_min``/``_np_sign``; sums start from ``0.0`` and
    add in turn, as numpy does below 8 terms; ``exp`` is numpy's, which gives a scalar the bits it gives
    an array element). So it returns, and leaves in ``state``, what the batched loop does with ``B = 1``,
    in a fraction of the time (numpy's per-call cost dwarfs arithmetic on one-element arrays). Returns
    ``(failures, failed_at, slip, total reward, sum of r̂, number of r̂)`` as ``(1,)`` arrays.
    """
    actor, critic = state.actor, state.critic
    inputs = critic.inputs
    # where each actor and critic input is in ``sim.signal_row`` (the critic's voltage: the applied one, -1)
    actor_at = [SIGNAL_ROW.index(n) for n in actor.input_names]
    critic_at = [-1 if n == "voltage" else SIGNAL_ROW.index(n) for n in inputs]
    norm = [(lo, hi, hi - lo) for lo, hi in (_NORMALISE[n] for n in inputs)]
    which_u = inputs.index("voltage")
    u_scale = 1.0 / (_NORMALISE["voltage"][1] - _NORMALISE["voltage"][0])
    # the critic on Python floats: ``caT[j][i]`` is a[i, j] (a hidden unit's input weights in a row)
    caT: list[list[float]] = critic.a[0].T.tolist()  # (H, n)
    cb: list[float] = critic.b[0].tolist()
    cc: list[float] = critic.c[0].tolist()
    H = len(cc)
    gamma, clip_r, sigma0, sigma_lo, sigma_hi = p.gamma, p.rhat_clip, p.sigma0_v, p.sigma_min, p.sigma_max
    sign = -1.0 if p.reinforcement_sign == "chapter" else 1.0
    chapter_sgn = p.sgn == "chapter"
    value_actor = p.actor == "value"
    current = p.pairing == "current"
    beta1, beta2, eta, mom_rate = p.beta1, p.beta2, p.eta, p.momentum
    beyond = float(np.finfo(float).max)
    exp = np.exp
    diverged = bool(state.diverged[0])
    one = one_actor(state, value_actor)
    started = False
    failures, failed_at = 0, math.nan
    total_r = sum_rhat = n_rhat = slip = 0.0
    rhat_prev = 0.0
    path = sim.slip_path_one_mm
    prev_x: list[float] = []
    prev_y: list[float] = []
    prev_dy: list[float] = []
    prev_v = prev_s = 0.0
    one_true = np.ones(1, dtype=bool)
    with np.errstate(over="ignore", invalid="ignore"):
        for k in range(sim.n_steps):
            sig_before = res.signals if recorder is not None else None
            row = sim.signal_row
            values = [row[i] for i in actor_at]
            f = one.forward(values)
            # the SAM
            spread = exp(-_np_min(_np_max(rhat_prev, -clip_r), clip_r)).item()
            sigma = sigma0 * _np_min(_np_max(spread, sigma_lo), sigma_hi)
            if not math.isfinite(sigma):
                sigma = beyond
            applied = _np_min(_np_max(f + sigma * z[k // hold], -5.0), 5.0)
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
                x_now.append((_np_min(_np_max(raw, lo), hi) - lo) / span)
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
                rhat = _np_min(_np_max(sign * r + target - prev_v, -clip_r), clip_r)
                if not math.isfinite(rhat):
                    diverged = True
                learning = not diverged
                if not learning:
                    rhat = 0.0
                # the critic's three formulas (rhat is 0 where not learning, as in Critic.update)
                if chapter_sgn:
                    hidden = [dy if c > 0.0 else dy * 0.0 for dy, c in zip(prev_dy, cc, strict=True)]
                else:
                    hidden = [dy * _np_sign(c) for dy, c in zip(prev_dy, cc, strict=True)]
                r1, r2 = beta1 * rhat, beta2 * rhat
                s_paired = s if current else prev_s
                rows = zip(caT, [r1 * h for h in hidden], strict=True)
                caT = [[a + rh * xi for a, xi in zip(col, prev_x, strict=True)] for col, rh in rows]
                cb = [bi + r2 * xi for bi, xi in zip(cb, prev_x, strict=True)]
                cc = [ci + r2 * yi for ci, yi in zip(cc, prev_y, strict=True)]
                if value_actor:
                    slope = _seq_sum(cc[j] * prev_y[j] * (1.0 - prev_y[j]) * caT[j][which_u] for j in range(H))
                    dvdu = (cb[which_u] + slope) * u_scale
                    finite = one.learn(0, mom_rate, rhat * s_paired * dvdu, eta, learning, current)
                else:
                    finite = one.learn(1, lam, (1.0 - lam) * s_paired, eta * rhat, learning, current)
                if learning and not finite:
                    diverged = True
                sum_rhat += rhat
                n_rhat += 1.0
            else:
                rhat = 0.0
            total_r += r
            rhat_prev = 0.0 if failed else rhat
            prev_x, prev_y, prev_v, prev_s = x_now, y_now, v_now, s
            one.shift()
            prev_dy = [y * (1.0 - y) for y in y_now]
            started = not failed
            if recorder is not None:
                recorder(np.array([values]), np.array([applied]), sig_before, np.array([failed]))
            if failed:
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
    return (
        np.array([failures], dtype=np.int64),
        np.array([failed_at]),
        np.array([slip]),
        np.array([total_r]),
        np.array([sum_rhat]),
        np.array([n_rhat]),
    )


def start_interaction(
    state: Any, setups: Sequence[SimSetup], noise: Sequence[np.random.Generator] | None, reward: Any
) -> tuple[Sim, Any, PlantState | None, FloatArray]:
    """The simulator of an interaction of ``state``'s learners (a :class:`GaricState`, or any state with
    ``plant``, ``regrip`` and ``support_s``): ``(sim, reward, start state, the support of a re-grip)``.

    A plant that continues where the last interaction left it keeps what is left of its support (none once
    its object is lifted); one that re-grips (or starts) gets the scenario's. ``reward`` None: the
    :class:`SlipReward`. Call ``sim.reset(initial=start_state)`` to begin; :func:`finish_interaction` after.
    """
    B = len(setups)
    if state.plant is None or state.regrip is None or state.support_s is None:
        start_state = None
        support = np.array([s.liftoff_s for s in setups])
    else:
        start_state = merge_states(state.regrip, initial_state(B), state.plant)
        support = np.where(state.regrip, [s.liftoff_s for s in setups], state.support_s)
    per_element = [replace(s, liftoff_s=float(support[b])) for b, s in enumerate(setups)]
    regrip_support = np.array([s.liftoff_s for s in setups])
    rew = reward if reward is not None else SlipReward(per_element[0].control_period_s)
    return Sim(per_element, rng=noise, reward=rew), rew, start_state, regrip_support


def finish_interaction(state: Any, sim: Sim) -> None:
    """Leave in ``state`` where each plant ended (and which re-grip, and what is left of their support)."""
    st = sim.state
    state.plant = st
    state.regrip = st.dropped | st.crushed
    state.support_s = np.maximum(sim.liftoff_s - sim.t_s, 0.0)


def run_interaction(
    state: GaricState,
    setups: Sequence[SimSetup],
    params: GaricParams,
    exploration: Sequence[np.random.Generator],
    noise: Sequence[np.random.Generator] | None,
    index: int = 0,
    learn: bool = True,
    reward: Any = None,
    recorder: Callable[[FloatArray, FloatArray, Any, BoolArray], None] | None = None,
) -> InteractionLog:
    """One interaction of every learner (learner ``b`` on ``setups[b]``); updates ``state`` in place.

    ``exploration[b]`` drives learner ``b``'s SAM; ``noise`` the sensor noise. ``reward``: a simulator
    :class:`~nfgrip_cli.sim.rollout.Reward` with ``failed`` and ``restart(mask)`` (:class:`SlipReward`, the
    default, or :class:`~nfgrip_cli.learn.mdp.MdpReward`). With ``learn=False`` the controller is greedy
    (no SAM noise, no update): the learned controller as it would be deployed. ``recorder(X, applied,
    signals, restarted)`` sees every step: the actor's inputs, the voltage applied, the loop signals the
    inputs came from and which learners re-gripped after the step (the hybrid collects good windows).
    """
    B = len(setups)
    sim, rew, start_state, regrip_support = start_interaction(state, setups, noise, reward)
    T = sim.n_steps
    period = sim.period_s
    actor, critic, p = state.actor, state.critic, params
    hold = max(1, int(round(p.hold_s / period))) if p.hold_s > 0 else 1
    z = np.stack([g.standard_normal(T // hold + 1) for g in exploration])  # (B, draws)
    sign = -1.0 if p.reinforcement_sign == "chapter" else 1.0
    lam = math.exp(-period / p.trace_s) if p.trace_s > 0 else 0.0
    which_u = critic.inputs.index("voltage")
    u_scale = 1.0 / (_NORMALISE["voltage"][1] - _NORMALISE["voltage"][0])
    res = sim.reset(initial=start_state)
    started = np.zeros(B, dtype=bool)  # the learner has a previous step to score (False: a start state)
    failures = np.zeros(B, dtype=np.int64)
    failed_at = np.full(B, np.nan)
    total_r = np.zeros(B)
    sum_rhat = np.zeros(B)
    n_rhat = np.zeros(B)
    slip = np.zeros(B)
    path = sim.slip_path_mm.copy()
    w_start = [w.copy() for w in actor.W]
    rhat_prev = np.zeros(B)
    momentum = [np.zeros_like(w) for w in actor.W]
    # the previous step's critic inputs, hidden outputs and value, SAM perturbation and actor gradients
    prev_x = prev_y = prev_v = prev_s = np.zeros(0)
    prev_grads: list[FloatArray] = []
    # the loop's constants, looked up once (the arithmetic below is written as before, operation for operation)
    names = actor.input_names
    gamma, clip_r, sigma0, sigma_lo, sigma_hi = p.gamma, p.rhat_clip, p.sigma0_v, p.sigma_min, p.sigma_max
    beyond = np.finfo(float).max
    value_actor = p.actor == "value"
    diverged = state.diverged
    if B == 1 and learn and p.hidden < 8 and sim.scalar:
        one = _learn_one(state, sim, rew, res, z[0].tolist(), hold, p, lam, recorder, regrip_support)
        failures, failed_at, slip, total_r, sum_rhat, n_rhat = one
    else:
        # a critic that blows up (the chapter's constants can) is detected and reported per learner, not warned about
        with np.errstate(over="ignore", invalid="ignore"):
            for k in range(T):
                sig = res.signals
                X = np.stack([sig[n] for n in names], axis=1)
                f, grads = actor.forward(X)
                if learn:
                    spread = np.exp(-np.minimum(np.maximum(rhat_prev, -clip_r), clip_r))
                    sigma = sigma0 * np.minimum(np.maximum(spread, sigma_lo), sigma_hi)
                    sigma = np.where(np.isfinite(sigma), sigma, beyond)
                    applied = np.minimum(np.maximum(f + sigma * z[:, k // hold], -5.0), 5.0)
                    explores = sigma > 0.0
                    s = np.where(explores, (applied - f) / np.where(explores, sigma, 1.0), 0.0)
                else:
                    applied, s = np.minimum(np.maximum(f, -5.0), 5.0), np.zeros(B)
                res = sim.step(applied)
                slip += sim.slip_path_mm - path
                r = np.asarray(res.reward)
                failed = rew.failed.copy()
                any_failed = bool(failed.any())
                if learn:
                    # the critic's view of the state after the step: the applied voltage is that of the period
                    x_now = critic.features_with(res.signals, applied)
                    v_now, y_now = critic.value_unchecked(x_now)
                    if started.any():
                        target = np.where(failed, 0.0, gamma * v_now) if any_failed else gamma * v_now
                        rhat = np.where(started, sign * r + target - prev_v, 0.0)
                        rhat = np.minimum(np.maximum(rhat, -clip_r), clip_r)
                        # a learner whose critic has blown up (non-finite values) stops learning: reported, not hidden
                        diverged |= started & ~np.isfinite(rhat)
                        learning = started & ~diverged
                        rhat = np.where(learning, rhat, 0.0)
                        critic.update(rhat, prev_x, prev_y, p, learning)
                        s_paired, g_paired = (s, grads) if p.pairing == "current" else (prev_s, prev_grads)
                        if value_actor:
                            dvdu = critic.dv_du(prev_x, prev_y, which_u, u_scale)
                            coef = (rhat * s_paired * dvdu)[:, None, None]
                            for i, g in enumerate(g_paired):
                                momentum[i] = p.momentum * momentum[i] + coef * g
                            deltas = [p.eta * mom for mom in momentum]
                        else:
                            scaled_s = (1.0 - lam) * s_paired[:, None, None]
                            every = bool(learning.all())
                            for i, g in enumerate(g_paired):
                                e = lam * state.trace[i] + scaled_s * g
                                state.trace[i] = e if every else np.where(learning[:, None, None], e, state.trace[i])
                            step_size = p.eta * rhat[:, None, None]
                            deltas = [step_size * e for e in state.trace]
                        finite = np.isfinite(deltas[0]).reshape(B, -1).all(axis=1)
                        for d in deltas[1:]:
                            finite &= np.isfinite(d).reshape(B, -1).all(axis=1)
                        diverged |= learning & ~finite
                        actor.update(deltas, learning & finite)
                    else:
                        rhat = np.zeros(B)
                    total_r += r
                    sum_rhat += np.where(started, rhat, 0.0)
                    n_rhat += started
                    rhat_prev = np.where(failed, 0.0, rhat) if any_failed else rhat
                    prev_x, prev_y, prev_v, prev_s, prev_grads = x_now, y_now, v_now, s, grads
                    started = ~failed
                if recorder is not None:
                    recorder(X, np.asarray(applied), sig, failed)
                if any_failed:
                    failed_at = np.where(failed & np.isnan(failed_at), res.t_s, failed_at)
                    failures += failed
                    if not res.truncated:  # the operator hands the object back: grip anew
                        rew.restart(failed)
                        res = sim.regrip(failed, regrip_support)
                path = sim.slip_path_mm.copy()
    finish_interaction(state, sim)
    change = np.zeros(B)
    for w0, w in zip(w_start, actor.W, strict=True):
        change = np.maximum(change, np.abs(w - w0).reshape(B, -1).max(axis=1))
    return InteractionLog(
        index=index,
        held=failures == 0,
        failures=failures,
        failed_at_s=failed_at,
        slip_mm=slip,
        reward=total_r,
        mean_rhat=np.where(n_rhat > 0, sum_rhat / np.maximum(n_rhat, 1), 0.0),
        largest_change=change,
        diverged=state.diverged.copy(),
        weights=tuple(w.copy() for w in actor.W),
    )


def with_fault_from_start(setup: SimSetup) -> SimSetup:
    """The setup with every fault active from t = 0 (a sensor that failed in an earlier interaction)."""
    return replace(setup, faults=tuple(replace(f, start_s=0.0) for f in setup.faults))


Schedule = Callable[[int], SimSetup]
"""interaction index -> the setup it runs"""


def sensor_failure_schedule(setup: SimSetup) -> Schedule:
    """Section 5.5's protocol: interaction 0 is ``setup`` (its faults from their start times); every later
    interaction starts with the sensor already failed (the faults from t = 0)."""
    failed = with_fault_from_start(setup)
    return lambda i: setup if i == 0 else failed


def rate_factor(i: int, interactions: float) -> float:
    """The decay schedule: ``1 / (1 + i / interactions)`` in interaction ``i`` (1 with no decay, ``inf``)."""
    return 1.0 if math.isinf(interactions) else 1.0 / (1.0 + i / interactions)


def params_at(params: GaricParams, i: int) -> GaricParams:
    """The constants interaction ``i`` runs with: ``params`` itself without a decay, else its rates (and,
    with ``exploration_decay_interactions``, its sigma0) scaled by :func:`rate_factor`."""
    out = params
    if not math.isinf(params.decay_interactions):
        f = rate_factor(i, params.decay_interactions)
        out = replace(out, eta=params.eta * f, beta1=params.beta1 * f, beta2=params.beta2 * f)
    if not math.isinf(params.exploration_decay_interactions):
        out = replace(out, sigma0_v=params.sigma0_v * rate_factor(i, params.exploration_decay_interactions))
    return out


def deployed(state: GaricState, params: GaricParams) -> BoolArray:
    """Which learners the stop rule deploys in the next interaction (greedy and frozen): ``(B,)``."""
    B = state.actor.batch
    if params.stop_after_held <= 0 or state.held_run is None:
        return np.zeros(B, dtype=bool)
    return np.asarray(state.held_run >= params.stop_after_held)


def _take(state: GaricState, idx: NDArray[np.intp]) -> GaricState:
    """The learners ``idx`` of ``state`` as a state of their own (copies)."""
    actor = BatchedActor(state.actor.model, len(idx))
    actor.W = [w[idx].copy() for w in state.actor.W]
    c = state.critic
    sub = GaricState(
        actor,
        Critic(c.inputs, c.a[idx].copy(), c.b[idx].copy(), c.c[idx].copy()),
        [e[idx].copy() for e in state.trace],
        diverged=state.diverged[idx].copy(),
    )
    if state.plant is not None and state.regrip is not None and state.support_s is not None:
        sub.plant = PlantState(*(np.asarray(getattr(state.plant, f))[idx].copy() for f in PlantState.__slots__))
        sub.regrip = state.regrip[idx].copy()
        sub.support_s = state.support_s[idx].copy()
    return sub


def _scatter(parts: Sequence[tuple[NDArray[np.intp], Any]], B: int) -> Any:
    """One ``(B, ...)`` array from per-group arrays: ``parts`` = [(indices, values)], covering ``0..B-1``."""
    first = np.asarray(parts[0][1])
    out = np.empty((B, *first.shape[1:]), dtype=first.dtype)
    for idx, v in parts:
        out[idx] = v
    return out


def _run_split(
    state: GaricState,
    frozen: BoolArray,
    setup: SimSetup,
    params: GaricParams,
    exploration: Sequence[np.random.Generator],
    noise: Sequence[np.random.Generator],
    index: int,
    reward: Callable[[int], Any] | None,
    recorder: Callable[[FloatArray, FloatArray, Any, BoolArray], None] | None,
) -> InteractionLog:
    """One interaction with the learners ``~frozen`` learning and the ``frozen`` ones greedy
    (``learn=False``): each group runs :func:`run_interaction` as a batch of its own, and the results are put
    back in place. A learner's numbers do not depend on the learners beside it, so this is what one batch
    with a per-learner ``learn`` would give. The recorder sees every step of the whole batch, in order."""
    B = len(frozen)
    groups = [(np.flatnonzero(~frozen), True), (np.flatnonzero(frozen), False)]
    subs, logs, steps = [], [], []
    for idx, learn in groups:
        sub = _take(state, idx)
        rows: list[tuple[FloatArray, FloatArray, dict[str, FloatArray], BoolArray]] = []

        def keep(X: FloatArray, applied: FloatArray, sig: Any, restarted: BoolArray, rows: Any = rows) -> None:
            rows.append((np.array(X), np.array(applied), {k: np.array(v) for k, v in sig.items()}, np.array(restarted)))

        log = run_interaction(
            sub,
            [setup] * len(idx),
            params,
            [exploration[b] for b in idx.tolist()],
            [noise[b] for b in idx.tolist()],
            index=index,
            learn=learn,
            reward=None if reward is None else reward(len(idx)),
            recorder=None if recorder is None else keep,
        )
        subs.append(sub)
        logs.append(log)
        steps.append(rows)
    where = [idx for idx, _ in groups]

    def merge(arrays: Sequence[Any]) -> Any:
        return _scatter(list(zip(where, arrays, strict=True)), B)

    state.actor.W = [merge([s.actor.W[i] for s in subs]) for i in range(len(state.actor.W))]
    state.critic.a = merge([s.critic.a for s in subs])
    state.critic.b = merge([s.critic.b for s in subs])
    state.critic.c = merge([s.critic.c for s in subs])
    state.trace = [merge([s.trace[i] for s in subs]) for i in range(len(state.trace))]
    state.diverged = merge([s.diverged for s in subs])
    state.plant = PlantState(*(merge([getattr(s.plant, f) for s in subs]) for f in PlantState.__slots__))
    state.regrip = merge([s.regrip for s in subs])
    state.support_s = merge([s.support_s for s in subs])
    if recorder is not None:
        for k in range(len(steps[0])):
            at = [rows[k] for rows in steps]
            sig = {n: merge([r[2][n] for r in at]) for n in at[0][2]}
            recorder(merge([r[0] for r in at]), merge([r[1] for r in at]), sig, merge([r[3] for r in at]))

    def log_field(name: str) -> Any:
        return _scatter([(idx, getattr(lg, name)) for idx, lg in zip(where, logs, strict=True)], B)

    names = [f.name for f in fields(InteractionLog) if f.name not in ("index", "weights")]
    return InteractionLog(
        index=index, **{n: log_field(n) for n in names}, weights=tuple(w.copy() for w in state.actor.W)
    )


def train_garic(
    model: FuzzyNetwork | Hierarchy,
    schedule: Schedule,
    interactions: int,
    params: GaricParams,
    seeds: Sequence[int],
    *,
    state: GaricState | None = None,
    start: int = 0,
    callback: Callable[[InteractionLog, GaricState], None] | None = None,
    reward: Callable[[int], Any] | None = None,
    learn: bool = True,
    recorder: Callable[[FloatArray, FloatArray, Any, BoolArray], None] | None = None,
) -> GaricResult:
    """On-line learning over ``interactions`` interactions, one learner per seed (see the module docstring).

    Learner ``b`` draws its critic's start and its exploration from ``streams(seeds[b])["exploration"]``
    and interaction ``i``'s sensor noise from ``streams(seeds[b], setup.seed, i)["sensor_noise"]``.
    ``learn=False`` runs the same interactions with the initial controller, greedy and frozen (the
    supervised controller's trial). ``reward(batch)`` makes the reward (default :class:`SlipReward`);
    ``recorder`` is passed to :func:`run_interaction`; ``callback(log, state)`` runs after each
    interaction and may change the actor's confidences (the hybrid's transfer lands there).
    ``state``/``start`` resume a trial
    (the exploration streams are then re-derived by skipping the
    draws of the interactions already run, so a resumed trial equals an uninterrupted one).

    Across interactions (both off by default): interaction ``i`` runs with :func:`params_at` (the decaying
    rates of ``decay_interactions`` / ``exploration_decay_interactions``), and with ``stop_after_held = K``
    the stop rule: a learner that has held ``K`` interactions in a row runs greedy and frozen (as
    ``learn=False``) until an interaction with a failure, then learns again with its count at 0. Its
    count is ``state.held_run`` (in the checkpoint); a deployed learner still draws its exploration
    numbers (unused), so the streams and a resume are as without the rule.
    """
    from ..seeding import streams

    if interactions < 0:
        raise InputError(f"interactions must be >= 0, not {interactions}")
    seeds = [int(s) for s in seeds]
    explore = [streams(s)["exploration"] for s in seeds]
    st = state or new_state(model, params, explore)
    if state is not None:  # replay the draws the earlier interactions used
        _ = Critic.new(st.critic.inputs, params.hidden, params.critic_init, explore)
        for i in range(start):
            setup = schedule(i)
            n = setup.n_control_steps
            hold = max(1, int(round(params.hold_s / setup.control_period_s))) if params.hold_s > 0 else 1
            for g in explore:
                g.standard_normal(n // hold + 1)
    stop = learn and params.stop_after_held > 0
    if stop and st.held_run is None:
        st.held_run = np.zeros(len(seeds), dtype=np.int64)
    logs = []
    for i in range(start, start + interactions):
        setup = schedule(i)
        noise = [streams(s, setup.seed, i)["sensor_noise"] for s in seeds]
        p_i = params_at(params, i)
        frozen = deployed(st, params) if stop else np.zeros(len(seeds), dtype=bool)
        if frozen.any() and not frozen.all():
            log = _run_split(st, frozen, setup, p_i, explore, noise, i, reward, recorder)
        else:
            rew = None if reward is None else reward(len(seeds))
            log = run_interaction(
                st,
                [setup] * len(seeds),
                p_i,
                explore,
                noise,
                index=i,
                learn=learn and not frozen.any(),
                reward=rew,
                recorder=recorder,
            )
        if stop:
            assert st.held_run is not None
            st.held_run = np.where(log.held, st.held_run + 1, 0).astype(np.int64)
        logs.append(log)
        if callback is not None:
            callback(log, st)
    return GaricResult(tuple(st.actor.model_of(b) for b in range(len(seeds))), tuple(logs), st)


def state_arrays(state: GaricState) -> dict[str, np.ndarray]:
    """The learners' state as named arrays (a checkpoint's content; see :func:`state_from_arrays`)."""
    out: dict[str, np.ndarray] = {}
    for i, (w, e) in enumerate(zip(state.actor.W, state.trace, strict=True)):
        out[f"actor_w{i}"] = w
        out[f"actor_trace{i}"] = e
    out |= {"critic_a": state.critic.a, "critic_b": state.critic.b, "critic_c": state.critic.c}
    out["diverged"] = state.diverged
    if state.held_run is not None:
        out["held_run"] = state.held_run
    if state.plant is not None and state.regrip is not None and state.support_s is not None:
        for f in PlantState.__slots__:
            out[f"plant_{f}"] = np.asarray(getattr(state.plant, f))
        out["regrip"] = state.regrip
        out["support_s"] = state.support_s
    return out


def state_from_arrays(model: FuzzyNetwork | Hierarchy, arrays: dict[str, np.ndarray]) -> GaricState:
    """The learners' state from :func:`state_arrays` for ``model`` (shapes are checked)."""
    try:
        blocks = len(BatchedActor(model, 1).W)
        B = arrays["actor_w0"].shape[0]
        actor = BatchedActor(model, B)
        for i in range(blocks):
            w = np.asarray(arrays[f"actor_w{i}"], dtype=float)
            if w.shape != actor.W[i].shape:
                raise InputError(f"checkpoint: confidences of shape {w.shape}, the rule base needs {actor.W[i].shape}")
            actor.W[i] = w
        trace = [np.asarray(arrays[f"actor_trace{i}"], dtype=float) for i in range(blocks)]
        a, b, c = (np.asarray(arrays[k], dtype=float) for k in ("critic_a", "critic_b", "critic_c"))
        critic = Critic(critic_inputs(model), a, b, c)
        st = GaricState(actor, critic, trace, diverged=np.asarray(arrays["diverged"], dtype=bool))
        if "held_run" in arrays:
            st.held_run = np.asarray(arrays["held_run"], dtype=np.int64)
        if "regrip" in arrays:
            st.plant = PlantState(*(np.asarray(arrays[f"plant_{f}"]) for f in PlantState.__slots__))
            st.regrip = np.asarray(arrays["regrip"], dtype=bool)
            st.support_s = np.asarray(arrays["support_s"], dtype=float)
    except KeyError as e:
        raise InputError(f"checkpoint: missing {e.args[0]!r}; not a checkpoint of this trial") from None
    return st
