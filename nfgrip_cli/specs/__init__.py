"""Pydantic models for each YAML file kind, and the loader (file -> spec).

Each kind's module is imported the first time a file of that kind is loaded (start-up time); the model
classes are also reachable as attributes of this package (``nfgrip_cli.specs.RulebaseSpec``).
"""

from __future__ import annotations

import importlib
from typing import Any

from .loader import KINDS, Loaded, load_spec, register

register(
    "rulebase",
    "nfgrip_cli.specs.rulebase",
    "RulebaseSpec",
    "check_rulebase",
    "fuzzy sets, output sets and rules with confidences",
)
register(
    "training",
    "nfgrip_cli.specs.training",
    "TrainingSpec",
    "check_training",
    "training: data or interactions, the start rule base, hyperparameters",
)
register(
    "scenario",
    "nfgrip_cli.specs.scenario",
    "ScenarioSpec",
    "check_scenario",
    "one closed-loop trial: object, gripper, sensors, disturbances, faults",
)
register(
    "mdp",
    "nfgrip_cli.specs.mdp",
    "MdpSpec",
    "check_mdp",
    "the MDP transition graph: states, actions, arcs with probability and reward",
)
register(
    "sweep",
    "nfgrip_cli.specs.sweep",
    "SweepSpec",
    "check_sweep",
    "a grid: a base scenario, controllers, parameters to vary, seeds, metrics",
)
register(
    "hierarchy",
    "nfgrip_cli.specs.controllers",
    "HierarchySpec",
    "check_hierarchy",
    "Section 5.6.3: V = V_A (1 + b_B) from two rule bases",
)
register(
    "limiter",
    "nfgrip_cli.specs.controllers",
    "LimiterSpec",
    "check_limiter",
    "Section 5.6.4: a voltage controller and an acceleration limiter",
)
register(
    "experiment",
    "nfgrip_cli.specs.experiment",
    "ExperimentSpec",
    "check_experiment",
    "one figure or table of the chapter: runs to train, conditions to judge, claims, tables",
)

register(
    "study",
    "nfgrip_cli.specs.study",
    "StudySpec",
    "check_study",
    "a training or an experiment's run over a grid of its parameters and the protocol, seeds, a selection rule",
)

_MODELS = {
    "ExperimentSpec": "experiment",
    "HierarchySpec": "controllers",
    "LimiterSpec": "controllers",
    "MdpSpec": "mdp",
    "RulebaseSpec": "rulebase",
    "ScenarioSpec": "scenario",
    "StudySpec": "study",
    "SweepSpec": "sweep",
    "TrainingSpec": "training",
}


def __getattr__(name: str) -> Any:
    if name in _MODELS:
        return getattr(importlib.import_module(f"nfgrip_cli.specs.{_MODELS[name]}"), name)
    raise AttributeError(f"module 'nfgrip_cli.specs' has no attribute {name!r}")


__all__ = ["KINDS", "Loaded", "load_spec", "register", *_MODELS]
