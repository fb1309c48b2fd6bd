"""Closed-loop simulation: stepwise :class:`Sim`, :func:`rollout` -> :class:`Trace`, metrics."""

from .metrics import Metrics, compute_metrics, phase_slip
from .observation import StepResult
from .rollout import Sim, rollout
from .setup import Controller, Readings, SimSetup
from .trace import Trace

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
