"""A study (``kind: study``) -> cells -> the training and judging jobs of ``reproduce`` (same keys, same
cache); then one row per cell and seed, a summary per cell with bootstrap intervals, and the selection.

A cell is one combination of the grid's values: the base training spec with the cell's training fields,
and the cell's scenario variations applied to the interactions' scenario and to every judging condition.
Its seeds are trained in blocks of ``seed_block`` (one job each). Each learner draws from its own seed's
streams, and every block of a study shares the study's first seed for what a training draws once (the
hybrid's recorded demonstrations), so a learner's numbers do not depend on the block it ran in.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, cast

import numpy as np

from ..errors import NfgripError, Problem
from ..specs import Loaded, load_spec
from ..specs.loader import locate
from .jobs import JudgeJob, Payload, TrainJob
from .plan import (
    FieldError,
    Plan,
    code_digest,
    condition_setup,
    file_digest,
    judge_job,
    relative_name,
    run_training_spec,
    train_job,
)

PATH_FIELDS = {
    ("init",),
    ("data",),
    ("reinforcement", "scenario"),
    ("reinforcement", "reward"),
    ("hybrid", "prelabelled"),
}
"""training fields that name a file: a grid value there is relative to the study file"""
NOT_GRID = {("kind",), ("name",), ("description",), ("seed",)}
METHODS = ("frozen", "supervised", "reinforcement", "hybrid", "limiter")
"""a cell's ``method`` (``frozen``: the start runs through the interactions without learning)"""
_ONLINE = ("frozen", "reinforcement", "hybrid", "limiter")
_PROTOCOL = ("scenario", "protocol", "interactions", "healthy_interactions", "interaction_s")


def readers(field: str) -> tuple[str, ...] | None:
    """The methods whose training reads the training field ``field`` (None: every method): a grid over a
    field no cell's method reads would give equal cells. ``reinforcement``'s protocol fields are read
    by every on-line method, its rewards by the learners, its other constants by GARIC (reinforcement,
    hybrid); a limiter has its own block; the hybrid's background network reads ``supervised`` and
    ``record``."""
    path = field.split(".")
    if path[0] == "reinforcement" and len(path) > 1:
        if path[1] in _PROTOCOL:
            return _ONLINE
        if path[1] in ("reward", "failure_reward"):
            return ("reinforcement", "hybrid", "limiter")
        return ("reinforcement", "hybrid")
    return {
        "hybrid": ("hybrid",),
        "limiter": ("limiter",),
        "supervised": ("supervised", "hybrid"),
        "record": ("supervised", "hybrid"),
        "data": ("supervised",),
        "from_scratch": ("supervised",),
    }.get(path[0])


@dataclass(frozen=True)
class Cell:
    index: int
    values: tuple[Any, ...]
    """one per grid axis, in the file's order"""
    method: str
    """the job's method (frozen: the start runs through the interactions without learning)"""
    interactions: int
    healthy: int
    limited: bool = False
    """judged with an acceleration limiter (the one it learns, or the base run's)"""

    @property
    def after(self) -> int:
        """interactions after the healthy phase (0: not learned on-line)"""
        return self.interactions - self.healthy


@dataclass(frozen=True)
class Block:
    cell: int
    seeds: tuple[int, ...]
    train_key: str
    judge_key: str | None
    fresh: bool = False


@dataclass
class StudyPlan:
    loaded: Loaded
    fields: list[str]
    cells: list[Cell]
    seeds: tuple[int, ...]
    conditions: list[str]
    values: list[list[Any]] = field(default_factory=list)
    """each grid field's values, in the file's order (a range over a field of integers: integers)"""
    blocks: list[Block] = field(default_factory=list)
    train: dict[str, TrainJob] = field(default_factory=dict)
    judge: dict[str, JudgeJob] = field(default_factory=dict)
    base_name: str = ""
    _make: Any = None
    """cell, seeds, fresh -> Block (adds the jobs); the plan keeps it for the selection's fresh seeds"""

    @property
    def spec(self) -> Any:
        return self.loaded.spec

    @property
    def limiter(self) -> bool:
        """some cell is judged with an acceleration limiter (study.csv has its path error)"""
        return any(c.limited for c in self.cells)

    def jobs(self, blocks: Sequence[Block] | None = None) -> Plan:
        """The jobs of ``blocks`` (default: all) as a :class:`~nfgrip_cli.repro.plan.Plan` to execute."""
        bs = self.blocks if blocks is None else blocks
        train = {b.train_key: self.train[b.train_key] for b in bs}
        judge = {b.judge_key: self.judge[b.judge_key] for b in bs if b.judge_key is not None}
        return Plan([], train, judge, False, None)

    def add_fresh(self, cell: Cell) -> list[Block]:
        """The selected cell on the selection's fresh seeds: its blocks (added to the plan)."""
        fr = self.spec.select.fresh
        seeds = tuple(range(fr.seed, fr.seed + fr.seeds))
        new = [self._make(cell, blk, True) for blk in _split(seeds, self.spec.seed_block)]
        self.blocks += new
        return new

    @property
    def max_after(self) -> int:
        """the longest protocol after the healthy phase, in interactions (0: not learned on-line)"""
        return max((c.after for c in self.cells), default=0)

    def columns(self) -> list[str]:
        """The measured columns of study.csv (after the grid's fields and the seed): every cell's
        :meth:`cell_columns`, in this order."""
        cols: list[str] = []
        if self.max_after:
            if any(c.healthy for c in self.cells):
                cols.append("healthy_held")
            cols += [f"held_{k}" for k in range(1, self.max_after + 1)]
            cols += ["held_fraction", "first_held", "diverged"]
        for name in self.conditions:
            cols += [f"{name}: held", f"{name}: slip_mm", f"{name}: accel_slip_mm"]
            if self.limiter:
                cols.append(f"{name}: path_error_m_s")
        return cols

    def cell_columns(self, cell: Cell) -> list[str]:
        """The columns ``cell`` measures (the others are empty in its rows)."""
        cols: list[str] = []
        if cell.after:
            cols += ["healthy_held"] if cell.healthy else []
            cols += [f"held_{k}" for k in range(1, cell.after + 1)] + ["held_fraction", "first_held", "diverged"]
        for name in self.conditions:
            cols += [f"{name}: held", f"{name}: slip_mm", f"{name}: accel_slip_mm"]
            cols += [f"{name}: path_error_m_s"] if cell.limited else []
        return cols


def show(v: Any) -> str:
    """A grid value as the study file spells it (null, true, false, 0.1, a name)."""
    if v is None:
        return "null"
    if isinstance(v, bool):
        return "true" if v else "false"
    return str(v)


def _split(seeds: tuple[int, ...], block: int) -> list[tuple[int, ...]]:
    return [seeds[i : i + block] for i in range(0, len(seeds), block)]


def _training_field(path: tuple[str, ...]) -> tuple[str | None, Any]:
    """Why ``path`` is not a field of a training file that a grid can vary (None when it is), and its type."""
    from pydantic import BaseModel

    from ..specs.training import TrainingSpec

    if path in NOT_GRID:
        return f"{'.'.join(path)!r} is not a parameter of the training", None
    model: Any = TrainingSpec
    for i, tok in enumerate(path):
        fields = model.model_fields if isinstance(model, type) and issubclass(model, BaseModel) else None
        if fields is None:
            return f"{'.'.join(path[:i])} is a single value, not a group of fields", None
        if tok not in fields:
            where = ".".join(path[:i]) or "a training file"
            known = ", ".join(f for f in fields if (*path[:i], f) not in NOT_GRID)
            return f"{'.'.join(path)!r}: {where} has no field {tok!r} (fields: {known})", None
        model = fields[tok].annotation
    if isinstance(model, type) and issubclass(model, BaseModel):
        return f"{'.'.join(path)!r} is a group of fields, not one parameter", None
    return None, model


def _axis_values(ax: Any, annotation: Any) -> list[Any]:
    """A grid field's values; a range over a field of integers gives integers (2.0 -> 2)."""
    from ..specs.common import strip_optional
    from ..specs.study import StudyRange

    vals = ax.value_list()
    if isinstance(ax.values, StudyRange) and strip_optional(annotation) is int:
        return [int(v) if float(v).is_integer() else v for v in vals]
    return vals


def _message(e: NfgripError) -> str:
    """An error met planning a cell, on one line (a field error says its field; the training's message
    names the flag its field stands for: --init X is the field init)."""
    if isinstance(e, FieldError):
        return f"{e.problem.loc}: {e.problem.message}"
    text = " ".join(str(e).split())
    return "init " + text.removeprefix("--init ") if text.startswith("--init ") else text


def _set(d: dict[str, Any], path: tuple[str, ...], value: Any) -> None:
    for tok in path[:-1]:
        d = d[tok]
    d[path[-1]] = value


class _CellProblem(NfgripError):
    def __init__(self, problem: Problem):
        super().__init__(problem.message)
        self.problem = problem


@dataclass(frozen=True)
class _Base:
    tspec: Any
    method: str
    run: Any
    """the RunSpec judged (its limiter, label)"""
    run_base: Path
    """where the run's names are relative to (its limiter)"""
    conditions: list[tuple[Any, Path]]
    """each condition and the file its names are relative to"""
    key: dict[str, Any]
    name: str
    run_index: int = 0
    """the run's place in its experiment file (0 for a training base)"""


def _base(lo: Loaded) -> _Base:
    """The study's base: a training file, or an experiment's run (its training spec with the run's
    overrides, its method, its conditions unless the study gives its own)."""
    from ..resources import resolve
    from ..specs.experiment import RunSpec
    from ..specs.training import with_overrides

    spec, here = lo.spec, lo.path.parent
    own = [(c, lo.path) for c in spec.conditions or []]
    if spec.base.training is not None:
        tlo = load_spec(
            resolve(relative_name(here, spec.base.training) or spec.base.training, "training"), expect="training"
        )
        tspec = with_overrides(tlo.spec, tlo.path.parent, {"seed": spec.seed}, {})
        run = RunSpec(id="study", label=tlo.spec.name, method=tspec.method)
        key: dict[str, Any] = {"training_file": file_digest(tlo.path)}
        return _Base(tspec, tspec.method, run, here, own, key, tlo.spec.name)
    elo = load_spec(
        resolve(relative_name(here, spec.base.experiment) or spec.base.experiment, "experiments"), expect="experiment"
    )
    runs = {r.id: r for r in elo.spec.runs}
    if spec.base.run not in runs:
        raise locate(
            lo.path, [Problem("base.run", f"{spec.base.run!r} is not a run of {elo.path} (runs: {', '.join(runs)})")]
        )
    run = runs[spec.base.run]
    src = runs[run.same_as] if run.same_as is not None else run
    if src.controller_from is not None:
        instead = (
            f"base: {{training: {relative_name(elo.path.parent, src.training)}}}" if src.training else "a training base"
        )
        msg = (
            f"run {src.id!r} takes controller (1) from run {src.controller_from!r}, which a study does not train: "
            f"study its training file ({instead}: controller (1) as its init file prints it)"
        )
        raise locate(lo.path, [Problem("base.run", msg)])
    try:
        tspec, tlo, _, _ = run_training_spec(elo.spec.runs.index(src), src, elo.path.parent, spec.seed)
    except FieldError as e:
        raise locate(lo.path, [Problem("base.run", f"{elo.path}: {e.problem.loc}: {e.problem.message}")]) from None
    conds = own if spec.conditions is not None else [(c, elo.path) for c in elo.spec.conditions]
    key = {"training_file": None if tlo is None else file_digest(tlo.path)}
    where = f"{elo.spec.name}: {run.id}"
    return _Base(tspec, src.method, run, elo.path.parent, conds, key, where, elo.spec.runs.index(run))


def plan_study(lo: Loaded) -> StudyPlan:
    """Every cell of the study and its jobs, checked before any work (errors name the study file's line)."""
    from pydantic import ValidationError

    from ..resources import resolve
    from ..specs.study import scenario_field
    from ..specs.training import TrainingSpec, check_training

    spec, here = lo.spec, lo.path.parent
    base = _base(lo)
    problems: list[Problem] = []
    named = [(f"set.{f}", f) for f in spec.set] + [(f"grid[{i}].field", ax.field) for i, ax in enumerate(spec.grid)]
    types: dict[str, Any] = {}
    for where, name in named:
        if scenario_field(name) is None and name != "method":
            why, types[name] = _training_field(tuple(name.split(".")))
            if why is not None:
                problems.append(Problem(where, why))
    if problems:
        raise locate(lo.path, problems)
    fields = [ax.field for ax in spec.grid]
    values = [_axis_values(ax, types.get(ax.field)) for ax in spec.grid]
    seeds = tuple(range(spec.seed, spec.seed + spec.seeds))
    sp = StudyPlan(lo, fields, [], seeds, [c.name for c, _ in base.conditions], values, base_name=base.name)
    code = code_digest()
    cell_specs: dict[int, tuple[Any, dict[str, Any], str]] = {}

    seen: set[tuple[str, str]] = set()

    def add(p: Problem, core: str | None = None) -> None:
        """``p``, unless a problem at a ``set`` key with the same ``core`` (its message without the cell)
        is there: a set value's problem is the same in every cell, it is said once (of the first cell)."""
        key = (p.loc, core if core is not None and p.loc.startswith("set.") else p.message)
        if key not in seen:
            seen.add(key)
            problems.append(p)

    for k, combo in enumerate(itertools.product(*values)):
        d = base.tspec.model_dump()
        variation: dict[str, Any] = {}
        method = base.method
        for name, v in [*spec.set.items(), *zip(fields, combo, strict=True)]:
            sf = scenario_field(name)
            path = tuple(name.split("."))
            if sf is not None:
                variation[sf] = v
            elif path == ("method",):
                method = v
                d["method"] = "reinforcement" if v == "frozen" else v
            else:
                _set(d, path, relative_name(here, v) if path in PATH_FIELDS and isinstance(v, str) else v)
        where = ", ".join(
            f"{f} = {v!r}" if isinstance(v, str) else f"{f} = {show(v)}" for f, v in zip(fields, combo, strict=True)
        )

        def at(*names: str, combo: tuple[Any, ...] = combo) -> str:
            return _place(spec, values, combo, *names) or "grid"

        if method not in METHODS:
            place = at("method")
            cell_of = "" if place == "set.method" else f"cell {where}: "
            add(Problem(place, f"{cell_of}unknown method {method!r} (one of: {', '.join(METHODS)})"))
            continue
        try:
            tspec = TrainingSpec.model_validate(d)
        except ValidationError as e:  # one line per problem, at the grid value (or set field) it is about
            for x in e.errors():
                loc = ".".join(map(str, x["loc"]))
                place = at(loc)
                add(Problem(place, x["msg"] if place == f"set.{loc}" else f"cell {where}: {loc}: {x['msg']}"))
            continue
        bad, _ = check_training(tspec)
        for p in bad:
            add(Problem(at(p.loc), f"cell {where}: {p.loc}: {p.message}"), f"{p.loc}: {p.message}")
        if bad:
            continue
        rl = tspec.reinforcement
        online = method != "supervised"
        if method == "limiter" and base.run.limiter is not None:
            add(
                Problem(
                    at("method"),
                    f"cell {where}: a limiter cell is judged with the limiter it learns, but the base run "
                    f"{base.name!r} is judged with limiter {base.run.limiter}",
                )
            )
            continue
        n_int = rl.interactions if online else 0
        healthy = (rl.healthy_interactions or 0) if online else 0
        cell = Cell(k, tuple(combo), method, n_int, healthy, method == "limiter" or base.run.limiter is not None)
        sp.cells.append(cell)
        cell_specs[k] = (tspec, variation, where)
    if problems:
        raise locate(lo.path, problems)

    problems += _plan_problems(sp, named, {k: w for k, (_, _, w) in cell_specs.items()})
    if problems:
        raise locate(lo.path, problems)

    scenarios: dict[str, Loaded] = {}

    def make(cell: Cell, block: tuple[int, ...], fresh: bool) -> Block:
        tspec, variation, where = cell_specs[cell.index]

        def problem(e: NfgripError, *names: str) -> _CellProblem:
            return _CellProblem(
                Problem(_place(spec, values, cell.values, *names) or "grid", f"cell {where}: {_message(e)}")
            )

        if fresh:
            tspec = tspec.model_copy(update={"seed": spec.select.fresh.seed})
        online = cell.method != "supervised"
        var = None
        if variation and online:
            name = tspec.reinforcement.scenario
            if name not in scenarios:
                scenarios[name] = load_spec(resolve(name, "scenarios"), expect="scenario")
            var = (scenarios[name], variation, "scenario")
        label = f"{spec.name}: {where}, seeds {block[0]}-{block[-1]}"
        # a supervised training does not read the scenario's variation (its conditions do)
        key = base.key | {"study": tspec.model_dump(mode="json"), "variation": variation if online else {}}
        try:
            tr = train_job(cell.method, tspec, block, label, code, sp.train, key, None, var)
        except FieldError as e:  # a variation the interactions' scenario cannot take
            raise problem(e, "scenario." + e.problem.loc.rpartition(".")[2]) from None
        except NfgripError as e:  # a start the method cannot take (init, method), a file that is not there
            msg = _message(e)
            files = [
                n
                for n, v in [*spec.set.items(), *zip(fields, cell.values, strict=True)]
                if isinstance(v, str) and v in msg
            ]
            raise problem(e, *(("init", "method") if msg.startswith("init ") else files)) from None
        if var is not None:
            setup = cast("Any", sp.train[tr.train_key].config.source).setup  # an on-line source
            late = _past_end(setup, variation, f"the interaction (reinforcement.interaction_s: {setup.duration_s:g} s)")
            if late is not None:
                raise _CellProblem(
                    Problem(_place(spec, values, cell.values, late[0]) or "grid", f"cell {where}: {late[1]}")
                )
        judge_key = None
        if base.conditions:
            try:
                conds = [condition_setup(p, i, c, variation) for i, (c, p) in enumerate(base.conditions)]
            except NfgripError as e:  # a variation a condition cannot take
                loc = e.problem.loc if isinstance(e, FieldError) else ""
                place = _place(spec, values, cell.values, "scenario." + loc.rpartition(".")[2])
                own = spec.conditions is not None and loc  # the study's own conditions: the place is in its file
                raise _CellProblem(Problem(place or (loc if own else "base"), f"cell {where}: {_message(e)}")) from None
            for (c, _), (setup, _) in zip(base.conditions, conds, strict=True):
                v = {k: x for k, x in variation.items() if k != "fault_onset_s" or not c.fault_from_start}
                late = _past_end(setup, v, f"condition {c.name!r} ({setup.duration_s:g} s)")
                if late is not None:
                    place = _place(spec, values, cell.values, late[0]) or "grid"
                    raise _CellProblem(Problem(place, f"cell {where}: {late[1]}"))
            named_setups = [(c.name, s) for (c, _), (s, _) in zip(base.conditions, conds, strict=True)]
            cond_key = [
                (c.model_dump(exclude={"scenario"}), dig, variation)
                for (c, _), (_, dig) in zip(base.conditions, conds, strict=True)
            ]
            run = base.run.model_copy(update={"method": cell.method, "label": where})
            try:
                judge_key = judge_job(
                    base.run_index, run, spec.name, base.run_base, tr, named_setups, cond_key, code, sp.train, sp.judge
                )
            except FieldError as e:
                raise _CellProblem(Problem("base.run", f"{e.problem.loc}: {e.problem.message}")) from None
        return Block(cell.index, block, tr.train_key, judge_key, fresh)

    sp._make = make
    for cell in sp.cells:
        for blk in _split(seeds, spec.seed_block):
            try:
                sp.blocks.append(make(cell, blk, False))
            except _CellProblem as e:  # every cell's problem (a block of it is enough)
                add(e.problem)
                break
    if problems:
        raise locate(lo.path, problems)
    return sp


def _plan_problems(sp: StudyPlan, named: list[tuple[str, str]], where_of: dict[int, str]) -> list[Problem]:
    """What the cells decide together: the learner-interactions, the fields no cell reads, something to
    measure, the metrics' columns (the selection's in every cell), the bootstrap's work. ``named``: each
    set and grid field with its place; ``where_of``: each cell's name."""
    from ..specs.study import MAX_BOOTSTRAP_DRAWS, MAX_LEARNER_INTERACTIONS

    spec = sp.spec
    problems: list[Problem] = []
    fresh = 0 if spec.select is None else spec.select.fresh.seeds
    budget = sum(c.interactions for c in sp.cells) * spec.seeds + fresh * max(c.interactions for c in sp.cells)
    if budget > MAX_LEARNER_INTERACTIONS:
        problems.append(
            Problem(
                "seeds",
                f"{budget:,} learner-interactions (cells x seeds x interactions, and the fresh seeds); at most "
                f"{MAX_LEARNER_INTERACTIONS:,}",
            )
        )
    methods = sorted({c.method for c in sp.cells}, key=METHODS.index)
    for where, name in named:
        reads = readers(name)
        if reads is not None and not set(reads) & set(methods):
            problems.append(
                Problem(
                    where,
                    f"{name!r}: no cell reads it (it is read by method {', '.join(reads)}; the cells' method: "
                    f"{', '.join(methods)}): every value would give the same cell",
                )
            )
    cols = sp.columns()
    if not cols:
        problems.append(
            Problem(
                "conditions" if spec.conditions is not None else "base",
                "nothing to measure: the cells are supervised (no interactions) and have no judging conditions; "
                "give conditions",
            )
        )
    for loc, metric in [("select.metric", spec.select and spec.select.metric), ("metric", spec.metric)]:
        if metric and cols and metric not in cols:
            problems.append(Problem(loc, f"unknown column {metric!r} (columns: {', '.join(cols)})"))
    if spec.select is not None and spec.select.metric in cols:
        lacking = [c for c in sp.cells if spec.select.metric not in sp.cell_columns(c)]
        if lacking:
            c = lacking[0]
            why = _lacks(c, spec.select.metric)
            problems.append(
                Problem(
                    "select.metric",
                    f"{spec.select.metric!r}: {len(lacking)} of {len(sp.cells)} cell(s) do not measure it, so the "
                    f"rule cannot compare them (cell {where_of[c.index]}: {why})",
                )
            )
    draws = spec.bootstrap * (len(sp.cells) * spec.seeds + fresh) * len(cols)
    if draws > MAX_BOOTSTRAP_DRAWS:
        problems.append(
            Problem(
                "bootstrap",
                f"{spec.bootstrap:,} resamples x {len(sp.cells) * spec.seeds + fresh:,} learners x {len(cols):,} "
                f"columns = {draws:,} draws for summary.csv; at most {MAX_BOOTSTRAP_DRAWS:,}",
            )
        )
    return problems


def _place(spec: Any, values: list[list[Any]], combo: Sequence[Any], *names: str) -> str | None:
    """The place in the study file of the first of ``names`` (fields) that the grid varies (the cell's
    value) or ``set`` sets; None if none."""
    fields = [ax.field for ax in spec.grid]
    for name in names:  # the grid's value first: it is what makes this cell differ
        if name in fields:
            i = fields.index(name)
            return f"grid[{i}].values[{values[i].index(combo[i])}]"
    return next((f"set.{name}" for name in names if name in spec.set), None)


def _past_end(setup: Any, variation: Mapping[str, Any], what: str) -> tuple[str, str] | None:
    """A variation that moves the faults or every pulse of ``setup`` (a varied scenario's) to or past its
    end, where they would never act: the variation's field and why; None if none does."""
    onset = variation.get("fault_onset_s")
    if onset is not None and setup.faults and onset >= setup.duration_s:
        return "scenario.fault_onset_s", f"the fault would start at {onset:g} s, when {what} has ended"
    if variation.get("pulses_shift_s") and setup.pulses and min(p.start_s for p in setup.pulses) >= setup.duration_s:
        first = min(p.start_s for p in setup.pulses)
        return "scenario.pulses_shift_s", f"every pulse would come after {what} has ended (the first at {first:g} s)"
    return None


def _lacks(cell: Cell, column: str) -> str:
    """Why ``cell`` has no value in ``column``."""
    if not cell.after:
        return f"method {cell.method}: no interactions"
    if column == "healthy_held":
        return "no healthy interactions"
    if column.startswith("held_"):
        return f"{cell.after} interaction(s) after the healthy phase"
    return "judged without an acceleration limiter"


# ----------------------------------------------------------------------------- rows
def rows(sp: StudyPlan, payloads: Mapping[str, Payload], fresh: bool = False) -> list[dict[str, Any]]:
    """One row per cell and seed (the fresh seeds' rows with ``fresh``): the grid's values, the seed and
    every column of :meth:`StudyPlan.columns` (NaN where a cell does not measure it, and ``first_held``
    where no interaction held)."""
    cols = sp.columns()
    cells = {c.index: c for c in sp.cells}
    out: list[dict[str, Any]] = []
    for b in (b for b in sp.blocks if b.fresh == fresh):
        cell = cells[b.cell]
        arrays = payloads[b.train_key][0]
        judged = payloads[b.judge_key][0] if b.judge_key is not None else {}
        for j, seed in enumerate(b.seeds):
            row: dict[str, Any] = dict(zip(sp.fields, cell.values, strict=True)) | {"seed": seed}
            row |= {c: math.nan for c in cols}
            if cell.after:
                held = np.asarray(arrays["held"])[:, j] > 0.5
                after = held[cell.healthy :]
                if cell.healthy:
                    row["healthy_held"] = float(held[: cell.healthy].mean())
                for k, v in enumerate(after, start=1):
                    row[f"held_{k}"] = float(v)
                row["held_fraction"] = float(after.mean())
                row["first_held"] = float(np.argmax(after) + 1) if after.any() else math.nan
                row["diverged"] = float(np.asarray(arrays["diverged"])[j] > 0.5)
            for i, name in enumerate(sp.conditions):
                row[f"{name}: held"] = float(judged[f"c{i}_held"][j])
                row[f"{name}: slip_mm"] = float(judged[f"c{i}_total_slip_mm"][j])
                row[f"{name}: accel_slip_mm"] = float(judged[f"c{i}_accel_slip_mm"][j])
                if cell.limited:
                    row[f"{name}: path_error_m_s"] = float(judged[f"c{i}_path_error_m_s"][j])
            out.append(row)
    return out


def _by_cell(sp: StudyPlan, study_rows: list[dict[str, Any]]) -> dict[tuple[Any, ...], list[dict[str, Any]]]:
    """The rows of each cell (by its values), in their order."""
    out: dict[tuple[Any, ...], list[dict[str, Any]]] = {}
    for r in study_rows:
        out.setdefault(tuple(r[f] for f in sp.fields), []).append(r)
    return out


# ----------------------------------------------------------------------------- summary
STATS = ("mean", "mean_lo", "mean_hi", "median", "median_lo", "median_hi", "n")
"""a column's statistics in summary.csv (``n``: the seeds with a value)"""
_CHUNK = 1 << 22
"""bootstrap indices drawn at a time (memory: 32 MiB of them)"""


def bootstrap(values: np.ndarray, resamples: int, seed: Sequence[int]) -> dict[str, float]:
    """Mean and median of the finite ``values`` with percentile bootstrap 95 % intervals (``resamples``
    resamples drawn from ``SeedSequence(seed)``), and ``n``, how many are finite; NaN where none is."""
    v = values[np.isfinite(values)]
    if v.size == 0:
        return {k: 0 if k == "n" else math.nan for k in STATS}
    rng = np.random.default_rng(np.random.SeedSequence(list(seed)))
    means, medians = np.empty(resamples), np.empty(resamples)
    rows = max(1, _CHUNK // v.size)  # the same draws as one (resamples, n) array, a block of rows at a time
    for a in range(0, resamples, rows):
        res = v[rng.integers(0, v.size, size=(min(rows, resamples - a), v.size))]
        means[a : a + len(res)], medians[a : a + len(res)] = res.mean(axis=1), np.median(res, axis=1)
    return {
        "mean": float(v.mean()),
        "mean_lo": float(np.percentile(means, 2.5)),
        "mean_hi": float(np.percentile(means, 97.5)),
        "median": float(np.median(v)),
        "median_lo": float(np.percentile(medians, 2.5)),
        "median_hi": float(np.percentile(medians, 97.5)),
        "n": int(v.size),
    }


def summary(sp: StudyPlan, study_rows: list[dict[str, Any]], label: str = "grid") -> list[dict[str, Any]]:
    """Per cell (in grid order): its values, which seeds, and each column's bootstrap summary (columns
    ``<column>.mean``, ``.mean_lo``, ``.mean_hi``, ``.median``, ``.median_lo``, ``.median_hi``, ``.n``;
    ``n``: seeds)."""
    cols = sp.columns()
    by = _by_cell(sp, study_rows)
    out = []
    for cell in sp.cells:
        mine = by.get(cell.values)
        if not mine:
            continue
        row: dict[str, Any] = dict(zip(sp.fields, cell.values, strict=True))
        seeds = [r["seed"] for r in mine]
        row |= {"seeds": f"{label} {min(seeds)}-{max(seeds)}", "n": len(mine)}
        for m, col in enumerate(cols):
            vals = np.array([r[col] for r in mine], dtype=float)
            stats = bootstrap(vals, sp.spec.bootstrap, (sp.spec.seed, cell.index, m, label == "fresh"))
            row |= {f"{col}.{k}": v for k, v in stats.items()}
        out.append(row)
    return out


def select(sp: StudyPlan, study_rows: list[dict[str, Any]]) -> tuple[Cell | None, list[float]]:
    """The selection rule's cell and every cell's score: its ``statistic`` of ``metric`` over the
    selection's seeds, a seed without a value (``first_held``: none held) counting as the worst value
    (-inf for goal max, +inf for min). The best finite score wins, ties going to the first cell in grid
    order; None when no cell has a finite score."""
    rule = sp.spec.select
    last = sp.spec.seed + (rule.seeds or sp.spec.seeds)
    worst = -math.inf if rule.goal == "max" else math.inf
    by = _by_cell(sp, study_rows)
    scores = []
    for cell in sp.cells:
        vals = np.array([r[rule.metric] for r in by.get(cell.values, []) if r["seed"] < last], dtype=float)
        vals = np.where(np.isnan(vals), worst, vals)
        score = math.nan if vals.size == 0 else float(vals.mean() if rule.statistic == "mean" else np.median(vals))
        scores.append(score)
    sign = 1.0 if rule.goal == "max" else -1.0
    finite = [k for k in range(len(scores)) if math.isfinite(scores[k])]
    if not finite:
        return None, scores
    return sp.cells[max(finite, key=lambda k: (sign * scores[k], -k))], scores


@dataclass
class StudyResult:
    rows: list[dict[str, Any]]
    """one per cell and seed of the grid"""
    summary: list[dict[str, Any]]
    """one per cell"""
    selection: dict[str, Any] | None = None
    """with a selection rule: the selected cell (None: no cell has a finite score), its score, every
    cell's scores, its summary on the grid's and on the fresh seeds"""
    fresh_rows: list[dict[str, Any]] = field(default_factory=list)
    fresh_summary: list[dict[str, Any]] = field(default_factory=list)


def run_study(sp: StudyPlan, run: Callable[[list[Block], str], Mapping[str, Payload]]) -> StudyResult:
    """The grid's blocks through ``run(blocks, title) -> payloads``, the rows and summary; with a selection
    rule, the selected cell's blocks on the fresh seeds, run after the grid (the choice is made first)."""
    payloads = dict(run(sp.blocks, f"{sp.spec.name}: {len(sp.cells)} cell(s) x {sp.spec.seeds} seeds"))
    res = StudyResult(rows(sp, payloads), [])
    res.summary = summary(sp, res.rows)
    if sp.spec.select is None:
        return res
    cell, scores = select(sp, res.rows)
    res.selection = {"cell": cell, "scores": scores, "score": math.nan}
    if cell is None:
        return res
    k = sp.cells.index(cell)
    payloads |= run(sp.add_fresh(cell), f"{sp.spec.name}: the selected cell on fresh seeds")
    res.fresh_rows = rows(sp, payloads, fresh=True)
    res.fresh_summary = summary(sp, res.fresh_rows, "fresh")
    res.selection |= {"score": scores[k], "fresh": res.fresh_summary[0], "grid": res.summary[k]}
    return res


def metric_of(sp: StudyPlan) -> str:
    """The column the report shows: the file's ``metric``, else the selection's, else the fraction held
    after the healthy phase, else the first condition's held."""
    if sp.spec.metric:
        return str(sp.spec.metric)
    if sp.spec.select is not None:
        return str(sp.spec.select.metric)
    cols = sp.columns()
    return "held_fraction" if "held_fraction" in cols else cols[0]
