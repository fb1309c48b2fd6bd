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
from typing import Any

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


@dataclass(frozen=True)
class Cell:
    index: int
    values: tuple[Any, ...]
    """one per grid axis, in the file's order"""
    method: str
    """the job's method (frozen: the start runs through the interactions without learning)"""
    interactions: int
    healthy: int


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
    blocks: list[Block] = field(default_factory=list)
    train: dict[str, TrainJob] = field(default_factory=dict)
    judge: dict[str, JudgeJob] = field(default_factory=dict)
    base_name: str = ""
    limiter: bool = False
    _make: Any = None
    """cell, seeds, fresh -> Block (adds the jobs); the plan keeps it for the selection's fresh seeds"""

    @property
    def spec(self) -> Any:
        return self.loaded.spec

    def jobs(self, blocks: Sequence[Block] | None = None) -> Plan:
        """The jobs of ``blocks`` (default: all) as a :class:`~nfgrip_cli.repro.plan.Plan` to execute."""
        bs = self.blocks if blocks is None else blocks
        train = {b.train_key: self.train[b.train_key] for b in bs}
        judge = {b.judge_key: self.judge[b.judge_key] for b in bs if b.judge_key is not None}
        return Plan([], train, judge, False, None)

    def add_fresh(self, cell: int) -> list[Block]:
        """The selected cell on the selection's fresh seeds: its blocks (added to the plan)."""
        fr = self.spec.select.fresh
        seeds = tuple(range(fr.seed, fr.seed + fr.seeds))
        new = [self._make(self.cells[cell], blk, True) for blk in _split(seeds, self.spec.seed_block)]
        self.blocks += new
        return new

    @property
    def max_after(self) -> int:
        """the longest protocol after the healthy phase, in interactions (0: not learned on-line)"""
        return max((c.interactions - c.healthy for c in self.cells), default=0)

    def columns(self) -> list[str]:
        """The measured columns of study.csv (after the grid's fields and the seed)."""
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


def _split(seeds: tuple[int, ...], block: int) -> list[tuple[int, ...]]:
    return [seeds[i : i + block] for i in range(0, len(seeds), block)]


def _training_field(path: tuple[str, ...]) -> str | None:
    """Why ``path`` is not a field of a training file that a grid can vary (None when it is)."""
    from pydantic import BaseModel

    from ..specs.training import TrainingSpec

    if path in NOT_GRID:
        return f"{'.'.join(path)!r} is not a parameter of the training"
    model: Any = TrainingSpec
    for i, tok in enumerate(path):
        fields = model.model_fields if isinstance(model, type) and issubclass(model, BaseModel) else None
        if fields is None:
            return f"{'.'.join(path[:i])} is a single value, not a group of fields"
        if tok not in fields:
            where = ".".join(path[:i]) or "a training file"
            known = ", ".join(f for f in fields if (*path[:i], f) not in NOT_GRID)
            return f"{'.'.join(path)!r}: {where} has no field {tok!r} (fields: {known})"
        model = fields[tok].annotation
    if isinstance(model, type) and issubclass(model, BaseModel):
        return f"{'.'.join(path)!r} is a group of fields, not one parameter"
    return None


def _blame(spec: Any, loc: str, combo: tuple[Any, ...]) -> str:
    """Where in the study file a cell's invalid field ``loc`` comes from: the grid value, else ``set``."""
    for i, ax in enumerate(spec.grid):
        if ax.field == loc:
            return f"grid[{i}].values[{ax.value_list().index(combo[i])}]"
    return "set" if loc in spec.set else "grid"


def _message(e: NfgripError) -> str:
    """An error met planning a cell, on one line (a field error says its field)."""
    if isinstance(e, FieldError):
        return f"{e.problem.loc}: {e.problem.message}"
    return " ".join(str(e).split())


def _set(d: dict[str, Any], path: tuple[str, ...], value: Any) -> None:
    for tok in path[:-1]:
        d = d[tok]
    d[path[-1]] = value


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
        raise locate(
            lo.path,
            [
                Problem(
                    "base.run", f"run {src.id!r} takes controller (1) from run {src.controller_from!r}: study that run"
                )
            ],
        )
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
    from ..specs.study import MAX_LEARNER_INTERACTIONS, scenario_field
    from ..specs.training import TrainingSpec, check_training

    spec, here = lo.spec, lo.path.parent
    base = _base(lo)
    problems: list[Problem] = []
    axes: list[tuple[str | None, tuple[str, ...]]] = []
    fixed: list[tuple[str | None, tuple[str, ...]]] = []
    for where, name in [(f"set.{f}", f) for f in spec.set] + [
        (f"grid[{i}].field", ax.field) for i, ax in enumerate(spec.grid)
    ]:
        sf = scenario_field(name)
        path = tuple(name.split("."))
        if sf is None and path != ("method",):
            why = _training_field(path)
            if why is not None:
                problems.append(Problem(where, why))
        (fixed if where.startswith("set.") else axes).append((sf, path))
    if problems:
        raise locate(lo.path, problems)
    fields = [ax.field for ax in spec.grid]
    seeds = tuple(range(spec.seed, spec.seed + spec.seeds))
    sp = StudyPlan(lo, fields, [], seeds, [c.name for c, _ in base.conditions], base_name=base.name)
    sp.limiter = base.method == "limiter" or base.run.limiter is not None
    code = code_digest()
    cell_specs: list[tuple[Any, dict[str, Any], Any]] = []
    budget = 0
    for k, combo in enumerate(itertools.product(*(ax.value_list() for ax in spec.grid))):
        d = base.tspec.model_dump()
        variation: dict[str, Any] = {}
        method = base.method
        for (sf, path), v in zip(fixed + axes, (*spec.set.values(), *combo), strict=True):
            if sf is not None:
                variation[sf] = v
            elif path == ("method",):
                method = v
                d["method"] = "reinforcement" if v == "frozen" else v
            else:
                _set(d, path, relative_name(here, v) if path in PATH_FIELDS and isinstance(v, str) else v)
        where = ", ".join(f"{f} = {v!r}" for f, v in zip(fields, combo, strict=True))
        if method not in ("frozen", "supervised", "reinforcement", "hybrid", "limiter"):
            problems.append(Problem("grid", f"cell {where}: unknown method {method!r}"))
            continue
        try:
            tspec = TrainingSpec.model_validate(d)
        except ValidationError as e:  # one line per problem, at the grid value (or set field) it is about
            for x in e.errors():
                loc = ".".join(map(str, x["loc"]))
                problems.append(Problem(_blame(spec, loc, combo), f"cell {where}: {loc}: {x['msg']}"))
            continue
        bad, _ = check_training(tspec)
        if bad:
            problems.append(Problem("grid", f"cell {where}: " + "; ".join(f"{p.loc}: {p.message}" for p in bad)))
            continue
        rl = tspec.reinforcement
        online = method != "supervised"
        n_int = rl.interactions if online else 0
        healthy = (rl.healthy_interactions or 0) if online else 0
        budget += n_int * spec.seeds
        sp.cells.append(Cell(k, tuple(combo), method, n_int, healthy))
        cell_specs.append((tspec, variation, where))
    if budget > MAX_LEARNER_INTERACTIONS:
        problems.append(
            Problem(
                "seeds",
                f"{budget:,} learner-interactions (cells x seeds x interactions); at most {MAX_LEARNER_INTERACTIONS:,}",
            )
        )
    if spec.select is not None and not problems:
        cols = sp.columns()
        if spec.select.metric not in cols:
            problems.append(
                Problem("select.metric", f"unknown column {spec.select.metric!r} (columns: {', '.join(cols)})")
            )
    metric = spec.metric
    if metric is not None and not problems and metric not in sp.columns():
        problems.append(Problem("metric", f"unknown column {metric!r} (columns: {', '.join(sp.columns())})"))
    if problems:
        raise locate(lo.path, problems)

    scenarios: dict[str, Loaded] = {}

    def make(cell: Cell, block: tuple[int, ...], fresh: bool) -> Block:
        tspec, variation, where = cell_specs[sp.cells.index(cell)]
        if fresh:
            tspec = tspec.model_copy(update={"seed": spec.select.fresh.seed})
        var = None
        if variation and cell.method != "supervised":
            name = tspec.reinforcement.scenario
            if name not in scenarios:
                scenarios[name] = load_spec(resolve(name, "scenarios"), expect="scenario")
            var = (scenarios[name], variation, "scenario")
        label = f"{spec.name}: {where}, seeds {block[0]}-{block[-1]}"
        key = base.key | {"study": tspec.model_dump(mode="json"), "variation": variation}
        try:
            tr = train_job(cell.method, tspec, block, label, code, sp.train, key, None, var)
        except NfgripError as e:  # a variation the interactions' scenario cannot take, say
            raise locate(lo.path, [Problem("grid", f"cell {where}: {_message(e)}")]) from None
        judge_key = None
        if base.conditions:
            try:
                conds = [condition_setup(p, i, c, variation) for i, (c, p) in enumerate(base.conditions)]
            except NfgripError as e:
                raise locate(lo.path, [Problem("grid", f"cell {where}: {_message(e)}")]) from None
            named = [(c.name, s) for (c, _), (s, _) in zip(base.conditions, conds, strict=True)]
            cond_key = [
                (c.model_dump(exclude={"scenario"}), dig, variation)
                for (c, _), (_, dig) in zip(base.conditions, conds, strict=True)
            ]
            run = base.run.model_copy(update={"method": cell.method, "label": where})
            try:
                judge_key = judge_job(
                    base.run_index, run, spec.name, base.run_base, tr, named, cond_key, code, sp.train, sp.judge
                )
            except FieldError as e:
                raise locate(lo.path, [Problem("base.run", f"{e.problem.loc}: {e.problem.message}")]) from None
        return Block(cell.index, block, tr.train_key, judge_key, fresh)

    sp._make = make
    for cell in sp.cells:
        for blk in _split(seeds, spec.seed_block):
            sp.blocks.append(make(cell, blk, False))
    return sp


# ----------------------------------------------------------------------------- rows
def rows(sp: StudyPlan, payloads: Mapping[str, Payload], fresh: bool = False) -> list[dict[str, Any]]:
    """One row per cell and seed (the fresh seeds' rows with ``fresh``): the grid's values, the seed and
    every column of :meth:`StudyPlan.columns` (NaN where a cell does not have it)."""
    cols = sp.columns()
    out: list[dict[str, Any]] = []
    for b in (b for b in sp.blocks if b.fresh == fresh):
        cell = sp.cells[[c.index for c in sp.cells].index(b.cell)]
        arrays = payloads[b.train_key][0]
        judged = payloads[b.judge_key][0] if b.judge_key is not None else {}
        for j, seed in enumerate(b.seeds):
            row: dict[str, Any] = dict(zip(sp.fields, cell.values, strict=True)) | {"seed": seed}
            row |= {c: math.nan for c in cols}
            if cell.interactions:
                held = np.asarray(arrays["held"])[:, j] > 0.5
                h = cell.healthy
                after = held[h:]
                if "healthy_held" in cols and h:
                    row["healthy_held"] = float(held[:h].mean())
                for k, v in enumerate(after, start=1):
                    row[f"held_{k}"] = float(v)
                row["held_fraction"] = float(after.mean())
                row["first_held"] = float(np.argmax(after) + 1) if after.any() else math.nan
                row["diverged"] = float(np.asarray(arrays["diverged"])[j] > 0.5)
            for i, name in enumerate(sp.conditions):
                row[f"{name}: held"] = float(judged[f"c{i}_held"][j])
                row[f"{name}: slip_mm"] = float(judged[f"c{i}_total_slip_mm"][j])
                row[f"{name}: accel_slip_mm"] = float(judged[f"c{i}_accel_slip_mm"][j])
                if sp.limiter:
                    row[f"{name}: path_error_m_s"] = float(judged[f"c{i}_path_error_m_s"][j])
            out.append(row)
    return out


# ----------------------------------------------------------------------------- summary
def bootstrap(values: np.ndarray, resamples: int, seed: Sequence[int]) -> dict[str, float]:
    """Mean and median of the finite ``values`` with percentile bootstrap 95 % intervals (``resamples``
    resamples drawn from ``SeedSequence(seed)``); NaN where no value is finite."""
    v = values[np.isfinite(values)]
    nan = math.nan
    if v.size == 0:
        return {"n": 0, "mean": nan, "mean_lo": nan, "mean_hi": nan, "median": nan, "median_lo": nan, "median_hi": nan}
    rng = np.random.default_rng(np.random.SeedSequence(list(seed)))
    idx = rng.integers(0, v.size, size=(resamples, v.size))
    res = v[idx]
    means, medians = res.mean(axis=1), np.median(res, axis=1)
    return {
        "n": int(v.size),
        "mean": float(v.mean()),
        "mean_lo": float(np.percentile(means, 2.5)),
        "mean_hi": float(np.percentile(means, 97.5)),
        "median": float(np.median(v)),
        "median_lo": float(np.percentile(medians, 2.5)),
        "median_hi": float(np.percentile(medians, 97.5)),
    }


def summary(sp: StudyPlan, study_rows: list[dict[str, Any]], label: str = "grid") -> list[dict[str, Any]]:
    """Per cell (in grid order): its values, which seeds, and each column's bootstrap summary (columns
    ``<column>.mean``, ``.mean_lo``, ``.mean_hi``, ``.median``, ``.median_lo``, ``.median_hi``; ``n``: seeds)."""
    cols = sp.columns()
    out = []
    for cell in sp.cells:
        mine = [r for r in study_rows if tuple(r[f] for f in sp.fields) == cell.values]
        if not mine:
            continue
        row: dict[str, Any] = dict(zip(sp.fields, cell.values, strict=True))
        seeds = [r["seed"] for r in mine]
        row |= {"seeds": f"{label} {min(seeds)}-{max(seeds)}", "n": len(mine)}
        for m, col in enumerate(cols):
            vals = np.array([r[col] for r in mine], dtype=float)
            stats = bootstrap(vals, sp.spec.bootstrap, (sp.spec.seed, cell.index, m, label == "fresh"))
            row |= {f"{col}.{k}": v for k, v in stats.items() if k != "n"}
        out.append(row)
    return out


def select(sp: StudyPlan, study_rows: list[dict[str, Any]]) -> tuple[Cell, list[float]]:
    """The selection rule's cell (ties: the first in grid order) and every cell's score."""
    rule = sp.spec.select
    last = sp.spec.seed + (rule.seeds or sp.spec.seeds)
    scores = []
    for cell in sp.cells:
        vals = np.array(
            [r[rule.metric] for r in study_rows if tuple(r[f] for f in sp.fields) == cell.values and r["seed"] < last],
            dtype=float,
        )
        vals = vals[np.isfinite(vals)]
        score = math.nan if vals.size == 0 else float(vals.mean() if rule.statistic == "mean" else np.median(vals))
        scores.append(score)
    sign = 1.0 if rule.goal == "max" else -1.0
    best = max(
        (k for k in range(len(scores)) if math.isfinite(scores[k])),
        key=lambda k: (sign * scores[k], -k),
        default=0,
    )
    return sp.cells[best], scores


@dataclass
class StudyResult:
    rows: list[dict[str, Any]]
    """one per cell and seed of the grid"""
    summary: list[dict[str, Any]]
    """one per cell"""
    selection: dict[str, Any] | None = None
    """the selected cell, its score, its summary on the grid's and on the fresh seeds"""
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
    k = sp.cells.index(cell)
    payloads |= run(sp.add_fresh(cell.index), f"{sp.spec.name}: the selected cell on fresh seeds")
    res.fresh_rows = rows(sp, payloads, fresh=True)
    res.fresh_summary = summary(sp, res.fresh_rows, "fresh")
    res.selection = {"cell": cell, "score": scores[k], "fresh": res.fresh_summary[0], "grid": res.summary[k]}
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
