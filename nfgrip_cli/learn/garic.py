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
likewise; ``decay_from: failure``: ``i`` counts, per learner, the interactions since its last failure), and a
stop rule may deploy a learner (``stop_after_held = K``: after ``K`` held interactions in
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

from collections.abc import Sequence
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ..fuzzy import FuzzyNetwork
from ..fuzzy.hierarchy import Hierarchy
from ..fuzzy.membership import FloatArray
from .online.loop import InteractionLog, LoopConstants, OnlineResult, train
from .online.params import GaricParams
from .online.schedule import Schedule


def critic_inputs(model: FuzzyNetwork | Hierarchy) -> tuple[str, ...]:
    """Slip, force and voltage (Figure 5.7), plus acceleration when the actor reads it (Figure 5.14)."""
    names = ("slip", "force", "voltage")
    return (*names, "acceleration") if "acceleration" in model.input_names else names


def loop_constants(p: GaricParams) -> LoopConstants:
    """GARIC's constants as the loop reads them."""
    return LoopConstants.of(
        p,
        sign=-1.0 if p.reinforcement_sign == "chapter" else 1.0,
        momentum=p.momentum,
        value_rule=p.actor == "value",
        current=p.pairing == "current",
        sigma0=p.sigma0_v,
        decay_interactions=p.decay_interactions,
        exploration_decay_interactions=p.exploration_decay_interactions,
        decay_from_failure=p.decay_from == "failure",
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


def from_config(config: Any) -> Garic:
    """The learner of a ``reinforcement`` or ``hybrid`` training configuration."""
    return Garic(config.init, config.garic)


def train_garic(
    model: FuzzyNetwork | Hierarchy,
    schedule: Schedule,
    interactions: int,
    params: GaricParams,
    seeds: Sequence[int],
    **options: Any,
) -> OnlineResult:
    """GARIC over ``interactions`` interactions, one learner per seed: :func:`.online.loop.train` of
    :class:`Garic`, whose ``options`` (``state``/``start``, ``callback``, ``reward``, ``learn``, ``recorder``)
    these are. ``learn=False`` runs the same interactions with the initial controller, greedy and frozen
    (the supervised controller's trial)."""
    return train(Garic(model, params), schedule, interactions, seeds, **options)
