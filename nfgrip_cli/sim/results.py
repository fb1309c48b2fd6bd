"""Simulation results as data: a labelled :class:`SimResult`, per-run rows with stable keys, statistics.

Rendering (rich tables, CSV, plots) lives in :mod:`nfgrip_cli.report`; it reads what is here.

Per-run keys (:func:`run_dict`; JSON-ready, NaN becomes None): ``outcome``, ``held``, ``dropped``,
``dropped_at_s``, ``crushed``, ``crushed_at_s``, ``slip_total_mm``, ``slip_phase_mm`` (per phase),
``peak_force_mn``, ``mean_force_mn``, ``time_in_state_s`` (per grip state), ``control_effort_vs``,
``path_error_m_s`` and ``path_lag_m`` (the cost of limiting the arm).
:func:`summary_dict` gives, for every numeric key, ``mean``, ``sd`` (sample standard deviation, ``ddof=1``;
0 for one run), ``min``, ``max`` and ``n`` (runs with a value).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from .metrics import Metrics
from .trace import Trace

UNITS = {"_mm": "mm", "_m_s": "m/s", "_s": "s", "_mn": "mN", "_vs": "V·s", "_m": "m"}
"""unit of a metric key, by its suffix"""


@dataclass
class SimResult:
    """One controller on one scenario over ``n`` seeded runs: metrics (``(n,)``) and, if kept, the trace."""

    rulebase: str
    scenario: str
    seed: int
    """the first run's seed (run ``i`` has seed ``seed + i``)"""
    metrics: Metrics
    trace: Trace | None = None


METRIC_KEYS = (
    "outcome",
    "held",
    "dropped",
    "dropped_at_s",
    "crushed",
    "crushed_at_s",
    "slip_total_mm",
    "peak_force_mn",
    "mean_force_mn",
    "control_effort_vs",
    "path_error_m_s",
    "path_lag_m",
)
"""the scalar keys of :func:`run_dict`"""
METRIC_GROUPS = {"time_in_state_s": ("not_touching", "slipping", "crushing", "OK")}
"""the nested keys of :func:`run_dict` with fixed members (``slip_phase_mm`` has the setup's phases)"""


def run_keys(phases: tuple[str, ...]) -> list[str]:
    """The keys of ``flat(run_dict(m, i))`` in order, for metrics with slip phases ``phases``."""
    keys = list(METRIC_KEYS[:7]) + [f"slip_phase_mm.{p}" for p in phases] + list(METRIC_KEYS[7:9])
    keys += [f"time_in_state_s.{s}" for s in METRIC_GROUPS["time_in_state_s"]]
    return keys + list(METRIC_KEYS[9:])


def _num(x: float) -> float | None:
    x = float(x)
    return None if math.isnan(x) else x


def run_dict(m: Metrics, i: int) -> dict[str, Any]:
    """The metrics of run ``i`` with stable keys (JSON-ready; NaN becomes None)."""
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
        "path_error_m_s": float(m.path_error_m_s[i]),
        "path_lag_m": float(m.path_lag_m[i]),
    }


def flat(d: dict[str, Any], prefix: str = "") -> dict[str, Any]:
    """Nested keys joined with dots: ``{"a": {"b": 1}}`` -> ``{"a.b": 1}``."""
    out: dict[str, Any] = {}
    for k, v in d.items():
        if isinstance(v, dict):
            out.update(flat(v, f"{prefix}{k}."))
        else:
            out[prefix + k] = v
    return out


def summary_dict(m: Metrics) -> dict[str, dict[str, float | None]]:
    """Mean, sample standard deviation (``sd``), min, max and count of every numeric metric over the runs."""
    runs = [flat(run_dict(m, i)) for i in range(len(m.outcome))]
    out: dict[str, dict[str, float | None]] = {}
    for key in runs[0]:
        if key == "outcome":
            continue
        vals = np.array([np.nan if r[key] is None else float(r[key]) for r in runs])
        ok = vals[~np.isnan(vals)]
        if ok.size == 0:
            out[key] = {"mean": None, "sd": None, "min": None, "max": None, "n": 0}
        else:
            out[key] = {
                "mean": float(ok.mean()),
                "sd": float(ok.std(ddof=1)) if ok.size > 1 else 0.0,
                "min": float(ok.min()),
                "max": float(ok.max()),
                "n": int(ok.size),
            }
    return out


def result_dict(r: SimResult) -> dict[str, Any]:
    """A result with stable keys: one run inline; several under ``runs`` with a ``summary``."""
    n = len(r.metrics.outcome)
    d: dict[str, Any] = {"rulebase": r.rulebase, "scenario": r.scenario, "seed": r.seed, "n_runs": n}
    runs = [run_dict(r.metrics, i) for i in range(n)]
    if n == 1:
        d.update(runs[0])
    else:
        d["runs"] = runs
        d["summary"] = summary_dict(r.metrics)
    return d


def metric_label(key: str) -> str:
    """``slip_phase_mm.pulse_1`` -> ``slip phase pulse_1 (mm)``: the group's unit suffix, in brackets."""
    group, _, member = key.partition(".")
    for suf, unit in UNITS.items():
        if group.endswith(suf):
            return f"{group[: -len(suf)]} {member}".strip().replace("_", " ") + f" ({unit})"
    return key.replace("_", " ")


def outcome_text(m: Metrics, i: int) -> str:
    """``held``, ``dropped at 6.130 s``, ``crushed at ...``, ``not settled at the end`` for run ``i``."""
    parts = []
    if m.dropped[i]:
        parts.append(f"dropped at {m.dropped_at_s[i]:.3f} s")
    if m.crushed[i]:
        parts.append(f"crushed at {m.crushed_at_s[i]:.3f} s")
    if not parts and not m.held[i]:
        parts.append("not settled at the end (still slipping or releasing)")
    return ", ".join(parts) or "held"
