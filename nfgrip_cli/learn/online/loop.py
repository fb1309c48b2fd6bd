r"""The one interaction loop of every on-line learner (GARIC, the hybrid, the limiter's controller (2)).

Numpy only. ``B`` learners run side by side (one per seed, say): each has its own confidences, critic,
exploration stream and plant; they share nothing, and a learner's numbers do not depend on how many run
beside it (every reduction is per element).

The loop owns, per control period ``t``:

* the **SAM** (stochastic action modifier): ``a'(t) = clip(f(t) + sigma(t) z(t), lo, hi)`` around the
  learner's provisional action ``f(t)``, ``sigma(t) = sigma0 * clip(exp(-r̂(t-1)), sigma_min, sigma_max)``
  (``r̂`` clipped to ``±rhat_clip`` first), ``z`` a standard normal draw held for ``hold_s``; the score
  ``s(t)`` is ``(a' - f) / sigma`` (the perturbation taken, after the clip) or the draw ``z`` itself
  (:attr:`OnlineLearner.score_is_draw`);
* the **critic** (:class:`~.critic.Critic`) after the step and the **internal reinforcement** (eq. 2):
  ``r̂ = 0`` at a start state; ``sign*r(t) - v(t-1)`` on failure; ``sign*r(t) + gamma v(t) - v(t-1)``
  otherwise (``sign = -1``: the chapter's eq. (2) as printed; ``+1``: GARIC's, a reward to be maximised);
  a learner whose r̂ (or actor step) turns non-finite stops learning there; one whose r̂ or critic
  crosses the bound of a converging critic (:mod:`.divergence`) is flagged **diverged** from that
  interaction on;
* the **actor's update** from r̂: ``value`` (eq. (1): ``Δw = eta e``, ``e = m e + r̂ s dv/du du/dw``, the
  momentum restarting each interaction) or ``output`` (the eligibility rule ``Δw = eta r̂ e``, ``e = lambda e
  + (1 - lambda) s du/dw``, ``lambda = exp(-period / trace_s)``, the trace carried over), with ``s`` and
  ``du/dw`` of the period whose action r̂ scores (``pairing: current``) or of the one before (``previous``);
  the confidences are kept on each rule's simplex of listed consequents
  (:meth:`~nfgrip_cli.learn.online.actor.BatchedActor.update`);
* **failures and re-grips**: on a failure (what the reward's ``failed`` says: the measured force falling to
  zero after contact, or a crush) the update takes the failure branch, the gripper grips anew at once
  (fingers open, the object on its support for the scenario's lift-off time) and the next step is a start
  state; a plant that still holds its object at the end of an interaction goes on holding it in the next;
* the **log** of the interaction (:class:`InteractionLog`, plus what the learner adds).

Across interactions (:func:`train`): the rates may decay (``decay_interactions``: interaction ``i`` runs with
eta, beta1, beta2 times ``1 / (1 + i / N)``; ``exploration_decay_interactions``: sigma0 likewise; ``i`` counts
from the trial's start, or with ``decay_from_failure``, per learner, from its last failure: 0 from the period
after a drop or crush on, and through the next interaction, so a learner that has run well for a long time
learns again at full rates once its world changes), and a stop rule may deploy a learner (``stop_after_held =
K``: after ``K`` held interactions in a row it runs greedy and frozen until an interaction with a failure,
then learns again); a trial resumes from a saved state exactly as if it had not stopped (:mod:`.checkpoint`).

A learner (:class:`OnlineLearner`) supplies only what is its own: its provisional action and du/dw from the
loop signals, the action's range, what the plant is commanded, what its reward adds, what its critic
reads, and the fields it adds to the log. One learner of GARIC may run a float copy of this loop
(:mod:`.scalar`, the same bits, checked by the golden hashes of ``tests/golden_online.py``).
"""

from __future__ import annotations

import functools
import math
import os
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field, fields, replace
from typing import Any, Protocol

import numpy as np
from numpy.typing import NDArray

from ...errors import InputError
from ...fuzzy.defuzz import BoolArray
from ...fuzzy.membership import FloatArray
from ...plant.gripper import PlantState, initial_state, merge_states
from ...sim.metrics import holding_force_mn, settle_index, settled
from ...sim.rollout import Sim
from ...sim.setup import SimSetup
from .critic import Critic, CriticRates
from .params import CriticParams
from .schedule import Schedule

MAX_INTERACTIONS = 100_000
"""the interactions of one trial, at most (``kind: training``, ``train --interactions`` and ``--minutes``)"""

Recorder = Callable[[FloatArray, FloatArray, Any, BoolArray], None]
"""``recorder(X, applied, signals, restarted)``: every step's actor inputs, the action applied, the loop
signals the inputs came from and which learners re-gripped after the step"""


@dataclass(frozen=True)
class LoopConstants:
    """What the loop reads of a learner's parameters (each learner maps its own onto these)."""

    gamma: float
    """discount per control period"""
    sign: float
    """the reward's sign in eq. (2): -1 (the chapter, as printed) or +1 (GARIC)"""
    critic: CriticRates
    eta: Any
    """actor's learning rate (a float, or one per learner ``(B,)``: :func:`constants_at`)"""
    momentum: float
    """m of eq. (1) (``value`` rule)"""
    value_rule: bool
    """the actor's rule: eq. (1) through the critic's dv/du (True) or the eligibility trace (False)"""
    current: bool
    """pair r̂ with the scored period's s and du/dw (True) or the period before's (False)"""
    sigma0: Any
    """exploration scale, in the action's unit (a float, or one per learner ``(B,)``)"""
    sigma_min: float
    sigma_max: float
    rhat_clip: float
    trace_s: float
    """eligibility time constant, s"""
    hold_s: float
    """an exploration draw is held this long, s (0: a new draw every period)"""
    hidden: int
    """critic hidden units"""
    critic_init: float
    """the critic's weights start uniform in [-critic_init, critic_init]"""
    decay_interactions: float = math.inf
    exploration_decay_interactions: float = math.inf
    decay_from_failure: bool = False
    """the decay's count restarts at each learner's failures (False: it counts from the trial's start)"""
    stop_after_held: int = 0
    restart_rates: tuple[float, float, float, float] | None = None
    """``(eta, beta1, beta2, sigma0)`` at count 0, which a learner's rates return to from the step after a
    failure on (the decay's count restarting there, :func:`constants_at`); None: they stay as they are"""

    @property
    def decays(self) -> bool:
        """the rates or the exploration decay across interactions"""
        return not (math.isinf(self.decay_interactions) and math.isinf(self.exploration_decay_interactions))

    def restarted(self, failed: BoolArray) -> LoopConstants:
        """The constants with the rates of the learners that ``failed`` back at count 0 (``restart_rates``)."""
        if self.restart_rates is None:
            return self
        eta, b1, b2, sigma0 = (
            np.where(failed, base, now)
            for base, now in zip(
                self.restart_rates, (self.eta, self.critic.beta1, self.critic.beta2, self.sigma0), strict=True
            )
        )
        return replace(self, eta=eta, critic=CriticRates(b1, b2, self.critic.chapter_sgn), sigma0=sigma0)

    def take(self, idx: NDArray[np.intp]) -> LoopConstants:
        """The constants of the learners ``idx`` (a per-learner rate of :func:`constants_at` sliced)."""
        eta, b1, b2, sigma0 = (
            _one_or_each(x, idx) for x in (self.eta, self.critic.beta1, self.critic.beta2, self.sigma0)
        )
        critic = CriticRates(b1, b2, self.critic.chapter_sgn)
        return replace(self, eta=eta, critic=critic, sigma0=sigma0)

    def hold_steps(self, period_s: float) -> int:
        return max(1, int(round(self.hold_s / period_s))) if self.hold_s > 0 else 1

    @staticmethod
    def of(p: CriticParams, **own: Any) -> LoopConstants:
        """The constants of a learner from the parameters every learner has (:class:`~.params.CriticParams`:
        the critic's, the SAM's clips and hold, the actor's rate and trace) and ``own``: the rest (the
        reward's sign, the actor's rule and pairing, the exploration scale, the schedule across
        interactions)."""
        shared = {n: getattr(p, n) for n in ("gamma", "eta", "sigma_min", "sigma_max", "rhat_clip", "trace_s")}
        critic = CriticRates(p.beta1, p.beta2, p.sgn == "chapter")
        return LoopConstants(
            critic=critic, hold_s=p.hold_s, hidden=int(p.hidden), critic_init=p.critic_init, **shared, **own
        )


class OnlineLearner(Protocol):
    """What a learner supplies to the loop (:func:`run_interaction`); it holds no per-interaction state
    but what :meth:`begin` resets."""

    model: Any
    """the rule model whose confidences are learned (its start)"""
    critic_inputs: tuple[str, ...]
    """what the critic reads (names of :data:`~.critic.NORMALISE`)"""
    bounds: tuple[float, float]
    """the action's range: the SAM clips to it"""
    score_is_draw: bool
    """the SAM's score is the draw ``z`` itself (else the perturbation ``(a' - f) / sigma``)"""
    scalar_path: bool
    """one learner may run the float copy of the loop (:mod:`.scalar`)"""

    def constants(self) -> LoopConstants: ...

    def subset(self, idx: NDArray[np.intp]) -> OnlineLearner:
        """The learner for the learners ``idx`` of a batch (itself when nothing in it is per learner)."""
        ...

    def begin(self, batch: int, period_s: float) -> None:
        """A new interaction of ``batch`` learners with a control period of ``period_s`` starts (reset what
        the learner adds to the log)."""
        ...

    def propose(
        self, actor: Any, signals: dict[str, FloatArray]
    ) -> tuple[FloatArray, list[FloatArray], FloatArray, Any]:
        """``(f, du/dw per block, the actor's inputs X, context)`` from the loop signals before the step."""
        ...

    def command(self, applied: FloatArray, context: Any) -> Any:
        """What the plant is commanded (``sim.step``'s argument) for the action ``applied``."""
        ...

    def observe(
        self, res: Any, applied: FloatArray, s: FloatArray, f: FloatArray, reward: FloatArray, context: Any
    ) -> tuple[FloatArray, FloatArray, dict[str, FloatArray]]:
        """After the step: ``(reward, score, the critic's input columns)``; the learner may add to the reward
        and change the score (and count what it adds to the log)."""
        ...

    def log(self, **base: Any) -> InteractionLog:
        """The interaction's log from the loop's fields (``base``) and the learner's own."""
        ...


@dataclass(frozen=True, eq=False)
class InteractionLog:
    """What happened to each learner in one interaction (arrays ``(B,)``)."""

    index: int
    held: BoolArray
    """no failure (drop or crush) during the interaction and the grip settled at its end (the object still
    and the true force not falling over its last 0.5 s: :func:`~nfgrip_cli.sim.metrics.settled`)"""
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
    """the learner's critic has crossed the divergence bound (:mod:`.divergence`) in this interaction or before"""
    diverged_at: NDArray[np.int64]
    """the interaction (1-based) in which it first crossed it (0: not crossed)"""
    stopped: BoolArray
    """the learner's critic has produced non-finite values: its learning stopped there"""
    max_abs_rhat: FloatArray
    """the largest |r̂| of the interaction (after the clip)"""
    critic_reach: FloatArray
    """the largest |v| the critic's weights allow after the interaction (:func:`.divergence.reach`)"""
    rhat_bound: FloatArray
    """the bound on |r̂| of :mod:`.divergence` in this interaction"""
    weights: tuple[FloatArray, ...] = ()
    """the confidences after the interaction, one ``(B, P, K)`` array per block"""


@dataclass(eq=False)
class OnlineState:
    """What carries over from one interaction to the next: the learners and their plants."""

    actor: Any
    """the :class:`~nfgrip_cli.learn.online.actor.BatchedActor` of the learned confidences"""
    critic: Critic
    trace: list[FloatArray]
    """the eligibility trace of each block (``output`` rule), ``(B, P, K)``"""
    plant: PlantState | None = None
    """where each plant was left (None: every plant starts with open fingers)"""
    regrip: BoolArray | None = None
    """which plants failed (dropped or crushed) and start again with open fingers"""
    support_s: FloatArray | None = None
    """how long each continuing plant's object stays on its support at the next interaction's start, s"""
    diverged: BoolArray = field(default_factory=lambda: np.zeros(0, dtype=bool))
    """learners whose critic produced non-finite values: they stopped learning there"""
    diverged_at: NDArray[np.int64] | None = None
    """the interaction (1-based) in which each learner first crossed the divergence bound, 0: not yet
    (:mod:`.divergence`; None: none has)"""
    held_run: NDArray[np.int64] | None = None
    """the stop rule's counter (``(B,)``): interactions held in a row so far (None: no stop rule)"""
    since_failure: NDArray[np.int64] | None = None
    """the decay's count with ``decay_from_failure`` (``(B,)``): interactions since each learner's last
    failure (None: the decay counts from the trial's start)"""

    @property
    def batch(self) -> int:
        return int(self.actor.batch)


@dataclass(frozen=True, eq=False)
class OnlineResult:
    models: tuple[Any, ...]
    """each learner's rule model with its learned confidences"""
    logs: tuple[Any, ...]
    state: OnlineState = field(repr=False)


def new_state(learner: OnlineLearner, critic_rngs: Sequence[np.random.Generator]) -> OnlineState:
    """Fresh learners: the start confidences, critics drawn from ``critic_rngs``, zero traces."""
    from .actor import BatchedActor

    c = learner.constants()
    actor = BatchedActor(learner.model, len(critic_rngs))
    critic = Critic.new(learner.critic_inputs, c.hidden, c.critic_init, critic_rngs)
    diverged = np.zeros(len(critic_rngs), dtype=bool)
    return OnlineState(actor, critic, [np.zeros_like(w) for w in actor.W], diverged=diverged)


def start_interaction(
    state: OnlineState, setups: Sequence[SimSetup], noise: Sequence[np.random.Generator] | None, reward: Any
) -> tuple[Sim, Any, PlantState | None, FloatArray]:
    """The simulator of an interaction of ``state``'s learners: ``(sim, reward, start state, the support of
    a re-grip)``.

    A plant that continues where the last interaction left it keeps what is left of its support (none once
    its object is lifted); one that re-grips (or starts) gets the scenario's. ``reward`` None: the
    :class:`~.reward.SlipReward`. Call ``sim.reset(initial=start_state)`` to begin; :func:`finish_interaction`
    after.
    """
    from .reward import SlipReward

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


def finish_interaction(state: OnlineState, sim: Sim) -> None:
    """Leave in ``state`` where each plant ended (and which re-grip, and what is left of their support)."""
    st = sim.state
    state.plant = st
    state.regrip = st.dropped | st.crushed
    state.support_s = np.maximum(sim.liftoff_s - sim.t_s, 0.0)


class _Actor:
    """The actor's rule over one interaction (:func:`run_interaction`): keeps the previous period's score and
    du/dw and, for ``value``, the interaction's momentum; :meth:`learn` makes one update."""

    def __init__(self, state: OnlineState, c: LoopConstants, lam: float):
        self.state, self.c, self.lam = state, c, lam
        self.momentum = [np.zeros_like(w) for w in state.actor.W]
        self.prev_s: FloatArray = np.zeros(0)
        self.prev_grads: list[FloatArray] = []

    def learn(
        self, rhat: FloatArray, learning: BoolArray, s: FloatArray, grads: list[FloatArray], dvdu: Any
    ) -> BoolArray:
        """Update the confidences from r̂ where ``learning``; returns which learners' steps were finite.
        ``dvdu`` is ``(critic, x, y, which)``: the critic's dv/du at the previous step (``value`` rule)."""
        c, state, B = self.c, self.state, len(rhat)
        s_paired, g_paired = (s, grads) if c.current else (self.prev_s, self.prev_grads)
        if c.value_rule:
            critic, x, y, which = dvdu
            coef = (rhat * s_paired * critic.dv_du(x, y, which))[:, None, None]
            for i, g in enumerate(g_paired):
                self.momentum[i] = c.momentum * self.momentum[i] + coef * g
            eta = c.eta if np.ndim(c.eta) == 0 else np.asarray(c.eta)[:, None, None]
            deltas = [eta * mom for mom in self.momentum]
        else:
            lam = self.lam
            scaled_s = (1.0 - lam) * s_paired[:, None, None]
            every = bool(learning.all())
            for i, g in enumerate(g_paired):
                e = lam * state.trace[i] + scaled_s * g
                state.trace[i] = e if every else np.where(learning[:, None, None], e, state.trace[i])
            step_size = (c.eta * rhat)[:, None, None]
            deltas = [step_size * e for e in state.trace]
        finite = np.isfinite(deltas[0]).reshape(B, -1).all(axis=1)
        for d in deltas[1:]:
            finite &= np.isfinite(d).reshape(B, -1).all(axis=1)
        state.actor.update(deltas, learning & finite)
        return np.asarray(finite)

    def shift(self, s: FloatArray, grads: list[FloatArray]) -> None:
        self.prev_s, self.prev_grads = s, grads


def _sam(
    f: FloatArray,
    rhat_prev: FloatArray,
    draw: FloatArray,
    c: LoopConstants,
    bounds: tuple[float, float],
    draw_score: bool,
) -> tuple[FloatArray, FloatArray]:
    """The SAM: ``(the action applied, its score)``."""
    spread = np.exp(-np.minimum(np.maximum(rhat_prev, -c.rhat_clip), c.rhat_clip))
    sigma = c.sigma0 * np.minimum(np.maximum(spread, c.sigma_min), c.sigma_max)
    sigma = np.where(np.isfinite(sigma), sigma, np.finfo(float).max)
    applied = np.minimum(np.maximum(f + sigma * draw, bounds[0]), bounds[1])
    explores = sigma > 0.0
    if draw_score:
        return applied, np.where(explores, draw, 0.0)
    return applied, np.where(explores, (applied - f) / np.where(explores, sigma, 1.0), 0.0)


@dataclass
class _Tally:
    """The loop's per-interaction sums, ``(B,)`` each."""

    B: int
    failures: NDArray[np.int64] = field(init=False)
    failed_at: FloatArray = field(init=False)
    total_r: FloatArray = field(init=False)
    sum_rhat: FloatArray = field(init=False)
    n_rhat: FloatArray = field(init=False)
    slip: FloatArray = field(init=False)
    max_abs_r: FloatArray = field(init=False)
    max_abs_rhat: FloatArray = field(init=False)
    settle_path: FloatArray = field(init=False)
    """the slip path (mm) at the start of the end window (:func:`~nfgrip_cli.sim.metrics.settled`)"""
    settle_force: FloatArray = field(init=False)
    """the true force (mN) at the start of the end window"""
    last_force: FloatArray = field(init=False)
    """the true force (mN) at the last control sample"""

    def __post_init__(self) -> None:
        B = self.B
        self.failures, self.failed_at = np.zeros(B, dtype=np.int64), np.full(B, np.nan)
        self.total_r, self.sum_rhat, self.n_rhat, self.slip = np.zeros(B), np.zeros(B), np.zeros(B), np.zeros(B)
        self.max_abs_r, self.max_abs_rhat = np.zeros(B), np.zeros(B)
        self.settle_path, self.settle_force, self.last_force = np.zeros(B), np.zeros(B), np.zeros(B)

    def mark(self, sim: Sim, k: int, settle_k: int) -> None:
        """At the top of control period ``k``: keep what the end window's rule reads (the sample it starts
        at and the last sample, as :func:`~nfgrip_cli.sim.metrics.compute_metrics` reads a trace)."""
        if k == settle_k:
            self.settle_path = sim.slip_path_mm.copy()
            self.settle_force = sim.state.force_N * 1000.0
        if k == sim.n_steps - 1:
            self.last_force = sim.state.force_N * 1000.0

    def held(self, sim: Sim, hold_mn: FloatArray) -> BoolArray:
        """No failure in the interaction and the grip settled at its end (the rule of
        :func:`~nfgrip_cli.sim.metrics.settled`, the judged trials' too; ``hold_mn``: each object's
        holding force)."""
        change = self.last_force - self.settle_force
        calm = settled(sim.slip_path_mm - self.settle_path, self.last_force, change, hold_mn)
        return np.asarray((self.failures == 0) & calm)


def run_interaction(
    learner: OnlineLearner,
    state: OnlineState,
    setups: Sequence[SimSetup],
    c: LoopConstants,
    exploration: Sequence[np.random.Generator],
    noise: Sequence[np.random.Generator] | None,
    index: int = 0,
    learn: bool = True,
    reward: Any = None,
    recorder: Recorder | None = None,
) -> InteractionLog:
    """One interaction of every learner (learner ``b`` on ``setups[b]``); updates ``state`` in place.

    ``exploration[b]`` drives learner ``b``'s SAM (one draw per held period, drawn at the start); ``noise``
    the sensor noise. ``reward``: a simulator :class:`~nfgrip_cli.sim.setup.Reward` with ``failed`` and
    ``restart(mask)`` (:class:`~.reward.SlipReward`, the default, or :class:`~nfgrip_cli.learn.mdp.MdpReward`).
    With ``learn=False`` the controller is greedy (no SAM noise, no update): the learned controller as it
    would be deployed. ``recorder`` sees every step (:data:`Recorder`).
    """
    B = len(setups)
    sim, rew, start_state, regrip_support = start_interaction(state, setups, noise, reward)
    T = sim.n_steps
    hold = c.hold_steps(sim.period_s)
    z = np.stack([g.standard_normal(T // hold + 1) for g in exploration])  # (B, draws)
    lam = math.exp(-sim.period_s / c.trace_s) if c.trace_s > 0 else 0.0
    res = sim.reset(initial=start_state)
    w_start = [w.copy() for w in state.actor.W]
    learner.begin(B, sim.period_s)
    tally = _Tally(B)
    if B == 1 and learn and learner.scalar_path and c.hidden < 8 and sim.scalar and not _batched_one():
        from .scalar import learn_one

        learn_one(learner, state, sim, rew, res, z[0].tolist(), hold, c, lam, recorder, regrip_support, tally)
    else:
        _steps(learner, state, sim, rew, res, z, hold, c, lam, learn, recorder, regrip_support, tally)
    finish_interaction(state, sim)
    from . import divergence

    r_max = divergence.reward_bound(rew, tally.max_abs_r)
    rhat_bound, _ = divergence.bounds(r_max, c.gamma)
    critic_reach = divergence.reach(state.critic.b, state.critic.c)
    at = state.diverged_at if state.diverged_at is not None else np.zeros(B, dtype=np.int64)
    if learn:
        beyond = divergence.crossed(tally.max_abs_rhat, critic_reach, r_max, c.gamma) | state.diverged
        at = np.where((at == 0) & beyond, index + 1, at).astype(np.int64)
        if at.any():
            state.diverged_at = at
    change = np.zeros(B)
    for w0, w in zip(w_start, state.actor.W, strict=True):
        change = np.maximum(change, np.abs(w - w0).reshape(B, -1).max(axis=1))
    return learner.log(
        index=index,
        held=tally.held(sim, np.array([float(holding_force_mn(s.obj)) for s in setups])),
        failures=tally.failures,
        failed_at_s=tally.failed_at,
        slip_mm=tally.slip,
        reward=tally.total_r,
        mean_rhat=np.where(tally.n_rhat > 0, tally.sum_rhat / np.maximum(tally.n_rhat, 1), 0.0),
        largest_change=change,
        diverged=at > 0,
        diverged_at=at.copy(),
        stopped=state.diverged.copy(),
        max_abs_rhat=tally.max_abs_rhat,
        critic_reach=critic_reach,
        rhat_bound=rhat_bound,
        weights=tuple(w.copy() for w in state.actor.W),
    )


def _batched_one() -> bool:
    """``NFGRIP_BATCHED_ONE=1``: one learner runs the batched loop too (the check of :mod:`.scalar`)."""
    return os.environ.get("NFGRIP_BATCHED_ONE", "") not in ("", "0")


def _steps(
    learner: OnlineLearner,
    state: OnlineState,
    sim: Sim,
    rew: Any,
    res: Any,
    z: FloatArray,
    hold: int,
    c: LoopConstants,
    lam: float,
    learn: bool,
    recorder: Recorder | None,
    regrip_support: FloatArray,
    tally: _Tally,
) -> None:
    """The control periods of :func:`run_interaction`, batched."""
    B = len(z)
    critic, actor_rule = state.critic, _Actor(state, c, lam)
    started = np.zeros(B, dtype=bool)  # the learner has a previous step to score (False: a start state)
    rhat_prev = np.zeros(B)
    prev_x = prev_y = prev_v = np.zeros(0)
    which_u = critic.inputs.index("voltage") if c.value_rule else -1
    diverged = state.diverged
    path = sim.slip_path_mm.copy()
    lo, hi = learner.bounds
    # a critic that blows up (the chapter's constants can) is detected and reported per learner, not warned about
    settle_k = settle_index(sim.sample_times(), float(sim.sample_times()[-1]) + sim.period_s)
    with np.errstate(over="ignore", invalid="ignore"):
        for k in range(sim.n_steps):
            tally.mark(sim, k, settle_k)
            sig = res.signals
            f, grads, X, ctx = learner.propose(state.actor, sig)
            if learn:
                applied, s = _sam(f, rhat_prev, z[:, k // hold], c, learner.bounds, learner.score_is_draw)
            else:
                applied, s = np.minimum(np.maximum(f, lo), hi), np.zeros(B)
            res = sim.step(learner.command(applied, ctx))
            tally.slip += sim.slip_path_mm - path
            failed = rew.failed.copy()
            any_failed = bool(failed.any())
            r, s, columns = learner.observe(res, applied, s, f, np.asarray(res.reward, dtype=float), ctx)
            tally.total_r += r
            if learn:
                tally.max_abs_r = np.maximum(tally.max_abs_r, np.abs(r))
                x_now = critic.features(columns)
                v_now, y_now = critic.value(x_now)
                if started.any():
                    target = np.where(failed, 0.0, c.gamma * v_now) if any_failed else c.gamma * v_now
                    rhat = np.where(started, c.sign * r + target - prev_v, 0.0)
                    rhat = np.minimum(np.maximum(rhat, -c.rhat_clip), c.rhat_clip)
                    # a learner whose critic has blown up (non-finite values) stops learning: reported, not hidden
                    diverged |= started & ~np.isfinite(rhat)
                    learning = started & ~diverged
                    rhat = np.where(learning, rhat, 0.0)
                    critic.update(rhat, prev_x, prev_y, c.critic, learning)
                    finite = actor_rule.learn(rhat, learning, s, grads, (critic, prev_x, prev_y, which_u))
                    diverged |= learning & ~finite
                else:
                    rhat = np.zeros(B)
                tally.max_abs_rhat = np.maximum(tally.max_abs_rhat, np.abs(rhat))
                tally.sum_rhat += np.where(started, rhat, 0.0)
                tally.n_rhat += started
                rhat_prev = np.where(failed, 0.0, rhat) if any_failed else rhat
                prev_x, prev_y, prev_v = x_now, y_now, v_now
                actor_rule.shift(s, grads)
                started = ~failed
            if recorder is not None:
                recorder(X, np.asarray(applied), sig, failed)
            if any_failed:
                if learn and c.restart_rates is not None:  # the decay's count restarts at the failure
                    c = c.restarted(failed)
                    actor_rule.c = c
                tally.failed_at = np.where(failed & np.isnan(tally.failed_at), res.t_s, tally.failed_at)
                tally.failures += failed
                if not res.truncated:  # the operator hands the object back: grip anew
                    rew.restart(failed)
                    res = sim.regrip(failed, regrip_support)
            path = sim.slip_path_mm.copy()


# ----------------------------------------------------------------------------- across interactions


def rate_factor(i: Any, interactions: float) -> Any:
    """The decay schedule: ``1 / (1 + i / interactions)`` at count ``i`` (1 with no decay, ``inf``); ``i``
    one count, or one per learner (``(B,)``: a factor per learner)."""
    return 1.0 if math.isinf(interactions) else 1.0 / (1.0 + i / interactions)


def _one_or_each(x: Any, idx: NDArray[np.intp]) -> Any:
    """A constant's value for the learners ``idx``: one value as it is; per learner, their values (one value
    when they are all the same)."""
    if np.ndim(x) == 0:
        return x
    sub = np.asarray(x)[idx]
    return float(sub[0]) if sub.size and bool((sub == sub[0]).all()) else sub


def decay_count(c: LoopConstants, state: OnlineState, i: int) -> Any:
    """The decay schedule's count in interaction ``i``: ``i`` itself, or with ``decay_from_failure`` each
    learner's interactions since its last failure (``state.since_failure``, one count when all agree)."""
    if not (c.decay_from_failure and c.decays) or state.since_failure is None:
        return i
    n = state.since_failure
    return int(n[0]) if bool((n == n[0]).all()) else n


def count_failures(c: LoopConstants, state: OnlineState, log: InteractionLog) -> None:
    """After an interaction: the decay's count of each learner (``decay_from_failure``) goes up by one, or
    back to 0 where the learner failed: a drop or crush it observed (``log.failures``; not ``log.held``, whose
    settle rule reads the true force and slip, which the learner cannot know)."""
    if c.decay_from_failure and c.decays and state.since_failure is not None:
        state.since_failure = np.where(log.failures == 0, state.since_failure + 1, 0).astype(np.int64)


def constants_at(c: LoopConstants, i: Any) -> LoopConstants:
    """The constants interaction ``i`` runs with: ``c`` itself without a decay, else its rates (and, with
    ``exploration_decay_interactions``, its sigma0) scaled by :func:`rate_factor`. ``i`` is the decay's
    count (:func:`decay_count`): one for every learner, or one per learner (the rates are then ``(B,)``
    arrays)."""
    out = c
    if c.decay_from_failure and c.decays:
        out = replace(out, restart_rates=(c.eta, c.critic.beta1, c.critic.beta2, c.sigma0))
    if not math.isinf(c.decay_interactions):
        f = rate_factor(i, c.decay_interactions)
        rates = CriticRates(c.critic.beta1 * f, c.critic.beta2 * f, c.critic.chapter_sgn)
        out = replace(out, eta=c.eta * f, critic=rates)
    if not math.isinf(c.exploration_decay_interactions):
        out = replace(out, sigma0=c.sigma0 * rate_factor(i, c.exploration_decay_interactions))
    return out


def deployed(state: OnlineState, c: LoopConstants) -> BoolArray:
    """Which learners the stop rule deploys in the next interaction (greedy and frozen): ``(B,)``."""
    if c.stop_after_held <= 0 or state.held_run is None:
        return np.zeros(state.batch, dtype=bool)
    return np.asarray(state.held_run >= c.stop_after_held)


def take(state: OnlineState, idx: NDArray[np.intp]) -> OnlineState:
    """The learners ``idx`` of ``state`` as a state of their own (copies)."""
    from .actor import BatchedActor

    actor = BatchedActor(state.actor.model, len(idx))
    actor.W = [w[idx].copy() for w in state.actor.W]
    sub = OnlineState(
        actor, state.critic.take(idx), [e[idx].copy() for e in state.trace], diverged=state.diverged[idx].copy()
    )
    if state.diverged_at is not None:
        sub.diverged_at = state.diverged_at[idx].copy()
    if state.plant is not None and state.regrip is not None and state.support_s is not None:
        sub.plant = PlantState(*(np.asarray(getattr(state.plant, f))[idx].copy() for f in PlantState.__slots__))
        sub.regrip = state.regrip[idx].copy()
        sub.support_s = state.support_s[idx].copy()
    return sub


def _scatter(where: Sequence[NDArray[np.intp]], arrays: Sequence[Any], B: int) -> Any:
    """One ``(B, ...)`` array from per-group arrays: group ``g``'s ``arrays[g]`` at learners ``where[g]``
    (together ``0..B-1``)."""
    first = np.asarray(arrays[0])
    out = np.empty((B, *first.shape[1:]), dtype=first.dtype)
    for idx, v in zip(where, arrays, strict=True):
        out[idx] = v
    return out


def _merge_states(state: OnlineState, where: list[NDArray[np.intp]], subs: list[OnlineState]) -> None:
    """Put the sub-batches ``subs`` (learners ``where``) back into ``state``."""
    merge = functools.partial(_scatter, where, B=state.batch)
    state.actor.W = [merge([s.actor.W[i] for s in subs]) for i in range(len(state.actor.W))]
    state.critic.a = merge([s.critic.a for s in subs])
    state.critic.b = merge([s.critic.b for s in subs])
    state.critic.c = merge([s.critic.c for s in subs])
    state.trace = [merge([s.trace[i] for s in subs]) for i in range(len(state.trace))]
    state.diverged = merge([s.diverged for s in subs])
    if any(s.diverged_at is not None for s in subs):
        state.diverged_at = merge(
            [s.diverged_at if s.diverged_at is not None else np.zeros(s.batch, dtype=np.int64) for s in subs]
        )
    state.plant = PlantState(*(merge([getattr(s.plant, f) for s in subs]) for f in PlantState.__slots__))
    state.regrip = merge([s.regrip for s in subs])
    state.support_s = merge([s.support_s for s in subs])


def _run_split(
    learner: OnlineLearner,
    state: OnlineState,
    frozen: BoolArray,
    setup: SimSetup,
    c: LoopConstants,
    exploration: Sequence[np.random.Generator],
    noise: Sequence[np.random.Generator],
    index: int,
    reward: Callable[[int], Any] | None,
    recorder: Recorder | None,
) -> InteractionLog:
    """One interaction with the learners ``~frozen`` learning and the ``frozen`` ones greedy
    (``learn=False``): each group runs :func:`run_interaction` as a batch of its own, and the results are put
    back in place. A learner's numbers do not depend on the learners beside it, so this is what one batch
    with a per-learner ``learn`` would give. The recorder sees every step of the whole batch, in order."""
    B = len(frozen)
    groups = [(np.flatnonzero(~frozen), True), (np.flatnonzero(frozen), False)]
    subs, logs, steps = [], [], []
    for idx, learn in groups:
        sub = take(state, idx)
        rows: list[tuple[FloatArray, FloatArray, dict[str, FloatArray], BoolArray]] = []

        def keep(X: FloatArray, applied: FloatArray, sig: Any, restarted: BoolArray, rows: Any = rows) -> None:
            rows.append((np.array(X), np.array(applied), {k: np.array(v) for k, v in sig.items()}, np.array(restarted)))

        log = run_interaction(
            learner.subset(idx),
            sub,
            [setup] * len(idx),
            c.take(idx),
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
    _merge_states(state, where, subs)
    merge = functools.partial(_scatter, where, B=B)
    if recorder is not None:
        for k in range(len(steps[0])):
            at = [rows[k] for rows in steps]
            sig = {n: merge([r[2][n] for r in at]) for n in at[0][2]}
            recorder(merge([r[0] for r in at]), merge([r[1] for r in at]), sig, merge([r[3] for r in at]))

    names = [f.name for f in fields(logs[0]) if f.name not in ("index", "weights")]
    merged = {n: merge([getattr(lg, n) for lg in logs]) for n in names}
    return type(logs[0])(index=index, **merged, weights=tuple(w.copy() for w in state.actor.W))


def _replay(
    state: OnlineState, c: LoopConstants, schedule: Schedule, start: int, explore: Sequence[np.random.Generator]
) -> None:
    """Skip the exploration draws a resumed trial's first ``start`` interactions (and its critic's start) used."""
    _ = Critic.new(state.critic.inputs, c.hidden, c.critic_init, explore)
    for i in range(start):
        setup = schedule(i)
        hold = c.hold_steps(setup.control_period_s)
        for g in explore:
            g.standard_normal(setup.n_control_steps // hold + 1)


def train(
    learner: OnlineLearner,
    schedule: Schedule,
    interactions: int,
    seeds: Sequence[int],
    *,
    state: OnlineState | None = None,
    start: int = 0,
    callback: Callable[[Any, OnlineState], None] | None = None,
    reward: Callable[[int], Any] | None = None,
    learn: bool = True,
    recorder: Recorder | None = None,
    log_weights: bool = True,
) -> OnlineResult:
    """On-line learning over ``interactions`` interactions, one learner per seed (see the module docstring).

    Learner ``b`` draws its critic's start and its exploration from ``streams(seeds[b])["exploration"]``
    and interaction ``i``'s sensor noise from ``streams(seeds[b], setup.seed, i)["sensor_noise"]``.
    ``learn=False`` runs the same interactions with the initial controller, greedy and frozen.
    ``reward(batch)`` makes the reward (default :class:`~.reward.SlipReward`); ``recorder`` is passed to
    :func:`run_interaction`; ``callback(log, state)`` runs after each interaction and may change the actor's
    confidences (the hybrid's transfer lands there). ``log_weights=False``: the logs returned leave out the
    confidences after each interaction (``weights=()``; the callback still sees them), so that what a long
    trial keeps does not grow with the rule base and the batch. ``state``/``start`` resume a trial (the exploration
    streams are then re-derived by skipping the draws of the interactions already run, so a resumed trial
    equals an uninterrupted one).

    Interaction ``i`` runs with :func:`constants_at` (the decaying rates), and with ``stop_after_held = K`` the
    stop rule: a learner that has held ``K`` interactions in a row runs greedy and frozen (as ``learn=False``)
    until an interaction with a failure, then learns again with its count at 0. Its count is
    ``state.held_run`` (in the checkpoint); a deployed learner still draws its exploration numbers (unused),
    so the streams and a resume are as without the rule.
    """
    from ...seeding import streams

    if interactions < 0:
        raise InputError(f"interactions must be >= 0, not {interactions}")
    seeds = [int(s) for s in seeds]
    c = learner.constants()
    explore = [streams(s)["exploration"] for s in seeds]
    st = state or new_state(learner, explore)
    if state is not None:  # replay the draws the earlier interactions used
        _replay(st, c, schedule, start, explore)
    stop = learn and c.stop_after_held > 0
    if stop and st.held_run is None:
        st.held_run = np.zeros(len(seeds), dtype=np.int64)
    if learn and c.decay_from_failure and c.decays and st.since_failure is None:
        st.since_failure = np.full(len(seeds), start, dtype=np.int64)  # (a resume without it: from the start)
    logs = []
    for i in range(start, start + interactions):
        setup = schedule(i)
        noise = [streams(s, setup.seed, i)["sensor_noise"] for s in seeds]
        c_i = constants_at(c, decay_count(c, st, i))
        frozen = deployed(st, c) if stop else np.zeros(len(seeds), dtype=bool)
        if frozen.any() and not frozen.all():
            log = _run_split(learner, st, frozen, setup, c_i, explore, noise, i, reward, recorder)
        else:
            rew = None if reward is None else reward(len(seeds))
            log = run_interaction(
                learner, st, [setup] * len(seeds), c_i, explore, noise, index=i,
                learn=learn and not frozen.any(), reward=rew, recorder=recorder,
            )  # fmt: skip
        if stop:  # interactions in a row without a failure the learner observed (not the true-state settle rule)
            assert st.held_run is not None
            st.held_run = np.where(log.failures == 0, st.held_run + 1, 0).astype(np.int64)
        count_failures(c, st, log)
        logs.append(log if log_weights else replace(log, weights=()))
        if callback is not None:
            callback(log, st)
    return OnlineResult(tuple(st.actor.model_of(b) for b in range(len(seeds))), tuple(logs), st)
