"""Specs -> numeric objects: the one place that translates validated files into numpy models."""

from __future__ import annotations

import copy
import dataclasses
import math
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any, TypeVar

import numpy as np

from .fuzzy import FuzzyNetwork, Partition
from .learn.mdp import ACTION_NAMES, FIXED, MDP, OK_FORM, STATE_NAMES, TIMED, Classifier
from .learn.methods import block_of
from .learn.online.params import Declared, GaricParams, HybridParams, LimiterParams, declared
from .learn.supervised import SupervisedParams
from .plant.disturbances import Pulse, accel_blocks
from .plant.gripper import GripperParams, ObjectParams
from .plant.sensors import Fault, SensorParams
from .sim.setup import SimSetup
from .specs.loader import Loaded
from .specs.mdp import MdpSpec, TimedReward
from .specs.rulebase import InputVar, OutputSet, RulebaseSpec, TriangleSet
from .specs.scenario import ScenarioSpec
from .specs.sweep import RangeSpec, SweepSpec
from .specs.training import ReinforcementSpec, SupervisedSpec, TrainingSpec, reinforcement_dump

P = TypeVar("P", bound=Declared)

if TYPE_CHECKING:
    from .experiments.sweep import SweepPlan
    from .learn.train import DataSource, OnlineSource, RecordSource, TrainingConfig
    from .sim.controllers import NetworkController


def partition_from_spec(inp: InputVar) -> Partition:
    lo, hi = inp.range
    names = tuple(inp.set_names())
    if all(isinstance(s, str) for s in inp.sets):
        return Partition.even(inp.name, lo, hi, names, inp.unit)
    pts = np.array([s.points for s in inp.sets if isinstance(s, TriangleSet)], dtype=float)
    return Partition.explicit(inp.name, lo, hi, names, pts, inp.shoulders, inp.unit)


def network_from_spec(spec: RulebaseSpec) -> FuzzyNetwork:
    parts = tuple(partition_from_spec(i) for i in spec.inputs)
    out_names = tuple(spec.output.sets)
    centres = np.array(
        [v.centre if isinstance(v, OutputSet) else float(v) for v in spec.output.sets.values()], dtype=float
    )
    widths = [v.width if isinstance(v, OutputSet) else None for v in spec.output.sets.values()]
    areas = np.array([w if w is not None else 1.0 for w in widths], dtype=float)
    shape = tuple(p.size for p in parts)
    P, K = int(np.prod(shape)), len(out_names)
    weights = np.zeros((P, K))
    mask = np.zeros((P, K), dtype=bool)
    index = [{n: j for j, n in enumerate(p.names)} for p in parts]
    col = {n: k for k, n in enumerate(out_names)}
    for rule in spec.rules:
        cell = int(np.ravel_multi_index(tuple(index[i][rule.if_[p.name]] for i, p in enumerate(parts)), shape))
        for cname, conf in rule.then.items():
            weights[cell, col[cname]] = conf
            mask[cell, col[cname]] = True
    rng = None if spec.output.range is None else (float(spec.output.range[0]), float(spec.output.range[1]))
    return FuzzyNetwork(parts, spec.output.name, out_names, centres, areas, weights, mask, rng, spec.output.unit)


def every_consequent(net: FuzzyNetwork) -> FuzzyNetwork:
    """``net`` with every output set allowed in every antecedent cell (the whole rule grid of Figure 5.9):
    its confidences where its file lists them, 0 elsewhere (the same controller, more it may learn)."""
    mask = np.ones_like(net.mask)
    return dataclasses.replace(net, mask=mask).with_weights(net.weights)


def uniform_start(model: Any) -> Any:
    """``model`` (a rule base or a hierarchy) with every output set allowed in every antecedent cell of every
    block and uniform confidences (:func:`~.learn.confidences.from_scratch`): the start that knows nothing
    of the printed table but its sets."""
    from .learn.confidences import from_scratch

    return model.with_blocks([from_scratch(b, "uniform", consequents="all") for b in model.blocks])


def setup_from_scenario(spec: ScenarioSpec) -> SimSetup:
    """A scenario file -> the simulator's numeric setup (units carried over one to one)."""
    g, o, s, d = spec.gripper, spec.object, spec.sensors, spec.disturbances
    gripper = GripperParams(
        kv_mm_s_per_volt=g.kv_mm_s_per_volt,
        tau_s=g.tau_s,
        voltage_limit_v=g.voltage_limit_v,
        gap_mm=g.opening_mm - o.width_mm,
        max_squeeze_mm=g.max_squeeze_mm,
        stiffness_n_per_mm=g.stiffness_n_per_mm,
        finger_length_mm=g.finger_length_mm,
        slip_threshold_mm_s=g.slip_threshold_mm_s,
        crush_warning_fraction=g.crush_warning_fraction,
    )
    obj = ObjectParams(
        mass_kg=o.mass_kg,
        mu_static=o.mu_static,
        mu_kinetic=o.mu_kinetic,
        crush_force_n=o.crush_force_n,
        width_mm=o.width_mm,
    )
    sensors = SensorParams(
        slip_range_mm_s=s.slip.range,
        slip_resolution_mm_s=s.slip.resolution,
        force_range_mn=s.force.range,
        force_resolution_mn=s.force.resolution,
        accel_range_m_s2=s.acceleration.range,
        accel_resolution_m_s2=s.acceleration.resolution,
        slip_mode=s.slip_mode,
    )
    faults = tuple(
        Fault(
            f.sensor,
            f.kind,
            math.nan if f.value is None else f.value,
            f.start_s,
            math.inf if f.end_s is None else f.end_s,
        )
        for f in spec.faults
    )
    pulses = tuple(Pulse(p.start_s, p.width_s, p.force_n) for p in d.pulses)
    acc = d.acceleration
    points = (
        list(acc.points)
        if acc.points
        else accel_blocks([(b.start_s, b.end_s, b.value_m_s2) for b in acc.blocks], acc.ramp_s)
    )
    return SimSetup(
        duration_s=spec.duration_s,
        control_period_s=spec.control_period_s,
        dt_s=spec.physics_step_s,
        gripper=gripper,
        obj=obj,
        sensors=sensors,
        faults=faults,
        pulses=pulses,
        accel_points=tuple(points),
        liftoff_s=spec.liftoff_s,
        seed=spec.seed,
        plant=spec.plant,
    )


def rules_from_network(net: FuzzyNetwork, digits: int = 4) -> list[dict[str, dict[str, float | str]]]:
    """The network's confidences as rule entries (``if``/``then``) for a rule-base file.

    Confidences are rounded to ``digits`` decimals; consequents that round to 0 are left out, except
    that a rule keeps at least its largest consequent.  Cells no consequent may use are left out.
    """
    rules: list[dict[str, dict[str, float | str]]] = []
    for c, label in enumerate(net.cell_labels()):
        allowed = np.nonzero(net.mask[c])[0]
        if allowed.size == 0:
            continue
        then: dict[str, float | str] = {}
        for k in allowed:
            v = round(float(net.weights[c, k]), digits)
            if v > 0.0:
                then[net.output_names[k]] = v
        if not then:
            best = int(allowed[np.argmax(net.weights[c, allowed])])
            then[net.output_names[best]] = round(float(net.weights[c, best]), digits)
        rules.append({"if": dict(zip(net.input_names, label, strict=True)), "then": then})
    return rules


def supervised_params_from_spec(sp: SupervisedSpec) -> SupervisedParams:
    """The learner's parameters (``sp.init`` picks the start instead, see ``learn.confidences``)."""
    return SupervisedParams(
        eta=sp.eta,
        momentum=sp.momentum,
        target_mse=sp.target_mse,
        max_epochs=sp.max_epochs,
        mode=sp.mode,
        projection=sp.projection,
        adaptive=sp.adaptive,
    )


def demo_setups(scenarios: Sequence[str], masses: Sequence[float] = ()) -> tuple[list[SimSetup], tuple[Path, ...]]:
    """Simulator setups for the operator (each scenario once per mass, kg), and the scenario files read."""
    from .errors import InputError
    from .resources import resolve
    from .specs import load_spec
    from .specs.scenario import MAX_MASS_KG

    bad = [m for m in masses if not 0 < m <= MAX_MASS_KG]  # NaN and inf fail too
    if bad:
        raise InputError(f"--mass {bad[0]}: a mass must be a finite number in (0, {MAX_MASS_KG:g}] kg")
    loaded = [load_spec(resolve(s, "scenarios"), expect="scenario") for s in scenarios]
    setups = []
    for lo in loaded:
        base = setup_from_scenario(lo.spec)
        if not masses:
            setups.append(base)
        setups += [dataclasses.replace(base, obj=dataclasses.replace(base.obj, mass_kg=m)) for m in masses]
    return setups, tuple(lo.path for lo in loaded)


def training_config(spec: TrainingSpec) -> tuple[TrainingConfig, tuple[Path, ...], tuple[Any, ...]]:
    """A validated training spec -> the learner's configuration, every file it read (to protect), and the
    start's rule-base specs (the learned tables are written in their shape: a rule base, or A and B)."""
    if block_of(spec.method) == "limiter":
        return _limiter_config(spec)
    if block_of(spec.method) == "reinforcement":
        return _online_config(spec)
    return _supervised_config(spec)


def _online_config(spec: TrainingSpec) -> tuple[TrainingConfig, tuple[Path, ...], tuple[Any, ...]]:
    """``method: reinforcement`` or ``hybrid``: GARIC from the init file (a rule base, or a hierarchy for
    reinforcement), the interactions and constants from the ``reinforcement`` block."""
    from .errors import InputError
    from .learn.train import TrainingConfig

    start = load_controller(spec.init)
    if start.kind == "limiter" or (spec.method == "hybrid" and start.kind != "rulebase"):
        what = "a rule base" if spec.method == "hybrid" else "a rule base or a hierarchy"
        raise InputError(f"--init {spec.init}: {spec.method} learning starts from {what}, not a {start.kind}")
    if spec.method == "hybrid" and spec.hybrid.consequents == "all":
        start = dataclasses.replace(start, model=every_consequent(start.model))
    if spec.start == "uniform":
        start = dataclasses.replace(start, model=uniform_start(start.model))
    rl = spec.reinforcement
    online, source_files = _online_source(rl)
    files: list[Path] = [*start.files, *source_files]
    hybrid: HybridParams | None = None
    prelabelled: DataSource | RecordSource | None = None
    hyper = reinforcement_dump(rl)
    if spec.method == "hybrid":
        hybrid, prelabelled, hybrid_files = _hybrid(spec, start.model)
        files += hybrid_files
        hyper |= {"hybrid": spec.hybrid.model_dump(), "supervised": spec.supervised.model_dump()}
    config = TrainingConfig(
        method=spec.method,
        init=start.model,
        init_name=start.name,
        source=online,
        seed=spec.seed,
        from_scratch=False,
        garic=params_from_block(GaricParams, rl, online.setup.control_period_s),
        hybrid=hybrid,
        prelabelled=prelabelled,
        hyperparameters=hyper,
    )
    return config, tuple(files), start.rule_specs


def _hybrid(spec: TrainingSpec, net: FuzzyNetwork) -> tuple[HybridParams, DataSource | RecordSource | None, list[Path]]:
    """The ``hybrid`` block: the background learner's constants, its pre-labelled data and the files read."""
    from .datasets import read_dataset
    from .learn.train import DataSource, RecordSource

    hy = spec.hybrid
    hybrid = params_from_block(HybridParams, hy, supervised=supervised_params_from_spec(spec.supervised))
    if hy.prelabelled == "record":
        setups, scenario_files = demo_setups(spec.record.scenarios)
        source = RecordSource(tuple(setups), spec.record.trials, spec.record.max_attempts, "recorded demonstrations")
        return hybrid, source, list(scenario_files)
    if hy.prelabelled == "none":
        return hybrid, None, []
    path = Path(hy.prelabelled)
    ds = read_dataset(path, net)
    return hybrid, DataSource(ds.X, ds.y, ds.sha256, str(path)), [path]


def _supervised_config(spec: TrainingSpec) -> tuple[TrainingConfig, tuple[Path, ...], tuple[Any, ...]]:
    """``method: supervised``: from a demonstration CSV, or from demonstrations the operator records."""
    from .datasets import read_dataset
    from .learn.train import DataSource, RecordSource, TrainingConfig
    from .resources import resolve
    from .specs import load_spec

    init = load_spec(resolve(spec.init, "rulebases"), expect="rulebase")
    net = network_from_spec(init.spec)
    files = [init.path]
    source: DataSource | RecordSource
    if spec.data is not None:
        path = Path(spec.data)
        ds = read_dataset(path, net)
        source = DataSource(ds.X, ds.y, ds.sha256, str(path))
        files.append(path)
    else:
        rec = spec.record
        setups, scenario_files = demo_setups(rec.scenarios)
        files += scenario_files
        desc = f"recorded: nfgrip data record --seed {spec.seed} ({', '.join(rec.scenarios)}, {rec.trials} trials)"
        source = RecordSource(tuple(setups), rec.trials, rec.max_attempts, desc)
    sp = spec.supervised
    config = TrainingConfig(
        method=spec.method,
        init=net,
        init_name=init.spec.name,
        source=source,
        seed=spec.seed,
        from_scratch=spec.from_scratch,
        init_mode=sp.init,
        supervised=supervised_params_from_spec(sp),
        hyperparameters=sp.model_dump(),
    )
    return config, tuple(files), (init.spec,)


def _online_source(rl: ReinforcementSpec) -> tuple[OnlineSource, list[Path]]:
    """The interactions of a training file's ``reinforcement`` block (scenario, protocol, length, reward)."""
    from .learn.train import OnlineSource
    from .resources import resolve
    from .specs import load_spec

    scen = load_spec(resolve(rl.scenario, "scenarios"), expect="scenario")
    files = [scen.path]
    own = setup_from_scenario(scen.spec)
    setup = dataclasses.replace(own, duration_s=rl.interaction_s)
    mdp = None
    if rl.reward != "slip":
        mdp_file = load_spec(resolve(rl.reward, "mdp"), expect="mdp")
        files.append(mdp_file.path)
        mdp = mdp_from_spec(mdp_file.spec)
    healthy = rl.healthy_interactions or 0
    first = f"{healthy} healthy, then " if healthy else ""
    desc = f"{scen.spec.name} ({first}{rl.protocol}, {rl.interaction_s:g} s interactions)"
    source = OnlineSource(setup, rl.protocol, rl.interactions, desc, mdp, rl.failure_reward, healthy, own.duration_s)
    return source, files


def _limiter_config(spec: TrainingSpec) -> tuple[TrainingConfig, tuple[Path, ...], tuple[Any, ...]]:
    """``method: limiter``: controller (1) from the init file's ``controller`` (frozen), controller (2)'s
    start from its ``limiter`` (as printed, or uniform with ``limiter.start: uniform``)."""
    from .errors import InputError
    from .learn.confidences import from_scratch
    from .learn.train import TrainingConfig
    from .specs import load_spec

    kind = load_spec(_resolve_controller(spec.init, None)).kind
    if kind != "limiter":
        raise InputError(
            f"--init {spec.init}: limiter learning starts from a kind: limiter file (controller (1) to run frozen, "
            f"controller (2) to learn), not a {kind}"
        )
    start = load_controller(spec.init)
    source, scen_files = _online_source(spec.reinforcement)
    lim = start.limiter if spec.limiter.start == "file" else from_scratch(start.limiter, "uniform", consequents="all")
    hyper = {
        "limiter": spec.limiter.model_dump(),
        "reinforcement": {
            k: v
            for k, v in spec.reinforcement.model_dump().items()
            if k in ("scenario", "protocol", "interactions", "interaction_s", "reward", "failure_reward")
            or (k == "healthy_interactions" and v is not None)
        },
    }
    config = TrainingConfig(
        method="limiter",
        init=lim,
        init_name=start.name,
        source=source,
        seed=spec.seed,
        from_scratch=spec.limiter.start == "uniform",
        limiter=params_from_block(LimiterParams, spec.limiter, source.setup.control_period_s),
        controller_1=start.model,
        hyperparameters=hyper,
    )
    return config, (*start.files, *scen_files), (start.limiter_spec,)


def mdp_from_spec(spec: MdpSpec) -> MDP:
    """A validated ``kind: mdp`` file -> the numeric MDP (states and actions in the chapter's order)."""
    S, A = len(STATE_NAMES), len(ACTION_NAMES)
    si = {n: i for i, n in enumerate(STATE_NAMES)}
    ai = {n: i for i, n in enumerate(ACTION_NAMES)}
    P = np.zeros((S, A, S))
    arc = np.zeros((S, A, S), dtype=bool)
    form = np.zeros((S, A, S), dtype=np.int8)
    value = np.zeros((S, A, S))
    for a in spec.arcs:
        k = (si[a.from_], ai[a.action], si[a.to])
        P[k] = spec.probability(a.probability)
        arc[k] = True
        r = a.reward
        if isinstance(r, TimedReward):
            form[k], value[k] = TIMED, r.timed
        elif r == "ok":
            form[k], value[k] = OK_FORM, spec.ok_reward.c
        elif r == "never":
            form[k], value[k] = FIXED, spec.never_expected_reward
        else:
            form[k], value[k] = FIXED, float(r)
    st = spec.states
    classifier = Classifier(
        not_touching_max_mn=st.not_touching.force_at_most_mn,
        slipping_above_mm_s=st.slipping.slip_above_mm_s,
        crushing_by=st.crushing.by,
        crushing_above_mn=math.inf if st.crushing.force_above_mn is None else st.crushing.force_above_mn,
        grip_above_v=spec.actions.grip.voltage_above_v,
    )
    return MDP(
        P=P,
        arc=arc,
        form=form,
        value=value,
        f_max_mn=spec.ok_reward.f_max_mn,
        never_expected=spec.never_expected_reward,
        classifier=classifier,
        start=si[spec.start],
    )


def params_from_block(cls: type[P], block: Any, control_period_s: float = math.nan, **groups: Any) -> P:
    """A learner's parameters (``GaricParams``, ``LimiterParams``, ``HybridParams``) from its training-file
    block (``reinforcement``, ``limiter``, ``hybrid``), generic over the declarations: each parameter the
    block's value, a ``null`` the declared :attr:`~nfgrip_cli.learn.online.params.Param.null` (``inf``: no
    clip, no decay; ``0``: never stop); then each option that sets a parameter (``horizon_s`` sets gamma from
    the control period) if given; ``groups``: the fields holding another learner's parameters, built."""
    values: dict[str, Any] = dict(groups)
    for name, (_, _, d) in declared(cls).items():
        v = getattr(block, name)
        values[name] = d.null if v is None else v
    for o in cls.derived:
        v = getattr(block, o.name)
        if v is not None:
            values[o.sets] = o.rule(v, control_period_s)
    return cls(**values)


def sweep_plan(loaded: Loaded, seed: int | None = None, seeds: int | None = None) -> tuple[SweepPlan, tuple[Path, ...]]:
    """A loaded ``kind: sweep`` file -> the plan to run, and every file it read (to protect).

    Names in the file are relative to the file's folder when such a file exists there, else shipped
    names. Everything that depends on the scenario is checked here and reported at its place in the
    sweep file: a list index the scenario does not have, a phase it does not have, a value (or a
    combination of values) that makes an invalid scenario, a controller that is not a voltage controller.
    ``seed``/``seeds`` override the file's.
    """
    import itertools

    from .errors import InputError, Problem
    from .experiments.sweep import SweepPlan
    from .resources import resolve
    from .specs import load_spec
    from .specs.loader import locate
    from .specs.sweep import path_tokens

    spec: SweepSpec = loaded.spec
    problems: list[Problem] = []
    files: list[Path] = [loaded.path]
    try:
        sc = load_spec(resolve(_relative(loaded.path.parent, spec.scenario), "scenarios"), expect="scenario")
    except InputError as e:
        raise locate(loaded.path, [Problem("scenario", str(e))]) from None
    files.append(sc.path)
    base = sc.spec.model_dump()
    controllers = _sweep_controllers(spec, loaded.path.parent, problems, files)
    tokens = [path_tokens(p.path) for p in spec.parameters]
    values = [p.value_list() for p in spec.parameters]
    problems += _parameter_problems(spec, base, tokens, values)
    columns = _sweep_columns(spec, sc.spec, problems)
    if problems:
        raise locate(loaded.path, problems)
    names = tuple(p.path for p in spec.parameters)
    combos = tuple(tuple(c) for c in itertools.product(*values))
    first = spec.seed if seed is None else seed
    count = spec.seeds if seeds is None else seeds
    _check_sweep_work(loaded.path, base, tokens, combos, len(controllers), count, seeds is not None)
    setups = _sweep_setups(loaded.path, base, names, tokens, combos)
    plan = SweepPlan(
        name=spec.name,
        parameters=names,
        combos=combos,
        setups=setups,
        controllers=controllers,
        seeds=tuple(range(first, first + count)),
        metrics=tuple(columns),
    )
    return plan, tuple(dict.fromkeys(files))


def _check_sweep_work(
    path: Path,
    base: dict[str, Any],
    tokens: list[tuple[str | int, ...]],
    combos: tuple[tuple[float, ...], ...],
    n_controllers: int,
    seeds: int,
    seeds_flag: bool,
) -> None:
    """The sweep's runs and runs x control steps are within :data:`~nfgrip_cli.experiments.grid.MAX_RUNS` and
    :data:`~nfgrip_cli.experiments.grid.MAX_RUN_STEPS` (the budget of ``simulate``), before any setup is
    built; ``seeds_flag``: the seeds came from ``--seeds``."""
    from .errors import InputError, Problem
    from .experiments.grid import MAX_RUN_STEPS, MAX_RUNS
    from .sim.setup import control_steps
    from .specs.loader import locate
    from .specs.sweep import MAX_SEEDS

    if seeds_flag and seeds > MAX_SEEDS:
        raise InputError(f"--seeds {seeds:,}: above the limit of {MAX_SEEDS:,} seeds per setup and controller")
    at = {toks: k for k, toks in enumerate(tokens)}
    d, c = at.get(("duration_s",)), at.get(("control_period_s",))  # varied: the steps differ between setups
    per_seed = n_controllers * sum(
        control_steps(
            base["duration_s"] if d is None else combo[d], base["control_period_s"] if c is None else combo[c]
        )
        for combo in combos
    )
    runs = len(combos) * n_controllers * seeds
    what = f"{len(combos):,} setups x {n_controllers} controllers x {seeds:,} seeds"
    most = min(MAX_RUN_STEPS // per_seed, MAX_RUNS // (len(combos) * n_controllers))
    fix = (
        f"use at most {most:,} seed{'' if most == 1 else 's'}"
        if most >= 1
        else "vary fewer values, use fewer controllers or a shorter scenario"
    )
    if seeds * per_seed > MAX_RUN_STEPS:
        msg = f"{what}: {seeds * per_seed:,} control steps in all, above the limit of {MAX_RUN_STEPS:,}; {fix}"
    elif runs > MAX_RUNS:
        msg = f"{what} = {runs:,} runs, above the limit of {MAX_RUNS:,}; {fix}"
    else:
        return
    if seeds_flag:
        raise InputError(f"--seeds {seeds:,}: {msg}")
    raise locate(path, [Problem("seeds" if seeds > 1 else "parameters", msg)])


def _relative(base_dir: Path, name: str) -> str:
    """``name`` relative to ``base_dir`` when such a file exists there, else as given (a shipped name)."""
    p = base_dir / name
    return str(p) if p.exists() else name


def _sweep_controllers(
    spec: SweepSpec, base_dir: Path, problems: list[Any], files: list[Path]
) -> dict[str, NetworkController]:
    """The sweep's voltage controllers by label (a repeated name gets ``#2``, ...); a file that does not load
    or build is a problem at its index; the files read are appended to ``files``."""
    from .errors import InputError, NfgripError, Problem
    from .resources import resolve
    from .sim.controllers import NetworkController
    from .specs import load_spec

    controllers: dict[str, NetworkController] = {}
    for i, name in enumerate(spec.controllers):
        try:
            rb = load_spec(resolve(_relative(base_dir, name), "rulebases"), expect="rulebase")
        except InputError as e:
            problems.append(Problem(f"controllers[{i}]", str(e)))
            continue
        label = rb.spec.name
        n = 2
        while label in controllers:
            label, n = f"{rb.spec.name}#{n}", n + 1
        try:
            controllers[label] = NetworkController(network_from_spec(rb.spec), str(rb.path))
        except NfgripError as e:
            problems.append(Problem(f"controllers[{i}]", str(e)))
        files.append(rb.path)
    return controllers


def _missing_index(base: dict[str, Any], scenario: str, toks: tuple[str | int, ...]) -> str | None:
    """Why the scenario (dumped: ``base``) has no such list entry (None: every index exists)."""
    cur: Any = base
    where = ""
    for tok in toks[:-1]:
        if isinstance(tok, int):
            if tok >= len(cur):
                n = len(cur)
                entries = "1 entry" if n == 1 else f"{n} entries"
                return f"the scenario {scenario!r} has {entries} in {where}: no [{tok}]"
            where += f"[{tok}]"
        else:
            where += f".{tok}" if where else tok
        cur = cur[tok]
    return None


def _scenario_with(
    base: dict[str, Any], assign: list[tuple[tuple[str | int, ...], float]], cross: bool = True
) -> tuple[ScenarioSpec | None, str | None]:
    """The scenario (dumped: ``base``) with the values assigned, or why it is invalid; ``cross``: also the
    checks between fields."""
    from pydantic import ValidationError

    from .specs.scenario import check_scenario

    data = copy.deepcopy(base)
    for toks, v in assign:
        cur: Any = data
        for tok in toks[:-1]:
            cur = cur[tok]
        cur[toks[-1]] = v
    try:
        s = ScenarioSpec.model_validate(data)
    except ValidationError as e:
        err = e.errors()[0]
        return None, str(err["msg"])
    if not cross:
        return s, None
    errors, _ = check_scenario(s)
    if errors:
        return None, errors[0].message
    return s, None


def _parameter_problems(
    spec: SweepSpec, base: dict[str, Any], tokens: list[tuple[str | int, ...]], values: list[list[float]]
) -> list[Any]:
    """Each varied parameter's path the scenario lacks, and its first value out of the field's own bounds."""
    from .errors import Problem

    problems = []
    for i, (p, toks, vals) in enumerate(zip(spec.parameters, tokens, values, strict=True)):
        missing = _missing_index(base, spec.scenario, toks)
        if missing is not None:
            problems.append(Problem(f"parameters[{i}].path", f"{p.path!r}: {missing}"))
            continue
        for j, v in enumerate(vals):
            _, why = _scenario_with(base, [(toks, v)], cross=False)  # a field's own bounds; between fields: later
            if why is not None:
                where = f"parameters[{i}].values" + ("" if isinstance(p.values, RangeSpec) else f"[{j}]")
                problems.append(Problem(where, f"{p.path} = {v:g}: {why}"))
                break
    return problems


def _sweep_columns(spec: SweepSpec, scenario: ScenarioSpec, problems: list[Any]) -> list[str]:
    """The metrics' columns over the scenario's phases; a metric naming a phase the scenario lacks, or a
    column an earlier metric collects, is a problem at its index."""
    from .errors import Problem
    from .specs.sweep import metric_columns

    phases = tuple(f"pulse_{k}" for k in range(1, len(scenario.disturbances.pulses) + 1))
    acc = scenario.disturbances.acceleration
    if acc.points or acc.blocks:
        phases += ("acceleration",)
    columns: list[str] = []
    for i, m in enumerate(spec.metrics):
        cols = metric_columns(m, phases)
        if isinstance(cols, str):
            problems.append(Problem(f"metrics[{i}]", cols))
            continue
        dup = [c for c in cols if c in columns]
        if dup:
            problems.append(Problem(f"metrics[{i}]", f"{dup[0]!r} is already collected by an earlier metric"))
        columns += [c for c in cols if c not in columns]
    return columns


def _sweep_setups(
    path: Path,
    base: dict[str, Any],
    names: tuple[str, ...],
    tokens: list[tuple[str | int, ...]],
    combos: tuple[tuple[float, ...], ...],
) -> dict[str, SimSetup]:
    """The simulator setup of every combination by label; the first three invalid ones reported at
    ``parameters`` in the sweep file ``path``."""
    from .errors import Problem
    from .experiments.sweep import combo_label
    from .specs.loader import locate

    setups: dict[str, SimSetup] = {}
    bad: list[str] = []
    for combo in combos:
        s, why = _scenario_with(base, list(zip(tokens, combo, strict=True)))
        if s is None:
            bad.append(f"{combo_label(names, combo)}: {why}")
            continue
        setups[combo_label(names, combo)] = setup_from_scenario(s)
    if bad:
        more = f" (and {len(bad) - 3} more combinations)" if len(bad) > 3 else ""
        raise locate(path, [Problem("parameters", "; ".join(bad[:3]) + more)])
    return setups


def _resolve_controller(name: str, base_dir: Path | None) -> Path:
    """A controller file: relative to ``base_dir``, or as given, or a shipped rule base, or a shipped
    controller (hierarchy, limiter)."""
    from .errors import InputError
    from .resources import resolve, shipped_names

    if base_dir is not None and (base_dir / name).is_file():
        return base_dir / name
    for kind in ("rulebases", "controllers"):
        try:
            return resolve(name, kind)
        except InputError:
            continue
    known = ", ".join(shipped_names("rulebases") + shipped_names("controllers"))
    raise InputError(f"{name}: no such file, and no shipped rule base or controller of that name (shipped: {known})")


@dataclasses.dataclass(frozen=True)
class LoadedController:
    """A controller file built: its name, the closed-loop controller, its rule model(s), the files read."""

    name: str
    kind: str
    controller: Any
    model: Any
    """the voltage controller's rule model (a FuzzyNetwork or a Hierarchy)"""
    files: tuple[Path, ...]
    rule_specs: tuple[Any, ...]
    """the rule-base specs the model was built from (a rule base: one; a hierarchy: A and B)"""
    limiter: Any = None
    """a limiter's controller (2) network, else None"""
    limiter_spec: Any = None
    """the rule-base spec controller (2) was built from (a limiter), else None"""


def load_controller(name: str, base_dir: Path | None = None, _depth: int = 0) -> LoadedController:
    """A ``rulebase``, ``hierarchy`` or ``limiter`` file (path or shipped name) as a closed-loop controller."""
    from .errors import InputError
    from .fuzzy.hierarchy import Hierarchy
    from .sim.controllers import LimiterController, NetworkController
    from .specs import load_spec

    if _depth > 4:
        raise InputError(f"{name}: controllers nest too deeply (a limiter of a limiter ...)")
    path = _resolve_controller(name, base_dir)
    lo = load_spec(path)
    label = str(path)
    if lo.kind == "rulebase":
        net = network_from_spec(lo.spec)
        return LoadedController(lo.spec.name, "rulebase", NetworkController(net, label), net, (path,), (lo.spec,))
    if lo.kind == "hierarchy":
        a = load_spec(_resolve_controller(lo.spec.a, path.parent), expect="rulebase")
        b = load_spec(_resolve_controller(lo.spec.b, path.parent), expect="rulebase")
        rng = None if lo.spec.output_range is None else (float(lo.spec.output_range[0]), float(lo.spec.output_range[1]))
        h = Hierarchy(network_from_spec(a.spec), network_from_spec(b.spec), rng)
        files: tuple[Path, ...] = (path, a.path, b.path)
        return LoadedController(lo.spec.name, "hierarchy", NetworkController(h, label), h, files, (a.spec, b.spec))
    if lo.kind == "limiter":
        inner = load_controller(lo.spec.controller, path.parent, _depth + 1)
        if inner.kind == "limiter":
            raise InputError(f"{path}: controller: {lo.spec.controller!r} is a limiter; give a voltage controller")
        lim = load_spec(_resolve_controller(lo.spec.limiter, path.parent), expect="rulebase")
        net = network_from_spec(lim.spec)
        ctrl = LimiterController(inner.controller, net, str(lim.path))
        files = (path, *inner.files, lim.path)
        return LoadedController(lo.spec.name, "limiter", ctrl, inner.model, files, inner.rule_specs, net, lim.spec)
    raise InputError(f"{path}: a {lo.kind} file is not a controller (give a rulebase, hierarchy or limiter file)")


def training_dump(spec: TrainingSpec) -> dict[str, Any]:
    """The training spec as plain data for a checkpoint's fingerprint
    (:func:`nfgrip_cli.learn.online.checkpoint.training_fingerprint`): reinforcement options added after
    checkpoints existed are left out while unset, so older checkpoints still resume."""
    dump = spec.model_dump()
    dump["reinforcement"] = reinforcement_dump(spec.reinforcement)
    return dump
