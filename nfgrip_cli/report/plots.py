"""Plots of simulation results: the chapter's four panels (slip, voltage, force, acceleration).

Every function draws on the matplotlib ``Axes`` it is given (or makes a figure) and returns the figure,
so a report can compose panels (as python-control's ``time_response_plot(..., ax=)``). matplotlib comes
from the ``plot`` extra; without it, a clear message says what to install.
"""

from __future__ import annotations

import io
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from ..errors import InputError
from ..sim.results import SimResult
from ..sim.signals import SIGNALS

STYLES = ("-", "--", ":", "-.")
PANELS = ("slip_true_mm_s", "voltage_v", "force_true_mn", "accel_m_s2")
"""the chapter's panels (a)-(d) of Figures 5.10-5.12, 5.16, 5.20, 5.23"""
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
    s = SIGNALS[attr]
    unit = s.unit.replace("^2", "²")
    return f"{f'({letter}) ' if letter else ''}{s.label} ({unit})"


def plot_panels(results: Sequence[SimResult], axes: Sequence[Any] | None = None, run: int = 0) -> Any:
    """Draw run ``run`` of each result on the four panels ``axes`` (made if None); returns the figure.

    One line style per result (solid, dashed, dotted, dash-dot), labelled with the rule base.
    """
    plt = _pyplot()
    if axes is None:
        fig, made = plt.subplots(4, 1, figsize=(6.5, 9), sharex=True)
        axes = list(made)
    fig = axes[0].figure
    for n, r in enumerate(results):
        tr = r.trace
        if tr is None:
            raise InputError(f"{r.rulebase} on {r.scenario}: no trace was kept to plot")
        style = STYLES[n % len(STYLES)]
        for ax, attr in zip(axes, PANELS, strict=True):
            ax.plot(tr.t_s, getattr(tr, attr)[run], style, color="k", lw=1.0, label=r.rulebase)
    for ax, attr, letter in zip(axes, PANELS, "abcd", strict=True):
        ax.set_ylabel(panel_label(attr, letter))
        ax.grid(alpha=0.3)
    axes[-1].set_xlabel("time (s)")
    axes[0].legend(fontsize=8)
    return fig


def plot_results(results: Sequence[SimResult]) -> Any:
    """A figure with one column of four panels per scenario, one line style per rule base."""
    plt = _pyplot()
    scenarios = list(dict.fromkeys(r.scenario for r in results))
    fig, axes = plt.subplots(4, len(scenarios), figsize=(6.5 * len(scenarios), 9), sharex="col", squeeze=False)
    for j, scen in enumerate(scenarios):
        plot_panels([r for r in results if r.scenario == scen], [axes[i][j] for i in range(4)])
        axes[0][j].set_title(scen)
    fig.tight_layout()
    return fig


def figure_bytes(fig: Any, fmt: str = "png") -> bytes:
    """The figure rendered (``png``, ``svg`` or ``pdf``) without a timestamp, then closed."""
    plt = _pyplot()
    buf = io.BytesIO()
    fig.savefig(buf, format=fmt, dpi=90, metadata=_METADATA[fmt])
    plt.close(fig)
    return buf.getvalue()
