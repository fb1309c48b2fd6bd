"""The command line, through typer's CliRunner: exit codes, stdout/stderr, files written or not."""

from __future__ import annotations

import csv
import io
import json
import re
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from nfgrip_cli.build import network_from_spec
from nfgrip_cli.cli import app
from nfgrip_cli.specs import KINDS, load_spec

HERE = Path(__file__).resolve().parent
REPO = HERE.parent
RULEBASES = REPO / "rulebases"
GOLDEN = HERE / "golden"
MALFORMED = HERE / "malformed"
CORPUS = sorted(MALFORMED.glob("*.yaml"))
SHIPPED = sorted(RULEBASES.glob("*.yaml"))
TABLE51 = ["table-5.1-supervised", "table-5.1-reinforcement", "table-5.1-hybrid"]


def make_runner() -> CliRunner:
    """stdout and stderr kept apart: click < 8.2 needs mix_stderr=False, later versions always separate."""
    try:
        return CliRunner(mix_stderr=False)  # type: ignore[call-arg]
    except TypeError:
        return CliRunner()


runner = make_runner()


def run(*args: str | Path):  # type: ignore[no-untyped-def]
    return runner.invoke(app, [str(a) for a in args])


def assert_user_error(result, *fragments: str) -> None:  # type: ignore[no-untyped-def]
    """Exit 2, the message on stderr, no traceback anywhere."""
    assert result.exit_code == 2, (result.exit_code, result.stdout, result.stderr, result.exception)
    assert isinstance(result.exception, SystemExit), repr(result.exception)
    assert "Traceback" not in result.output and "Traceback" not in result.stderr
    for frag in fragments:
        assert frag in result.stderr, f"{frag!r} not in stderr:\n{result.stderr}"


def expectations(path: Path) -> list[tuple[str, str, str]]:
    out = []
    for raw in path.read_bytes().decode("utf-8", errors="replace").splitlines():
        if raw.startswith("# expect:"):
            loc, line, text = (p.strip() for p in raw[len("# expect:") :].split("|", 2))
            out.append((loc, line, text))
    return out


# --------------------------------------------------------------------------- validate
COUNTS = {
    "table-5.1-supervised": (20, 160),
    "table-5.1-reinforcement": (20, 160),
    "table-5.1-hybrid": (20, 160),
    "table-5.2": (20, 160),
    "table-5.3": (100, 800),
    "table-5.4": (20, 160),
    "table-5.5": (7, 28),
    "table-5.6": (32, 128),
}


def test_validate_shipped_rule_bases() -> None:
    assert sorted(p.stem for p in SHIPPED) == sorted(COUNTS)
    result = run("validate", *SHIPPED)
    assert result.exit_code == 0, result.stderr
    assert result.stderr == ""
    text = result.stdout
    assert f"{len(SHIPPED)} of {len(SHIPPED)} file(s) valid" in text
    blocks = re.split(r"^(?=\S+: rulebase ok$)", text, flags=re.M)
    by_file = {b.split(":", 1)[0]: b for b in blocks if ": rulebase ok" in b}
    assert len(by_file) == len(SHIPPED)
    for path in SHIPPED:
        block = by_file[str(path)]
        ante, possible = COUNTS[path.stem]
        assert re.search(rf"^\s+antecedents: {ante}$", block, re.M), block
        assert re.search(rf"^\s+possible_rules: {possible}$", block, re.M), block
        assert re.search(rf"^\s+name: {re.escape(path.stem)}$", block, re.M)


RULEBASE_KEYS = {
    "file",
    "kind",
    "ok",
    "name",
    "inputs",
    "output",
    "antecedents",
    "possible_rules",
    "listed_rules",
    "listed_consequents",
    "warnings",
}


def test_validate_json() -> None:
    result = run("validate", "--json", *SHIPPED)
    assert result.exit_code == 0, result.stderr
    data = json.loads(result.stdout)
    assert isinstance(data, list) and len(data) == len(SHIPPED)
    for entry, path in zip(data, SHIPPED, strict=True):
        assert set(entry) == RULEBASE_KEYS
        assert entry["file"] == str(path) and entry["ok"] is True and entry["kind"] == "rulebase"
        assert (entry["antecedents"], entry["possible_rules"]) == COUNTS[path.stem]
        assert entry["listed_rules"] == entry["antecedents"]  # every shipped table is fully covered
        assert set(entry["output"]) == {"name", "unit", "sets"}
        for inp in entry["inputs"].values():
            assert set(inp) == {"unit", "range", "sets"}
    t51 = data[[p.stem for p in SHIPPED].index("table-5.1-supervised")]
    assert set(t51["inputs"]) == {"slip", "force"}  # (emit_json sorts keys: the input order is not kept)
    assert t51["inputs"]["slip"] == {"unit": "mm/s", "range": [0.0, 80.0], "sets": ["Z", "VS", "S", "M", "L"]}
    assert t51["output"]["sets"] == ["NVS", "Z", "VS", "S", "M", "L", "VL", "VVL"]
    assert run("validate", "--json", *SHIPPED).stdout == result.stdout  # stable


@pytest.mark.slow
@pytest.mark.parametrize("path", CORPUS, ids=[p.stem for p in CORPUS])
def test_validate_malformed(path: Path) -> None:
    result = run("validate", path)
    assert_user_error(result, str(path))
    for loc, line, text in expectations(path):
        where = str(path) if line == "-" else f"{path}:{line}"
        assert (f"{where}: {loc}: " if loc else f"{where}: ") in result.stderr, result.stderr
        assert text in result.stderr
    assert "0 of 1 file(s) valid" in result.stdout


def test_validate_malformed_json_reports_errors() -> None:
    bad = MALFORMED / "several-problems.yaml"
    result = run("validate", "--json", RULEBASES / "table-5.5.yaml", bad)
    assert result.exit_code == 2
    data = json.loads(result.stdout)
    assert [d["ok"] for d in data] == [True, False]
    assert set(data[1]) == {"file", "ok", "errors"}
    assert len(data[1]["errors"]) == 3
    assert data[1]["errors"][0] == f"{bad}:16: rules[0].then.VL: confidence 1.8 is outside [0, 1]"


def test_validate_directory_and_missing_file(tmp_path: Path) -> None:
    d = tmp_path / "d.yaml"
    d.mkdir()
    assert_user_error(run("validate", d), f"{d}: is a directory, not a file")
    missing = tmp_path / "missing.yaml"
    assert_user_error(run("validate", missing), f"{missing}: no such file")


@pytest.mark.parametrize(
    ("name", "line", "message"),
    [
        ("no-rules", 11, "rules: no rules: a rule base needs at least one"),
        ("no-rules-key", 3, "rules: no rules: a rule base needs at least one"),
        ("all-confidences-zero", 11, "rules: every confidence is 0: no rule can fire"),
    ],
)
def test_a_rule_base_without_a_rule_is_not_ready(name: str, line: int, message: str, tmp_path: Path) -> None:
    f = MALFORMED / f"{name}.yaml"
    for args in (["validate", f], ["eval", f, "--input", "slip=10"], ["simulate", "-r", f], ["table", "export", f]):
        assert_user_error(run(*args), f"{f}:{line}: {message}")
    # nor as a part of a hierarchy or a limiter
    h = tmp_path / "h.yaml"
    h.write_text(f"kind: hierarchy\nname: h\na: table-5.4\nb: {f}\n")
    lim = tmp_path / "lim.yaml"
    lim.write_text(f"kind: limiter\nname: l\ncontroller: table-5.1-supervised\nlimiter: {f}\n")
    for c in (h, lim):
        assert_user_error(run("simulate", "-r", c), f"{f}:{line}: {message}")


def test_validate_strict_rejects_uncovered(tmp_path: Path) -> None:
    text = (RULEBASES / "table-5.5.yaml").read_text(encoding="utf-8")
    text = text.replace("  - if: {acceleration: Z}\n    then: {Z: 0.95, S: 0.05, M: 0.0, L: 0.0}\n", "")
    f = tmp_path / "gap.yaml"
    f.write_text(text, encoding="utf-8")
    ok = run("validate", f)
    assert ok.exit_code == 0
    assert "warning" in ok.stdout and "1 antecedent cell(s) have no rule: acceleration=Z" in ok.stdout
    assert_user_error(run("validate", "--strict", f), f"{f}:11: rules: 1 antecedent cell(s) have no rule")


# --------------------------------------------------------------------------- eval (one point)
def net51():  # type: ignore[no-untyped-def]
    return network_from_spec(load_spec(RULEBASES / "table-5.1-supervised.yaml").spec)


def test_eval_point_text() -> None:
    result = run("eval", RULEBASES / "table-5.1-supervised.yaml", "--input", "slip=13", "-i", "force=700")
    assert result.exit_code == 0, result.stderr
    want = net51().evaluate(13.0, 700.0)
    assert f"voltage = {want:.6g} V" in result.stdout
    # the strongest rule (slip VS, force S: 0.65 * 0.84) is listed before the weaker ones
    order = [
        result.stdout.index(s) for s in ("slip is VS, force is S", "slip is Z, force is S", "slip is Z, force is Z")
    ]
    assert order == sorted(order)


def test_eval_point_json() -> None:
    result = run("eval", "table-5.1-supervised", "-i", "slip=13", "-i", "force=700", "--json")
    assert result.exit_code == 0, result.stderr
    data = json.loads(result.stdout)
    assert set(data) == {"inputs", "output", "no_rule_fired", "fired"}
    assert data["inputs"] == {"slip": 13.0, "force": 700.0}
    assert set(data["output"]) == {"name", "unit", "value"}
    assert data["output"]["name"] == "voltage" and data["output"]["unit"] == "V"
    assert data["output"]["value"] == pytest.approx(net51().evaluate(13.0, 700.0), abs=1e-12)
    assert data["no_rule_fired"] is False
    fired = data["fired"]
    assert len(fired) == 4  # two slip sets x two force sets
    for r in fired:
        assert set(r) == {"if", "firing", "then", "share", "covered"}
    strengths = [r["firing"] for r in fired]
    assert strengths == sorted(strengths, reverse=True)
    # slip 13 mm/s: Z 0.35, VS 0.65; force 700 mN: Z 0.16, S 0.84
    assert fired[0]["if"] == {"slip": "VS", "force": "S"}
    assert fired[0]["firing"] == pytest.approx(0.65 * 0.84)
    assert fired[0]["then"] == {"S": 0.3, "M": 0.6, "L": 0.1}
    assert sum(r["firing"] for r in fired) == pytest.approx(1.0)
    assert sum(r["share"] for r in fired) == pytest.approx(1.0)


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["-i", "slip=13"], "missing --input for force"),
        ([], "missing --input for slip, force"),
        (["-i", "slip=13", "-i", "forse=1"], "unknown input 'forse' (inputs: slip, force)"),
        (["-i", "slip=13", "-i", "force=abc"], "'abc' is not a number"),
        (["-i", "slip=nan", "-i", "force=1"], "give a finite number"),
        (["-i", "slip=inf", "-i", "force=1"], "give a finite number"),
        (["-i", "slip=13", "-i", "force=1", "-i", "slip=2"], "--input slip given twice"),
        (["-i", "slip13", "-i", "force=1"], "write NAME=VALUE"),
    ],
)
def test_eval_point_errors(args: list[str], message: str) -> None:
    result = run("eval", "table-5.1-supervised", *args)
    assert_user_error(result, message)
    assert result.stdout == ""


def test_eval_unknown_rule_base(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.chdir(tmp_path)
    assert_user_error(run("eval", "table-9.9", "-i", "x=1"), "no shipped rulebase of that name", "table-5.1-supervised")


def test_eval_malformed_rule_base() -> None:
    bad = MALFORMED / "confidence-above-one.yaml"
    assert_user_error(run("eval", bad, "-i", "slip=1", "-i", "force=1"), f"{bad}:20: rules[3].then.VL")


# --------------------------------------------------------------------------- eval --csv
def write_csv(path: Path, text: str) -> Path:
    path.write_text(text, encoding="utf-8")
    return path


def read_rows(path: Path) -> list[list[str]]:
    return list(csv.reader(io.StringIO(path.read_text(encoding="utf-8"))))


def test_eval_csv_batch(tmp_path: Path) -> None:
    src = write_csv(
        tmp_path / "in.csv",
        "slip [mm/s],force [mN],note\n13,700,first\n0,0,second\n80.0,2500,third\n-5,9000,clipped\n",
    )
    out = tmp_path / "out.csv"
    result = run("eval", "table-5.1-supervised", "--csv", src, "--out", out)
    assert result.exit_code == 0, result.stderr
    assert result.stdout == ""
    assert f"wrote 4 row(s) to {out}" in result.stderr
    rows = read_rows(out)
    assert rows[0] == ["slip [mm/s]", "force [mN]", "note", "voltage [V]"]
    original = read_rows(src)
    assert [r[:3] for r in rows[1:]] == original[1:]  # rows preserved, byte for byte
    want = net51().forward(np.array([[13.0, 700.0], [0.0, 0.0], [80.0, 2500.0], [-5.0, 9000.0]]))
    np.testing.assert_allclose([float(r[3]) for r in rows[1:]], want, rtol=0, atol=1e-12)
    assert float(rows[2][3]) == pytest.approx(0.1 * 4.45 + 0.9 * 5.0)


def test_eval_csv_to_stdout_and_plain_header(tmp_path: Path) -> None:
    src = write_csv(tmp_path / "in.csv", "force,slip\n700,13\n")
    result = run("eval", "table-5.1-supervised", "--csv", src)
    assert result.exit_code == 0, result.stderr
    rows = list(csv.reader(io.StringIO(result.stdout)))
    assert rows[0] == ["force", "slip", "voltage [V]"]
    assert float(rows[1][2]) == pytest.approx(net51().evaluate(13.0, 700.0), abs=1e-12)


@pytest.mark.parametrize(
    ("content", "fragments"),
    [
        ("slip [m/s],force [mN]\n1,2\n", ["in.csv:1: column 'slip' is in 'm/s', expected 'mm/s'"]),
        ("slip,force\n1,2\n3,x\n", ["in.csv:3: column 'force': 'x' is not a number"]),
        ("slip,force\n1,2\n\n4,\n", ["in.csv:4: column 'force': '' is not a number"]),
        ("slip,force\n1,nan\n", ["in.csv:2: column 'force': 'nan' is not finite"]),
        ("slip,note\n1,a\n", ["in.csv:1: missing column(s) force (found: slip, note)"]),
        ("", ["in.csv: file is empty"]),
        ("slip,force\n", ["in.csv: header only, no data rows"]),
        ("slip,force\n1,2,3\n", ["in.csv:2: 3 cells, but the header has 2 columns"]),
        ("slip,force,slip\n1,2,3\n", ["column 'slip' appears more than once"]),
        ("slip,force,voltage\n1,2,3\n", ["already has a column 'voltage'"]),
    ],
    ids=[
        "wrong-unit",
        "non-numeric",
        "empty-cell",
        "nan",
        "missing-column",
        "empty",
        "header-only",
        "ragged",
        "duplicate-column",
        "output-column",
    ],
)
def test_eval_csv_errors(tmp_path: Path, content: str, fragments: list[str]) -> None:
    src = write_csv(tmp_path / "in.csv", content)
    out = tmp_path / "out.csv"
    result = run("eval", "table-5.1-supervised", "--csv", src, "--out", out)
    assert_user_error(result, *fragments)
    assert not out.exists()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["in.csv"]  # no temporary file left behind


def test_eval_csv_missing_file(tmp_path: Path) -> None:
    out = tmp_path / "out.csv"
    assert_user_error(run("eval", "table-5.1-supervised", "--csv", tmp_path / "nope.csv", "--out", out), "no such file")
    assert not out.exists()


def test_eval_out_refuses_to_overwrite_the_input(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    text = "slip,force\n13,700\n"
    src = write_csv(tmp_path / "in.csv", text)
    assert_user_error(run("eval", "table-5.1-supervised", "--csv", src, "--out", src), "refusing to overwrite")
    monkeypatch.chdir(tmp_path)  # the same file under another spelling
    assert_user_error(
        run("eval", "table-5.1-supervised", "--csv", "in.csv", "--out", "./in.csv"), "refusing to overwrite"
    )
    assert src.read_text(encoding="utf-8") == text


def test_eval_csv_and_input_together(tmp_path: Path) -> None:
    src = write_csv(tmp_path / "in.csv", "slip,force\n1,2\n")
    assert_user_error(run("eval", "table-5.1-supervised", "--csv", src, "-i", "slip=1"), "either --input or --csv")
    assert_user_error(
        run("eval", "table-5.1-supervised", "-i", "slip=1", "-i", "force=2", "--out", tmp_path / "o.csv"),
        "--out is for --csv",
    )
    assert not (tmp_path / "o.csv").exists()


# --------------------------------------------------------------------------- table export
def test_table_export_5_1_golden(monkeypatch: pytest.MonkeyPatch, tmp_path: Path) -> None:
    monkeypatch.chdir(REPO)  # the header lists the files as given: relative paths keep the golden portable
    files = [f"rulebases/{n}.yaml" for n in TABLE51]
    result = run("table", "export", *files)
    assert result.exit_code == 0, result.stderr
    golden = (GOLDEN / "table-5.1.md").read_text(encoding="utf-8")
    assert result.stdout == golden
    # the chapter's signature cell: slip L, force Z -> VVL (0.9, 0.7, 1.0)
    assert "VVL (0.9, 0.7, 1.0)" in golden
    out = tmp_path / "t.md"
    written = run("table", "export", *files, "--out", out)
    assert written.exit_code == 0 and out.read_text(encoding="utf-8") == golden


@pytest.mark.parametrize("table", ["5.3", "5.5", "5.6"])
def test_table_export_single_golden(table: str, tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.chdir(tmp_path)  # shipped names resolve from anywhere
    result = run("table", "export", f"table-{table}")
    assert result.exit_code == 0, result.stderr
    assert result.stdout == (GOLDEN / f"table-{table}.md").read_text(encoding="utf-8")


def parse_md(text: str) -> tuple[str, dict[tuple[str, str], str]]:
    rows = [line for line in text.splitlines() if line.startswith("| ")]
    head = [c.strip() for c in rows[0].strip("|").split("|")]
    cells = {}
    for line in rows[2:]:
        parts = [c.strip() for c in line.strip("|").split("|")]
        for col, val in zip(head[1:], parts[1:], strict=True):
            cells[(parts[0], col)] = val
    return head[0], cells


def test_table_export_transposed() -> None:
    normal = run("table", "export", "table-5.1-supervised")
    swapped = run("table", "export", "table-5.1-supervised", "--rows", "force", "--columns", "slip")
    assert normal.exit_code == 0 and swapped.exit_code == 0, swapped.stderr
    corner_n, cells_n = parse_md(normal.stdout)
    corner_s, cells_s = parse_md(swapped.stdout)
    assert corner_n == "slip \\ force" and corner_s == "force \\ slip"
    assert len(cells_n) == 20
    assert cells_s == {(c, r): v for (r, c), v in cells_n.items()}
    assert cells_s[("Z", "L")] == "VL (0.1)<br>VVL (0.9)"


def test_table_export_errors() -> None:
    assert_user_error(
        run("table", "export", "table-5.1-supervised", "--rows", "speed"), "--rows 'speed' is not an input"
    )
    assert_user_error(
        run("table", "export", "table-5.1-supervised", "--rows", "slip", "--columns", "slip"),
        "must name different inputs",
    )
    assert_user_error(run("table", "export", "table-5.1-supervised", "table-5.5"), "inputs or sets differ")


def test_table_export_refuses_to_overwrite_a_rule_base(tmp_path: Path) -> None:
    rb = tmp_path / "rb.yaml"
    text = (RULEBASES / "table-5.5.yaml").read_text(encoding="utf-8")
    rb.write_text(text, encoding="utf-8")
    assert_user_error(run("table", "export", rb, "--out", rb), "refusing to overwrite")
    assert rb.read_text(encoding="utf-8") == text


# --------------------------------------------------------------------------- schema
def test_schema_rulebase() -> None:
    result = run("schema", "rulebase")
    assert result.exit_code == 0, result.stderr
    schema = json.loads(result.stdout)
    assert schema["type"] == "object"
    assert schema.get("additionalProperties") is False
    props = schema["properties"]
    assert {"kind", "name", "inputs", "output", "rules"} <= set(props)
    assert props["rules"]["type"] == "array"
    assert set(schema["required"]) >= {"kind", "name", "inputs", "output"}
    rule = schema["$defs"]["Rule"]
    assert set(rule["properties"]) == {"if", "then"}  # the alias, not the Python name
    for ref in re.findall(r'"\$ref": "#/\$defs/([^"]+)"', result.stdout):
        assert ref in schema["$defs"]


def test_schema_lists_kinds() -> None:
    result = run("schema")
    assert result.exit_code == 0, result.stderr
    for kind in KINDS:
        assert kind in result.stdout
    assert "rulebase" in result.stdout and "fuzzy sets" in result.stdout


def test_schema_unknown_kind() -> None:
    assert_user_error(run("schema", "rulbase"), "unknown kind 'rulbase'", "rulebase")


# --------------------------------------------------------------------------- shipped names
def test_shipped_names_resolve_from_another_directory(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.chdir(tmp_path)
    result = run("eval", "table-5.1-supervised", "-i", "slip=0", "-i", "force=0", "--json")
    assert result.exit_code == 0, result.stderr
    assert json.loads(result.stdout)["output"]["value"] == pytest.approx(0.1 * 4.45 + 0.9 * 5.0)
    with_ext = run("eval", "table-5.1-supervised.yaml", "-i", "slip=0", "-i", "force=0", "--json")
    assert with_ext.exit_code == 0 and with_ext.stdout == result.stdout


def test_local_file_wins_over_shipped_name(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.chdir(tmp_path)
    text = (RULEBASES / "table-5.1-supervised.yaml").read_text(encoding="utf-8")
    (tmp_path / "table-5.1-supervised.yaml").write_text(
        text.replace("then: {VL: 0.1, VVL: 0.9}", "then: {VL: 1.0, VVL: 0.0}"), encoding="utf-8"
    )
    result = run("eval", "table-5.1-supervised.yaml", "-i", "slip=80", "-i", "force=0", "--json")
    assert result.exit_code == 0, result.stderr
    assert json.loads(result.stdout)["output"]["value"] == pytest.approx(4.45)


def test_version() -> None:
    result = run("--version")
    assert result.exit_code == 0 and result.stdout.startswith("nfgrip ")


def test_table_export_three_inputs_from_two_files_groups_per_file() -> None:
    r = runner.invoke(app, ["table", "export", "table-5.3", "table-5.3"])
    assert r.exit_code == 0, r.output
    row_z = next(line for line in r.stdout.splitlines() if line.startswith("| Z |"))
    # Table 5.3 slip Z, force Z: VVL (0.7, 0.6, 0.6, 0.7, 0.75) per file, the files' groups split by "; "
    assert "VVL (0.7, 0.6, 0.6, 0.7, 0.75; 0.7, 0.6, 0.6, 0.7, 0.75)" in row_z
