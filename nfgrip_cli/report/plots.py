"""The chapter's four panels (slip, voltage, force, acceleration), like Figures 5.16 and 5.20.

matplotlib comes from the ``plot`` extra; without it, a clear message says what to install.
"""

from __future__ import annotations

import io
from collections.abc import Sequence
from pathlib import Path

from ..errors import InputError
from .simulation import SimResult

STYLES = ("-", "--", ":", "-.")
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


def plot_results(results: Sequence[SimResult], fmt: str = "png") -> bytes:
    """The figure's bytes in ``fmt`` (png, svg, pdf): one column of four panels per scenario, one line
    style per rule base."""
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        raise InputError("--plot needs matplotlib: pip install 'nfgrip[plot]' (or pip install matplotlib)") from None
    scenarios = list(dict.fromkeys(r.scenario for r in results))
    rulebases = list(dict.fromkeys(r.rulebase for r in results))
    fig, axes = plt.subplots(4, len(scenarios), figsize=(6.5 * len(scenarios), 9), sharex="col", squeeze=False)
    panels = (
        ("(a) slip (mm/s)", "slip_true_mm_s"),
        ("(b) voltage (V)", "voltage_v"),
        ("(c) force (mN)", "force_true_mn"),
        ("(d) acceleration (m/s²)", "accel_m_s2"),
    )
    for j, scen in enumerate(scenarios):
        for r in results:
            if r.scenario != scen:
                continue
            style = STYLES[rulebases.index(r.rulebase) % len(STYLES)]
            tr = r.trace
            for i, (_, attr) in enumerate(panels):
                axes[i][j].plot(tr.t_s, getattr(tr, attr)[0], style, color="k", lw=1.0, label=r.rulebase)
        axes[0][j].set_title(scen)
        for i, (label, _) in enumerate(panels):
            axes[i][j].set_ylabel(label)
            axes[i][j].grid(alpha=0.3)
        axes[-1][j].set_xlabel("time (s)")
        axes[0][j].legend(fontsize=8)
    fig.tight_layout()
    buf = io.BytesIO()
    fig.savefig(buf, format=fmt, dpi=90, metadata=_METADATA[fmt])
    plt.close(fig)
    return buf.getvalue()
