"""Parameter sweeps: one setup per combination of parameter values, run as one experiment grid.

A :class:`SweepPlan` is plain data (built from a ``kind: sweep`` file by
:func:`nfgrip_cli.build.sweep_plan`): the varied parameters, their combinations in product order (the
first parameter varies slowest), one :class:`~nfgrip_cli.sim.setup.SimSetup` per combination, the
controllers, the seeds and the metric columns. :func:`run_sweep` runs it through
:func:`~nfgrip_cli.experiments.grid.run_grid` on any executor; :func:`sweep_rows` gives one row per run
(parameters, controller, seed, metrics) in a fixed order: combinations, then controllers, then seeds.
A run's numbers do not depend on the executor or the chunking (see :mod:`nfgrip_cli.experiments.grid`).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..sim.results import flat, run_dict
from ..sim.setup import Controller, SimSetup
from .grid import DEFAULT_CHUNK, Executor, GridResult, run_grid


@dataclass(frozen=True)
class SweepPlan:
    name: str
    parameters: tuple[str, ...]
    """parameter paths as written in the sweep file"""
    combos: tuple[tuple[float, ...], ...]
    """every combination of values, in product order (the first parameter slowest)"""
    setups: Mapping[str, SimSetup]
    """one setup per combination, in ``combos`` order, keyed by :func:`combo_label`"""
    controllers: Mapping[str, Controller]
    seeds: tuple[int, ...]
    metrics: tuple[str, ...]
    """the metric columns: flat keys of :func:`~nfgrip_cli.sim.results.run_dict`"""

    @property
    def n_runs(self) -> int:
        return len(self.combos) * len(self.controllers) * len(self.seeds)

    def values(self, k: int) -> list[float]:
        """The distinct values of parameter ``k``, in the order they appear."""
        return list(dict.fromkeys(c[k] for c in self.combos))


def combo_label(parameters: tuple[str, ...], combo: tuple[float, ...]) -> str:
    return ", ".join(f"{p}={v!r}" for p, v in zip(parameters, combo, strict=True))


@dataclass(frozen=True)
class SweepResult:
    plan: SweepPlan
    grid: GridResult


def balanced_chunk(n_runs: int, workers: int, limit: int = DEFAULT_CHUNK) -> int:
    """A chunk size of at most ``limit`` that gives every worker the same number of chunks (within one run)."""
    workers = max(1, workers)
    rounds = max(1, math.ceil(n_runs / (workers * limit)))
    return max(1, math.ceil(n_runs / (workers * rounds)))


def run_sweep(
    plan: SweepPlan,
    *,
    executor: Executor | None = None,
    chunk: int = DEFAULT_CHUNK,
    progress: Callable[[int], None] | None = None,
) -> SweepResult:
    grid = run_grid(plan.setups, plan.controllers, plan.seeds, executor=executor, chunk=chunk, progress=progress)
    return SweepResult(plan, grid)


def sweep_header(plan: SweepPlan) -> list[str]:
    return [*plan.parameters, "controller", "seed", *plan.metrics]


def sweep_rows(result: SweepResult) -> list[list[Any]]:
    """One row per run: parameter values, controller, seed, then the metrics (Python values; None for NaN)."""
    plan, grid = result.plan, result.grid
    rows: list[list[Any]] = []
    for combo, setup_name in zip(plan.combos, plan.setups, strict=True):
        for ctrl in plan.controllers:
            m = grid.metrics[(setup_name, ctrl)]
            for i, seed in enumerate(plan.seeds):
                d = flat(run_dict(m, i))
                rows.append([*combo, ctrl, seed, *(d[k] for k in plan.metrics)])
    return rows


def metric_means(result: SweepResult, metric: str) -> dict[str, np.ndarray]:
    """Per controller: the metric's mean over seeds for every combination, shaped by the parameters' values.

    Booleans count as 0/1 (a mean is a fraction of runs); runs without a value (None) are left out; a
    cell with no value at all is NaN.
    """
    plan, grid = result.plan, result.grid
    shape = tuple(len(plan.values(k)) for k in range(len(plan.parameters)))
    index = [{v: j for j, v in enumerate(plan.values(k))} for k in range(len(plan.parameters))]
    out: dict[str, np.ndarray] = {}
    for ctrl in plan.controllers:
        z = np.full(shape, np.nan)
        for combo, setup_name in zip(plan.combos, plan.setups, strict=True):
            m = grid.metrics[(setup_name, ctrl)]
            vals = [flat(run_dict(m, i))[metric] for i in range(len(plan.seeds))]
            nums = [float(v) for v in vals if v is not None]
            if nums:
                z[tuple(index[k][v] for k, v in enumerate(combo))] = float(np.mean(nums))
        out[ctrl] = z
    return out
