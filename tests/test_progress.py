"""Progress on stderr when it is not a terminal (a line per finished job or report, with the time elapsed and
left), nothing with --quiet; stdout stays the result."""

from __future__ import annotations

from pathlib import Path

import pytest

from tests.test_cli import run


def _lines(stderr: str) -> list[str]:
    return [ln for ln in stderr.splitlines() if ln.startswith("[")]


def test_compare_prints_a_line_per_method_and_is_quiet_when_asked() -> None:
    r = run("compare", "--seeds", "2", "--interactions", "2", "-m", "supervised", "-m", "reinforcement", "--json")
    assert r.exit_code == 0, r.stderr
    lines = _lines(r.stderr)
    assert [ln.split("]")[0] for ln in lines] == ["[1/2", "[2/2"], r.stderr
    assert "supervised" in lines[0] and "elapsed" in lines[0] and "left" in lines[0]
    assert r.stdout.lstrip().startswith("{")  # the JSON alone on stdout
    q = run("compare", "--seeds", "2", "--interactions", "2", "-m", "supervised", "--json", "--quiet")
    assert q.exit_code == 0 and q.stderr == "", q.stderr


def test_sweep_reports_runs_with_the_time_and_is_quiet_when_asked(tmp_path: Path) -> None:
    r = run("sweep", "friction-mass", "--seeds", "1", "--jobs", "1", "--out", tmp_path / "a.csv")
    assert r.exit_code == 0, r.stderr
    lines = _lines(r.stderr)
    assert lines and lines[-1].startswith("[50/50 runs]") and "elapsed" in lines[-1], r.stderr
    q = run("sweep", "friction-mass", "--seeds", "1", "--jobs", "1", "--out", tmp_path / "b.csv", "--quiet")
    assert q.exit_code == 0 and not _lines(q.stderr) and "50 runs" in q.stderr  # the last line stays
    assert (tmp_path / "a.csv").read_bytes() == (tmp_path / "b.csv").read_bytes()


@pytest.mark.slow
def test_calibrate_reports_runs_with_the_time_and_is_quiet_when_asked(tmp_path: Path) -> None:
    r = run("calibrate", "--quick", "--out", tmp_path / "a")
    assert r.exit_code == 0, r.stderr
    lines = _lines(r.stderr)
    assert lines and lines[-1].startswith("[342/342 runs]") and "elapsed" in lines[-1], r.stderr
    q = run("calibrate", "--quick", "--out", tmp_path / "b", "--quiet")
    assert q.exit_code == 0 and not _lines(q.stderr)
