"""Per-kind summaries for ``nfgrip validate`` (plain data; the CLI renders it)."""

from __future__ import annotations

from collections.abc import Callable
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:  # the kinds' models are imported with the files that need them (start-up time)
    from ..specs import Loaded
    from ..specs.mdp import MdpSpec
    from ..specs.rulebase import RulebaseSpec
    from ..specs.scenario import ScenarioSpec
    from ..specs.sweep import SweepSpec

Describer = Callable[[Any], dict[str, Any]]
DESCRIBERS: dict[str, Describer] = {}


def describer(kind: str) -> Callable[[Describer], Describer]:
    def deco(fn: Describer) -> Describer:
        DESCRIBERS[kind] = fn
        return fn

    return deco


@describer("rulebase")
def _rulebase(spec: RulebaseSpec) -> dict[str, Any]:
    return {
        "name": spec.name,
        "inputs": {i.name: {"unit": i.unit, "range": list(i.range), "sets": i.set_names()} for i in spec.inputs},
        "output": {"name": spec.output.name, "unit": spec.output.unit, "sets": list(spec.output.sets)},
        "antecedents": spec.n_antecedents(),
        "possible_rules": spec.n_possible_rules(),
        "listed_rules": len(spec.rules),
        "listed_consequents": spec.n_listed_weights(),
    }


def describe(loaded: Loaded) -> dict[str, Any]:
    fn = DESCRIBERS.get(loaded.kind)
    base: dict[str, Any] = {"file": str(loaded.path), "kind": loaded.kind, "ok": True}
    if loaded.kind in ("hierarchy", "limiter"):
        base.update(_composite(loaded))
    elif loaded.kind == "experiment":
        base.update(_experiment(loaded))
    elif loaded.kind == "study":
        base.update(_study(loaded))
    elif fn is not None:
        base.update(fn(loaded.spec))
    base["warnings"] = loaded.render_warnings()
    return base


@describer("scenario")
def _scenario(spec: ScenarioSpec) -> dict[str, Any]:
    d = spec.disturbances
    return {
        "name": spec.name,
        "duration_s": spec.duration_s,
        "object": f"{spec.object.mass_kg} kg, mu_s {spec.object.mu_static}, crush {spec.object.crush_force_n} N",
        "pulses": [f"{p.force_n:+g} N at {p.start_s:g} s for {p.width_s * 1000:g} ms" for p in d.pulses],
        "acceleration": (
            f"{len(d.acceleration.blocks)} block(s)"
            if d.acceleration.blocks
            else f"{len(d.acceleration.points)} point(s)"
        ),
        "faults": [
            f"{f.sensor} {f.kind}" + (f" {f.value:g}" if f.value is not None else "") + f" from {f.start_s:g} s"
            for f in spec.faults
        ],
    }


@describer("mdp")
def _mdp(spec: MdpSpec) -> dict[str, Any]:
    st, cr = spec.states, spec.states.crushing
    crushing = "operator's flag" if cr.by == "operator" else f"force > {cr.force_above_mn:g} mN"
    p = spec.parameters

    def reward(r: Any) -> str:
        from ..specs.mdp import TimedReward

        if isinstance(r, TimedReward):
            return f"{r.timed:g}(1+t)"
        if r == "ok":
            return f"ok: {spec.ok_reward.c:g}(F_max-F)/F_max(1+t), F_max {spec.ok_reward.f_max_mn:g} mN"
        if r == "never":
            return f"never ({spec.never_expected_reward:g})"
        return f"{float(r):g}"

    out: dict[str, Any] = {
        "name": spec.name,
        "start": spec.start,
        "states": {
            "not_touching": f"force <= {st.not_touching.force_at_most_mn:g} mN",
            "crushing": crushing,
            "slipping": f"slip > {st.slipping.slip_above_mm_s:g} mm/s",
            "OK": "otherwise",
        },
        "actions": {"grip": f"voltage > {spec.actions.grip.voltage_above_v:g} V", "release": "otherwise"},
        "parameters": {"alpha": p.alpha, "beta": p.beta, "rest": round(1.0 - p.alpha - p.beta, 12)},
        "never_expected_reward": spec.never_expected_reward,
        "arcs": len(spec.arcs),
    }
    # one line per action node (plain strings: no brackets, which a console would read as markup)
    for arc in spec.arcs:
        node = f"{arc.from_} --{arc.action}-->"
        p_ = spec.probability(arc.probability)
        shown = f"{arc.probability} = {p_:g}" if isinstance(arc.probability, str) else f"{p_:g}"
        entry = f"{arc.to} (p {shown}, r {reward(arc.reward)})"
        out[node] = f"{out[node]}, {entry}" if node in out else entry
    return out


@describer("sweep")
def _sweep(spec: SweepSpec) -> dict[str, Any]:
    sizes = [len(p.value_list()) for p in spec.parameters]
    setups = 1
    for n in sizes:
        setups *= n
    return {
        "name": spec.name,
        "scenario": spec.scenario,
        "controllers": ", ".join(spec.controllers),  # a string: rich reads "[table-..." as markup
        "parameters": {p.path: f"{n} value(s)" for p, n in zip(spec.parameters, sizes, strict=True)},
        "runs": f"{setups * len(spec.controllers) * spec.seeds} ({setups} setups x {len(spec.controllers)} "
        f"controllers x {spec.seeds} seeds)",
        "metrics": ", ".join(spec.metrics),
    }


def _composite(loaded: Loaded) -> dict[str, Any]:
    """A hierarchy or a limiter with the rule bases it names loaded: inputs and the rule counts."""
    from ..build import load_controller

    c = load_controller(str(loaded.path))
    m = c.model
    out: dict[str, Any] = {"name": loaded.spec.name, "inputs": ", ".join(m.input_names)}
    if loaded.kind == "hierarchy":
        a, b = loaded.spec.a, loaded.spec.b
        out["subnetworks"] = (
            f"A {a} ({m.a.n_antecedents} antecedents, {m.a.n_possible_rules} possible rules), "
            f"B {b} ({m.b.n_antecedents}, {m.b.n_possible_rules})"
        )
        out["antecedents"] = m.n_antecedents
        out["possible_rules"] = m.n_possible_rules
    else:
        lim = c.limiter
        counts = f"{m.n_antecedents} antecedents, {m.n_possible_rules} possible rules"
        out["controller"] = f"{loaded.spec.controller} ({counts})"
        out["limiter"] = (
            f"{loaded.spec.limiter} ({', '.join(lim.input_names)} -> {lim.output_name}; "
            f"{lim.n_antecedents} antecedents, {lim.n_possible_rules} possible rules)"
        )
        out["antecedents"] = m.n_antecedents + lim.n_antecedents
        out["possible_rules"] = m.n_possible_rules + lim.n_possible_rules
    return out


def _experiment(loaded: Loaded) -> dict[str, Any]:
    """An experiment with every file it names read and its jobs built (nothing is run), as ``reproduce``
    and ``reproduce --quick`` plan it: what either would refuse is a problem here."""
    from ..repro.plan import build_plan

    spec = loaded.spec
    plan = build_plan([loaded], quick=False)
    build_plan([loaded], quick=True)  # shorter budgets: a claim may read interactions a quick run lacks
    ep = plan.experiments[0]
    runs = {}
    for r in ep.runs.values():
        if r.same_as is not None:
            runs[r.id] = f"the controllers of run {r.same_as}" + (f", limited by {r.limiter}" if r.limiter else "")
        elif r.method == "supervised":
            runs[r.id] = f"supervised from scratch ({r.start_name}'s structure) on the operator's recorded trials"
        else:
            mins = f" ({r.minutes:g} simulated min)" if r.minutes else ""
            runs[r.id] = f"{r.method} from {r.start_name}, {r.interactions} interactions{mins}"
    return {
        "name": spec.name,
        "reproduces": spec.reproduces,
        "claims": ", ".join(spec.claims) or "none",
        "seeds": f"{spec.seeds} (quick: {spec.quick.seeds})",
        "runs": runs,
        "conditions": ", ".join(c.name for c in spec.conditions) or "none",
        "tables": ", ".join(t.title for t in spec.tables) or "none",
        "jobs": f"{len(plan.train)} training, {len(plan.judge)} judging",
    }


def _study(loaded: Loaded) -> dict[str, Any]:
    """A study with every file it names read, every cell validated and its jobs built (nothing is run)."""
    from ..repro.study import plan_study, show
    from ..repro.study_results import metric_of

    spec = loaded.spec
    sp = plan_study(loaded)
    sel = spec.select
    return {
        "name": spec.name,
        "base": sp.base_name,
        "grid": {f: [show(v) for v in vs] for f, vs in zip(sp.fields, sp.values, strict=True)},
        "cells": len(sp.cells),
        "seeds": f"{spec.seeds} ({spec.seed}-{spec.seed + spec.seeds - 1}), {spec.seed_block} per job",
        "conditions": ", ".join(sp.conditions) or "none",
        "metric": metric_of(sp),
        "selection": "none"
        if sel is None
        else f"{sel.goal} {sel.statistic} {sel.metric}, then fresh seeds {sel.fresh.seed}-"
        f"{sel.fresh.seed + sel.fresh.seeds - 1}",
        "jobs": f"{len(sp.train)} training, {len(sp.judge)} judging",
    }
