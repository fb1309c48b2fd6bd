"""The slip-vs-acceleration figure of claims 4-6 (``thresholds-<experiment>.png``): for each mass of the
``thresholds:`` grid, each run's median acceleration-phase slip over the block heights with its
percentile-bootstrap 95 % band, and its slip threshold a* (median, with its interval shaded on the axis).

Rendering only: the numbers are :func:`nfgrip_cli.repro.results.threshold_curves`'s.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

from ..repro.claims import CLAIMS

_COLOURS = ("tab:blue", "tab:orange", "tab:green", "tab:red")


def threshold_figure(name: str, claims: Sequence[tuple[str, dict[str, Any]]]) -> Any:
    """One row of panels per claim, one panel per mass."""
    from .plots import _pyplot

    plt = _pyplot()
    masses = list(next(iter(claims[0][1].values()))["masses"])
    rows, cols = len(claims), len(masses)
    fig, axes = plt.subplots(rows, cols, figsize=(3.0 * cols, 3.0 * rows + 0.6), sharex=True, squeeze=False)
    for r, (claim, runs) in enumerate(claims):
        for c, mass in enumerate(masses):
            ax = axes[r][c]
            for k, (rid, cur) in enumerate(runs.items()):
                m = cur["masses"][mass]
                h = cur["heights_m_s2"]
                col = _COLOURS[k % len(_COLOURS)]
                ax.plot(h, m["slip_mm"], "-o", ms=2.5, color=col, label=rid)
                ax.fill_between(h, m["slip_mm_lo"], m["slip_mm_hi"], color=col, alpha=0.25, lw=0)
                a, lo, hi = m["a_star_m_s2"]
                top = m["a_star_censored_above_m_s2"]
                if a <= top:
                    ax.axvline(a, color=col, ls="--", lw=1)
                    ax.axvspan(lo, min(hi, top), ymin=0.0, ymax=0.04, color=col, alpha=0.5)
                    ax.annotate(
                        f"a* {a:g}",
                        (a, 1.0),
                        xycoords=("data", "axes fraction"),
                        color=col,
                        fontsize=7,
                        ha="left",
                        va="top",
                        xytext=(2, -2 - 9 * k),
                        textcoords="offset points",
                    )
                else:
                    ax.annotate(
                        f"a* > {top:g}",
                        (1.0, 1.0),
                        xycoords="axes fraction",
                        color=col,
                        fontsize=7,
                        ha="right",
                        va="top",
                        xytext=(-2, -2 - 9 * k),
                        textcoords="offset points",
                    )
            thr = next(iter(runs.values()))["slip_threshold_mm"]
            ax.axhline(thr, color="grey", lw=0.6, ls=":")
            ax.set_title(f"claim {claim}, {mass}", fontsize=9)
            if c == 0:
                ax.set_ylabel("true slip (mm), acceleration phase")
            if r == rows - 1:
                ax.set_xlabel("block height |a| (m/s$^2$)")
            if c == cols - 1:
                ax.legend(fontsize=7, loc="lower right")
    fig.suptitle(
        f"{name}: slip vs the arm's acceleration (median over seeds, 95 % bootstrap band; dashed: a*, the "
        "smallest height slipping >= 1 mm)\n" + "; ".join(f"claim {k}: {CLAIMS[k]}" for k, _ in claims),
        fontsize=8,
    )
    fig.tight_layout()
    return fig
