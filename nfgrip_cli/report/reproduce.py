"""``nfgrip reproduce``'s report, rendered: ``README.md`` (the claims' verdicts, every experiment's numbers,
the tables cell by cell, provenance) and the figures in the chapter's panel layout.

Rendering only: the numbers, ``report.json`` and the data the figures draw come from
:mod:`nfgrip_cli.repro.results`.
"""

from __future__ import annotations

import platform
from collections.abc import Sequence
from typing import Any

import numpy as np

from .. import __version__
from ..repro.plan import ExperimentPlan, Plan, code_digest
from ..repro.results import Curve, TableResult


# ----------------------------------------------------------------------------- figures
def online_figure(ep: ExperimentPlan, curves: Sequence[Curve]) -> Any:
    """Figures 5.10-5.12 (:func:`nfgrip_cli.repro.results.online_curves`): measured slip, applied voltage
    and measured force."""
    from .compare import trace_panels
    from .plots import _pyplot

    plt = _pyplot()
    fig, axes = plt.subplots(3, 1, figsize=(6.5, 7), sharex=True)
    trace_panels(list(axes), list(curves), f"Figure {ep.spec.figure} (learner of seed {ep.seeds[0]})")
    fig.tight_layout()
    return fig


def section56_figure(ep: ExperimentPlan, results: Sequence[Any]) -> Any:
    """Figures 5.16, 5.20, 5.23 (:func:`nfgrip_cli.repro.results.section56_results`): slip, voltage, force,
    arm acceleration."""
    from .plots import _pyplot, plot_panels

    plt = _pyplot()
    fig, axes = plt.subplots(4, 1, figsize=(6.5, 9), sharex=True)
    plot_panels(list(results), list(axes))
    axes[0].set_title(f"Figure {ep.spec.figure} (learner of seed {ep.seeds[0]}, greedy, {ep.condition_names[0]})")
    fig.tight_layout()
    return fig


def figure_names(plan: Plan) -> list[str]:
    """The files :func:`figures` may write (known before the work, so they are checked before it)."""
    names = [f"figure-{ep.spec.figure}.png" for ep in plan.experiments if ep.spec.figure is not None]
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
    from ..repro.results import calibration_dict, online_curves, section56_results, threshold_curves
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
        if fid in ("5.10", "5.11", "5.12"):
            fig = online_figure(ep, online_curves(plan, ep, payloads))
        else:
            fig = section56_figure(ep, section56_results(plan, ep, payloads))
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
            L.append(f"- [{core}] {cond['text']}: **{mark}**{_interval_text(cond.get('interval'))}")
        L.append("")
    if threshold_name(ep) in figs:
        L += [f"![slip vs the arm's acceleration, a*]({threshold_name(ep)})", ""]
    fname = f"figure-{spec.figure}.png"
    if spec.figure is not None and fname in figs:
        L += [f"![Figure {spec.figure}]({fname})", ""]
    elif spec.figure is not None:
        L += ["(figure not drawn: matplotlib is not installed; `pip install 'nfgrip[plot]'`)", ""]
    for r in e["runs"].values():
        L += run_markdown(r, len(ep.seeds))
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
