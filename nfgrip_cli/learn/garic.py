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

Across interactions (both off by default): the rates may decay (``decay_interactions``: interaction ``i``
runs with eta, beta1, beta2 times ``1 / (1 + i / N)``; ``exploration_decay_interactions``: sigma0
likewise), and a stop rule may deploy a learner (``stop_after_held = K``: after ``K`` held interactions in
a row it runs greedy and frozen, as ``learn=False``, until an interaction with a failure — what the
chapter's system sees — then learns again).

GARIC is a learner (:class:`Garic`) on the one interaction loop of :mod:`.online.loop`, which owns the SAM,
the critic, r̂, the actor's update rules, re-grips, logs, the decay and the stop rule; this module holds
GARIC's constants and what GARIC supplies to the loop (its action is the rule model's voltage).

Speed, without changing a bit of any result (``tests/golden_online.py``): one learner runs the loop's float
copy (:mod:`.online.scalar`) with its actor on the compiled kernels of :mod:`.kernels` (numba;
``NFGRIP_NO_JIT=1`` or no numba: numpy, the same numbers); the simulator steps only the plants that need
their physics steps (:class:`~nfgrip_cli.sim.rollout.Sim`).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any, Literal

import numpy as np
from numpy.typing import NDArray

from ..errors import InputError
from ..fuzzy import FuzzyNetwork
from ..fuzzy.hierarchy import Hierarchy
from ..fuzzy.membership import FloatArray
from .online.critic import CriticRates
from .online.loop import InteractionLog, LoopConstants, OnlineResult, OnlineState, Recorder, train
from .online.schedule import Schedule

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


def critic_inputs(model: FuzzyNetwork | Hierarchy) -> tuple[str, ...]:
    """Slip, force and voltage (Figure 5.7), plus acceleration when the actor reads it (Figure 5.14)."""
    names = ("slip", "force", "voltage")
    return (*names, "acceleration") if "acceleration" in model.input_names else names


def loop_constants(p: GaricParams) -> LoopConstants:
    """GARIC's constants as the loop reads them."""
    return LoopConstants(
        gamma=p.gamma,
        sign=-1.0 if p.reinforcement_sign == "chapter" else 1.0,
        critic=CriticRates(p.beta1, p.beta2, p.sgn == "chapter"),
        eta=p.eta,
        momentum=p.momentum,
        value_rule=p.actor == "value",
        current=p.pairing == "current",
        sigma0=p.sigma0_v,
        sigma_min=p.sigma_min,
        sigma_max=p.sigma_max,
        rhat_clip=p.rhat_clip,
        trace_s=p.trace_s,
        hold_s=p.hold_s,
        hidden=int(p.hidden),
        critic_init=p.critic_init,
        decay_interactions=p.decay_interactions,
        exploration_decay_interactions=p.exploration_decay_interactions,
        stop_after_held=int(p.stop_after_held),
    )


class Garic:
    """GARIC on the interaction loop: the action is the rule model's voltage on the loop signals, clipped
    to the motor's ±5 V; the critic reads slip, force, the applied voltage (and acceleration when the actor
    reads it)."""

    bounds = (-5.0, 5.0)
    score_is_draw = False
    scalar_path = True

    def __init__(self, model: FuzzyNetwork | Hierarchy, params: GaricParams):
        self.model, self.params = model, params
        self.critic_inputs = critic_inputs(model)
        self.names = tuple(model.input_names)

    def constants(self) -> LoopConstants:
        return loop_constants(self.params)

    def subset(self, idx: NDArray[np.intp]) -> Garic:
        return self

    def begin(self, batch: int, period_s: float) -> None:
        pass

    def propose(
        self, actor: Any, signals: dict[str, FloatArray]
    ) -> tuple[FloatArray, list[FloatArray], FloatArray, Any]:
        X = np.stack([signals[n] for n in self.names], axis=1)
        f, grads = actor.forward(X)
        return f, grads, X, None

    def command(self, applied: FloatArray, context: Any) -> FloatArray:
        return applied

    def observe(
        self, res: Any, applied: FloatArray, s: FloatArray, f: FloatArray, reward: FloatArray, context: Any
    ) -> tuple[FloatArray, FloatArray, dict[str, FloatArray]]:
        # the critic's view of the state after the step: the applied voltage is that of the period
        return reward, s, {**res.signals, "voltage": applied}

    def log(self, **base: Any) -> InteractionLog:
        return InteractionLog(**base)


def train_garic(
    model: FuzzyNetwork | Hierarchy,
    schedule: Schedule,
    interactions: int,
    params: GaricParams,
    seeds: Sequence[int],
    *,
    state: OnlineState | None = None,
    start: int = 0,
    callback: Callable[[InteractionLog, OnlineState], None] | None = None,
    reward: Callable[[int], Any] | None = None,
    learn: bool = True,
    recorder: Recorder | None = None,
) -> OnlineResult:
    """GARIC over ``interactions`` interactions, one learner per seed (:func:`.online.loop.train`, whose
    arguments these are). ``learn=False`` runs the same interactions with the initial controller, greedy and
    frozen (the supervised controller's trial)."""
    return train(
        Garic(model, params), schedule, interactions, seeds, state=state, start=start, callback=callback,
        reward=reward, learn=learn, recorder=recorder,
    )  # fmt: skip
