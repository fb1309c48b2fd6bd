"""``kind: hierarchy`` and ``kind: limiter`` — Section 5.6's composite controllers, built from rule bases.

* ``hierarchy`` (Section 5.6.3, Figure 5.18): subnetwork A (a rule base of slip and force giving the
  voltage, Table 5.4) scaled by subnetwork B (a rule base of the acceleration giving a percentage
  increase, Table 5.5): V = V_A (1 + b_B).
* ``limiter`` (Section 5.6.4, Figure 5.21): controller (1) (a rule base or a hierarchy) sets the voltage;
  controller (2) (a rule base of force and applied voltage giving |a_max|, Table 5.6) limits the arm:
  a = min(|a_max|, |a_d|) sgn(a_d).

Names inside the file are paths relative to the file, or shipped names (rule bases, then controllers).
"""

from __future__ import annotations

from typing import Literal

from pydantic import Field

from ..errors import Problem
from .common import Name, Real, Strict, Text


class HierarchySpec(Strict):
    kind: Literal["hierarchy"]
    name: Name = Field(min_length=1)
    source: Text = ""
    description: Text = ""
    a: Text = Field(min_length=1, description="subnetwork A: a rule base (slip, force -> voltage, V)")
    b: Text = Field(min_length=1, description="subnetwork B: a rule base (acceleration -> increase, %)")
    output_range: tuple[Real, Real] | None = Field(
        default=(-5.0, 5.0), description="V = V_A (1 + b_B) is clipped to this (the motor's limits), V; null: none"
    )


class LimiterSpec(Strict):
    kind: Literal["limiter"]
    name: Name = Field(min_length=1)
    source: Text = ""
    description: Text = ""
    controller: Text = Field(min_length=1, description="controller (1): a rule base or a hierarchy giving the voltage")
    limiter: Text = Field(
        min_length=1, description="controller (2): a rule base of force (mN) and applied voltage (V) giving |a_max|"
    )


def check_hierarchy(spec: HierarchySpec, strict: bool = False) -> tuple[list[Problem], list[Problem]]:
    errors = []
    if spec.output_range is not None and not spec.output_range[0] < spec.output_range[1]:
        errors.append(Problem("output_range", "must be [low, high] with low < high"))
    return errors, []


def check_limiter(spec: LimiterSpec, strict: bool = False) -> tuple[list[Problem], list[Problem]]:
    return [], []
