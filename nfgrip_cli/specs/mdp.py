"""``kind: mdp`` — the hand-designed MDP transition graph of Section 5.4.2 (Figure 5.4).

The chapter fixes the state set {not_touching, slipping, crushing, OK} and the action set {grip, release},
the parameters alpha and beta (transition probabilities), the OK reward c (F_max - F)/F_max (1 + t_OK)
and the -16 punishment of arcs that should never occur. Figure 5.4 itself is not printed, so the arcs
are the file's to declare. Each state carries the sensor thresholds that classify a reading as that
state; each action how an applied voltage maps to it.

Structure is checked by pydantic; the cross-field checks (names resolve, each action node's
probabilities sum to 1, every state reachable from the start state, arc rewards finite and bounded,
alpha + beta < 1) live in :func:`check_mdp` so that every problem is reported at once. Numbers are
strict (``true`` and ``'0.85'`` are not numbers) and bounded (the module's ``MAX_*`` constants) so that
the solved values are finite.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Annotated, Literal

from pydantic import AllowInfNan, Field
from pydantic import Strict as _StrictType

from ..errors import Problem
from .common import Name, Real, Strict, Text

STATES = ("not_touching", "slipping", "crushing", "OK")
ACTIONS = ("grip", "release")
PARAMETERS = ("alpha", "beta", "rest")
SUM_TOLERANCE = 1e-9

# Bounds (README, "Limits"): with them every reward, value and Q of the solved graph is finite
# (|r| <= MAX_REWARD (1 + MAX_TIME_IN_STATE_S) MAX_FORCE_MN / MIN_F_MAX_MN, and |V| <= |r| / (1 - MAX_GAMMA)).
MAX_REWARD = 1e6
"""largest magnitude of a reward value (an arc's number or timed value, c, the never-expected reward)"""
MAX_TIME_IN_STATE_S = 600.0
"""the longest time in a state: the longest trial a scenario may ask for (``duration_s`` <= 600 s)"""
MAX_FORCE_MN = 1e6
"""largest force (F, F_max, the force thresholds), mN: a sensor's range ends are bounded by 1e6 too"""
MIN_F_MAX_MN = 1.0
"""smallest F_max, mN (the OK reward divides by it)"""
MAX_THRESHOLD = 1e6
"""largest magnitude of a slip or voltage threshold, in the signal's unit"""
MAX_GAMMA = 0.999
"""largest discount: value iteration converges within its 100,000 iterations (0.999: about 25,000)"""

Reward = Annotated[Real, Field(ge=-MAX_REWARD, le=MAX_REWARD)]
Force = Annotated[Real, Field(ge=0, le=MAX_FORCE_MN)]
LooseNumber = Annotated[float, _StrictType(), AllowInfNan(True)]
"""a number (not a string, not a boolean) that may be infinite or NaN: in a union, where check_mdp reports
a non-finite or out-of-range value by its place with a clear message"""


class NotTouchingState(Strict):
    description: Text = ""
    force_at_most_mn: Force = Field(
        default=0.0,
        description="measured force <= this (mN) classifies as not_touching (the chapter: the force signal is zero); "
        "checked first",
    )


class CrushingState(Strict):
    description: Text = ""
    by: Literal["operator", "force"] = Field(
        default="operator",
        description="operator: the operator's indication (in simulation the true crush outcome stands in for it; "
        "the chapter's choice); force: measured force above force_above_mn. Checked second",
    )
    force_above_mn: Annotated[Real, Field(gt=0, le=MAX_FORCE_MN)] | None = Field(
        default=None, description="with by: force, measured force > this (mN) classifies as crushing"
    )


class SlippingState(Strict):
    description: Text = ""
    slip_above_mm_s: Annotated[Real, Field(ge=0, le=MAX_THRESHOLD)] = Field(
        default=0.0, description="measured slip rate > this (mm/s) classifies as slipping; checked third"
    )


class OkState(Strict):
    description: Text = Field(default="", description="OK is every reading the other three states do not claim")


class StatesSpec(Strict):
    """The chapter's four states, each with what classifies a sensor reading as it (first match wins)."""

    not_touching: NotTouchingState = NotTouchingState()
    slipping: SlippingState = SlippingState()
    crushing: CrushingState = CrushingState()
    OK: OkState = OkState()


class GripAction(Strict):
    description: Text = ""
    voltage_above_v: Annotated[Real, Field(ge=-MAX_THRESHOLD, le=MAX_THRESHOLD)] = Field(
        default=0.0, description="applied motor voltage > this (V) is the action grip; anything else is release"
    )


class ReleaseAction(Strict):
    description: Text = Field(default="", description="release is every voltage grip does not claim")


class ActionsSpec(Strict):
    grip: GripAction = GripAction()
    release: ReleaseAction = ReleaseAction()


class ParametersSpec(Strict):
    alpha: Real = Field(gt=0, lt=1, description="transition probability into the desired state (chapter: 0.85)")
    beta: Real = Field(gt=0, lt=1, description="usually into an undesirable state (chapter: 0.12)")


class OkRewardSpec(Strict):
    c: Reward = Field(default=20.0, description="the constant c of c (F_max - F)/F_max (1 + t_OK) (chapter: 20)")
    f_max_mn: Real = Field(default=2500.0, ge=MIN_F_MAX_MN, le=MAX_FORCE_MN, description="F_max, mN (chapter: 2500)")


class TimedReward(Strict):
    timed: LooseNumber = Field(description="reward value * (1 + t), t = time spent in the origin state, s")


class SolveSpec(Strict):
    gamma: Real = Field(default=0.47, ge=0, le=MAX_GAMMA, description="discount factor (chapter: 0.47)")
    time_in_state_s: Real = Field(
        default=0.0,
        ge=0,
        le=MAX_TIME_IN_STATE_S,
        description="nominal time in the origin state for time-scaled rewards, s",
    )
    force_mn: Force = Field(default=1000.0, description="nominal measured force F for the OK reward, mN")


Probability = LooseNumber | Literal["alpha", "beta", "rest"]
RewardValue = LooseNumber | Literal["ok", "never"] | TimedReward


class Arc(Strict):
    from_: Text = Field(alias="from", description="origin state")
    action: Text = Field(description="grip or release")
    to: Text = Field(description="destination state")
    probability: Probability = Field(description="a number in [0, 1], or alpha, beta, rest (rest = 1 - alpha - beta)")
    reward: RewardValue = Field(
        description="a number (fixed); {timed: r} (r (1 + t in the origin state, s)); ok (the chapter's OK "
        "reward); never (the never-expected punishment)"
    )
    note: Text = ""


class MdpSpec(Strict):
    kind: Literal["mdp"]
    name: Name = Field(min_length=1)
    source: Text = ""
    description: Text = ""
    start: Text = Field(default="not_touching", description="the state on power-up; every state must be reachable")
    states: StatesSpec = StatesSpec()
    actions: ActionsSpec = ActionsSpec()
    parameters: ParametersSpec
    ok_reward: OkRewardSpec = OkRewardSpec()
    never_expected_reward: Reward = Field(
        default=-16.0, description="reward of a transition with no arc, and of arcs written 'never' (chapter: -16)"
    )
    arcs: list[Arc] = Field(min_length=1)
    solve: SolveSpec = SolveSpec()

    def probability(self, p: Probability) -> float:
        """An arc's probability as a number (alpha, beta and rest resolved)."""
        if isinstance(p, str):
            a, b = self.parameters.alpha, self.parameters.beta
            return {"alpha": a, "beta": b, "rest": 1.0 - a - b}[p]
        return float(p)


def _finite(x: float) -> bool:
    return math.isfinite(x)


def _check_settings(spec: MdpSpec, errors: list[Problem], warnings: list[Problem]) -> None:
    """The parameters, the start state and the states' thresholds (consistent; their types bound them)."""
    a, b = spec.parameters.alpha, spec.parameters.beta
    if not a + b < 1.0:
        errors.append(
            Problem("parameters", f"alpha + beta = {a + b:g} must be < 1 (so that rest = 1 - alpha - beta > 0)")
        )
    if spec.start not in STATES:
        errors.append(Problem("start", f"unknown state {spec.start!r} (states: {', '.join(STATES)})"))
    cr = spec.states.crushing
    if cr.by == "force" and cr.force_above_mn is None:
        errors.append(Problem("states.crushing.force_above_mn", "by: force needs force_above_mn (mN)"))
    if cr.by == "operator" and cr.force_above_mn is not None:
        warnings.append(Problem("states.crushing.force_above_mn", "ignored: crushing is flagged by the operator"))
    nt = spec.states.not_touching.force_at_most_mn
    if cr.by == "force" and cr.force_above_mn is not None:
        if cr.force_above_mn <= nt:
            errors.append(
                Problem(
                    "states.crushing.force_above_mn",
                    f"{cr.force_above_mn:g} mN must exceed not_touching.force_at_most_mn ({nt:g} mN)",
                )
            )
        if cr.force_above_mn >= spec.ok_reward.f_max_mn:
            warnings.append(
                Problem(
                    "states.crushing.force_above_mn",
                    f"at or above F_max ({spec.ok_reward.f_max_mn:g} mN): a force sensor saturating at F_max never "
                    "reads it",
                )
            )


def _check_arc_fields(loc: str, arc: Arc, errors: list[Problem]) -> bool:
    """One arc's names, probability and reward; False if a name or the probability is wrong."""
    ok = True
    for key, name in (("from", arc.from_), ("to", arc.to)):
        if name not in STATES:
            errors.append(Problem(f"{loc}.{key}", f"unknown state {name!r} (states: {', '.join(STATES)})"))
            ok = False
    if arc.action not in ACTIONS:
        errors.append(Problem(f"{loc}.action", f"unknown action {arc.action!r} (actions: {', '.join(ACTIONS)})"))
        ok = False
    p = arc.probability
    if isinstance(p, float | int) and not (0.0 <= p <= 1.0):
        errors.append(Problem(f"{loc}.probability", f"probability {p} is outside [0, 1]"))
        ok = False
    r = arc.reward
    value = r.timed if isinstance(r, TimedReward) else r
    if isinstance(value, float | int):
        where = f"{loc}.reward.timed" if isinstance(r, TimedReward) else f"{loc}.reward"
        if not _finite(value):
            errors.append(Problem(where, f"reward must be finite (got {value})"))
        elif abs(value) > MAX_REWARD:
            errors.append(Problem(where, f"reward {value:g} is outside [-{MAX_REWARD:g}, {MAX_REWARD:g}]"))
    return ok


@dataclass
class _ArcGraph:
    """The arcs as a graph, from :func:`_check_arcs`."""

    groups: dict[tuple[str, str], list[int]] = field(default_factory=dict)
    """the arcs (indices) of each (origin state, action) node"""
    edges: dict[str, set[str]] = field(default_factory=lambda: {s: set() for s in STATES})
    """the states each state leads to with probability > 0"""
    tainted: set[tuple[str, str]] = field(default_factory=set)
    """nodes with a broken arc: their probability sum would only repeat that problem"""
    names_ok: bool = True
    """every arc names known states and actions (else the graph checks would mislead)"""


def _check_arcs(spec: MdpSpec, errors: list[Problem]) -> _ArcGraph:
    """Every arc's fields and duplicates; the graph of the well-formed ones."""
    graph = _ArcGraph()
    seen: dict[tuple[str, str, str], int] = {}
    for i, arc in enumerate(spec.arcs):
        loc = f"arcs[{i}]"
        if not _check_arc_fields(loc, arc, errors):
            graph.names_ok = graph.names_ok and arc.from_ in STATES and arc.to in STATES and arc.action in ACTIONS
            if arc.from_ in STATES and arc.action in ACTIONS:
                graph.tainted.add((arc.from_, arc.action))  # its sum would only repeat this problem
            continue
        key3 = (arc.from_, arc.action, arc.to)
        if key3 in seen:
            errors.append(
                Problem(loc, f"duplicate arc {arc.from_} --{arc.action}--> {arc.to} (also arcs[{seen[key3]}])")
            )
            continue
        seen[key3] = i
        graph.groups.setdefault((arc.from_, arc.action), []).append(i)
        if spec.probability(arc.probability) > 0:
            graph.edges[arc.from_].add(arc.to)
    return graph


def _check_sums(spec: MdpSpec, graph: _ArcGraph, errors: list[Problem]) -> None:
    """Each (state, action) node's probabilities sum to 1 (skipped when alpha + beta is already wrong)."""
    a, b = spec.parameters.alpha, spec.parameters.beta
    if not a + b < 1.0:
        return
    for (s, act), idx in graph.groups.items():
        if (s, act) in graph.tainted:
            continue
        total = sum(spec.probability(spec.arcs[i].probability) for i in idx)
        if abs(total - 1.0) > SUM_TOLERANCE:
            listed = ", ".join(f"arcs[{i}]" for i in idx)
            errors.append(
                Problem(
                    f"arcs[{idx[0]}].probability",
                    f"probabilities of {s} --{act}--> sum to {total:.6g}, not 1 ({listed}; "
                    f"alpha {a:g}, beta {b:g}, rest {1 - a - b:g})",
                )
            )


def _check_coverage(graph: _ArcGraph, errors: list[Problem], warnings: list[Problem]) -> None:
    """Every state has arcs (an error without any, a warning per action without)."""
    for s in STATES if graph.names_ok else ():
        acts = [act for act in ACTIONS if (s, act) in graph.groups]
        if not acts:
            errors.append(Problem("arcs", f"state {s!r} has no arcs: give it at least one action"))
            continue
        for act in ACTIONS:
            if act not in acts:
                warnings.append(
                    Problem(
                        "arcs",
                        f"state {s!r} has no arcs for {act!r}: every {act} observed there will count as never expected",
                    )
                )


def _check_reachable(spec: MdpSpec, graph: _ArcGraph, errors: list[Problem]) -> None:
    """Every state is reachable from the start state by arcs of probability > 0."""
    if spec.start not in STATES or not graph.names_ok:
        return
    reached = {spec.start}
    frontier = [spec.start]
    while frontier:
        for nxt in graph.edges[frontier.pop()]:
            if nxt not in reached:
                reached.add(nxt)
                frontier.append(nxt)
    missing = [s for s in STATES if s not in reached]
    if missing:
        errors.append(
            Problem(
                "arcs",
                f"state(s) {', '.join(missing)} cannot be reached from the start state {spec.start!r} "
                "(no arc with probability > 0 leads there)",
            )
        )


def check_mdp(spec: MdpSpec, strict: bool = False) -> tuple[list[Problem], list[Problem]]:
    """Cross-field checks; returns (errors, warnings)."""
    errors: list[Problem] = []
    warnings: list[Problem] = []
    _check_settings(spec, errors, warnings)
    graph = _check_arcs(spec, errors)
    _check_sums(spec, graph, errors)
    _check_coverage(graph, errors, warnings)
    _check_reachable(spec, graph, errors)
    return errors, warnings
