"""``nfgrip reproduce``'s numbers: every experiment's runs, claims and tables, and the calibration, from
the jobs' payloads; ``report.json`` and the data the figures draw. Rendering is :mod:`nfgrip_cli.report.reproduce`.

``report.json`` holds only what the seeds, files and code determine (byte-identical on a rerun);
wall times and whether a job came from the cache are in the README's provenance section.
"""

from __future__ import annotations

import dataclasses
import json
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from .. import __version__
from . import claims as cl
from .jobs import Payload, calibration_from, controllers_of, learned_models
from .plan import ExperimentPlan, Plan, code_digest


def run_outcome(ep: ExperimentPlan, rid: str, payloads: dict[str, Payload]) -> cl.RunOutcome:
    rp = ep.runs[rid]
    tr_arrays, _ = payloads[rp.train_key]
    judged: dict[str, cl.Judged] = {}
    printed: dict[str, cl.Judged] = {}
    nonzero = None
    curves = None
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
        curves = _curves(ep, rid, arrays)
    return cl.RunOutcome(
        label=rp.label,
        held=tr_arrays.get("held"),
        diverged=tr_arrays.get("diverged"),
        judged=judged,
        printed=printed,
        possible_rules=int(rp.start.n_possible_rules),
        nonzero_rules=nonzero,
        curves=curves,
    )


def _curves(ep: ExperimentPlan, rid: str, arrays: dict[str, Any]) -> cl.Curves | None:
    """Run ``rid``'s judging over the ``thresholds:`` grid (conditions after the named ones), or None."""
    t = ep.spec.thresholds
    if t is None or not ep.threshold_points:
        return None
    first = len(ep.condition_names)
    masses = tuple(dict.fromkeys(m for m, _ in ep.threshold_points))
    heights = tuple(dict.fromkeys(a for _, a in ep.threshold_points))
    shape = (len(masses), len(heights), -1)
    idx = range(first, first + len(ep.threshold_points))
    slip = np.stack([np.asarray(arrays[f"c{i}_accel_slip_mm"], dtype=float) for i in idx]).reshape(shape)
    held = np.stack([np.asarray(arrays[f"c{i}_held"], dtype=float) for i in idx]).reshape(shape)
    return cl.Curves(masses, heights, slip, held, float(t.core_mass_kg), float(t.slip_mm), int(t.bootstrap), rid)


# ----------------------------------------------------------------------------- tables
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


def _rank_agreement(printed: Any, W: Any, start: Any) -> tuple[list[float], list[float], float]:
    """Per seed: Spearman rho of the cells' outputs with the printed ones and the mean |difference|;
    and rho of the start of learning."""
    pw = printed.weights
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
    return rho, diff, cl.spearman(cs[ok], cp[ok])


def _named_cells(t: Any, printed: Any, W: Any) -> list[dict[str, Any]]:
    """The cells the chapter names: printed and learned median confidence of the named consequent, and
    how often it is the cell's largest."""
    pw, outs = printed.weights, printed.output_names
    named = []
    for cell in t.named_cells:  # each names a set of every input and an output set (repro.checks)
        c = printed.cell_labels().index(tuple(cell[n] for n in printed.input_names))
        k = outs.index(cell["then"])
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
    return named


def _cell_labels(printed: Any) -> list[str]:
    return [
        ", ".join(f"{n} {s}" for n, s in zip(printed.input_names, cell, strict=True)) for cell in printed.cell_labels()
    ]


def table_result(ep: ExperimentPlan, i: int, payloads: dict[str, Payload]) -> TableResult:
    """Table ``i`` of ``ep`` compared cell by cell with the printed one, over the seeds of its run (its
    structure is the printed one's: :mod:`nfgrip_cli.repro.checks`)."""
    t, printed = ep.spec.tables[i], ep.printed[i]
    pw = printed.weights
    labels = _cell_labels(printed)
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
    rho, diff, rho_start = _rank_agreement(printed, W, start)
    from_printed = bool(np.array_equal(start.weights, pw))
    named = _named_cells(t, printed, W)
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


# ----------------------------------------------------------------------------- claims and report.json
def experiment_claims(ep: ExperimentPlan, payloads: dict[str, Payload]) -> tuple[dict[str, Any], list[TableResult]]:
    runs = {rid: run_outcome(ep, rid, payloads) for rid in ep.runs}
    tables = [table_result(ep, i, payloads) for i in range(len(ep.spec.tables))]
    comparisons = [t.comparison for t in tables]
    return {c: cl.decide(c, runs, comparisons) for c in ep.spec.claims}, tables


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


def _tables_dict(tables: Sequence[TableResult]) -> list[dict[str, Any]]:
    return [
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
        for t in tables
    ]


def report_dict(plan: Plan, payloads: dict[str, Payload]) -> tuple[dict[str, Any], dict[str, list[TableResult]]]:
    """``report.json``'s content (JSON-ready: NaN is None) and every experiment's tables."""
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
            "tables": _tables_dict(tables[name]),
        }
    report = {
        "calibration": calibration_dict(plan, payloads),
        "nfgrip_version": __version__,
        "code_sha256": code_digest(),
        "quick": plan.quick,
        "verdict_rule": cl.VERDICT_RULE,
        "claims": cl.combine(per, {ep.spec.name: ep.seeds for ep in plan.experiments}),
        "experiments": exps,
    }
    return _json_safe(report), tables


def calibration_dict(plan: Plan, payloads: dict[str, Payload]) -> dict[str, Any] | None:
    """Where every constraint holds along each parameter's sweep, and the shipped point's margins."""
    if plan.calibration is None or plan.calibration.key not in payloads:
        return None
    from ..experiments.calibration import summary_rows as cal_rows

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


def report_json(report: dict[str, Any]) -> str:
    return json.dumps(report, indent=1, sort_keys=True, allow_nan=False) + "\n"


# ----------------------------------------------------------------------------- what the figures draw
Curve = tuple[dict[str, Any], str, str]
"""(t_s, slip_mm_s, force_mn, voltage_v arrays; line style; label)"""

FIGURE_NEEDS: dict[str, dict[str, cl.RunNeed]] = {
    "5.10": {"supervised": cl.RunNeed(cl.ONLINE, None, 1)},
    "5.11": {"reinforcement": cl.RunNeed(cl.ONLINE, None, 6)},
    "5.12": {"hybrid": cl.RunNeed(cl.ONLINE, None, 2), "supervised": cl.RunNeed(cl.ONLINE, None, 2)},
}
"""the runs Figures 5.10-5.12 draw (:func:`online_curves`): learner 0's traces of interactions 1 (5.10),
2 and 6 (5.11), 2 (5.12)"""
FIGURE_CONDITIONS = ("5.16", "5.20", "5.23")
"""the figures that draw every run on the experiment's first condition (:func:`section56_results`)"""


def online_curves(plan: Plan, ep: ExperimentPlan, payloads: dict[str, Payload]) -> list[Curve]:
    """Figures 5.10-5.12: learner 0's measured slip, applied voltage and measured force in the chapter's
    two interactions (5.10: a no-fault run and the interaction with the failure; 5.11: the first and the
    fifth after the failure; 5.12: hybrid and supervised in the first after)."""
    from ..sim.controllers import NetworkController
    from ..sim.rollout import rollout

    def trace(rid: str, i: int) -> dict[str, Any] | None:
        arrays, meta = payloads[ep.runs[rid].train_key]
        if i >= meta.get("traces", 0):
            return None
        return {k: arrays[f"trace{i}_{k}"] for k in ("t_s", "slip_mm_s", "force_mn", "voltage_v")}

    fig_id = ep.spec.figure
    curves: list[Curve] = []
    if fig_id == "5.10":
        rp = ep.runs["supervised"]
        src = plan.train[rp.train_key].config.source
        if hasattr(src, "setup"):
            normal = rollout(dataclasses.replace(src.setup, faults=()), NetworkController(rp.start, "supervised"))
            arrays = {
                "t_s": normal.t_s,
                "slip_mm_s": normal.slip_measured_mm_s[0],
                "force_mn": normal.force_measured_mn[0],
                "voltage_v": normal.voltage_v[0],
            }
            curves.append((arrays, "-", "normal (no fault)"))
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
    return curves


def section56_results(plan: Plan, ep: ExperimentPlan, payloads: dict[str, Payload]) -> list[Any]:
    """Figures 5.16, 5.20, 5.23: learner 0's controllers of the experiment's runs, greedy, on the first
    condition (the standard pattern), one :class:`~nfgrip_cli.sim.results.SimResult` each."""
    from ..sim.metrics import compute_metrics
    from ..sim.results import SimResult
    from ..sim.rollout import rollout

    results = []
    for rp in ep.runs.values():
        if rp.judge_key is None:
            continue
        job = plan.judge[rp.judge_key]
        setup = job.conditions[0][1]
        model = learned_models(rp.start, payloads[rp.train_key][0])[0]
        ctrl = controllers_of(job, [model], payloads[rp.train_key])["learned 0"]
        tr = rollout(setup, ctrl)
        results.append(SimResult(rp.label, ep.condition_names[0], 0, compute_metrics(tr, setup), tr))
    return results


# ----------------------------------------------------------------------------- thresholds (claims 4-6)
THRESHOLD_CLAIMS = ("4", "5", "6")


def threshold_curves(ep: ExperimentPlan, payloads: dict[str, Payload]) -> list[tuple[str, dict[str, Any]]]:
    """What the thresholds figure draws: for each of the experiment's claims 4-6, ``(claim, {run id:
    curve numbers})`` (:func:`nfgrip_cli.repro.claims.curve_numbers`: per mass the median slip per height
    with its interval, and a*), the runs its rule reads; empty without a ``thresholds:`` grid."""
    if ep.spec.thresholds is None:
        return []
    out = []
    for claim in ep.spec.claims:
        if claim not in THRESHOLD_CLAIMS:
            continue
        per: dict[str, Any] = {}
        for rid in cl.CLAIM_RUNS[claim]:
            if rid not in ep.runs or ep.runs[rid].judge_key is None:
                continue
            c = run_outcome(ep, rid, payloads).curves
            if c is not None:
                per[rid] = cl.curve_numbers(c)
        if per:
            out.append((claim, per))
    return out
