"""Pydantic models for each YAML file kind, and the loader (file -> spec)."""

from .controllers import HierarchySpec, LimiterSpec, check_hierarchy, check_limiter
from .loader import KINDS, Loaded, load_spec, register
from .mdp import MdpSpec, check_mdp
from .rulebase import RulebaseSpec, check_rulebase
from .scenario import ScenarioSpec, check_scenario
from .sweep import SweepSpec, check_sweep
from .training import TrainingSpec, check_training

register("rulebase", RulebaseSpec, check_rulebase, "fuzzy sets, output sets and rules with confidences")
register("training", TrainingSpec, check_training, "supervised training: data, start rule base, hyperparameters")
register(
    "scenario", ScenarioSpec, check_scenario, "one closed-loop trial: object, gripper, sensors, disturbances, faults"
)
register("mdp", MdpSpec, check_mdp, "the MDP transition graph: states, actions, arcs with probability and reward")
register("sweep", SweepSpec, check_sweep, "a grid: a base scenario, controllers, parameters to vary, seeds, metrics")
register("hierarchy", HierarchySpec, check_hierarchy, "Section 5.6.3: V = V_A (1 + b_B) from two rule bases")
register("limiter", LimiterSpec, check_limiter, "Section 5.6.4: a voltage controller and an acceleration limiter")

__all__ = [
    "KINDS",
    "HierarchySpec",
    "LimiterSpec",
    "Loaded",
    "MdpSpec",
    "RulebaseSpec",
    "ScenarioSpec",
    "SweepSpec",
    "TrainingSpec",
    "load_spec",
    "register",
]
