"""One training entry point with a method registry: a built configuration in, a result out (numpy only).

:func:`train` looks the method up in :data:`METHODS` and returns a :class:`TrainingResult`: the learned
network, its history (one value per epoch or interaction) and the provenance that a learned rule-base
file records (method, data and its SHA-256, seed, hyperparameters, outcome, nfgrip version). The
command line only parses flags, builds a :class:`TrainingConfig` (:func:`nfgrip_cli.build.training_config`)
and renders; the same call trains from Python.

Methods: ``supervised`` (Section 5.4.1, :mod:`.supervised`, from demonstrations — a CSV or recorded with
the simulated operator, :mod:`nfgrip_cli.plant.operator`), ``reinforcement`` (Section 5.4.2,
:mod:`.garic`: on-line over a sequence of interactions, from the initial rule base), ``hybrid`` (Section 5.4.3) and
``limiter`` (Section 5.6.4, :mod:`.limiter`: controller (2) of Figure 5.21 on-line, controller (1) frozen).

Random streams (:func:`nfgrip_cli.seeding.streams` of the configuration's seed): ``operator`` records the
demonstrations, ``exploration`` draws a random start (``init: random``), ``shuffle`` orders on-line
epochs.
"""

from __future__ import annotations

import hashlib
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from .. import __version__
from ..errors import InputError
from ..fuzzy.membership import FloatArray
from ..plant.operator import Demonstrations, OperatorParams, record_demonstrations
from ..seeding import sequences, streams
from ..sim.setup import SimSetup
from .confidences import Init, from_scratch
from .hybrid import Hybrid
from .mdp import MDP, MdpReward
from .methods import ONLINE
from .online import loop
from .online.loop import InteractionLog, OnlineState
from .online.params import GaricParams, HybridParams, LimiterParams
from .online.reward import SlipReward
from .online.schedule import Schedule, sensor_failure_schedule, with_healthy_phase
from .supervised import MAX_FIRING_VALUES, SupervisedParams, train_supervised

Progress = Callable[[int, float], None]
"""``progress(step, value)``: epoch and MSE for supervised learning"""


@dataclass(frozen=True)
class DataSource:
    """Training pairs read from a file: inputs ``X`` (N, n) in the network's input order, targets ``y`` (N,)."""

    X: FloatArray
    y: FloatArray
    sha256: str
    description: str
    """where the data came from (the file name)"""


@dataclass(frozen=True)
class RecordSource:
    """Demonstrations to record with the simulated operator: setups gripped in turn."""

    setups: tuple[SimSetup, ...]
    trials: int
    max_attempts: int
    description: str
    """what was recorded (scenario names), for the provenance"""
    operator: OperatorParams = field(default_factory=OperatorParams)


@dataclass(frozen=True)
class OnlineSource:
    """On-line learning: interactions of ``setup`` (its duration is the interaction's length)."""

    setup: SimSetup
    protocol: str
    """``sensor-failure`` (faults from their start in the first interaction, from t = 0 after) or ``repeat``"""
    interactions: int
    description: str
    mdp: MDP | None = None
    """the reward: the MDP's when given, else the slip reward"""
    failure_reward: float = -10.0
    healthy: int = 0
    """interactions run first without the setup's faults; the protocol starts after them"""
    scenario_s: float | None = None
    """the scenario's own duration, s (the figures' traces run this long; the interactions ``setup``'s)"""

    def schedule(self) -> Schedule:
        """Interaction index -> the setup it runs (``healthy`` interactions without faults, then ``protocol``)."""
        setup = self.setup
        protocol = sensor_failure_schedule(setup) if self.protocol == "sensor-failure" else (lambda i: setup)
        return with_healthy_phase(protocol, setup, self.healthy)

    def reward(self, batch: int) -> MdpReward | SlipReward:
        """A fresh reward for ``batch`` learners: the MDP's, or the slip reward."""
        period = self.setup.control_period_s
        return MdpReward(self.mdp, period) if self.mdp is not None else SlipReward(period, self.failure_reward)


@dataclass(frozen=True)
class TrainingConfig:
    """Everything a training run needs, built from files and flags (see :func:`nfgrip_cli.build.training_config`)."""

    method: str
    init: Any
    """the rule model giving the structure and the start: a FuzzyNetwork (a hierarchy for on-line learning)"""
    init_name: str
    source: DataSource | RecordSource | OnlineSource
    seed: int = 0
    from_scratch: bool = True
    init_mode: Init = "uniform"
    supervised: SupervisedParams = field(default_factory=SupervisedParams)
    garic: GaricParams = field(default_factory=GaricParams)
    hybrid: HybridParams | None = None
    """the hybrid's background network (``method: hybrid``)"""
    prelabelled: DataSource | RecordSource | None = None
    """the hybrid's pre-labelled data"""
    hyperparameters: dict[str, Any] = field(default_factory=dict)
    """the hyperparameters as the file states them, recorded in the provenance"""
    limiter: LimiterParams = field(default_factory=LimiterParams)
    """``method: limiter``: the limiter learner's constants (``init`` is then controller (2)'s start)"""
    controller_1: Any = None
    """``method: limiter``: controller (1), the voltage rule model run frozen and greedy"""


@dataclass(frozen=True, eq=False)
class TrainingResult:
    network: Any
    """the learned rule model (a FuzzyNetwork, or the hierarchy)"""
    history: FloatArray
    """per epoch (supervised: MSE, V^2) or per interaction (reinforcement: the return)"""
    provenance: dict[str, Any]
    converged: bool
    summary: str
    """one line for the user: what happened"""
    demonstrations: Demonstrations | None = None
    """the recorded demonstrations, when the source was a recording"""
    interactions: tuple[InteractionLog, ...] = ()
    """on-line learning: what happened in each interaction (without the confidences after it, which
    ``on_interaction`` sees: a long trial keeps about a kilobyte per interaction)"""
    state: OnlineState | None = None
    """on-line learning: the learner's state after the last interaction (for a checkpoint)"""


def prelabelled_pairs(config: TrainingConfig) -> tuple[FloatArray, FloatArray] | None:
    """The hybrid's pre-labelled (inputs, voltage) pairs: read, recorded with the operator, or none."""
    src = config.prelabelled
    if src is None:
        return None
    if isinstance(src, DataSource):
        return src.X, src.y
    demos = record(src, config.seed)
    return demos.inputs(config.init.input_names), demos.voltage_v


def record(source: RecordSource, seed: int) -> Demonstrations:
    """The operator's demonstrations for ``source``, from the ``operator`` seed sequence of ``seed``

    (it spawns each attempt's operator, disturbance and sensor-noise streams)."""
    return record_demonstrations(
        source.setups, source.trials, source.operator, sequences(seed)["operator"], source.max_attempts
    )


def demonstrations_digest(demos: Demonstrations) -> str:
    """SHA-256 of the demonstrations as :func:`nfgrip_cli.datasets.demonstrations_csv` writes them."""
    from ..datasets import demonstrations_csv

    return hashlib.sha256(demonstrations_csv(demos).encode()).hexdigest()


def _supervised(config: TrainingConfig, progress: Progress | None) -> TrainingResult:
    rngs = streams(config.seed)
    net0 = config.init
    demos = None
    if isinstance(config.source, OnlineSource):
        raise InputError("supervised learning needs demonstrations (--data, or record them)")
    if isinstance(config.source, DataSource):
        X, y, digest, desc = config.source.X, config.source.y, config.source.sha256, config.source.description
    else:
        demos = record(config.source, config.seed)
        X, y = demos.inputs(net0.input_names), demos.voltage_v
        digest, desc = demonstrations_digest(demos), config.source.description
    if len(y) * net0.n_cells > MAX_FIRING_VALUES:
        raise InputError(
            f"{len(y):,} rows x {net0.n_cells:,} antecedents = {len(y) * net0.n_cells:,} firing strengths, above "
            f"the limit of {MAX_FIRING_VALUES:,} held in memory; use fewer rows or a rule base with fewer sets"
        )
    net = from_scratch(net0, config.init_mode, rngs["exploration"]) if config.from_scratch else net0
    res = train_supervised(net, X, y, config.supervised, rngs["shuffle"], progress)
    provenance = {
        "method": "supervised",
        "data": desc,
        "data_sha256": digest,
        "rows": int(len(y)),
        "init": config.init_name,
        "from_scratch": bool(config.from_scratch),
        "seed": int(config.seed),
        "hyperparameters": dict(config.hyperparameters),
        "epochs": int(res.epochs),
        "converged": bool(res.converged),
        "final_mse_v2": float(res.final_mse),
        "nfgrip_version": __version__,
    }
    status = "converged" if res.converged else "NOT converged"
    summary = (
        f"{status}: MSE {res.final_mse:.4f} V² (target {config.supervised.target_mse}) after {res.epochs} "
        f"epoch(s) on {len(y)} rows"
    )
    return TrainingResult(res.network, res.history, provenance, res.converged, summary, demos)


def learner_of(config: TrainingConfig) -> Any:
    """The on-line learner of a configuration of an on-line method (:data:`.methods.ONLINE`; one seed)."""
    import importlib

    if config.method not in ONLINE:
        raise InputError(f"{config.method!r} is not an on-line method (known: {', '.join(ONLINE)})")
    module, factory = ONLINE[config.method][1].split(":")
    return getattr(importlib.import_module(module), factory)(config)


def _online(
    config: TrainingConfig,
    progress: Progress | None,
    resume: tuple[OnlineState, int, str] | None = None,
    on_interaction: Callable[[InteractionLog, OnlineState], None] | None = None,
) -> TrainingResult:
    """An on-line learner (GARIC, the hybrid, the limiter's controller (2)) over the source's interactions;
    ``resume`` = (state, next interaction, the held pattern so far: ``H``/``F`` per interaction) continues a
    trial; ``on_interaction(log, state)`` is called after each (a checkpoint, the rows of ``--log``)."""
    src = config.source
    if not isinstance(src, OnlineSource):
        raise InputError(f"{config.method} learning runs interactions of a scenario (give --scenario)")
    learner = learner_of(config)
    state, start, before = (None, 0, "") if resume is None else resume
    if start > src.interactions:
        raise InputError(f"the checkpoint is at interaction {start}, beyond the {src.interactions} asked for")
    hybrid = None
    if config.method == "hybrid":
        if resume is not None:
            raise InputError("--resume is not supported for the hybrid (its labelled windows are not checkpointed)")
        period = src.setup.control_period_s
        hybrid = Hybrid(config.init, config.hybrid or HybridParams(), 1, period, prelabelled_pairs(config))

    def each(log: InteractionLog, st: OnlineState) -> None:
        if hybrid is not None:
            hybrid.after(log, st)
        if progress is not None:
            progress(log.index + 1, float(log.held[0]))
        if on_interaction is not None:
            on_interaction(log, st)

    res = loop.train(
        learner,
        src.schedule(),
        src.interactions - start,
        [config.seed],
        state=state,
        start=start,
        callback=each,
        reward=src.reward,
        recorder=None if hybrid is None else hybrid.record,
        log_weights=False,
    )
    logs = res.logs
    held = [bool(log.held[0]) for log in logs]
    pattern = before + "".join("H" if h else "F" for h in held)
    limiter = _limiter_notes(config, logs) if config.method == "limiter" else {}
    base = "mdp" if src.mdp is not None else f"slip (failure {src.failure_reward:g})"
    provenance: dict[str, Any] = {
        "method": config.method,
        "scenario": src.description,
        "protocol": src.protocol,
        "interactions": int(src.interactions),
        "reward": base + limiter.get("reward", ""),
        "init": config.init_name,
        **({"start": limiter["start"]} if limiter else {}),
        "seed": int(config.seed),
        "hyperparameters": dict(config.hyperparameters),
        "held_per_interaction": pattern,
        **({"path_error_m_s_last": limiter["path_error_m_s_last"]} if limiter else {}),
        "diverged": bool(res.state.diverged_at is not None and res.state.diverged_at[0] > 0),
        "nfgrip_version": __version__,
    }
    span = f"interactions {start + 1}-{src.interactions}" if held else f"none left after the checkpoint's {start}"
    summary = f"{span}: held in {sum(held)} of {len(held)} (all: {pattern}; F: a failure)" + limiter.get("summary", "")
    note = divergence_note(logs, res.state)
    if note:
        provenance["diverged_at_interaction"] = int(res.state.diverged_at[0])  # type: ignore[index]
        summary += "; " + note
    if hybrid is not None:
        summary += _hybrid_notes(hybrid, provenance)
    return TrainingResult(
        network=res.models[0],
        history=np.array([float(log.reward[0]) for log in logs]),
        provenance=provenance,
        converged=bool(held and held[-1]),
        summary=summary,
        interactions=tuple(logs),
        state=res.state,
    )


def _limiter_notes(config: TrainingConfig, logs: Sequence[Any]) -> dict[str, Any]:
    """The limiter's additions: to the reward's name, its start, the last path error, and to the summary."""
    path = [float(log.path_error_m_s[0]) for log in logs]
    return {
        "reward": f" - {config.limiter.path_cost:g} x path error (m/s)",
        "start": "uniform" if config.from_scratch else "file",
        "path_error_m_s_last": round(path[-1], 4) if path else None,
        "summary": f"; path error {path[0]:.1f} -> {path[-1]:.1f} m/s (first, last interaction, exploring)"
        if path
        else "",
    }


def _hybrid_notes(hybrid: Hybrid, provenance: dict[str, Any]) -> str:
    """The hybrid's provenance entries (transfers, labelled rows), and its summary's addition."""
    moved = [h.transferred[0] for h in hybrid.history]
    provenance["hybrid_transferred_per_interaction"] = moved
    provenance["hybrid_labelled_rows"] = hybrid.history[-1].rows[0] if hybrid.history else 0
    return f"; hybrid: {sum(moved)} confidence transfer(s), {provenance['hybrid_labelled_rows']} labelled rows"


Method = Callable[..., TrainingResult]
METHODS: dict[str, Method] = {"supervised": _supervised, **dict.fromkeys(ONLINE, _online)}
"""the learning methods by name: ``fn(config, progress, **options)``"""


def train(config: TrainingConfig, progress: Progress | None = None, **options: Any) -> TrainingResult:
    """Run the configuration's method (see :data:`METHODS`); ``options`` go to the method
    (``reinforcement``: ``resume=(state, next interaction)``, ``on_interaction=fn(log, state)``)."""
    fn = METHODS.get(config.method)
    if fn is None:
        raise InputError(f"unknown training method {config.method!r} (known: {', '.join(METHODS)})")
    return fn(config, progress, **options)


def history_rows(result: TrainingResult) -> Sequence[tuple[int, float]]:
    """(epoch, value) pairs of the history, epochs counted from 1."""
    return [(i + 1, float(v)) for i, v in enumerate(np.asarray(result.history))]


ELIGIBILITY_FILE = "training/reinforcement-eligibility.yaml"
"""the shipped constants whose critic stays within the divergence bound (suggested when one crosses it)"""


def divergence_note(logs: Sequence[Any], state: Any, learner: int = 0) -> str:
    """What the summary says of learner ``learner``'s divergence: the interaction where its critic first
    crossed the bound of :mod:`~nfgrip_cli.learn.online.divergence` (its |r̂| and the bound there), where
    learning stopped (non-finite values), and the constants to try instead; "" if it did not diverge."""
    at = state.diverged_at
    if at is None or at[learner] <= 0:
        return ""
    first = int(at[learner])
    log = next((lg for lg in logs if lg.index + 1 == first), None)
    where = f"interaction {first}"
    if log is not None:
        where += (
            f" (|r̂| reached {float(log.max_abs_rhat[learner]):.3g}, bound {float(log.rhat_bound[learner]):.3g}; "
            f"the critic's reach {float(log.critic_reach[learner]):.3g})"
        )
    stop = next((lg.index + 1 for lg in logs if lg.stopped[learner]), None)
    stopped = f"; its values turned non-finite and learning stopped in interaction {stop}" if stop else ""
    return f"the critic DIVERGED from {where}{stopped}; try the constants of {ELIGIBILITY_FILE}"
