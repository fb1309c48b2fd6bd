"""File -> spec. Every problem is reported with the file, the line and the field path.

The loader never stops at the first problem it can report more: YAML syntax errors are fatal
(nothing else can be read), but structural errors are all collected by pydantic, and the cross-field
checks of each kind collect all of theirs.
"""

from __future__ import annotations

import re
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml
from pydantic import BaseModel, ValidationError

from ..errors import Problem, SpecError

Checker = Callable[..., tuple[list[Problem], list[Problem]]]
PathKey = tuple[str | int, ...]


@dataclass(frozen=True)
class Kind:
    model: type[BaseModel]
    check: Checker | None
    summary: str


KINDS: dict[str, Kind] = {}


def register(name: str, model: type[BaseModel], check: Checker | None, summary: str) -> None:
    KINDS[name] = Kind(model, check, summary)


@dataclass
class Loaded:
    """A validated file: its spec, its warnings, and where it came from."""

    path: Path
    kind: str
    spec: Any
    warnings: list[Problem] = field(default_factory=list)

    def render_warnings(self) -> list[str]:
        return [w.render(str(self.path)) for w in self.warnings]


def _line_map(node: yaml.Node) -> tuple[dict[PathKey, int], list[Problem]]:
    """Map every field path to its 1-based line; also report duplicate mapping keys."""
    lines: dict[PathKey, int] = {}
    dups: list[Problem] = []

    def walk(n: yaml.Node, path: PathKey) -> None:
        lines[path] = n.start_mark.line + 1
        if isinstance(n, yaml.MappingNode):
            seen: set[str] = set()
            for k, v in n.value:
                key = str(k.value)
                if key in seen:
                    dups.append(Problem(format_loc(path + (key,)), f"duplicate key {key!r}", k.start_mark.line + 1))
                seen.add(key)
                lines[path + (key,)] = k.start_mark.line + 1
                walk(v, path + (key,))
                lines[path + (key,)] = k.start_mark.line + 1
        elif isinstance(n, yaml.SequenceNode):
            for i, v in enumerate(n.value):
                walk(v, path + (i,))

    walk(node, ())
    return lines, dups


def format_loc(path: PathKey) -> str:
    out = ""
    for p in path:
        if isinstance(p, int):
            out += f"[{p}]"
        else:
            out += ("." if out else "") + str(p)
    return out


_TOKEN = re.compile(r"\[(\d+)\]|\.?([^.\[\]]+)")


def parse_loc(loc: str) -> PathKey:
    out: list[str | int] = []
    for m in _TOKEN.finditer(loc):
        out.append(int(m.group(1)) if m.group(1) is not None else m.group(2))
    return tuple(out)


def _line_for(lines: dict[PathKey, int], path: PathKey) -> int | None:
    while path:
        if path in lines:
            return lines[path]
        path = path[:-1]
    return lines.get(())


def _pydantic_problems(exc: ValidationError, data: Any) -> list[Problem]:
    merged: dict[str, list[str]] = {}
    for err in exc.errors():
        loc = err["loc"]
        path: list[str | int] = []
        cur: Any = data
        for i, part in enumerate(loc):
            last = i == len(loc) - 1
            in_dict = isinstance(cur, dict) and part in cur
            in_list = isinstance(cur, list | tuple) and isinstance(part, int) and 0 <= part < len(cur)
            if in_dict or in_list:
                path.append(part)
                cur = cur[part]
            elif last and err["type"] == "missing":
                path.append(part)
            # anything else is a union-member tag such as 'str' or 'TriangleSet': not a place in the file
        etype = err["type"]
        if etype == "extra_forbidden":
            msg = f"unknown key {path[-1]!r}" if path else "unknown key"
        elif etype == "missing":
            msg = f"missing required key {path[-1]!r}" if path and isinstance(path[-1], str) else "missing value"
        else:
            shown = repr(err.get("input"))
            if len(shown) > 60:
                shown = shown[:57] + "..."
            msg = f"{err['msg']} (got {shown})"
        key = format_loc(tuple(path))
        if msg not in merged.setdefault(key, []):
            merged[key].append(msg)
    return [Problem(k, "; or ".join(v) if len(v) > 1 else v[0]) for k, v in merged.items()]


def read_text(path: Path) -> str:
    if not path.exists():
        raise SpecError(str(path), [Problem("", "no such file")])
    if path.is_dir():
        raise SpecError(str(path), [Problem("", "is a directory, not a file")])
    try:
        return path.read_text(encoding="utf-8")
    except UnicodeDecodeError as e:
        raise SpecError(str(path), [Problem("", f"not UTF-8 text ({e.reason} at byte {e.start})")]) from None
    except OSError as e:
        raise SpecError(str(path), [Problem("", f"cannot read: {e.strerror}")]) from None


def parse_yaml(path: Path, text: str) -> tuple[Any, dict[PathKey, int]]:
    name = str(path)
    try:
        loader = yaml.SafeLoader(text)  # one parse: the node tree gives lines, the same tree the data
        try:
            node = loader.get_single_node()
            data = loader.construct_document(node) if node is not None else None
        finally:
            loader.dispose()
    except yaml.MarkedYAMLError as e:
        mark = e.problem_mark or e.context_mark
        where = f"line {mark.line + 1}, column {mark.column + 1}: " if mark else ""
        what = " ".join(str(x) for x in (e.context, e.problem) if x)
        cm = e.context_mark
        if e.context and cm is not None and mark is not None and cm.line != mark.line:
            # e.g. an unclosed quote or bracket: the parser notices at the end, the mistake is where it began
            what = f"{e.context} (started at line {cm.line + 1}, column {cm.column + 1}) {e.problem or ''}".strip()
        line = mark.line + 1 if mark else None
        raise SpecError(name, [Problem("", f"YAML syntax error: {where}{what}", line)]) from None
    except yaml.YAMLError as e:
        raise SpecError(name, [Problem("", f"YAML syntax error: {e}")]) from None
    if node is None or data is None:
        raise SpecError(name, [Problem("", "file is empty")])
    lines, dups = _line_map(node)
    if dups:
        raise SpecError(name, dups)
    if not isinstance(data, dict):
        raise SpecError(
            name, [Problem("", f"top level must be a mapping with a 'kind:' key, not a {type(data).__name__}")]
        )
    return data, lines


def validate_data(
    name: str, data: Any, lines: dict[PathKey, int], strict: bool = False, expect: str | None = None
) -> tuple[str, Any, list[Problem]]:
    kind = data.get("kind")
    if kind is None:
        raise SpecError(name, [Problem("kind", f"missing 'kind:' (one of: {', '.join(sorted(KINDS))})", lines.get(()))])
    if kind not in KINDS:
        raise SpecError(
            name,
            [Problem("kind", f"unknown kind {kind!r} (one of: {', '.join(sorted(KINDS))})", lines.get(("kind",)))],
        )
    if expect is not None and kind != expect:
        raise SpecError(name, [Problem("kind", f"expected a {expect} file, got kind {kind!r}", lines.get(("kind",)))])
    entry = KINDS[kind]
    try:
        spec = entry.model.model_validate(data)
    except ValidationError as exc:
        problems = _pydantic_problems(exc, data)
        raise SpecError(name, [_with_line(p, lines) for p in problems]) from None
    warnings: list[Problem] = []
    if entry.check is not None:
        errors, warnings = entry.check(spec, strict=strict)
        if errors:
            raise SpecError(name, [_with_line(p, lines) for p in errors])
    return kind, spec, [_with_line(w, lines) for w in warnings]


def _with_line(p: Problem, lines: dict[PathKey, int]) -> Problem:
    if p.line is not None:
        return p
    return Problem(p.loc, p.message, _line_for(lines, parse_loc(p.loc)) if p.loc else None)


def load_spec(path: str | Path, strict: bool = False, expect: str | None = None) -> Loaded:
    """Read, parse and validate one file; raise :class:`SpecError` with every problem found."""
    p = Path(path)
    text = read_text(p)
    data, lines = parse_yaml(p, text)
    kind, spec, warnings = validate_data(str(p), data, lines, strict=strict, expect=expect)
    return Loaded(p, kind, spec, warnings)


def locate(path: str | Path, problems: list[Problem]) -> SpecError:
    """A :class:`SpecError` for problems found after loading (checks that read other files), with lines.

    The file is parsed again for its line map; it validated a moment ago, so this cannot fail.
    """
    p = Path(path)
    _, lines = parse_yaml(p, read_text(p))
    return SpecError(str(p), [_with_line(pr, lines) for pr in problems])
