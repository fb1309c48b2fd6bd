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
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, cast

from ..errors import NfgripError, Problem
from ..specs import Loaded, load_spec
from ..specs.loader import locate
from .jobs import JudgeJob, TrainJob
from .plan import (
    FieldError,
    Plan,
    code_digest,
    condition_setup,
    file_digest,
    judge_job,
    on_plant,
    relative_name,
    run_training_spec,
    train_job,
)
from .study_checks import METHODS, plan_problems

PATH_FIELDS = {
    ("init",),
    ("data",),
    ("reinforcement", "scenario"),
    ("reinforcement", "reward"),
    ("hybrid", "prelabelled"),
}
"""training fields that name a file: a grid value there is relative to the study file"""
NOT_GRID = {("kind",), ("name",), ("description",), ("seed",)}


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
        first = None if src.healthy_interactions is None else src.healthy_interactions[0]  # the run's own phase
        tspec, tlo, _, _ = run_training_spec(elo.spec.runs.index(src), src, elo.path.parent, spec.seed, healthy=first)
    except FieldError as e:
        raise locate(lo.path, [Problem("base.run", f"{elo.path}: {e.problem.loc}: {e.problem.message}")]) from None
    conds = own if spec.conditions is not None else [(c, elo.path) for c in elo.spec.conditions]
    key = {"training_file": None if tlo is None else file_digest(tlo.path)}
    where = f"{elo.spec.name}: {run.id}"
    return _Base(tspec, src.method, run, elo.path.parent, conds, key, where, elo.spec.runs.index(run))


def plan_study(lo: Loaded, plant: str | None = None) -> StudyPlan:
    """Every cell of the study and its jobs, checked before any work (errors name the study file's line);
    ``plant`` (``--plant``) runs every simulated trial on that plant (None: each scenario's)."""
    pl = _Planner(lo, plant)
    for k, combo in enumerate(itertools.product(*pl.values)):
        pl.cell(k, tuple(combo))
    pl.check()
    pl.problems += plan_problems(pl.sp, pl.named, {k: w for k, (_, _, w) in pl.cell_specs.items()})
    pl.check()
    for cell in pl.sp.cells:
        for blk in _split(pl.sp.seeds, pl.spec.seed_block):
            try:
                pl.sp.blocks.append(pl.block(cell, blk, False))
            except _CellProblem as e:  # every cell's problem (a block of it is enough)
                pl.add(e.problem)
                break
    pl.check()
    return pl.sp


class _Planner:
    """The study's cells and jobs as :func:`plan_study` builds them, and the problems found on the way
    (each once); the plan keeps :meth:`block` for the selection's fresh seeds."""

    def __init__(self, lo: Loaded, plant: str | None = None):
        from ..specs.study import scenario_field

        self.lo, self.spec, self.here = lo, lo.spec, lo.path.parent
        self.plant = plant
        self.base = _base(lo)
        self.problems: list[Problem] = []
        self._seen: set[tuple[str, str]] = set()
        spec = self.spec
        self.named = [(f"set.{f}", f) for f in spec.set] + [
            (f"grid[{i}].field", ax.field) for i, ax in enumerate(spec.grid)
        ]
        types: dict[str, Any] = {}
        for where, name in self.named:
            if scenario_field(name) is None and name != "method":
                why, types[name] = _training_field(tuple(name.split(".")))
                if why is not None:
                    self.problems.append(Problem(where, why))
        self.check()
        self.fields = [ax.field for ax in spec.grid]
        self.values = [_axis_values(ax, types.get(ax.field)) for ax in spec.grid]
        seeds = tuple(range(spec.seed, spec.seed + spec.seeds))
        conds = [c.name for c, _ in self.base.conditions]
        self.sp = StudyPlan(lo, self.fields, [], seeds, conds, self.values, base_name=self.base.name)
        self.sp._make = self.block
        self.code = code_digest()
        self.cell_specs: dict[int, tuple[Any, dict[str, Any], str]] = {}
        """cell index -> its training spec, its scenario variation, its name"""
        self._scenarios: dict[str, Loaded] = {}

    def add(self, p: Problem, core: str | None = None) -> None:
        """``p``, unless a problem at a ``set`` key with the same ``core`` (its message without the cell)
        is there: a set value's problem is the same in every cell, it is said once (of the first cell)."""
        key = (p.loc, core if core is not None and p.loc.startswith("set.") else p.message)
        if key not in self._seen:
            self._seen.add(key)
            self.problems.append(p)

    def check(self) -> None:
        if self.problems:
            raise locate(self.lo.path, self.problems)

    def _at(self, combo: Sequence[Any], *names: str) -> str:
        return _place(self.spec, self.values, combo, *names) or "grid"

    def _overrides(self, combo: tuple[Any, ...]) -> tuple[dict[str, Any], dict[str, Any], str]:
        """The cell's training file (a dump of the base's with its values), scenario variation and method."""
        from ..specs.study import scenario_field

        d = self.base.tspec.model_dump()
        variation: dict[str, Any] = {}
        method = self.base.method
        for name, v in [*self.spec.set.items(), *zip(self.fields, combo, strict=True)]:
            sf = scenario_field(name)
            path = tuple(name.split("."))
            if sf is not None:
                variation[sf] = v
            elif path == ("method",):
                method = v
                d["method"] = "reinforcement" if v == "frozen" else v
            else:
                _set(d, path, relative_name(self.here, v) if path in PATH_FIELDS and isinstance(v, str) else v)
        return d, variation, method

    def cell(self, k: int, combo: tuple[Any, ...]) -> None:
        """Cell ``k`` (the values ``combo``) validated as a training file: added to the plan, or its problems."""
        from pydantic import ValidationError

        from ..specs.training import TrainingSpec, check_training

        d, variation, method = self._overrides(combo)
        where = ", ".join(
            f"{f} = {v!r}" if isinstance(v, str) else f"{f} = {show(v)}"
            for f, v in zip(self.fields, combo, strict=True)
        )
        if method not in METHODS:
            place = self._at(combo, "method")
            cell_of = "" if place == "set.method" else f"cell {where}: "
            self.add(Problem(place, f"{cell_of}unknown method {method!r} (one of: {', '.join(METHODS)})"))
            return
        try:
            tspec = TrainingSpec.model_validate(d)
        except ValidationError as e:  # one line per problem, at the grid value (or set field) it is about
            for x in e.errors():
                loc = ".".join(map(str, x["loc"]))
                place = self._at(combo, loc)
                self.add(Problem(place, x["msg"] if place == f"set.{loc}" else f"cell {where}: {loc}: {x['msg']}"))
            return
        bad, _ = check_training(tspec)
        for p in bad:
            self.add(Problem(self._at(combo, p.loc), f"cell {where}: {p.loc}: {p.message}"), f"{p.loc}: {p.message}")
        if bad:
            return
        base = self.base
        if method == "limiter" and base.run.limiter is not None:
            self.add(
                Problem(
                    self._at(combo, "method"),
                    f"cell {where}: a limiter cell is judged with the limiter it learns, but the base run "
                    f"{base.name!r} is judged with limiter {base.run.limiter}",
                )
            )
            return
        rl, online = tspec.reinforcement, method != "supervised"
        n_int = rl.interactions if online else 0
        healthy = (rl.healthy_interactions or 0) if online else 0
        limited = method == "limiter" or base.run.limiter is not None
        self.sp.cells.append(Cell(k, combo, method, n_int, healthy, limited))
        self.cell_specs[k] = (tspec, variation, where)

    def _problem(self, cell: Cell, where: str, e: NfgripError, *names: str) -> _CellProblem:
        return _CellProblem(Problem(self._at(cell.values, *names), f"cell {where}: {_message(e)}"))

    def block(self, cell: Cell, block: tuple[int, ...], fresh: bool) -> Block:
        """The training (and judging) job of ``cell`` on the seeds ``block`` (the fresh seeds' with
        ``fresh``), added to the plan; a problem of the cell's is a :class:`_CellProblem`."""
        tspec, variation, where = self.cell_specs[cell.index]
        if fresh:
            tspec = tspec.model_copy(update={"seed": self.spec.select.fresh.seed})
        tr = self._training(cell, tspec, variation, where, block)
        judge_key = self._judging(cell, tr, variation, where) if self.base.conditions else None
        return Block(cell.index, block, tr.train_key, judge_key, fresh)

    def _training(self, cell: Cell, tspec: Any, variation: dict[str, Any], where: str, block: tuple[int, ...]) -> Any:
        from ..resources import resolve

        online = cell.method != "supervised"
        var = None
        if variation and online:
            name = tspec.reinforcement.scenario
            if name not in self._scenarios:
                self._scenarios[name] = load_spec(resolve(name, "scenarios"), expect="scenario")
            var = (self._scenarios[name], variation, "scenario")
        label = f"{self.spec.name}: {where}, seeds {block[0]}-{block[-1]}"
        # a supervised training does not read the scenario's variation (its conditions do)
        key = self.base.key | {"study": tspec.model_dump(mode="json"), "variation": variation if online else {}}
        try:
            tr = train_job(cell.method, tspec, block, label, self.code, self.sp.train, key, None, var, self.plant)
        except FieldError as e:  # a variation the interactions' scenario cannot take
            raise self._problem(cell, where, e, "scenario." + e.problem.loc.rpartition(".")[2]) from None
        except NfgripError as e:  # a start the method cannot take (init, method), a file that is not there
            msg = _message(e)
            values = [*self.spec.set.items(), *zip(self.fields, cell.values, strict=True)]
            files = [n for n, v in values if isinstance(v, str) and v in msg]
            raise self._problem(cell, where, e, *(("init", "method") if msg.startswith("init ") else files)) from None
        if var is not None:
            setup = cast("Any", self.sp.train[tr.train_key].config.source).setup  # an on-line source
            late = _past_end(setup, variation, f"the interaction (reinforcement.interaction_s: {setup.duration_s:g} s)")
            if late is not None:
                raise _CellProblem(Problem(self._at(cell.values, late[0]), f"cell {where}: {late[1]}"))
        return tr

    def _judging(self, cell: Cell, tr: Any, variation: dict[str, Any], where: str) -> str:
        base, spec = self.base, self.spec
        try:
            conds = [condition_setup(p, i, c, variation) for i, (c, p) in enumerate(base.conditions)]
        except NfgripError as e:  # a variation a condition cannot take
            loc = e.problem.loc if isinstance(e, FieldError) else ""
            place = _place(spec, self.values, cell.values, "scenario." + loc.rpartition(".")[2])
            own = spec.conditions is not None and loc  # the study's own conditions: the place is in its file
            raise _CellProblem(Problem(place or (loc if own else "base"), f"cell {where}: {_message(e)}")) from None
        for (c, _), (setup, _) in zip(base.conditions, conds, strict=True):
            v = {k: x for k, x in variation.items() if k != "fault_onset_s" or not c.fault_from_start}
            late = _past_end(setup, v, f"condition {c.name!r} ({setup.duration_s:g} s)")
            if late is not None:
                raise _CellProblem(Problem(self._at(cell.values, late[0]), f"cell {where}: {late[1]}"))
        named_setups = [
            (c.name, on_plant(s, self.plant)) for (c, _), (s, _) in zip(base.conditions, conds, strict=True)
        ]
        cond_key = [
            (c.model_dump(exclude={"scenario"}), dig, variation)
            for (c, _), (_, dig) in zip(base.conditions, conds, strict=True)
        ]
        run = base.run.model_copy(update={"method": cell.method, "label": where})
        try:
            return judge_job(
                base.run_index,
                run,
                spec.name,
                base.run_base,
                tr,
                named_setups,
                cond_key,
                self.code,
                self.sp.train,
                self.sp.judge,
                self.plant,
            )
        except FieldError as e:
            raise _CellProblem(Problem("base.run", f"{e.problem.loc}: {e.problem.message}")) from None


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
