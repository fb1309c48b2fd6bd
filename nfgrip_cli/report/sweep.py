"""Rendering of sweep results: the tidy CSV and heat maps (or curves) of a metric over the parameters.

The CSV has one row per run: the parameters (columns named by their paths, in the file's order),
``controller``, ``seed``, then the metrics in the file's order; rows are in product order of the
parameters (the first slowest), then controllers in the file's order, then seeds. Numbers are written
in their shortest round-trip form, booleans as ``true``/``false``, a missing value (a time for an event
that did not happen, a force with no contact) as an empty cell: the same file and seed give the same
bytes.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from ..experiments.sweep import SweepPlan, SweepResult, metric_means, sweep_header, sweep_rows
from ..sim.results import metric_label
from ..tabular import fmt_float, to_csv


def _cell(v: Any) -> str:
    if v is None:
        return ""
    if isinstance(v, bool | np.bool_):
        return "true" if v else "false"
    if isinstance(v, int | np.integer):
        return str(int(v))
    if isinstance(v, float | np.floating):
        return fmt_float(float(v))
    return str(v)


def sweep_csv(result: SweepResult) -> str:
    return to_csv(sweep_header(result.plan), [[_cell(v) for v in row] for row in sweep_rows(result)])


def plottable(plan: SweepPlan) -> list[str]:
    """The metrics that have a mean (everything but ``outcome``, a word)."""
    return [m for m in plan.metrics if m != "outcome"]


def _value_text(v: float) -> str:
    return f"{v:g}"


def plot_sweep_metric(result: SweepResult, metric: str, axes: Sequence[Any] | None = None) -> Any:
    """The metric's mean over seeds: a heat map over two parameters, or curves over one; returns the figure.

    Two parameters: one panel per controller (the first parameter across, the second up), one colour
    scale shared by the panels; cells are labelled with their values when there are at most 144. One
    parameter: one line per controller.
    """
    from .plots import STYLES, _pyplot
    from .rulebase_plots import literal

    plt = _pyplot()
    plan = result.plan
    means = metric_means(result, metric)
    label = metric_label(metric)
    is_fraction = metric in ("held", "dropped", "crushed")
    what = f"{label} — {'fraction of runs' if is_fraction else 'mean'} over {len(plan.seeds)} seed(s)"
    ctrls = list(plan.controllers)
    if len(plan.parameters) == 1:
        if axes is None:
            fig, ax = plt.subplots(figsize=(6.5, 4))
        else:
            ax = axes[0]
            fig = ax.figure
        xs = plan.values(0)
        for n, c in enumerate(ctrls):
            ax.plot(xs, means[c], STYLES[n % len(STYLES)], marker="o", color="k", lw=1.0, label=literal(c))
        ax.set_xlabel(plan.parameters[0])
        ax.set_ylabel(label)
        ax.set_title(literal(f"{plan.name}: {what}"), fontsize=9)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
        return fig
    if len(plan.parameters) != 2:
        raise ValueError("a sweep plot needs one or two varied parameters")
    xs, ys = plan.values(0), plan.values(1)
    if axes is None:
        fig, made = plt.subplots(
            1, len(ctrls), figsize=(4.6 * len(ctrls) + 1.2, 4.4), squeeze=False, layout="constrained"
        )
        axes = list(made[0])
    fig = axes[0].figure
    stack = np.stack([means[c] for c in ctrls])
    finite = stack[np.isfinite(stack)]
    vmin, vmax = (float(finite.min()), float(finite.max())) if finite.size else (0.0, 1.0)
    if vmin == vmax:
        vmin, vmax = vmin - 0.5, vmax + 0.5
    image = None
    for n, (ax, c) in enumerate(zip(axes, ctrls, strict=True)):
        z = means[c].T  # rows: the second parameter (up), columns: the first (across)
        image = ax.imshow(z, origin="lower", aspect="auto", cmap="viridis", vmin=vmin, vmax=vmax)
        ax.set_xticks(range(len(xs)), [_value_text(v) for v in xs], rotation=45 if len(xs) > 8 else 0)
        ax.set_yticks(range(len(ys)), [_value_text(v) for v in ys])
        ax.set_xlabel(plan.parameters[0])
        if n == 0:
            ax.set_ylabel(plan.parameters[1])
        ax.set_title(literal(c), fontsize=9)
        if z.size <= 144:
            mid = (vmin + vmax) / 2
            for (r, k), v in np.ndenumerate(z):
                text = "–" if not np.isfinite(v) else f"{v:.3g}"
                ax.text(k, r, text, ha="center", va="center", fontsize=7, color="k" if v > mid else "w")
    fig.colorbar(image, ax=list(axes), label=label)
    fig.suptitle(literal(f"{plan.name}: {what}"), fontsize=9)
    return fig
