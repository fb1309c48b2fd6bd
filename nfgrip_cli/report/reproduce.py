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
from .markdown import md_row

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
        if data.true_signals:
            mark_drops(axes[0], times, COLOURS[n % len(COLOURS)], label, of=of)
        else:  # failures of learners, each may fail several times
            k = np.isfinite(np.asarray(times, dtype=float)).sum()
            mark_drops(axes[0], times, COLOURS[n % len(COLOURS)], f"{label}: {k} over {of} learners", count=False)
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
    ax.legend(fontsize=7, loc="upper left")  # the curves rise to the right: keep them clear


def figure_names(plan: Plan) -> list[str]:
    """The files :func:`figures` may write (known before the work, so they are checked before it)."""
    names = [f"figure-{ep.spec.figure}.png" for ep in plan.experiments if ep.spec.figure is not None]
    names += [f"learning-{ep.spec.figure}.png" for ep in plan.experiments if ep.spec.figure in ONLINE_FIGURES]
    names += [threshold_name(ep) for ep in plan.experiments if _has_thresholds(ep)]
    if plan.calibration is not None and plan.calibration.pairs:
        names.append("calibration-region.png")
    return names


def threshold_name(ep: ExperimentPlan) -> str:
    """The file of an experiment's slip-vs-acceleration figure (claims 4-6 with a ``thresholds:`` grid)."""
    return f"thresholds-{ep.spec.name}.png"


def _has_thresholds(ep: ExperimentPlan) -> bool:
    from ..repro.results import THRESHOLD_CLAIMS

    return ep.spec.thresholds is not None and any(c in THRESHOLD_CLAIMS for c in ep.spec.claims)


def figures(plan: Plan, payloads: dict[str, Any]) -> dict[str, bytes]:
    """The experiments' figures as PNG bytes, by file name (empty without matplotlib)."""
    from ..errors import InputError
    from ..repro.jobs import calibration_from
    from ..repro.results import (
        calibration_dict,
        learning_curves,
        online_figure_data,
        section56_figure_data,
        threshold_curves,
    )
    from .calibration import plot_region
    from .plots import figure_bytes
    from .thresholds import threshold_figure

    try:
        from .plots import _pyplot

        _pyplot()
    except InputError:
        return {}
    out: dict[str, bytes] = {}
    for ep in plan.experiments:
        if _has_thresholds(ep):
            curves = threshold_curves(ep, payloads)
            if curves:
                out[threshold_name(ep)] = figure_bytes(threshold_figure(ep.spec.name, curves))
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


def preview_word(p: dict[str, Any]) -> str:
    """A quick verdict's standing in a few words: matched the full one at the measured seeds, or a preview."""
    if p["status"] == "matched":
        return "matched at seeds " + ", ".join(p["seeds"])
    return "preview"


def preview_markdown(report: dict[str, Any]) -> list[str]:
    """The quick report's caveat, claim by claim: where its verdict matched the full one, and why not."""
    if not report.get("preview"):
        return []
    L = [
        "## How far the quick verdicts go",
        "",
        "A quick verdict comes from fewer seeds and shorter budgets. The table says, per claim, whether the quick "
        "verdict matched the full one at every first seed where both were measured (shipped data, "
        "`benchmarks/quick_agreement.py`); elsewhere the quick verdict is a **preview**.",
        "",
        "| claim | quick verdict | standing | why |",
        "|---|---|---|---|",
    ]
    for k, p in report["preview"].items():
        word = "matched" if p["status"] == "matched" else "**preview**"
        L.append(md_row([k, report["claims"][k]["verdict"], word, p["why"]]))
    return [*L, ""]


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
    ]
    L += departures_markdown(plan, report, provenance)
    L += [
        "## Summary",
        "",
        "| claim | verdict | experiments | conditions |",
        "|---|---|---|---|",
    ]
    for k, v, e, n in summary_rows(report):
        L.append(f"| {k}: {report['claims'][k]['claim']} | **{v}** | {e} | {n} |")
    L.append("")
    L += preview_markdown(report)
    figs = set(figure_files)
    for ep in plan.experiments:
        L += experiment_markdown(ep, report, tables.get(ep.spec.name, []), figs, plan)
    L += calibration_markdown(report.get("calibration"), "calibration-region.png" in figs, report.get("plant"))
    L += provenance_markdown(provenance)
    return "\n".join(L) + "\n"


def experiment_markdown(
    ep: ExperimentPlan,
    report: dict[str, Any],
    tables: Sequence[TableResult],
    figs: set[str],
    plan: Plan | None = None,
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
    L += quote_remark(spec.quote, tables)
    for k in spec.claims:
        c = report["claims"][k]
        L += [f"**Claim {k}** ({c['claim']}): **{c['verdict']}** over all its experiments. Conditions here:", ""]
        for cond in e["claims"][k]["conditions"]:
            mark = "holds" if cond["holds"] else "does not hold"
            core = "core" if cond["core"] else "region"
            L.append(f"- [{core}] {cond['text']}: **{mark}**{_interval_text(cond.get('interval'))}")
        if "reading" in c:
            L.append(f"- the core conditions are {c['reading']}.")
        L.append("")
    if threshold_name(ep) in figs:
        L += [f"![slip vs the arm's acceleration, a*]({threshold_name(ep)})", ""]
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
    for rid, r in e["runs"].items():
        scratch = False
        if plan is not None and rid in ep.runs and ep.runs[rid].method == "supervised":
            scratch = bool(getattr(plan.train[ep.runs[rid].train_key].config, "from_scratch", False))
        L += run_markdown(r, len(ep.seeds), scratch)
    for t in tables:
        L += table_markdown(t)
    L.append("")
    return L


def _interval_text(iv: Any) -> str:
    """A condition's 95 % intervals in a few words (the flat ones; per-mass ones are in report.json)."""
    if not isinstance(iv, dict):
        return ""
    flat = [(k, v) for k, v in iv.items() if isinstance(v, list) and len(v) == 2 and "a_star" not in k]
    flat = [(k, v) for k, v in flat if "band_slip" not in k]  # the text gives those
    if not flat:
        return ""
    return " (95 % intervals: " + "; ".join(f"{k} [{_f(v[0])}, {_f(v[1])}]" for k, v in flat) + ")"


LEARNS_WITH_A_CRITIC = ("reinforcement", "hybrid", "limiter")
"""the methods whose critic may diverge (the frozen and the supervised controllers have none)"""


def run_markdown(r: dict[str, Any], n_seeds: int, from_scratch: bool = False) -> list[str]:
    """One run of an experiment: its budget, what it held and learned, its judged conditions (only the
    columns that apply: the path error only for a run with an acceleration limiter)."""
    budget = (
        (f"{r['interactions']} interactions" + (f" ({r['minutes']:.1f} simulated min)" if r["minutes"] else ""))
        if r["method"] not in ("supervised",)
        else "15 recorded trials"
    )
    start = f"from scratch (uniform confidences on the rules of {r['start']})" if from_scratch else f"from {r['start']}"
    L = [f"- **{r['label']}** ({r['method']}, {start}, {budget}; {r['possible_rules']} possible rules)"]
    if "held_per_interaction" in r:
        held = " ".join(_f(h * n_seeds, 0) for h in r["held_per_interaction"])
        line = f"  - held through each interaction (of {n_seeds} seeds): {held}"
        frac = r.get("diverged_fraction")
        if r["method"] in LEARNS_WITH_A_CRITIC and frac is not None:
            line += f"; critics diverged: {_held_text(frac, n_seeds)}"
        L.append(line)
    for n, per in r.get("held_per_interaction_by_healthy", {}).items():
        held = " ".join(_f(h * n_seeds, 0) for h in per)
        L.append(f"  - after {n} healthy interactions, held through each from the one with the fault: {held}")
    if "mse_v2" in r:
        L.append(f"  - final MSE: {_spread(r['mse_v2'], 3)} V²")
    if "nonzero_rules" in r:
        L.append(f"  - non-zero confidences after learning: {_spread(r['nonzero_rules'], 0)}")
    if r["judged"]:
        limited = any(_any_nonzero(j.get("path_error_m_s")) for j in r["judged"].values())
        head = "  | condition | learned: held | acceleration slip (mm) | total slip (mm) |"
        rule = "  |---|---|---|---|"
        if limited:
            head += " path error (m/s) |"
            rule += "---|"
        L += ["", head + " printed: held, accel. slip (mm) |", rule + "---|"]
        for cname, j in r["judged"].items():
            p = r["printed"].get(cname, {})
            row = f"  | {cname} | {_held_text(j['held'], n_seeds)} | {_spread(j['accel_slip_mm'])} | "
            row += f"{_spread(j['total_slip_mm'])} |"
            if limited:
                row += f" {_spread(j['path_error_m_s'])} |"
            row += f" {'held' if p.get('held') else 'dropped'}, {_f(p.get('accel_slip_mm'), 1)} |"
            L.append(row)
        L.append("")
    return L


def _any_nonzero(values: Any) -> bool:
    a = np.asarray(values if values is not None else [], dtype=float)
    a = a[np.isfinite(a)]
    return bool(a.size and np.abs(a).max() > 0)


def _held_text(frac: float, n: int) -> str:
    """A fraction of ``n`` seeds as a count: ``3 of 4``."""
    return f"{round(frac * n)} of {n}"


def quote_remark(quote: str, tables: Sequence[TableResult]) -> list[str]:
    """A remark under a quote whose numbers differ from the chapter's own printed tables: the confidences
    of the cells the chapter names, as its tables print them."""
    import re

    named = [(t.comparison.title, n) for t in tables for n in t.comparison.named]
    if not named:
        return []
    quoted = re.findall(r"\b0\.\d+|\b1\.0\b", quote)
    printed = [f"{n['printed']:.1f}" for _, n in named]
    if not quoted or sorted(quoted) == sorted(printed):
        return []
    cell = named[0][1]
    where = ", ".join(f"{p} in {title}" for (title, _), p in zip(named, printed, strict=True))
    return [
        f"*Remark:* the text quotes {', '.join(quoted)}, but the chapter's own tables print "
        f"{', '.join(printed)} for {cell['cell']} → {cell['then']} ({where}); the comparisons below use the "
        "printed tables.",
        "",
    ]


def departures_markdown(plan: Plan, report: dict[str, Any], provenance: dict[str, Any]) -> list[str]:
    """The report's first section: what departs from the chapter, each with a link to its evidence (a file
    of the repository, relative to the report's folder, or a section of the report)."""
    import os
    from pathlib import Path

    out = Path(provenance.get("out", "."))

    def link(path: Any, text: str | None = None) -> str:
        p = Path(path)
        try:
            rel = os.path.relpath(p, out)
        except ValueError:
            rel = str(p)
        return f"[{text or p.name}]({Path(rel).as_posix()})"

    items = [d for d in departures(plan, report, provenance) if d]
    if not items:
        return []
    L = ["## What departs from the chapter", ""]
    L += [
        "The chapter's experiments ran on a real gripper with a human operator; these are simulated, and "
        "where the chapter leaves a choice open or its printed constants do not work, nfgrip chooses:",
        "",
    ]
    for title, text, evidence in items:
        ev = "; ".join(link(p, t) if not str(p).startswith("#") else f"[{t}]({p})" for p, t in evidence)
        L.append(f"- **{title}.** {text} Evidence: {ev}.")
    L.append("")
    return L


def departures(
    plan: Plan, report: dict[str, Any], provenance: dict[str, Any]
) -> list[tuple[str, str, list[tuple[Any, str]]]]:
    """(title, what, [(a file or ``#section``, its text), ...]) of each departure that applies to the plan."""
    from pathlib import Path

    from ..plant import operator
    from ..resources import resolve

    out: list[tuple[str, str, list[tuple[Any, str]]]] = []
    changed = provenance.get("changed") or {}
    files: dict[str, Any] = {}
    methods: set[str] = set()
    online: list[Any] = []
    for ep in plan.experiments:
        for rp in ep.runs.values():
            methods.add(rp.method)
            if rp.training_file is not None:
                files.setdefault(Path(rp.training_file).name, rp.training_file)
            src = plan.train[rp.train_key].config.source
            if hasattr(src, "protocol"):
                online.append(src)
    consistent = [n for n, d in changed.items() if isinstance(d, dict) and d]
    if consistent:
        chapter = []  # runs with the chapter's constants (a training file that changes none)
        for ep in plan.experiments:
            e = report["experiments"][ep.spec.name]
            for rid, rp in ep.runs.items():
                name = Path(rp.training_file).name if rp.training_file is not None else ""
                frac = e["runs"][rid].get("diverged_fraction")
                if changed.get(name) == {} and rp.method in LEARNS_WITH_A_CRITIC and frac is not None:
                    chapter.append(f"{rp.label}: critics diverged in {_held_text(frac, len(ep.seeds))} seeds")
        div = "; ".join(chapter)
        text = (
            f"On-line runs trained with {', '.join(f'`{n}`' for n in consistent)} use constants of their own "
            "(GARIC's sign of the internal reinforcement, a clipped r̂, an eligibility trace, …: each file's "
            "list is in the provenance) instead of the chapter's printed ones, whose critic diverges"
            + (f" ({div})" if div else "")
            + "."
        )
        ev = [(files[n], n) for n in consistent if n in files]
        ev.append(("#what-changed-from-the-chapters-constants", "what each training file changes"))
        out.append(("Sign-consistent constants", text, ev))
    if methods & {"supervised", "hybrid"}:
        out.append(
            (
                "The simulated operator",
                "Supervised learning reads demonstrations recorded by a model of the operator (it squeezes "
                "harder when it sees slip and eases off at a comfortable force), not the chapter's human.",
                [(operator.__file__, "the operator model")],
            )
        )
    cal = "#the-plants-calibration-region" if report.get("calibration") else None
    ev_plant: list[tuple[Any, str]] = [(resolve("standard", "scenarios"), "the standard scenario's plant")]
    if cal:
        ev_plant.append((cal, "the calibration region"))
    text = (
        "The gripper, the can and the friction are a simulated model whose free parameters (friction, "
        "finger stiffness, motor) are chosen so that the chapter's qualitative facts hold (`nfgrip "
        "calibrate` sweeps them); the absolute numbers (mm, mN) are the model's, not the chapter's."
    )
    if report.get("plant") == "mujoco":
        text += (
            " Every trial of this report ran on the MuJoCo plant, whose own free parameters (its friction "
            "scale, the pads' springs, the contact's solref and solimp) are the centre of the region where the "
            "same facts hold on it (`nfgrip calibrate --plant mujoco`); the calibration section below is the "
            "nfgrip plant's, whose drive and standard pattern both plants share."
        )
    out.append(("The calibrated plant", text, ev_plant))
    if online:
        lengths = sorted({f"{s.setup.duration_s:g}" for s in online})
        healthy = sorted({int(getattr(s, "healthy", 0)) for s in online})
        failing = any(s.protocol == "sensor-failure" and s.setup.faults for s in online)
        text = (
            f"On-line learners run interactions of {' or '.join(lengths)} s"
            + (f" after {' or '.join(map(str, healthy))} healthy interaction(s)" if any(healthy) else "")
            + (
                "; on the sensor-failure protocol the sensor fails in the protocol's first interaction and stays "
                "failed from the start of every later one"
                if failing
                else ""
            )
            + "; each learned controller is judged greedy (no exploration, no learning) on the conditions "
            "listed with its experiment; a claim's verdict follows the rule written with it."
        )
        ev_p = [(ep.loaded.path, ep.loaded.path.name) for ep in plan.experiments]
        out.append(("Protocol choices", text, ev_p))
    return out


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


def _calibration_plant_note(plant: str | None) -> str | None:
    if plant != "mujoco":
        return None
    return (
        "This is the nfgrip plant's calibration (its drive and the standard pattern are both plants'); this "
        "report's trials ran on the MuJoCo plant, whose own contact parameters are calibrated by `nfgrip "
        "calibrate --plant mujoco`."
    )


def calibration_markdown(cal: dict[str, Any] | None, figure: bool, plant: str | None = None) -> list[str]:
    if cal is None:
        return []
    held = cal["constraints_hold_at_shipped_point"]
    fails = [k for k, v in held.items() if not v and k != "all"]
    L = [
        "## The plant's calibration region",
        "",
        *([note, ""] if (note := _calibration_plant_note(plant)) else []),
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
        L += [
            "### What changed from the chapter's constants",
            "",
            "Each a named option of the training files:",
            "",
        ]
        for name, diffs in p["changed"].items():
            what = diffs if isinstance(diffs, str) else ", ".join(f"{k} = {v}" for k, v in diffs.items())
            L.append(f"- `{name}`: {what or 'nothing: the chapter constants'}")
        L.append("")
    return L
