"""Write a rule base as a ``kind: rulebase`` YAML file in the layout of the shipped ones."""

from __future__ import annotations

import json
from collections.abc import Mapping, Sequence
from typing import Any

from ..specs.rulebase import OutputSet, RulebaseSpec, TriangleSet


def _q(s: str) -> str:
    return json.dumps(s, ensure_ascii=False)


def _num(x: float) -> str:
    return repr(float(x)) if not float(x).is_integer() else f"{float(x):.1f}"


def _flow(d: Mapping[str, Any]) -> str:
    return "{" + ", ".join(f"{k}: {_num(v) if isinstance(v, int | float) else v}" for k, v in d.items()) + "}"


def _scalar(v: Any) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int | float):
        return _num(v) if isinstance(v, float) else str(v)
    if v is None:
        return "null"
    return _q(str(v))


def _block(d: Mapping[str, Any], indent: int) -> list[str]:
    pad = " " * indent
    lines: list[str] = []
    for k, v in d.items():
        if isinstance(v, Mapping):
            lines.append(f"{pad}{k}:")
            lines.extend(_block(v, indent + 2))
        elif isinstance(v, list | tuple):
            lines.append(f"{pad}{k}: [" + ", ".join(_scalar(x) for x in v) + "]")
        else:
            lines.append(f"{pad}{k}: {_scalar(v)}")
    return lines


def rulebase_text(
    base: RulebaseSpec,
    name: str,
    source: str,
    rules: Sequence[Mapping[str, Mapping[str, Any]]],
    provenance: Mapping[str, Any] | None = None,
    description: str = "",
) -> str:
    """``base`` gives inputs and output; ``rules`` and ``provenance`` are new."""
    out = ["kind: rulebase", f"name: {_q(name)}", f"source: {_q(source)}"]
    if description:
        out.append(f"description: {_q(description)}")
    out.append("inputs:")
    for i in base.inputs:
        if all(isinstance(s, str) for s in i.sets):
            sets = "[" + ", ".join(str(s) for s in i.sets) + "]"
        else:
            sets = (
                "["
                + ", ".join(
                    f"{{name: {s.name}, points: [{', '.join(_num(p) for p in s.points)}]}}"
                    for s in i.sets
                    if isinstance(s, TriangleSet)
                )
                + "]"
            )
        extra = "" if i.shoulders else ", shoulders: false"
        out.append(
            f"  - {{name: {i.name}, unit: {_q(i.unit)}, "
            f"range: [{_num(i.range[0])}, {_num(i.range[1])}], sets: {sets}{extra}}}"
        )
    o = base.output
    out += ["output:", f"  name: {o.name}", f"  unit: {_q(o.unit)}"]
    cells = []
    for k, v in o.sets.items():
        if isinstance(v, OutputSet):
            cells.append(f"{k}: {{centre: {_num(v.centre)}" + (f", width: {_num(v.width)}}}" if v.width else "}"))
        else:
            cells.append(f"{k}: {_num(v)}")
    out.append("  sets: {" + ", ".join(cells) + "}")
    if o.range is not None:
        out.append(f"  range: [{_num(o.range[0])}, {_num(o.range[1])}]")
    if provenance:
        out.append("provenance:")
        out.extend(_block(provenance, 2))
    out.append("rules:")
    for r in rules:
        out.append(f"  - if: {_flow(r['if'])}")
        out.append(f"    then: {_flow(r['then'])}")
    return "\n".join(out) + "\n"


def hierarchy_text(name: str, source: str, a_file: str, b_file: str, output_range: tuple[float, float] | None) -> str:
    """A ``kind: hierarchy`` file naming its two subnetwork files (relative to it)."""
    rng = "null" if output_range is None else f"[{_num(output_range[0])}, {_num(output_range[1])}]"
    return "\n".join(
        [
            "kind: hierarchy",
            f"name: {_q(name)}",
            f"source: {_q(source)}",
            f"a: {_q(a_file)}",
            f"b: {_q(b_file)}",
            f"output_range: {rng}",
            "",
        ]
    )
