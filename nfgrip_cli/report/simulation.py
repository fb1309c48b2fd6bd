"""Rendering of simulation results: rich tables and the trace CSV (the data is :mod:`nfgrip_cli.sim.results`)."""

from __future__ import annotations

from collections.abc import Iterator, Sequence

from rich.console import Console
from rich.table import Table

from ..plant.gripper import GRIP_STATE_NAMES
from ..sim.results import SimResult, flat, metric_label, outcome_text, run_dict, summary_dict
from ..sim.signals import TRACE_SIGNALS
from ..tabular import csv_rows, fmt_float, to_csv
from .console import safe

_OUTCOME_KEYS = ("outcome", "held", "dropped", "dropped_at_s", "crushed", "crushed_at_s")


def print_results(console: Console, results: Sequence[SimResult]) -> None:
    """One table per scenario, one column per rule base: a run's metrics, or mean ± sd [min, max] of many."""
    by_scenario: dict[str, list[SimResult]] = {}
    for r in results:
        by_scenario.setdefault(r.scenario, []).append(r)
    for scen, group in by_scenario.items():
        n = len(group[0].metrics.outcome)
        title = f"scenario {scen}" + (f" — {n} seeded runs: mean ± sd [min, max]" if n > 1 else "")
        t = Table(title=safe(title), title_justify="left")
        t.add_column("metric")
        for r in group:
            t.add_column(safe(r.rulebase), justify="right")
        if n == 1:
            rows = [flat(run_dict(r.metrics, 0)) for r in group]
            t.add_row("outcome", *[outcome_text(r.metrics, 0) for r in group])
            for key in rows[0]:
                if key not in _OUTCOME_KEYS:
                    t.add_row(safe(metric_label(key)), *[safe(_fmt(row[key])) for row in rows])
        else:
            sums = [summary_dict(r.metrics) for r in group]
            outcomes = []
            for r in group:
                m = r.metrics
                outcomes.append(
                    f"held {int(m.held.sum())}/{n}, dropped {int(m.dropped.sum())}, crushed {int(m.crushed.sum())}"
                )
            t.add_row("outcomes", *outcomes)
            for key in sums[0]:
                if key not in ("held", "dropped", "crushed"):
                    t.add_row(safe(metric_label(key)), *[safe(_fmt_summary(s[key])) for s in sums])
        console.print(t)


def _fmt(v: object) -> str:
    if v is None:
        return "–"
    if isinstance(v, bool):
        return "yes" if v else "no"
    if isinstance(v, float):
        return f"{v:.4g}"
    return str(v)


def _fmt_summary(s: dict[str, float | None]) -> str:
    if s["mean"] is None:
        return "–"
    return f"{s['mean']:.4g} ± {s['sd']:.2g} [{s['min']:.4g}, {s['max']:.4g}]"


TRACE_COLUMNS = (
    "rulebase",
    "scenario",
    "run",
    "t [s]",
    *(f"{s.column} [{s.unit}]" for s in TRACE_SIGNALS),
    "state",
)


def trace_csv(results: Sequence[SimResult]) -> str:
    """Every kept trace as CSV: one row per element and sample, the signals of the registry, units in the header."""
    return "".join(iter_trace_csv(results))


def iter_trace_csv(results: Sequence[SimResult]) -> Iterator[str]:
    """The trace CSV in chunks (one run at a time), so a long or many-seeded trace is never one string."""
    yield to_csv(TRACE_COLUMNS, [])
    for r in results:
        tr = r.trace
        if tr is None:
            continue
        signals = [getattr(tr, s.attr) for s in TRACE_SIGNALS]
        for b in range(tr.batch):
            rows: list[list[object]] = []
            for k, t in enumerate(tr.t_s):
                rows.append(
                    [r.rulebase, r.scenario, b, fmt_float(t)]
                    + [fmt_float(x[b, k]) for x in signals]
                    + [GRIP_STATE_NAMES[int(tr.grip_state[b, k])]]
                )
            yield csv_rows(rows)
