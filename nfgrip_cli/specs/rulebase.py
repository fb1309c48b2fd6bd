"""``kind: rulebase`` — fuzzy sets, the output, and rules with confidences.

Structure is checked by pydantic; the cross-field checks (set names, duplicates, sums, coverage, at
least one rule with a weight) live in :func:`check_rulebase` so that every problem is reported at once.
"""

from __future__ import annotations

import itertools
import math
from collections import Counter
from typing import Annotated, Any, Literal

from pydantic import Field

from ..errors import Problem
from .common import COORD_LIMIT, Bool, Name, Real, Strict, Text

SUM_TOLERANCE = 1e-6
MAX_POSSIBLE_RULES = 100_000
"""Largest grid: antecedents (the product of the inputs' set counts) x output sets.  The network holds
one weight per possible rule and evaluates every antecedent, so this bounds its memory and time."""

MAX_INPUTS = 16
MAX_SETS = 1000  # fuzzy sets of one input, and output sets

Coord = Annotated[Real, Field(ge=-COORD_LIMIT, le=COORD_LIMIT)]
Confidence = Real  # [0, 1] is checked in check_rulebase, which reports the value as "outside [0, 1]"


class TriangleSet(Strict):
    """An explicit triangle, in the input's physical unit."""

    name: Name = Field(min_length=1, description="set name, e.g. VS")
    points: tuple[Coord, Coord, Coord] = Field(
        description="[left foot, peak, right foot] in the input's unit, left <= peak <= right"
    )


class InputVar(Strict):
    name: Name = Field(min_length=1, description="input name, e.g. slip")
    unit: Name = Field(default="", description="physical unit, e.g. mm/s")
    range: tuple[Coord, Coord] = Field(
        description=f"[lo, hi] physical range, |value| <= {COORD_LIMIT:g}; values are clipped to it"
    )
    sets: list[Name | TriangleSet] = Field(
        min_length=1,
        max_length=MAX_SETS,
        description="names (evenly spaced triangles, a partition of unity) or explicit triangles",
    )
    shoulders: Bool = Field(default=True, description="first set is 1 below its peak, last set is 1 above its peak")

    def set_names(self) -> list[str]:
        return [s if isinstance(s, str) else s.name for s in self.sets]


class OutputSet(Strict):
    centre: Coord = Field(description="centre in the output's unit")
    width: Real | None = Field(
        default=None, gt=0, le=COORD_LIMIT, description="half-base width; the set's area (finite, > 0)"
    )


class OutputVar(Strict):
    name: Name = Field(min_length=1)
    unit: Name = ""
    sets: dict[Name, Coord | OutputSet] = Field(
        min_length=1, max_length=MAX_SETS, description="set name -> centre (or {centre, width})"
    )
    range: tuple[Coord, Coord] | None = Field(default=None, description="optional [lo, hi]; the output is clipped")


class Rule(Strict):
    if_: dict[Name, Name] = Field(alias="if", description="input name -> set name (one per input)")
    then: dict[Name, Confidence] = Field(min_length=1, description="consequent set -> confidence in [0, 1]")


class RulebaseSpec(Strict):
    kind: Literal["rulebase"]
    name: Name = Field(min_length=1)
    source: Text = ""
    description: Text = ""
    inputs: list[InputVar] = Field(min_length=1, max_length=MAX_INPUTS)
    output: OutputVar
    rules: list[Rule] = Field(default_factory=list)
    provenance: dict[str, Any] | None = Field(default=None, description="written by `nfgrip train`")

    def n_antecedents(self) -> int:
        return math.prod(len(i.sets) for i in self.inputs)

    def n_possible_rules(self) -> int:
        return self.n_antecedents() * len(self.output.sets)

    def n_listed_weights(self) -> int:
        return sum(len(r.then) for r in self.rules)


def _check_input(k: int, inp: InputVar, errors: list[Problem]) -> None:
    """One input's range and fuzzy sets (names, one form, triangles well formed and peaked in the range)."""
    loc = f"inputs[{k}]"
    lo, hi = inp.range
    if not (math.isfinite(lo) and math.isfinite(hi)) or lo >= hi:
        errors.append(Problem(f"{loc}.range", f"range [{lo}, {hi}] must be finite with lo < hi"))
    set_names = inp.set_names()
    for dup in sorted(n for n, c in Counter(set_names).items() if c > 1):  # linear in the set count
        errors.append(Problem(f"{loc}.sets", f"duplicate set name {dup!r}"))
    kinds = {isinstance(s, str) for s in inp.sets}
    if len(kinds) > 1:
        errors.append(Problem(f"{loc}.sets", "mix of plain names and explicit triangles; use one form"))
    for j, s in enumerate(inp.sets):
        if isinstance(s, TriangleSet):
            a, b, c = s.points
            if not all(math.isfinite(v) for v in s.points) or not (a <= b <= c) or a == c:
                errors.append(
                    Problem(f"{loc}.sets[{j}].points", f"triangle {list(s.points)} needs left <= peak <= right")
                )
            elif lo < hi and (b < lo or b > hi):
                errors.append(Problem(f"{loc}.sets[{j}].points", f"peak {b} lies outside the range [{lo}, {hi}]"))


def _check_inputs(spec: RulebaseSpec, errors: list[Problem]) -> None:
    """Input names unique, and each input's range and sets."""
    seen_inputs: set[str] = set()
    for k, inp in enumerate(spec.inputs):
        if inp.name in seen_inputs:
            errors.append(Problem(f"inputs[{k}].name", f"duplicate input name {inp.name!r}"))
        seen_inputs.add(inp.name)
        _check_input(k, inp, errors)


def _check_output(out: OutputVar, errors: list[Problem]) -> None:
    """The output's sets (widths for all or none, finite centres) and its range."""
    widths = [v.width if isinstance(v, OutputSet) else None for v in out.sets.values()]
    if any(w is None for w in widths) and any(w is not None for w in widths):
        errors.append(Problem("output.sets", "give a width for every output set or for none"))
    for sname, v in out.sets.items():
        centre = v.centre if isinstance(v, OutputSet) else v
        if not math.isfinite(centre):
            errors.append(Problem(f"output.sets.{sname}", "centre must be finite"))
    if out.range is not None and not out.range[0] < out.range[1]:
        errors.append(Problem("output.range", f"range {list(out.range)} must have lo < hi"))


def _check_antecedent(
    spec: RulebaseSpec, loc: str, rule: Rule, set_index: dict[str, set[str]], errors: list[Problem]
) -> bool:
    """A rule's ``if``: known inputs and sets, every input given; False if any is wrong."""
    names = [i.name for i in spec.inputs]
    ok = True
    for key, val in rule.if_.items():
        if key not in set_index:
            errors.append(Problem(f"{loc}.if.{key}", f"unknown input {key!r} (inputs: {', '.join(names)})"))
            ok = False
        elif val not in set_index[key]:
            errors.append(
                Problem(
                    f"{loc}.if.{key}",
                    f"unknown set {val!r} for input {key!r} "
                    f"(sets: {', '.join(spec.inputs[names.index(key)].set_names())})",
                )
            )
            ok = False
    missing = [n for n in names if n not in rule.if_]
    if missing:
        errors.append(Problem(f"{loc}.if", f"no set given for input(s) {', '.join(missing)}"))
        ok = False
    return ok


def _check_consequent(out: OutputVar, loc: str, rule: Rule, errors: list[Problem], warnings: list[Problem]) -> None:
    """A rule's ``then``: known output sets, confidences in [0, 1] (a warning if they do not sum to 1)."""
    total = 0.0
    for cname, conf in rule.then.items():
        if cname not in out.sets:
            errors.append(Problem(f"{loc}.then.{cname}", f"unknown output set {cname!r} (sets: {', '.join(out.sets)})"))
        if not (0.0 <= conf <= 1.0):
            errors.append(Problem(f"{loc}.then.{cname}", f"confidence {conf} is outside [0, 1]"))
        total += conf
    if rule.then and abs(total - 1.0) > SUM_TOLERANCE and all(0 <= c <= 1 for c in rule.then.values()):
        warnings.append(Problem(f"{loc}.then", f"confidences sum to {total:g}, not 1"))


def _check_rules(spec: RulebaseSpec, errors: list[Problem], warnings: list[Problem]) -> dict[tuple[str, ...], int]:
    """Every rule's antecedent and consequent, and no antecedent twice; returns the cells with a rule."""
    names = [i.name for i in spec.inputs]
    set_index: dict[str, set[str]] = {}
    for inp in spec.inputs:  # first of duplicate names wins, as in the messages (names.index)
        set_index.setdefault(inp.name, set(inp.set_names()))
    seen: dict[tuple[str, ...], int] = {}
    for r, rule in enumerate(spec.rules):
        loc = f"rules[{r}]"
        if _check_antecedent(spec, loc, rule, set_index, errors):
            cell = tuple(rule.if_[n] for n in names)
            if cell in seen:
                errors.append(
                    Problem(
                        f"{loc}.if",
                        f"duplicate antecedent {dict(zip(names, cell, strict=True))} (also rules[{seen[cell]}])",
                    )
                )
            else:
                seen[cell] = r
        _check_consequent(spec.output, loc, rule, errors, warnings)
    return seen


def _check_some_rule(spec: RulebaseSpec, errors: list[Problem]) -> None:
    """At least one rule with a confidence above 0 (as fuzzylite calls an engine without rules not ready):
    without one nothing ever fires and every input gives the fallback output, 0."""
    if not spec.rules:
        errors.append(Problem("rules", "no rules: a rule base needs at least one (without, every input gives 0)"))
    elif not any(c > 0 for r in spec.rules for c in r.then.values()):
        errors.append(
            Problem(
                "rules", "every confidence is 0: no rule can fire, so every input would give 0; give a rule a weight"
            )
        )


def _check_size(spec: RulebaseSpec, errors: list[Problem]) -> None:
    """The grid of possible rules is within :data:`MAX_POSSIBLE_RULES`."""
    n_possible = spec.n_possible_rules()
    if n_possible > MAX_POSSIBLE_RULES:
        counts = " x ".join(str(len(i.sets)) for i in spec.inputs)
        errors.append(
            Problem(
                "inputs",
                f"{spec.n_antecedents():,} antecedents ({counts} sets) x {len(spec.output.sets)} output sets = "
                f"{n_possible:,} possible rules, above the limit of {MAX_POSSIBLE_RULES:,}",
            )
        )


def _coverage_problem(spec: RulebaseSpec, seen: dict[tuple[str, ...], int]) -> Problem | None:
    """The antecedent cells no rule covers (the first 12 named), or None when every cell has a rule."""
    names = [i.name for i in spec.inputs]
    all_cells = itertools.product(*(i.set_names() for i in spec.inputs))
    uncovered = [c for c in all_cells if c not in seen]
    if not uncovered:
        return None
    shown = "; ".join(", ".join(f"{n}={v}" for n, v in zip(names, c, strict=True)) for c in uncovered[:12])
    more = f" and {len(uncovered) - 12} more" if len(uncovered) > 12 else ""
    return Problem("rules", f"{len(uncovered)} antecedent cell(s) have no rule: {shown}{more}")


def check_rulebase(spec: RulebaseSpec, strict: bool = False) -> tuple[list[Problem], list[Problem]]:
    """Cross-field checks; returns (errors, warnings).

    Uncovered antecedent cells (checked only when nothing else is wrong) are a warning, an error if ``strict``.
    """
    errors: list[Problem] = []
    warnings: list[Problem] = []
    _check_inputs(spec, errors)
    _check_output(spec.output, errors)
    seen = _check_rules(spec, errors, warnings)
    _check_some_rule(spec, errors)
    _check_size(spec, errors)
    if not errors:
        uncovered = _coverage_problem(spec, seen)
        if uncovered is not None:
            (errors if strict else warnings).append(uncovered)
    return errors, warnings
