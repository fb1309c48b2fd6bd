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
    held = tr_arrays.get("held")
    after = {n: payloads[key][0]["held"][n:] for n, key in rp.variants.items() if "held" in payloads[key][0]}
    return cl.RunOutcome(
        label=rp.label,
        held=None if held is None else held[rp.healthy :],
        diverged=tr_arrays.get("diverged"),
        judged=judged,
        printed=printed,
        possible_rules=int(rp.start.n_possible_rules),
        nonzero_rules=nonzero,
        healthy=rp.healthy,
        after_fault=after,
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
    if t.uniform_run is not None:  # the control: the same table learned from uniform confidences
        up = ep.runs[t.uniform_run]
        Wu = np.stack([_block(m, t.part).weights for m in learned_models(up.start, payloads[up.train_key][0])])
        if Wu.shape[1:] != pw.shape:
            raise ValueError(
                f"{t.title}: run {t.uniform_run}'s table {Wu.shape[1:]} is not the printed one's {pw.shape}"
            )
        rho_u, _, _ = _rank_agreement(printed, Wu, _block(up.start, t.part))
        comp = dataclasses.replace(
            comp, rho_uniform=np.array(rho_u), named_uniform=_named_cells(t, printed, Wu), uniform_run=t.uniform_run
        )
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
        if rp.healthy:
            d["healthy_interactions"] = rp.healthy
            d["held_healthy_phase"] = float(np.mean(payloads[rp.train_key][0]["held"][: rp.healthy]))
        if o.after_fault:  # held from the fault's interaction on, per healthy phase
            d["held_per_interaction_by_healthy"] = {
                str(n): [float(np.mean(h)) for h in held] for n, held in o.after_fault.items()
            }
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
    claims = cl.combine(per, {ep.spec.name: ep.seeds for ep in plan.experiments})
    report: dict[str, Any] = {
        "calibration": calibration_dict(plan, payloads),
        "nfgrip_version": __version__,
        "code_sha256": code_digest(),
        "quick": plan.quick,
        "verdict_rule": cl.VERDICT_RULE,
        "claims": claims,
        "experiments": exps,
    }
    if plan.agreement is not None:
        from .preview import preview

        data, why, digests = plan.agreement
        report["preview"] = preview(claims, digests, data, why)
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
"""(``t_s`` ``(T,)`` and the panels' arrays, each ``(runs, T)``; line style; label)"""

FIGURE_NEEDS: dict[str, dict[str, cl.RunNeed]] = {
    "5.10": {"supervised": cl.RunNeed(cl.ONLINE, None, 1)},
    "5.11": {"reinforcement": cl.RunNeed(cl.ONLINE, None, 6)},
    "5.12": {"hybrid": cl.RunNeed(cl.ONLINE, None, 2), "supervised": cl.RunNeed(cl.ONLINE, None, 2)},
}
"""the runs Figures 5.10-5.12 draw (:func:`online_figure_data`): every learner's traces of the interaction
with the failure (5.10), the 1st and 5th after it (5.11), the 1st after it (5.12)"""
FIGURE_CONDITIONS = ("5.16", "5.20", "5.23")
"""the figures that draw every run on one of the experiment's conditions (:func:`section56_figure_data`)"""
NO_DIFFERENCE_MM = 0.5
"""runs whose median acceleration slip differ by less than this (mm) on every condition do not differ"""


def stack_traces(traces: Sequence[Any]) -> Any:
    """One :class:`~nfgrip_cli.sim.trace.Trace` of the runs of ``traces`` (one time axis), in order."""
    first = traces[0]
    changes = {
        f.name: np.concatenate([getattr(t, f.name) for t in traces])
        for f in dataclasses.fields(first)
        if f.name not in ("t_s", "end_s")
    }
    return dataclasses.replace(first, **changes)


def _noise(setup: Any, seeds: Sequence[int]) -> list[np.random.Generator]:
    """Each seed's sensor noise of a trial of ``setup`` (as a judging run's)."""
    from ..seeding import streams

    return [streams(int(s), setup.seed, 0)["sensor_noise"] for s in seeds]


@dataclass
class OnlineFigure:
    """What one of Figures 5.10-5.12 draws (:func:`online_figure_data`)."""

    curves: list[Curve]
    """the interactions drawn, every learner's (median and interquartile band)"""
    true_signals: bool
    """the curves hold the plant's true signals (a re-simulation: ``slip_path_mm``, ``force_true_mn``,
    ``force_measured_mn``, ``voltage_v``) rather than what a learner measured while learning (``slip_mm_s``,
    ``force_mn``, ``voltage_v``)"""
    faults: list[Any] = dataclasses.field(default_factory=list)
    """sensor faults to mark (``Fault``: start, sensor, kind)"""
    failures: list[tuple[str, Any, int]] = dataclasses.field(default_factory=list)
    """(label, failure times (s, NaN: none), of how many learners) to mark"""
    reference: Curve | None = None
    """the printed start controller in the same interaction (thin line)"""
    note: str = ""


def online_figure_data(plan: Plan, ep: ExperimentPlan, payloads: dict[str, Payload]) -> OnlineFigure:
    """Figures 5.10-5.12 over every seed of the experiment.

    5.10: the frozen supervised controller re-simulated for the scenario's whole duration (past the drop;
    the trial's interactions may be shorter), without the fault and with it (:func:`frozen_figure`).
    5.11: the reinforcement learner in the 1st and the 5th interaction after the failure; 5.12: the hybrid
    and the supervised controller in the 1st after it (:func:`learners_figure`).
    """
    fig_id = ep.spec.figure
    seeds = list(ep.seeds)

    def source(rid: str) -> Any:
        return plan.train[ep.runs[rid].train_key].config.source

    def trace(rid: str, i: int) -> dict[str, Any] | None:
        arrays, meta = payloads[ep.runs[rid].train_key]
        if i >= meta.get("traces", 0):
            return None
        return {k: arrays[f"trace{i}_{k}"] for k in ("t_s", "slip_mm_s", "force_mn", "voltage_v", "failed")}

    if fig_id == "5.10":
        return frozen_figure(ep.runs["supervised"].start, source("supervised"), seeds)
    picks: list[tuple[str, int, str, str]] = []
    if fig_id == "5.11":
        h = getattr(source("reinforcement"), "healthy", 0)
        picks = [
            ("reinforcement", h + 1, "-", "1st interaction after the failure"),
            ("reinforcement", h + 5, "--", "5th after the failure"),
        ]
    elif fig_id == "5.12":
        h = getattr(source("hybrid"), "healthy", 0)
        picks = [
            ("hybrid", h + 1, "-", "hybrid, 1st interaction after the failure"),
            ("supervised", h + 1, "--", "supervised (frozen), 1st after the failure"),
        ]
    picks = [p for p in picks if p[0] in ep.runs]
    curves = [(t, style, label) for rid, i, style, label in picks if (t := trace(rid, i)) is not None]
    if not picks:
        return OnlineFigure([], False)
    rid, i = picks[0][0], picks[0][1]
    rp = ep.runs[rid]
    return learners_figure(curves, source(rid).schedule()(i), rp.start, rp.start_name, seeds)


def frozen_figure(start: Any, source: Any, seeds: Sequence[int]) -> OnlineFigure:
    """Figure 5.10: the start controller, frozen and greedy, on ``source``'s setup (an
    :class:`~nfgrip_cli.learn.train.OnlineSource`) for the scenario's own duration (at least the
    interaction's), without its faults and with them, one run per seed's sensor noise: true slip distance,
    applied voltage, true and measured force, the drops."""
    from ..sim.controllers import NetworkController
    from ..sim.rollout import rollout

    full = getattr(source, "scenario_s", None) or source.setup.duration_s
    setup = dataclasses.replace(source.setup, duration_s=max(full, source.setup.duration_s))
    ctrl = NetworkController(start, "supervised")
    out = OnlineFigure([], True, list(setup.faults))
    for faults, style, label in (((), "-", "normal (no fault)"), (setup.faults, "--", "sensor failure")):
        s = dataclasses.replace(setup, faults=faults)
        tr = rollout(s, ctrl, len(seeds), _noise(s, seeds))
        data = {
            "t_s": tr.t_s,
            "slip_path_mm": tr.slip_path_mm,
            "force_true_mn": tr.force_true_mn,
            "force_measured_mn": tr.force_measured_mn,
            "voltage_v": tr.voltage_v,
        }
        out.curves.append((data, style, label))
        held = int((~tr.dropped & ~tr.crushed).sum())
        out.failures.append((f"drop, {label}", tr.dropped_at_s, len(seeds)))
        out.note += f"{label}: held {held} of {len(seeds)}; "
    out.note += f"the scenario's {setup.duration_s:g} s (the trial's interactions: {source.setup.duration_s:g} s)"
    return out


def learners_figure(
    curves: Sequence[Curve], setup: Any, start: Any, start_name: str, seeds: Sequence[int]
) -> OnlineFigure:
    """Figures 5.11 and 5.12: training traces (:class:`~nfgrip_cli.experiments.compare.TraceRecorder`'s)
    of every learner, their failures, and the printed start controller greedy in the interaction of
    ``setup`` (the first curve's) as the reference."""
    from ..sim.controllers import NetworkController
    from ..sim.rollout import rollout

    out = OnlineFigure(list(curves), False, list(setup.faults))
    for t, _, label in curves:
        f = np.asarray(t["failed"]) > 0.5
        times = np.broadcast_to(t["t_s"], f.shape)[f]
        out.failures.append((f"failures (each a re-grip), {label.split(',')[0]}", times, len(seeds)))
    tr = rollout(setup, NetworkController(start, "printed"), len(seeds), _noise(setup, seeds))
    data = {"t_s": tr.t_s, "slip_mm_s": tr.slip_measured_mm_s, "force_mn": tr.force_measured_mn,
            "voltage_v": tr.voltage_v}  # fmt: skip
    out.reference = (data, ":", f"printed start ({start_name}), same interaction, greedy")
    return out


@dataclass
class Section56Figure:
    """What one of Figures 5.16, 5.20, 5.23 draws (:func:`section56_figure_data`)."""

    condition: str
    reason: str
    """why this condition (the largest difference, or that no condition shows one)"""
    results: list[Any]
    """per run: every learner's greedy controller on the condition (a batch of seeds)"""
    printed: list[Any]
    """per run: its printed start controller on the condition (the reference)"""
    accel_slip: dict[str, Any]
    """per run label: the learners' acceleration slip (mm) on the condition"""
    window: tuple[float, float] | None
    """the acceleration phase, s"""
    faults: list[Any] = dataclasses.field(default_factory=list)


def figure_condition(ep: ExperimentPlan, payloads: dict[str, Payload]) -> tuple[int, str]:
    """The condition Figures 5.16, 5.20 and 5.23 draw (:func:`pick_condition` over the judged runs)."""
    runs = [run_outcome(ep, rid, payloads) for rid, rp in ep.runs.items() if rp.judge_key is not None]
    slips = {r.label: {name: j.accel_slip_mm for name, j in r.judged.items()} for r in runs}
    return pick_condition(ep.condition_names, slips)


def pick_condition(conditions: Sequence[str], slips: dict[str, dict[str, Any]]) -> tuple[int, str]:
    """Where the runs' median acceleration slips (``slips[run][condition]``, mm per seed) differ most,
    with the reason; if they differ by less than :data:`NO_DIFFERENCE_MM` everywhere, the first
    condition, saying so."""
    best, spread = 0, -1.0
    for i, name in enumerate(conditions):
        meds = [float(np.nanmedian(v[name])) for v in slips.values() if name in v and np.isfinite(v[name]).any()]
        d = max(meds) - min(meds) if len(meds) > 1 else 0.0
        if d > spread + 1e-9:
            best, spread = i, d
    if spread < NO_DIFFERENCE_MM:
        return 0, (
            f"no difference: the runs' median acceleration slips differ by less than {NO_DIFFERENCE_MM:g} mm "
            "on every condition"
        )
    return best, f"the condition where the runs' median acceleration slips differ most ({spread:.1f} mm)"


def section56_figure_data(plan: Plan, ep: ExperimentPlan, payloads: dict[str, Payload]) -> Section56Figure:
    """Figures 5.16, 5.20, 5.23: every learner's greedy controller of each run and its printed start, on the
    condition of :func:`figure_condition`, judged as the report's tables are (the same runs)."""
    from ..experiments.grid import run_grid
    from ..sim.results import SimResult

    i, reason = figure_condition(ep, payloads)
    name = ep.condition_names[i]
    results, printed, slips = [], [], {}
    setup = None
    for rp in ep.runs.values():
        if rp.judge_key is None:
            continue
        job = plan.judge[rp.judge_key]
        setup = job.conditions[i][1]
        models = learned_models(rp.start, payloads[rp.train_key][0])
        ctrls = controllers_of(job, models, payloads[rp.train_key])
        start = job.printed if job.printed is not None else controllers_of(job, [job.start])["learned 0"]
        grid = run_grid({name: setup}, ctrls | {"printed": start}, [0], keep_traces=True)
        assert grid.traces is not None
        tr = stack_traces([grid.traces[(name, c)] for c in ctrls])
        from ..sim.metrics import compute_metrics

        results.append(SimResult(rp.label, name, 0, compute_metrics(tr, setup), tr))
        ptr = grid.traces[(name, "printed")]
        tag = rp.label.split(" ")[0] if rp.label.startswith("(") else rp.id
        printed.append(SimResult(f"printed start of {tag}", name, 0, grid.metrics[(name, "printed")], ptr))
        acc = [grid.metrics[(name, c)].phase_slip_mm.get("acceleration", np.array([np.nan]))[0] for c in ctrls]
        slips[rp.label] = np.array(acc, dtype=float)
    window = None
    if setup is not None and setup.accel_points:
        window = (setup.accel_points[0][0], setup.accel_points[-1][0])
    faults = list(setup.faults) if setup is not None else []
    return Section56Figure(name, reason, results, printed, slips, window, faults)


def learning_curves(ep: ExperimentPlan, payloads: dict[str, Payload]) -> list[tuple[str, Any]]:
    """(run label, held ``(interactions, seeds)``) of every on-line run of ``ep`` (the learning curves)."""
    out = []
    for rid in ep.runs:
        o = run_outcome(ep, rid, payloads)
        if o.held is not None and np.asarray(o.held).size:
            out.append((o.label, np.asarray(o.held, dtype=float)))
    return out


def wilson(k: Any, n: int, z: float = 1.96) -> tuple[Any, Any]:
    """The Wilson score interval (95 % for ``z`` 1.96) of ``k`` successes in ``n`` trials (arrays of ``k``)."""
    k = np.asarray(k, dtype=float)
    if n <= 0:
        return np.full(k.shape, np.nan), np.full(k.shape, np.nan)
    p = k / n
    d = 1 + z * z / n
    centre = (p + z * z / (2 * n)) / d
    half = z * np.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / d
    return np.maximum(centre - half, 0.0), np.minimum(centre + half, 1.0)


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
