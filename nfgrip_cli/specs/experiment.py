"""``kind: experiment`` — one figure or table of the chapter: what to train, where to judge it, which claim.

An experiment names **runs** (each a training: a method, a ``kind: training`` file for the constants, a
start rule base, a scenario and a budget), the **conditions** where every run's final controllers are
judged greedy (a scenario, optionally varied: another mass, acceleration height, fault gain, pushes
moved), the chapter's **claims** it tests (``../shared/DESIGN.md`` §5, "1"–"7"; the rules that decide
them are code, :mod:`nfgrip_cli.repro.claims`) with the chapter's words quoted, and the **tables** it
compares cell by cell with the printed ones. ``nfgrip reproduce`` runs it.

Names in the file (training files, rule bases, scenarios) are paths relative to the file, or shipped
names. What the claim rules need is checked here: claim "4" needs the runs ``no-feedback`` and
``feedback``, claim "6" a ``limiter`` run that has a limiter, and so on
(:data:`nfgrip_cli.repro.claims.CLAIM_NEEDS`, next to the rules). What needs the files the experiment
names (a table's printed rule base, the interactions a claim or figure reads, a condition's varied
scenario) is checked when its jobs are planned (:mod:`nfgrip_cli.repro.checks`), by ``validate`` too.
"""

from __future__ import annotations

from typing import Annotated, Literal

from pydantic import Field

from ..errors import Problem
from .common import Bool, Int, Name, Real, Strict, Text
from .training import MAX_INTERACTIONS

ClaimId = Literal["1", "2", "3", "4", "5", "6", "7"]
MAX_SEEDS = 1000
MAX_MINUTES = 600.0
MAX_HEALTHY_PHASES = 10
"""healthy phases (values of ``healthy_interactions``) of one run"""


class ConditionSpec(Strict):
    """A scenario, optionally varied, where the final controllers are judged (greedy, no learning)."""

    name: Name = Field(min_length=1, description="label in the report")
    scenario: Text = Field(description="scenario file (relative to this file) or shipped name")
    mass_kg: Real | None = Field(default=None, gt=0, le=10, description="another object mass, kg")
    accel_m_s2: Real | None = Field(
        default=None, ge=0, le=1000, description="every acceleration block set to +-this height, m/s^2"
    )
    fault_gain: Real | None = Field(default=None, ge=0, le=1000, description="every gain fault set to this gain")
    mu_static: Real | None = Field(
        default=None, gt=0, le=5, description="another static friction coefficient (mu_k / mu_s kept as it is)"
    )
    pulses_shift_s: Real = Field(default=0.0, ge=-60, le=60, description="every pulse moved by this, s")
    fault_from_start: Bool = Field(default=False, description="the faults act from t = 0 (the sensor already failed)")
    duration_s: Real | None = Field(default=None, gt=0, le=600, description="another trial length, s")


class RunSpec(Strict):
    """One training, or none: the controller as it starts."""

    id: Text = Field(pattern=r"^[a-z][a-z0-9-]*$", description="name the claims and tables refer to")
    label: Name = Field(min_length=1, description="how the report names it")
    method: Literal["frozen", "supervised", "reinforcement", "hybrid", "limiter"] = Field(
        description="frozen: the start runs through the interactions without learning; supervised: from the "
        "simulated operator's demonstrations, from scratch; reinforcement: GARIC on-line; hybrid: GARIC with "
        "the background supervised network; limiter: controller (2) of Figure 5.21 on-line (init: a kind: "
        "limiter file), controller (1) frozen"
    )
    training: Text | None = Field(
        default=None, description="kind: training file for the constants (relative to this file); none: defaults"
    )
    init: Text | None = Field(default=None, description="start rule base or hierarchy (overrides the file's)")
    scenario: Text | None = Field(default=None, description="scenario of the interactions (overrides the file's)")
    interactions: Int | None = Field(
        default=None,
        ge=1,
        le=MAX_INTERACTIONS,
        description="interactions to run (with healthy_interactions: counted from the one with the fault)",
    )
    healthy_interactions: list[Annotated[Int, Field(ge=0, le=MAX_INTERACTIONS)]] | None = Field(
        default=None,
        min_length=1,
        max_length=MAX_HEALTHY_PHASES,
        description="one training per value N: N interactions without the scenario's faults (healthy "
        "operation), then the protocol from the interaction with the fault, N + interactions in all; every N "
        "is reported and read by the claims (counted from the fault's interaction), the first is the run's "
        "(judged, drawn, its tables); none: the training file's",
    )
    minutes: Real | None = Field(
        default=None, gt=0, le=MAX_MINUTES, description="simulated minutes instead (interactions of the file's length)"
    )
    limiter: Text | None = Field(
        default=None, description="judged with this rule base (force x voltage -> |a_max|) limiting the arm"
    )
    same_as: Text | None = Field(
        default=None, description="no training of its own: the controllers of this run id (with limiter: on top)"
    )
    controller_from: Text | None = Field(
        default=None,
        description="method limiter: controller (1) of learner k is the learned controller of this run id's "
        "learner k (default: the init file's controller, as printed); method frozen: learner k runs the "
        "learned controller of this run id's learner k through the interactions (e.g. the table supervised "
        "learning learned from the operator's demonstrations)",
    )
    start: Literal["file", "uniform"] | None = Field(
        default=None,
        description="where learning starts (overrides the training file's): file, the init file's confidences; "
        "uniform, every output set allowed in every antecedent cell, confidences uniform (a start that knows "
        "nothing of the printed table: claim 7's control). Methods reinforcement, hybrid (the file's start) "
        "and limiter (its limiter.start); supervised runs always start uniform",
    )


class TableSpec(Strict):
    """A printed table of the chapter against what a run learned, cell by cell."""

    title: Name = Field(min_length=1)
    printed: Text = Field(description="the chapter's table as a rule base (relative to this file or shipped)")
    run: Text | None = Field(default=None, description="the run whose learned rule base is compared; none: not learned")
    part: Literal["a", "b"] | None = Field(default=None, description="a hierarchy's subnetwork A or B")
    uniform_run: Text | None = Field(
        default=None,
        description="the run that learns this table from uniform confidences (start: uniform): claim 7's "
        "control, whose rank agreement decides the claim (none: the run's own, if it did not start from the "
        "printed table)",
    )
    named_cells: list[dict[Name, Name]] = Field(
        default_factory=list,
        description="cells the chapter's text singles out: {input: set, ..., then: set}; the learned "
        "confidence of that consequent is reported and must be the cell's largest",
    )


class ThresholdsSpec(Strict):
    """Claims 4-6 where they can be decided: every run's final controllers judged greedy on ``scenario``
    with every acceleration block at each height of the grid and each mass, for its slip threshold a* (the
    smallest height whose acceleration phase slips >= ``slip_mm``) and its slip-vs-acceleration curves
    (medians with percentile-bootstrap 95 % intervals over the seeds)."""

    scenario: Text = Field(default="standard", description="scenario with acceleration blocks (relative or shipped)")
    from_m_s2: Real = Field(default=14.0, ge=0, le=1000, description="lowest block height of the grid, m/s^2")
    to_m_s2: Real = Field(default=30.0, ge=0, le=1000, description="highest block height of the grid, m/s^2")
    step_m_s2: Real = Field(default=2.0, gt=0, le=1000, description="grid step, m/s^2")
    masses_kg: list[Real] = Field(
        default_factory=lambda: [0.08, 0.09, 0.1, 0.11, 0.12],
        min_length=1,
        max_length=20,
        description="object masses, kg (the first at the scenario's own mass is the core one: 0.1 kg)",
    )
    core_mass_kg: Real = Field(default=0.1, gt=0, le=10, description="the mass of the core condition, kg")
    slip_mm: Real = Field(default=1.0, gt=0, le=1000, description="a* is the smallest height slipping this much, mm")
    bootstrap: Int = Field(default=2000, ge=100, le=100_000, description="bootstrap resamples per interval")

    def heights(self) -> list[float]:
        """The grid's block heights, m/s^2 (``from`` to ``to`` in ``step``, both ends included)."""
        n = int(round((self.to_m_s2 - self.from_m_s2) / self.step_m_s2))
        return [round(self.from_m_s2 + k * self.step_m_s2, 9) for k in range(n + 1)]


class QuickSpec(Strict):
    seeds: Int = Field(default=4, ge=1, le=MAX_SEEDS, description="seeds with --quick")
    minutes_scale: Real = Field(default=0.1, gt=0, le=1, description="budgets in minutes scaled by this with --quick")


class ExperimentSpec(Strict):
    kind: Literal["experiment"]
    name: Name = Field(min_length=1)
    title: Name = Field(min_length=1)
    reproduces: Name = Field(min_length=1, description="the chapter's figure or table, e.g. 'Figure 5.11'")
    claims: list[ClaimId] = Field(
        default_factory=list, description='the chapter\'s claims ("1"-"7") this experiment tests'
    )
    quote: Text = Field(min_length=1, description="the chapter's words")
    figure: Literal["5.10", "5.11", "5.12", "5.16", "5.20", "5.23"] | None = Field(
        default=None, description="draw this figure's panels in the report"
    )
    seed: Int = Field(default=0, ge=0, lt=2**32, description="first seed")
    seeds: Int = Field(default=20, ge=1, le=MAX_SEEDS, description="learners: seeds seed, seed+1, ...")
    quick: QuickSpec = QuickSpec()
    runs: list[RunSpec] = Field(default_factory=list)
    conditions: list[ConditionSpec] = Field(default_factory=list, description="where every run is judged, greedy")
    tables: list[TableSpec] = Field(default_factory=list)
    thresholds: ThresholdsSpec | None = Field(
        default=None, description="judge every run over an acceleration x mass grid (claims 4-6: a* and curves)"
    )


def _limited(r: RunSpec) -> bool:
    """The run is judged with an acceleration limiter: the one it learns, or the rule base it names."""
    return r.method == "limiter" or r.limiter is not None


def _check_runs(spec: ExperimentSpec, errors: list[Problem]) -> None:
    ids = [r.id for r in spec.runs]
    for i, r in enumerate(spec.runs):
        if ids.index(r.id) != i:
            errors.append(Problem(f"runs[{i}].id", f"run id {r.id!r} is used twice"))
        if r.same_as is not None:
            if r.same_as not in ids[:i]:
                errors.append(Problem(f"runs[{i}].same_as", f"{r.same_as!r} is not the id of an earlier run"))
            elif (src := spec.runs[ids.index(r.same_as)]).method != r.method:
                errors.append(
                    Problem(
                        f"runs[{i}].method",
                        f"method {r.method}, but run {r.same_as!r}, whose controllers it judges, "
                        f"is method {src.method}",
                    )
                )
            given = [
                k
                for k in ("training", "init", "scenario", "interactions", "minutes", "healthy_interactions")
                if getattr(r, k) is not None
            ]
            if given:
                errors.append(Problem(f"runs[{i}].{given[0]}", f"a same_as run does not train: no {', '.join(given)}"))
        elif r.interactions is not None and r.minutes is not None:
            errors.append(Problem(f"runs[{i}]", "give interactions or minutes, not both"))
        if r.healthy_interactions is not None:
            hs = r.healthy_interactions
            for j, n in enumerate(hs):
                if hs.index(n) != j:
                    errors.append(Problem(f"runs[{i}].healthy_interactions[{j}]", f"{n} is listed twice"))
            if r.minutes is not None:
                errors.append(
                    Problem(
                        f"runs[{i}].minutes",
                        "with healthy_interactions give the interactions after the healthy phase, not minutes",
                    )
                )
        if r.method == "supervised":
            given = [
                k for k in ("scenario", "interactions", "minutes", "healthy_interactions") if getattr(r, k) is not None
            ]
            if given:
                errors.append(
                    Problem(
                        f"runs[{i}].{given[0]}",
                        f"a supervised run learns from the operator's demonstrations: no {', '.join(given)}",
                    )
                )
        if r.controller_from is not None:
            if r.method not in ("limiter", "frozen"):
                errors.append(
                    Problem(
                        f"runs[{i}].controller_from",
                        "only a limiter run (controller (1)) or a frozen run (its controller) takes a controller "
                        "from a run",
                    )
                )
            elif r.controller_from not in ids[:i]:
                errors.append(
                    Problem(f"runs[{i}].controller_from", f"{r.controller_from!r} is not an earlier run's id")
                )
            elif spec.runs[ids.index(r.controller_from)].method == "limiter":
                errors.append(
                    Problem(
                        f"runs[{i}].controller_from",
                        f"{r.controller_from!r} is a limiter run: controller (1) is a voltage controller "
                        "(the run of a rule base or a hierarchy)",
                    )
                )
        if r.method == "limiter" and r.same_as is not None:
            errors.append(Problem(f"runs[{i}]", "a limiter run trains: use controller_from, not same_as"))
        if r.start is not None and (r.method not in ("reinforcement", "hybrid", "limiter") or r.same_as is not None):
            why = "it does not train" if r.same_as is not None or r.method == "frozen" else "it starts uniform"
            errors.append(Problem(f"runs[{i}].start", f"a {r.method} run takes no start: {why}"))
        if r.limiter is not None and r.method == "limiter":
            errors.append(Problem(f"runs[{i}].limiter", "a limiter run is judged with the limiter it learns"))
        elif r.limiter is not None and not spec.conditions:
            errors.append(Problem(f"runs[{i}].limiter", "the limiter acts where the run is judged: declare conditions"))


def _check_claims(spec: ExperimentSpec, errors: list[Problem]) -> None:
    from ..repro.claims import CLAIM_NEEDS, CLAIM_OPTIONAL  # the rules own what they read (numpy: imported here)

    ids = [r.id for r in spec.runs]
    for k, claim in enumerate(spec.claims):
        needs = CLAIM_NEEDS[claim]
        missing = [r for r in needs if r not in ids]
        if missing:
            errors.append(
                Problem(f"claims[{k}]", f"claim {claim} is judged from runs {', '.join(missing)}: not declared")
            )
        optional = {rid: need for rid, (_, need) in CLAIM_OPTIONAL.get(claim, {}).items()}
        for rid, need in (needs | optional).items():
            if rid not in ids:
                continue
            i = ids.index(rid)
            r = spec.runs[i]
            if need.methods is not None and r.method not in need.methods:
                errors.append(
                    Problem(
                        f"runs[{i}].method",
                        f"claim {claim} reads run {rid!r} as method {' or '.join(need.methods)}, not {r.method}",
                    )
                )
            elif need.limited is True and not _limited(r):
                errors.append(
                    Problem(
                        f"runs[{i}]",
                        f"claim {claim} reads run {rid!r} judged with an acceleration limiter (method limiter, or "
                        "limiter:): it has none",
                    )
                )
            elif need.limited is False and _limited(r):
                has = "method limiter" if r.method == "limiter" else f"limiter: {r.limiter}"
                errors.append(
                    Problem(
                        f"runs[{i}]",
                        f"claim {claim} reads run {rid!r} judged without an acceleration limiter: it has one ({has})",
                    )
                )
        if claim == "3" and "supervised-learned" in ids:  # the table supervised learning learned, run frozen
            i = ids.index("supervised-learned")
            src = spec.runs[ids.index(r.controller_from)] if (r := spec.runs[i]).controller_from in ids else None
            if src is None or src.method != "supervised":
                errors.append(
                    Problem(
                        f"runs[{i}].controller_from",
                        "claim 3 reads run 'supervised-learned' as the table supervised learning learned: name a "
                        "method supervised run",
                    )
                )
        if claim == "7" and not spec.tables:
            errors.append(Problem(f"claims[{k}]", "claim 7 is judged from tables: declare at least one"))
        if claim in ("4", "5", "6") and not spec.conditions:
            errors.append(Problem(f"claims[{k}]", f"claim {claim} is judged on conditions: declare at least one"))


MAX_THRESHOLD_POINTS = 400
"""most (height, mass) points of a ``thresholds:`` grid"""


def _check_thresholds(spec: ExperimentSpec, errors: list[Problem]) -> None:
    t = spec.thresholds
    if t is None:
        return
    if t.to_m_s2 < t.from_m_s2:
        errors.append(Problem("thresholds.to_m_s2", f"{t.to_m_s2:g} is below from_m_s2 ({t.from_m_s2:g})"))
        return
    n = len(t.heights()) * len(t.masses_kg)
    if n > MAX_THRESHOLD_POINTS:
        errors.append(Problem("thresholds", f"{n} (height, mass) points, above the limit of {MAX_THRESHOLD_POINTS}"))
    if t.core_mass_kg not in t.masses_kg:
        errors.append(Problem("thresholds.core_mass_kg", f"{t.core_mass_kg:g} kg is not one of masses_kg"))
    if len(set(t.masses_kg)) != len(t.masses_kg):
        errors.append(Problem("thresholds.masses_kg", "a mass is given twice"))


def check_experiment(spec: ExperimentSpec, strict: bool = False) -> tuple[list[Problem], list[Problem]]:
    errors: list[Problem] = []
    _check_runs(spec, errors)
    _check_thresholds(spec, errors)
    names = [c.name for c in spec.conditions]
    for i, c in enumerate(spec.conditions):
        if names.index(c.name) != i:
            errors.append(Problem(f"conditions[{i}].name", f"condition name {c.name!r} is used twice"))
    _check_claims(spec, errors)
    ids = [r.id for r in spec.runs]
    for i, t in enumerate(spec.tables):
        if t.run is not None and t.run not in ids:
            errors.append(Problem(f"tables[{i}].run", f"{t.run!r} is not a run id of this file"))
        if t.uniform_run is not None:
            if t.uniform_run not in ids:
                errors.append(Problem(f"tables[{i}].uniform_run", f"{t.uniform_run!r} is not a run id of this file"))
            elif t.run is None:
                errors.append(Problem(f"tables[{i}].uniform_run", "a control of a learned table: name the run (run:)"))
            else:
                u = spec.runs[ids.index(t.uniform_run)]
                if u.method != "supervised" and (u.start != "uniform" or u.same_as is not None):
                    errors.append(
                        Problem(
                            f"tables[{i}].uniform_run",
                            f"run {t.uniform_run!r} does not learn from uniform confidences (give it start: uniform)",
                        )
                    )
        if t.part is not None and t.run is None:
            errors.append(Problem(f"tables[{i}].part", "a subnetwork of the learned hierarchy: name the run (run:)"))
        for j, cell in enumerate(t.named_cells):
            if "then" not in cell or len(cell) < 2:
                errors.append(Problem(f"tables[{i}].named_cells[{j}]", "needs inputs and 'then'"))
    return errors, []
