"""Looking at a controller: its output over two inputs (like MATLAB's ``gensurf``) and its sets (``plotmf``).

Both functions draw on the ``Axes`` they are given (or make a figure) and return the figure. Axis
labels carry the variables' names and units; text from the rule base is shown literally (a ``$`` does
not start matplotlib's mathtext).

The surface is drawn as a filled contour map with a colour bar rather than a 3-D surface: every value
can be read off against the colour bar, no part of the surface hides behind another (the rule tables'
surfaces have steep cliffs at the corners), the set peaks (where each rule is the only one firing) are
marked on the axes, and the figure reads the same in a vector format and on paper. A one-input rule
base (Table 5.5) gives a curve.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from ..errors import InputError
from ..fuzzy import FuzzyNetwork, Partition

GRID_POINTS = 121
"""points per input axis of a surface (the sets' peaks on evenly spaced inputs fall on grid points)"""


def literal(text: str) -> str:
    """``text`` shown as it is by matplotlib (a ``$`` would start mathtext)."""
    return text.replace("$", r"\$")


def unit_text(unit: str) -> str:
    return unit.replace("^2", "²").replace("^3", "³")


def axis_label(name: str, unit: str) -> str:
    return literal(f"{name} ({unit_text(unit)})" if unit else name)


def _peaks(p: Partition) -> np.ndarray:
    return np.asarray(p.lo + p.points[:, 1] * (p.hi - p.lo))


def _set_names(ax: Any, p: Partition, axis: str) -> None:
    """The sets' names at their peaks, on the opposite side of the axis (top or right)."""
    side = ax.secondary_xaxis("top") if axis == "x" else ax.secondary_yaxis("right")
    ticks = side.set_xticks if axis == "x" else side.set_yticks
    ticks(_peaks(p), [literal(n) for n in p.names])
    side.tick_params(labelsize=7, colors="0.35", length=2)


def surface_inputs(
    net: FuzzyNetwork, x: str | None, y: str | None, at: Mapping[str, float]
) -> tuple[str, str | None, dict[str, float]]:
    """Check and complete the choice of axes and fixed values: (x, y or None, fixed values of the others).

    Defaults: the first two inputs across and up; every other input at the middle of its range.
    """
    names = list(net.input_names)
    for opt, v in (("--x", x), ("--y", y)):
        if v is not None and v not in names:
            raise InputError(f"{opt} {v}: not an input of the rule base (inputs: {', '.join(names)})")
    if x is not None and x == y:
        raise InputError(f"--x and --y are both {x}: choose two different inputs")
    if len(names) == 1:
        if y is not None:
            raise InputError(f"--y {y}: the rule base has one input ({names[0]}); its surface is a curve")
        x = names[0]
    else:
        rest = [n for n in names if n not in (x, y)]
        x = x if x is not None else rest.pop(0)
        y = y if y is not None else rest.pop(0)
    for k in at:
        if k not in names:
            raise InputError(f"--at {k}=...: not an input of the rule base (inputs: {', '.join(names)})")
        if k in (x, y):
            raise InputError(f"--at {k}=...: {k} is an axis of the plot; fix only the other inputs")
    fixed: dict[str, float] = {}
    for p in net.inputs:
        if p.name in (x, y):
            continue
        fixed[p.name] = float(at[p.name]) if p.name in at else (p.lo + p.hi) / 2
    return x, y, fixed


def plot_surface(
    net: FuzzyNetwork,
    title: str,
    x: str | None = None,
    y: str | None = None,
    at: Mapping[str, float] | None = None,
    ax: Any = None,
) -> Any:
    """The output over inputs ``x`` (across) and ``y`` (up), the others fixed (``at``); returns the figure."""
    from .plots import _pyplot

    plt = _pyplot()
    xname, yname, fixed = surface_inputs(net, x, y, at or {})
    parts = {p.name: p for p in net.inputs}
    if ax is None:
        fig, ax = plt.subplots(figsize=(6.4, 4.8) if yname is not None else (6.4, 4.0))
    fig = ax.figure
    px = parts[xname]
    xs = np.linspace(px.lo, px.hi, GRID_POINTS)
    fixed_text = ", ".join(f"{k} = {v:g} {unit_text(parts[k].unit)}".rstrip() for k, v in fixed.items())
    out_label = axis_label(net.output_name, net.output_unit)
    if yname is None:
        X = {xname: xs, **{k: np.full_like(xs, v) for k, v in fixed.items()}}
        ax.plot(xs, net.forward(X), color="k", lw=1.2)
        for peak in _peaks(px):
            ax.axvline(peak, color="0.6", lw=0.6, ls=":")
        _set_names(ax, px, "x")
        ax.set_xlabel(axis_label(px.name, px.unit))
        ax.set_ylabel(out_label)
        ax.grid(alpha=0.3, axis="y")
    else:
        from matplotlib.ticker import MaxNLocator

        py = parts[yname]
        ys = np.linspace(py.lo, py.hi, GRID_POINTS)
        gx, gy = np.meshgrid(xs, ys)
        X = {xname: gx.ravel(), yname: gy.ravel(), **{k: np.full(gx.size, v) for k, v in fixed.items()}}
        z = net.forward(X).reshape(gx.shape)
        lo, hi = float(z.min()), float(z.max())
        levels = np.linspace(lo, hi, 21) if hi > lo else np.array([lo - 0.5, lo + 0.5])
        filled = ax.contourf(gx, gy, z, levels=levels, cmap="viridis")
        if hi > lo:
            ax.contour(gx, gy, z, levels=levels[::4], colors="k", linewidths=0.4, alpha=0.6)
        fig.colorbar(filled, ax=ax, label=out_label, ticks=MaxNLocator(8), pad=0.1)
        for peak in _peaks(px):
            ax.axvline(peak, color="w", lw=0.5, ls=":", alpha=0.7)
        for peak in _peaks(py):
            ax.axhline(peak, color="w", lw=0.5, ls=":", alpha=0.7)
        _set_names(ax, px, "x")
        _set_names(ax, py, "y")
        ax.set_xlabel(axis_label(px.name, px.unit))
        ax.set_ylabel(axis_label(py.name, py.unit))
    ax.set_title(literal(title + (f" ({fixed_text})" if fixed_text else "")), fontsize=9, pad=14)
    return fig


def plot_sets(net: FuzzyNetwork, title: str, axes: Sequence[Any] | None = None) -> Any:
    """Each input's sets (membership over the input's range) and the output's sets (stems); returns the figure.

    Output sets are stems at their centres, as tall as their widths (the set's area in centre of sums;
    1 when the file gives none), each labelled with its name.
    """
    from .plots import _pyplot

    plt = _pyplot()
    n = net.n_inputs + 1
    if axes is None:
        fig, made = plt.subplots(n, 1, figsize=(6.4, 1.9 * n + 0.6), squeeze=False)
        axes = [a[0] for a in made]
    fig = axes[0].figure
    for ax, p in zip(axes, net.inputs, strict=False):
        xs = np.linspace(p.lo, p.hi, 801)
        xs = np.union1d(xs, np.clip(p.lo + p.points.ravel() * (p.hi - p.lo), p.lo, p.hi))  # corners exact
        mu = p.grades(xs)
        for j, name in enumerate(p.names):
            ax.plot(xs, mu[:, j], color="k", lw=1.0)
            peak = float(np.clip(p.lo + p.points[j, 1] * (p.hi - p.lo), p.lo, p.hi))
            ax.annotate(literal(name), (peak, 1.02), ha="center", va="bottom", fontsize=8)
        ax.set_xlim(p.lo, p.hi)
        ax.set_ylim(0, 1.2)
        ax.set_yticks([0, 0.5, 1])
        ax.set_xlabel(axis_label(p.name, p.unit))
        ax.set_ylabel("membership")
        ax.grid(alpha=0.3)
    ax = axes[net.n_inputs]
    centres = np.asarray(net.centres, dtype=float)
    widths = np.asarray(net.areas, dtype=float)
    ax.stem(centres, widths, linefmt="k-", markerfmt="ko", basefmt="k-")
    for c, w, name in zip(centres, widths, net.output_names, strict=True):
        ax.annotate(literal(name), (c, w), textcoords="offset points", xytext=(0, 4), ha="center", fontsize=8)
    span = float(centres.max() - centres.min()) or 1.0
    ax.set_xlim(centres.min() - 0.08 * span, centres.max() + 0.08 * span)
    ax.set_ylim(0, float(widths.max()) * 1.3)
    ax.set_xlabel(axis_label(net.output_name, net.output_unit) + " — output set centres")
    ax.set_ylabel("width")
    ax.grid(alpha=0.3)
    axes[0].set_title(literal(title), fontsize=9)
    fig.tight_layout()
    return fig
