"""Simulation results as plain dicts (for JSON), rich tables and trace CSV."""

from __future__ import annotations

import math
from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from rich.console import Console
from rich.markup import escape
from rich.table import Table

from ..plant.gripper import GRIP_STATE_NAMES
from ..sim.metrics import Metrics
from ..sim.rollout import Trace
from ..tabular import csv_rows, fmt_float, to_csv


@dataclass
class SimResult:
    rulebase: str
    scenario: str
    seed: int
    trace: Trace
    metrics: Metrics


def _num(x: float) -> float | None:
    x = float(x)
    return None if math.isnan(x) else x


def run_dict(m: Metrics, i: int) -> dict[str, Any]:
    """The metrics of run ``i`` with stable keys (JSON-ready; NaN becomes null)."""
    return {
        "outcome": str(m.outcome[i]),
        "held": bool(m.held[i]),
        "dropped": bool(m.dropped[i]),
        "dropped_at_s": _num(m.dropped_at_s[i]),
        "crushed": bool(m.crushed[i]),
        "crushed_at_s": _num(m.crushed_at_s[i]),
        "slip_total_mm": float(m.slip_total_mm[i]),
        "slip_phase_mm": {k: float(v[i]) for k, v in m.phase_slip_mm.items()},
        "peak_force_mn": _num(m.peak_force_mn[i]),
        "mean_force_mn": _num(m.mean_force_mn[i]),
        "time_in_state_s": {
            "not_touching": float(m.time_not_touching_s[i]),
            "slipping": float(m.time_slipping_s[i]),
            "crushing": float(m.time_crushing_s[i]),
            "OK": float(m.time_ok_s[i]),
        },
        "control_effort_vs": float(m.control_effort_vs[i]),
    }


def _flat(d: dict[str, Any], prefix: str = "") -> dict[str, Any]:
    out: dict[str, Any] = {}
    for k, v in d.items():
        if isinstance(v, dict):
            out.update(_flat(v, f"{prefix}{k}."))
        else:
            out[prefix + k] = v
    return out


def summary_dict(m: Metrics) -> dict[str, dict[str, float | None]]:
    """Mean, standard deviation, min and max of every numeric metric over the batch."""
    runs = [_flat(run_dict(m, i)) for i in range(len(m.outcome))]
    out: dict[str, dict[str, float | None]] = {}
    for key in runs[0]:
        if key == "outcome":
            continue
        vals = np.array([np.nan if r[key] is None else float(r[key]) for r in runs])
        ok = vals[~np.isnan(vals)]
        if ok.size == 0:
            out[key] = {"mean": None, "std": None, "min": None, "max": None, "n": 0}
        else:
            out[key] = {
                "mean": float(ok.mean()),
                "std": float(ok.std(ddof=1)) if ok.size > 1 else 0.0,
                "min": float(ok.min()),
                "max": float(ok.max()),
                "n": int(ok.size),
            }
    return out


def result_dict(r: SimResult) -> dict[str, Any]:
    n = len(r.metrics.outcome)
    d: dict[str, Any] = {"rulebase": r.rulebase, "scenario": r.scenario, "seed": r.seed, "n_runs": n}
    runs = [run_dict(r.metrics, i) for i in range(n)]
    if n == 1:
        d.update(runs[0])
    else:
        d["runs"] = runs
        d["summary"] = summary_dict(r.metrics)
    return d


def _outcome_text(m: Metrics, i: int) -> str:
    parts = []
    if m.dropped[i]:
        parts.append(f"dropped at {m.dropped_at_s[i]:.3f} s")
    if m.crushed[i]:
        parts.append(f"crushed at {m.crushed_at_s[i]:.3f} s")
    return ", ".join(parts) or "held"


def print_results(console: Console, results: Sequence[SimResult]) -> None:
    by_scenario: dict[str, list[SimResult]] = {}
    for r in results:
        by_scenario.setdefault(r.scenario, []).append(r)
    for scen, group in by_scenario.items():
        n = len(group[0].metrics.outcome)
        title = f"scenario {escape(scen)}" + (f" — {n} seeded runs: mean ± sd [min, max]" if n > 1 else "")
        t = Table(title=title, title_justify="left")
        t.add_column("metric")
        for r in group:
            t.add_column(escape(r.rulebase), justify="right")
        if n == 1:
            rows = [run_dict(r.metrics, 0) for r in group]
            flat = [_flat(x) for x in rows]
            t.add_row("outcome", *[_outcome_text(r.metrics, 0) for r in group])
            for key in flat[0]:
                if key in ("outcome", "held", "dropped", "dropped_at_s", "crushed", "crushed_at_s"):
                    continue
                t.add_row(escape(_label(key)), *[escape(_fmt(f[key])) for f in flat])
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
                if key in ("held", "dropped", "crushed"):
                    continue
                t.add_row(escape(_label(key)), *[escape(_fmt_summary(s[key])) for s in sums])
        console.print(t)


_UNITS = {"_mm": " (mm)", "_s": " (s)", "_mn": " (mN)", "_vs": " (V·s)"}


def _label(key: str) -> str:
    """``slip_phase_mm.pulse_1`` -> ``slip_phase pulse_1 (mm)``: the unit suffix of the group, in brackets."""
    group, _, member = key.partition(".")
    for suf, unit in _UNITS.items():
        if group.endswith(suf):
            return f"{group[: -len(suf)]} {member}".strip().replace("_", " ") + unit
    return key.replace("_", " ")


def _fmt(v: Any) -> str:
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
    return f"{s['mean']:.4g} ± {s['std']:.2g} [{s['min']:.4g}, {s['max']:.4g}]"


TRACE_COLUMNS = (
    "rulebase",
    "scenario",
    "run",
    "t [s]",
    "slip_true [mm/s]",
    "slip_measured [mm/s]",
    "force_true [mN]",
    "force_measured [mN]",
    "voltage [V]",
    "acceleration [m/s^2]",
    "acceleration_measured [m/s^2]",
    "slip_position [mm]",
    "state",
)


def trace_csv(results: Sequence[SimResult]) -> str:
    return "".join(iter_trace_csv(results))


def iter_trace_csv(results: Sequence[SimResult]) -> Iterator[str]:
    """The trace CSV in chunks (one run at a time), so a long or many-seeded trace is never one string."""
    yield to_csv(TRACE_COLUMNS, [])
    for r in results:
        tr = r.trace
        for b in range(tr.batch):
            rows: list[list[object]] = []
            for k, t in enumerate(tr.t_s):
                rows.append(
                    [
                        r.rulebase,
                        r.scenario,
                        b,
                        fmt_float(t),
                        fmt_float(tr.slip_true_mm_s[b, k]),
                        fmt_float(tr.slip_measured_mm_s[b, k]),
                        fmt_float(tr.force_true_mn[b, k]),
                        fmt_float(tr.force_measured_mn[b, k]),
                        fmt_float(tr.voltage_v[b, k]),
                        fmt_float(tr.accel_m_s2[b, k]),
                        fmt_float(tr.accel_measured_m_s2[b, k]),
                        fmt_float(tr.slip_position_mm[b, k]),
                        GRIP_STATE_NAMES[int(tr.grip_state[b, k])],
                    ]
                )
            yield csv_rows(rows)
