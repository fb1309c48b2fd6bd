"""Closed-loop simulation: stepwise :class:`Sim`, :func:`rollout` -> :class:`Trace`, metrics."""

from .metrics import Metrics, compute_metrics, phase_slip
from .rollout import Controller, Readings, Sim, SimSetup, StepResult, Trace, rollout

__all__ = [
    "Controller",
    "Metrics",
    "Readings",
    "Sim",
    "SimSetup",
    "StepResult",
    "Trace",
    "compute_metrics",
    "phase_slip",
    "rollout",
]
