"""What ``nfgrip reproduce`` needs of an experiment beyond its own file, checked when its jobs are planned:
by ``nfgrip validate`` and by ``reproduce`` before any work, each problem at its place in the file.

* every claim's runs have the interactions its rule reads (claim 2: interaction 6, the fifth after the
  failure), with ``--quick``'s shorter budgets too (:data:`~nfgrip_cli.repro.claims.CLAIM_NEEDS`);
* a figure's runs are declared, are trials of interactions and have the interactions it draws; Figures
  5.16, 5.20 and 5.23 draw the first condition (:data:`~nfgrip_cli.repro.results.FIGURE_NEEDS`);
* a table's printed rule base reads, and has the structure of what its run learns (the same inputs and
  sets, the same output sets; ``part`` for a hierarchy, and only for one); its named cells name every
  input by a set of that input and ``then`` an output set of the printed table.
"""

from __future__ import annotations

from typing import Any

from ..errors import NfgripError, Problem, SpecError
from .claims import CLAIM_NEEDS, CLAIM_OPTIONAL, RunNeed
from .plan import ExperimentPlan, RunPlan, relative_name


def experiment_problems(ep: ExperimentPlan, quick: bool) -> tuple[list[Problem], list[Any]]:
    """The problems of a planned experiment (none: ``reproduce`` can run it to the report), and each
    table's printed rule base, built (None where it does not read)."""
    problems: list[Problem] = []
    _claims(ep, quick, problems)
    _figure(ep, quick, problems)
    printed = [_table(ep, i, t, problems) for i, t in enumerate(ep.spec.tables)]
    return problems, printed


def _run_loc(ep: ExperimentPlan, rid: str) -> tuple[int, Any]:
    ids = [r.id for r in ep.spec.runs]
    i = ids.index(rid)
    return i, ep.spec.runs[i]


def _interactions(ep: ExperimentPlan, rid: str, need: RunNeed, reader: str, quick: bool) -> Problem | None:
    """Run ``rid`` has fewer interactions than ``need`` (``reader`` reads them): where and why."""
    rp: RunPlan = ep.runs[rid]
    if rp.interactions >= need.interactions:
        return None
    i, r = _run_loc(ep, rid)
    field = "interactions" if r.interactions is not None else "minutes" if r.minutes is not None else ""
    budget = f"{rp.interactions} interaction(s)" + (" with --quick" if quick and rp.minutes is not None else "")
    loc = f"runs[{i}]" + (f".{field}" if field else "")
    return Problem(loc, f"{reader} reads interaction {need.interactions} of run {rid!r}: it has {budget}")


def _claims(ep: ExperimentPlan, quick: bool, problems: list[Problem]) -> None:
    for claim in ep.spec.claims:
        optional = {rid: need for rid, (_, need) in CLAIM_OPTIONAL.get(claim, {}).items() if rid in ep.runs}
        for rid, need in (CLAIM_NEEDS[claim] | optional).items():
            p = _interactions(ep, rid, need, f"claim {claim}", quick)
            if p is not None:
                problems.append(p)


def _figure(ep: ExperimentPlan, quick: bool, problems: list[Problem]) -> None:
    from .results import FIGURE_CONDITIONS, FIGURE_NEEDS

    fig = ep.spec.figure
    if fig is None:
        return
    if fig in FIGURE_CONDITIONS and not ep.spec.conditions:
        problems.append(Problem("figure", f"Figure {fig} draws the runs on the first condition: declare one"))
    for rid, need in FIGURE_NEEDS.get(fig, {}).items():
        if rid not in ep.runs:
            problems.append(Problem("figure", f"Figure {fig} draws run {rid!r}: not declared"))
            continue
        i, r = _run_loc(ep, rid)
        if need.methods is not None and r.method not in need.methods:
            problems.append(
                Problem(
                    f"runs[{i}].method",
                    f"Figure {fig} draws the interactions of run {rid!r}: method {' or '.join(need.methods)}, "
                    f"not {r.method}",
                )
            )
            continue
        p = _interactions(ep, rid, need, f"Figure {fig}", quick)
        if p is not None:
            problems.append(p)


def _structure(net: Any) -> tuple[Any, ...]:
    return tuple((p.name, p.names) for p in net.inputs), tuple(net.output_names)


def _describe(net: Any) -> str:
    ins = " x ".join(f"{p.name} ({len(p.names)} sets)" for p in net.inputs)
    return f"{ins} -> {net.output_name} ({len(net.output_names)} sets)"


def _table(ep: ExperimentPlan, i: int, t: Any, problems: list[Problem]) -> Any:
    """Table ``i``'s printed rule base built, its problems appended (None if it does not read)."""
    from ..build import network_from_spec
    from ..fuzzy import FuzzyNetwork
    from ..resources import resolve
    from ..specs import load_spec

    try:
        name = relative_name(ep.loaded.path.parent, t.printed) or t.printed
        printed = network_from_spec(load_spec(resolve(name, "rulebases"), expect="rulebase").spec)
    except NfgripError as e:
        text = "; ".join(p.render(e.file) for p in e.problems) if isinstance(e, SpecError) else str(e)
        problems.append(Problem(f"tables[{i}].printed", text))
        return None
    for rid in dict.fromkeys(r for r in (t.run, t.uniform_run) if r is not None and r in ep.runs):
        start = ep.runs[rid].start
        flat = isinstance(start, FuzzyNetwork)
        if t.part is not None and flat:
            problems.append(
                Problem(
                    f"tables[{i}].part",
                    f"run {rid!r} learns one rule base ({_describe(start)}): it has no subnetwork {t.part}",
                )
            )
        elif t.part is None and not flat:
            problems.append(Problem(f"tables[{i}]", f"run {rid!r} learns a hierarchy: give part: a or b"))
        else:
            block = start if t.part is None else (start.a if t.part == "a" else start.b)
            if _structure(block) != _structure(printed):
                what = "" if t.part is None else f" (subnetwork {t.part})"
                problems.append(
                    Problem(
                        f"tables[{i}].printed",
                        f"{t.printed} is {_describe(printed)}; run {rid!r} learns {_describe(block)}{what}",
                    )
                )
    for j, cell in enumerate(t.named_cells):
        problems += _named_cell(f"tables[{i}].named_cells[{j}]", cell, t.printed, printed)
    return printed


def _named_cell(loc: str, cell: dict[str, str], table: str, printed: Any) -> list[Problem]:
    """A named cell of the printed table: every input by one of its sets, ``then`` one of the output's."""
    out: list[Problem] = []
    sets = {p.name: p.names for p in printed.inputs}
    for k, v in cell.items():
        if k == "then":
            if v not in printed.output_names:
                known = ", ".join(printed.output_names)
                out.append(Problem(loc, f"then: {v!r} is not an output set of {table} ({known})"))
        elif k not in sets:
            out.append(Problem(loc, f"{k!r} is not an input of {table} ({', '.join(sets)})"))
        elif v not in sets[k]:
            out.append(Problem(loc, f"{k}: {v!r} is not a set of {k} ({', '.join(sets[k])})"))
    missing = [n for n in sets if n not in cell]
    if missing:
        out.append(Problem(loc, f"names no set of {', '.join(missing)}: a cell names a set of every input"))
    return out
