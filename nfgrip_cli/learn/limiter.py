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
  (:func:`~nfgrip_cli.learn.confidences.project_simplex`, through the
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
* **AEN** (critic, Figure 5.22): garic's :class:`~nfgrip_cli.learn.garic.Critic` (``H`` sigmoid hidden
  units and direct input–output weights; the chapter's three update formulas, GARIC's ``±1`` sgn by
  default) on the normalised force (/2500 mN), applied voltage ((V + 5)/10) and the arm's acceleration as
  the accelerometer reads it after the period — the limiter's action, as the applied voltage is
  controller (1)'s — by default as its magnitude ``|a|/20`` (the limiter acts on ``|a|``; ``signed``: garic's
  ``(a + 20)/40``; ``none``: left out); optionally the measured slip (/80 mm/s, ``critic_slip``) and the
  planner's demand ``|a_d|/20`` (``critic_demand``). Slip is not needed by default: the learner's
  reward during the acceleration blocks is almost all path cost, as the limit keeps the object still;
* **reward**: the slip reward of controller (1) (:class:`~nfgrip_cli.learn.garic.SlipReward`: minus the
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
``s`` and gradient, which enter the trace first. (Pairing it with period ``t - 1``'s, as garic's loop
does, anti-correlates the update with the perturbation at every change of a held draw once the critic
values the arm's acceleration: in our runs the learner then lowered the limit.)

Failures and the carry-over between interactions are garic's: on a failure the update takes the failure
branch, the gripper grips anew at once (fingers open, the object on its support for the scenario's lift-
off time) and the next step is a start state; a plant that still holds its object at the end of an
interaction goes on holding it in the next, one that failed starts with open fingers.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..errors import InputError
from ..fuzzy import FuzzyNetwork
from ..fuzzy.defuzz import BoolArray
from ..fuzzy.hierarchy import Hierarchy
from ..fuzzy.membership import FloatArray
from ..plant.gripper import PlantState
from ..sim.controllers import StackedForward, structure_key
from ..sim.rollout import Action, SimSetup
from .garic import (
    _NORMALISE,
    Critic,
    GaricParams,
    InteractionLog,
    Schedule,
    finish_interaction,
    start_interaction,
)
from .online.actor import BatchedActor


@dataclass(frozen=True)
class LimiterParams:
    """The limiter learner's constants (the chapter gives none for controller (2))."""

    path_cost: float = 0.5
    """reward units (mm of slip) per m/s of path error ``∫|a_d - a| dt``: one second of the arm held still
    against a full-range demand (20 m/s^2) costs as much as a failure (10)"""
    gamma: float = math.exp(-0.017 / 0.5)
    """discount per control period (a 0.5 s horizon at 17 ms, as training/hierarchy-standard.yaml)"""
    beta1: float = 0.05
    """critic's hidden-layer rate"""
    beta2: float = 0.05
    """critic's output-layer rate"""
    eta: float = 0.05
    """actor's learning rate (0.3 and 1.0 let single learners wander to a_max near 0 on their noise)"""
    hidden: int = 5
    """critic hidden units (chapter's AEN of controller (1): 5)"""
    sgn: str = "garic"
    """sgn(c) in the critic update: ``chapter`` {0, 1} or ``garic`` ±1"""
    sigma0_m_s2: float = 2.0
    """exploration scale of |a_max|, m/s^2"""
    sigma_min: float = 0.0
    """clip of exp(-r̂) from below"""
    sigma_max: float = 2.0
    """clip of exp(-r̂) from above"""
    rhat_clip: float = 2.0
    """|r̂| is clipped to this before it is used"""
    trace_s: float = 0.3
    """eligibility time constant, s"""
    hold_s: float = 0.1
    """an exploration draw is held this long, s (0: a new draw every period)"""
    critic_init: float = 0.1
    """the critic's weights start uniform in [-critic_init, critic_init]"""
    critic_slip: bool = False
    """the critic also reads the measured slip"""
    critic_acceleration: str = "magnitude"
    """the critic reads the arm's acceleration as ``magnitude`` |a| (the limiter acts on |a|), ``signed``,
    or not at all (``none``)"""
    critic_demand: bool = False
    """the critic also reads the planner's demand |a_d| (then it can tell a limit from a ramp)"""
    gate: bool = True
    """credit a perturbation only where the greedy limit binds (``f < |a_d|``)"""

    def __post_init__(self) -> None:
        problems = []
        if not (math.isfinite(self.gamma) and 0.0 <= self.gamma <= 1.0):
            problems.append(f"gamma must be in [0, 1], not {self.gamma}")
        for name in ("path_cost", "beta1", "beta2", "eta", "sigma0_m_s2", "trace_s", "critic_init", "hold_s"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v >= 0.0):
                problems.append(f"{name} must be a finite number >= 0, not {v}")
        if not (self.sigma_min >= 0.0 and self.sigma_max >= self.sigma_min):
            problems.append("sigma_min must be >= 0 and sigma_max >= sigma_min")
        if not self.rhat_clip > 0.0:
            problems.append(f"rhat_clip must be > 0, not {self.rhat_clip}")
        if int(self.hidden) != self.hidden or self.hidden < 1:
            problems.append(f"hidden must be a whole number >= 1, not {self.hidden}")
        if self.critic_acceleration not in ("magnitude", "signed", "none"):
            problems.append(
                f'critic_acceleration must be "magnitude", "signed" or "none", not {self.critic_acceleration!r}'
            )
        if self.sgn not in ("chapter", "garic"):
            problems.append(f'sgn must be "chapter" or "garic", not {self.sgn!r}')
        if problems:
            raise InputError("; ".join(problems))

    def critic_params(self) -> GaricParams:
        """What :meth:`Critic.update` reads (its rates and sgn), as garic's parameters."""
        return GaricParams(beta1=self.beta1, beta2=self.beta2, sgn=self.sgn)  # type: ignore[arg-type]

    @property
    def critic_inputs(self) -> tuple[str, ...]:
        acc = {"signed": ("acceleration",), "magnitude": ("acceleration_magnitude",), "none": ()}
        names: tuple[str, ...] = ("force", "voltage", *acc[self.critic_acceleration])
        if self.critic_slip:
            names = ("slip", *names)
        return (*names, "demand") if self.critic_demand else names


@dataclass(frozen=True, eq=False)
class LimiterLog(InteractionLog):
    """garic's :class:`~nfgrip_cli.learn.garic.InteractionLog` with the cost of limiting the arm."""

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


@dataclass(eq=False)
class LimiterState:
    """What carries over from one interaction to the next: the learners and their plants."""

    voltage: Voltage
    actor: BatchedActor
    critic: Critic
    trace: FloatArray
    plant: PlantState | None = None
    regrip: BoolArray | None = None
    support_s: FloatArray | None = None
    diverged: BoolArray = field(default_factory=lambda: np.zeros(0, dtype=bool))


@dataclass(frozen=True, eq=False)
class LimiterResult:
    models: tuple[FuzzyNetwork, ...]
    """each learner's controller (2) with its learned confidences"""
    logs: tuple[LimiterLog, ...]
    state: LimiterState = field(repr=False)


def new_state(
    controllers_1: Sequence[FuzzyNetwork | Hierarchy],
    limiter: FuzzyNetwork,
    params: LimiterParams,
    critic_rngs: Sequence[np.random.Generator],
) -> LimiterState:
    if len(controllers_1) != len(critic_rngs):
        raise InputError(f"{len(controllers_1)} controllers (1) for {len(critic_rngs)} learners")
    if not isinstance(limiter, FuzzyNetwork):
        raise InputError(f"the limiter must be a flat rule base, not a {type(limiter).__name__}")
    missing = [n for n in limiter.input_names if n not in ("slip", "force", "acceleration", "voltage")]
    if missing:
        raise InputError(f"the limiter reads {missing}: not loop signals (slip, force, acceleration, voltage)")
    actor = BatchedActor(limiter, len(critic_rngs))
    c = Critic.new(params.critic_inputs, params.hidden, params.critic_init, critic_rngs)
    critic = LimiterCritic(c.inputs, c.a, c.b, c.c)
    return LimiterState(
        Voltage(controllers_1), actor, critic, np.zeros_like(actor.W[0]), diverged=np.zeros(len(critic_rngs), bool)
    )


class LimiterCritic(Critic):
    """garic's :class:`Critic` (the same network and update) with the limiter's inputs normalised too:
    garic's ranges for slip, force, voltage and the signed acceleration, and [0, 20] m/s^2 (the
    accelerometer's range) for the acceleration's magnitude and the planner's demand ``|a_d|``."""

    def features(self, signals: dict[str, FloatArray]) -> FloatArray:
        cols = []
        for name in self.inputs:
            lo, hi = _NORMALISE.get(name, (0.0, 20.0))
            cols.append((np.minimum(np.maximum(signals[name], lo), hi) - lo) / (hi - lo))
        return np.stack(cols, axis=1)


def run_interaction(
    state: LimiterState,
    setups: Sequence[SimSetup],
    params: LimiterParams,
    exploration: Sequence[np.random.Generator],
    noise: Sequence[np.random.Generator] | None,
    index: int = 0,
    learn: bool = True,
    reward: Any = None,
    recorder: Callable[[dict[str, FloatArray]], None] | None = None,
) -> LimiterLog:
    """One interaction of every learner (learner ``b`` on ``setups[b]``); updates ``state`` in place.

    ``exploration[b]`` drives learner ``b``'s SAM, ``noise`` the sensor noise; ``reward`` is the base
    reward (a simulator reward with ``failed`` and ``restart(mask)``: :class:`SlipReward`, the default, or
    an MDP's) to which the path cost is added. ``learn=False``: greedy and frozen (no SAM, no update).
    ``recorder(step)`` sees every period's numbers (``f``, ``a_cmd``, ``s``, ``r``, ``rhat``, ``demand``).
    """
    B = len(setups)
    sim, rew, start_state, regrip_support = start_interaction(state, setups, noise, reward)
    T, period, p = sim.n_steps, sim.period_s, params
    actor, critic, volt = state.actor, state.critic, state.voltage
    cp = p.critic_params()
    net = actor.nets[0]
    lo, hi = output_bounds(net)
    lim_inputs = tuple(net.input_names)
    hold = max(1, int(round(p.hold_s / period))) if p.hold_s > 0 else 1
    z = np.stack([g.standard_normal(T // hold + 1) for g in exploration])  # (B, draws)
    lam = math.exp(-period / p.trace_s) if p.trace_s > 0 else 0.0
    res = sim.reset(initial=start_state)
    started = np.zeros(B, dtype=bool)
    failures = np.zeros(B, dtype=np.int64)
    failed_at = np.full(B, np.nan)
    total_r, sum_rhat, n_rhat = np.zeros(B), np.zeros(B), np.zeros(B)
    slip, path_err = np.zeros(B), np.zeros(B)
    limit_sum, limit_n = np.zeros(B), np.zeros(B)
    path = np.array(res.state.slip_path_mm, dtype=float)
    w_start = actor.W[0].copy()
    rhat_prev = np.zeros(B)
    prev: dict[str, Any] = {}
    with np.errstate(over="ignore", invalid="ignore"):
        for k in range(T):
            sig = {n: np.broadcast_to(np.asarray(v, dtype=float), (B,)) for n, v in res.signals.items()}
            V = volt(sig)
            X = np.stack([V if n == "voltage" else sig[n] for n in lim_inputs], axis=1)
            y, (g,) = actor.forward(X)
            f = np.abs(y)  # the limiter's output is used as |a_max| (LimiterController)
            g = g * np.where(y < 0.0, -1.0, 1.0)[:, None, None]
            if learn:
                spread = np.exp(-np.minimum(np.maximum(rhat_prev, -p.rhat_clip), p.rhat_clip))
                sigma = p.sigma0_m_s2 * np.minimum(np.maximum(spread, p.sigma_min), p.sigma_max)
                draw = z[:, k // hold]
                a_cmd = np.minimum(np.maximum(f + sigma * draw, lo), hi)
                # the score of the draw itself, not of the clipped limit: (a' - f) / sigma after the clip
                # has a mean away from 0 near the range's ends, which carries the TD error's mean into the
                # update and made both ends attractors in our runs
                s = np.where(sigma > 0.0, draw, 0.0)
            else:
                a_cmd, s = f, np.zeros(B)
            demand_now = np.abs(sig["desired_acceleration"])
            res = sim.step(Action(V, a_cmd))
            a_d = np.broadcast_to(np.asarray(res.accel_desired_m_s2, dtype=float), (B,))
            a_arm = np.broadcast_to(np.asarray(res.accel_m_s2, dtype=float), (B,))
            demand = np.maximum(demand_now, np.abs(a_d))
            if p.gate:
                s = np.where(f < demand, s, 0.0)
            moving = demand > 0.0
            limit_sum += np.where(moving, a_cmd, 0.0)
            limit_n += moving
            gap = np.abs(a_d - a_arm) * period
            path_err += gap
            now = res.state.slip_path_mm
            slip += now - path
            r = np.asarray(res.reward, dtype=float) - p.path_cost * gap
            failed = rew.failed.copy()
            if learn:
                nxt = {n: np.broadcast_to(np.asarray(v, dtype=float), (B,)) for n, v in res.signals.items()}
                seen = {**nxt, "voltage": V, "acceleration_magnitude": np.abs(nxt["acceleration"]), "demand": demand}
                x_now = critic.features(seen)
                v_now, y_now = critic.value(x_now)
                if started.any():
                    target = np.where(failed, 0.0, p.gamma * v_now)
                    rhat = np.where(started, r + target - prev["v"], 0.0)
                    rhat = np.minimum(np.maximum(rhat, -p.rhat_clip), p.rhat_clip)
                    state.diverged |= started & ~np.isfinite(rhat)
                    learning = started & ~state.diverged
                    rhat = np.where(learning, rhat, 0.0)
                    critic.update(rhat, prev["x"], prev["y"], cp, learning)
                    # r̂ here is the TD error of this period's transition, caused by this period's action:
                    # it scores this period's perturbation (the arm's acceleration after the period, a
                    # critic input, already carries it)
                    e = lam * state.trace + (1.0 - lam) * s[:, None, None] * g
                    state.trace = np.where(learning[:, None, None], e, state.trace)
                    delta = p.eta * rhat[:, None, None] * state.trace
                    finite = np.isfinite(delta).reshape(B, -1).all(axis=1)
                    state.diverged |= learning & ~finite
                    actor.update([delta], learning & finite)
                else:
                    rhat = np.zeros(B)
                total_r += r
                sum_rhat += np.where(started, rhat, 0.0)
                n_rhat += started
                rhat_prev = np.where(failed, 0.0, rhat)
                prev = {"x": x_now, "y": y_now, "v": v_now}
                started = ~failed
            else:
                total_r += r
            if recorder is not None:
                recorder(
                    {
                        "f": f,
                        "a_cmd": a_cmd,
                        "s": s,
                        "r": r,
                        "rhat": rhat if learn else np.zeros(B),
                        "demand": demand,
                        "failed": failed,
                    }
                )
            failed_at = np.where(failed & np.isnan(failed_at), res.t_s, failed_at)
            failures += failed
            if failed.any() and not res.truncated:  # the operator hands the object back: grip anew
                rew.restart(failed)
                res = sim.regrip(failed, regrip_support)
            path = np.array(res.state.slip_path_mm, dtype=float)
    finish_interaction(state, sim)
    change = np.abs(actor.W[0] - w_start).reshape(B, -1).max(axis=1)
    return LimiterLog(
        index=index,
        held=failures == 0,
        failures=failures,
        failed_at_s=failed_at,
        slip_mm=slip,
        reward=total_r,
        mean_rhat=np.where(n_rhat > 0, sum_rhat / np.maximum(n_rhat, 1), 0.0),
        largest_change=change,
        diverged=state.diverged.copy(),
        weights=(actor.W[0].copy(),),
        path_error_m_s=path_err,
        mean_limit_m_s2=np.where(limit_n > 0, limit_sum / np.maximum(limit_n, 1), np.nan),
    )


def train_limiter(
    controllers_1: Sequence[FuzzyNetwork | Hierarchy],
    limiter_start: FuzzyNetwork,
    schedule: Schedule,
    interactions: int,
    params: LimiterParams,
    seeds: Sequence[int],
    *,
    reward: Callable[[int], Any] | None = None,
    learn: bool = True,
    callback: Callable[[LimiterLog, LimiterState], None] | None = None,
) -> LimiterResult:
    """Learn controller (2) on-line over ``interactions`` interactions, one learner per seed.

    Learner ``b`` runs ``controllers_1[b]`` (frozen, greedy) as its voltage controller and starts its
    limiter from ``limiter_start``; it draws its critic's start and its exploration from
    ``streams(seeds[b])["exploration"]`` and interaction ``i``'s sensor noise from
    ``streams(seeds[b], setup.seed, i)["sensor_noise"]`` (garic's streams). ``reward(batch)`` makes the
    base reward (default :class:`SlipReward`); the path cost is added to it. ``callback(log, state)``
    runs after each interaction. ``learn=False`` runs the same interactions greedy and frozen.
    """
    from ..seeding import streams

    if interactions < 0:
        raise InputError(f"interactions must be >= 0, not {interactions}")
    seeds = [int(s) for s in seeds]
    if len(controllers_1) != len(seeds):
        raise InputError(f"{len(controllers_1)} controllers (1) for {len(seeds)} seeds")
    explore = [streams(s)["exploration"] for s in seeds]
    st = new_state(controllers_1, limiter_start, params, explore)
    logs = []
    for i in range(interactions):
        setup = schedule(i)
        noise = [streams(s, setup.seed, i)["sensor_noise"] for s in seeds]
        rew = None if reward is None else reward(len(seeds))
        log = run_interaction(st, [setup] * len(seeds), params, explore, noise, index=i, learn=learn, reward=rew)
        logs.append(log)
        if callback is not None:
            callback(log, st)
    return LimiterResult(tuple(st.actor.model_of(b) for b in range(len(seeds))), tuple(logs), st)  # type: ignore[misc]
