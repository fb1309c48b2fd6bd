"""Worker processes: they die with nfgrip (kill -9), a killed worker's jobs run again and give the same
bytes, a job lost on every attempt is named (exit 2) after the others are kept, and an unreachable Ray
address is refused within seconds.

Workers are killed through the ``NFGRIP_TEST_KILL`` hook of :mod:`nfgrip_cli.experiments.executors`
(a job that starts in a worker kills it, as the out-of-memory killer would), or from outside.
"""

from __future__ import annotations

import contextlib
import importlib.util
import json
import os
import signal
import socket
import subprocess
import sys
import time
from collections.abc import Callable
from pathlib import Path

import pytest
from click.testing import Result

from nfgrip_cli.experiments.executors import TEST_KILL_ENV, JobsLost, LocalPool
from tests.test_cli import assert_user_error, run
from tests.test_sweep import SCENARIO, SWEEP

REPO = Path(__file__).resolve().parent.parent
linux_only = pytest.mark.skipif(not sys.platform.startswith("linux"), reason="reads /proc")
needs_ray = pytest.mark.skipif(importlib.util.find_spec("ray") is None, reason="ray is not installed")


@pytest.fixture()
def small(tmp_path: Path) -> Path:
    (tmp_path / "short.yaml").write_text(SCENARIO)
    path = tmp_path / "small.yaml"
    path.write_text(SWEEP)
    return path


Kill = Callable[[str, int], Path]


@pytest.fixture()
def kill(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Kill:
    """``kill(target, times)`` arms the hook and returns its marker (``kills(marker)``: how many happened)."""
    marker = tmp_path / "killed"

    def arm(target: str, times: int) -> Path:
        monkeypatch.setenv(TEST_KILL_ENV, f"{target}:{times}:{marker}")
        return marker

    return arm


def kills(marker: Path) -> int:
    return len(list(marker.parent.glob(marker.name + ".*")))


# ----------------------------------------------------------------------------- the pool itself
def square(x: int) -> int:
    time.sleep(0.05)
    return x * x


def fail_on_three(x: int) -> int:
    if x == 3:
        raise ValueError("three")
    return x


def test_a_killed_worker_s_jobs_run_again_with_the_same_results(kill: Kill) -> None:
    marker = kill("worker", 1)
    with LocalPool(2) as pool:
        assert list(pool.map(square, range(8))) == [x * x for x in range(8)]
    assert kills(marker) == 1


def test_a_job_lost_on_every_attempt_is_named_and_the_others_finish(kill: Kill) -> None:
    # up to two jobs die together first; then each runs alone, so only the first is killed 3 times
    marker = kill("worker", 4)
    done = []
    with LocalPool(2) as pool:
        for x in range(5):
            pool.submit(("job", x), square, x)
        with pytest.raises(JobsLost) as e:
            for tag, r in pool.completed():
                done.append((tag, r))
    assert e.value.lost == [("job", 0)]
    assert sorted(done) == [(("job", x), x * x) for x in range(1, 5)]
    assert kills(marker) == 4
    assert "killed with their worker process on all 3 attempts" in str(e.value)


def test_a_job_that_raises_is_not_retried() -> None:
    with LocalPool(2) as pool, pytest.raises(ValueError, match="three"):
        list(pool.map(fail_on_three, range(6)))


# ----------------------------------------------------------------------------- sweep
def test_sweep_reruns_the_chunks_of_a_killed_worker_byte_for_byte(small: Path, tmp_path: Path, kill: Kill) -> None:
    ref, got = tmp_path / "ref.csv", tmp_path / "got.csv"
    assert run("sweep", small, "--out", ref, "--jobs", "1").exit_code == 0
    marker = kill("worker", 1)
    result = run("sweep", small, "--out", got, "--jobs", "2")
    assert result.exit_code == 0, result.stderr
    assert kills(marker) == 1
    assert got.read_bytes() == ref.read_bytes()


def test_sweep_names_the_runs_lost_for_good_and_writes_nothing(small: Path, tmp_path: Path, kill: Kill) -> None:
    out = tmp_path / "runs.csv"
    kill("worker", 4)
    result = run("sweep", small, "--out", out, "--jobs", "2")
    assert_user_error(
        result, "12 of 24 runs killed with their worker process on all 3 attempts", "'table-5.1-supervised'"
    )
    lines = result.stderr.strip().splitlines()  # the progress (not a terminal), then the one-line error
    assert lines[-1].startswith("error:") and all(ln.startswith(("sweep small", "[")) for ln in lines[:-1]), lines
    assert not out.exists()


def _children(pid: int) -> set[int]:
    kids: set[int] = set()
    for task in Path(f"/proc/{pid}/task").glob("*"):
        with contextlib.suppress(OSError):
            kids.update(int(k) for k in (task / "children").read_text().split())
    return kids


def _running(pid: int) -> bool:
    try:
        return Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0] != "Z"
    except OSError:
        return False


def _workers_of(proc: subprocess.Popen[bytes], n: int = 2, timeout: float = 60.0) -> set[int]:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        kids = _children(proc.pid)
        if len(kids) >= n:
            return kids
        if proc.poll() is not None:
            break
        time.sleep(0.05)
    proc.kill()
    pytest.fail(f"no {n} workers appeared (exit {proc.poll()})")


def _start(*args: str | Path) -> subprocess.Popen[bytes]:
    env = {**os.environ, "PYTHONPATH": str(REPO)}
    env.pop(TEST_KILL_ENV, None)
    cmd = [sys.executable, "-m", "nfgrip_cli", *map(str, args)]
    return subprocess.Popen(cmd, cwd=REPO, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE)


@linux_only
@pytest.mark.parametrize(
    "command",
    [
        pytest.param(("sweep", "{small}", "--jobs", "2", "--seeds", "40"), id="sweep"),
        pytest.param(("calibrate", "--levels", "3", "--jobs", "2", "--no-plot", "--out", "{tmp}/c"), id="calibrate"),
        pytest.param(
            ("reproduce", "figure-5.10", "--quick", "--seeds", "2", "--jobs", "2", "--out", "{tmp}/r"), id="reproduce"
        ),
    ],
)
def test_workers_die_with_nfgrip(command: tuple[str, ...], small: Path, tmp_path: Path) -> None:
    proc = _start(*(c.format(small=small, tmp=tmp_path) for c in command))
    workers = _workers_of(proc)
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    deadline = time.monotonic() + 5.0
    while time.monotonic() < deadline and any(_running(w) for w in workers):
        time.sleep(0.05)
    alive = [w for w in workers if _running(w)]
    for w in alive:  # do not leave them behind when the test fails
        os.kill(w, signal.SIGKILL)
    assert not alive, f"workers {alive} outlived their parent by 5 s"


@linux_only
@pytest.mark.slow
def test_sweep_survives_a_worker_killed_from_outside(small: Path, tmp_path: Path) -> None:
    ref = tmp_path / "ref.csv"
    # enough work that the victim is still in its chunk half a second in (the batch runs on kernels)
    assert run("sweep", small, "--out", ref, "--jobs", "1", "--seeds", "300").exit_code == 0
    proc = _start("sweep", small, "--jobs", "2", "--seeds", "300")
    victim = min(_workers_of(proc))
    time.sleep(0.5)  # in the middle of its chunk
    os.kill(victim, signal.SIGKILL)
    out, err = proc.communicate(timeout=300)
    assert proc.returncode == 0, err.decode()
    assert out == ref.read_bytes()


# ----------------------------------------------------------------------------- reproduce
@pytest.fixture(scope="module")
def reference_report(tmp_path_factory: pytest.TempPathFactory) -> bytes:
    out = tmp_path_factory.mktemp("ref") / "r"
    result = run("reproduce", "figure-5.10", "--quick", "--seeds", "2", "--jobs", "1", "--out", out)
    assert result.exit_code == 0, result.stderr
    return (out / "report.json").read_bytes()


def _reproduce(out: Path, jobs: int = 2) -> Result:
    return run("reproduce", "figure-5.10", "--quick", "--seeds", "2", "--jobs", str(jobs), "--out", out)


@pytest.mark.slow
def test_reproduce_reruns_the_job_of_a_killed_worker(tmp_path: Path, kill: Kill, reference_report: bytes) -> None:
    marker = kill("worker", 1)
    result = _reproduce(tmp_path / "r")
    assert result.exit_code == 0, result.stderr
    assert kills(marker) == 1
    assert (tmp_path / "r" / "report.json").read_bytes() == reference_report


@pytest.mark.slow
def test_reproduce_keeps_what_finished_and_a_rerun_computes_only_the_rest(
    tmp_path: Path,
    kill: Kill,
    monkeypatch: pytest.MonkeyPatch,
    reference_report: bytes,
) -> None:
    out = tmp_path / "r"
    kill("worker", 4)  # the training (submitted first) is lost; the calibration finishes
    result = _reproduce(out)
    assert_user_error(
        result,
        "1 job(s) killed with their worker process on all 3 attempts",
        ": 'figure-5.10: supervised (Table 5.1 (i), frozen)' (",
        "not run, as they need it: 1 job(s)",
        "a rerun computes only the missing ones",
    )
    # one line says it (the others are the progress: a line per finished job, stderr not being a terminal)
    assert len([ln for ln in result.stderr.splitlines() if ln.startswith("error")]) == 1, result.stderr
    assert not (out / "report.json").exists() and not (out / "README.md").exists()
    assert len(list((out / "cache").glob("*.npz"))) == 1
    monkeypatch.delenv(TEST_KILL_ENV)
    again = _reproduce(out)
    assert again.exit_code == 0, again.stderr
    assert "3 job(s): 2 computed, 1 from the cache" in again.stderr
    assert (out / "report.json").read_bytes() == reference_report
    assert json.loads(reference_report)["claims"]["1"]["seeds"] == [100, 101]


# ----------------------------------------------------------------------------- Ray
def _cli(
    *args: str | Path, env: dict[str, str | None] | None = None, timeout: float = 120.0
) -> tuple[int, str, str, float]:
    """The command in a subprocess (``env``: None removes a variable): exit code, stdout, stderr, wall time."""
    full = {**os.environ, "PYTHONPATH": str(REPO)}
    for k, v in (env or {}).items():
        if v is None:
            full.pop(k, None)
        else:
            full[k] = v
    t0 = time.monotonic()
    p = subprocess.run(
        [sys.executable, "-m", "nfgrip_cli", *map(str, args)],
        cwd=REPO,
        env=full,
        capture_output=True,
        timeout=timeout,
        text=True,
    )
    return p.returncode, p.stdout, p.stderr, time.monotonic() - t0


@needs_ray
@pytest.mark.parametrize("how", ["flag", "env"])
def test_an_unreachable_ray_address_is_refused_in_seconds(small: Path, tmp_path: Path, how: str) -> None:
    out = tmp_path / "runs.csv"
    # RAY_AUTH_MODE=disabled: Ray connects without a token (else it may refuse at once, for that reason)
    env: dict[str, str | None] = {"RAY_AUTH_MODE": "disabled"}
    args: list[str | Path] = ["sweep", small, "--out", out, "--executor", "ray"]
    if how == "flag":
        args += ["--ray-address", "127.0.0.1:1"]
        env["RAY_ADDRESS"] = None
    else:
        env["RAY_ADDRESS"] = "127.0.0.1:1"
    code, _, err, wall = _cli(*args, env=env, timeout=60)
    assert code == 2
    assert err.strip().splitlines() == ["error: cannot reach Ray at 127.0.0.1:1: Connection refused"]
    assert wall < 30 and not out.exists()


@needs_ray
@pytest.mark.slow
def test_an_address_that_is_not_ray_is_refused_within_bounds(small: Path, tmp_path: Path) -> None:
    with socket.create_server(("0.0.0.0", 0)) as server:  # accepts, never answers as Ray
        port = server.getsockname()[1]
        code, _, err, wall = _cli(
            "sweep", small, "--executor", "ray", "--ray-address", f"127.0.0.1:{port}",
            env={"RAY_AUTH_MODE": "disabled", "RAY_ADDRESS": None}, timeout=120,
        )  # fmt: skip
    assert code == 2, err
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith(f"error: cannot start or reach Ray at 127.0.0.1:{port}: "), err
    assert wall < 40


@needs_ray
@pytest.mark.slow
@pytest.mark.parametrize("target", ["worker", "parent"])
def test_ray_reruns_tasks_of_a_dead_worker_or_raylet(small: Path, tmp_path: Path, target: str) -> None:
    ref = tmp_path / "ref.csv"
    assert run("sweep", small, "--out", ref, "--jobs", "1").exit_code == 0
    marker = tmp_path / "killed"
    env: dict[str, str | None] = {TEST_KILL_ENV: f"{target}:1:{marker}", "RAY_ADDRESS": None}
    code, out, err, _ = _cli("sweep", small, "--executor", "ray", "--jobs", "2", env=env, timeout=300)
    assert code == 0, err
    assert kills(marker) == 1
    assert out == ref.read_text()  # Ray's messages about the death stay off standard output
