"""``kind: sweep`` — a base scenario, controllers, the scenario parameters to vary, seeds and metrics.

Every combination of the parameters' values is one setup (the scenario with those values); each runs
with every controller and seed. Parameter paths are the scenario file's fields, dotted, with list
indices in brackets (``object.mass_kg``, ``gripper.kv_mm_s_per_volt``, ``faults[0].value``,
``disturbances.pulses[0].width_s``; ``pulses[...]`` and ``acceleration...`` are short for
``disturbances.pulses[...]`` and ``disturbances.acceleration...``). Metrics are the per-run keys of
:func:`nfgrip_cli.sim.results.run_dict`, dotted for nested ones (``slip_phase_mm.acceleration``); a
group key (``time_in_state_s``) stands for all its members.

What can be checked from this file alone is checked here (path syntax and that the field exists and
is numeric, values, metric names); what depends on the scenario (a list index that exists, a phase the
scenario has, every combination a valid scenario) is checked when the sweep is built.
"""

from __future__ import annotations

import math
import re
import typing
from typing import Annotated, Any, Literal

from pydantic import BaseModel, Discriminator, Field, Tag

from ..errors import Problem
from ..sim.results import METRIC_GROUPS, METRIC_KEYS
from .common import EvenRange, Int, Name, Real, Strict, Text, strip_optional
from .scenario import ScenarioSpec

# Bounds (README, "Limits"); the runs' total work (setups x controllers x seeds x control steps) is
# bounded when the sweep is built (it needs the scenario): :func:`nfgrip_cli.build.sweep_plan`.
MAX_VALUES = 1000
"""values of one parameter (a list's length, a range's steps)"""
MAX_PARAMETERS = 16
MAX_SETUPS = 10_000
"""combinations of the parameters' values (each is one scenario, built and validated)"""
MAX_CONTROLLERS = 100
MAX_SEEDS = 10_000
"""seeds per setup and controller"""
MAX_SEED = 2**64

_PATH = re.compile(r"^[A-Za-z_]\w*(\[\d+\])*(\.[A-Za-z_]\w*(\[\d+\])*)*$")
_TOKEN = re.compile(r"\[(\d+)\]|\.?([A-Za-z_]\w*)")
SHORTHANDS = {"pulses": "disturbances", "acceleration": "disturbances"}
"""first path segments that are short for a field under ``disturbances``"""
NOT_VARIED = {"kind", "name", "description"}
PHASE = re.compile(r"^(pulse_[1-9]\d*|acceleration)$")


class RangeSpec(EvenRange):
    """``steps`` evenly spaced values from ``from`` to ``to``, both included."""

    steps: Int = Field(ge=2, le=MAX_VALUES, description="number of values, both ends included")


class ParameterSpec(Strict):
    path: Text = Field(description="dotted field path into the scenario, e.g. object.mass_kg or faults[0].value")
    values: Annotated[
        Annotated[list[Real], Tag("list")] | Annotated[RangeSpec, Tag("range")],
        Discriminator(lambda v: "range" if isinstance(v, dict | RangeSpec) else "list"),
    ] = Field(description="a list of values, or {from, to, steps}")

    def value_list(self) -> list[float]:
        return self.values.values() if isinstance(self.values, RangeSpec) else [float(v) for v in self.values]

    def n_values(self) -> int:
        return self.values.steps if isinstance(self.values, RangeSpec) else len(self.values)


class SweepSpec(Strict):
    kind: Literal["sweep"]
    name: Name = Field(min_length=1)
    description: Text = ""
    scenario: Text = Field(
        default="standard", description="base scenario: a path relative to this file or a shipped name"
    )
    controllers: list[Text] = Field(
        min_length=1,
        max_length=MAX_CONTROLLERS,
        description="voltage-controller rule bases: paths relative to this file or shipped names",
    )
    parameters: list[ParameterSpec] = Field(
        min_length=1,
        max_length=MAX_PARAMETERS,
        description="the parameters to vary; every combination of their values is one setup",
    )
    seed: Int = Field(default=0, ge=0, lt=MAX_SEED, description="first seed")
    seeds: Int = Field(
        default=1, ge=1, le=MAX_SEEDS, description="runs per setup and controller: seeds seed, seed+1, ..."
    )
    metrics: list[Text] = Field(
        min_length=1, description="per-run metric keys (dotted for nested: slip_phase_mm.acceleration)"
    )


def path_tokens(path: str) -> tuple[str | int, ...]:
    """``faults[0].value`` -> ``("faults", 0, "value")``, with the shorthands expanded."""
    toks: list[str | int] = [int(m.group(1)) if m.group(1) is not None else m.group(2) for m in _TOKEN.finditer(path)]
    if toks and toks[0] in SHORTHANDS:
        toks.insert(0, SHORTHANDS[str(toks[0])])
    return tuple(toks)


def check_path(path: str) -> str | None:
    """Why ``path`` is not a numeric scenario parameter (None when it is), from the scenario's schema."""
    if not _PATH.match(path):
        return f"{path!r} is not a field path (names joined by dots, list indices in brackets: faults[0].value)"
    toks = path_tokens(path)
    if toks[0] in NOT_VARIED:
        return f"{toks[0]!r} is not a parameter of the simulation"
    model: type[BaseModel] | None = ScenarioSpec
    ann: Any = None
    where = ""
    i = 0
    while i < len(toks):
        tok = toks[i]
        if model is None or isinstance(tok, int):
            return (
                f"{path!r}: {where or 'the scenario'} has no field {tok!r}"
                if not isinstance(tok, int)
                else (f"{path!r}: {where} is not a list")
            )
        fields = model.model_fields
        if tok not in fields:
            known = ", ".join(f for f in fields if f not in NOT_VARIED)
            return f"{path!r}: unknown field {tok!r} in {where or 'the scenario'} (fields: {known})"
        where = f"{where}.{tok}" if where else tok
        ann = strip_optional(fields[tok].annotation)
        i += 1
        if typing.get_origin(ann) is list:
            if i >= len(toks) or not isinstance(toks[i], int):
                return f"{path!r}: {where} is a list; give an index ({where}[0]...)"
            where += f"[{toks[i]}]"
            ann = strip_optional(typing.get_args(ann)[0])
            i += 1
        model = ann if isinstance(ann, type) and issubclass(ann, BaseModel) else None
        if model is not None and i == len(toks):
            return (
                f"{path!r}: {where} is a group of fields, not one parameter (fields: {', '.join(model.model_fields)})"
            )
    if ann not in (float, int):
        return f"{path!r}: {where} is not a numeric parameter"
    return None


def metric_columns(name: str, phases: tuple[str, ...] | None = None) -> list[str] | str:
    """The CSV columns of metric ``name`` (a group gives all its members), or why it is not a metric.

    ``phases``: the scenario's slip phases (None: any well-formed phase name is accepted).
    """
    if name in METRIC_KEYS:
        return [name]
    if name == "slip_phase_mm":
        if phases is None:
            return [name]
        return [f"slip_phase_mm.{p}" for p in phases] or "the scenario has no slip phases (no pulses, no arm motion)"
    if name in METRIC_GROUPS:
        return [f"{name}.{m}" for m in METRIC_GROUPS[name]]
    group, _, member = name.partition(".")
    if group in METRIC_GROUPS:
        if member in METRIC_GROUPS[group]:
            return [name]
        return f"unknown member {member!r} of {group} ({', '.join(METRIC_GROUPS[group])})"
    if group == "slip_phase_mm" and member:
        if phases is None:
            return (
                [name]
                if PHASE.match(member)
                else f"unknown slip phase {member!r} (pulse_1, pulse_2, ..., acceleration)"
            )
        if member in phases:
            return [name]
        return f"the scenario has no slip phase {member!r} (phases: {', '.join(phases) or 'none'})"
    known = sorted(set(METRIC_KEYS) | set(METRIC_GROUPS) | {"slip_phase_mm"})
    return f"unknown metric {name!r} (metrics: {', '.join(known)}, or a member such as slip_phase_mm.acceleration)"


def check_sweep(spec: SweepSpec, strict: bool = False) -> tuple[list[Problem], list[Problem]]:
    errors: list[Problem] = []
    seen_paths: dict[tuple[str | int, ...], int] = {}
    for i, p in enumerate(spec.parameters):
        why = check_path(p.path)
        if why is not None:
            errors.append(Problem(f"parameters[{i}].path", why))
        else:
            key = path_tokens(p.path)
            if key in seen_paths:
                errors.append(
                    Problem(f"parameters[{i}].path", f"{p.path!r} is already varied by parameters[{seen_paths[key]}]")
                )
            seen_paths.setdefault(key, i)
        if isinstance(p.values, RangeSpec):
            r = p.values
            if r.start == r.to:
                errors.append(
                    Problem(f"parameters[{i}].values", f"from and to are both {r.start:g}: give a list of one value")
                )
            continue
        if not p.values:
            errors.append(Problem(f"parameters[{i}].values", "no values: give at least one, or {from, to, steps}"))
        if len(p.values) > MAX_VALUES:
            errors.append(
                Problem(f"parameters[{i}].values", f"{len(p.values):,} values, above the limit of {MAX_VALUES:,}")
            )
            continue
        seen: set[float] = set()
        for j, v in enumerate(p.values):
            if v in seen:
                errors.append(Problem(f"parameters[{i}].values[{j}]", f"{v:g} is listed twice"))
            seen.add(v)
    counts = [p.n_values() for p in spec.parameters]
    setups = math.prod(counts)
    if setups > MAX_SETUPS:
        errors.append(
            Problem(
                "parameters",
                f"{' x '.join(f'{n:,}' for n in counts)} values = {setups:,} combinations (setups), "
                f"above the limit of {MAX_SETUPS:,}",
            )
        )
    seen_cols: dict[str, int] = {}
    for i, m in enumerate(spec.metrics):
        cols = metric_columns(m)
        if isinstance(cols, str):
            errors.append(Problem(f"metrics[{i}]", cols))
        elif m in seen_cols:
            errors.append(Problem(f"metrics[{i}]", f"{m!r} is listed twice"))
        seen_cols.setdefault(m, i)
    return errors, []
