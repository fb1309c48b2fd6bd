"""Output files: checked before the work, atomic for regular files, never a special file replaced.

Every command's outputs go through ``nfgrip_cli/io.py``; these tests drive it through the CLI.
"""

from __future__ import annotations

import os
import shutil
import stat
import subprocess
import sys
import tempfile
import threading
from pathlib import Path

import pytest
from test_cli import REPO, RULEBASES, assert_user_error, run

from nfgrip_cli.errors import InputError
from nfgrip_cli.io import check_destination, write_text

TABLE = ("table", "export", "table-5.5")


def _umask(mask: int) -> int:
    return os.umask(mask)


@pytest.fixture
def umask022():  # type: ignore[no-untyped-def]
    old = os.umask(0o022)
    yield
    os.umask(old)


# --------------------------------------------------------------------------- special files
def test_dev_full_is_reported_and_stays_a_device() -> None:
    if not os.path.exists("/dev/full"):
        pytest.skip("no /dev/full")
    r = run(*TABLE, "--out", "/dev/full")
    assert_user_error(r, "--out /dev/full: cannot write: No space left on device")
    assert "wrote" not in r.stderr
    assert stat.S_ISCHR(os.stat("/dev/full").st_mode)


def test_dev_null_is_written_through() -> None:
    r = run(*TABLE, "--out", "/dev/null")
    assert r.exit_code == 0, r.stderr
    assert stat.S_ISCHR(os.stat("/dev/null").st_mode)


def test_fifo_without_reader_is_refused_and_with_reader_gets_the_data(tmp_path: Path) -> None:
    fifo = tmp_path / "pipe"
    os.mkfifo(fifo)
    assert_user_error(run(*TABLE, "--out", fifo), "is a named pipe with no reader")
    got: list[bytes] = []

    def reader() -> None:
        with open(fifo, "rb") as fh:
            got.append(fh.read())

    t = threading.Thread(target=reader, daemon=True)
    t.start()
    for _ in range(200):  # wait until the reader has the pipe open
        r = run(*TABLE, "--out", fifo)
        if r.exit_code == 0:
            break
    t.join(10)
    assert r.exit_code == 0, r.stderr
    assert stat.S_ISFIFO(os.stat(fifo).st_mode)  # still a FIFO
    assert got and got[0].decode() == run(*TABLE).stdout


def test_dev_stdout_is_written_through_not_replaced() -> None:
    env = dict(os.environ, PYTHONPATH=str(REPO))
    r = subprocess.run(
        [sys.executable, "-m", "nfgrip_cli", *TABLE, "--out", "/dev/stdout"],
        capture_output=True,
        env=env,
        timeout=60,
        check=False,
    )
    assert r.returncode == 0, r.stderr
    assert b"| " in r.stdout
    assert os.path.islink("/dev/stdout") or not os.path.isfile("/dev/stdout")


def test_dash_is_standard_output(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.chdir(tmp_path)
    r = run(*TABLE, "--out", "-")
    assert r.exit_code == 0, r.stderr
    assert r.stdout == run(*TABLE).stdout
    assert not (tmp_path / "-").exists()
    assert_user_error(run("simulate", "-s", "hold", "--plot", "-"), "--plot -: name the format with the suffix")


def test_symlink_to_a_regular_file_replaces_the_target_and_keeps_the_link(tmp_path: Path) -> None:
    real = tmp_path / "real.md"
    real.write_text("old")
    link = tmp_path / "link.md"
    link.symlink_to(real)
    r = run(*TABLE, "--out", link)
    assert r.exit_code == 0, r.stderr
    assert link.is_symlink() and real.read_text() == run(*TABLE).stdout
    dangling = tmp_path / "dangling.md"
    dangling.symlink_to(tmp_path / "nowhere" / "x.md")
    assert_user_error(run(*TABLE, "--out", dangling), "is a symbolic link to", "which does not exist")


def test_symlink_to_an_input_is_refused(tmp_path: Path) -> None:
    rb = tmp_path / "rb.yaml"
    shutil.copy(RULEBASES / "table-5.5.yaml", rb)
    link = tmp_path / "out.md"
    link.symlink_to(rb)
    before = rb.read_bytes()
    assert_user_error(run("table", "export", rb, "--out", link), "refusing to overwrite an input file")
    assert rb.read_bytes() == before


# --------------------------------------------------------------------------- modes
@pytest.mark.parametrize(("mask", "mode"), [(0o022, 0o644), (0o077, 0o600), (0o002, 0o664)])
def test_new_files_follow_the_umask(tmp_path: Path, mask: int, mode: int) -> None:
    out = tmp_path / "t.md"
    old = os.umask(mask)
    try:
        r = run(*TABLE, "--out", out)
    finally:
        os.umask(old)
    assert r.exit_code == 0, r.stderr
    assert stat.S_IMODE(out.stat().st_mode) == mode


def test_a_replaced_file_keeps_its_mode(tmp_path: Path, umask022: None) -> None:
    out = tmp_path / "t.md"
    out.write_text("old")
    out.chmod(0o640)
    assert run(*TABLE, "--out", out).exit_code == 0
    assert stat.S_IMODE(out.stat().st_mode) == 0o640 and out.read_text() == run(*TABLE).stdout
    demo = tmp_path / "d.csv"
    demo.write_text("old")
    demo.chmod(0o644)
    r = run("data", "record", "--trials", "1", "--force", "--out", demo)
    assert r.exit_code == 0, r.stderr
    assert stat.S_IMODE(demo.stat().st_mode) == 0o644 and demo.read_text() != "old"


# --------------------------------------------------------------------------- checked before the work
def test_directory_as_out_is_refused_before_training(tmp_path: Path) -> None:
    d = tmp_path / "dir"
    d.mkdir()
    r = run("train", "--out", d)
    assert_user_error(r, f"--out {d}: is a directory")
    assert "recording" not in r.stderr  # refused before the demonstrations were recorded
    assert_user_error(run(*TABLE, "--out", d), "is a directory")
    assert_user_error(run("simulate", "-s", "hold", "--trace", d), f"--trace {d}: is a directory")


def test_missing_folder_is_refused(tmp_path: Path) -> None:
    out = tmp_path / "no" / "t.md"
    assert_user_error(run(*TABLE, "--out", out), "does not exist")
    assert_user_error(run("train", "--out", out), "does not exist")


def _nobody() -> None:  # pragma: no cover - runs in the child
    os.setgid(65534)
    os.setuid(65534)


def test_read_only_folder_is_refused_before_training() -> None:
    base = Path(tempfile.mkdtemp(prefix="nfgrip-ro-"))
    try:
        base.chmod(0o755)
        ro = base / "ro"
        ro.mkdir()
        ro.chmod(0o555)
        args = ["train", "--out", str(ro / "learned.yaml")]
        env = dict(os.environ, PYTHONPATH=str(REPO), HOME=str(base))
        if os.geteuid() == 0:  # root writes anywhere: run the check as an ordinary user
            try:
                r = subprocess.run(
                    [sys.executable, "-m", "nfgrip_cli", *args],
                    capture_output=True,
                    text=True,
                    env=env,
                    timeout=60,
                    preexec_fn=_nobody,
                    cwd=base,
                    check=False,
                )
            except PermissionError:
                pytest.skip("running as root and the interpreter is not usable by an unprivileged user")
            code, err = r.returncode, r.stderr
        else:
            res = run(*args)
            code, err = res.exit_code, res.stderr
        assert code == 2, err
        assert f"folder {ro} is not writable" in err and "Traceback" not in err
        assert "recording" not in err
        assert list(ro.iterdir()) == []
    finally:
        (base / "ro").chmod(0o755)
        shutil.rmtree(base)


def test_unwritable_folder_is_refused_before_any_work(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """The same check where the test runs as root (who may write anywhere): the folder reports no access."""
    import nfgrip_cli.io as io

    real_access = os.access
    monkeypatch.setattr(io.os, "access", lambda p, m: False if Path(p) == tmp_path else real_access(p, m))
    out = tmp_path / "learned.yaml"
    r = run("train", "--out", out)
    assert_user_error(r, f"--out {out}: folder {tmp_path} is not writable")
    assert "recording" not in r.stderr and not out.exists()


# --------------------------------------------------------------------------- exclusive creation
def test_second_writer_without_force_loses_the_race(tmp_path: Path) -> None:
    out = tmp_path / "learned.yaml"
    first = check_destination(out, "--out", force=False)
    second = check_destination(out, "--out", force=False)
    write_text(first, "first\n")
    with pytest.raises(InputError, match="created by someone else meanwhile"):
        write_text(second, "second\n")
    assert out.read_text() == "first\n"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["learned.yaml"]  # no temporary file left


def test_train_does_not_clobber_a_file_created_while_it_trained(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    import nfgrip_cli.learn.train as sup  # the training entry point calls the learner through this name

    demos = tmp_path / "d.csv"
    assert run("data", "record", "--trials", "2", "--out", demos).exit_code == 0
    out = tmp_path / "learned.yaml"
    original = sup.train_supervised

    def racing(*a, **k):  # type: ignore[no-untyped-def]
        out.write_text("the other run's result\n")
        return original(*a, **k)

    monkeypatch.setattr(sup, "train_supervised", racing)
    r = run("train", "--data", demos, "--out", out, "--max-epochs", "2")
    assert_user_error(r, "created by someone else meanwhile")
    assert out.read_text() == "the other run's result\n"


# --------------------------------------------------------------------------- plot formats
@pytest.mark.slow
@pytest.mark.parametrize(("suffix", "magic"), [(".png", b"\x89PNG"), (".svg", b"<?xml"), (".pdf", b"%PDF")])
def test_plot_writes_the_format_its_suffix_names(tmp_path: Path, suffix: str, magic: bytes) -> None:
    pytest.importorskip("matplotlib")
    out = tmp_path / f"p{suffix}"
    r = run("simulate", "-s", "hold", "--plot", out)
    assert r.exit_code == 0, r.stderr
    assert out.read_bytes().startswith(magic)


def test_plot_with_an_unknown_suffix_is_refused_before_simulating(tmp_path: Path) -> None:
    out = tmp_path / "p.jpg"
    assert_user_error(run("simulate", "-s", "hold", "--plot", out), "name the format with the suffix: .png, .svg, .pdf")
    assert not out.exists()


# --------------------------------------------------------------------------- paths the file system refuses
LONG = "a" * 5000  # longer than any file name the file system allows


@pytest.mark.parametrize(
    "args",
    [
        ("validate", LONG),
        ("eval", LONG, "-i", "x=1"),
        ("eval", "table-5.1-supervised", "--csv", LONG),
        ("simulate", "-s", LONG),
        ("table", "export", "table-5.5", "--out", LONG),
        ("train", "--data", LONG, "--out", "x.yaml"),
    ],
    ids=["validate", "eval", "eval-csv", "simulate", "table-out", "train-data"],
)
def test_a_name_too_long_is_a_user_error(tmp_path: Path, monkeypatch: pytest.MonkeyPatch, args: tuple) -> None:
    monkeypatch.chdir(tmp_path)
    r = run(*args)
    assert r.exit_code == 2, (r.stderr, r.exception)
    assert "Traceback" not in r.stderr and "too long" in r.stderr.lower()
    assert list(tmp_path.iterdir()) == []


def test_a_loop_of_symbolic_links_is_a_user_error(tmp_path: Path) -> None:
    a, b = tmp_path / "a", tmp_path / "b"
    a.symlink_to(b)
    b.symlink_to(a)
    assert_user_error(run(*TABLE, "--out", a), "Too many levels of symbolic links")
    assert a.is_symlink() and b.is_symlink()
