"""Learners for the rule confidences (numpy only: no pydantic, yaml, rich or typer here)."""

from .confidences import from_scratch, project, project_simplex
from .supervised import SupervisedParams, SupervisedResult, error_gradient, train_supervised

__all__ = [
    "SupervisedParams",
    "SupervisedResult",
    "error_gradient",
    "from_scratch",
    "project",
    "project_simplex",
    "train_supervised",
]
