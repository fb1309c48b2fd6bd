"""Input files must be regular files: a named pipe (or a socket, or a device) is refused at once with
exit code 2, in every command that reads one, instead of blocking until a writer comes (for ever).

Each command runs in process under an alarm: a regression raises ``TimeoutError`` inside the command
(the blocking ``open`` is interrupted), so the test fails instead of hanging.
"""

from __future__ import annotations

import os
import signal
import socket
import stat
from collections.abc import Iterator
from pathlib import Path

import pytest
from test_cli import assert_user_error, run

from nfgrip_cli.io import NotRegularFile, read_regular

ALARM_S = 20

pytestmark = pytest.mark.skipif(not hasattr(os, "mkfifo") or not hasattr(signal, "SIGALRM"), reason="POSIX only")


@pytest.fixture()
def alarm() -> Iterator[None]:
    def ring(signum: int, frame: object) -> None:
        raise TimeoutError(f"blocked for {ALARM_S} s: an input file made the command wait")

    old = signal.signal(signal.SIGALRM, ring)
    signal.alarm(ALARM_S)
    try:
        yield
    finally:
        signal.alarm(0)
        signal.signal(signal.SIGALRM, old)


@pytest.fixture()
def fifo(tmp_path: Path) -> Path:
    p = tmp_path / "pipe.yaml"
    os.mkfifo(p)
    return p


SWEEP = "kind: sweep\nname: s\nscenario: {scenario}\ncontrollers: [{controller}]\n" \
    "parameters: [{{path: object.mass_kg, values: [0.1]}}]\nmetrics: [held]\n"  # fmt: skip


def commands(fifo: Path, tmp: Path) -> dict[str, list[str | Path]]:
    """Every command and place that reads an input file, with the named pipe there."""
    demos = tmp / "demos.csv"
    demos.write_text("trial,t,slip,force,acceleration,voltage\n0,0,0,0,0,0\n")
    (tmp / "via-scenario.yaml").write_text(SWEEP.format(scenario=fifo.name, controller="table-5.1-supervised"))
    (tmp / "via-controller.yaml").write_text(SWEEP.format(scenario="standard", controller=fifo.name))
    (tmp / "training.yaml").write_text(f"kind: training\nname: t\nmethod: supervised\ndata: {fifo.name}\n")
    (tmp / "hierarchy.yaml").write_text(f"kind: hierarchy\nname: h\na: {fifo.name}\nb: table-5.5\n")
    out = tmp / "out"
    return {
        "validate": ["validate", fifo],
        "eval": ["eval", fifo, "--input", "slip=1", "--input", "force=100"],
        "eval --csv": ["eval", "table-5.1-supervised", "--csv", fifo],
        "mdp solve": ["mdp", "solve", fifo],
        "sweep": ["sweep", fifo],
        "sweep scenario": ["sweep", tmp / "via-scenario.yaml"],
        "sweep controller": ["sweep", tmp / "via-controller.yaml"],
        "reproduce": ["reproduce", fifo, "--out", out],
        "simulate -s": ["simulate", "-s", fifo],
        "simulate -r": ["simulate", "-r", fifo],
        "simulate hierarchy": ["simulate", "-r", tmp / "hierarchy.yaml"],
        "train --config": ["train", "--config", fifo, "--out", out],
        "train --config data": ["train", "--config", tmp / "training.yaml", "--out", out],
        "train --data": ["train", "--data", fifo, "--out", out],
        "train --init": ["train", "--data", demos, "--init", fifo, "--out", out],
        "table export": ["table", "export", fifo],
        "export fll": ["export", "fll", fifo],
        "plot sets": ["plot", "sets", fifo, "--out", tmp / "sets.png"],
        "data record": ["data", "record", "-s", fifo, "--out", out],
        "compare --config": ["compare", "--config", fifo],
    }


NAMES = [
    "validate", "eval", "eval --csv", "mdp solve", "sweep", "sweep scenario", "sweep controller", "reproduce",
    "simulate -s", "simulate -r", "simulate hierarchy", "train --config", "train --config data", "train --data",
    "train --init", "table export", "export fll", "plot sets", "data record", "compare --config",
]  # fmt: skip


@pytest.mark.parametrize("name", NAMES)
def test_a_named_pipe_as_an_input_is_refused_at_once(
    name: str, fifo: Path, tmp_path: Path, alarm: None, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.chdir(tmp_path)
    args = commands(fifo, tmp_path)[name]
    before = sorted(p.name for p in tmp_path.iterdir())
    result = run(*args)
    assert_user_error(result, f"{fifo.name}: is a named pipe (FIFO), not a regular")
    assert sorted(p.name for p in tmp_path.iterdir()) == before  # nothing written
    assert stat.S_ISFIFO(os.stat(fifo).st_mode)  # and the pipe left as it was


def test_a_socket_and_a_device_are_refused(tmp_path: Path, alarm: None) -> None:
    sock_path = tmp_path / "s.yaml"
    with socket.socket(socket.AF_UNIX) as sock:
        sock.bind(str(sock_path))
        assert_user_error(run("validate", sock_path), f"{sock_path}: is a socket, not a regular file")
        assert_user_error(
            run("eval", "table-5.1-supervised", "--csv", sock_path), f"{sock_path}: is a socket, not a regular CSV"
        )
    if os.path.exists("/dev/null"):
        assert_user_error(run("validate", "/dev/null"), "/dev/null: is a character device, not a regular file")


def test_a_symlink_to_a_regular_file_is_read_and_to_a_pipe_refused(fifo: Path, tmp_path: Path, alarm: None) -> None:
    link = tmp_path / "link.yaml"
    link.symlink_to(Path(__file__).resolve().parent.parent / "rulebases" / "table-5.2.yaml")
    assert run("validate", link).exit_code == 0
    bad = tmp_path / "bad.yaml"
    bad.symlink_to(fifo)
    assert_user_error(run("validate", bad), f"{bad}: is a named pipe (FIFO), not a regular file")


def test_read_regular_never_opens_a_pipe_for_blocking(fifo: Path, tmp_path: Path, alarm: None) -> None:
    with pytest.raises(NotRegularFile, match="named pipe"):
        read_regular(fifo, 10)
    f = tmp_path / "f.txt"
    f.write_bytes(b"0123456789abc")
    assert read_regular(f, 10) == b"0123456789a"  # limit + 1: the caller sees it is too large
    with pytest.raises(FileNotFoundError):
        read_regular(tmp_path / "missing", 10)
