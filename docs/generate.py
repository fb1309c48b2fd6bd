"""The generated parts of the documentation, and the check that the console examples are what the commands print.

    python docs/generate.py                      # rewrite the command reference and the file formats blocks
    python docs/generate.py --check              # exit 1, naming the pages, when a block is stale
    python docs/generate.py results REPORT_DIR   # fill docs/results.md's blocks from REPORT_DIR/report.json
    python docs/generate.py two-plants DIR       # write docs/two-plants.md from DIR/two-plants.json
    python docs/generate.py two-plants DIR --check   # exit 1 when docs/two-plants.md is not what DIR makes
    python docs/generate.py examples [--slow]    # rerun the console examples; rewrite the outputs that differ
    python docs/generate.py examples --check     # exit 1 when an example's output differs

Generated blocks. A page holds ``<!-- generated: WHAT -->`` ... ``<!-- end -->``; everything between the two
comments is written by this script:

* ``help WORDS``: ``nfgrip WORDS --help`` as a plain ``text`` block (no colour, 100 columns);
* ``schema KIND``: the fields of ``nfgrip schema KIND`` as tables (one per object of the schema);
* ``commands``: the list of every command with its one-line summary;
* ``file PATH``: the file PATH of the repository, as it is (the changelog); ``yaml PATH``: the same in a
  ``yaml`` block (the example files of the tutorials);
* ``results NAME``: from a ``report.json`` (``summary``, ``conditions``, ``experiments``, ``provenance``).

Generated pages. ``docs/two-plants.md`` is written whole by ``two-plants DIR``, from the ``two-plants.json``
of ``nfgrip reproduce --plant nfgrip --plant mujoco --out DIR`` (the side-by-side table, the command and the
run as it records them).

Console examples. Every fenced ``console`` block of README.md and docs/**/*.md is a script: each ``$`` line
(continued by a trailing backslash) is a command, run by bash in a fresh folder that holds the shipped
folders (``rulebases/``, ``scenarios/``, ...) and the files of ``docs/examples/``, with ``nfgrip`` the
command line of this checkout; the commands of one block share the folder, in order. The lines up to the
next ``$`` are what the command prints (stdout and stderr together) and are compared with what it printed:

* a line ``...`` stands for any number of lines (none included);
* ``...`` inside a line stands for any text on that line (a timing, a path);
* trailing spaces are ignored; a ``# exit code N`` comment on the command expects that exit code (else 0).

An HTML comment on the line before the block changes how it is checked:

* ``<!-- console: slow -->``: run only by the slow tests (``pytest -m slow``; CI runs them);
* ``<!-- console: parse-only -->``: the commands are too long to run in a test; they are parsed by the
  command line itself (every command, option and argument count must exist) and the block must show no
  output.
"""

from __future__ import annotations

import argparse
import contextlib
import dataclasses
import json
import os
import re
import shlex
import shutil
import subprocess
import sys
import tempfile
from collections.abc import Iterator
from pathlib import Path
from typing import Any

DOCS = Path(__file__).resolve().parent
REPO = DOCS.parent
EXAMPLE_FILES = DOCS / "examples"
SHIPPED = ("rulebases", "scenarios", "mdp", "sweeps", "training", "controllers", "experiments", "studies")
WIDTH = 100
BLOCK = re.compile(r"(<!-- generated: (?P<what>[^>]*?) -->\n)(?P<body>.*?)(<!-- end -->)", re.DOTALL)


# ----------------------------------------------------------------------------- the pages
def pages() -> list[Path]:
    """README.md and every Markdown page under docs/, in a fixed order."""
    return [REPO / "README.md", *sorted(DOCS.rglob("*.md"))]


def fill(text: str, render: Any) -> str:
    """``text`` with every generated block whose ``render(what)`` is not None rewritten."""

    def sub(m: re.Match[str]) -> str:
        body = render(m.group("what").strip())
        if body is None:
            return m.group(0)
        return m.group(1) + body.rstrip("\n") + "\n" + m.group(4)

    return BLOCK.sub(sub, text)


# ----------------------------------------------------------------------------- --help and schema
@contextlib.contextmanager
def plain_typer() -> Iterator[Any]:
    """The whole application with typer's plain (click) help: no rich boxes, no colour."""
    saved_env = os.environ.get("TYPER_USE_RICH")
    os.environ["TYPER_USE_RICH"] = "0"
    import typer.core

    from nfgrip_cli.cli import _app

    saved = typer.core.HAS_RICH
    typer.core.HAS_RICH = False
    try:
        yield _app()
    finally:
        typer.core.HAS_RICH = saved
        if saved_env is None:
            os.environ.pop("TYPER_USE_RICH", None)
        else:
            os.environ["TYPER_USE_RICH"] = saved_env


def help_text(words: list[str]) -> str:
    """``nfgrip WORDS --help`` as a user sees it in a 100-column terminal without colour."""
    from typer.testing import CliRunner

    with plain_typer() as app:
        result = CliRunner().invoke(app, [*words, "--help"], prog_name="nfgrip", terminal_width=WIDTH, color=False)
    if result.exit_code != 0:
        raise SystemExit(f"nfgrip {' '.join(words)} --help: exit {result.exit_code}\n{result.output}")
    return "\n".join(line.rstrip() for line in result.output.strip("\n").splitlines())


def command_tree() -> list[tuple[list[str], str]]:
    """Every command and sub-command (``["table", "export"]``, ...) with its one-line summary, in --help's order."""
    import typer.main

    out: list[tuple[list[str], str]] = []
    with plain_typer() as app:
        root = typer.main.get_command(app)

        def walk(cmd: Any, words: list[str]) -> None:
            subs = getattr(cmd, "commands", None)
            if words:
                out.append((words, cmd.get_short_help_str(limit=200)))
            if subs:
                ctx = cmd.context_class(cmd)
                for name in cmd.list_commands(ctx):
                    walk(subs[name], [*words, name])

        walk(root, [])
    return out


def commands_list() -> str:
    rows = ["| command | what it does |", "|---|---|"]
    for words, summary in command_tree():
        if words and not _has_subcommands(words):
            rows.append(f"| `nfgrip {' '.join(words)}` | {_cell(summary)} |")
    return "\n".join(rows)


def _has_subcommands(words: list[str]) -> bool:
    return any(w[: len(words)] == words and len(w) > len(words) for w, _ in command_tree())


def _cell(text: str) -> str:
    return " ".join(str(text).split()).replace("|", "\\|")


def _type(node: dict[str, Any]) -> str:
    """A JSON Schema node as a short type, with its bounds."""
    if "$ref" in node:
        name = node["$ref"].rsplit("/", 1)[-1]
        return f"[{name}](#{name.lower()})"
    if "anyOf" in node:
        return " or ".join(dict.fromkeys(_type(n) for n in node["anyOf"]))
    if "oneOf" in node:
        return " or ".join(dict.fromkeys(_type(n) for n in node["oneOf"]))
    if "const" in node:
        return f"`{json.dumps(node['const'])}`"
    if "enum" in node:
        return "one of " + ", ".join(f"`{v}`" for v in node["enum"])
    t = node.get("type")
    if t == "array":
        if "prefixItems" in node:
            s = "[" + ", ".join(_type(n) for n in node["prefixItems"]) + "]"
        else:
            s = "list of " + (_type(node["items"]) if "items" in node else "anything")
        lo, hi = node.get("minItems"), node.get("maxItems")
        if "prefixItems" not in node and (lo is not None or hi is not None):
            s += f" ({lo if lo is not None else 0}–{hi if hi is not None else '…'} items)"
        return s
    if t == "object":
        if "additionalProperties" in node and isinstance(node["additionalProperties"], dict):
            return "mapping of name to " + _type(node["additionalProperties"])
        return "mapping"
    if t is None:
        return "anything"
    s = {"number": "number", "integer": "integer", "string": "text", "boolean": "true/false", "null": "null"}.get(
        t, str(t)
    )
    lo = node.get("minimum", node.get("exclusiveMinimum"))
    hi = node.get("maximum", node.get("exclusiveMaximum"))
    if lo is not None or hi is not None:
        left = "(" if "exclusiveMinimum" in node or lo is None else "["
        right = ")" if "exclusiveMaximum" in node or hi is None else "]"
        s += f" in {left}{_num(lo) if lo is not None else '−∞'}, {_num(hi) if hi is not None else '∞'}{right}"
    if node.get("minLength"):
        s += " (not empty)"
    return s


def _num(x: Any) -> str:
    return f"{x:g}" if isinstance(x, float) else str(x)


def _fields(obj: dict[str, Any]) -> str:
    props = obj.get("properties", {})
    required = set(obj.get("required", []))
    rows = ["| field | type | default | description |", "|---|---|---|---|"]
    for name, node in props.items():
        default = "required" if name in required else _default(node["default"]) if "default" in node else ""
        rows.append(f"| `{name}` | {_cell(_type(node))} | {_cell(default)} | {_cell(node.get('description', ''))} |")
    return "\n".join(rows)


def _default(value: Any) -> str:
    text = json.dumps(value)
    if isinstance(value, dict) and len(text) > 30:
        return "its fields' defaults"
    return f"`{text}`"


def schema_tables(kind: str) -> str:
    """The file kind's fields, the top level first, then every object it refers to."""
    from nfgrip_cli.specs import KINDS

    schema = KINDS[kind].model.model_json_schema(by_alias=True)
    parts = [f"Top level (`nfgrip schema {kind}`; unknown keys are errors):", "", _fields(schema)]
    for name, obj in schema.get("$defs", {}).items():
        if obj.get("type") != "object" and "properties" not in obj:
            continue
        parts += ["", f"### {name}", ""]
        if obj.get("description"):
            parts += [_cell(obj["description"]), ""]
        parts.append(_fields(obj))
    return "\n".join(parts)


def render_reference(what: str) -> str | None:
    words = what.split()
    if words[:1] == ["help"]:
        return "```text\n" + help_text(words[1:]) + "\n```"
    if words[:1] == ["schema"] and len(words) == 2:
        return schema_tables(words[1])
    if words == ["commands"]:
        return commands_list()
    if words[:1] == ["yaml"] and len(words) == 2:
        return "```yaml\n" + (REPO / words[1]).read_text().rstrip("\n") + "\n```"
    if words[:1] == ["file"] and len(words) == 2:
        return (REPO / words[1]).read_text().rstrip("\n")
    return None


def generate(check: bool) -> int:
    stale = []
    for page in pages():
        text = page.read_text()
        new = fill(text, render_reference)
        if new != text:
            stale.append(page)
            if not check:
                page.write_text(new)
    for page in stale:
        print(f"{'stale' if check else 'wrote'}: {page.relative_to(REPO)}")
    if check and stale:
        print("run: python docs/generate.py")
    return 1 if check and stale else 0


# ----------------------------------------------------------------------------- results from report.json
def _pct(x: Any) -> str:
    return "–" if x is None else f"{100 * x:.0f} %"


def _slip(judged: dict[str, Any]) -> str:
    """``", M mm"``: the median slip under acceleration over the seeds that have one (conditions with an arm
    phase), else nothing."""
    values = sorted(x for x in judged.get("accel_slip_mm") or [] if isinstance(x, (int, float)))
    if not values:
        return ""
    n = len(values)
    median = values[n // 2] if n % 2 else (values[n // 2 - 1] + values[n // 2]) / 2
    return f", {median:.1f} mm"


def _verdict(v: str) -> str:
    return f"**{v}**"


def results_blocks(report: dict[str, Any], report_dir: Path) -> dict[str, str]:
    claims = report.get("claims", {})
    mode = "quick" if report.get("quick") else "full"
    rows = [
        "| claim | the chapter says | verdict | conditions that hold | experiments | seeds |",
        "|---|---|---|---|---|---|",
    ]
    for cid in sorted(claims, key=lambda c: int(c) if str(c).isdigit() else 99):
        c = claims[cid]
        conds = c.get("conditions", [])
        seeds = c.get("seeds", [])
        seed_s = f"{seeds[0]}–{seeds[-1]}" if seeds else "–"
        rows.append(
            f"| {cid} | {_cell(c.get('claim', ''))} | {_verdict(c.get('verdict', '?'))} | "
            f"{sum(bool(x.get('holds')) for x in conds)} of {len(conds)} | "
            f"{', '.join(c.get('experiments', []))} | {seed_s} |"
        )
    summary = "\n".join(
        [
            f"The {mode} report: nfgrip {report.get('nfgrip_version', '?')}, code "
            f"`{str(report.get('code_sha256', ''))[:12]}`. {report.get('verdict_rule', '')}.",
            "",
            *rows,
        ]
    )
    cond_parts = []
    for cid in sorted(claims, key=lambda c: int(c) if str(c).isdigit() else 99):
        c = claims[cid]
        cond_parts += [f"**Claim {cid}**: {c.get('claim', '')}: {_verdict(c.get('verdict', '?'))}", ""]
        for x in c.get("conditions", []):
            mark = "holds" if x.get("holds") else "fails"
            kind = "core" if x.get("core") else "region"
            cond_parts.append(f"- {mark} ({kind}): {x.get('text', '')}")
        cond_parts.append("")
    exp_parts = []
    for name, e in report.get("experiments", {}).items():
        exp_parts += [f"### {name}: {e.get('title', '')}", ""]
        exp_parts += [f"Reproduces {e.get('reproduces', '–')}; {len(e.get('seeds', []))} seeds.", ""]
        runs = e.get("runs", {})
        if runs:
            exp_parts += [
                "| run | method | budget | held per interaction | judged greedy: held, median acceleration slip |",
                "|---|---|---|---|---|",
            ]
            for rid, r in runs.items():
                if r.get("minutes") is not None:
                    budget = f"{r['minutes']:.3g} min ({r.get('interactions', '?')} interactions)"
                else:
                    budget = f"{r.get('interactions', '–')} interactions"
                held = r.get("held_per_interaction") or []
                held_s = " ".join(f"{h:.2f}" for h in held[:12]) + (" …" if len(held) > 12 else "")
                judged = r.get("judged", {})
                judged_s = "; ".join(f"{cn}: {_pct(j.get('held'))}{_slip(j)}" for cn, j in judged.items())
                exp_parts.append(
                    f"| {_cell(r.get('label', rid))} | {r.get('method', '')} | {budget} | {held_s or '–'} | "
                    f"{_cell(judged_s) or '–'} |"
                )
            exp_parts.append("")
    figures = sorted(p.name for p in report_dir.glob("figure-*.png"))
    prov = [
        f"Generated by `python docs/generate.py results REPORT_DIR` from the `report.json` of"
        f" `nfgrip reproduce{' --quick' if mode == 'quick' else ''}` ({mode} mode;"
        f" {len(report.get('experiments', {}))} experiments; code `{str(report.get('code_sha256', ''))[:12]}`).",
    ]
    if figures:
        prov.append(f"Figures written beside it: {', '.join(figures)}.")
    headline = ["| claim | verdict | conditions that hold |", "|---|---|---|"]
    for cid in sorted(claims, key=lambda c: int(c) if str(c).isdigit() else 99):
        c = claims[cid]
        conds = c.get("conditions", [])
        headline.append(
            f"| {cid}: {_cell(c.get('claim', ''))} | {_verdict(c.get('verdict', '?'))} | "
            f"{sum(bool(x.get('holds')) for x in conds)} of {len(conds)} |"
        )
    seeds_all = sorted({len(e.get("seeds", [])) for e in report.get("experiments", {}).values()})
    headline_note = (
        f"From the {mode} report ({'/'.join(map(str, seeds_all))} seeds per experiment; "
        f"nfgrip {report.get('nfgrip_version', '?')})."
    )
    return {
        "headline": headline_note + "\n\n" + "\n".join(headline),
        "summary": summary,
        "conditions": "\n".join(cond_parts).rstrip(),
        "experiments": "\n".join(exp_parts).rstrip(),
        "provenance": " ".join(prov),
    }


def results(report_dir: Path) -> int:
    path = report_dir / "report.json"
    try:
        report = json.loads(path.read_text())
    except (OSError, ValueError) as e:
        print(f"error: {path}: {e}", file=sys.stderr)
        return 2
    blocks = results_blocks(report, report_dir)

    def render(what: str) -> str | None:
        words = what.split()
        if words[:1] == ["results"] and len(words) == 2:
            if words[1] not in blocks:
                raise SystemExit(f"unknown results block {words[1]!r} (known: {', '.join(blocks)})")
            return blocks[words[1]]
        return None

    for page in pages():
        text = page.read_text()
        new = fill(text, render)
        if new != text:
            page.write_text(new)
            print(f"wrote {page.relative_to(REPO)} from {path}")
    return 0


# ----------------------------------------------------------------------------- the two plants' page
TWO_PLANTS_PAGE = DOCS / "two-plants.md"


def two_plants_page(side: dict[str, Any]) -> str:
    """docs/two-plants.md from a ``two-plants.json``: the run that made it, then the side-by-side."""
    from nfgrip_cli.report.two_plants import markdown

    plants = side["plants"]
    runs = side["runs"]
    prov = side.get("provenance") or {}
    quick = any(runs[p]["quick"] for p in plants)
    command = prov.get("command", f"nfgrip reproduce {' '.join('--plant ' + p for p in plants)} --out DIR")
    out_dir = command.rsplit("--out ", 1)[-1] if "--out " in command else "DIR"
    if "--out " in command:  # the folder by its name (where the run was made is the machine's, not the page's)
        out_dir = Path(out_dir).name
        command = command.rsplit("--out ", 1)[0] + f"--out {out_dir}"
    seeds = "; ".join(f"{p}: seeds {runs[p]['seeds']}" for p in plants)
    code = {str(runs[p].get("code_sha256") or "")[:12] for p in plants}
    when = f"{prov['wall_s']:.0f} s wall on {prov['jobs']} process(es); " if "wall_s" in prov else ""
    L = [
        "<!-- generated by `python docs/generate.py two-plants DIR` from DIR/two-plants.json: do not edit -->",
        "",
        "# The verdicts on both plants",
        "",
        f"Every claim of the chapter decided on each plant, {' and '.join(plants)}: the nfgrip plant is the "
        "one-dimensional Coulomb model ([The physical model](physical-model.md)), the mujoco plant the MuJoCo "
        "model ([The MuJoCo plant](mujoco.md)). Per claim: the verdict on each plant with the conditions that "
        "hold; then every condition (core and region, as the report lists them) with its value and 95 % "
        "intervals on each plant, ✓ where it holds; ≠ marks where the plants differ.",
        "",
    ]
    if quick:
        L += [
            '!!! note "A quick run"',
            "",
            "    This page comes from a **quick** run (fewer seeds, shorter budgets: the same code paths): its "
            "verdicts are a preview of the full run's.",
            "",
        ]
    L += [
        "Made by (each plant's full report is in `DIR/PLANT/README.md`, this table's data in `DIR/two-plants.json`):",
        "",
        "```bash",
        command,
        f"python docs/generate.py two-plants {out_dir}",
        "```",
        "",
        f"The run: {'quick' if quick else 'full'}; {seeds}; {when}nfgrip "
        f"{runs[plants[0]].get('nfgrip_version', '?')}, code `{', '.join(sorted(code))}`.",
        "",
        markdown(side).rstrip("\n"),
    ]
    return "\n".join(L) + "\n"


def two_plants(run_dir: Path, check: bool, page: Path = TWO_PLANTS_PAGE) -> int:
    """Write (or, ``check``, compare) ``page`` from ``run_dir/two-plants.json``: 0, 1 when stale, 2 on a bad file."""
    path = run_dir / "two-plants.json" if run_dir.is_dir() else run_dir
    try:
        side = json.loads(path.read_text())
        text = two_plants_page(side)
    except (OSError, ValueError) as e:
        print(f"error: {path}: {e}", file=sys.stderr)
        return 2
    except (KeyError, TypeError, AttributeError, IndexError) as e:
        print(
            f"error: {path}: not the two-plants.json of nfgrip reproduce --plant A --plant B ({e!r})", file=sys.stderr
        )
        return 2
    old = page.read_text() if page.exists() else None
    shown = page.relative_to(REPO) if page.is_relative_to(REPO) else page
    if check:
        if old != text:
            print(f"stale: {shown}")
            print(f"run: python docs/generate.py two-plants {run_dir}")
            return 1
        return 0
    if old != text:
        page.write_text(text)
        print(f"wrote {shown} from {path}")
    return 0


# ----------------------------------------------------------------------------- console examples
@dataclasses.dataclass
class Command:
    line: str  # what follows "$ ", continuation lines joined
    expected: list[str]  # the lines shown after it
    start: int  # index of its first line within the block
    end: int  # index after its last output line


@dataclasses.dataclass
class Example:
    page: Path
    lineno: int  # the line of the opening fence, 1-based
    mode: str  # "run", "slow" or "parse-only"
    lines: list[str]  # the block's lines, fences excluded
    commands: list[Command]

    @property
    def name(self) -> str:
        return f"{self.page.relative_to(REPO)}:{self.lineno}"


def parse_block(lines: list[str]) -> list[Command]:
    cmds: list[Command] = []
    i = 0
    while i < len(lines):
        if not lines[i].startswith("$ "):
            i += 1
            continue
        start = i
        parts = [lines[i][2:]]
        while parts[-1].rstrip().endswith("\\") and i + 1 < len(lines):
            parts[-1] = parts[-1].rstrip()[:-1]
            i += 1
            parts.append(lines[i].strip())
        i += 1
        out_start = i
        while i < len(lines) and not lines[i].startswith("$ "):
            i += 1
        cmds.append(Command(" ".join(p.strip() for p in parts), lines[out_start:i], start, i))
    return cmds


def examples(paths: list[Path] | None = None) -> list[Example]:
    found = []
    for page in paths or pages():
        text = page.read_text().splitlines()
        i = 0
        while i < len(text):
            if text[i].strip() == "```console":
                j = i + 1
                while j < len(text) and text[j].strip() != "```":
                    j += 1
                k = i - 1
                while k >= 0 and not text[k].strip():
                    k -= 1
                m = re.fullmatch(r"<!-- console: (slow|parse-only) -->", text[k].strip()) if k >= 0 else None
                body = text[i + 1 : j]
                found.append(Example(page, i + 1, m.group(1) if m else "run", body, parse_block(body)))
                i = j
            i += 1
    return found


def matches(expected: list[str], actual: list[str]) -> bool:
    """``actual`` is what ``expected`` shows, with ``...`` lines and ``...`` in lines as wildcards."""
    pattern = ""
    for line in expected:
        line = line.rstrip()
        if line.strip() == "...":
            pattern += r"(?:[^\n]*\n)*?"
        else:
            pattern += ".*?".join(re.escape(p) for p in line.split("...")) + r"\n"
    text = "".join(line.rstrip() + "\n" for line in actual)
    return re.fullmatch(pattern, text) is not None


def expected_exit(line: str) -> int:
    m = re.search(r"#.*\bexit code (\d+)", line)
    return int(m.group(1)) if m else 0


def environment() -> dict[str, str]:
    env = dict(os.environ)
    env.update(
        PYTHONPATH=str(REPO) + (os.pathsep + env["PYTHONPATH"] if env.get("PYTHONPATH") else ""),
        COLUMNS=str(WIDTH),
        LINES="50",
        TERMINAL_WIDTH=str(WIDTH),
        NO_COLOR="1",
        TYPER_USE_RICH="0",
        NFGRIP_PYTHON=sys.executable,
    )
    env.pop("FORCE_COLOR", None)
    return env


@contextlib.contextmanager
def sandbox() -> Iterator[Path]:
    """A fresh folder holding the shipped folders (links) and the example files (copies)."""
    with tempfile.TemporaryDirectory(prefix="nfgrip-docs-") as tmp:
        root = Path(tmp)
        for name in SHIPPED:
            (root / name).symlink_to(REPO / name, target_is_directory=True)
        if EXAMPLE_FILES.is_dir():
            for f in EXAMPLE_FILES.iterdir():
                if f.is_file():
                    shutil.copy(f, root / f.name)
        yield root


PRELUDE = 'nfgrip() { "$NFGRIP_PYTHON" -m nfgrip_cli "$@"; }\n'


def run_command(line: str, cwd: Path, timeout: float = 900) -> tuple[int, list[str]]:
    proc = subprocess.run(
        ["bash", "-c", PRELUDE + line],
        cwd=cwd,
        env=environment(),
        stdin=subprocess.DEVNULL,
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
        timeout=timeout,
    )
    return proc.returncode, [ln.rstrip() for ln in proc.stdout.splitlines()]


def parse_command(line: str) -> str | None:
    """None when the command line parses (commands, options, argument counts), else the parser's message."""
    import typer.main

    words = shlex.split(line, comments=True)
    if not words or words[0] != "nfgrip":
        return f"a parse-only example must be an nfgrip command: {line!r}"
    with plain_typer() as app:
        cmd: Any = typer.main.get_command(app)
        errors = _click_errors(cmd)
        args = words[1:]
        try:
            while getattr(cmd, "commands", None):
                if args[:1] == ["--help"] or args[:1] == ["--version"]:
                    return None
                if not args:
                    return "no command"
                name, args = args[0], args[1:]
                sub = cmd.get_command(cmd.context_class(cmd), name)
                if sub is None:
                    return f"no command {name!r}"
                cmd = sub
            if "--help" in args:
                return None
            with cmd.make_context("nfgrip", list(args)):
                pass
        except errors as e:
            return str(getattr(e, "format_message", e.__str__)())
    return None


def _click_errors(cmd: Any) -> tuple[type[Exception], ...]:
    """The ClickException classes of the click the command line may run on (typer may bring its own copy)."""
    import importlib

    found = []
    for mod in ("typer._click.exceptions", "click.exceptions"):
        with contextlib.suppress(ImportError):
            found.append(importlib.import_module(mod).ClickException)
    return tuple(found) or (Exception,)


@dataclasses.dataclass
class Outcome:
    command: Command
    code: int
    actual: list[str]

    @property
    def ok(self) -> bool:
        return self.code == expected_exit(self.command.line) and matches(self.command.expected, self.actual)


def check_example(ex: Example) -> list[str]:
    """The problems of one example (empty: it is what the commands print)."""
    problems = []
    if ex.mode == "parse-only":
        for c in ex.commands:
            if c.expected and any(x.strip() for x in c.expected):
                problems.append(f"{ex.name}: a parse-only example shows output under {c.line!r}")
            msg = parse_command(c.line)
            if msg:
                problems.append(f"{ex.name}: {c.line!r}: {msg}")
        return problems
    for o in run_example(ex):
        if not o.ok:
            problems.append(
                f"{ex.name}: $ {o.command.line}\n  exit {o.code} (expected {expected_exit(o.command.line)})\n"
                "  expected:\n" + "".join(f"    {x}\n" for x in o.command.expected) + "  printed:\n"
                "" + "".join(f"    {x}\n" for x in o.actual)
            )
    return problems


def run_example(ex: Example) -> list[Outcome]:
    with sandbox() as cwd:
        return [Outcome(c, *run_command(c.line, cwd)) for c in ex.commands]


def refresh_examples(slow: bool, check: bool) -> int:
    """Run the examples; with check, report those that differ, else rewrite their outputs in place."""
    failed = 0
    for page in pages():
        exs = [e for e in examples([page]) if e.mode == "run" or (slow and e.mode == "slow")]
        parse_only = [e for e in examples([page]) if e.mode == "parse-only"]
        for ex in parse_only:
            for p in check_example(ex):
                print(p)
                failed += 1
        if not exs:
            continue
        text = page.read_text().splitlines()
        for ex in reversed(exs):  # from the end, so earlier line numbers stay right
            outcomes = run_example(ex)
            body = list(ex.lines)
            for o in reversed(outcomes):
                if o.ok:
                    continue
                failed += 1
                print(f"{ex.name}: $ {o.command.line}: {'differs' if check else 'rewritten'} (exit {o.code})")
                if not check:
                    body[o.command.start : o.command.end] = body[o.command.start : o.command.start + 1] + o.actual
                    # a continued command keeps its lines
                    n = len(_command_lines(ex.lines, o.command))
                    body[o.command.start : o.command.start + 1] = ex.lines[o.command.start : o.command.start + n]
            text[ex.lineno : ex.lineno + len(ex.lines)] = body
        if not check:
            page.write_text("\n".join(text) + "\n")
    return 1 if check and failed else 0


def _command_lines(lines: list[str], c: Command) -> list[str]:
    i = c.start
    out = [lines[i]]
    while lines[i].rstrip().endswith("\\") and i + 1 < len(lines):
        i += 1
        out.append(lines[i])
    return out


# ----------------------------------------------------------------------------- main
def main(argv: list[str] | None = None) -> int:
    sys.path.insert(0, str(REPO))
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0] if __doc__ else None)
    ap.add_argument("what", nargs="?", default="reference", choices=["reference", "results", "examples", "two-plants"])
    ap.add_argument(
        "report_dir",
        nargs="?",
        type=Path,
        help="results: the folder holding report.json; two-plants: the folder holding two-plants.json",
    )
    ap.add_argument("--check", action="store_true", help="change nothing; exit 1 when something is stale")
    ap.add_argument("--slow", action="store_true", help="examples: the slow ones too")
    args = ap.parse_args(argv)
    if args.what == "results":
        if args.report_dir is None:
            ap.error("results needs REPORT_DIR")
        return results(args.report_dir)
    if args.what == "two-plants":
        if args.report_dir is None:
            ap.error("two-plants needs DIR (nfgrip reproduce --plant nfgrip --plant mujoco --out DIR)")
        return two_plants(args.report_dir, args.check)
    if args.what == "examples":
        return refresh_examples(args.slow, args.check)
    return generate(args.check)


if __name__ == "__main__":
    sys.exit(main())
