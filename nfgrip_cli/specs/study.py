"""``kind: study`` — a training (or an experiment's run) over a grid of its parameters and of the protocol.

A study names a **base** (a ``kind: training`` file, or one run of a ``kind: experiment`` file with that
run's method, start, scenario and budget and the experiment's judging conditions), a **grid** (fields of
the training file, dotted: ``reinforcement.eta``, ``hybrid.transfer``; and the protocol's scenario
variations ``scenario.mass_kg``, ``scenario.accel_m_s2``, ``scenario.fault_gain``,
``scenario.fault_onset_s``, ``scenario.mu_static``, ``scenario.pulses_shift_s``, applied to the
interactions' scenario and to every judging condition), **seeds**, the **conditions** where each cell's
final controllers are judged greedy, and optionally a **selection rule**, written before the study runs:
the cell it picks on the grid's seeds is run again on fresh seeds and reported apart.

Every combination of the grid's values is one cell. What can be checked from this file and the files it
names is checked at load: the fields exist in the base, every cell is a valid training file, the number
of cells and of runs is bounded (:data:`MAX_CELLS`, :data:`MAX_RUNS`, :data:`MAX_LEARNER_INTERACTIONS`), and
so is the bootstrap's work (:data:`MAX_BOOTSTRAP_DRAWS`).
"""

from __future__ import annotations

import math
from typing import Annotated, Any, Literal

from pydantic import Discriminator, Field, PlainValidator, Tag
from pydantic_core import PydanticCustomError

from ..errors import Problem
from .common import EvenRange, Int, Strict, Text, check_name
from .experiment import MAX_SEEDS, ConditionSpec

MAX_CELLS = 1000
"""grid cells of one study"""
MAX_VALUES = 100
"""values of one grid field"""
MAX_RUNS = 40_000
"""learners in all: cells x seeds (plus the fresh seeds)"""
MAX_LEARNER_INTERACTIONS = 2_000_000
"""learner-interactions in all: cells x seeds x interactions (about 100 CPU-hours at the chapter's 6 s)"""
MAX_BLOCK = 100
"""seeds trained together in one job (one batch)"""
MAX_BOOTSTRAP_DRAWS = 1_000_000_000
"""summary.csv's bootstrap: resamples x learners (cells x seeds, and the fresh seeds) x columns (about a
minute)"""

SCENARIO_FIELDS = {
    "mass_kg": (0.0, 10.0, "the object's mass, kg"),
    "accel_m_s2": (0.0, 1000.0, "every acceleration block set to +-this height, m/s^2"),
    "fault_gain": (0.0, 1000.0, "every gain fault set to this gain"),
    "fault_onset_s": (
        0.0,
        600.0,
        "every fault starts at this time, s (in the first interaction after the healthy ones)",
    ),
    "mu_static": (0.0, 5.0, "the static friction coefficient (mu_k / mu_s kept)"),
    "pulses_shift_s": (-60.0, 60.0, "every pulse moved by this, s"),
}
"""the protocol's scenario variations: name -> (lowest, highest, meaning)"""


class StudyRange(EvenRange):
    """``steps`` evenly spaced values from ``from`` to ``to``, both included (integers over a field of
    integers, when every value is one)."""

    steps: Int = Field(ge=2, le=MAX_VALUES, description="number of values, both ends included")


def _grid_value(v: Any) -> Any:
    """A grid (or ``set``) value: a finite number, a one-line name, true, false or null."""
    if v is None or isinstance(v, bool | int):
        return v
    if isinstance(v, float):
        if not math.isfinite(v):
            raise PydanticCustomError("finite_number", "Input should be a finite number")
        return v
    if isinstance(v, str):
        return check_name(v)
    raise PydanticCustomError(
        "grid_value", "a value is a number, a name, true, false or null, not a {what}", {"what": type(v).__name__}
    )


GridValue = Annotated[Any, PlainValidator(_grid_value)]
"""one value of a grid field or of ``set``: a number, a name (a field of choices, a file), true, false or null"""


class GridAxis(Strict):
    field: Text = Field(
        description="a training file's field, dotted (reinforcement.eta, hybrid.transfer), or a scenario "
        f"variation ({', '.join('scenario.' + k for k in SCENARIO_FIELDS)})"
    )
    values: Annotated[
        Annotated[list[GridValue], Tag("list")] | Annotated[StudyRange, Tag("range")],
        Discriminator(lambda v: "range" if isinstance(v, dict | StudyRange) else "list"),
    ] = Field(
        description="a list of values (numbers, names for a field of choices or a file, true/false, null), "
        "or {from, to, steps}",
    )

    def value_list(self) -> list[float | str]:
        return list(self.values.values()) if isinstance(self.values, StudyRange) else list(self.values)


class BaseSpec(Strict):
    training: Text | None = Field(default=None, description="kind: training file (relative to this file or shipped)")
    experiment: Text | None = Field(default=None, description="kind: experiment file (relative or shipped name)")
    run: Text | None = Field(default=None, description="with experiment: the id of the run to study")


class FreshSpec(Strict):
    seed: Int = Field(ge=0, lt=2**32, description="first fresh seed")
    seeds: Int = Field(ge=1, le=MAX_SEEDS, description="fresh seeds: seed, seed+1, ...")


class SelectSpec(Strict):
    """The pre-registered choice: the cell whose ``statistic`` of ``metric`` over the first ``seeds`` of the
    grid's seeds is best (ties: the first cell in grid order), re-run on the ``fresh`` seeds."""

    metric: Text = Field(description="a column of study.csv: held_6, held_fraction, '<condition>: held', ...")
    statistic: Literal["mean", "median"] = "mean"
    goal: Literal["max", "min"] = "max"
    seeds: Int | None = Field(default=None, ge=1, le=MAX_SEEDS, description="the first this many seeds; none: all")
    fresh: FreshSpec


class StudySpec(Strict):
    kind: Literal["study"]
    name: Text = Field(min_length=1, pattern=r"^[A-Za-z0-9][A-Za-z0-9._-]*$")
    description: Text = ""
    base: BaseSpec
    set: dict[Text, GridValue] = Field(
        default_factory=dict,
        description="fields set in every cell (as the grid's: training fields, method, scenario variations)",
    )
    grid: list[GridAxis] = Field(min_length=1, description="the fields to vary; every combination is one cell")
    seed: Int = Field(default=0, ge=0, lt=2**32, description="first seed")
    seeds: Int = Field(default=20, ge=1, le=MAX_SEEDS, description="learners per cell: seeds seed, seed+1, ...")
    seed_block: Int = Field(default=10, ge=1, le=MAX_BLOCK, description="seeds trained together in one job")
    conditions: list[ConditionSpec] | None = Field(
        default=None,
        description="where each cell's final controllers are judged greedy; none: the base experiment's (a "
        "training base: none)",
    )
    select: SelectSpec | None = None
    metric: Text | None = Field(
        default=None,
        description="the column the README's figure and table show; none: the selection's metric, else "
        "held_fraction (on-line), else the first condition's held",
    )
    bootstrap: Int = Field(default=2000, ge=100, le=100_000, description="bootstrap resamples of the intervals")


def scenario_field(field: str) -> str | None:
    """``scenario.mass_kg`` -> ``mass_kg``; None for a training field."""
    head, _, rest = field.partition(".")
    return rest if head == "scenario" else None


def check_study(spec: StudySpec, strict: bool = False) -> tuple[list[Problem], list[Problem]]:
    """What the file alone decides; the base's fields and every cell are checked by the study's plan."""
    errors: list[Problem] = []
    b = spec.base
    if (b.training is None) == (b.experiment is None):
        errors.append(Problem("base", "give training (a kind: training file) or experiment and run, not both"))
    elif b.experiment is not None and b.run is None:
        errors.append(Problem("base.run", "an experiment base needs the id of the run to study"))
    elif b.training is not None and b.run is not None:
        errors.append(Problem("base.run", "run goes with experiment, not with training"))
    seen: dict[str, int] = {}
    for f, v in spec.set.items():
        why = _scenario_problem(f, v)
        if why is not None:
            errors.append(Problem(f"set.{f}", why))
    for i, ax in enumerate(spec.grid):
        if ax.field in spec.set:
            errors.append(Problem(f"grid[{i}].field", f"{ax.field!r} is also in set: vary it or set it, not both"))
    cells = 1
    for i, ax in enumerate(spec.grid):
        if ax.field in seen:
            errors.append(Problem(f"grid[{i}].field", f"{ax.field!r} is already varied by grid[{seen[ax.field]}]"))
        seen.setdefault(ax.field, i)
        sf = scenario_field(ax.field)
        if sf is not None and sf not in SCENARIO_FIELDS:
            errors.append(Problem(f"grid[{i}].field", _scenario_problem(ax.field, 0.0) or ""))
        vals = ax.value_list()
        cells *= max(1, len(vals))
        if isinstance(ax.values, StudyRange) and ax.values.start == ax.values.to:
            errors.append(Problem(f"grid[{i}].values", "from and to are equal: give a list of one value"))
            continue
        if not vals:
            errors.append(Problem(f"grid[{i}].values", "no values: give at least one, or {from, to, steps}"))
        if len(vals) > MAX_VALUES:
            errors.append(Problem(f"grid[{i}].values", f"{len(vals)} values; at most {MAX_VALUES}"))
        same = [(isinstance(v, bool), v) for v in vals]  # true is not 1
        for j, v in enumerate(vals):
            if same.index(same[j]) != j:
                errors.append(Problem(f"grid[{i}].values[{j}]", f"{v!r} is listed twice"))
            elif (why := _scenario_problem(ax.field, v)) is not None and sf in SCENARIO_FIELDS:
                errors.append(Problem(f"grid[{i}].values[{j}]", why))
    if cells > MAX_CELLS:
        errors.append(Problem("grid", f"{cells} cells; at most {MAX_CELLS}"))
    fresh = 0 if spec.select is None else spec.select.fresh.seeds
    if cells * spec.seeds + fresh > MAX_RUNS:
        errors.append(
            Problem("seeds", f"{cells} cells x {spec.seeds} seeds (+{fresh} fresh) learners; at most {MAX_RUNS}")
        )
    if spec.select is not None:
        s = spec.select
        if s.seeds is not None and s.seeds > spec.seeds:
            errors.append(Problem("select.seeds", f"{s.seeds} seeds, but the study runs {spec.seeds}"))
        lo, hi = s.fresh.seed, s.fresh.seed + s.fresh.seeds
        if lo < spec.seed + spec.seeds and spec.seed < hi:
            errors.append(
                Problem(
                    "select.fresh",
                    f"fresh seeds {lo}-{hi - 1} overlap the study's seeds {spec.seed}-{spec.seed + spec.seeds - 1}",
                )
            )
    if spec.conditions is not None:
        names = [c.name for c in spec.conditions]
        for i, c in enumerate(spec.conditions):
            if names.index(c.name) != i:
                errors.append(Problem(f"conditions[{i}].name", f"condition name {c.name!r} is used twice"))
    return errors, []


def _scenario_problem(field: str, v: Any) -> str | None:
    """Why ``v`` cannot be the value of ``field`` if it is a scenario variation (None: it can, or it is a
    training field)."""
    sf = scenario_field(field)
    if sf is None:
        return None
    if sf not in SCENARIO_FIELDS:
        return f"unknown scenario variation {sf!r} (one of: {', '.join(SCENARIO_FIELDS)})"
    lo, hi, _ = SCENARIO_FIELDS[sf]
    positive = sf in ("mass_kg", "mu_static")
    number = isinstance(v, int | float) and not isinstance(v, bool)
    if not number or not (lo <= v <= hi) or (positive and v <= 0):
        return f"{v!r}: {sf} must be a number in {'(' if positive else '['}{lo:g}, {hi:g}]"
    return None
