"""The two plants side by side: ``nfgrip reproduce --plant nfgrip --plant mujoco`` (one run, both reports,
each byte for byte the single-plant one), the side-by-side's numbers (nfgrip_cli.repro.two_plants) and its
rendering (nfgrip_cli.report.two_plants, benchmarks/two_plants.py), and docs/generate.py two-plants."""

from __future__ import annotations

import importlib.util
import json
import shutil
import subprocess
import sys
from pathlib import Path
from typing import Any

import pytest
from typer.testing import CliRunner

from nfgrip_cli.cli import app
from nfgrip_cli.report.two_plants import markdown, side_by_side, summary_line, value_text
from nfgrip_cli.repro import two_plants as tp

runner = CliRunner()
ROOT = Path(__file__).resolve().parents[1]


# ----------------------------------------------------------------------------- synthetic reports
def _cond(text: str, value: Any, holds: bool, core: bool = True, interval: Any = None) -> dict[str, Any]:
    return {"text": text, "value": value, "holds": holds, "core": core, "interval": interval}


def _claim(verdict: str, *conds: dict[str, Any], text: str = "holds | drops") -> dict[str, Any]:
    return {"claim": text, "verdict": verdict, "conditions": list(conds), "seeds": [0, 1], "experiments": ["x"]}


def _report(claims: dict[str, Any], plant: str | None = None, quick: bool = True) -> dict[str, Any]:
    return {"claims": claims, "quick": quick, "nfgrip_version": "9.9", "code_sha256": "ab" * 32} | (
        {"plant": plant} if plant else {}
    )


def _held(value: float) -> dict[str, Any]:
    return _cond(f"held in >= 90 % of seeds ({value:.0%})", value, value >= 0.9, interval={"held": [value, 1.0]})


def test_the_side_by_side_marks_the_claims_and_conditions_where_the_plants_differ() -> None:
    a = _report({"1": _claim("reproduced", _held(1.0)), "2": _claim("partly", _held(1.0), _held(0.5))})
    b = _report({"1": _claim("not reproduced", _held(0.5)), "2": _claim("partly", _held(1.0), _held(0.95))}, "mujoco")
    side = tp.side_by_side({"nfgrip": a, "mujoco": b})
    assert side["plants"] == ["nfgrip", "mujoco"]
    assert side["differ"] == ["1"] and side["agree"] == ["2"] and side["one_plant"] == {}
    one, two = side["claims"]
    assert not one["agree"] and two["agree"]
    assert one["verdicts"]["nfgrip"] == {"verdict": "reproduced", "hold": 1, "of": 1}
    assert one["verdicts"]["mujoco"] == {"verdict": "not reproduced", "hold": 0, "of": 1}
    assert one["conditions"][0]["condition"] == "held in >= 90 % of seeds"
    assert [c["agree"] for c in two["conditions"]] == [True, False]  # the same verdict, a condition differs
    assert two["conditions"][1]["on"]["mujoco"]["value"] == 0.95
    assert two["conditions"][1]["on"]["nfgrip"]["interval"] == {"held": [0.5, 1.0]}
    text = markdown(side)
    assert text.splitlines()[0] == summary_line(side)
    assert "Claims that differ: 1 (reproduced on nfgrip, not reproduced on mujoco)" in text
    assert "Claims that agree on nfgrip and mujoco: 2 (the same verdict; 1 condition differs)" in text
    rows = text.splitlines()
    assert "| **1**. holds \\| drops | **reproduced**, 1 of 1 conditions hold | **not reproduced**, 0 of 1" in text
    assert "| [core] held in >= 90 % of seeds | 1 [1, 1] ✓ | 0.5 [0.5, 1] ✗ | ≠ |" in rows
    assert "| [core] held in >= 90 % of seeds | 1 [1, 1] ✓ | 1 [1, 1] ✓ |  |" in rows
    assert "Runs: nfgrip: quick, seeds [0, 1]; mujoco: quick, seeds [0, 1]." in rows


def test_a_claim_on_one_plant_only_is_neither_agreeing_nor_differing() -> None:
    a = _report({"1": _claim("reproduced", _held(1.0)), "7": _claim("partly", _held(0.5), text="tables")})
    b = _report({"1": _claim("reproduced", _held(0.95))}, "mujoco")
    side = tp.side_by_side({"nfgrip": a, "mujoco": b})
    assert side["agree"] == ["1"] and side["differ"] == [] and side["one_plant"] == {"7": ["nfgrip"]}
    seven = side["claims"][1]
    assert seven["claim"] == "7" and not seven["agree"] and seven["verdicts"]["mujoco"] is None
    assert seven["conditions"][0]["on"]["mujoco"] is None and not seven["conditions"][0]["agree"]
    text = markdown(side)
    assert "Run on one plant only: 7 (on nfgrip only)." in text
    assert "| **7**. tables | **partly**, 0 of 1 conditions hold | not run | ≠ |" in text.splitlines()


def test_the_claims_are_in_numeric_order_and_reports_of_one_plant_are_told_apart() -> None:
    a = _report({"10": _claim("partly", _held(1.0)), "2": _claim("partly", _held(1.0))})
    assert [c["claim"] for c in tp.side_by_side({"x": a, "y": a})["claims"]] == ["2", "10"]
    assert tp.column_names([a, a]) == ["nfgrip (A)", "nfgrip (B)"]
    assert "| claim / condition | nfgrip (A) | nfgrip (B) | plants differ |" in side_by_side(a, a)


@pytest.mark.parametrize(
    ("texts", "label"),
    [
        (["held in >= 90 % of seeds (lowest: 100 %)"], "held in >= 90 % of seeds"),
        (["held (a) in 2 (100 %)", "held (a) in 2 (75 %)"], "held (a) in 2"),
        (["rho >= 0.8 (0.72), and the cell: 0.1", "rho >= 0.8 (0.81), and the cell: 0.1"], "rho >= 0.8"),
        (["better at 100 g: a* 20.5 [20, 21] vs 21", "better at 100 g: a* 21.0 [21, 21] vs 21"], "better at 100 g"),
        (["Table 5.1 (i), supervised: rho >= 0.8 (0.98), x"], "Table 5.1 (i), supervised: rho >= 0.8"),
        (["fewer rules (188 vs 800)", "fewer rules (188 vs 800)"], "fewer rules"),
    ],
)
def test_a_conditions_label_is_its_text_without_the_measured_part(texts: list[str], label: str) -> None:
    assert tp.condition_label(texts) == label


@pytest.mark.parametrize(
    ("value", "interval", "text"),
    [
        (0.75, {"held": [0.5, 1.0]}, "0.75 [0.5, 1]"),
        (1.0, {"held a": [1.0, 1.0], "held b": [0.5, 1.0]}, "1 (held a [1, 1]; held b [0.5, 1])"),
        ([188, 800], None, "188 vs 800"),
        (
            {"a_star_m_s2 x": [20.5, 20.0, 21.0], "band_m_s2": [20.0, 21.0, 22.0], "mass_kg": 0.1},
            {"a_star_m_s2 x": [20.0, 21.0]},
            "a* x 20.5 [20, 21] m/s²; band 20–22 m/s²; mass 0.1 kg",
        ),
        (
            2,
            {"110 g": {"a": [1.0, 2.0]}, "120 g": {"a": [1.0, 2.0]}},
            "2 (95 % intervals at 110 g, 120 g: in two-plants.json)",
        ),
        (None, None, "–"),
    ],
)
def test_a_conditions_value_with_its_intervals(value: Any, interval: Any, text: str) -> None:
    assert value_text(value, interval) == text


def test_the_two_plants_script_writes_the_table_and_rejects_a_bad_report(tmp_path: Path) -> None:
    a, b = tmp_path / "a", tmp_path / "b"
    a.mkdir()
    b.mkdir()
    (a / "report.json").write_text(json.dumps(_report({"1": _claim("reproduced", _held(1.0))})))
    (b / "report.json").write_text(json.dumps(_report({"1": _claim("reproduced", _held(0.95))}, "mujoco")))
    script = [sys.executable, str(ROOT / "benchmarks" / "two_plants.py")]
    ok = subprocess.run([*script, str(a), str(b), "--out", str(tmp_path / "t.md")], capture_output=True, text=True)
    assert ok.returncode == 0, ok.stderr
    assert "| 1 [1, 1] ✓ | 0.95 [0.95, 1] ✓ |  |" in (tmp_path / "t.md").read_text()
    (b / "report.json").write_text("{not json")
    bad = subprocess.run([*script, str(a), str(b), "--out", str(tmp_path / "u.md")], capture_output=True, text=True)
    assert bad.returncode == 2 and len(bad.stderr.strip().splitlines()) == 1
    assert "report.json: not a JSON report" in bad.stderr and not (tmp_path / "u.md").exists()


# ----------------------------------------------------------------------------- the command
def test_bad_plants_exit_2_with_one_line_and_write_nothing(tmp_path: Path) -> None:
    out = tmp_path / "r"
    for plants, words in (
        (["nfgrip", "bogus"], "--plant 'bogus': one of"),
        (["mujoco", "mujoco"], "--plant 'mujoco' is given twice"),
        (["nfgrip", "nfgrip"], "--plant 'nfgrip' is given twice"),
    ):
        args = ["reproduce", "figure-5.10", "--quick", *(w for p in plants for w in ("--plant", p)), "--out", str(out)]
        r = runner.invoke(app, args)
        assert r.exit_code == 2, r.output
        assert len(r.output.strip().splitlines()) == 1 and words in r.output, r.output
        assert not out.exists()


def test_without_mujoco_two_plants_are_the_single_plants_exit_2_message(
    monkeypatch: pytest.MonkeyPatch, tmp_path: Path
) -> None:
    monkeypatch.setitem(sys.modules, "mujoco", None)  # import mujoco raises ImportError
    out = tmp_path / "r"
    r = runner.invoke(
        app, ["reproduce", "figure-5.10", "--quick", "--plant", "nfgrip", "--plant", "mujoco", "--out", str(out)]
    )
    assert r.exit_code == 2 and "pip install 'nfgrip[mujoco]'" in r.output and "Traceback" not in r.output
    assert not out.exists()


def test_a_two_plant_run_checks_every_output_before_the_work(tmp_path: Path) -> None:
    out = tmp_path / "r"
    out.mkdir()
    (out / "mujoco").write_text("x")  # a plant's folder is a file
    args = ["reproduce", "figure-5.10", "--quick", "--plant", "nfgrip", "--plant", "mujoco", "--out", str(out)]
    r = runner.invoke(app, args)
    assert r.exit_code == 2 and "mujoco: exists and is not a folder" in r.output, r.output
    (out / "mujoco").unlink()
    (out / "two-plants.json").mkdir()  # the side-by-side's file is a folder
    r = runner.invoke(app, args)
    assert r.exit_code == 2 and "two-plants.json: is a directory" in r.output, r.output
    assert sorted(p.name for p in out.iterdir()) == ["two-plants.json"]  # nothing made, no cache


def _tiny(tmp_path: Path) -> Path:
    """figure-5.10 made small: 2 interactions, 2 conditions."""
    text = (ROOT / "experiments" / "figure-5.10.yaml").read_text()
    text = text.replace("../training/", str(ROOT / "training") + "/").replace("interactions: 8", "interactions: 2")
    keep = ("section-5.5 (no fault)", "fault from the start")
    lines = [ln for ln in text.splitlines() if "{name:" not in ln or any(k in ln for k in keep)]
    path = tmp_path / "tiny.yaml"
    path.write_text("\n".join(lines) + "\n")
    return path


def _run(exp: Path, out: Path, *plants: str) -> str:
    args = ["reproduce", str(exp), "--quick", "--seeds", "2", "--jobs", "1", "--out", str(out)]
    r = runner.invoke(app, [*args, *(w for p in plants for w in ("--plant", p))])
    assert r.exit_code == 0, r.output
    return r.output


@pytest.fixture
def no_calibration(monkeypatch: pytest.MonkeyPatch) -> None:
    """Plans without the calibration job (the same for every plant; it takes most of a tiny run's time)."""
    import nfgrip_cli.repro.plan as plan

    monkeypatch.setattr(plan, "calibration_job", lambda quick, code: None)


def test_both_plants_in_one_run_write_each_plants_report_byte_for_byte(tmp_path: Path, no_calibration: None) -> None:
    pytest.importorskip("mujoco")
    exp = _tiny(tmp_path)
    both = tmp_path / "both"
    log = _run(exp, both, "nfgrip", "mujoco")
    assert "4 job(s): 4 computed" in log and "Claims that agree on nfgrip and mujoco" in log
    assert sorted(p.name for p in both.iterdir()) == ["README.md", "cache", "mujoco", "nfgrip", "two-plants.json"]
    for plant in ("nfgrip", "mujoco"):
        assert {"README.md", "report.json", "figure-5.10.png"} <= {p.name for p in (both / plant).iterdir()}
    side = json.loads((both / "two-plants.json").read_text())
    assert side["plants"] == ["nfgrip", "mujoco"] and [c["claim"] for c in side["claims"]] == ["1"]
    assert side["provenance"]["command"].startswith(f"nfgrip reproduce {exp} --plant nfgrip --plant mujoco --quick")
    readme = (both / "README.md").read_text()
    assert "[mujoco/README.md](mujoco/README.md)" in readme and summary_line(side) in readme
    # each plant's report is the one a run on that plant alone writes: nfgrip computed afresh, mujoco
    # from a copy of the shared cache (every job served: the same keys)
    alone = tmp_path / "nfgrip"
    single = _run(exp, alone, "nfgrip")
    assert (alone / "report.json").read_bytes() == (both / "nfgrip" / "report.json").read_bytes()
    assert not (alone / "two-plants.json").exists() and "Claims that agree" not in single
    mj = tmp_path / "mujoco"
    mj.mkdir()
    shutil.copytree(both / "cache", mj / "cache")
    assert "0 computed" in _run(exp, mj, "mujoco")
    assert (mj / "report.json").read_bytes() == (both / "mujoco" / "report.json").read_bytes()


@pytest.mark.slow
def test_the_mujoco_report_of_a_two_plant_run_is_the_one_a_fresh_mujoco_run_writes(
    tmp_path: Path, no_calibration: None
) -> None:
    pytest.importorskip("mujoco")
    exp = _tiny(tmp_path)
    _run(exp, tmp_path / "both", "nfgrip", "mujoco")
    _run(exp, tmp_path / "mj", "mujoco")
    assert (tmp_path / "mj" / "report.json").read_bytes() == (tmp_path / "both" / "mujoco" / "report.json").read_bytes()


# ----------------------------------------------------------------------------- the docs page
def _generator() -> Any:
    spec = importlib.util.spec_from_file_location("nfgrip_docs_generate_tp", ROOT / "docs" / "generate.py")
    assert spec is not None and spec.loader is not None
    gen = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = gen
    spec.loader.exec_module(gen)
    return gen


def test_the_docs_page_is_written_from_two_plants_json_and_check_finds_it_stale(tmp_path: Path) -> None:
    gen = _generator()
    a = _report({"1": _claim("reproduced", _held(1.0))})
    b = _report({"1": _claim("partly", _held(0.5))}, "mujoco")
    side = tp.side_by_side({"nfgrip": a, "mujoco": b})
    side["provenance"] = {"command": "nfgrip reproduce --plant nfgrip --plant mujoco --quick --out R", "wall_s": 61.0}
    side["provenance"] |= {"jobs": 1, "computed": 4, "cached": 0, "cache": "R/cache"}
    run = tmp_path / "R"
    run.mkdir()
    (run / "two-plants.json").write_text(json.dumps(side))
    page = tmp_path / "two-plants.md"
    assert gen.two_plants(run, check=True, page=page) == 1  # no page yet
    assert gen.two_plants(run, check=False, page=page) == 0
    text = page.read_text()
    assert (
        "nfgrip reproduce --plant nfgrip --plant mujoco --quick --out R\npython docs/generate.py two-plants R" in text
    )
    assert '!!! note "A quick run"' in text and "61 s wall on 1 process(es)" in text
    assert markdown(side) in text
    assert gen.two_plants(run, check=True, page=page) == 0
    side["claims"][0]["verdicts"]["mujoco"]["verdict"] = "not reproduced"
    (run / "two-plants.json").write_text(json.dumps(side))
    assert gen.two_plants(run, check=True, page=page) == 1 and page.read_text() == text
    (run / "two-plants.json").write_text("{}")
    assert gen.two_plants(run, check=True, page=page) == 2


def test_a_mujoco_report_says_its_calibration_section_is_the_nfgrip_plants() -> None:
    """The report's calibration job is the nfgrip plant's on both plants: a MuJoCo report says so where it
    shows it, and names the MuJoCo plant's own calibration; the default report is unchanged."""
    from nfgrip_cli.report.reproduce import calibration_markdown

    row = {"parameter": "mu_s", "unit": "", "centre": 0.91, "low": 0.87, "high": 1.05}
    row |= {"open_low": False, "open_high": False, "parameter_margin": 0.06}
    cal = {"constraints_hold_at_shipped_point": {"all": True}, "runs": 342, "levels": 3, "pair_grids": False}
    cal["parameters"] = [row]
    default, mujoco = calibration_markdown(cal, False), calibration_markdown(cal, False, "mujoco")
    assert "MuJoCo" not in "\n".join(default)
    assert "nfgrip plant's calibration" in "\n".join(mujoco) and "calibrate --plant mujoco" in "\n".join(mujoco)
    assert len(mujoco) == len(default) + 2 and mujoco[:2] + mujoco[4:] == default
