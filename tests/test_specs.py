"""The loader: every malformed file is reported with the file, the field path and the line.

Each file in ``tests/malformed/`` says what is wrong with it on a ``# what is wrong:`` line and
lists the problems the loader must report on ``# expect: LOC | LINE | TEXT`` lines
(LOC empty for the whole file, LINE ``-`` when no line applies, TEXT a substring of the message).
"""

from __future__ import annotations

import shutil
from dataclasses import dataclass
from pathlib import Path

import pytest
import yaml

from nfgrip_cli.errors import NfgripError, SpecError
from nfgrip_cli.specs import load_spec

HERE = Path(__file__).resolve().parent
MALFORMED = HERE / "malformed"
RULEBASES = HERE.parent / "rulebases"
CORPUS = sorted(MALFORMED.glob("*.yaml"))
SHIPPED = sorted(RULEBASES.glob("*.yaml"))


@dataclass(frozen=True)
class Expect:
    loc: str
    line: int | None
    text: str


def expectations(path: Path) -> list[Expect]:
    out = []
    for raw in path.read_bytes().decode("utf-8", errors="replace").splitlines():
        if raw.startswith("# expect:"):
            loc, line, text = (p.strip() for p in raw[len("# expect:") :].split("|", 2))
            out.append(Expect(loc, None if line == "-" else int(line), text))
    return out


def load_error(path: Path, **kw: object) -> SpecError:
    with pytest.raises(SpecError) as info:
        load_spec(path, **kw)  # type: ignore[arg-type]
    return info.value


def test_corpus_is_big_enough_and_self_describing() -> None:
    assert len(CORPUS) >= 20
    for f in CORPUS:
        head = f.read_bytes().decode("utf-8", errors="replace").splitlines()
        assert head[0].startswith("# what is wrong:"), f
        assert expectations(f), f


@pytest.mark.parametrize("path", CORPUS, ids=[p.stem for p in CORPUS])
def test_malformed_file_reports_file_field_and_line(path: Path) -> None:
    err = load_error(path)
    assert isinstance(err, NfgripError)
    assert err.file == str(path)
    message = str(err)
    for line in message.splitlines():
        assert line.startswith(str(path)), line  # every line of the message names the file
    for exp in expectations(path):
        matches = [p for p in err.problems if p.loc == exp.loc and p.line == exp.line and exp.text in p.message]
        assert matches, f"no problem {exp} in:\n{message}"
        rendered = matches[0].render(str(path))
        where = f"{path}:{exp.line}" if exp.line is not None else str(path)
        assert rendered.startswith(where + ": ")
        if exp.loc:
            assert f"{where}: {exp.loc}: " in message
        assert exp.text in message


def test_confidence_above_one_message_is_exact() -> None:
    err = load_error(MALFORMED / "confidence-above-one.yaml")
    assert (
        str(err) == f"{MALFORMED / 'confidence-above-one.yaml'}:20: rules[3].then.VL: confidence 1.4 is outside [0, 1]"
    )


def test_several_problems_are_all_reported() -> None:
    err = load_error(MALFORMED / "several-problems.yaml")
    assert [(p.loc, p.line) for p in err.problems] == [
        ("rules[0].then.VL", 16),
        ("rules[3].then.S", 22),
        ("rules[4].if.slip", 23),
    ]
    assert len(str(err).splitlines()) == 3


def test_several_structural_problems_are_all_reported() -> None:
    err = load_error(MALFORMED / "several-structural.yaml")
    assert sorted(p.loc for p in err.problems) == ["rules[0].then.L", "rules[2].else"]


def test_duplicate_input_name_does_not_confuse_the_set_check() -> None:
    err = load_error(MALFORMED / "duplicate-input-name.yaml")
    # the second 'slip' has sets Z, L; the rules' slip sets Z, S, L are those of the first: no complaint
    assert not [p for p in err.problems if p.loc.endswith(".if.slip")], str(err)


def test_yaml_syntax_error_has_line_and_column() -> None:
    err = load_error(MALFORMED / "yaml-syntax-error.yaml")
    assert len(err.problems) == 1
    assert "line 9, column 1" in str(err) and "started at line 8, column 5" in str(err)


@pytest.mark.parametrize("content", [b"", b"\n\n   \n", b"# nothing\n"])
def test_empty_file(tmp_path: Path, content: bytes) -> None:
    f = tmp_path / "empty.yaml"
    f.write_bytes(content)
    err = load_error(f)
    assert str(err) == f"{f}: file is empty"


def test_directory(tmp_path: Path) -> None:
    d = tmp_path / "rules.yaml"
    d.mkdir()
    err = load_error(d)
    assert str(err) == f"{d}: is a directory, not a file"


def test_missing_file(tmp_path: Path) -> None:
    f = tmp_path / "nope.yaml"
    err = load_error(f)
    assert str(err) == f"{f}: no such file"


def test_wrong_kind_expected(tmp_path: Path) -> None:
    f = tmp_path / "rb.yaml"
    shutil.copy(RULEBASES / "table-5.5.yaml", f)
    err = load_error(f, expect="scenario")
    assert err.problems[0].loc == "kind"
    assert "expected a scenario file" in str(err)


# --------------------------------------------------------------------------- warnings
SMALL = """\
kind: rulebase
name: small
inputs:
  - {name: slip, unit: mm/s, range: [0, 80], sets: [Z, S, L]}
  - {name: force, unit: mN, range: [0, 2500], sets: [Z, L]}
output:
  name: voltage
  unit: V
  sets: {Z: 0.0, S: 1.5, L: 3.9, VL: 4.45}
rules:
  - if: {slip: Z, force: Z}
    then: {L: 0.2, VL: 0.8}
  - if: {slip: Z, force: L}
    then: {Z: 1.0}
  - if: {slip: S, force: Z}
    then: {L: 0.3, VL: 0.7}
  - if: {slip: S, force: L}
    then: {Z: 0.5, S: 0.5}
  - if: {slip: L, force: Z}
    then: {VL: 1.0}
  - if: {slip: L, force: L}
    then: {S: 0.4, L: 0.6}
"""


def write(tmp_path: Path, text: str) -> Path:
    f = tmp_path / "rb.yaml"
    f.write_text(text, encoding="utf-8")
    return f


def test_clean_file_has_no_warnings(tmp_path: Path) -> None:
    loaded = load_spec(write(tmp_path, SMALL), strict=True)
    assert loaded.kind == "rulebase"
    assert loaded.warnings == []
    assert loaded.spec.n_antecedents() == 6 and loaded.spec.n_possible_rules() == 24


def test_confidences_not_summing_to_one_warn(tmp_path: Path) -> None:
    f = write(tmp_path, SMALL.replace("then: {L: 0.3, VL: 0.7}", "then: {L: 0.3, VL: 0.6}"))
    for strict in (False, True):  # a sum is only ever a warning
        loaded = load_spec(f, strict=strict)
        assert [(w.loc, w.line) for w in loaded.warnings] == [("rules[2].then", 16)]
        assert "sum to 0.9, not 1" in loaded.warnings[0].message
        assert loaded.render_warnings() == [f"{f}:16: rules[2].then: confidences sum to 0.9, not 1"]


def test_uncovered_cells_warn_and_fail_when_strict(tmp_path: Path) -> None:
    text = SMALL.replace("  - if: {slip: S, force: L}\n    then: {Z: 0.5, S: 0.5}\n", "")
    text = text.replace("  - if: {slip: L, force: Z}\n    then: {VL: 1.0}\n", "")
    f = write(tmp_path, text)
    loaded = load_spec(f)
    assert len(loaded.warnings) == 1
    w = loaded.warnings[0]
    assert w.loc == "rules"
    assert "2 antecedent cell(s) have no rule" in w.message
    assert "slip=S, force=L" in w.message and "slip=L, force=Z" in w.message
    err = load_error(f, strict=True)
    assert [p.loc for p in err.problems] == ["rules"]
    assert "2 antecedent cell(s) have no rule" in str(err)


def test_no_coverage_check_when_there_are_errors(tmp_path: Path) -> None:
    text = SMALL.replace("  - if: {slip: L, force: L}\n    then: {S: 0.4, L: 0.6}\n", "")
    text = text.replace("then: {VL: 1.0}", "then: {VL: 2.0}")
    err = load_error(write(tmp_path, text))
    assert [p.loc for p in err.problems] == ["rules[4].then.VL"]


# --------------------------------------------------------------------------- round trip
@pytest.mark.parametrize("path", SHIPPED, ids=[p.stem for p in SHIPPED])
def test_shipped_rule_base_is_valid_and_covered(path: Path) -> None:
    loaded = load_spec(path, strict=True)  # strict: every cell has a rule
    assert loaded.kind == "rulebase"
    assert loaded.spec.name == path.stem
    # the chapter prints a few cells whose confidences do not sum to 1 (kept verbatim): only those warn
    for w in loaded.warnings:
        assert w.loc.startswith("rules[") and w.loc.endswith("].then") and "confidences sum to" in w.message


@pytest.mark.parametrize("path", SHIPPED, ids=[p.stem for p in SHIPPED])
def test_shipped_rule_base_round_trips(path: Path, tmp_path: Path) -> None:
    first = load_spec(path)
    dumped = first.spec.model_dump(by_alias=True, exclude_none=True)
    assert "if" in dumped["rules"][0] and "if_" not in dumped["rules"][0]
    again_file = tmp_path / path.name
    again_file.write_text(yaml.safe_dump(dumped, sort_keys=False, allow_unicode=True), encoding="utf-8")
    again = load_spec(again_file, strict=True)
    assert again.spec == first.spec
    assert again.spec.model_dump(by_alias=True, exclude_none=True) == dumped
    # and the rules keep their order and their consequents' order
    assert [list(r.then) for r in again.spec.rules] == [list(r.then) for r in first.spec.rules]
