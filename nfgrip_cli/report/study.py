"""Rendering of a study: ``study.csv`` (one row per cell and seed), ``summary.csv`` (per cell, with
bootstrap intervals), the figure (a heat map over two grid fields, curves with their intervals over one)
and the study's ``README.md``.

Numbers are written in their shortest round-trip form and a missing value (a cell without that column,
no held interaction for ``first_held``) as an empty cell, so the same file and seeds give the same bytes
whatever executor ran the jobs.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from ..repro.study import StudyPlan, show
from ..repro.study_results import StudyResult
from ..tabular import fmt_float, to_csv
from .rulebase_plots import literal


def _cell(v: Any) -> str:
    if v is None or isinstance(v, bool):
        return show(v)
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        return "" if math.isnan(v) else fmt_float(v)
    return str(v)


def table_csv(rows: list[dict[str, Any]], header: list[str] | None = None) -> str:
    """Rows of dicts with the same keys as CSV (``header``'s order, default: the first row's)."""
    header = list(rows[0]) if header is None and rows else header or []
    if not header:
        return ""
    return to_csv(header, [[_cell(r[h]) for h in header] for r in rows])


MAX_PANELS = 8
"""a third grid field is drawn as one heat map per value, up to this many"""


def _grid(sp: StudyPlan, summ: list[dict[str, Any]], metric: str, stat: str, third: Any = None) -> np.ndarray:
    """The metric's ``stat`` over the first two grid fields (at ``third``, the third field's value, if
    there is one); NaN where a cell has no value."""
    a, b = sp.values[0], sp.values[1]
    out = np.full((len(b), len(a)), np.nan)
    for r in summ:
        if len(sp.fields) < 3 or r[sp.fields[2]] == third:
            out[b.index(r[sp.fields[1]]), a.index(r[sp.fields[0]])] = r[f"{metric}.{stat}"]
    return out


def _curve(ax: Any, sp: StudyPlan, summ: list[dict[str, Any]], metric: str) -> None:
    xs = sp.values[0]
    numeric = all(isinstance(x, int | float) and not isinstance(x, bool) for x in xs)
    pos = xs if numeric else list(range(len(xs)))
    m = [r[f"{metric}.mean"] for r in summ]
    ax.fill_between(
        pos,
        [r[f"{metric}.mean_lo"] for r in summ],
        [r[f"{metric}.mean_hi"] for r in summ],
        alpha=0.25,
        label="bootstrap 95 % interval",
    )
    ax.plot(pos, m, "o-", label=f"mean over {sp.spec.seeds} seeds")
    if not numeric:
        ax.set_xticks(pos, [literal(show(x)) for x in xs])
    ax.set_xlabel(literal(sp.fields[0]))
    ax.set_ylabel(literal(metric))
    ax.legend(loc="best", fontsize=8)
    ax.grid(alpha=0.3)


def _heat(ax: Any, sp: StudyPlan, summ: list[dict[str, Any]], metric: str, lim: tuple[float, float], third: Any) -> Any:
    grid = _grid(sp, summ, metric, "mean", third)
    lo, hi = _grid(sp, summ, metric, "mean_lo", third), _grid(sp, summ, metric, "mean_hi", third)
    xs, ys = sp.values[0], sp.values[1]
    im = ax.imshow(grid, origin="lower", aspect="auto", cmap="viridis", vmin=lim[0], vmax=lim[1])
    ax.set_xticks(range(len(xs)), [literal(show(x)) for x in xs])
    ax.set_yticks(range(len(ys)), [literal(show(y)) for y in ys])
    ax.set_xlabel(literal(sp.fields[0]))
    ax.set_ylabel(literal(sp.fields[1]))
    if grid.size <= 64:
        for yi in range(len(ys)):
            for xi in range(len(xs)):
                v = grid[yi, xi]
                if math.isfinite(v):
                    light = lim[1] > lim[0] and (v - lim[0]) / (lim[1] - lim[0]) > 0.6
                    ax.text(
                        xi,
                        yi,
                        f"{v:.2f}\n[{lo[yi, xi]:.2f}, {hi[yi, xi]:.2f}]",
                        ha="center",
                        va="center",
                        fontsize=7,
                        color="black" if light else "white",
                    )
    return im


def drawable(sp: StudyPlan) -> bool:
    """The grid has at most three fields, and a third has at most :data:`MAX_PANELS` values."""
    return len(sp.fields) <= 2 or (len(sp.fields) == 3 and len(sp.values[2]) <= MAX_PANELS)


def figure(sp: StudyPlan, summ: list[dict[str, Any]], metric: str) -> bytes | None:
    """The metric over the grid: its mean with the 95 % interval over one field; a heat map of its mean
    over two (cells labelled with the mean and its interval, when there are at most 64); one heat map per
    value of a third field (one colour scale), up to :data:`MAX_PANELS`. None beyond that, and without
    matplotlib (the ``plot`` extra: the study's numbers do not need it)."""
    from ..errors import InputError
    from .plots import _pyplot, figure_bytes

    if not drawable(sp):
        return None
    thirds: list[Any] = sp.values[2] if len(sp.fields) == 3 else [None]
    try:
        plt = _pyplot()
    except InputError:
        return None
    if len(sp.fields) == 1:
        fig, ax = plt.subplots(figsize=(6.4, 4.0))
        _curve(ax, sp, summ, metric)
        ax.set_title(literal(f"{sp.spec.name}: {metric}"), fontsize=10)
    else:
        vals = np.array([r[f"{metric}.mean"] for r in summ], dtype=float)
        lim = (float(np.nanmin(vals)), float(np.nanmax(vals))) if np.isfinite(vals).any() else (0.0, 1.0)
        nx, ny = len(sp.values[0]), len(sp.values[1])
        fig, axes = plt.subplots(
            1,
            len(thirds),
            figsize=(len(thirds) * (1.1 * nx + 1.6) + 1.2, 0.75 * ny + 2.0),
            squeeze=False,
            layout="constrained",
        )
        for ax, third in zip(axes[0], thirds, strict=True):
            im = _heat(ax, sp, summ, metric, lim, third)
            title = f"{sp.fields[2]} = {show(third)}" if len(sp.fields) == 3 else f"{sp.spec.name}: {metric}"
            ax.set_title(literal(title), fontsize=9)
        fig.colorbar(im, ax=list(axes[0]), label=literal(f"{metric} (mean over {sp.spec.seeds} seeds)"))
        if len(sp.fields) == 3:
            fig.suptitle(literal(f"{sp.spec.name}: {metric}"), fontsize=10)
    if len(sp.fields) == 1:
        fig.tight_layout()
    data = figure_bytes(fig)
    plt.close(fig)
    return data


def _fmt(v: float) -> str:
    return "–" if not math.isfinite(v) else f"{v:.3g}"


def _interval(r: dict[str, Any], metric: str, stat: str = "mean") -> str:
    return f"{_fmt(r[f'{metric}.{stat}'])} [{_fmt(r[f'{metric}.{stat}_lo'])}, {_fmt(r[f'{metric}.{stat}_hi'])}]"


def _seeds(r: dict[str, Any], metric: str) -> str:
    """How many seeds a summary row's ``metric`` is over (of how many, when some have no value)."""
    n = r[f"{metric}.n"]
    return str(n) if n == r["n"] else f"{n} of {r['n']}"


def readme(
    sp: StudyPlan, res: StudyResult, metric: str, command: str, picture: str | None, provenance: dict[str, Any]
) -> str:
    """The study's README: what was varied, the metric per cell with its interval, the figure, the
    pre-registered selection and its fresh-seed result, and how it was made."""
    from .markdown import md_row

    spec, summ, selection = sp.spec, res.summary, res.selection
    out = [f"# Study `{spec.name}`", ""]
    if spec.description:
        out += [" ".join(spec.description.split()), ""]
    grid = "; ".join(f"`{f}` ∈ {{{', '.join(map(show, vs))}}}" for f, vs in zip(sp.fields, sp.values, strict=True))
    out += [
        f"Base: {sp.base_name}. Grid: {grid}.",
        f"{len(sp.cells)} cell(s) × {spec.seeds} seeds ({spec.seed}–{spec.seed + spec.seeds - 1}); "
        f"{len(sp.conditions)} judging condition(s)" + (f": {'; '.join(sp.conditions)}" if sp.conditions else "") + ".",
        "",
        f"Made with `{command}`. `study.csv` has one row per cell and seed, `summary.csv` one row per cell "
        "(each column's mean and median with percentile-bootstrap 95 % intervals over the seeds, "
        f"{spec.bootstrap} resamples, and the number of seeds with a value).",
        "",
        f"## {metric}",
        "",
        md_row([*sp.fields, f"{metric}: mean [95 % interval]", "seeds"]),
        md_row(["---"] * (len(sp.fields) + 2)),
    ]
    for r in summ:
        out.append(md_row([*(show(r[f]) for f in sp.fields), _interval(r, metric), _seeds(r, metric)]))
    out.append("")
    if picture is not None:
        out += [f"![{metric} over the grid]({picture})", ""]
    else:
        why = (
            "matplotlib is not installed; `pip install 'nfgrip[plot]'`"
            if drawable(sp)
            else "more grid fields or values than the figure draws; summary.csv has every cell"
        )
        out += [f"(No figure: {why}.)", ""]
    if selection is not None:
        out += _selection(sp, selection)
    out += [
        "## Provenance",
        "",
        f"{provenance['jobs']} job(s): {provenance['computed']} computed, {provenance['cached']} from the cache "
        f"(`{provenance['cache']}`), in {provenance['wall_s']:.1f} s on {provenance['workers']} worker(s) "
        f"({provenance['executor']}).",
        "",
    ]
    return "\n".join(out)


def _selection(sp: StudyPlan, selection: dict[str, Any]) -> list[str]:
    """The README's section on the pre-registered selection: the rule as written, the cell it chose, its
    result on the fresh seeds (the rule's statistic with its interval)."""
    spec = sp.spec
    rule = spec.select
    seeds = rule.seeds or spec.seeds
    stat = rule.statistic
    best, worst = ("highest", "-inf") if rule.goal == "max" else ("lowest", "+inf")
    out = [
        "## Selection (pre-registered)",
        "",
        f"Rule, written in the study file before it ran: the cell with the {best} "
        f"{stat} `{rule.metric}` over seeds {spec.seed}–{spec.seed + seeds - 1} (a seed without a value counts "
        f"as {worst}; ties: the first in grid order), then run again on fresh seeds "
        f"{rule.fresh.seed}–{rule.fresh.seed + rule.fresh.seeds - 1}.",
        "",
    ]
    cell = selection["cell"]
    if cell is None:
        return out + [
            f"No cell selected: no cell has a finite {stat} `{rule.metric}` on the selection seeds, so the fresh "
            "seeds were not run (`fresh.csv` has its header only).",
            "",
        ]
    picked = ", ".join(f"`{f}` = {show(v)}" for f, v in zip(sp.fields, cell.values, strict=True))
    fresh, grid = selection["fresh"], selection["grid"]
    return out + [
        f"Selected: {picked} ({stat} {_fmt(selection['score'])} on the selection seeds).",
        "",
        f"On the fresh seeds: **{rule.metric} {_interval(fresh, rule.metric, stat)}** ({stat} [95 % interval], "
        f"{_seeds(fresh, rule.metric)} seeds); on the study's seeds: {_interval(grid, rule.metric, stat)}.",
        "",
    ]
