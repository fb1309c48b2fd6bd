"""Plots of simulation results: the chapter's four panels (slip, voltage, force, acceleration).

Every function draws on the matplotlib ``Axes`` it is given (or makes a figure) and returns the figure,
so a report can compose panels (as python-control's ``time_response_plot(..., ax=)``). matplotlib comes
from the ``plot`` extra; without it, a clear message says what to install.

What every figure follows (the drawing helpers here): many runs are drawn as their **median** over the
runs with the **interquartile range** as a band (:func:`band`); one run as its line; every axis names
whether its signal is *true* (the plant's) or *measured* (a sensor's reading) and its unit (the labels of
:data:`~nfgrip_cli.sim.signals.SIGNALS`); sensor faults are dashed vertical lines and drops are marked
(:func:`mark_fault`, :func:`mark_drops`); slip is drawn as the true slip distance (mm), what the
acceleration claims measure.
"""

from __future__ import annotations

import io
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import InputError
from ..sim.results import SimResult
from ..sim.signals import SIGNALS

STYLES = ("-", "--", ":", "-.")
COLOURS = ("#1f4e9c", "#c0392b", "#218c4a", "#8e44ad", "#b9770e", "#17a2b8")
"""one colour per controller or curve (dark enough for print; the line style differs too)"""
PANELS = ("slip_path_mm", "voltage_v", "force_true_mn", "accel_m_s2")
"""the chapter's panels (a)-(d) of Figures 5.16, 5.20, 5.23 and ``simulate --plot``: true slip distance,
applied voltage, true grip force, true arm acceleration"""
FORMATS = {".png": "png", ".svg": "svg", ".pdf": "pdf"}
# no timestamps or version strings in the file: the same results give the same bytes
_METADATA: dict[str, dict[str, None]] = {
    "png": {"Software": None},
    "svg": {"Date": None, "Creator": None},
    "pdf": {"CreationDate": None, "Creator": None, "Producer": None},
}


def plot_format(path: str | Path, option: str = "--plot") -> str:
    """The format a file name's suffix names (png, svg or pdf); anything else is refused."""
    fmt = FORMATS.get(Path(path).suffix.lower())
    if fmt is None:
        raise InputError(f"{option} {path}: name the format with the suffix: {', '.join(FORMATS)}")
    return fmt


def _pyplot() -> Any:
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        raise InputError("plotting needs matplotlib: pip install 'nfgrip[plot]' (or pip install matplotlib)") from None
    return plt


def panel_label(attr: str, letter: str = "") -> str:
    """``(a) true slip distance (mm)``: the signal's label (true or measured) and its unit."""
    s = SIGNALS[attr]
    unit = s.unit.replace("^2", "²")
    return f"{f'({letter}) ' if letter else ''}{s.label} ({unit})"


def band(ax: Any, t: Any, Y: Any, colour: str, style: str = "-", label: str = "", lw: float = 1.3) -> None:
    """``Y`` ``(runs, T)`` (or ``(T,)``) over ``t``: one run as its line, many as the median with the
    interquartile range shaded."""
    Y = np.atleast_2d(np.asarray(Y, dtype=float))
    if Y.shape[0] == 1:
        ax.plot(t, Y[0], style, color=colour, lw=lw, label=label)
        return
    q1, med, q3 = np.percentile(Y, [25, 50, 75], axis=0)
    ax.fill_between(t, q1, q3, color=colour, alpha=0.18, lw=0)
    ax.plot(t, med, style, color=colour, lw=lw, label=label)


def spread_text(n: int) -> str:
    """What a band means, for a title: ``median of 4 runs, band: interquartile range``."""
    return f"median of {n} runs, band: interquartile range" if n > 1 else "one run"


def mark_fault(axes: Sequence[Any], start_s: float, text: str) -> None:
    """A sensor fault's start: a dashed grey line on every panel, ``text`` on the first (left of the line
    in the right half of the panel, so that it is not cut off)."""
    for ax in axes:
        ax.axvline(start_s, color="0.4", ls=(0, (4, 3)), lw=0.9)
    top = axes[0]
    lo, hi = top.get_xlim()
    right = start_s > (lo + hi) / 2
    top.annotate(
        text,
        xy=(start_s, 0.5),
        xycoords=("data", "axes fraction"),
        xytext=(-3 if right else 3, 0),
        textcoords="offset points",
        ha="right" if right else "left",
        va="center",
        fontsize=7,
        color="0.25",
        bbox={"boxstyle": "round,pad=0.2", "fc": "white", "ec": "none", "alpha": 0.8},
    )


def legend_below(fig: Any, axes: Sequence[Any], ncol: int = 1) -> None:
    """One legend of every labelled line of ``axes`` (each label once) below the panels, the titles
    wrapped to the figure's width; then the layout (room left for the legend)."""
    import textwrap

    seen: dict[str, Any] = {}
    for ax in axes:
        for h, label in zip(*ax.get_legend_handles_labels(), strict=True):
            if label and not label.startswith("_"):
                seen.setdefault(label, h)
        title = ax.get_title()
        if title:
            width = int(fig.get_figwidth() * 14)
            ax.set_title("\n".join(textwrap.fill(line, width) for line in title.split("\n")), fontsize=9)
    labels = [textwrap.fill(label, 100, subsequent_indent="  ") for label in seen]
    lines = sum(label.count("\n") + 1 for label in labels)
    if seen:
        fig.legend(list(seen.values()), labels, loc="lower center", fontsize=7, ncol=ncol, frameon=False)
    bottom = min(0.4, (lines * 11 + 8) / (fig.get_figheight() * 72)) if seen else 0.0
    fig.tight_layout(rect=(0, bottom, 1, 1))


def mark_drops(ax: Any, times: Any, colour: str, what: str = "drop", of: int | None = None, count: bool = True) -> None:
    """Each finite time in ``times`` as a marker at the panel's top (one legend entry: how many, ``of``
    how many runs, unless ``count`` is False: ``what`` says it)."""
    t = np.asarray(times, dtype=float).ravel()
    t = t[np.isfinite(t)]
    if t.size == 0:
        return
    n = "" if not count else f" ({t.size} of {of})" if of is not None else f" ({t.size})"
    ax.plot(
        t,
        np.full(t.size, 0.97),
        "v",
        color=colour,
        ms=5,
        transform=ax.get_xaxis_transform(),
        clip_on=False,
        label=f"{what}{n}",
        ls="none",
    )


def plot_panels(
    results: Sequence[SimResult],
    axes: Sequence[Any] | None = None,
    faults: Sequence[Any] = (),
    references: Sequence[SimResult] = (),
    legend: bool = True,
) -> Any:
    """Each result's runs on the four panels ``axes`` (made if None; :data:`PANELS`): the median over its
    runs with the interquartile band, one colour and line style per result; its drops marked; each fault of
    ``faults`` (``Fault`` objects) a dashed line; ``references`` (the printed start controllers) as thin
    dotted lines of their result's colour. Returns the figure."""
    plt = _pyplot()
    if axes is None:
        fig, made = plt.subplots(4, 1, figsize=(6.5, 9), sharex=True)
        axes = list(made)
    fig = axes[0].figure
    for n, r in enumerate(results):
        tr = r.trace
        if tr is None:
            raise InputError(f"{r.rulebase} on {r.scenario}: no trace was kept to plot")
        colour, style = COLOURS[n % len(COLOURS)], STYLES[n % len(STYLES)]
        for ax, attr in zip(axes, PANELS, strict=True):
            band(ax, tr.t_s, getattr(tr, attr), colour, style, r.rulebase)
        mark_drops(axes[0], tr.dropped_at_s, colour, f"drop: {short_name(r.rulebase)}", of=tr.batch)
    for n, ref in enumerate(references):
        if ref.trace is None:
            continue
        for ax, attr in zip(axes, PANELS, strict=True):
            band(ax, ref.trace.t_s, getattr(ref.trace, attr), COLOURS[n % len(COLOURS)], ":", ref.rulebase, lw=0.9)
    for f in faults:
        if f.start_s > 0:
            mark_fault(list(axes), float(f.start_s), fault_text(f))
    for ax, attr, letter in zip(axes, PANELS, "abcd", strict=True):
        ax.set_ylabel(panel_label(attr, letter), fontsize=9)
        ax.grid(alpha=0.3)
    for ax, attr in zip(axes, PANELS, strict=True):
        lo, hi = ax.get_ylim()
        if hi - lo < 1e-6 * max(1.0, abs(hi)) or (attr == "accel_m_s2" and hi - lo < 0.5):
            ax.set_ylim(lo - 1.0, hi + 1.0)  # a flat signal: an axis of a readable range, not of its noise
    axes[-1].set_xlabel("time (s)")
    if legend:
        axes[0].legend(fontsize=7, loc="upper left")
    return fig


def short_name(label: str) -> str:
    """A run's short name for a legend: its leading tag (``(iii)``) or its first words."""
    first = label.split(" ")[0]
    return first if first.startswith("(") else " ".join(label.split(" ")[:3])


def fault_text(f: Any) -> str:
    """``force sensor fault (gain 3) from 5.5 s``"""
    what = f"{f.kind} {f.value:g}" if f.kind in ("gain", "offset", "stuck", "noise") else f.kind
    return f"{f.sensor} sensor fault ({what}) from {f.start_s:g} s"


def plot_results(results: Sequence[SimResult], faults: Mapping[str, Sequence[Any]] | None = None) -> Any:
    """A figure with one column of four panels per scenario, one colour and line style per rule base;
    ``faults``: each scenario's sensor faults (marked)."""
    plt = _pyplot()
    scenarios = list(dict.fromkeys(r.scenario for r in results))
    fig, axes = plt.subplots(4, len(scenarios), figsize=(6.5 * len(scenarios), 9), sharex="col", squeeze=False)
    for j, scen in enumerate(scenarios):
        group = [r for r in results if r.scenario == scen]
        plot_panels(group, [axes[i][j] for i in range(4)], (faults or {}).get(scen, ()))
        runs = group[0].trace.batch if group[0].trace is not None else 1
        axes[0][j].set_title(f"{scen} ({spread_text(runs)})", fontsize=10)
    fig.tight_layout()
    return fig


def figure_bytes(fig: Any, fmt: str = "png") -> bytes:
    """The figure rendered (``png``, ``svg`` or ``pdf``) without a timestamp, then closed."""
    plt = _pyplot()
    buf = io.BytesIO()
    fig.savefig(buf, format=fmt, dpi=90, metadata=_METADATA[fmt])
    plt.close(fig)
    return buf.getvalue()
