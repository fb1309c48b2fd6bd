"""Experiment files -> jobs with content keys, a cache of their results, and running what is missing.

Every job's **key** is a SHA-256 of everything that determines its result: the run's method and number of
interactions (not its id, label or the names it uses for files), the bytes of every file the
training reads (the training file, the rule bases, scenarios, MDP, the operator's scenarios), the
seeds, and the code (:func:`code_digest`: the bytes of every module that computes results). A judging job's
key adds its conditions (with their scenario files' bytes) and the limiter's bytes to its training
job's key. Identical runs in several experiment files are one job. A result is stored once, under its
key (``cache/<key>.npz``, :mod:`.cache`), and a later run with the same key reads it instead of
computing it, if the entry checks out against the job: changing one file recomputes exactly the jobs
that read it.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import os
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, cast

from ..errors import NfgripError, Problem, SpecError
from ..specs import Loaded, load_spec
from ..specs.loader import locate
from .cache import load_cached, store
from .jobs import CalibrationJob, JudgeJob, Payload, TrainJob, run_calibration, run_judge, run_train

_CODE_DIGEST: str | None = None


NOT_RESULTS = (
    "cli/",
    "__main__.py",
    "gym.py",
    "io.py",
    "report/",
    "repro/cache.py",
    "repro/checks.py",
    "repro/claims.py",
    "repro/results.py",
    "repro/study.py",
    "repro/study_checks.py",
    "repro/study_results.py",
    "repro/two_plants.py",
)
"""modules that cannot change a job's result (the command line, writing files, the cache, which checks
every entry it serves, rendering, the checks before any work, the claim rules, the report's and the
studies' numbers, which run on every report): editing them keeps the cache"""


def code_digest() -> str:
    """SHA-256 over the modules that compute results (relative path and bytes, in sorted order): every
    module of the package but :data:`NOT_RESULTS`, and the MuJoCo plant's model (``plant/gripper.xml``)."""
    global _CODE_DIGEST
    if _CODE_DIGEST is None:
        root = Path(__file__).resolve().parents[1]
        h = hashlib.sha256()
        for p in sorted([*root.rglob("*.py"), *root.rglob("*.xml")]):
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
    healthy: int = 0
    """the healthy interactions before the protocol of the run's training (``interactions`` are after them)"""
    variants: dict[int, str] = field(default_factory=dict)
    """``healthy_interactions``: each healthy phase N -> its training's key (the run's own among them)"""


@dataclass
class ExperimentPlan:
    loaded: Loaded
    seeds: tuple[int, ...]
    runs: dict[str, RunPlan] = field(default_factory=dict)
    condition_names: list[str] = field(default_factory=list)
    threshold_points: list[tuple[float, float]] = field(default_factory=list)
    """the ``thresholds:`` grid's (mass kg, block height m/s^2), judged after the conditions (condition
    ``len(condition_names) + j`` is point ``j``)"""
    printed: list[Any] = field(default_factory=list)
    """each table's printed rule base, built (read with the plan: the report does not read files)"""

    @property
    def spec(self) -> Any:
        return self.loaded.spec

    @property
    def keys(self) -> list[str]:
        out = []
        for r in self.runs.values():
            out.append(r.train_key)
            out += [k for k in r.variants.values() if k != r.train_key]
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
    agreement: tuple[dict[str, Any] | None, str | None, dict[str, str]] | None = None
    """quick only: the shipped quick/full agreement data (or why not), and each claim's inputs digest
    (read with the plan: :mod:`.preview`)"""


class FieldError(NfgripError):
    """A field of an experiment file that cannot be planned: where (``loc``) and why."""

    def __init__(self, loc: str, message: str):
        super().__init__(message)
        self.problem = Problem(loc, message)


def _problem(loc: str, e: NfgripError) -> Problem:
    """An error met while planning a field of an experiment file (reading a file it names, say), as one
    problem at that field, on one line."""
    if isinstance(e, FieldError):
        return e.problem
    text = "; ".join(p.render(e.file) for p in e.problems) if isinstance(e, SpecError) else str(e)
    return Problem(loc, text)


_VARIED = (
    ("object.mass_kg", "mass_kg"),
    ("object.mu", "mu_static"),
    ("duration_s", "duration_s"),
    ("liftoff_s", "duration_s"),
    ("disturbances.acceleration", "accel_m_s2"),
    ("disturbances.pulses", "pulses_shift_s"),
    ("faults", "fault_gain"),
    ("faults", "fault_onset_s"),
)
"""a place in a scenario -> the condition's field that varies it"""


def vary_scenario(d: dict[str, Any], v: Mapping[str, Any]) -> None:
    """Vary a scenario's dump in place: ``mass_kg``, ``mu_static`` (mu_k / mu_s kept), ``duration_s``,
    ``accel_m_s2`` (every acceleration block set to +-it), ``pulses_shift_s``, ``fault_gain`` (every gain
    fault), ``fault_onset_s`` (every fault starts then; a fault with an end keeps its length); None: as is."""
    if v.get("mass_kg") is not None:
        d["object"]["mass_kg"] = v["mass_kg"]
    if v.get("mu_static") is not None:
        obj = d["object"]
        obj["mu_kinetic"] = v["mu_static"] * (obj["mu_kinetic"] / obj["mu_static"])
        obj["mu_static"] = v["mu_static"]
    if v.get("duration_s") is not None:
        d["duration_s"] = v["duration_s"]
    dist = d.get("disturbances") or {}
    if v.get("accel_m_s2") is not None:
        for blk in (dist.get("acceleration") or {}).get("blocks", []):
            blk["value_m_s2"] = v["accel_m_s2"] if blk["value_m_s2"] > 0 else -v["accel_m_s2"]
    if v.get("pulses_shift_s"):
        for p in dist.get("pulses", []):
            p["start_s"] = p["start_s"] + v["pulses_shift_s"]
    for f in d.get("faults", []):
        if v.get("fault_gain") is not None and f.get("kind") == "gain":
            f["value"] = v["fault_gain"]
        if v.get("fault_onset_s") is not None:
            if f.get("end_s") is not None:
                f["end_s"] = f["end_s"] + v["fault_onset_s"] - f.get("start_s", 0.0)
            f["start_s"] = v["fault_onset_s"]


def varied_setup(scenario: Loaded, v: Mapping[str, Any], loc: str) -> Any:
    """The scenario's setup with the variation ``v`` (:func:`vary_scenario`). A variation the scenario
    gives nothing to vary for, or one that makes it invalid (its fields' bounds and cross-field checks),
    is a :class:`FieldError` at ``loc``'s field of that variation (``loc.fault_gain``, ...)."""
    from ..build import setup_from_scenario
    from ..specs.loader import validate_data

    d = scenario.spec.model_dump(by_alias=True, exclude_none=True)
    dist = d.get("disturbances") or {}
    faults = d.get("faults", [])
    varies = {  # a variation given -> what it varies: the scenario has it, or the variation would change nothing
        "accel_m_s2": (
            v.get("accel_m_s2") is not None,
            "acceleration blocks",
            (dist.get("acceleration") or {}).get("blocks"),
        ),
        "pulses_shift_s": (bool(v.get("pulses_shift_s")), "pulses", dist.get("pulses")),
        "fault_gain": (v.get("fault_gain") is not None, "gain faults", [x for x in faults if x["kind"] == "gain"]),
        "fault_onset_s": (v.get("fault_onset_s") is not None, "faults", faults),
    }
    name = scenario.spec.name
    for field_, (given, what, there) in varies.items():
        if given and not there:
            raise FieldError(f"{loc}.{field_}", f"the scenario {name!r} has no {what} to vary")
    vary_scenario(d, v)
    try:
        _, varied, _ = validate_data(str(scenario.path), d, {}, expect="scenario")
    except SpecError as e:  # a variation that makes the scenario invalid: its first problem, on one line
        p = e.problems[0]
        by = next((f for prefix, f in _VARIED if p.loc.startswith(prefix) and v.get(f)), None)
        more = f" (and {len(e.problems) - 1} more)" if len(e.problems) > 1 else ""
        msg = f"the varied scenario {name!r} is invalid: {p.loc}: {p.message}{more}"
        raise FieldError(loc + (f".{by}" if by else ""), msg) from None
    return setup_from_scenario(varied)


def on_plant(setup: Any, plant: str | None) -> Any:
    """``setup`` on ``plant`` (None: as it is; see ``--plant``)."""
    return setup if plant is None or plant == setup.plant else dataclasses.replace(setup, plant=plant)


def plant_key(plant: str | None) -> dict[str, Any]:
    """What a job's key holds of its plant: nothing for the default (the keys of the nfgrip plant's jobs are
    as they were before there was a choice), else the plant's name."""
    return {} if plant is None or plant == "nfgrip" else {"plant": plant}


def on_plant_config(cfg: Any, plant: str | None) -> Any:
    """A training configuration whose simulated source (on-line interactions, recorded demonstrations) runs
    on ``plant``."""
    from ..learn.train import OnlineSource, RecordSource

    if plant is None:
        return cfg
    if isinstance(cfg.source, OnlineSource):
        return dataclasses.replace(cfg, source=dataclasses.replace(cfg.source, setup=on_plant(cfg.source.setup, plant)))
    if isinstance(cfg.source, RecordSource):
        setups = tuple(on_plant(x, plant) for x in cfg.source.setups)
        return dataclasses.replace(cfg, source=dataclasses.replace(cfg.source, setups=setups))
    return cfg


def condition_setup(exp_path: Path, i: int, cond: Any, extra: Mapping[str, Any] | None = None) -> tuple[Any, str]:
    """Condition ``i``'s setup (with the variation ``extra`` on top) and the digest of its scenario file;
    a variation that cannot be made is a :class:`FieldError` at the condition's field."""
    from ..learn.online.schedule import with_fault_from_start
    from ..resources import resolve

    lo = load_spec(
        resolve(relative_name(exp_path.parent, cond.scenario) or cond.scenario, "scenarios"), expect="scenario"
    )
    if cond.fault_from_start and not lo.spec.faults:
        raise FieldError(f"conditions[{i}].fault_from_start", f"the scenario {cond.scenario!r} has no faults to vary")
    v = cond.model_dump(exclude={"name", "scenario", "fault_from_start"}) | dict(extra or {})
    setup = varied_setup(lo, v, f"conditions[{i}]")
    if cond.fault_from_start:
        setup = with_fault_from_start(setup)
    return setup, file_digest(lo.path)


def threshold_conditions(
    exp_path: Path, t: Any, first: int, problems: list[Problem]
) -> tuple[list[tuple[float, float]], list[tuple[Any, tuple[Any, str]]]]:
    """The ``thresholds:`` grid as conditions: ``(points, [(condition, (setup, scenario digest))])``, one
    per (mass, height), mass by mass; a scenario that cannot be varied so is a problem at ``thresholds``."""
    from ..specs.experiment import ConditionSpec

    points: list[tuple[float, float]] = []
    out: list[tuple[Any, tuple[Any, str]]] = []
    for m in t.masses_kg:
        for a in t.heights():
            c = ConditionSpec(
                name=f"thresholds: {1000 * m:g} g at +-{a:g} m/s2", scenario=t.scenario, mass_kg=m, accel_m_s2=a
            )
            try:
                out.append((c, condition_setup(exp_path, first + len(points), c)))
            except NfgripError as e:
                problems.append(Problem("thresholds.scenario", _problem("", e).message))
                return [], []
            points.append((float(m), float(a)))
    return points, out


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
    healthy: int = 0
    """healthy interactions before the protocol (``interactions`` counts them)"""
    variants: dict[int, str] = field(default_factory=dict)
    """the run's trainings by healthy phase (``healthy_interactions``); empty: just this one"""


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
        healthy=src.healthy,
        variants=dict(src.variants),
    )


def run_training_spec(
    i: int,
    r: Any,
    base: Path,
    first_seed: int,
    minutes_scale: float = 1.0,
    quick: bool = False,
    healthy: int | None = None,
) -> tuple[Any, Any, str | None, float | None]:
    """Run ``i``'s training spec: its training file (relative to ``base``, the experiment's folder) with the
    run's overrides (method, init, first seed, scenario, interactions or minutes, scaled; ``healthy``: that
    many healthy interactions first, then the run's interactions, or the file's after its own healthy
    phase); also the training file (loaded, and its name) and the minutes. What cannot be planned is a
    :class:`FieldError` at the run."""
    from ..specs.training import MAX_INTERACTIONS, with_overrides

    tfile = relative_name(base, r.training)
    try:
        tlo = None if tfile is None else load_spec(tfile, expect="training")
    except NfgripError as e:
        raise FieldError(f"runs[{i}].training", _problem("", e).message) from None
    method = "reinforcement" if r.method == "frozen" else r.method
    top: dict[str, Any] = {"method": method, "init": relative_name(base, r.init), "seed": first_seed}
    rl: dict[str, Any] = {"scenario": relative_name(base, r.scenario)}
    minutes = None if r.minutes is None else r.minutes * minutes_scale
    if r.interactions is not None:
        rl["interactions"] = r.interactions
    lim: dict[str, Any] = {}
    if r.start is not None:
        if r.method == "limiter":
            lim["start"] = r.start
        else:
            top["start"] = r.start
    try:
        tspec = with_overrides(
            None if tlo is None else tlo.spec, None if tlo is None else tlo.path.parent, top, {}, rl, lim
        )
    except NfgripError as e:
        raise FieldError(f"runs[{i}]", _problem("", e).message) from None
    if minutes is not None:
        n_int = max(1, round(minutes * 60.0 / tspec.reinforcement.interaction_s))
        if n_int > MAX_INTERACTIONS:
            length = f"{tspec.reinforcement.interaction_s:g} s"
            raise FieldError(
                f"runs[{i}].minutes",
                f"{minutes:g} simulated minutes{' (--quick)' if quick else ''} of {length} interactions are "
                f"{n_int:,} interactions, above the limit of {MAX_INTERACTIONS:,}",
            )
        tspec = tspec.model_copy(
            update={"reinforcement": tspec.reinforcement.model_copy(update={"interactions": n_int})}
        )
    if healthy is not None:
        rl_file = tspec.reinforcement
        protocol = (
            r.interactions if r.interactions is not None else rl_file.interactions - (rl_file.healthy_interactions or 0)
        )
        if healthy + protocol > MAX_INTERACTIONS:
            raise FieldError(
                f"runs[{i}].healthy_interactions",
                f"{healthy} healthy interactions and {protocol} after them are {healthy + protocol:,} "
                f"interactions, above the limit of {MAX_INTERACTIONS:,}",
            )
        update = {"healthy_interactions": healthy or None, "interactions": healthy + protocol}
        tspec = tspec.model_copy(update={"reinforcement": rl_file.model_copy(update=update)})
    return tspec, tlo, tfile, minutes


def _new_training(
    i: int,
    r: Any,
    spec: Any,
    base: Path,
    ep: ExperimentPlan,
    quick: bool,
    code: str,
    train: dict[str, TrainJob],
    plant: str | None = None,
) -> _Training:
    """Run ``i``'s training job (added to ``train`` unless an identical one is there) from its training
    file and the experiment's overrides (method, init, seeds, scenario, interactions or minutes); what
    cannot be planned is a :class:`FieldError` at the run."""
    scale = spec.quick.minutes_scale if quick else 1.0
    phases: list[int | None] = list(r.healthy_interactions) if r.healthy_interactions is not None else [None]
    up = None if r.controller_from is None else ep.runs[r.controller_from]
    out: dict[int, _Training] = {}
    for n in phases:  # one training per healthy phase; the first is the run's own
        tspec, tlo, tfile, minutes = run_training_spec(i, r, base, ep.seeds[0], scale, quick, n)
        h = (tspec.reinforcement.healthy_interactions or 0) if r.method != "supervised" else 0
        key: dict[str, Any] = {"training_file": None if tlo is None else file_digest(tlo.path)}
        key |= {"healthy": h} if h else {}
        if r.start is not None:  # the override is not in a file's bytes
            key["start"] = r.start
        label = f"{spec.name}: {r.label}" + (f" ({h} healthy interactions first)" if h else "")
        try:
            tr = train_job(r.method, tspec, ep.seeds, label, code, train, key, up, plant=plant)
        except FieldError:
            raise
        except NfgripError as e:
            msg = _problem("", e).message
            if msg.startswith("--init "):  # the training's message names the flag the run's init stands for
                raise FieldError(f"runs[{i}].init", msg.removeprefix("--init ")) from None
            raise FieldError(f"runs[{i}]", msg) from None
        out.setdefault(h, dataclasses.replace(tr, minutes=minutes, training_file=tfile, healthy=h))
    first = next(iter(out.values()))
    variants = {h: t.train_key for h, t in out.items()} if r.healthy_interactions is not None else {}
    return dataclasses.replace(first, variants=variants)


def train_job(
    method: str,
    tspec: Any,
    seeds: tuple[int, ...],
    label: str,
    code: str,
    train: dict[str, TrainJob],
    key: Mapping[str, Any],
    up: RunPlan | None = None,
    variation: tuple[Loaded, Mapping[str, Any], str] | None = None,
    plant: str | None = None,
) -> _Training:
    """The training job of ``tspec`` run as ``method`` on ``seeds`` (added to ``train`` unless an identical
    one is there). Its key holds the method, the budget, the bytes of every file the training reads, the
    seeds, the code, controller (1)'s training and ``key`` (what else determines it). ``variation``: the
    interactions' scenario (loaded), varied (:func:`varied_setup`), and the place of the variation."""
    from ..build import training_config
    from ..learn.train import OnlineSource

    cfg, files, _ = training_config(tspec)
    if variation is not None:
        assert isinstance(cfg.source, OnlineSource)
        scen, v, loc = variation
        setup = dataclasses.replace(varied_setup(scen, v, loc), duration_s=cfg.source.setup.duration_s)
        cfg = dataclasses.replace(cfg, source=dataclasses.replace(cfg.source, setup=setup))
    cfg = on_plant_config(cfg, plant)
    interactions = getattr(cfg.source, "interactions", 0)
    start, start_name = cfg.init, cfg.init_name
    if method == "frozen" and up is not None:  # the upstream run's learned controllers, frozen
        start, start_name = up.start, f"{up.start_name} (learned by run {up.id})"
    if method == "supervised" and cfg.from_scratch:
        from ..learn.confidences import from_scratch

        start = from_scratch(cfg.init)  # the uniform start over every consequent
    hyper = dict(cfg.hyperparameters)
    # the names in the file do not enter the key, the bytes of the files they name do (two files
    # naming the same training by other relative paths share one job)
    train_key = _key(
        {
            "job": "train",
            "method": method,
            "interactions": interactions,
            "files": [file_digest(f) for f in files],
            "seeds": seeds,
            "code": code,
            "controller_1": None if up is None else up.train_key,
            **key,
            **plant_key(plant),
        }
    )
    if train_key not in train:
        train[train_key] = TrainJob(
            train_key,
            label,
            method,
            cfg,
            seeds,
            interactions,
            None if up is None else up.train_key,
            None if up is None else up.start,
        )
    return _Training(train_key, start, start_name, interactions, None, None, hyper, tspec.init)


def judge_job(
    i: int,
    r: Any,
    name: str,
    base: Path,
    tr: _Training,
    conds: Sequence[tuple[str, Any]],
    cond_key: list[Any],
    code: str,
    train: dict[str, TrainJob],
    judge: dict[str, JudgeJob],
    plant: str | None = None,
) -> str:
    """Run ``i``'s judging job under the conditions ``conds`` (name, setup; ``cond_key``: what determines
    them), added to ``judge`` unless an identical one is there, with its limiter (relative to ``base``; a
    rule base an acceleration limiter can be, else a :class:`FieldError`) if it names one; ``name``
    labels it. Returns its key."""
    from ..build import load_controller, network_from_spec
    from ..resources import resolve
    from ..sim.controllers import check_units

    limiter, lim_name, lim_digest = None, "", None
    c1_structure, printed = None, None
    if r.method == "limiter":  # the learned limiter on controller (1); printed: the init file as it is
        job = train[tr.train_key]
        c1_structure = job.config.controller_1 if job.upstream_start is None else job.upstream_start
        printed = load_controller(tr.init).controller
    if r.limiter is not None:
        try:
            lim = load_spec(resolve(relative_name(base, r.limiter) or r.limiter, "rulebases"), expect="rulebase")
            limiter, lim_name, lim_digest = network_from_spec(lim.spec), lim.spec.name, file_digest(lim.path)
            check_units(limiter, str(lim.path), "m/s^2", "an acceleration limiter")
        except NfgripError as e:
            raise FieldError(f"runs[{i}].limiter", _problem("", e).message) from None
    judge_key = _key(
        {
            "job": "judge",
            "train": tr.train_key,
            "conditions": cond_key,
            "limiter": lim_digest,
            "code": code,
            **plant_key(plant),
        }
    )
    if judge_key not in judge:
        judge[judge_key] = JudgeJob(
            judge_key,
            f"{name}: {r.label} (judged)",
            tr.train_key,
            tr.start,
            tuple(conds),
            limiter,
            lim_name,
            c1_structure,
            printed,
            train[tr.train_key].seeds,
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
    plant: str | None = None,
) -> ExperimentPlan:
    """One experiment file's runs: their training and judging jobs, added to ``train`` and ``judge``."""
    spec, base = lo.spec, lo.path.parent
    n = seeds if seeds is not None else (spec.quick.seeds if quick else spec.seeds)
    first = spec.seed if seed is None else seed
    ep = ExperimentPlan(lo, tuple(range(first, first + n)))
    problems: list[Problem] = []
    conds = []
    for i, c in enumerate(spec.conditions):
        try:
            setup, digest = condition_setup(lo.path, i, c)
            conds.append((on_plant(setup, plant), digest))
        except NfgripError as e:
            problems.append(_problem(f"conditions[{i}].scenario", e))
    judged = list(spec.conditions)
    if spec.thresholds is not None:
        points, extra = threshold_conditions(lo.path, spec.thresholds, len(judged), problems)
        ep.threshold_points = points
        judged += [c for c, _ in extra]
        conds += [(on_plant(setup, plant), digest) for _, (setup, digest) in extra]
    if problems:  # the runs are judged on every condition
        raise locate(lo.path, problems)
    cond_key = [(c.model_dump(exclude={"scenario"}), dig) for c, (_, dig) in zip(judged, conds, strict=True)]
    ep.condition_names = [c.name for c in spec.conditions]
    for i, r in enumerate(spec.runs):
        try:
            if r.same_as is not None:
                if r.same_as not in ep.runs:  # the run it names could not be planned
                    continue
                tr = _same_as_training(ep.runs[r.same_as])
            elif r.controller_from is not None and r.controller_from not in ep.runs:
                continue
            else:
                tr = _new_training(i, r, spec, base, ep, quick, code, train, plant)
            named = [(c.name, setup) for c, (setup, _) in zip(judged, conds, strict=True)]
            judge_key = (
                judge_job(i, r, spec.name, base, tr, named, cond_key, code, train, judge, plant) if conds else None
            )
        except NfgripError as e:
            problems.append(_problem(f"runs[{i}]", e))
            continue
        ep.runs[r.id] = RunPlan(
            r.id,
            r.label,
            r.method,
            tr.train_key,
            judge_key,
            tr.start,
            tr.start_name,
            tr.interactions - tr.healthy,
            tr.minutes,
            tr.training_file,
            tr.hyperparameters,
            r.same_as,
            r.limiter,
            tr.healthy,
            dict(tr.variants),
        )
    if not problems:
        from .checks import experiment_problems

        more, ep.printed = experiment_problems(ep, quick)
        problems += more
    if problems:
        raise locate(lo.path, problems)
    return ep


def build_plan(
    loaded: Sequence[Loaded],
    *,
    quick: bool,
    seeds: int | None = None,
    seed: int | None = None,
    plant: str | None = None,
) -> Plan:
    """Every experiment's jobs, keyed; identical jobs of several experiments are one job. ``seeds`` and
    ``seed`` (the first) override the files'; ``plant`` (``--plant``) runs every simulated trial, training
    and judging, on that plant (None: each scenario's)."""
    code = code_digest()
    train: dict[str, TrainJob] = {}
    judge: dict[str, JudgeJob] = {}
    plans = [
        _experiment_plan(lo, quick=quick, seeds=seeds, seed=seed, code=code, train=train, judge=judge, plant=plant)
        for lo in loaded
    ]
    agreement = None
    if quick:
        from .preview import claim_digests, load_agreement

        paths = {ep.spec.name: ep.loaded.path for ep in plans}
        claims = {
            c: {"experiments": [ep.spec.name for ep in plans if c in ep.spec.claims]}
            for ep in plans
            for c in ep.spec.claims
        }
        agreement = (*load_agreement(), claim_digests(paths, claims))
    return Plan(plans, train, judge, quick, calibration_job(quick, code), agreement)


def combined(plans: Sequence[Plan]) -> Plan:
    """Several plans (one per plant, say) as one to :func:`execute`: every job of each, an identical job
    (the calibration, which every plant shares) once; each plan's report is made from its own plan."""
    train: dict[str, TrainJob] = {}
    judge: dict[str, JudgeJob] = {}
    for p in plans:
        train.update(p.train)
        judge.update(p.judge)
    cal = next((p.calibration for p in plans if p.calibration is not None), None)
    return Plan([ep for p in plans for ep in p.experiments], train, judge, plans[0].quick, cal)


def keys_of(plan: Plan) -> set[str]:
    """Every job's key of ``plan`` (its calibration's too)."""
    return {*plan.train, *plan.judge, *([plan.calibration.key] if plan.calibration is not None else [])}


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
    executor: str = "local",
    ray_address: str | None = None,
) -> Outcome:
    """Every job of the plan, from the cache where it is there, else computed (training on ``jobs``
    processes of ``executor`` (local or ray), then judging) and stored. ``on_done(key, label, cached)``
    after each job."""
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
            hit = load_cached(cache, key, job)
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
    if executor == "local" and (jobs <= 1 or len(todo_train) + len(todo_judge) + len(todo_cal) <= 1):
        for cj in todo_cal:
            done(cj.key, cj.label, run_calibration(cj), True)
        # a limiter's training after the training it takes controller (1) from
        for job in sorted(todo_train, key=lambda j: j.upstream is not None):
            up = None if job.upstream is None else payloads[job.upstream]
            done(job.key, job.label, run_train(job, up), True)
        for jj in todo_judge:
            done(jj.key, jj.label, run_judge(jj, payloads[jj.train_key]), True)
        return Outcome(payloads, computed)
    from ..experiments.executors import JobsLost, job_pool

    # a pool whose workers die with this process (or Ray); a job whose worker is killed runs again (at
    # most twice); what finished is stored as it finishes, so a job lost for good costs only itself
    with job_pool(executor, jobs, ray_address) as pool:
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
