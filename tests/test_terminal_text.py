"""What reaches a terminal from a user: an empty path is not the current folder."""

from __future__ import annotations

from pathlib import Path

import pytest
from test_cli import run


@pytest.mark.parametrize(
    "args",
    [
        ["reproduce", "figure-5.10", "--quick", "--out", ""],
        ["calibrate", "--out", ""],
        ["sweep", "friction-mass", "--out", ""],
        ["simulate", "--trace", ""],
        ["train", "--out", ""],
        ["eval", "table-5.2", "--csv", "", "--out", "x.csv"],
        ["validate", ""],
    ],
    ids=lambda a: f"{a[0]}{'-' + a[-2] if len(a) > 2 else ''}",
)
def test_an_empty_path_is_refused_not_taken_for_the_current_folder(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, args: list[str]
) -> None:
    monkeypatch.chdir(tmp_path)
    r = run(*args)
    assert r.exit_code == 2, (r.stdout, r.stderr)
    assert "an empty path" in r.stderr
    assert not any(tmp_path.iterdir())  # nothing written in the current folder
