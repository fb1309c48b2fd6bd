"""``kind: training`` — what to learn from, where to start, and the learner's hyperparameters.

Paths inside the file are relative to the file.  Command-line flags override the file's values.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any, Literal

from pydantic import Field, ValidationError, create_model

from ..errors import InputError, Problem
from ..learn.methods import METHODS
from ..learn.online.loop import MAX_INTERACTIONS  # noqa: F401  (re-exported: a documented bound)
from ..learn.online.params import NOT_NULL, Declared, GaricParams, HybridParams, LimiterParams, declared
from ..learn.supervised import MAX_FIRING_VALUES, SupervisedParams  # noqa: F401  (re-exported: a documented bound)
from .common import Bool, Int, Name, Real, Strict, Text

MAX_EPOCHS = 1_000_000
MAX_TRIALS = 1000
MAX_ATTEMPTS = 100_000
MAX_MSE_V2 = 100.0  # (2 x 5 V)^2: the largest squared error between two voltages in -5..5 V

_SP = SupervisedParams()  # the learner's defaults (the chapter's values) are the file's defaults


class SupervisedSpec(Strict):
    eta: Real = Field(default=_SP.eta, gt=0, le=100, description="(largest) learning rate (chapter: 0.5)")
    momentum: Real = Field(default=_SP.momentum, ge=0, lt=1, description="momentum constant m (chapter: 0.5)")
    target_mse: Real = Field(
        default=_SP.target_mse,
        gt=0,
        le=MAX_MSE_V2,
        description="stop at this mean squared error, V^2 (chapter: 0.2; at most (2 x 5 V)^2)",
    )
    max_epochs: Int = Field(
        default=_SP.max_epochs, ge=1, le=MAX_EPOCHS, description="give up (not converged) after this many"
    )
    mode: Literal["batch", "online"] = Field(default=_SP.mode, description="full-batch or per-sample updates")
    projection: Literal["simplex", "renormalise"] = Field(
        default=_SP.projection, description="after each update: Euclidean simplex projection, or clip and divide"
    )
    adaptive: Bool = Field(
        default=_SP.adaptive, description="batch mode: undo an epoch that raised the error and halve the rate"
    )
    init: Literal["uniform", "random"] = Field(
        default="uniform", description="initial confidences when learning from scratch"
    )


class RecordSpec(Strict):
    scenarios: list[Text] = Field(
        default_factory=lambda: ["can-50g", "can-125g", "can-210g"],
        description="scenario files or shipped names the operator grips in turn",
    )
    trials: Int = Field(default=15, ge=1, le=MAX_TRIALS, description="successful trials to keep (chapter: 15)")
    max_attempts: Int = Field(default=200, ge=1, le=MAX_ATTEMPTS, description="give up after this many trials")


def learner_fields(cls: type[Declared]) -> dict[str, Any]:
    """A learner's block fields, from its declarations (:mod:`~nfgrip_cli.learn.online.params`): each parameter
    under its name, with its bounds, its description, and ``null`` where the declaration allows it (the
    default where that is the learner's default); then the options that set a parameter (``horizon_s``)."""
    types: dict[type, Any] = {float: Real, int: Int, bool: Bool}
    out: dict[str, Any] = {}
    for name, (kind, default, d) in declared(cls).items():
        t: Any = Literal[d.choices] if d.choices else types[kind]
        if d.null is not NOT_NULL:
            t, default = t | None, None if default == d.null else default
        desc = d.description(cls.chapter_values)
        out[name] = (t, Field(default=default, ge=d.ge, gt=d.gt, le=d.le, lt=d.lt, description=desc))
    for o in cls.derived:
        out[o.name] = (Real | None, Field(default=o.default, gt=o.gt, le=o.le, description=o.doc))
    return out


class _Interactions(Strict):
    scenario: Text = Field(default="sensor-failure", description="scenario file or shipped name of the interactions")
    protocol: Literal["sensor-failure", "repeat"] = Field(
        default="sensor-failure",
        description="sensor-failure: the scenario's faults act from their start times in the first interaction "
        "and from t = 0 afterwards (the sensor stays failed); repeat: every interaction is the scenario as written",
    )
    interactions: Int = Field(default=10, ge=1, le=MAX_INTERACTIONS, description="interactions to run")
    healthy_interactions: Int | None = Field(
        default=None,
        ge=0,
        le=MAX_INTERACTIONS,
        description="interactions run first without the scenario's faults (healthy operation); the protocol "
        "starts after them (its first interaction is the one with the fault). Counted in interactions; none: 0",
    )
    interaction_s: Real = Field(default=6.0, gt=0, le=600, description="length of an interaction, s (chapter: ~6 s)")
    reward: Text = Field(
        default="slip",
        description="slip: minus the measured slip distance per period, failure_reward on a drop or crush; "
        "or an mdp file / shipped name (kind: mdp): the MDP's rewards",
    )
    failure_reward: Real = Field(default=-10.0, le=0, ge=-1e6, description="the slip reward's value on a failure")


class ReinforcementSpec(create_model("_Reinforcement", __base__=_Interactions, **learner_fields(GaricParams))):  # type: ignore[misc]
    """GARIC's constants (Section 5.4.2) and the on-line protocol; the defaults are the chapter's."""


#: options added after files were written (the decay, the stop rule, the pairing): left out of a dump where
#: not set, so that a file without them keeps its provenance and checkpoint fingerprint as before they existed
ADDED_OPTIONS = tuple(name for name, (_, _, d) in declared(GaricParams).items() if d.added)
ADDED_FIELDS = (*ADDED_OPTIONS, "healthy_interactions")
"""the added options and the protocol's fields added after files were written"""


def reinforcement_dump(rl: ReinforcementSpec) -> dict[str, Any]:
    """``rl.model_dump()`` without the fields of :data:`ADDED_FIELDS` that are not set."""
    return {k: v for k, v in rl.model_dump().items() if not (k in ADDED_FIELDS and v is None)}


class _Prelabelled(Strict):
    prelabelled: Text = Field(
        default="record",
        description="the SLN's pre-labelled data: record (the operator's demonstrations, the record block), "
        "none, or a demonstration CSV",
    )
    consequents: Literal["all", "listed"] = Field(
        default="all",
        description="the rule grid the ASN and the SLN learn over: all (every output set in every antecedent "
        "cell, the start's confidences where it lists them, 0 elsewhere: the chapter's network, Figure 5.9) or "
        "listed (only the consequents the init file lists: an ablation)",
    )


class HybridSpec(create_model("_Hybrid", __base__=_Prelabelled, **learner_fields(HybridParams))):  # type: ignore[misc]
    """The background supervised network of Section 5.4.3 (its learner is the ``supervised`` block)."""


class _LimiterStart(Strict):
    start: Literal["file", "uniform"] = Field(
        default="file",
        description="file: the init file's limiter table as printed; uniform: every output set allowed, "
        "confidences uniform (from scratch)",
    )


class LimiterSpec(create_model("_Limiter", __base__=_LimiterStart, **learner_fields(LimiterParams))):  # type: ignore[misc]
    """Controller (2) of Figure 5.21 learned on-line with its own critic (``method: limiter``); the
    interactions' scenario, protocol, length and base reward come from the ``reinforcement`` block."""


class TrainingSpec(Strict):
    kind: Literal["training"]
    name: Name = Field(min_length=1)
    description: Text = ""
    method: Literal[METHODS] = "supervised"  # type: ignore[valid-type]
    init: Text = Field(
        default="table-5.1-supervised",
        description="rule base giving the structure (inputs, sets, output) and, unless from_scratch, the start",
    )
    from_scratch: Bool = Field(
        default=True, description="every antecedent may use every output set; confidences start uniform"
    )
    start: Literal["file", "uniform"] = Field(
        default="file",
        description="methods reinforcement and hybrid: file: the init file's confidences; uniform: every output "
        "set allowed in every antecedent cell (every block of a hierarchy), confidences uniform: a start that "
        "knows nothing of the printed table (the control of claim 7; the limiter's is limiter.start)",
    )
    data: Text | None = Field(default=None, description="demonstration CSV; omit to record with the operator model")
    record: RecordSpec = RecordSpec()
    supervised: SupervisedSpec = SupervisedSpec()
    reinforcement: ReinforcementSpec = ReinforcementSpec()
    hybrid: HybridSpec = HybridSpec()
    limiter: LimiterSpec = LimiterSpec()
    seed: Int = Field(default=0, ge=0, lt=2**64)


def check_training(spec: TrainingSpec, strict: bool = False) -> tuple[list[Problem], list[Problem]]:
    errors: list[Problem] = []
    if spec.record.max_attempts < spec.record.trials:
        errors.append(Problem("record.max_attempts", "must be at least the number of trials to keep"))
    if not spec.record.scenarios:
        errors.append(Problem("record.scenarios", "needs at least one scenario"))
    if spec.start != "file" and spec.method not in ("reinforcement", "hybrid"):
        instead = {"supervised": "from_scratch", "limiter": "limiter.start"}.get(spec.method, "")
        errors.append(
            Problem(
                "start",
                f"start: {spec.start} is read by methods reinforcement and hybrid, not {spec.method}"
                + (f" (its start: {instead})" if instead else ""),
            )
        )
    rl = spec.reinforcement
    if rl.healthy_interactions is not None and rl.healthy_interactions >= rl.interactions:
        errors.append(
            Problem(
                "reinforcement.healthy_interactions",
                f"{rl.healthy_interactions} healthy interactions leave none of the {rl.interactions} for the "
                "protocol (healthy_interactions must be less than interactions)",
            )
        )
    return errors, []


def with_overrides(
    spec: TrainingSpec | None,
    base_dir: Path | None,
    top: dict[str, Any],
    supervised: dict[str, Any],
    reinforcement: dict[str, Any] | None = None,
    limiter: dict[str, Any] | None = None,
) -> TrainingSpec:
    """The training file's spec (or the defaults) with command-line overrides, validated.

    Names in the file are relative to ``base_dir`` (the file's folder) when such a file exists there,
    else taken as given (a shipped name, or a path from the working directory). ``top`` and
    ``supervised`` hold the flags given (None: not given), keyed by field name; a bad value is reported
    with its flag (``--eta: ...``).
    """
    data: dict[str, Any] = (spec or TrainingSpec(kind="training", name="cli")).model_dump()
    if spec is not None and base_dir is not None:

        def rel(name: str) -> str:
            p = base_dir / name
            return str(p) if p.exists() else name

        data["init"] = rel(data["init"])
        if data["data"] is not None:
            data["data"] = rel(data["data"])
        data["record"]["scenarios"] = [rel(s) for s in data["record"]["scenarios"]]
        data["reinforcement"]["scenario"] = rel(data["reinforcement"]["scenario"])
        if data["reinforcement"]["reward"] != "slip":
            data["reinforcement"]["reward"] = rel(data["reinforcement"]["reward"])
    data |= {k: v for k, v in top.items() if v is not None}
    data["supervised"] |= {k: v for k, v in supervised.items() if v is not None}
    data["reinforcement"] |= {k: v for k, v in (reinforcement or {}).items() if v is not None}
    data["limiter"] |= {k: v for k, v in (limiter or {}).items() if v is not None}
    try:
        return TrainingSpec.model_validate(data)
    except ValidationError as e:
        msgs = "; ".join(f"--{str(err['loc'][-1]).replace('_', '-')}: {err['msg']}" for err in e.errors())
        raise InputError(f"bad option value: {msgs}") from None
