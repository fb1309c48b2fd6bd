"""Pydantic models for each YAML file kind, and the loader (file -> spec)."""

from .loader import KINDS, Loaded, load_spec, register
from .rulebase import RulebaseSpec, check_rulebase

register("rulebase", RulebaseSpec, check_rulebase, "fuzzy sets, output sets and rules with confidences")

__all__ = ["KINDS", "Loaded", "RulebaseSpec", "load_spec", "register"]
