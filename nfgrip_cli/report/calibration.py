"""Rendering a calibration (:mod:`nfgrip_cli.experiments.calibration`): console tables, CSV, the region figure."""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np
from rich.console import Console
from rich.table import Table

from ..errors import InputError
from ..experiments.calibration import Calibration, Interval, Parameter, parameter_margins, suggest_centre, summary_rows
from ..tabular import fmt_float, to_csv
from .plots import _pyplot

COLOURS = ("tab:red", "tab:blue", "tab:orange", "tab:purple", "tab:brown", "tab:pink")


def fmt_value(p: Parameter, v: float) -> str:
    if not math.isfinite(v):
        return "-"
    return f"{v * 1000:.3g} ms" if p.unit == "s" else f"{v:.3g}{(' ' + p.unit) if p.unit else ''}"


def fmt_interval(p: Parameter, iv: Interval) -> str:
    if not math.isfinite(iv.margin) and iv.margin < 0:
        return "nowhere on the sweep"
    lo = ("≤ " if iv.open_low else "") + fmt_value(p, iv.low)
    hi = ("≥ " if iv.open_high else "") + fmt_value(p, iv.high)
    return f"{lo} … {hi}"


def fmt_margin(m: float) -> str:
    return "fails everywhere" if m == -math.inf else f"{m * 100:+.0f} %"


def print_calibration(console: Console, cal: Calibration) -> None:
    """One table per constraint (and one for all together): where it holds along each parameter."""
    margins = parameter_margins(cal)
    ci = cal.centre_index
    entries: list[tuple[str, str, bool, float]] = [
        (c.name, c.rule, bool(cal.ok[k, ci]), float(cal.margin[k, ci])) for k, c in enumerate(cal.constraints)
    ]
    entries.append(("all", "every constraint above", bool(cal.ok[:, ci].all()), float(cal.margin[:, ci].min())))
    for name, rule, holds, cm in entries:
        verdict = "[green]holds[/green]" if holds else "[red]fails[/red]"
        t = Table(
            "parameter",
            "shipped",
            "holds for (sweep, others at shipped)",
            "levels",
            "margin",
            title=f"{name}: {rule}\nat the shipped point: {verdict}, constraint margin {cm:+.3f}",
            title_justify="left",
        )
        for i, p in enumerate(cal.params):
            iv = margins[name][i]
            t.add_row(
                p.name,
                fmt_value(p, float(cal.centre[i])),
                fmt_interval(p, iv),
                "".join("#" if o else "." for o in iv.levels_ok),
                fmt_margin(iv.margin),
            )
        console.print(t)
    sug = suggest_centre(cal)
    anywhere = bool(np.logical_and.reduce(cal.ok, axis=0).any())
    console.print(
        (
            "centre of the region where all hold (one parameter at a time): "
            if anywhere
            else "no point of the sweeps satisfies every constraint; the levels satisfying the most: "
        )
        + ", ".join(f"{p.name} {fmt_value(p, float(v))}" for p, v in zip(cal.params, sug, strict=True))
    )
    console.print(
        f"margin = distance from the shipped value to the nearer edge, % of the swept range on the parameter's "
        f"scale; {cal.runs} simulator runs over {len(cal.points)} parameter points"
    )


def margins_csv(cal: Calibration) -> str:
    rows = summary_rows(cal)
    header = [
        "constraint",
        "holds_at_shipped",
        "constraint_margin",
        "parameter",
        "unit",
        "shipped",
        "holds_from",
        "holds_to",
        "open_below",
        "open_above",
        "parameter_margin_fraction",
        "levels_ok",
    ]
    body = [
        [
            r["constraint"],
            r["holds_at_centre"],
            fmt_float(r["constraint_margin"]),
            r["parameter"],
            r["unit"] or "-",
            fmt_float(r["centre"]),
            fmt_float(r["low"]),
            fmt_float(r["high"]),
            r["open_low"],
            r["open_high"],
            fmt_float(r["parameter_margin"]) if math.isfinite(r["parameter_margin"]) else "-inf",
            "".join("#" if o else "." for o in r["levels_ok"]),
        ]
        for r in rows
    ]
    return to_csv(header, body)


def _ticks(p: Parameter) -> tuple[list[float], list[str]]:
    us = [0.0, 0.5, 1.0]
    return us, [fmt_value(p, float(p.from_unit(u))).replace(" ", "\u2009") for u in us]


def _label(p: Parameter) -> str:
    return p.name + (f" ({p.unit})" if p.unit else "")


def plot_pair(ax: Any, cal: Calibration, i: int, j: int) -> Any:
    """Parameter ``i`` (x) against ``j`` (y), the others at the shipped point: cells shaded by how many
    constraints hold (green: all), each constraint's boundary a coloured contour, the shipped point a star."""
    g = cal.grid(i, j)
    idx = g.index if g.i == i else g.index.T  # (levels of i, levels of j)
    pi, pj = cal.params[i], cal.params[j]
    ux = pi.to_unit(cal.points[idx[:, 0], i])
    uy = pj.to_unit(cal.points[idx[0, :], j])
    ok = cal.ok[:, idx]  # (C, Li, Lj)
    count = ok.sum(axis=0).T  # (Lj, Li) for pcolormesh
    n = len(cal.constraints)
    colours = np.ones((count.shape[0], count.shape[1], 3))
    shade = 1.0 - 0.45 * count / n
    colours *= shade[..., None]
    every = count == n
    colours[every] = (0.55, 0.85, 0.55)
    ax.pcolormesh(ux, uy, colours, shading="nearest")
    for k in range(n):
        field = ok[k].T.astype(float)
        if 0.0 < field.mean() < 1.0:
            ax.contour(ux, uy, field, levels=[0.5], colors=[COLOURS[k % len(COLOURS)]], linewidths=1.2)
    ax.plot(pi.to_unit(cal.centre[i]), pj.to_unit(cal.centre[j]), marker="*", color="k", ms=9, ls="none")
    ax.set_xlim(-0.05, 1.05)
    ax.set_ylim(-0.05, 1.05)
    return ax.figure


def plot_region(cal: Calibration, axes: Sequence[Sequence[Any]] | None = None) -> Any:
    """One panel per pair of parameters (lower triangle), with a legend in the free corner."""
    plt = _pyplot()
    n = len(cal.params)
    if n < 2 or not any(s.j is not None for s in cal.slices):
        raise InputError("the region figure needs the pair grids (a calibration of >= 2 parameters with pairs)")
    if axes is None:
        fig, made = plt.subplots(n - 1, n - 1, figsize=(2.1 * (n - 1) + 1, 2.1 * (n - 1) + 0.5), squeeze=False)
        axes = made
    fig = axes[0][0].figure
    for r in range(n - 1):
        for c in range(n - 1):
            ax = axes[r][c]
            i, j = c, r + 1
            if i >= j:
                ax.set_axis_off()
                continue
            plot_pair(ax, cal, i, j)
            xt, xl = _ticks(cal.params[i])
            yt, yl = _ticks(cal.params[j])
            ax.set_xticks(xt, xl if r == n - 2 else [""] * 3, fontsize=7)
            ax.set_yticks(yt, yl if c == 0 else [""] * 3, fontsize=7)
            if r == n - 2:
                ax.set_xlabel(_label(cal.params[i]), fontsize=8)
            if c == 0:
                ax.set_ylabel(_label(cal.params[j]), fontsize=8)
    from matplotlib.lines import Line2D
    from matplotlib.patches import Patch

    handles: list[Any] = [
        Line2D([], [], color=COLOURS[k % len(COLOURS)], lw=1.5, label=f"edge of {c.name}")
        for k, c in enumerate(cal.constraints)
    ]
    handles += [
        Patch(facecolor=(0.55, 0.85, 0.55), label="all constraints hold"),
        Patch(facecolor=(0.55, 0.55, 0.55), label="darker: more constraints hold"),
        Line2D([], [], marker="*", color="k", ls="none", ms=9, label="shipped point"),
    ]
    fig.legend(handles=handles, loc="upper right", fontsize=9, frameon=False, bbox_to_anchor=(0.98, 0.98))
    fig.suptitle(
        f"nfgrip calibrate: each pair of parameters, the others at the shipped point ({cal.levels} levels)",
        fontsize=10,
        x=0.02,
        ha="left",
    )
    fig.tight_layout(rect=(0, 0, 1, 0.97))
    return fig
