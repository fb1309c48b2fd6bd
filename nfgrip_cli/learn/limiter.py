r"""On-line reinforcement learning of the acceleration limiter (Section 5.6.4, Figures 5.21 and 5.22).

Numpy only. Controller (2) of Figure 5.21 — a rule model of the fingertip force and the voltage
controller (1) applies, giving the arm's largest absolute acceleration ``|a_max|`` (Table 5.6) — learns
its rule confidences while controller (1) (a :class:`~nfgrip_cli.fuzzy.FuzzyNetwork` or a
:class:`~nfgrip_cli.fuzzy.hierarchy.Hierarchy` giving the voltage) is frozen and greedy: "Neurofuzzy
controller (1) is trained first; once its training has been completed, Neurofuzzy controller (2) is
trained". ``B`` learners run side by side as one batch (one per seed, say), each with its own
controller (1), confidences, critic, exploration stream and plant; they share nothing, and a learner's
numbers do not depend on how many run beside it (every reduction is per element).

Per learner and control period ``t`` (17 ms):

* controller (1) gives the voltage ``V(t)`` from the loop signals, exactly as
  :class:`~nfgrip_cli.sim.controllers.LimiterController` does;
* **ASN** (controller (2)): ``f(t) = |a_max|`` from the measured force and ``V(t)``; its confidences are the
  learned parameters, kept on each rule's simplex of listed consequents after every update
  (:func:`~nfgrip_cli.learn.confidences.project_simplex`, through
  :class:`~nfgrip_cli.learn.online.actor.BatchedActor`);
* **SAM**: ``a'(t) = clip(f(t) + sigma(t) z, lo, hi)`` with ``[lo, hi]`` the limiter's output range (at
  least 0; the range of its output centres when the file gives none), ``sigma(t) = sigma0_m_s2 *
  clip(exp(-r̂(t-1)), sigma_min, sigma_max)`` (m/s^2); a draw may be held for ``hold_s``; ``s`` is the
  draw ``z`` itself (the score of the Gaussian before the clip, zero-mean at the range's ends too). The
  arm follows ``a = min(a', |a_d|) sgn(a_d)`` over the period;
* **credit where the limit acts** (``gate``): a perturbation changes what the arm does only where the
  limit binds; ``s`` is kept where the greedy limit binds, ``f < |a_d|`` (``|a_d|`` the larger of the
  planner's demand at the period's two ends), and set to 0 elsewhere, so the rules that fire while the
  arm is still (most of a trial) do not random-walk on the critic's noise. The test is on ``f``, not on
  ``a'``: gating on ``min(f, a') < |a_d|`` keeps only the negative draws where ``f >= |a_d| > a'`` (the
  demand's ramps), which, with the critic's systematic TD errors there, drove some learners' limits
  towards 0 in our runs;
* **AEN** (critic, Figure 5.22): the loop's :class:`~nfgrip_cli.learn.online.critic.Critic` (``H`` sigmoid hidden
  units and direct input–output weights; the chapter's three update formulas, GARIC's ``±1`` sgn by
  default) on the normalised force (/2500 mN), applied voltage ((V + 5)/10) and the arm's acceleration as
  the accelerometer reads it after the period — the limiter's action, as the applied voltage is
  controller (1)'s — by default as its magnitude ``|a|/20`` (the limiter acts on ``|a|``; ``signed``: garic's
  ``(a + 20)/40``; ``none``: left out); optionally the measured slip (/80 mm/s, ``critic_slip``) and the
  planner's demand ``|a_d|/20`` (``critic_demand``). Slip is not needed by default: the learner's
  reward during the acceleration blocks is almost all path cost, as the limit keeps the object still;
* **reward**: the slip reward of controller (1) (:class:`~nfgrip_cli.learn.online.reward.SlipReward`: minus the
  measured slip distance over the period, mm, ``failure_reward`` on a drop or crush — or the MDP's reward
  when one is given: "both neurofuzzy controllers share the same Markov decision process") **minus
  the path cost** ``path_cost * |a_d - a| * period`` (``a_d`` and ``a`` sampled at the period's end; summed
  over a trial this is ``path_cost`` times the metrics' ``path_error_m_s``). Without it the trivial
  optimum is ``a_max = 0``: the arm never moves and nothing slips. "Limit only as much as slip
  requires" bounds ``path_cost`` on both sides: above 0, so that any limit beyond the one slip requires
  is a loss (the optimum is the largest slip-free limit, not a smaller one); and small enough that the
  path cost of the limit slip requires stays below the slip (and failures) it avoids. Inside that band
  its size sets only how strongly the path is felt against the slip rewards (the critic's errors scale
  with those). The default, 0.5 mm per m/s, prices one second of the arm held still against the
  accelerometer's full-range demand (20 m/s^2, i.e. 20 m/s of path error) at one failure (10): the
  failure reward's own scale and a sensor's range, no scenario's numbers;
* **internal reinforcement** (eq. 2, GARIC's sign: the reward is maximised): ``r̂ = 0`` at a start
  state; ``r(t) - v(t-1)`` on failure; ``r(t) + gamma v(t) - v(t-1)`` otherwise;
* **ASN update**: garic's ``actor: output`` eligibility rule, ``e = lambda e + (1 - lambda) s da_max/dw``,
  ``Δw = eta r̂ e``, ``lambda = exp(-period / trace_s)`` (garic's trace, normalised by ``1 - lambda``).

Credit assignment: the TD error computed after period ``t``'s step, ``r(t) + gamma v(x(t+1)) - v(x(t))``,
is that of the transition period ``t``'s action caused (its path cost is read at the period's end, and
the critic's ``x(t+1)`` holds the arm's acceleration it produced), so it is paired with period ``t``'s
``s`` and gradient, which enter the trace first (the loop's ``pairing: current``). (Pairing it with period
``t - 1``'s anti-correlates the update with the perturbation at every change of a held draw once the
critic values the arm's acceleration: in our runs the learner then lowered the limit.)

The limiter is a learner (:class:`Limiter`) on the one interaction loop of :mod:`.online.loop`, which owns
the SAM, the critic, r̂, the trace rule, re-grips, logs, checkpoints and the stop/decay rules (off for the
limiter). Failures and the carry-over between interactions are the loop's: on a failure the update takes the failure
branch, the gripper grips anew at once (fingers open, the object on its support for the scenario's lift-
off time) and the next step is a start state; a plant that still holds its object at the end of an
interaction goes on holding it in the next, one that failed starts with open fingers.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ..errors import InputError
from ..fuzzy import FuzzyNetwork
from ..fuzzy.hierarchy import Hierarchy
from ..fuzzy.membership import FloatArray
from ..sim.controllers import StackedForward, structure_key
from ..sim.setup import Action
from .online.loop import InteractionLog, LoopConstants, OnlineResult, train
from .online.params import LimiterParams
from .online.schedule import Schedule


@dataclass(frozen=True, eq=False)
class LimiterLog(InteractionLog):
    """The loop's :class:`~nfgrip_cli.learn.online.loop.InteractionLog` with the cost of limiting the arm."""

    path_error_m_s: FloatArray = field(default_factory=lambda: np.zeros(0))
    """``sum |a_d - a| * period`` over the interaction, m/s"""
    mean_limit_m_s2: FloatArray = field(default_factory=lambda: np.zeros(0))
    """the mean commanded |a_max| over the periods the planner asked the arm to accelerate, m/s^2"""


class Voltage:
    """Controllers (1), frozen and greedy: learner ``b``'s voltage is ``models[b]``'s output, computed as
    :class:`~nfgrip_cli.sim.controllers.LimiterController` does (:func:`exact_forward`, bit for bit the
    scalar path, independent of the batch); learners whose models share a structure (each learner's own
    learned hierarchy, say) are evaluated together (:class:`StackedForward`, the same bits)."""

    def __init__(self, models: Sequence[FuzzyNetwork | Hierarchy]):
        self.models = tuple(models)
        names = {tuple(m.input_names) for m in self.models}
        if len(names) > 1:
            raise InputError(f"controllers (1) read different inputs: {sorted(names)}")
        groups: dict[tuple[Any, ...], list[int]] = {}
        for b, m in enumerate(self.models):
            groups.setdefault(structure_key(m), []).append(b)
        self.groups = [(StackedForward([self.models[b] for b in rows]), np.array(rows)) for rows in groups.values()]
        self.names = tuple(self.models[0].input_names)

    def __call__(self, signals: dict[str, FloatArray]) -> FloatArray:
        X = np.stack([np.asarray(signals[n], dtype=float) for n in self.names], axis=1)
        if len(self.groups) == 1:
            return self.groups[0][0](X)
        out = np.empty(len(self.models))
        for forward, rows in self.groups:
            out[rows] = forward(X[rows])
        return out


def output_bounds(net: FuzzyNetwork) -> tuple[float, float]:
    """The limiter's output range: its ``output_range`` if given, else its output centres' span; at least 0."""
    lo, hi = (float(net.centres.min()), float(net.centres.max())) if net.output_range is None else net.output_range
    return max(0.0, float(lo)), max(0.0, float(hi))


class Limiter:
    """Controller (2) on the interaction loop: learner ``b``'s action is ``|a_max|`` from its limiter's
    inputs (the measured force and controller (1)'s voltage ``controllers_1[b]``), in the limiter's output
    range; the arm follows ``min(a', |a_d|) sgn(a_d)``."""

    score_is_draw = True
    scalar_path = False

    def __init__(self, controllers_1: Sequence[FuzzyNetwork | Hierarchy], limiter: FuzzyNetwork, params: LimiterParams):
        if not isinstance(limiter, FuzzyNetwork):
            raise InputError(f"the limiter must be a flat rule base, not a {type(limiter).__name__}")
        missing = [n for n in limiter.input_names if n not in ("slip", "force", "acceleration", "voltage")]
        if missing:
            raise InputError(f"the limiter reads {missing}: not loop signals (slip, force, acceleration, voltage)")
        self.controllers_1, self.model, self.params = tuple(controllers_1), limiter, params
        self.voltage = Voltage(self.controllers_1)
        self.bounds = output_bounds(limiter)
        self.critic_inputs = params.critic_inputs
        self.names = tuple(limiter.input_names)

    def constants(self) -> LoopConstants:
        p = self.params
        return LoopConstants.of(p, sign=1.0, momentum=0.0, value_rule=False, current=True, sigma0=p.sigma0_m_s2)

    def subset(self, idx: NDArray[np.intp]) -> Limiter:
        return Limiter([self.controllers_1[b] for b in idx.tolist()], self.model, self.params)

    def begin(self, batch: int, period_s: float) -> None:
        self.period_s = period_s
        self.path_err, self.limit_sum, self.limit_n = np.zeros(batch), np.zeros(batch), np.zeros(batch)

    def propose(
        self, actor: Any, signals: dict[str, FloatArray]
    ) -> tuple[FloatArray, list[FloatArray], FloatArray, Any]:
        B = actor.batch
        sig = {n: np.broadcast_to(np.asarray(v, dtype=float), (B,)) for n, v in signals.items()}
        V = self.voltage(sig)
        X = np.stack([V if n == "voltage" else sig[n] for n in self.names], axis=1)
        y, (g,) = actor.forward(X)
        f = np.abs(y)  # the limiter's output is used as |a_max| (LimiterController)
        g = g * np.where(y < 0.0, -1.0, 1.0)[:, None, None]
        return f, [g], X, (V, np.abs(sig["desired_acceleration"]))

    def command(self, applied: FloatArray, context: Any) -> Action:
        return Action(context[0], applied)

    def observe(
        self, res: Any, applied: FloatArray, s: FloatArray, f: FloatArray, reward: FloatArray, context: Any
    ) -> tuple[FloatArray, FloatArray, dict[str, FloatArray]]:
        V, demand_now = context
        B, p = len(V), self.params
        a_d = np.broadcast_to(np.asarray(res.accel_desired_m_s2, dtype=float), (B,))
        a_arm = np.broadcast_to(np.asarray(res.accel_m_s2, dtype=float), (B,))
        demand = np.maximum(demand_now, np.abs(a_d))
        if p.gate:
            s = np.where(f < demand, s, 0.0)
        moving = demand > 0.0
        self.limit_sum += np.where(moving, applied, 0.0)
        self.limit_n += moving
        gap = np.abs(a_d - a_arm) * self.period_s
        self.path_err += gap
        nxt = {n: np.broadcast_to(np.asarray(v, dtype=float), (B,)) for n, v in res.signals.items()}
        seen = {**nxt, "voltage": V, "acceleration_magnitude": np.abs(nxt["acceleration"]), "demand": demand}
        return reward - p.path_cost * gap, s, seen

    def log(self, **base: Any) -> LimiterLog:
        return LimiterLog(
            **base,
            path_error_m_s=self.path_err,
            mean_limit_m_s2=np.where(self.limit_n > 0, self.limit_sum / np.maximum(self.limit_n, 1), np.nan),
        )


def from_config(config: Any) -> Limiter:
    """The learner of a ``limiter`` training configuration: controller (2) from ``init``, controller (1)
    frozen."""
    if config.controller_1 is None:
        raise InputError("limiter learning needs controller (1): --init a kind: limiter file")
    return Limiter([config.controller_1], config.init, config.limiter)


def train_limiter(
    controllers_1: Sequence[FuzzyNetwork | Hierarchy],
    limiter_start: FuzzyNetwork,
    schedule: Schedule,
    interactions: int,
    params: LimiterParams,
    seeds: Sequence[int],
    **options: Any,
) -> OnlineResult:
    """Learn controller (2) on-line over ``interactions`` interactions, one learner per seed.

    Learner ``b`` runs ``controllers_1[b]`` (frozen, greedy) as its voltage controller and starts its
    limiter from ``limiter_start``; the streams and ``options`` (``reward``: the base reward, default
    :class:`~.online.reward.SlipReward`, to which the path cost is added; ``callback``, ``learn``, a resume
    from ``state``/``start``) are the loop's (:func:`.online.loop.train`).
    """
    if len(controllers_1) != len(seeds):
        raise InputError(f"{len(controllers_1)} controllers (1) for {len(seeds)} seeds")
    return train(Limiter(controllers_1, limiter_start, params), schedule, interactions, seeds, **options)
