"""The work of ``nfgrip reproduce``: training jobs and judging jobs, run in worker processes. Numpy only.

A :class:`TrainJob` carries a built :class:`~nfgrip_cli.learn.train.TrainingConfig` and its seeds; it
returns every seed's learned confidences (and masks), the trial's interaction log (held, failures,
divergence) and learner 0's traces (Figures 5.10–5.12). A :class:`JudgeJob` rebuilds the learned
controllers from a training job's payload and runs them greedy (no exploration, no learning) on its
conditions, with the start controller (the chapter's printed tables) beside them.

A payload is ``(arrays, meta)``: numpy arrays by name and JSON-ready metadata (its ``kind``, ``train``,
``judge`` or ``calibration``, and its ``seeds`` among them), what the cache stores
(:mod:`nfgrip_cli.repro.cache`).
"""

from __future__ import annotations

import dataclasses
import time
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..experiments.grid import run_grid
from ..fuzzy import FuzzyNetwork
from ..learn.train import TrainingConfig
from ..sim.controllers import LimiterController, NetworkController
from ..sim.setup import SimSetup

Payload = tuple[dict[str, np.ndarray], dict[str, Any]]


@dataclass(frozen=True)
class TrainJob:
    key: str
    label: str
    method: str
    """frozen, supervised, reinforcement or hybrid"""
    config: TrainingConfig
    seeds: tuple[int, ...]
    interactions: int
    upstream: str | None = None
    """method limiter: the training job whose learned controllers are controller (1), learner by learner;
    method frozen: the one whose learned controllers run frozen, learner by learner"""
    upstream_start: Any = None
    """the start model of that job (the structure of its learned controllers)"""


@dataclass(frozen=True)
class JudgeJob:
    key: str
    label: str
    train_key: str
    start: Any
    """the start model (structure of the learned ones; the printed controller)"""
    conditions: tuple[tuple[str, SimSetup], ...]
    limiter: FuzzyNetwork | None
    limiter_name: str = ""
    controller_1: Any = None
    """a limiter run: the structure of controller (1), whose confidences the payload holds (``c1_w*``);
    the learned models are then the limiters"""
    printed: Any = None
    """the controller judged as printed (default: the start model as a voltage controller)"""
    seeds: tuple[int, ...] = ()
    """the training's seeds (one learned controller each)"""


def _blocks(model: Any) -> tuple[tuple[np.ndarray, np.ndarray], ...]:
    return tuple(zip(model.weight_blocks, model.mask_blocks, strict=True))


def model_from(start: Any, arrays: dict[str, np.ndarray], b: int) -> Any:
    """Learner ``b``'s model: the start's structure with the stored confidences and masks."""

    def net(n: FuzzyNetwork, k: int) -> FuzzyNetwork:
        return dataclasses.replace(n, weights=arrays[f"w{k}"][b], mask=arrays[f"m{k}"][b])

    return start.with_blocks([net(n, k) for k, n in enumerate(start.blocks)])


def learned_models(start: Any, arrays: dict[str, np.ndarray]) -> list[Any]:
    return [model_from(start, arrays, b) for b in range(arrays["w0"].shape[0])]


def _log_arrays(logs: Any, batch: int) -> dict[str, np.ndarray]:
    """A trial's interaction logs: held, first failure time, failures (interactions, seeds), diverged (seeds,)."""
    return {
        "held": np.array([log.held for log in logs], dtype=float),
        "failed_at_s": np.array([log.failed_at_s for log in logs], dtype=float),
        "failures": np.array([log.failures for log in logs], dtype=float),
        "diverged": np.asarray(logs[-1].diverged, dtype=float) if logs else np.zeros(batch),
    }


def run_train(job: TrainJob, upstream: Payload | None = None) -> Payload:
    from ..experiments import compare as cmp
    from ..learn.train import OnlineSource, prelabelled_pairs, train

    t0 = time.perf_counter()
    cfg = job.config
    arrays: dict[str, np.ndarray] = {}
    meta: dict[str, Any] = {"kind": "train", "method": job.method, "seeds": list(job.seeds)}
    models: list[Any]
    if job.method == "limiter":
        from ..learn.limiter import train_limiter

        src = cfg.source
        assert isinstance(src, OnlineSource)
        if upstream is None:
            c1 = [cfg.controller_1] * len(job.seeds)
        else:
            c1 = learned_models(job.upstream_start, upstream[0])
        seeds = list(job.seeds)
        res = train_limiter(
            c1, cfg.init, src.schedule(), job.interactions, cfg.limiter, seeds, reward=src.reward, log_weights=False
        )
        models = list(res.models)
        arrays |= _log_arrays(res.logs, len(job.seeds))
        for b in range(len(_blocks(c1[0]))):
            arrays[f"c1_w{b}"] = np.stack([_blocks(m)[b][0] for m in c1])
            arrays[f"c1_m{b}"] = np.stack([_blocks(m)[b][1] for m in c1])
    elif job.method == "supervised":
        results = [train(dataclasses.replace(cfg, seed=s)) for s in job.seeds]
        models = [r.network for r in results]
        meta["mse_v2"] = [float(r.provenance["final_mse_v2"]) for r in results]
        meta["epochs"] = [int(r.provenance["epochs"]) for r in results]
    else:
        src = cfg.source
        assert isinstance(src, OnlineSource)
        if job.method == "frozen" and upstream is not None:  # each learner its upstream learner's controller
            trainer = cmp.frozen_trainer(learned_models(job.upstream_start, upstream[0]))
        elif job.method == "frozen":
            trainer = cmp.supervised_trainer()
        elif job.method == "reinforcement":
            trainer = cmp.garic_trainer(cfg.garic, src.reward)
        else:
            # each learner's own pre-labelled data: the demonstrations recorded with its seed (the data a
            # supervised run learns from with that seed), or the one file for all
            pre = [prelabelled_pairs(dataclasses.replace(cfg, seed=s)) for s in job.seeds]
            trainer = cmp.hybrid_trainer(cfg.garic, cfg.hybrid, pre, src.reward)
        schedule = src.schedule()
        rec = cmp.TraceRecorder(schedule(0).substeps * schedule(0).dt_s, skip=src.healthy)  # from the fault's
        trained, logs = trainer(cfg.init, schedule, job.interactions, list(job.seeds), rec)
        models = list(trained)
        arrays |= _log_arrays(logs, len(job.seeds))
        for i, tr in enumerate(rec.interactions):
            for name, v in tr.items():
                arrays[f"trace{i}_{name}"] = v
        meta["traces"] = len(rec.interactions)
    for b in range(len(_blocks(models[0]))):
        arrays[f"w{b}"] = np.stack([_blocks(m)[b][0] for m in models])
        arrays[f"m{b}"] = np.stack([_blocks(m)[b][1] for m in models])
    meta["interactions"] = job.interactions
    meta["wall_s"] = time.perf_counter() - t0
    return arrays, meta


def _judge_arrays(grid: Any, cond: str, names: list[str], prefix: str) -> dict[str, np.ndarray]:
    ms = [grid.metrics[(cond, c)] for c in names]
    acc = [m.phase_slip_mm.get("acceleration", np.array([np.nan]))[0] for m in ms]
    return {
        f"{prefix}held": np.array([bool(m.held[0]) for m in ms], dtype=float),
        f"{prefix}accel_slip_mm": np.array(acc, dtype=float),
        f"{prefix}total_slip_mm": np.array([m.slip_total_mm[0] for m in ms], dtype=float),
        f"{prefix}path_error_m_s": np.array([m.path_error_m_s[0] for m in ms], dtype=float),
        f"{prefix}path_lag_m": np.array([m.path_lag_m[0] for m in ms], dtype=float),
    }


def controllers_of(job: JudgeJob, models: list[Any], train: Payload | None = None) -> dict[str, Any]:
    """Learner b's closed-loop controller: its model as the voltage controller (with the job's printed
    limiter on top if it has one), or, for a limiter run, its learned limiter on its controller (1)."""
    if job.controller_1 is not None:
        assert train is not None
        c1 = [
            model_from(job.controller_1, {k[3:]: v for k, v in train[0].items() if k.startswith("c1_")}, b)
            for b in range(len(models))
        ]
        return {
            f"learned {b}": LimiterController(NetworkController(c, f"controller (1) {b}"), m, f"learned {b}")
            for b, (c, m) in enumerate(zip(c1, models, strict=True))
        }

    def wrap(m: Any, name: str) -> Any:
        c = NetworkController(m, name)
        return c if job.limiter is None else LimiterController(c, job.limiter, job.limiter_name)

    return {f"learned {b}": wrap(m, f"learned {b}") for b, m in enumerate(models)}


def run_judge(job: JudgeJob, train: Payload) -> Payload:
    t0 = time.perf_counter()
    models = learned_models(job.start, train[0])
    learned = controllers_of(job, models, train)
    printed = job.printed if job.printed is not None else controllers_of(job, [job.start])["learned 0"]
    setups = dict(job.conditions)
    arrays: dict[str, np.ndarray] = {}
    grid = run_grid(setups, learned | {"printed": printed}, [0])
    for i, (name, setup) in enumerate(job.conditions):
        arrays |= _judge_arrays(grid, name, list(learned), f"c{i}_")
        arrays |= _judge_arrays(grid, name, ["printed"], f"p{i}_")
        arrays[f"c{i}_faulty"] = np.array([bool(setup.faults)], dtype=float)
    nonzero = [sum(int((w > 1e-4).sum()) for w, _ in _blocks(m)) for m in models]
    arrays["nonzero_rules"] = np.array(nonzero, dtype=float)
    return arrays, judge_meta(job) | {"wall_s": time.perf_counter() - t0}


def judge_meta(job: JudgeJob) -> dict[str, Any]:
    """A judging job's metadata (what its cache entry must say): its kind, seeds, conditions and the
    start model's rule counts."""
    return {
        "kind": "judge",
        "seeds": list(job.seeds),
        "conditions": [name for name, _ in job.conditions],
        "possible_rules": int(job.start.n_possible_rules),
        "antecedents": int(job.start.n_antecedents),
    }


@dataclass(frozen=True)
class CalibrationJob:
    """The plant's calibration (:mod:`nfgrip_cli.experiments.calibration`): one-at-a-time sweeps and, unless quick,
    the pair grids, around the shipped point."""

    key: str
    label: str
    scenarios: dict[str, SimSetup]
    controllers: dict[str, Any]
    levels: int
    pairs: bool


def run_calibration(job: CalibrationJob) -> Payload:
    from ..experiments.calibration import calibrate

    t0 = time.perf_counter()
    cal = calibrate(job.scenarios, job.controllers, levels=job.levels, pairs=job.pairs)
    arrays = {"centre": cal.centre, "points": cal.points, "ok": cal.ok.astype(float), "margin": cal.margin}
    meta = {"kind": "calibration", "seeds": [], "levels": job.levels, "pairs": job.pairs, "runs": cal.runs}
    return arrays, meta | {"wall_s": time.perf_counter() - t0}


def calibration_from(payload: Payload) -> Any:
    """The :class:`~nfgrip_cli.experiments.calibration.Calibration` a payload of :func:`run_calibration` holds."""
    from ..experiments.calibration import CONSTRAINTS, PARAMETERS, Calibration, design

    arrays, meta = payload
    points, slices = design(PARAMETERS, arrays["centre"], meta["levels"], meta["pairs"])
    if points.shape != arrays["points"].shape or not np.array_equal(points, arrays["points"]):
        raise ValueError("the cached calibration does not match this version's design")
    return Calibration(
        PARAMETERS,
        CONSTRAINTS,
        arrays["centre"],
        meta["levels"],
        points,
        arrays["ok"] > 0.5,
        arrays["margin"],
        tuple(slices),
        int(meta["runs"]),
    )
