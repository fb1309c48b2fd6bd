"""``nfgrip reproduce``'s report: the numbers of every experiment, the claims' verdicts, the tables cell by
cell, the figures in the chapter's panel layout; ``report.json`` for scripts and ``README.md`` to read.

``report.json`` holds only what the seeds, files and code determine (byte-identical on a rerun);
wall times and whether a job came from the cache are in the README's provenance section.
"""

from __future__ import annotations

import json
import platform
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from .. import __version__
from ..repro import claims as cl
from ..repro.jobs import Payload, learned_models
from ..repro.plan import ExperimentPlan, Plan, code_digest, relative_name


# ----------------------------------------------------------------------------- numbers
def run_outcome(ep: ExperimentPlan, rid: str, payloads: dict[str, Payload]) -> cl.RunOutcome:
    rp = ep.runs[rid]
    tr_arrays, _ = payloads[rp.train_key]
    judged: dict[str, cl.Judged] = {}
    printed: dict[str, cl.Judged] = {}
    nonzero = None
    if rp.judge_key is not None:
        arrays, _meta = payloads[rp.judge_key]
        for i, name in enumerate(ep.condition_names):
            faulty = bool(arrays[f"c{i}_faulty"][0])
            for prefix, dest in ((f"c{i}_", judged), (f"p{i}_", printed)):
                dest[name] = cl.Judged(
                    arrays[prefix + "held"],
                    arrays[prefix + "accel_slip_mm"],
                    arrays[prefix + "total_slip_mm"],
                    arrays[prefix + "path_error_m_s"],
                    arrays[prefix + "path_lag_m"],
                    faulty,
                )
        nonzero = arrays["nonzero_rules"]
    return cl.RunOutcome(
        label=rp.label,
        held=tr_arrays.get("held"),
        diverged=tr_arrays.get("diverged"),
        judged=judged,
        printed=printed,
        possible_rules=int(rp.start.n_possible_rules),
        nonzero_rules=nonzero,
    )


@dataclass
class TableResult:
    comparison: cl.TableComparison
    rows: list[tuple[str, str, float, float, float, float]]
    """(cell, consequent, printed, learned median, min, max)"""
    changes: list[tuple[str, str, float, float]]
    """the largest moves from the start: (cell, consequent, start, learned median)"""
    output: str


def _block(model: Any, part: str | None) -> Any:
    if part is None:
        return model
    return model.a if part == "a" else model.b


def table_result(ep: ExperimentPlan, t: Any, payloads: dict[str, Payload]) -> TableResult:
    from ..build import network_from_spec
    from ..resources import resolve
    from ..specs import load_spec

    printed = network_from_spec(
        load_spec(
            resolve(relative_name(ep.loaded.path.parent, t.printed) or t.printed, "rulebases"), expect="rulebase"
        ).spec
    )
    pw = printed.weights
    labels = [
        ", ".join(f"{n} {s}" for n, s in zip(printed.input_names, cell, strict=True)) for cell in printed.cell_labels()
    ]
    outs = printed.output_names
    if t.run is None:
        rows = [
            (labels[c], outs[k], float(pw[c, k]), float("nan"), float("nan"), float("nan"))
            for c in range(pw.shape[0])
            for k in range(pw.shape[1])
            if printed.mask[c, k]
        ]
        return TableResult(cl.TableComparison(t.title, False), rows, [], printed.output_name)
    rp = ep.runs[t.run]
    models = [_block(m, t.part) for m in learned_models(rp.start, payloads[rp.train_key][0])]
    start = _block(rp.start, t.part)
    W = np.stack([m.weights for m in models])  # (seeds, P, K)
    if W.shape[1:] != pw.shape:
        raise ValueError(f"{t.title}: the learned table's shape {W.shape[1:]} is not the printed one's {pw.shape}")
    cp = cl.cell_outputs(pw, printed.centres, printed.areas)
    covered = np.isfinite(cp)
    rho, diff = [], []
    for w in W:
        co = cl.cell_outputs(w, printed.centres, printed.areas)
        ok = covered & np.isfinite(co)
        rho.append(cl.spearman(co[ok], cp[ok]))
        diff.append(float(np.mean(np.abs(co[ok] - cp[ok]))))
    cs = cl.cell_outputs(start.weights, printed.centres, printed.areas)
    ok = covered & np.isfinite(cs)
    rho_start = cl.spearman(cs[ok], cp[ok])
    from_printed = bool(np.array_equal(start.weights, pw))
    named = []
    for cell in t.named_cells:
        key = tuple(cell.get(n, "") for n in printed.input_names)
        c = printed.cell_labels().index(key) if key in printed.cell_labels() else None
        k = outs.index(cell["then"]) if cell["then"] in outs else None
        if c is None or k is None:
            continue
        vals = W[:, c, k]
        named.append(
            {
                "cell": ", ".join(f"{n} {cell[n]}" for n in printed.input_names),
                "then": cell["then"],
                "printed": float(pw[c, k]),
                "median": float(np.median(vals)),
                "largest_fraction": float(np.mean(np.argmax(W[:, c, :], axis=1) == k)),
            }
        )
    med = np.median(W, axis=0)
    rows = []
    for c in range(pw.shape[0]):
        for k in range(pw.shape[1]):
            if printed.mask[c, k] or med[c, k] >= 0.1:
                rows.append(
                    (
                        labels[c],
                        outs[k],
                        float(pw[c, k]),
                        float(med[c, k]),
                        float(W[:, c, k].min()),
                        float(W[:, c, k].max()),
                    )
                )
    move = med - start.weights
    order = np.argsort(-np.abs(move), axis=None)[:6]
    changes = [
        (labels[i // pw.shape[1]], outs[i % pw.shape[1]], float(start.weights.flat[i]), float(med.flat[i]))
        for i in order
        if abs(move.flat[i]) >= 0.01
    ]
    comp = cl.TableComparison(t.title, True, np.array(rho), rho_start, np.array(diff), named, from_printed)
    return TableResult(comp, rows, changes, printed.output_name)


def experiment_claims(ep: ExperimentPlan, payloads: dict[str, Payload]) -> tuple[dict[str, Any], list[TableResult]]:
    spec = ep.spec
    runs = {rid: run_outcome(ep, rid, payloads) for rid in ep.runs}
    tables = [table_result(ep, t, payloads) for t in spec.tables]
    out: dict[str, Any] = {}
    for c in spec.claims:
        if c == "1":
            out[c] = cl.claim_1(runs["supervised"])
        elif c == "2":
            out[c] = cl.claim_2(runs["reinforcement"])
        elif c == "3":
            out[c] = cl.claim_3(runs["supervised"], runs["reinforcement"], runs["hybrid"])
        elif c == "4":
            out[c] = cl.claim_4(runs["no-feedback"], runs["feedback"])
        elif c == "5":
            out[c] = cl.claim_5(runs["feedback"], runs["hierarchy"])
        elif c == "6":
            out[c] = cl.claim_6(runs["hierarchy"], runs["limiter"])
        elif c == "7":
            out[c] = cl.claim_7([t.comparison for t in tables])
    return out, tables


def combine(per_experiment: dict[str, dict[str, Any]], seeds: dict[str, Sequence[int]]) -> dict[str, Any]:
    """One entry per claim: the conditions of every experiment that tests it, one verdict over all."""
    out: dict[str, Any] = {}
    for claim in sorted({c for d in per_experiment.values() for c in d}, key=int):
        conds, numbers, exps = [], {}, []
        for name, d in per_experiment.items():
            if claim in d:
                exps.append(name)
                conds += [cl.Condition(c["text"], c["value"], c["holds"], c["core"]) for c in d[claim]["conditions"]]
                numbers[name] = d[claim]["numbers"]
        res = cl._result(cl.CLAIMS[claim], conds, numbers)
        res["experiments"] = exps
        res["seeds"] = sorted({s for e in exps for s in seeds[e]})
        out[claim] = res
    return out


def _json_safe(x: Any) -> Any:
    if isinstance(x, dict):
        return {str(k): _json_safe(v) for k, v in x.items()}
    if isinstance(x, list | tuple):
        return [_json_safe(v) for v in x]
    if isinstance(x, np.ndarray):
        return _json_safe(x.tolist())
    if isinstance(x, np.generic):
        return _json_safe(x.item())
    if isinstance(x, float) and x != x:
        return None
    return x


def runs_dict(ep: ExperimentPlan, payloads: dict[str, Payload]) -> dict[str, Any]:
    out: dict[str, Any] = {}
    for rid, rp in ep.runs.items():
        o = run_outcome(ep, rid, payloads)
        d: dict[str, Any] = {
            "label": rp.label,
            "method": rp.method,
            "start": rp.start_name,
            "interactions": rp.interactions,
            "minutes": rp.minutes,
            "training_key": rp.train_key,
            "judging_key": rp.judge_key,
            "possible_rules": o.possible_rules,
        }
        if o.held is not None:
            d["held_per_interaction"] = [float(np.mean(h)) for h in o.held]
            d["diverged_fraction"] = float(np.mean(o.diverged)) if o.diverged is not None else None
        meta = payloads[rp.train_key][1]
        if "mse_v2" in meta:
            d["mse_v2"] = meta["mse_v2"]
        if o.nonzero_rules is not None:
            d["nonzero_rules"] = o.nonzero_rules
        d["judged"] = {
            k: {
                "held": float(np.mean(j.held)),
                "accel_slip_mm": j.accel_slip_mm,
                "total_slip_mm": j.total_slip_mm,
                "path_error_m_s": j.path_error_m_s,
                "path_lag_m": j.path_lag_m,
            }
            for k, j in o.judged.items()
        }
        d["printed"] = {
            k: {
                "held": float(np.mean(j.held)),
                "accel_slip_mm": float(j.accel_slip_mm[0]),
                "total_slip_mm": float(j.total_slip_mm[0]),
            }
            for k, j in o.printed.items()
        }
        out[rid] = d
    return out


def report_dict(plan: Plan, payloads: dict[str, Payload]) -> tuple[dict[str, Any], dict[str, list[TableResult]]]:
    per: dict[str, dict[str, Any]] = {}
    tables: dict[str, list[TableResult]] = {}
    exps: dict[str, Any] = {}
    for ep in plan.experiments:
        name = ep.spec.name
        per[name], tables[name] = experiment_claims(ep, payloads)
        exps[name] = {
            "title": ep.spec.title,
            "reproduces": ep.spec.reproduces,
            "seeds": list(ep.seeds),
            "claims": per[name],
            "runs": runs_dict(ep, payloads),
            "tables": [
                {
                    "title": t.comparison.title,
                    "learned": t.comparison.learned,
                    "cells": [
                        {
                            "cell": r[0],
                            "then": r[1],
                            "printed": r[2],
                            "learned_median": r[3],
                            "learned_min": r[4],
                            "learned_max": r[5],
                        }
                        for r in t.rows
                    ],
                }
                for t in tables[name]
            ],
        }
    report = {
        "calibration": calibration_dict(plan, payloads),
        "nfgrip_version": __version__,
        "code_sha256": code_digest(),
        "quick": plan.quick,
        "verdict_rule": cl.VERDICT_RULE,
        "claims": combine(per, {ep.spec.name: ep.seeds for ep in plan.experiments}),
        "experiments": exps,
    }
    return _json_safe(report), tables


def calibration_dict(plan: Plan, payloads: dict[str, Payload]) -> dict[str, Any] | None:
    """Where every constraint holds along each parameter's sweep, and the shipped point's margins."""
    if plan.calibration is None or plan.calibration.key not in payloads:
        return None
    from ..experiments.calibration import summary_rows as cal_rows
    from ..repro.jobs import calibration_from

    cal = calibration_from(payloads[plan.calibration.key])
    rows = cal_rows(cal)
    held = {r["constraint"]: r["holds_at_centre"] for r in rows}
    return {
        "levels": cal.levels,
        "pair_grids": any(sl.j is not None for sl in cal.slices),
        "runs": cal.runs,
        "constraints_hold_at_shipped_point": held,
        "parameters": [
            {
                k: r[k]
                for k in ("parameter", "unit", "centre", "low", "high", "open_low", "open_high", "parameter_margin")
            }
            for r in rows
            if r["constraint"] == "all"
        ],
    }


def calibration_figure(plan: Plan, payloads: dict[str, Payload]) -> Any:
    from ..repro.jobs import calibration_from
    from .calibration import plot_region

    assert plan.calibration is not None
    return plot_region(calibration_from(payloads[plan.calibration.key]))


def report_json(report: dict[str, Any]) -> str:
    return json.dumps(report, indent=1, sort_keys=True, allow_nan=False) + "\n"


# ----------------------------------------------------------------------------- figures
def online_figure(ep: ExperimentPlan, payloads: dict[str, Payload], normal_setup: Any) -> Any:
    """Figures 5.10-5.12: learner 0's measured slip, applied voltage and measured force in the chapter's
    two interactions (5.10: a no-fault run and the interaction with the failure; 5.11: the first and the
    fifth after the failure; 5.12: hybrid and supervised in the first after)."""
    from ..sim.controllers import NetworkController
    from ..sim.rollout import rollout
    from .compare import trace_panels
    from .plots import _pyplot

    def trace(rid: str, i: int) -> dict[str, Any] | None:
        arrays, meta = payloads[ep.runs[rid].train_key]
        if i >= meta.get("traces", 0):
            return None
        return {k: arrays[f"trace{i}_{k}"] for k in ("t_s", "slip_mm_s", "force_mn", "voltage_v")}

    fig_id = ep.spec.figure
    curves: list[tuple[dict[str, Any], str, str]] = []
    if fig_id == "5.10":
        rp = ep.runs["supervised"]
        if normal_setup is not None:
            normal = rollout(normal_setup, NetworkController(rp.start, "supervised"))
            curves.append(
                (
                    {
                        "t_s": normal.t_s,
                        "slip_mm_s": normal.slip_measured_mm_s[0],
                        "force_mn": normal.force_measured_mn[0],
                        "voltage_v": normal.voltage_v[0],
                    },
                    "-",
                    "normal (no fault)",
                )
            )
        first = trace("supervised", 0)
        if first is not None:
            curves.append((first, "--", "sensor failure at 5.5 s"))
    elif fig_id == "5.11":
        for i, style, label in ((1, "-", "1st interaction after the failure"), (5, "--", "5th after the failure")):
            t = trace("reinforcement", i)
            if t is not None:
                curves.append((t, style, label))
    elif fig_id == "5.12":
        for rid, style in (("hybrid", "-"), ("supervised", "--")):
            t = trace(rid, 1)
            if t is not None:
                curves.append((t, style, f"{rid}, 1st interaction after the failure"))
    plt = _pyplot()
    fig, axes = plt.subplots(3, 1, figsize=(6.5, 7), sharex=True)
    trace_panels(list(axes), curves, f"Figure {fig_id} (learner of seed {ep.seeds[0]})")
    fig.tight_layout()
    return fig


def section56_figure(ep: ExperimentPlan, payloads: dict[str, Payload], judges: dict[str, Any]) -> Any:
    """Figures 5.16, 5.20, 5.23: learner 0's controllers of the experiment's two runs, greedy, on the first
    condition (the standard pattern): slip, voltage, force, arm acceleration."""
    from ..repro.jobs import controllers_of
    from ..sim.metrics import compute_metrics
    from ..sim.results import SimResult
    from ..sim.rollout import rollout
    from .plots import _pyplot, plot_panels

    results = []
    for rp in ep.runs.values():
        if rp.judge_key is None:
            continue
        job = judges[rp.judge_key]
        setup = job.conditions[0][1]
        model = learned_models(rp.start, payloads[rp.train_key][0])[0]
        ctrl = controllers_of(job, [model], payloads[rp.train_key])["learned 0"]
        tr = rollout(setup, ctrl)
        results.append(SimResult(rp.label, ep.condition_names[0], 0, compute_metrics(tr, setup), tr))
    plt = _pyplot()
    fig, axes = plt.subplots(4, 1, figsize=(6.5, 9), sharex=True)
    plot_panels(results, list(axes))
    axes[0].set_title(f"Figure {ep.spec.figure} (learner of seed {ep.seeds[0]}, greedy, {ep.condition_names[0]})")
    fig.tight_layout()
    return fig


def figures(plan: Plan, payloads: dict[str, Payload]) -> dict[str, bytes]:
    """The experiments' figures as PNG bytes, by file name (empty without matplotlib)."""
    from ..errors import InputError
    from .plots import figure_bytes

    try:
        from .plots import _pyplot

        _pyplot()
    except InputError:
        return {}
    import dataclasses

    out: dict[str, bytes] = {}
    for ep in plan.experiments:
        fid = ep.spec.figure
        if fid is None:
            continue
        if fid in ("5.10", "5.11", "5.12"):
            src = plan.train[next(iter(ep.runs.values())).train_key].config.source
            normal = dataclasses.replace(src.setup, faults=()) if hasattr(src, "setup") else None
            fig = online_figure(ep, payloads, normal)
        else:
            fig = section56_figure(ep, payloads, plan.judge)
        out[f"figure-{fid}.png"] = figure_bytes(fig)
    cal = calibration_dict(plan, payloads)
    if cal is not None and cal["pair_grids"]:
        out["calibration-region.png"] = figure_bytes(calibration_figure(plan, payloads))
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
        spec = ep.spec
        e = report["experiments"][spec.name]
        L += [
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
        elif spec.figure is not None:
            L += ["(figure not drawn: matplotlib is not installed; `pip install 'nfgrip[plot]'`)", ""]
        for r in e["runs"].values():
            budget = (
                (f"{r['interactions']} interactions" + (f" ({r['minutes']:.1f} simulated min)" if r["minutes"] else ""))
                if r["method"] not in ("supervised",)
                else "15 recorded trials"
            )
            L.append(
                f"- **{r['label']}** ({r['method']}, from {r['start']}, {budget}; {r['possible_rules']} possible rules)"
            )
            if "held_per_interaction" in r:
                held = " ".join(_f(h * len(ep.seeds), 0) for h in r["held_per_interaction"])
                L.append(
                    f"  - held through each interaction (of {len(ep.seeds)} seeds): {held}; critics diverged: "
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
                        f"  | {cname} | {_held_text(j['held'], len(ep.seeds))} | {_spread(j['accel_slip_mm'])} | "
                        f"{_spread(j['total_slip_mm'])} | {_spread(j['path_error_m_s'])} | "
                        f"{'held' if p.get('held') else 'dropped'}, {_f(p.get('accel_slip_mm'), 1)} |"
                    )
                L.append("")
        for t in tables.get(spec.name, []):
            L += table_markdown(t)
        L.append("")
    L += calibration_markdown(report.get("calibration"), "calibration-region.png" in figs)
    L += provenance_markdown(provenance)
    return "\n".join(L) + "\n"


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
