"""Rule tables as Markdown, in the layout of the chapter's Tables 5.1-5.6.

* two inputs: rows = the first input's sets, columns = the second's; each cell lists the
  consequents (in output-set order) with their confidences in brackets;
* several rule bases of the same structure: one value per file in each bracket, in file order
  (Table 5.1's "VVL (0.9, 0.3, 0.95)");
* a third input: its confidences stacked in the bracket in set order (Table 5.3); with several
  files the files' groups are separated by "; ";
* one input: rows = output sets, columns = input sets, each cell the confidence (Table 5.5).
"""

from __future__ import annotations

from collections.abc import Sequence

from ..errors import InputError
from ..specs.rulebase import RulebaseSpec

MISSING = "–"


def fmt(x: float | None, digits: int) -> str:
    if x is None:
        return MISSING
    s = f"{round(x, digits):.{digits}f}".rstrip("0")
    return s + "0" if s.endswith(".") else s


def _lookup(spec: RulebaseSpec) -> dict[tuple[tuple[str, str], ...], dict[str, float]]:
    return {tuple(sorted(r.if_.items())): dict(r.then) for r in spec.rules}


def _check_same_structure(specs: Sequence[RulebaseSpec], names: Sequence[str]) -> None:
    first = specs[0]
    sig = [(i.name, i.set_names()) for i in first.inputs]
    for s, n in zip(specs[1:], names[1:], strict=True):
        if [(i.name, i.set_names()) for i in s.inputs] != sig:
            raise InputError(f"{n}: inputs or sets differ from {names[0]}; tables can only be combined when they match")
        if list(s.output.sets) != list(first.output.sets):
            raise InputError(f"{n}: output sets differ from {names[0]}")


def _key(ante: dict[str, str], third: str | None, value: str | None) -> tuple[tuple[str, str], ...]:
    """The lookup key of an antecedent, with the third input's set added when there is one."""
    if third is not None and value is not None:
        ante = {**ante, third: value}
    return tuple(sorted(ante.items()))


def md_row(cells: Sequence[str]) -> str:
    """One row of a Markdown table (a ``|`` in a cell escaped)."""
    return "| " + " | ".join(c.replace("|", "\\|") for c in cells) + " |"


def rule_table(
    specs: Sequence[RulebaseSpec],
    names: Sequence[str],
    rows: str | None = None,
    columns: str | None = None,
    digits: int = 2,
) -> str:
    if not specs:
        raise InputError("no rule base given")
    _check_same_structure(specs, names)
    first = specs[0]
    inputs = {i.name: i for i in first.inputs}
    order = list(first.output.sets)
    tables = [_lookup(s) for s in specs]
    title = " / ".join(s.name for s in specs)
    lines = [f"**{first.output.name}** ({first.output.unit or 'no unit'}) — {title}", ""]

    if len(first.inputs) == 1:
        inp = first.inputs[0]
        if rows not in (None, first.output.name) or columns not in (None, inp.name):
            raise InputError(f"a one-input table has rows = {first.output.name} and columns = {inp.name}")
        lines.append(md_row([f"{first.output.name} \\ {inp.name}"] + inp.set_names()))
        lines.append(md_row(["---"] * (1 + len(inp.sets))))
        for o in order:
            cells = [o]
            for sname in inp.set_names():
                key = ((inp.name, sname),)
                vals = [t.get(key, {}).get(o) for t in tables]
                cells.append(", ".join(fmt(v, digits) for v in vals) if len(vals) > 1 else fmt(vals[0], digits))
            lines.append(md_row(cells))
        return "\n".join(lines) + "\n"

    names_in = [i.name for i in first.inputs]
    r = rows or names_in[0]
    c = columns or next(n for n in names_in if n != r)
    for axis, val in (("--rows", r), ("--columns", c)):
        if val not in inputs:
            raise InputError(f"{axis} {val!r} is not an input (inputs: {', '.join(names_in)})")
    if r == c:
        raise InputError("--rows and --columns must name different inputs")
    rest = [n for n in names_in if n not in (r, c)]
    if len(rest) > 1:
        raise InputError(f"tables show at most three inputs; this rule base has {len(names_in)}")
    stack = inputs[rest[0]].set_names() if rest else [None]
    if rest:
        lines[0] += f" — brackets: {rest[0]} = {', '.join(s for s in stack if s)}"
    if len(specs) > 1:
        lines[0] += " — " + ("groups" if rest else "values") + " in file order: " + ", ".join(names)
    lines.append(md_row([f"{r} \\ {c}"] + inputs[c].set_names()))
    lines.append(md_row(["---"] * (1 + len(inputs[c].sets))))
    third = rest[0] if rest else None
    for rs in inputs[r].set_names():
        cells = [rs]
        for cs in inputs[c].set_names():
            parts = []
            for o in order:
                # one group per file; within it one value per set of the third input (if any)
                groups = [[t.get(_key({r: rs, c: cs}, third, st), {}).get(o) for st in stack] for t in tables]
                if any(v is not None for g in groups for v in g):
                    inner = ("; " if third else ", ").join(", ".join(fmt(v, digits) for v in g) for g in groups)
                    parts.append(f"{o} ({inner})")
            cells.append("<br>".join(parts) if parts else MISSING)
        lines.append(md_row(cells))
    return "\n".join(lines) + "\n"
