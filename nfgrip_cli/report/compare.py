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


def plot_figures(results: Sequence[MethodResult], normal: Any) -> Any:
    """Figures 5.10-5.12's panels (slip, voltage, force) from learner 0's interactions, one column each.

    5.10: supervised under normal conditions (solid; ``normal``, a trace without the fault) and in the
    interaction with the failure (dashed); 5.11: reinforcement in the first (solid) and fifth (dashed)
    interaction after the failure; 5.12: hybrid (solid) and supervised (dashed) in the first after it.
    Measured slip and force, applied voltage, as the chapter's real gripper recorded them.
    """
    from .plots import _pyplot

    plt = _pyplot()
    by = {r.name: r for r in results}
    fig, axes = plt.subplots(3, 3, figsize=(14, 8), sharex=True, squeeze=False)

    def draw(col: int, curves: list[tuple[dict[str, Any], str, str]], title: str) -> None:
        trace_panels([axes[row][col] for row in range(3)], curves, title)

    normal_data = {
        "t_s": normal.t_s,
        "slip_mm_s": normal.slip_measured_mm_s[0],
        "force_mn": normal.force_measured_mn[0],
        "voltage_v": normal.voltage_v[0],
    }
    sup = by.get("supervised")
    if sup is not None and sup.traces:
        curves = [(normal_data, "-", "normal"), (sup.traces[0], "--", "sensor failure at 5.5 s")]
        draw(0, curves, "Figure 5.10: supervised")
    rl = by.get("reinforcement")
    if rl is not None and rl.traces and len(rl.traces) > 1:
        curves = [(rl.traces[1], "-", "1st interaction after the failure")]
        if len(rl.traces) > 5:
            curves.append((rl.traces[5], "--", "5th interaction after the failure"))
        draw(1, curves, "Figure 5.11: reinforcement")
    hy = by.get("hybrid")
    if hy is not None and hy.traces and len(hy.traces) > 1 and sup is not None and sup.traces and len(sup.traces) > 1:
        curves = [(hy.traces[1], "-", "hybrid"), (sup.traces[1], "--", "supervised")]
        draw(2, curves, "Figure 5.12: 1st after the failure")
    for col in range(3):
        trace_panels([axes[row][col] for row in range(3)], [], None)
    fig.tight_layout()
    return fig


TRACE_PANELS = (("slip_mm_s", "(a) slip (mm/s)"), ("voltage_v", "(b) voltage (V)"), ("force_mn", "(c) force (mN)"))
"""Figures 5.10-5.12's panels: measured slip, applied voltage, measured force"""


def trace_panels(axes: Sequence[Any], curves: Sequence[tuple[dict[str, Any], str, str]], title: str | None) -> None:
    """Draw interaction traces (``t_s`` and the :data:`TRACE_PANELS` keys) as (data, line style, label) on
    three axes, black lines as the chapter's; label the axes (no curves: labels only)."""
    for data, style, label in curves:
        for ax, (k, _) in zip(axes, TRACE_PANELS, strict=True):
            ax.plot(data["t_s"], data[k], style, color="k", lw=1.0, label=label)
    if title is not None:
        axes[0].set_title(title)
    if curves:
        axes[0].legend(fontsize=8)
    for ax, (_, label) in zip(axes, TRACE_PANELS, strict=True):
        ax.set_ylabel(label)
        ax.grid(alpha=0.3)
    axes[-1].set_xlabel("time in the interaction (s)")
