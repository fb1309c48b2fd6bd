"""``nfgrip reproduce``'s report, rendered: ``README.md`` (the claims' verdicts, every experiment's numbers,
the tables cell by cell, provenance) and the figures in the chapter's panel layout.

Rendering only: the numbers, ``report.json`` and the data the figures draw come from
:mod:`nfgrip_cli.repro.results`.
"""

from __future__ import annotations

import dataclasses
import platform
from collections.abc import Sequence
from typing import Any

import numpy as np

from .. import __version__
from ..repro.plan import ExperimentPlan, Plan, code_digest
from ..repro.results import TableResult

# ----------------------------------------------------------------------------- figures
ONLINE_FIGURES = ("5.10", "5.11", "5.12")
"""the figures of Section 5.5 (each with a learning curve beside it)"""
_MEASURED_PANELS = (
    ("slip_distance_mm", "(a) measured slip distance (mm)"),
    ("voltage_v", "(b) applied voltage (V)"),
    ("force_mn", "(c) measured force (mN)"),
)
_TRUE_PANELS = (
    ("slip_path_mm", "(a) true slip distance (mm)"),
    ("voltage_v", "(b) applied voltage (V)"),
    ("force_true_mn", "(c) true grip force (mN)"),
)


def online_figure(ep: ExperimentPlan, data: Any) -> Any:
    """Figures 5.10-5.12 (:func:`nfgrip_cli.repro.results.online_figure_data`): every learner's median and
    interquartile band; the fault, the failures and the printed start marked."""
    from .plots import _pyplot, legend_below

    plt = _pyplot()
    fig, made = plt.subplots(3, 1, figsize=(7, 8.5), sharex=True)
    axes = list(made)
    draw_online(axes, data, f"Figure {ep.spec.figure}: {len(ep.seeds)}")
    legend_below(fig, axes)
    return fig


def draw_online(axes: Sequence[Any], data: Any, title: str, width: int = 95) -> None:
    """One of Figures 5.10-5.12 on three axes (``data``: an :class:`~nfgrip_cli.repro.results.OnlineFigure`);
    ``title`` begins the first axis's title (how many seeds follows it), wrapped at ``width`` characters."""
    import textwrap

    from .plots import COLOURS, band, fault_text, mark_drops, mark_fault

    panels = _TRUE_PANELS if data.true_signals else _MEASURED_PANELS
    for n, (curve, style, label) in enumerate(data.curves):
        curve = _with_distance(curve)
        colour = COLOURS[n % len(COLOURS)]
        for ax, (k, _) in zip(axes, panels, strict=True):
            band(ax, curve["t_s"], curve[k], colour, style, label)
        if data.true_signals and "force_measured_mn" in curve and n > 0:
            band(axes[2], curve["t_s"], curve["force_measured_mn"], colour, ":", f"measured force, {label}", lw=1.0)
            axes[2].set_ylabel("(c) true grip force; dotted: measured (mN)", fontsize=9)
    if data.reference is not None:
        ref, style, label = data.reference
        ref = _with_distance(ref)
        for ax, (k, _) in zip(axes, panels, strict=True):
            band(ax, ref["t_s"], ref[k], "0.45", style, label, lw=1.0)
    for n, (label, times, of) in enumerate(data.failures):
        mark_drops(axes[0], times, COLOURS[n % len(COLOURS)], label, of=of if data.true_signals else None)
    throughout = [fault_text(f).split(" from ")[0] for f in data.faults if f.start_s <= 0]
    for f in data.faults:
        if f.start_s > 0:
            mark_fault(axes, float(f.start_s), fault_text(f))
    for ax, (_, label) in zip(axes, panels, strict=True):
        if not ax.get_ylabel():
            ax.set_ylabel(label, fontsize=9)
        ax.grid(alpha=0.3)
    axes[-1].set_xlabel("time in the interaction (s)")
    what = "seeds, re-simulated" if data.true_signals else "learners, while learning"
    title = f"{title} {what} (median, band: interquartile range)"
    if throughout:
        title += f"\n{', '.join(throughout)} throughout the interaction"
    if data.note:
        title += f"\n{data.note}"
    axes[0].set_title("\n".join(textwrap.fill(line, width) for line in title.split("\n")), fontsize=9)


def _with_distance(curve: dict[str, Any]) -> dict[str, Any]:
    """A training trace with its measured slip distance (mm): the slip sensor's reading integrated over
    the interaction (what the slip reward sums)."""
    if "slip_mm_s" not in curve or "slip_distance_mm" in curve:
        return curve
    t = np.asarray(curve["t_s"], dtype=float)
    period = float(t[1] - t[0]) if t.size > 1 else 0.0
    return curve | {"slip_distance_mm": np.cumsum(np.atleast_2d(curve["slip_mm_s"]) * period, axis=-1)}


def section56_figure(ep: ExperimentPlan, data: Any) -> Any:
    """Figures 5.16, 5.20, 5.23 (:func:`nfgrip_cli.repro.results.section56_figure_data`): true slip distance,
    applied voltage, true grip force, true arm acceleration; every learner of each run (median and band),
    each run's printed start (dotted), the acceleration phase shaded."""
    from .plots import _pyplot, legend_below, plot_panels

    plt = _pyplot()
    fig, made = plt.subplots(4, 1, figsize=(7, 11), sharex=True)
    axes = list(made)
    results = []
    for r in data.results:
        a = np.asarray(data.accel_slip[r.rulebase], dtype=float)
        held = int(np.sum(r.metrics.held))
        med = f"{np.nanmedian(a):.1f}" if np.isfinite(a).any() else "n/a"
        label = f"{r.rulebase}: acceleration slip median {med} mm, held {held} of {len(a)}"
        results.append(dataclasses.replace(r, rulebase=label))
    printed = []
    for p in data.printed:
        a = p.metrics.phase_slip_mm.get("acceleration", np.array([np.nan]))
        held_p = "held" if bool(p.metrics.held[0]) else "dropped"
        label = f"{p.rulebase}: acceleration slip {float(a[0]):.1f} mm, {held_p}"
        printed.append(dataclasses.replace(p, rulebase=label))
    plot_panels(results, axes, data.faults, printed, legend=False)
    if data.window is not None:
        for ax in axes:
            ax.axvspan(*data.window, color="0.85", alpha=0.5, lw=0, zorder=0)
    n = max((r.trace.batch for r in data.results if r.trace is not None), default=1)
    axes[0].set_title(
        f"Figure {ep.spec.figure} on '{data.condition}': {n} learners each, greedy (median, band: IQR)\n{data.reason}"
        + ("; shaded: the acceleration phase" if data.window is not None else ""),
        fontsize=9,
    )
    legend_below(fig, axes)
    return fig


def learning_figure(ep: ExperimentPlan, curves: Sequence[tuple[str, Any]], fails_at: int | None) -> Any:
    """Held per interaction of each on-line run with the 95 % interval over the seeds (:func:`draw_learning`)."""
    from .plots import _pyplot

    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(7, 4))
    draw_learning(ax, curves, fails_at, f"Learning curves of {ep.spec.name}")
    fig.tight_layout()
    return fig


def draw_learning(ax: Any, curves: Sequence[tuple[str, Any]], fails_at: int | None, title: str) -> None:
    """Held per interaction (the fraction of seeds, ``held`` ``(interactions, seeds)``) of each run, with
    the 95 % Wilson interval over the seeds as error bars (the runs side by side); the interaction where the
    sensor fails marked."""
    from ..repro.results import wilson
    from .plots import COLOURS, STYLES

    for n, (label, held) in enumerate(curves):
        S = held.shape[1]
        k = held.sum(axis=1)
        x = np.arange(1, held.shape[0] + 1) + 0.08 * (n - (len(curves) - 1) / 2)  # side by side
        lo, hi = wilson(k, S)
        colour = COLOURS[n % len(COLOURS)]
        p = k / S
        ax.errorbar(x, p, yerr=(p - lo, hi - p), fmt="none", ecolor=colour, elinewidth=0.9, capsize=2, alpha=0.7)
        ax.plot(x, p, STYLES[n % len(STYLES)], marker="o", ms=3, color=colour, label=label)
    if fails_at is not None:
        ax.axvline(fails_at, color="0.4", ls=(0, (4, 3)), lw=0.9)
        ax.annotate("force sensor fails", xy=(fails_at, 0.02), xytext=(3, 0), textcoords="offset points", fontsize=7)
    S = curves[0][1].shape[1] if curves else 0
    ax.set_ylim(-0.03, 1.03)
    ax.xaxis.get_major_locator().set_params(integer=True)
    ax.set_xlabel("interaction")
    ax.set_ylabel(f"held through the interaction\n(fraction of {S} seeds)", fontsize=9)
    ax.set_title(f"{title} (bars: 95 % Wilson interval over the seeds)", fontsize=10)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7, loc="lower right")


def figure_names(plan: Plan) -> list[str]:
    """The files :func:`figures` may write (known before the work, so they are checked before it)."""
    names = [f"figure-{ep.spec.figure}.png" for ep in plan.experiments if ep.spec.figure is not None]
    names += [f"learning-{ep.spec.figure}.png" for ep in plan.experiments if ep.spec.figure in ONLINE_FIGURES]
    if plan.calibration is not None and plan.calibration.pairs:
        names.append("calibration-region.png")
    return names


def figures(plan: Plan, payloads: dict[str, Any]) -> dict[str, bytes]:
    """The experiments' figures as PNG bytes, by file name (empty without matplotlib)."""
    from ..errors import InputError
    from ..repro.jobs import calibration_from
    from ..repro.results import calibration_dict, learning_curves, online_figure_data, section56_figure_data
    from .calibration import plot_region
    from .plots import figure_bytes

    try:
        from .plots import _pyplot

        _pyplot()
    except InputError:
        return {}
    out: dict[str, bytes] = {}
    for ep in plan.experiments:
        fid = ep.spec.figure
        if fid is None:
            continue
        if fid in ONLINE_FIGURES:
            fig = online_figure(ep, online_figure_data(plan, ep, payloads))
            curves = learning_curves(ep, payloads)
            if curves:
                src = plan.train[next(iter(ep.runs.values())).train_key].config.source
                fails = getattr(src, "healthy", 0) + 1 if getattr(src, "protocol", "") == "sensor-failure" else None
                out[f"learning-{fid}.png"] = figure_bytes(learning_figure(ep, curves, fails))
        else:
            fig = section56_figure(ep, section56_figure_data(plan, ep, payloads))
        out[f"figure-{fid}.png"] = figure_bytes(fig)
    cal = calibration_dict(plan, payloads)
    if cal is not None and cal["pair_grids"]:
        assert plan.calibration is not None
        out["calibration-region.png"] = figure_bytes(plot_region(calibration_from(payloads[plan.calibration.key])))
    return out


# ----------------------------------------------------------------------------- the README
def _f(x: Any, d: int = 2) -> str:
    if x is None or (isinstance(x, float) and x != x):
        return "n/a"
    if isinstance(x, float):
        return f"{x:.{d}f}"
    return str(x)


def _spread(values: Any, d: int = 1) -> str:
    a = np.asarray(values, dtype=float)
    a = a[np.isfinite(a)]
    if a.size == 0:
        return "–"
    if a.size == 1:
        return f"{a[0]:.{d}f}"
    return f"{a.mean():.{d}f} ± {a.std(ddof=1):.{d}f} ({a.min():.{d}f}–{a.max():.{d}f})"


def summary_rows(report: dict[str, Any]) -> list[tuple[str, str, str, str]]:
    """(claim, verdict, experiments, the numbers in one line) for the summary table."""
    rows = []
    for k, c in report["claims"].items():
        held = sum(1 for x in c["conditions"] if x["holds"])
        rows.append((k, c["verdict"], ", ".join(c["experiments"]), f"{held} of {len(c['conditions'])} conditions hold"))
    return rows


def readme(
    report: dict[str, Any],
    tables: dict[str, list[TableResult]],
    plan: Plan,
    figure_files: Sequence[str],
    provenance: dict[str, Any],
) -> str:
    L: list[str] = []
    mode = "quick (fewer seeds, shorter budgets: the same code paths)" if report["quick"] else "full"
    L += [
        "# nfgrip reproduce: the chapter's claims, measured",
        "",
        f"Mode: {mode}. nfgrip {report['nfgrip_version']}, code {report['code_sha256'][:12]}. "
        f"Every number below comes from the runs of this report (`report.json` holds them all); "
        f"verdicts are decided by the rule written with each claim: {report['verdict_rule']}.",
        "",
        "## Summary",
        "",
        "| claim | verdict | experiments | conditions |",
        "|---|---|---|---|",
    ]
    for k, v, e, n in summary_rows(report):
        L.append(f"| {k}: {report['claims'][k]['claim']} | **{v}** | {e} | {n} |")
    L.append("")
    figs = set(figure_files)
    for ep in plan.experiments:
        L += experiment_markdown(ep, report, tables.get(ep.spec.name, []), figs)
    L += calibration_markdown(report.get("calibration"), "calibration-region.png" in figs)
    L += provenance_markdown(provenance)
    return "\n".join(L) + "\n"


def experiment_markdown(
    ep: ExperimentPlan, report: dict[str, Any], tables: Sequence[TableResult], figs: set[str]
) -> list[str]:
    """One experiment's section: the quote, its claims' conditions, the figure, the runs, the tables."""
    spec = ep.spec
    e = report["experiments"][spec.name]
    L = [
        f"## {spec.reproduces}: {spec.title}",
        "",
        f"Experiment `{spec.name}` ({ep.loaded.path.name}), seeds {ep.seeds[0]}–{ep.seeds[-1]} ({len(ep.seeds)}).",
        "",
        "> " + spec.quote.replace("\n", " "),
        "",
    ]
    for k in spec.claims:
        c = report["claims"][k]
        L += [f"**Claim {k}** ({c['claim']}): **{c['verdict']}** over all its experiments. Conditions here:", ""]
        for cond in e["claims"][k]["conditions"]:
            mark = "holds" if cond["holds"] else "does not hold"
            core = "core" if cond["core"] else "region"
            L.append(f"- [{core}] {cond['text']}: **{mark}**")
        L.append("")
    fname = f"figure-{spec.figure}.png"
    if spec.figure is not None and fname in figs:
        L += [f"![Figure {spec.figure}]({fname})", ""]
        if f"learning-{spec.figure}.png" in figs:
            L += [
                f"Learning curves (held per interaction, 95 % interval over the seeds): "
                f"![learning curves of {spec.name}](learning-{spec.figure}.png)",
                "",
            ]
    elif spec.figure is not None:
        L += ["(figure not drawn: matplotlib is not installed; `pip install 'nfgrip[plot]'`)", ""]
    for r in e["runs"].values():
        L += run_markdown(r, len(ep.seeds))
    for t in tables:
        L += table_markdown(t)
    L.append("")
    return L


def run_markdown(r: dict[str, Any], n_seeds: int) -> list[str]:
    """One run of an experiment: its budget, what it held and learned, its judged conditions."""
    budget = (
        (f"{r['interactions']} interactions" + (f" ({r['minutes']:.1f} simulated min)" if r["minutes"] else ""))
        if r["method"] not in ("supervised",)
        else "15 recorded trials"
    )
    L = [f"- **{r['label']}** ({r['method']}, from {r['start']}, {budget}; {r['possible_rules']} possible rules)"]
    if "held_per_interaction" in r:
        held = " ".join(_f(h * n_seeds, 0) for h in r["held_per_interaction"])
        L.append(
            f"  - held through each interaction (of {n_seeds} seeds): {held}; critics diverged: "
            f"{_f(r.get('diverged_fraction'))}"
        )
    if "mse_v2" in r:
        L.append(f"  - final MSE: {_spread(r['mse_v2'], 3)} V²")
    if "nonzero_rules" in r:
        L.append(f"  - non-zero confidences after learning: {_spread(r['nonzero_rules'], 0)}")
    if r["judged"]:
        L += [
            "",
            "  | condition | learned: held | acceleration slip (mm) | total slip (mm) | path error "
            "(m/s) | printed: held, accel. slip |",
            "  |---|---|---|---|---|---|",
        ]
        for cname, j in r["judged"].items():
            p = r["printed"].get(cname, {})
            L.append(
                f"  | {cname} | {_held_text(j['held'], n_seeds)} | {_spread(j['accel_slip_mm'])} | "
                f"{_spread(j['total_slip_mm'])} | {_spread(j['path_error_m_s'])} | "
                f"{'held' if p.get('held') else 'dropped'}, {_f(p.get('accel_slip_mm'), 1)} |"
            )
        L.append("")
    return L


def _held_text(frac: float, n: int) -> str:
    return f"{round(frac * n)}/{n}"


def table_markdown(t: TableResult) -> list[str]:
    c = t.comparison
    L = [f"### {c.title}", ""]
    if not c.learned:
        L += [
            "Not learned: the experiment names no run that learns this table. The printed confidences, for reference:",
            "",
        ]
    else:
        rho = np.asarray(c.rho)
        start = (
            "learning started from the printed table"
            if c.started_from_printed
            else (f"its start ranks {_f(c.rho_start)}")
        )
        L += [
            f"Rank correlation (Spearman) of the cells' outputs ({t.output}) with the printed table: median "
            f"{np.median(rho):.2f} (min {rho.min():.2f}; {start}); mean |difference| of a cell's output "
            f"{np.median(np.asarray(c.mean_abs_diff)):.2f}.",
            "",
        ]
        for n in c.named:
            L.append(
                f"- named by the chapter: {n['cell']} → {n['then']}: printed {n['printed']:.2f}, learned median "
                f"{n['median']:.2f}, the cell's largest in {100 * n['largest_fraction']:.0f} % of seeds"
            )
        if t.changes:
            moves = "; ".join(f"{cell} → {k}: {a:.2f} → {b:.2f}" for cell, k, a, b in t.changes)
            L.append(f"- the largest moves from the start (median over seeds): {moves}")
        L.append("")
    L += ["| cell | then | printed | ours: median (min–max) | difference |", "|---|---|---|---|---|"]
    for cell, k, p, med, lo, hi in t.rows:
        ours = "–" if med != med else f"{med:.2f} ({lo:.2f}–{hi:.2f})"
        diff = "–" if med != med else f"{med - p:+.2f}"
        L.append(f"| {cell} | {k} | {p:.2f} | {ours} | {diff} |")
    L.append("")
    return L


def calibration_markdown(cal: dict[str, Any] | None, figure: bool) -> list[str]:
    if cal is None:
        return []
    held = cal["constraints_hold_at_shipped_point"]
    fails = [k for k, v in held.items() if not v and k != "all"]
    L = [
        "## The plant's calibration region",
        "",
        f"The chapter's qualitative facts as constraints on the plant's free parameters (`nfgrip calibrate`; "
        f"{cal['runs']:,} runs, {cal['levels']} levels per sweep"
        + (", with the pair grids" if cal["pair_grids"] else ", sweeps only")
        + "). At the shipped "
        f"point {'every constraint holds' if not fails else 'these fail: ' + ', '.join(fails)}. Along each "
        "parameter (the others at the shipped point), where all hold:",
        "",
        "| parameter | shipped | all hold from | to | margin (fraction of the swept range) |",
        "|---|---|---|---|---|",
    ]
    for r in cal["parameters"]:
        lo = ("≤ " if r["open_low"] else "") + f"{r['low']:.4g}"
        hi = ("≥ " if r["open_high"] else "") + f"{r['high']:.4g}"
        unit = f" ({r['unit']})" if r["unit"] else ""
        L.append(f"| {r['parameter']}{unit} | {r['centre']:.4g} | {lo} | {hi} | {_f(r['parameter_margin'])} |")
    L.append("")
    if figure:
        L += ["![the calibration region](calibration-region.png)", ""]
    return L


def provenance_markdown(p: dict[str, Any]) -> list[str]:
    L = [
        "## Provenance",
        "",
        f"nfgrip {__version__}, Python {platform.python_version()}, numpy {np.__version__}; code SHA-256 "
        f"{code_digest()}. Jobs: {p['computed']} computed, {p['cached']} from the cache ({p['cache']}); "
        f"{p['wall_s']:.1f} s wall on {p['jobs']} process(es).",
        "",
        "| job | key | cached | wall (s) |",
        "|---|---|---|---|",
    ]
    for row in p["rows"]:
        L.append(f"| {row['label']} | `{row['key'][:12]}` | {'yes' if row['cached'] else 'no'} | {row['wall_s']:.1f} |")
    L.append("")
    if p.get("changed"):
        L += ["What changed from the chapter's constants (each a named option of the training files):", ""]
        for name, diffs in p["changed"].items():
            what = diffs if isinstance(diffs, str) else ", ".join(f"{k} = {v}" for k, v in diffs.items())
            L.append(f"- `{name}`: {what or 'nothing: the chapter constants'}")
        L.append("")
    return L
