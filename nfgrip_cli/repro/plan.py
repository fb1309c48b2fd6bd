"""Experiment files -> jobs with content keys, a cache of their results, and running what is missing.

Every job's **key** is a SHA-256 of everything that determines its result: the run's method and number of
interactions (not its id, label or the names it uses for files), the bytes of every file the
training reads (the training file, the rule bases, scenarios, MDP, the operator's scenarios), the
seeds, and the code (:func:`code_digest`: the bytes of every module that computes results). A judging job's
key adds its conditions (with their scenario files' bytes) and the limiter's bytes to its training
job's key. Identical runs in several experiment files are one job. A result is stored once, under its
key (``cache/<key>.npz``, written atomically), and a later run with the same key reads it instead of
computing it: changing one file recomputes exactly the jobs that read it.
"""

from __future__ import annotations

import hashlib
import io
import json
import os
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, cast

import numpy as np

from ..errors import InputError
from ..specs import Loaded, load_spec
from .jobs import CalibrationJob, JudgeJob, Payload, TrainJob, run_calibration, run_judge, run_train

_CODE_DIGEST: str | None = None


NOT_RESULTS = ("cli/", "__main__.py", "gym.py", "io.py", "report/", "repro/claims.py", "repro/results.py")
"""modules that cannot change a job's result (the command line, writing files, rendering, the claim
rules and the report's numbers, which run on every report): editing them keeps the cache"""


def code_digest() -> str:
    """SHA-256 over the modules that compute results (relative path and bytes, in sorted order): every
    module of the package but :data:`NOT_RESULTS`."""
    global _CODE_DIGEST
    if _CODE_DIGEST is None:
        root = Path(__file__).resolve().parents[1]
        h = hashlib.sha256()
        for p in sorted(root.rglob("*.py")):
            rel = p.relative_to(root).as_posix()
            if any(rel == x or (x.endswith("/") and rel.startswith(x)) for x in NOT_RESULTS):
                continue
            h.update(str(p.relative_to(root)).encode() + b"\0" + p.read_bytes() + b"\0")
        _CODE_DIGEST = h.hexdigest()
    return _CODE_DIGEST


def file_digest(path: Path) -> str:
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()


def _key(obj: Any) -> str:
    return hashlib.sha256(json.dumps(obj, sort_keys=True, default=str).encode()).hexdigest()


def relative_name(base: Path, name: str | None) -> str | None:
    """A name in an experiment file: the path relative to the file when it exists, else as given."""
    if name is None:
        return None
    p = base / name
    return str(p) if p.exists() else name


@dataclass
class RunPlan:
    id: str
    label: str
    method: str
    train_key: str
    judge_key: str | None
    start: Any
    start_name: str
    interactions: int
    minutes: float | None
    training_file: str | None
    hyperparameters: dict[str, Any]
    same_as: str | None = None
    limiter: str | None = None


@dataclass
class ExperimentPlan:
    loaded: Loaded
    seeds: tuple[int, ...]
    runs: dict[str, RunPlan] = field(default_factory=dict)
    condition_names: list[str] = field(default_factory=list)

    @property
    def spec(self) -> Any:
        return self.loaded.spec

    @property
    def keys(self) -> list[str]:
        out = []
        for r in self.runs.values():
            out.append(r.train_key)
            if r.judge_key is not None:
                out.append(r.judge_key)
        return out


@dataclass
class Plan:
    experiments: list[ExperimentPlan]
    train: dict[str, TrainJob]
    judge: dict[str, JudgeJob]
    quick: bool
    calibration: CalibrationJob | None = None


def _condition_setup(exp_path: Path, i: int, cond: Any) -> tuple[Any, str]:
    """The condition's setup and the digest of its scenario file."""
    from ..build import setup_from_scenario
    from ..learn.online.schedule import with_fault_from_start
    from ..resources import resolve
    from ..specs.scenario import ScenarioSpec

    lo = load_spec(
        resolve(relative_name(exp_path.parent, cond.scenario) or cond.scenario, "scenarios"), expect="scenario"
    )
    d = lo.spec.model_dump(by_alias=True, exclude_none=True)
    if cond.mass_kg is not None:
        d["object"]["mass_kg"] = cond.mass_kg
    if cond.mu_static is not None:
        obj = d["object"]
        obj["mu_kinetic"] = cond.mu_static * (obj["mu_kinetic"] / obj["mu_static"])
        obj["mu_static"] = cond.mu_static
    if cond.duration_s is not None:
        d["duration_s"] = cond.duration_s
    dist = d.get("disturbances") or {}
    if cond.accel_m_s2 is not None:
        for blk in (dist.get("acceleration") or {}).get("blocks", []):
            blk["value_m_s2"] = cond.accel_m_s2 if blk["value_m_s2"] > 0 else -cond.accel_m_s2
    if cond.pulses_shift_s:
        for p in dist.get("pulses", []):
            p["start_s"] = p["start_s"] + cond.pulses_shift_s
    if cond.fault_gain is not None:
        for f in d.get("faults", []):
            if f.get("kind") == "gain":
                f["value"] = cond.fault_gain
    try:
        setup = setup_from_scenario(ScenarioSpec.model_validate(d))
    except Exception as e:  # a variation that makes the scenario invalid
        raise InputError(f"{exp_path}: conditions[{i}] ({cond.name}): the varied scenario is invalid: {e}") from None
    if cond.fault_from_start:
        setup = with_fault_from_start(setup)
    return setup, file_digest(lo.path)


@dataclass
class _Training:
    """A run's training job as :func:`build_plan` plans it (what its :class:`RunPlan` records)."""

    train_key: str
    start: Any
    start_name: str
    interactions: int
    minutes: float | None
    training_file: str | None
    hyperparameters: dict[str, Any]
    init: Any = None
    """the training's init rule base (a limiter's judge prints it); None for a ``same_as`` run"""


def _same_as_training(src: RunPlan) -> _Training:
    """A ``same_as`` run: the earlier run's training job, as it is."""
    return _Training(
        src.train_key,
        src.start,
        src.start_name,
        src.interactions,
        src.minutes,
        src.training_file,
        src.hyperparameters,
    )


def _new_training(
    r: Any, spec: Any, base: Path, ep: ExperimentPlan, quick: bool, code: str, train: dict[str, TrainJob]
) -> _Training:
    """A run's training job (added to ``train`` unless an identical one is there) from its training file
    and the experiment's overrides (method, init, seeds, scenario, interactions or minutes)."""
    from ..build import training_config
    from ..specs.training import with_overrides

    seed_list = ep.seeds
    tfile = relative_name(base, r.training)
    tlo = None if tfile is None else load_spec(tfile, expect="training")
    method = "reinforcement" if r.method == "frozen" else r.method
    top: dict[str, Any] = {"method": method, "init": relative_name(base, r.init), "seed": seed_list[0]}
    rl: dict[str, Any] = {"scenario": relative_name(base, r.scenario)}
    minutes = None if r.minutes is None else r.minutes * (spec.quick.minutes_scale if quick else 1.0)
    if r.interactions is not None:
        rl["interactions"] = r.interactions
    tspec = with_overrides(None if tlo is None else tlo.spec, None if tlo is None else tlo.path.parent, top, {}, rl)
    if minutes is not None:
        n_int = max(1, round(minutes * 60.0 / tspec.reinforcement.interaction_s))
        tspec = tspec.model_copy(
            update={"reinforcement": tspec.reinforcement.model_copy(update={"interactions": n_int})}
        )
    cfg, files, _ = training_config(tspec)
    interactions = getattr(cfg.source, "interactions", 0)
    up = None if r.controller_from is None else ep.runs[r.controller_from]
    start, start_name = cfg.init, cfg.init_name
    if r.method == "supervised" and cfg.from_scratch:
        from ..learn.confidences import from_scratch

        start = from_scratch(cfg.init)  # the uniform start over every consequent
    hyper = dict(cfg.hyperparameters)
    # the names in the file do not enter the key, the bytes of the files they name do (two files
    # naming the same training by other relative paths share one job)
    train_key = _key(
        {
            "job": "train",
            "method": r.method,
            "interactions": interactions,
            "training_file": None if tlo is None else file_digest(tlo.path),
            "files": [file_digest(f) for f in files],
            "seeds": seed_list,
            "code": code,
            "controller_1": None if up is None else up.train_key,
        }
    )
    if train_key not in train:
        train[train_key] = TrainJob(
            train_key,
            f"{spec.name}: {r.label}",
            r.method,
            cfg,
            seed_list,
            interactions,
            None if up is None else up.train_key,
            None if up is None else up.start,
        )
    return _Training(train_key, start, start_name, interactions, minutes, tfile, hyper, tspec.init)


def _judge_job(
    r: Any,
    spec: Any,
    base: Path,
    tr: _Training,
    conds: list[tuple[Any, str]],
    cond_key: list[Any],
    code: str,
    train: dict[str, TrainJob],
    judge: dict[str, JudgeJob],
) -> str:
    """A run's judging job under the experiment's conditions (added to ``judge`` unless an identical one
    is there), with its limiter if it names one; returns its key."""
    from ..build import load_controller, network_from_spec
    from ..resources import resolve

    limiter, lim_name, lim_digest = None, "", None
    c1_structure, printed = None, None
    if r.method == "limiter":  # the learned limiter on controller (1); printed: the init file as it is
        job = train[tr.train_key]
        c1_structure = job.config.controller_1 if job.upstream_start is None else job.upstream_start
        printed = load_controller(tr.init).controller
    if r.limiter is not None:
        lim = load_spec(resolve(relative_name(base, r.limiter) or r.limiter, "rulebases"), expect="rulebase")
        limiter, lim_name, lim_digest = network_from_spec(lim.spec), lim.spec.name, file_digest(lim.path)
    judge_key = _key(
        {"job": "judge", "train": tr.train_key, "conditions": cond_key, "limiter": lim_digest, "code": code}
    )
    if judge_key not in judge:
        judge[judge_key] = JudgeJob(
            judge_key,
            f"{spec.name}: {r.label} (judged)",
            tr.train_key,
            tr.start,
            tuple((c.name, s) for c, (s, _) in zip(spec.conditions, conds, strict=True)),
            limiter,
            lim_name,
            c1_structure,
            printed,
        )
    return judge_key


def _experiment_plan(
    lo: Loaded,
    *,
    quick: bool,
    seeds: int | None,
    seed: int | None,
    code: str,
    train: dict[str, TrainJob],
    judge: dict[str, JudgeJob],
) -> ExperimentPlan:
    """One experiment file's runs: their training and judging jobs, added to ``train`` and ``judge``."""
    spec, base = lo.spec, lo.path.parent
    n = seeds if seeds is not None else (spec.quick.seeds if quick else spec.seeds)
    first = spec.seed if seed is None else seed
    ep = ExperimentPlan(lo, tuple(range(first, first + n)))
    conds = [_condition_setup(lo.path, i, c) for i, c in enumerate(spec.conditions)]
    cond_key = [(c.model_dump(exclude={"scenario"}), dig) for c, (_, dig) in zip(spec.conditions, conds, strict=True)]
    ep.condition_names = [c.name for c in spec.conditions]
    for r in spec.runs:
        if r.same_as is not None:
            tr = _same_as_training(ep.runs[r.same_as])
        else:
            tr = _new_training(r, spec, base, ep, quick, code, train)
        judge_key = _judge_job(r, spec, base, tr, conds, cond_key, code, train, judge) if conds else None
        ep.runs[r.id] = RunPlan(
            r.id,
            r.label,
            r.method,
            tr.train_key,
            judge_key,
            tr.start,
            tr.start_name,
            tr.interactions,
            tr.minutes,
            tr.training_file,
            tr.hyperparameters,
            r.same_as,
            r.limiter,
        )
    return ep


def build_plan(loaded: Sequence[Loaded], *, quick: bool, seeds: int | None = None, seed: int | None = None) -> Plan:
    """Every experiment's jobs, keyed; identical jobs of several experiments are one job. ``seeds`` and
    ``seed`` (the first) override the files'."""
    code = code_digest()
    train: dict[str, TrainJob] = {}
    judge: dict[str, JudgeJob] = {}
    plans = [
        _experiment_plan(lo, quick=quick, seeds=seeds, seed=seed, code=code, train=train, judge=judge) for lo in loaded
    ]
    return Plan(plans, train, judge, quick, calibration_job(quick, code))


def calibration_job(quick: bool, code: str) -> CalibrationJob:
    """The plant's calibration around the shipped point: sweeps of 3 levels (quick), or 9 levels and the
    pair grids (``nfgrip calibrate``'s default)."""
    from ..build import network_from_spec, setup_from_scenario
    from ..experiments import calibration as cal
    from ..resources import resolve
    from ..sim.controllers import NetworkController

    scen = {s: load_spec(resolve(s, "scenarios"), expect="scenario") for s in cal.SCENARIOS}
    rbs = {c: load_spec(resolve(c, "rulebases"), expect="rulebase") for c in cal.CONTROLLERS}
    levels, pairs = (3, False) if quick else (9, True)
    key = _key(
        {
            "job": "calibration",
            "levels": levels,
            "pairs": pairs,
            "code": code,
            "files": [file_digest(lo.path) for lo in [*scen.values(), *rbs.values()]],
        }
    )
    return CalibrationJob(
        key,
        "the plant's calibration region",
        {s: setup_from_scenario(lo.spec) for s, lo in scen.items()},
        {c: NetworkController(network_from_spec(lo.spec), c) for c, lo in rbs.items()},
        levels,
        pairs,
    )


# ----------------------------------------------------------------------------- the cache
def cache_path(cache: Path, key: str) -> Path:
    return cache / f"{key}.npz"


def load_cached(cache: Path, key: str) -> Payload | None:
    p = cache_path(cache, key)
    if not p.is_file():
        return None
    try:
        with np.load(p, allow_pickle=False) as z:
            arrays = {k: z[k] for k in z.files if k != "__meta__"}
            meta = json.loads(bytes(z["__meta__"]).decode())
    except (OSError, ValueError, KeyError, json.JSONDecodeError):
        return None  # a damaged entry is recomputed (and replaced)
    return arrays, meta


def store(cache: Path, key: str, payload: Payload) -> None:
    from ..io import atomic_write_bytes

    arrays, meta = payload
    buf = io.BytesIO()
    meta_bytes = np.frombuffer(json.dumps(meta, sort_keys=True).encode(), dtype=np.uint8)
    np.savez(buf, **({"__meta__": meta_bytes} | arrays))  # type: ignore[arg-type]
    cache.mkdir(parents=True, exist_ok=True)
    atomic_write_bytes(cache_path(cache, key), buf.getvalue())


# ----------------------------------------------------------------------------- running
@dataclass
class Outcome:
    payloads: dict[str, Payload]
    computed: set[str]
    """keys computed in this run (the others came from the cache)"""


def execute(
    plan: Plan,
    cache: Path,
    jobs: int,
    on_done: Callable[[str, str, bool], None] | None = None,
) -> Outcome:
    """Every job of the plan, from the cache where it is there, else computed (training on ``jobs``
    processes, then judging) and stored. ``on_done(key, label, cached)`` after each job."""
    payloads: dict[str, Payload] = {}
    computed: set[str] = set()

    def done(key: str, label: str, payload: Payload, fresh: bool) -> None:
        payloads[key] = payload
        if fresh:
            store(cache, key, payload)
            computed.add(key)
        if on_done is not None:
            on_done(key, label, not fresh)

    def pending(jobs_by_key: Mapping[str, Any]) -> list[Any]:
        """The jobs not in the cache (the cached ones are done here)."""
        todo = []
        for key, job in jobs_by_key.items():
            hit = load_cached(cache, key)
            if hit is not None:
                done(key, job.label, hit, False)
            else:
                todo.append(job)
        return todo

    cal = plan.calibration
    todo_cal = pending({cal.key: cal} if cal is not None else {})
    todo_train = pending(plan.train)
    todo_judge = pending(plan.judge)
    # the longest jobs first, so two workers finish together
    todo_train.sort(
        key=lambda j: -j.interactions * j.config.source.setup.duration_s if hasattr(j.config.source, "setup") else 0.0
    )
    if jobs <= 1 or len(todo_train) + len(todo_judge) + len(todo_cal) <= 1:
        for cj in todo_cal:
            done(cj.key, cj.label, run_calibration(cj), True)
        # a limiter's training after the training it takes controller (1) from
        for job in sorted(todo_train, key=lambda j: j.upstream is not None):
            up = None if job.upstream is None else payloads[job.upstream]
            done(job.key, job.label, run_train(job, up), True)
        for jj in todo_judge:
            done(jj.key, jj.label, run_judge(jj, payloads[jj.train_key]), True)
        return Outcome(payloads, computed)
    from ..experiments.executors import JobsLost, LocalPool

    # a pool whose workers die with this process; a job whose worker is killed runs again (alone, at
    # most twice); what finished is stored as it finishes, so a job lost for good costs only itself
    with LocalPool(jobs) as pool:
        waiting = list(todo_judge)
        waiting_train = [j for j in todo_train if j.upstream is not None]

        def submit_ready() -> None:
            for job in list(waiting_train):
                if job.upstream in payloads:
                    waiting_train.remove(job)
                    pool.submit((job.key, job.label), run_train, job, payloads[job.upstream])
            for jj in list(waiting):
                if jj.train_key in payloads:
                    waiting.remove(jj)
                    pool.submit((jj.key, jj.label), run_judge, jj, payloads[jj.train_key])

        for job in todo_train:
            if job.upstream is None:
                pool.submit((job.key, job.label), run_train, job)
        for cj in todo_cal:
            pool.submit((cj.key, cj.label), run_calibration, cj)
        submit_ready()
        try:
            for tag, payload in pool.completed():
                job_key, job_label = cast("tuple[str, str]", tag)
                done(job_key, job_label, payload, True)
                submit_ready()
        except JobsLost as e:
            raise JobsLost(e.lost, _lost_message(e.lost, waiting_train + waiting, len(payloads), cache)) from None
    return Outcome(payloads, computed)


def _lost_message(lost: Sequence[tuple[str, str]], blocked: Sequence[Any], kept: int, cache: Path) -> str:
    """One line: the jobs given up (label and short key), the jobs that needed them, what was kept."""
    from ..experiments.executors import LOST_WHY

    names = "; ".join(f"{label!r} ({key[:12]})" for key, label in lost)
    need = f"; not run, as they need it: {len(blocked)} job(s)" if blocked else ""
    return (
        f"{len(lost)} job(s) {LOST_WHY}: {names}{need}; the {kept} job(s) done are in {cache}: "
        "a rerun computes only the missing ones"
    )


def default_jobs() -> int:
    return max(1, os.cpu_count() or 1)


def experiment_files(names: Sequence[str]) -> list[Path]:
    """Experiment files by path or shipped name; none given: every shipped one."""
    from ..resources import resolve, shipped_dir

    if not names:
        return sorted(shipped_dir("experiments").glob("*.yaml"))
    return [resolve(n, "experiments") for n in names]
