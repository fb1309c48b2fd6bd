"""The shipped rule bases reproduce the chapter's Tables 5.1-5.6 exactly.

``tests/data/chapter_tables.txt`` holds the tables' text copied verbatim from the
chapter. This test parses that text with regular expressions, independently of
the YAML files, rebuilds the rules each table implies and checks that every
``rulebases/*.yaml`` file has exactly those rules: the same antecedents, the same
consequents per cell (in the printed order) and the same confidence numbers,
and nothing else.

Reading conventions (also stated in each file's ``description``):

* the slip row printed "AN" is read as VS (a typo in the chapter);
* Table 5.1 has three confidences per consequent: (i) supervised,
  (ii) reinforcement, (iii) hybrid, one YAML file per column;
* Table 5.3 has five confidences per consequent: acceleration NL, NS, Z, S, L;
* Table 5.5 is printed transposed: each column (acceleration set) is one rule
  and the rows are the output sets;
* Table 5.6 has force rows and motor-voltage columns.
"""

from __future__ import annotations

import os
import re
from pathlib import Path

import pytest
import yaml

HERE = Path(__file__).resolve().parent
DATA = HERE / "data" / "chapter_tables.txt"
RULEBASES = HERE.parent / "rulebases"
CHAPTER_NAME = Path("shared", "seed", "000_bbe195fb114417d4.txt")


def find_chapter(start: Path = HERE, env: dict[str, str] | None = None) -> tuple[Path | None, str]:
    """The chapter text: $NFGRIP_CHAPTER, else ``shared/seed/...`` beside the test file or any ancestor.

    Returns (path or None, where it was looked for) so a skip can say why.
    """
    env = os.environ if env is None else env
    if env.get("NFGRIP_CHAPTER"):
        p = Path(env["NFGRIP_CHAPTER"])
        return (p if p.is_file() else None), f"NFGRIP_CHAPTER={p}"
    for d in (start, *start.parents):
        if (d / CHAPTER_NAME).is_file():
            return d / CHAPTER_NAME, str(d / CHAPTER_NAME)
    return None, f"{CHAPTER_NAME} beside {start} or any folder above it (or set NFGRIP_CHAPTER)"


CHAPTER, CHAPTER_WHERE = find_chapter()

MARKER_RE = re.compile(r"^=== Table (5\.\d)\s*$")
CONSEQUENT_RE = re.compile(r"([A-Z]+)\s*\(([^()]*)\)")
NUMBER_RE = re.compile(r"^\d+\.\d+$")
ANY_NUMBER_RE = re.compile(r"\d+(?:\.\d+)?")
ROW_ALIASES = {"AN": "VS"}  # the chapter's typo

SLIP = ["Z", "VS", "S", "M", "L"]
FORCE = ["Z", "S", "M", "L"]
ACC5 = ["NL", "NS", "Z", "S", "L"]
ACC7 = ["NL", "NM", "NS", "Z", "S", "M", "L"]
VOLT = ["NVS", "Z", "VS", "S", "M", "L", "VL", "VVL"]
A_MAX = ["Z", "S", "M", "L"]

TABLE51_FILES = ["table-5.1-supervised", "table-5.1-reinforcement", "table-5.1-hybrid"]
ALL_FILES = [*TABLE51_FILES, "table-5.2", "table-5.3", "table-5.4", "table-5.5", "table-5.6"]


# --------------------------------------------------------------------------- parsing
def read_blocks() -> dict[str, list[str]]:
    """Table number -> its verbatim lines (without the marker)."""
    blocks: dict[str, list[str]] = {}
    current: str | None = None
    for line in DATA.read_text(encoding="utf-8").splitlines():
        if line.startswith("#") or not line.strip():
            continue
        marker = MARKER_RE.match(line)
        if marker:
            current = marker.group(1)
            assert current not in blocks, f"duplicate block for Table {current}"
            blocks[current] = []
            continue
        assert current is not None, f"text before the first marker: {line!r}"
        blocks[current].append(line)
    return blocks


def parse_grid(lines: list[str]) -> tuple[list[str], list[tuple[str, list[str]]]]:
    """Column labels and (row label, cell texts) of one tab-separated table."""
    title, header, *rows = lines
    assert title.split("\t")[:2] in (["Voltage", ""], ["max-min", ""], ["", ""]), title
    head = header.split("\t")
    assert head[:2] == ["", ""], header
    columns = [c.strip() for c in head[2:] if c.strip()]
    grid = []
    for row in rows:
        fields = row.split("\t")
        label = fields[1].strip()
        cells = fields[2:]
        assert len(cells) == len(columns), f"row {label!r}: {len(cells)} cells"
        grid.append((ROW_ALIASES.get(label, label), cells))
    return columns, grid


def parse_cell(text: str, n_values: int) -> list[tuple[str, tuple[float, ...]]]:
    """``'L (0.2) VL (0.8)'`` -> ``[('L', (0.2,)), ('VL', (0.8,))]``."""
    found = CONSEQUENT_RE.findall(text)
    assert found, f"no consequent in {text!r}"
    assert not CONSEQUENT_RE.sub("", text).strip(), f"unparsed text in {text!r}"
    out = []
    for name, values in found:
        parts = [v.strip() for v in values.split(",")]
        assert len(parts) == n_values, f"{name} in {text!r}: {len(parts)} values"
        assert all(NUMBER_RE.match(p) for p in parts), text
        out.append((name, tuple(float(p) for p in parts)))
    assert len({n for n, _ in out}) == len(out), f"repeated consequent in {text!r}"
    return out


BLOCKS = read_blocks()


def grid_of(table: str, rows: list[str], columns: list[str]):
    cols, grid = parse_grid(BLOCKS[table])
    assert cols == columns, f"Table {table} columns {cols}"
    assert [r for r, _ in grid] == rows, f"Table {table} rows {[r for r, _ in grid]}"
    return grid


# ----------------------------------------------------------- rules implied by the text
Rule = tuple[list[tuple[str, str]], list[tuple[str, float]]]


def two_input_rules(
    table: str,
    row_input: str,
    rows: list[str],
    col_input: str,
    columns: list[str],
    n_values: int,
    index: int,
) -> list[Rule]:
    rules = []
    for row, cells in grid_of(table, rows, columns):
        for col, cell in zip(columns, cells, strict=True):
            then = [(name, vals[index]) for name, vals in parse_cell(cell, n_values)]
            rules.append(([(row_input, row), (col_input, col)], then))
    return rules


def table53_rules() -> list[Rule]:
    rules = []
    for slip, cells in grid_of("5.3", SLIP, FORCE):
        for force, cell in zip(FORCE, cells, strict=True):
            parsed = parse_cell(cell, len(ACC5))
            for a, acc in enumerate(ACC5):
                then = [(name, vals[a]) for name, vals in parsed]
                rules.append(([("slip", slip), ("force", force), ("acceleration", acc)], then))
    return rules


def table55_rules() -> list[Rule]:
    grid = grid_of("5.5", A_MAX, ACC7)  # output rows Z, S, M, L
    for _, cells in grid:
        assert all(NUMBER_RE.match(c.strip()) for c in cells), cells
    return [([("acceleration", acc)], [(out, float(cells[a])) for out, cells in grid]) for a, acc in enumerate(ACC7)]


def expected_rules(name: str) -> list[Rule]:
    if name in TABLE51_FILES:
        return two_input_rules("5.1", "slip", SLIP, "force", FORCE, 3, TABLE51_FILES.index(name))
    if name in ("table-5.2", "table-5.4"):
        return two_input_rules(name[-3:], "slip", SLIP, "force", FORCE, 1, 0)
    if name == "table-5.3":
        return table53_rules()
    if name == "table-5.5":
        return table55_rules()
    if name == "table-5.6":
        return two_input_rules("5.6", "force", FORCE, "voltage", VOLT, 1, 0)
    raise KeyError(name)


EXPECTED_INPUTS = {
    **{n: [("slip", SLIP), ("force", FORCE)] for n in TABLE51_FILES},
    "table-5.2": [("slip", SLIP), ("force", FORCE)],
    "table-5.3": [("slip", SLIP), ("force", FORCE), ("acceleration", ACC5)],
    "table-5.4": [("slip", SLIP), ("force", FORCE)],
    "table-5.5": [("acceleration", ACC7)],
    "table-5.6": [("force", FORCE), ("voltage", VOLT)],
}
EXPECTED_OUTPUT = {
    **{n: ("voltage", VOLT) for n in [*TABLE51_FILES, "table-5.2", "table-5.3", "table-5.4"]},
    "table-5.5": ("increase", A_MAX),
    "table-5.6": ("a_max", A_MAX),
}
EXPECTED_COUNTS = {
    **{n: 20 for n in [*TABLE51_FILES, "table-5.2", "table-5.4"]},
    "table-5.3": 100,
    "table-5.5": 7,
    "table-5.6": 32,
}


def load(name: str) -> dict:
    with (RULEBASES / f"{name}.yaml").open(encoding="utf-8") as fh:
        return yaml.safe_load(fh)


def set_names(sets: list) -> list[str]:
    return [s["name"] if isinstance(s, dict) else s for s in sets]


# ------------------------------------------------------------------------------ tests
def test_data_file_has_all_six_tables():
    assert sorted(BLOCKS) == ["5.1", "5.2", "5.3", "5.4", "5.5", "5.6"]


def test_no_unexpected_rulebase_files():
    shipped = sorted(p.stem for p in RULEBASES.glob("table-5.*.yaml"))
    assert shipped == sorted(ALL_FILES)


@pytest.mark.parametrize("name", ALL_FILES)
def test_header(name):
    doc = load(name)
    assert doc["kind"] == "rulebase"
    assert doc["name"] == name
    assert isinstance(doc["source"], str) and doc["source"].startswith("Table 5.")
    assert isinstance(doc["description"], str) and doc["description"].strip()
    assert [(i["name"], set_names(i["sets"])) for i in doc["inputs"]] == EXPECTED_INPUTS[name]
    out_name, out_sets = EXPECTED_OUTPUT[name]
    assert doc["output"]["name"] == out_name
    assert list(doc["output"]["sets"]) == out_sets


@pytest.mark.parametrize("name", ALL_FILES)
def test_rules_match_chapter_exactly(name):
    doc = load(name)
    rules = doc["rules"]
    expected = expected_rules(name)
    assert len(expected) == EXPECTED_COUNTS[name]
    assert len(rules) == len(expected)
    for k, (rule, (ante, then)) in enumerate(zip(rules, expected, strict=True)):
        where = f"{name} rule {k} {dict(ante)}"
        assert set(rule) == {"if", "then"}, where
        assert list(rule["if"].items()) == ante, where
        got = list(rule["then"].items())
        assert [n for n, _ in got] == [n for n, _ in then], where
        for (cons, value), (_, printed) in zip(got, then, strict=True):
            assert isinstance(value, float), f"{where} {cons}: {value!r} is not a float"
            assert value == printed, f"{where} {cons}: {value} != printed {printed}"


def test_every_printed_number_is_used_once():
    """Each number printed in a table cell is one confidence in exactly one file."""
    printed = 0
    for lines in BLOCKS.values():
        for row in lines[2:]:
            printed += sum(len(ANY_NUMBER_RE.findall(c)) for c in row.split("\t")[2:])
    shipped = sum(len(r["then"]) for name in ALL_FILES for r in load(name)["rules"])
    # 5.1: 159, 5.2: 45, 5.3: 270, 5.4: 47, 5.5: 28, 5.6: 66 printed numbers
    assert printed == shipped == 615


def test_data_file_is_verbatim_chapter_text():
    if CHAPTER is None:
        pytest.skip(f"chapter text not found: looked for {CHAPTER_WHERE}")
    chapter = CHAPTER.read_text(encoding="utf-8").splitlines()
    for table, lines in BLOCKS.items():
        # Tables 5.2 and 5.4 share their title and header lines: try every match.
        starts = [i for i, line in enumerate(chapter) if line == lines[0]]
        assert starts, f"Table {table}: title line not in chapter"
        assert any(chapter[s : s + len(lines)] == lines for s in starts), (
            f"Table {table} is not a verbatim run of consecutive chapter lines"
        )


@pytest.mark.parametrize("name", ALL_FILES)
def test_loader_accepts_shipped_file(name):
    try:
        from nfgrip_cli.specs import load_spec
    except ImportError as exc:
        pytest.skip(f"nfgrip_cli.specs.load_spec is not importable yet: {exc}")
    loaded = load_spec(RULEBASES / f"{name}.yaml")  # raises SpecError on any problem
    assert loaded.kind == "rulebase"


def test_chapter_is_found_by_searching_upwards_or_through_the_environment(tmp_path):
    checkout = tmp_path / "ci" / "clone" / "tests"
    checkout.mkdir(parents=True)
    assert find_chapter(checkout, env={})[0] is None
    text = tmp_path / "ci" / CHAPTER_NAME
    text.parent.mkdir(parents=True)
    text.write_text("chapter")
    assert find_chapter(checkout, env={}) == (text, str(text))
    other = tmp_path / "elsewhere.txt"
    other.write_text("chapter")
    assert find_chapter(checkout, env={"NFGRIP_CHAPTER": str(other)})[0] == other
    missing, where = find_chapter(checkout, env={"NFGRIP_CHAPTER": str(tmp_path / "nope.txt")})
    assert missing is None and "nope.txt" in where
