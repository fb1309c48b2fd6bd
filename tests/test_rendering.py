"""User text reaches the console as text: names like ``[/]`` or ``[red]x[/red]`` are printed, not parsed."""

from __future__ import annotations

from pathlib import Path

import pytest
from test_cli import RULEBASES, run

NAMES = ["[/]", "[red]x[/red]", "[bold", ":smile:", "a]b[c"]


def _rulebase(tmp_path: Path, name: str, input_name: str = "slip") -> Path:
    f = tmp_path / "rb.yaml"
    f.write_text(
        f"kind: rulebase\nname: {name!r}\n"
        f"inputs:\n  - {{name: {input_name!r}, unit: '[mm/s]', range: [0, 80], sets: ['[Z]', L]}}\n"
        "output: {name: '[v]', unit: '[/V]', sets: {Z: 0, L: 4}}\n"
        f"rules:\n  - if: {{{input_name!r}: '[Z]'}}\n    then: {{L: 1}}\n"
        f"  - if: {{{input_name!r}: L}}\n    then: {{Z: 1}}\n"
    )
    return f


@pytest.mark.parametrize("name", NAMES)
def test_validate_prints_markup_like_names_verbatim(tmp_path: Path, name: str) -> None:
    f = _rulebase(tmp_path, name, input_name=name)
    r = run("validate", f)
    assert r.exit_code == 0, (r.stderr, r.exception)
    assert f"  name: {name}\n" in r.stdout
    assert f"  inputs: {name}: unit=[mm/s], range=[0.0, 80.0], sets=[[Z], L]\n" in r.stdout
    assert "  output: name: [v]; unit: [/V]; sets: [Z, L]\n" in r.stdout


def test_validate_shows_the_faults_of_sensor_failure() -> None:
    r = run("validate", RULEBASES.parent / "scenarios" / "sensor-failure.yaml")
    assert r.exit_code == 0, r.stderr
    assert "  faults: [force gain 3 from 5.5 s]\n" in r.stdout


@pytest.mark.parametrize("name", NAMES)
def test_eval_prints_names_verbatim(tmp_path: Path, name: str) -> None:
    f = _rulebase(tmp_path, "rb", input_name=name)
    r = run("eval", f, "-i", f"{name}=10")
    assert r.exit_code == 0, (r.stderr, r.exception)
    assert "[v] = " in r.stdout and " [/V]" in r.stdout
    assert f"{name} is [Z]" in r.stdout


@pytest.mark.parametrize("name", NAMES)
def test_simulate_prints_scenario_and_rule_base_names_verbatim(tmp_path: Path, name: str) -> None:
    sc = tmp_path / "s.yaml"
    sc.write_text(f"kind: scenario\nname: {name!r}\nduration_s: 1.5\n")
    rb = tmp_path / "rb.yaml"
    text = (RULEBASES / "table-5.1-supervised.yaml").read_text()
    rb.write_text(text.replace("name: table-5.1-supervised", f"name: {name!r}", 1))
    r = run("simulate", "-s", sc, "-r", rb)
    assert r.exit_code == 0, (r.stderr, r.exception)
    assert f"scenario {name}" in r.stdout
    header = next(line for line in r.stdout.splitlines() if "metric" in line)
    assert name in header
