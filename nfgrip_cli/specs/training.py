"""``kind: training`` — what to learn from, where to start, and the learner's hyperparameters.

Paths inside the file are relative to the file.  Command-line flags override the file's values.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any, Literal

from pydantic import Field, ValidationError

from ..errors import InputError, Problem
from ..learn.supervised import SupervisedParams
from .common import Strict

_SP = SupervisedParams()  # the learner's defaults (the chapter's values) are the file's defaults


class SupervisedSpec(Strict):
    eta: float = Field(default=_SP.eta, gt=0, description="(largest) learning rate (chapter: 0.5)")
    momentum: float = Field(default=_SP.momentum, ge=0, lt=1, description="momentum constant m (chapter: 0.5)")
    target_mse: float = Field(
        default=_SP.target_mse, gt=0, description="stop at this mean squared error, V^2 (chapter: 0.2)"
    )
    max_epochs: int = Field(default=_SP.max_epochs, ge=1, description="give up (not converged) after this many")
    mode: Literal["batch", "online"] = Field(default=_SP.mode, description="full-batch or per-sample updates")
    projection: Literal["simplex", "renormalise"] = Field(
        default=_SP.projection, description="after each update: Euclidean simplex projection, or clip and divide"
    )
    adaptive: bool = Field(
        default=_SP.adaptive, description="batch mode: undo an epoch that raised the error and halve the rate"
    )
    init: Literal["uniform", "random"] = Field(
        default="uniform", description="initial confidences when learning from scratch"
    )


class RecordSpec(Strict):
    scenarios: list[str] = Field(
        default_factory=lambda: ["can-50g", "can-125g", "can-210g"],
        description="scenario files or shipped names the operator grips in turn",
    )
    trials: int = Field(default=15, ge=1, description="successful trials to keep (chapter: 15)")
    max_attempts: int = Field(default=200, ge=1, description="give up after this many trials")


class TrainingSpec(Strict):
    kind: Literal["training"]
    name: str = Field(min_length=1)
    description: str = ""
    method: Literal["supervised"] = "supervised"
    init: str = Field(
        default="table-5.1-supervised",
        description="rule base giving the structure (inputs, sets, output) and, unless from_scratch, the start",
    )
    from_scratch: bool = Field(
        default=True, description="every antecedent may use every output set; confidences start uniform"
    )
    data: str | None = Field(default=None, description="demonstration CSV; omit to record with the operator model")
    record: RecordSpec = RecordSpec()
    supervised: SupervisedSpec = SupervisedSpec()
    seed: int = Field(default=0, ge=0)


def check_training(spec: TrainingSpec, strict: bool = False) -> tuple[list[Problem], list[Problem]]:
    errors: list[Problem] = []
    if spec.record.max_attempts < spec.record.trials:
        errors.append(Problem("record.max_attempts", "must be at least the number of trials to keep"))
    if not spec.record.scenarios:
        errors.append(Problem("record.scenarios", "needs at least one scenario"))
    return errors, []


def with_overrides(
    spec: TrainingSpec | None, base_dir: Path | None, top: dict[str, Any], supervised: dict[str, Any]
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
    data |= {k: v for k, v in top.items() if v is not None}
    data["supervised"] |= {k: v for k, v in supervised.items() if v is not None}
    try:
        return TrainingSpec.model_validate(data)
    except ValidationError as e:
        msgs = "; ".join(f"--{str(err['loc'][-1]).replace('_', '-')}: {err['msg']}" for err in e.errors())
        raise InputError(f"bad option value: {msgs}") from None
