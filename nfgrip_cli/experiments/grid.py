"""Experiments: a grid of (setup x controller x seed) runs as vectorised batches, on an executor.

:func:`run_grid` runs every combination of named setups, named controllers and seeds and returns a
:class:`GridResult` keyed by what was varied. The runs are cut into chunks of at most ``chunk`` elements
(bounded memory); a chunk is one batched :func:`~nfgrip_cli.sim.rollout.rollout` in which every element
has its own setup (object, pulses, faults, acceleration profile) and elements of different controllers
are driven by a dispatching controller (:class:`GroupedController`). Chunks go to ``executor``: in
process by default, or any object with ``map(fn, iterable)`` such as a
``concurrent.futures.ProcessPoolExecutor`` or :func:`local_pool` (which runs again the chunks of a
worker that was killed); controllers and setups are plain frozen data, so they pickle.

Reproducibility: run (setup, controller, seed) draws its sensor noise from
``seeding.streams(seed, setup.seed)["sensor_noise"]`` — its own stream, spawned by purpose and keyed by
the run — and every element of a batch is advanced exactly as it would be alone, so a run's numbers do
not depend on the grid it is part of, on the chunk size or on the executor. (Controllers see the same
noise for the same seed and setup: common random numbers make comparisons between them sharper.)
"""

from __future__ import annotations

import os
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..errors import InputError
from ..seeding import streams
from ..sim.metrics import Metrics, compute_metrics, concat_metrics
from ..sim.rollout import rollout
from ..sim.setup import Action, Controller, SimSetup
from ..sim.trace import Trace
from .executors import LOST_WHY, JobsLost, LocalPool

Key = tuple[str, str]
"""(setup name, controller name)"""

DEFAULT_CHUNK = 256
"""elements per batch: a 10.5 s trace of 256 elements is about 16 MB"""
MAX_RUN_STEPS = 4_000_000
"""runs x control steps one command may ask for (``simulate``, ``sweep``: README, "Limits"); ``simulate``
holds them in memory (about 100 bytes each), and at the limit a grid takes tens of seconds"""
MAX_RUNS = 100_000
"""runs one command may ask for, however short: each costs a fraction of a millisecond and about 1 KB"""


def noise_generator(seed: int, setup: SimSetup) -> np.random.Generator:
    """The sensor-noise stream of the run with ``seed`` on ``setup``."""
    return streams(seed, setup.seed)["sensor_noise"]


@dataclass(frozen=True)
class GroupedController:
    """One controller per group of batch elements: ``groups[i]`` are the element indices ``controllers[i]`` drives."""

    controllers: tuple[Controller, ...]
    groups: tuple[tuple[int, ...], ...]

    def __call__(self, signals: Mapping[str, np.ndarray]) -> Action:
        B = next(iter(signals.values())).shape[0]
        volts = np.zeros(B)
        limit = np.full(B, np.inf)
        for ctrl, group in zip(self.controllers, self.groups, strict=True):
            idx = np.asarray(group, dtype=np.intp)
            out = ctrl({k: v[idx] for k, v in signals.items()})
            if isinstance(out, Action):
                volts[idx] = np.broadcast_to(np.asarray(out.voltage_v, dtype=float), idx.shape)
                if out.accel_limit_m_s2 is not None:
                    limit[idx] = np.broadcast_to(np.asarray(out.accel_limit_m_s2, dtype=float), idx.shape)
            else:
                volts[idx] = np.broadcast_to(np.asarray(out, dtype=float), idx.shape)
        return Action(volts, None if np.isinf(limit).all() else limit)


@dataclass(frozen=True)
class _Chunk:
    """A unit of work: elements ``(setup name, controller name, seed)`` with what they need."""

    elements: tuple[tuple[str, str, int], ...]
    setups: Mapping[str, SimSetup]
    controllers: Mapping[str, Controller]
    keep_traces: bool


def _run_chunk(chunk: _Chunk) -> list[tuple[Key, tuple[int, ...], Metrics, Trace | None]]:
    """Run one chunk as one batch; per (setup, controller): its seeds, metrics and (if kept) trace."""
    els = chunk.elements
    setups = [chunk.setups[s] for s, _, _ in els]
    rngs = [noise_generator(seed, chunk.setups[s]) for s, _, seed in els]
    names = list(dict.fromkeys(c for _, c, _ in els))
    if len(names) == 1:
        ctrl = chunk.controllers[names[0]]
    else:
        groups = tuple(tuple(i for i, e in enumerate(els) if e[1] == n) for n in names)
        ctrl = GroupedController(tuple(chunk.controllers[n] for n in names), groups)
    trace = rollout(setups, ctrl, rng=rngs)
    out = []
    for key in dict.fromkeys((s, c) for s, c, _ in els):
        idx = np.array([i for i, e in enumerate(els) if (e[0], e[1]) == key], dtype=np.intp)
        part = trace.select(idx)
        seeds = tuple(els[i][2] for i in idx)
        out.append((key, seeds, compute_metrics(part, chunk.setups[key[0]]), part if chunk.keep_traces else None))
    return out


@dataclass(frozen=True)
class GridResult:
    """Runs keyed by what was varied: ``metrics[(setup, controller)]`` has one entry per seed, in ``seeds`` order."""

    setups: tuple[str, ...]
    controllers: tuple[str, ...]
    seeds: tuple[int, ...]
    metrics: dict[Key, Metrics]
    traces: dict[Key, Trace] | None
    """the recorded traces (``(len(seeds), T)`` per key), when asked for"""

    def run(self, setup: str, controller: str, seed: int) -> tuple[Metrics, Trace | None]:
        """One run's metrics (a batch of one) and trace."""
        i = self.seeds.index(seed)
        m = self.metrics[(setup, controller)].select([i])
        tr = None if self.traces is None else self.traces[(setup, controller)].select([i])
        return m, tr


Executor = Any
"""anything with ``map(fn, iterable)`` (``concurrent.futures.Executor``); None runs in this process"""


def run_grid(
    setups: Mapping[str, SimSetup],
    controllers: Mapping[str, Controller],
    seeds: Sequence[int],
    *,
    executor: Executor | None = None,
    keep_traces: bool = False,
    chunk: int = DEFAULT_CHUNK,
    progress: Callable[[int], None] | None = None,
) -> GridResult:
    """Every run of ``setups`` x ``controllers`` x ``seeds`` (see the module docstring).

    Setups that cannot share a batch (other timing, sensors or motor limit) go into separate chunks.
    ``progress(n)`` is called with the number of runs finished after each chunk.
    """
    if not setups or not controllers or not seeds:
        raise InputError("an experiment grid needs at least one setup, one controller and one seed")
    if chunk < 1:
        raise InputError(f"chunk must be >= 1, got {chunk}")
    seeds = tuple(int(s) for s in seeds)
    if len(set(seeds)) != len(seeds):
        raise InputError("seeds must be distinct")
    # elements that may share a batch: same timing, sensors, motor limit and plant
    families: dict[tuple[Any, ...], list[tuple[str, str, int]]] = {}
    for s_name, setup in setups.items():
        fam = (
            setup.duration_s,
            setup.control_period_s,
            setup.dt_s,
            setup.sensors,
            setup.gripper.voltage_limit_v,
            setup.plant,
        )
        for c_name in controllers:
            families.setdefault(fam, []).extend((s_name, c_name, seed) for seed in seeds)
    chunks = [
        _Chunk(tuple(els[i : i + chunk]), setups, controllers, keep_traces)
        for els in families.values()
        for i in range(0, len(els), chunk)
    ]
    mapper = map if executor is None else executor.map
    parts: dict[Key, list[tuple[tuple[int, ...], Metrics, Trace | None]]] = {}
    done = 0
    try:
        for result in mapper(_run_chunk, chunks):
            for key, run_seeds, m, tr in result:
                parts.setdefault(key, []).append((run_seeds, m, tr))
                done += len(run_seeds)
            if progress is not None:
                progress(done)
    except JobsLost as e:
        raise JobsLost(e.lost, _lost_runs(e.lost, sum(len(c.elements) for c in chunks))) from None
    metrics: dict[Key, Metrics] = {}
    traces: dict[Key, Trace] | None = {} if keep_traces else None
    for key, pieces in parts.items():
        order = [s for run_seeds, _, _ in pieces for s in run_seeds]
        perm = np.array([order.index(s) for s in seeds], dtype=np.intp)
        metrics[key] = concat_metrics([m for _, m, _ in pieces]).select(perm)
        if traces is not None:
            traces[key] = _concat_traces([tr for _, _, tr in pieces if tr is not None]).select(perm)
    return GridResult(tuple(setups), tuple(controllers), seeds, metrics, traces)


def _lost_runs(lost: Sequence[_Chunk], total: int) -> str:
    """What a :class:`JobsLost` of chunks says: the runs, by setup, controller and seeds (the first few)."""
    runs: dict[Key, list[int]] = {}
    for c in lost:
        for s, ctrl, seed in c.elements:
            runs.setdefault((s, ctrl), []).append(seed)
    shown = [f"{s!r} x {ctrl!r} seed(s) {', '.join(map(str, seeds))}" for (s, ctrl), seeds in list(runs.items())[:3]]
    more = f" and {len(runs) - 3} more setup-controller pair(s)" if len(runs) > 3 else ""
    n = sum(len(c.elements) for c in lost)
    return f"{n} of {total} runs {LOST_WHY}: {'; '.join(shown)}{more}"


def _concat_traces(parts: Sequence[Trace]) -> Trace:
    if len(parts) == 1:
        return parts[0]
    import dataclasses

    first = parts[0]
    changes: dict[str, Any] = {
        f.name: np.concatenate([getattr(p, f.name) for p in parts])
        for f in dataclasses.fields(first)
        if f.name not in ("t_s", "end_s")
    }
    return dataclasses.replace(first, **changes)


def local_pool(jobs: int | None = None) -> LocalPool:
    """A process pool on ``jobs`` cores (default: all of them) for :func:`run_grid`: its workers die with
    this process, and a chunk whose worker was killed runs again (see :class:`~.executors.LocalPool`)."""
    return LocalPool(jobs or os.cpu_count() or 1)
