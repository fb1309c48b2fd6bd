"""A study's results: one row per cell and seed from its jobs' payloads, a summary per cell with
bootstrap intervals, the pre-registered selection, and the run of both phases (the grid, then the
selected cell on fresh seeds). The cells and jobs are :mod:`.study`'s."""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from .jobs import Payload
from .study import Block, Cell, StudyPlan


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
