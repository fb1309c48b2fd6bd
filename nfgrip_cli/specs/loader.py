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
from ..io import NotRegularFile, read_regular

Checker = Callable[..., tuple[list[Problem], list[Problem]]]
PathKey = tuple[str | int, ...]

# Bounds on the work a file can ask for (README, "Limits"); each is refused with the file and the line.
MAX_FILE_BYTES = 2 * 1024 * 1024  # a YAML file of at most 2 MiB
MAX_NODES = 100_000  # YAML nodes after alias expansion (every reference counted); ~5 s of parsing
MAX_ALIAS_NODES = 10_000  # nodes reached through aliases (*name), in all
MAX_DEPTH = 100  # nesting of lists and mappings


class Kind:
    """A file kind: its model and cross-field check, imported from ``module`` the first time they are
    needed (validating a rule base does not import the scenario, MDP or training models: start-up)."""

    def __init__(self, module: str, model: str, check: str | None, summary: str):
        self.module, self._model, self._check, self.summary = module, model, check, summary
        self._loaded: tuple[type[BaseModel], Checker | None] | None = None

    def _load(self) -> tuple[type[BaseModel], Checker | None]:
        if self._loaded is None:
            import importlib

            mod = importlib.import_module(self.module)
            self._loaded = (getattr(mod, self._model), None if self._check is None else getattr(mod, self._check))
        return self._loaded

    @property
    def model(self) -> type[BaseModel]:
        return self._load()[0]

    @property
    def check(self) -> Checker | None:
        return self._load()[1]


KINDS: dict[str, Kind] = {}


def register(name: str, module: str, model: str, check: str | None, summary: str) -> None:
    """Register a file kind by the module that defines its model (imported on first use)."""
    KINDS[name] = Kind(module, model, check, summary)


@dataclass
class Loaded:
    """A validated file: its spec, its warnings, and where it came from."""

    path: Path
    kind: str
    spec: Any
    warnings: list[Problem] = field(default_factory=list)

    def render_warnings(self) -> list[str]:
        return [w.render(str(self.path)) for w in self.warnings]


class _Refused(Exception):
    """The file asks for more work than the loader's budget allows."""

    def __init__(self, message: str, mark: yaml.Mark | None):
        super().__init__(message)
        self.message = message
        self.line = mark.line + 1 if mark is not None else None


class _BoundedLoader(yaml.SafeLoader):
    """``SafeLoader`` that counts nodes while it composes them.

    An alias costs the size of the tree it names, so an alias bomb (anchors nested inside anchors)
    is refused after a few thousand nodes instead of expanding into gigabytes downstream.  Nesting
    is refused beyond :data:`MAX_DEPTH` before the composer's recursion gets anywhere near Python's
    limit, and a value the constructor cannot build (a date like 2020-02-30, an integer of
    thousands of digits) is reported with its line instead of escaping as a ``ValueError``.
    """

    def __init__(self, stream: str):
        super().__init__(stream)
        self._depth = 0
        self._nodes = 0
        self._alias_nodes = 0
        self._sizes: dict[int, int] = {}  # id(node) -> nodes in its expanded subtree

    def compose_node(self, parent: yaml.Node | None, index: int) -> yaml.Node | None:
        if self.check_event(yaml.AliasEvent):
            event = self.peek_event()
            target = self.anchors.get(event.anchor)
            if target is not None:
                size = self._sizes.get(id(target))
                if size is None:
                    msg = f"alias *{event.anchor} refers to a node that contains it (a cycle)"
                    raise _Refused(msg, event.start_mark)
                self._alias_nodes += size
                self._nodes += size
                if self._alias_nodes > MAX_ALIAS_NODES:
                    raise _Refused(
                        f"aliases expand to more than {MAX_ALIAS_NODES:,} nodes (alias *{event.anchor}); "
                        "write the values out or use fewer nested aliases",
                        event.start_mark,
                    )
                self._check_total(event.start_mark)
            return super().compose_node(parent, index)
        mark = self.peek_event().start_mark
        self._depth += 1
        if self._depth > MAX_DEPTH:
            raise _Refused(f"nested deeper than {MAX_DEPTH} levels", mark)
        start = self._nodes
        self._nodes += 1
        self._check_total(mark)
        try:
            node = super().compose_node(parent, index)
        finally:
            self._depth -= 1
        self._sizes[id(node)] = self._nodes - start
        return node

    def _check_total(self, mark: yaml.Mark) -> None:
        if self._nodes > MAX_NODES:
            raise _Refused(f"more than {MAX_NODES:,} YAML nodes (aliases counted at their expanded size)", mark)

    def construct_object(self, node: yaml.Node, deep: bool = False) -> Any:
        try:
            return super().construct_object(node, deep)
        except (ValueError, OverflowError) as e:
            shown = repr(node.value) if isinstance(node, yaml.ScalarNode) else "value"
            if len(shown) > 60:
                shown = shown[:57] + "..."
            raise _Refused(f"cannot read {shown}: {str(e).split(';')[0]}", node.start_mark) from None


# YAML 1.1 reads 1e6 (no dot) as a string; with strict numbers that would be refused as "not a number".
# Read it as YAML 1.2 does: a float.
_BoundedLoader.add_implicit_resolver(
    "tag:yaml.org,2002:float",
    re.compile(r"^[-+]?(?:[0-9][0-9_]*)(?:\.[0-9_]*)?[eE][-+]?[0-9]+$"),
    list("-+0123456789"),
)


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
        for k in range(len(path) - 1, 0, -1):  # a key with dots in it (a study's set: reinforcement.eta)
            joined = (*path[:k], ".".join(map(str, path[k:])))
            if joined in lines:
                return lines[joined]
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
    try:
        if not path.exists():
            raise SpecError(str(path), [Problem("", "no such file")])
        if path.is_dir():
            raise SpecError(str(path), [Problem("", "is a directory, not a file")])
        try:  # a regular file only (a FIFO would block, a device never end), read bounded
            raw = read_regular(path, MAX_FILE_BYTES)
        except NotRegularFile as e:
            raise SpecError(str(path), [Problem("", f"is {e.what}, not a regular file")]) from None
        if len(raw) > MAX_FILE_BYTES:
            limit = f"larger than {MAX_FILE_BYTES // (1024 * 1024)} MiB, the limit for a YAML file"
            raise SpecError(str(path), [Problem("", limit)])
        return raw.decode("utf-8")
    except UnicodeDecodeError as e:
        raise SpecError(str(path), [Problem("", f"not UTF-8 text ({e.reason} at byte {e.start})")]) from None
    except OSError as e:
        raise SpecError(str(path), [Problem("", f"cannot read: {e.strerror}")]) from None


def parse_yaml(path: Path, text: str) -> tuple[Any, dict[PathKey, int]]:
    name = str(path)
    try:
        loader = _BoundedLoader(text)  # one parse: the node tree gives lines, the same tree the data
        try:
            node = loader.get_single_node()
            data = loader.construct_document(node) if node is not None else None
        finally:
            loader.dispose()
    except _Refused as e:
        raise SpecError(name, [Problem("", e.message, e.line)]) from None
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
    except yaml.reader.ReaderError as e:  # a character YAML does not allow (a control character, say)
        line = text.count("\n", 0, e.position) + 1
        col = e.position - (text.rfind("\n", 0, e.position) + 1) + 1
        what = f"character #x{e.character:04x} is not allowed" if isinstance(e.character, int) else e.reason
        raise SpecError(name, [Problem("", f"YAML syntax error: line {line}, column {col}: {what}", line)]) from None
    except yaml.YAMLError as e:
        flat = " ".join(str(e).split())  # one line: every line of a message names the file
        raise SpecError(name, [Problem("", f"YAML syntax error: {flat}")]) from None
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
