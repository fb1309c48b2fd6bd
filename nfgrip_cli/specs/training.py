"""``kind: training`` — what to learn from, where to start, and the learner's hyperparameters.

Paths inside the file are relative to the file.  Command-line flags override the file's values.
"""

from __future__ import annotations

from typing import Literal

from pydantic import Field

from ..errors import Problem
from ..learn.supervised import SupervisedParams
from .common import Bool, Int, Real, Strict, Text

MAX_EPOCHS = 1_000_000
MAX_TRIALS = 1000
MAX_ATTEMPTS = 100_000
MAX_MSE_V2 = 100.0  # (2 x 5 V)^2: the largest squared error between two voltages in -5..5 V
MAX_FIRING_VALUES = 20_000_000  # data rows x antecedents: the learner holds one firing strength for each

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


class TrainingSpec(Strict):
    kind: Literal["training"]
    name: Text = Field(min_length=1)
    description: Text = ""
    method: Literal["supervised"] = "supervised"
    init: Text = Field(
        default="table-5.1-supervised",
        description="rule base giving the structure (inputs, sets, output) and, unless from_scratch, the start",
    )
    from_scratch: Bool = Field(
        default=True, description="every antecedent may use every output set; confidences start uniform"
    )
    data: Text | None = Field(default=None, description="demonstration CSV; omit to record with the operator model")
    record: RecordSpec = RecordSpec()
    supervised: SupervisedSpec = SupervisedSpec()
    seed: Int = Field(default=0, ge=0, lt=2**64)


def check_training(spec: TrainingSpec, strict: bool = False) -> tuple[list[Problem], list[Problem]]:
    errors: list[Problem] = []
    if spec.record.max_attempts < spec.record.trials:
        errors.append(Problem("record.max_attempts", "must be at least the number of trials to keep"))
    if not spec.record.scenarios:
        errors.append(Problem("record.scenarios", "needs at least one scenario"))
    return errors, []
