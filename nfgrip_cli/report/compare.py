"""Rendering of ``nfgrip compare``: hold rate per interaction and method, the greedy check, the claims."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
from rich.console import Console
from rich.table import Table

from ..experiments.compare import MethodResult
from .console import safe


def _count(x: np.ndarray) -> str:
    return f"{int(np.sum(x))}/{x.size}"


def print_comparison(
    console: Console,
    results: Sequence[MethodResult],
    claims: dict[str, dict[str, Any]],
    scenario: str,
    seeds: list[int],
    faulty: bool = True,
) -> None:
    """Held/seeds per interaction and method (mean failures per seed in brackets), then the claims."""
    n = results[0].held.shape[0] if results else 0
    t = Table(
        title=safe(f"{scenario}: held through each interaction (seeds {seeds[0]}-{seeds[-1]})"), title_justify="left"
    )
    t.add_column("interaction")
    for r in results:
        t.add_column(r.name, justify="right")
    for i in range(n):
        label = f"{i + 1}" + ((" (sensor fails)" if i == 0 else " (first after)" if i == 1 else "") if faulty else "")
        t.add_row(label, *[f"{_count(r.held[i])} ({np.mean(r.failures[i]):.1f})" for r in results])
    for name in results[0].greedy_held if results else []:
        t.add_row(safe(f"greedy after: {name}"), *[_count(r.greedy_held[name]) for r in results])
    for name in (results[0].held_out or {}) if results else []:
        t.add_row(safe(f"held out: {name}"), *[_count((r.held_out or {})[name]) for r in results])
    if any(r.diverged.any() for r in results):
        t.add_row("critic diverged", *[_count(r.diverged) for r in results])
    console.print(t)
    console.print("held/seeds through each interaction; in brackets the mean number of failures (each a re-grip)")
    colour = {"reproduced": "green", "partly": "yellow", "not reproduced": "red"}
    for key, c in claims.items():
        console.print(f"claim {key}: {safe(c['claim'])} — [{colour[c['verdict']]}]{c['verdict']}[/]")
        for cond in c["conditions"]:
            mark = "holds" if cond["holds"] else "does not hold"
            kind = "core" if cond["core"] else "region"
            console.print(f"  {safe(f'[{kind}]')} {safe(cond['text'])}: {mark}")
        console.print(f"  ({safe(c['rule'])})")


def plot_figures(results: Sequence[MethodResult], start: Any, source: Any, seeds: Sequence[int]) -> Any:
    """Figures 5.10-5.12 over every learner, one column each, and the learning curves below them.

    5.10: the start controller (Table 5.1 (i)), frozen, re-simulated for the scenario's duration without
    and with the fault (true slip distance and force, the drops); 5.11: reinforcement in the 1st and 5th
    interaction after the failure; 5.12: hybrid and supervised in the 1st after it (what the learners
    measured and applied while learning, their failures marked, the printed start as the reference);
    then held per interaction of every method with its 95 % interval over the seeds.
    """
    from ..repro.results import frozen_figure, learners_figure
    from .plots import _pyplot
    from .reproduce import draw_learning, draw_online

    plt = _pyplot()
    by = {r.name: r for r in results}
    fig = plt.figure(figsize=(16, 12))
    grid = fig.add_gridspec(4, 3, height_ratios=(1, 1, 1, 1.1))
    h = int(getattr(source, "healthy", 0))
    schedule = source.schedule()

    def column(col: int) -> list[Any]:
        first = fig.add_subplot(grid[0, col])
        return [first] + [fig.add_subplot(grid[row, col], sharex=first) for row in (1, 2)]

    def traced(name: str, i: int) -> dict[str, Any] | None:
        r = by.get(name)
        return r.traces[i] if r is not None and r.traces is not None and len(r.traces) > i else None

    n = len(seeds)
    axes = column(0)
    draw_online(axes, frozen_figure(start, source, seeds), f"Figure 5.10: supervised, {n}", 60)
    axes[0].legend(fontsize=6, loc="upper left")
    rl = [("reinforcement", h + 1, "-", "1st interaction after the failure")]
    rl.append(("reinforcement", h + 5, "--", "5th after the failure"))
    hy = [("hybrid", h + 1, "-", "hybrid"), ("supervised", h + 1, "--", "supervised (frozen)")]
    picks = {
        1: ("reinforcement", "Figure 5.11: reinforcement", rl),
        2: ("hybrid", "Figure 5.12: 1st after the failure", hy),
    }
    for col, (name, title, want) in picks.items():
        axes = column(col)
        curves = [(t, style, label) for rid, i, style, label in want if (t := traced(rid, i)) is not None]
        if name in by and curves:
            data = learners_figure(curves, schedule(h + 1), start, "Table 5.1 (i)", seeds)
            draw_online(axes, data, f"{title}, {n}", 60)
            axes[0].legend(fontsize=6, loc="upper left")
        else:
            axes[0].set_title(f"{title}: not run (--method)", fontsize=9)
    ax = fig.add_subplot(grid[3, :])
    fails = h + 1 if getattr(source, "protocol", "") == "sensor-failure" and source.setup.faults else None
    draw_learning(ax, [(r.name, r.held) for r in results], fails, "Held per interaction")
    fig.tight_layout()
    return fig
