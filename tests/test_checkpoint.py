"""Checkpoints read back by ``train --resume`` are trusted in nothing.

A real checkpoint (a one-interaction ``train --method reinforcement --checkpoint`` run) is tampered with
case by case: bad values, shapes and kinds, damaged archives, other files, archives that would inflate
far beyond their size. Every one is refused before any training with one line naming the file and what
is wrong, exit code 2, nothing written. Hypothesis then writes random bytes, damaged copies and random
valid-looking archives as the checkpoint: :func:`read_checkpoint` returns a valid state (for a damaged
copy: the very arrays written) or raises :class:`InputError`, never anything else.
"""

from __future__ import annotations

import io
import os
import zipfile
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from capped import run_capped
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp
from test_cli import make_runner

from nfgrip_cli.build import training_config
from nfgrip_cli.cli import app
from nfgrip_cli.errors import InputError
from nfgrip_cli.learn.online.checkpoint import MAX_CHECKPOINT_BYTES, read_checkpoint, state_arrays
from nfgrip_cli.learn.train import learner_of
from nfgrip_cli.specs.flags import TrainFlags, train_spec

runner = make_runner()
TRAIN = ["train", "--method", "reinforcement", "--init", "table-5.1-supervised", "--scenario", "sensor-failure"]
TRAIN += ["--seed", "2"]


@dataclass(frozen=True)
class Trial:
    path: Path
    """a checkpoint written by ``train --checkpoint`` after the first of the trial's interactions"""
    raw: bytes
    arrays: dict[str, np.ndarray]
    learner: Any
    fingerprint: str


@pytest.fixture(scope="module")
def trial(tmp_path_factory: pytest.TempPathFactory) -> Trial:
    d = tmp_path_factory.mktemp("checkpoint")
    path = d / "c.npz"
    r = runner.invoke(app, [*TRAIN, "--interactions", "1", "--out", str(d / "part.yaml"), "--checkpoint", str(path)])
    assert r.exit_code == 0, r.output
    with np.load(path) as z:
        arrays = {k: z[k] for k in z.files}
    flags = TrainFlags(method="reinforcement", init="table-5.1-supervised", scenario="sensor-failure", seed=2)
    cfg, _, _ = training_config(train_spec(flags))
    return Trial(path, path.read_bytes(), arrays, learner_of(cfg), str(arrays["fingerprint"]))


def npz(arrays: dict[str, Any], compression: int = zipfile.ZIP_STORED) -> bytes:
    """An .npz archive of ``arrays`` (as :func:`numpy.savez` writes them; objects allowed)."""
    buf = io.BytesIO()
    with zipfile.ZipFile(buf, "w", compression=compression) as zf:
        for k, v in arrays.items():
            with zf.open(f"{k}.npy", "w") as f:
                np.lib.format.write_array(f, np.asanyarray(v), allow_pickle=True)
    return buf.getvalue()


def spoilt(**changes: Callable[[np.ndarray], Any] | None) -> Callable[[Trial], bytes]:
    """The trial's checkpoint with ``changes``: name -> a new value from the old (None: left out)."""

    def make(t: Trial) -> bytes:
        arrays: dict[str, Any] = dict(t.arrays)
        for k, change in changes.items():
            if change is None:
                arrays.pop(k)
            else:
                arrays[k] = change(arrays[k])
        return npz(arrays)

    return make


def flipped(t: Trial) -> bytes:
    """One bit flipped in the data of the confidences."""
    at = t.raw.find(t.arrays["actor_w0"].tobytes()) + 8
    data = bytearray(t.raw)
    data[at] ^= 0x10
    return bytes(data)


def a_npy(t: Trial) -> bytes:
    buf = io.BytesIO()
    np.save(buf, t.arrays["actor_w0"])
    return buf.getvalue()


def twice(t: Trial) -> bytes:
    buf = io.BytesIO(npz(t.arrays))
    with pytest.warns(UserWarning, match="Duplicate name"), zipfile.ZipFile(buf, "a") as zf:
        zf.writestr("actor_w0.npy", zipfile.ZipFile(io.BytesIO(t.raw)).read("actor_w0.npy"))
    return buf.getvalue()


def huge_header(t: Trial) -> bytes:
    """A member whose header says 16 billion floats: 119 GiB if allocated."""
    buf = io.BytesIO()
    with zipfile.ZipFile(buf, "w") as zf:
        for k, v in t.arrays.items():
            with zf.open(f"{k}.npy", "w") as f:
                if k == "actor_trace0":
                    header = {"descr": "<f8", "fortran_order": False, "shape": (1, 20, 8 * 10**8)}
                    np.lib.format.write_array_header_1_0(f, header)
                    f.write(bytes(1000))
                else:
                    np.lib.format.write_array(f, v)
    return buf.getvalue()


def bomb(t: Trial) -> bytes:
    """80 MB of zeros deflated into 80 KB."""
    return npz({**t.arrays, "actor_trace0": np.zeros(10_000_000)}, zipfile.ZIP_DEFLATED)


W = "actor_w0 holds confidences outside [0, 1]"
NOT_NPZ = "not an .npz archive"
CASES: dict[str, tuple[Callable[[Trial], bytes], str]] = {
    "NaN confidences": (spoilt(actor_w0=lambda a: np.where(a > 0.3, np.nan, a)), W),
    "confidences of 5.0": (spoilt(actor_w0=lambda a: a * 5.0), W),
    "confidences of -3": (spoilt(actor_w0=lambda a: np.where(a > 0.3, -3.0, a)), W),
    "confidences off the simplex": (spoilt(actor_w0=lambda a: a * 0.5), "confidences do not sum to 1"),
    "string confidences": (spoilt(actor_w0=lambda a: a.astype(str)), "the trial needs floats of shape (1, 20, 8)"),
    "object confidences": (spoilt(actor_w0=lambda a: a.astype(object)), "actor_w0 holds object"),
    "a trace of another shape": (spoilt(actor_trace0=lambda a: a[:, :3]), "actor_trace0 is float64 of shape (1, 3, 8)"),
    "an infinite trace": (spoilt(actor_trace0=lambda a: a + np.inf), "actor_trace0 is not finite"),
    "a critic of another shape": (spoilt(critic_a=lambda a: a[:, :2]), "critic_a is float64 of shape (1, 2, 5)"),
    "a NaN critic": (spoilt(critic_c=lambda a: a * np.nan), "the critic is not finite"),
    "a NaN plant state": (spoilt(plant_x_mm=lambda a: a * np.nan), "the plant state (x_mm"),
    "an infinite plant state": (spoilt(plant_v_mm_s=lambda a: a + np.inf), "the plant state (x_mm"),
    "an infinite drop time": (
        spoilt(plant_dropped_at_s=lambda a: np.full_like(a, np.inf)),
        "drop or crush time is infinite",
    ),
    "a negative support": (spoilt(support_s=lambda a: a - 1.0), "support_s must be finite and >= 0"),
    "a re-grip without a drop": (spoilt(regrip=lambda a: ~a), "regrip does not say"),
    "float flags": (spoilt(diverged=lambda a: a.astype(float)), "diverged is float64"),
    "a missing plant field": (spoilt(plant_force_N=None), "no plant_force_N"),
    "a 5 MB held pattern": (spoilt(held_pattern=lambda a: np.array("H" * 5_000_000)), "5,000,000 letters"),
    "a held pattern not of H and F": (spoilt(held_pattern=lambda a: np.array("X")), "held pattern does not match"),
    "next_interaction -5": (spoilt(next_interaction=lambda a: np.array(-5)), "at interaction -5, outside"),
    "next_interaction beyond the trial": (spoilt(next_interaction=lambda a: np.array(3)), "at interaction 3, outside"),
    "next_interaction [1, 2]": (spoilt(next_interaction=lambda a: np.array([1, 2])), "next_interaction is int64 of"),
    "next_interaction 'abc'": (spoilt(next_interaction=lambda a: np.array("abc")), "next_interaction is <U3"),
    "next_interaction 1.0": (spoilt(next_interaction=lambda a: np.array(1.0)), "next_interaction is float64"),
    "no fingerprint": (spoilt(fingerprint=None), "no fingerprint"),
    "another configuration": (spoilt(fingerprint=lambda a: np.array("0" * 64)), "another configuration"),
    "another batch": (
        lambda t: npz({k: np.concatenate([v, v]) if v.ndim else v for k, v in t.arrays.items()}),
        "2 learner",
    ),
    "an array it never writes": (lambda t: npz({**t.arrays, "extra": np.zeros(3)}), "holds 'extra.npy'"),
    "an array twice": (twice, "holds actor_w0 twice"),
    "bzip2 members": (lambda t: npz(t.arrays, zipfile.ZIP_BZIP2), "compressed in a way nfgrip does not write"),
    "truncated": (lambda t: t.raw[: len(t.raw) // 2], NOT_NPZ),
    "its end cut off": (lambda t: t.raw[:-10], NOT_NPZ),
    "a bit flipped": (flipped, "damaged"),
    "a .npy": (a_npy, NOT_NPZ),
    "empty": (lambda t: b"", NOT_NPZ),
    "a header of 16 billion floats": (huge_header, "does not match its"),
    "a deflated 80 MB array": (bomb, f"more than the limit of {MAX_CHECKPOINT_BYTES:,} bytes"),
}


def assert_refused(r: Any, path: Path, what: str, out: Path) -> None:
    """Exit 2, one line on stderr naming ``--resume`` and the file, with ``what``; nothing written."""
    assert r.exit_code == 2, (r.exit_code, r.output, r.exception)
    assert isinstance(r.exception, SystemExit), repr(r.exception)
    line = r.stderr.strip()
    assert "\n" not in line and line.startswith(f"error: --resume {path}: "), line
    assert what in line, line
    assert not out.exists() and not out.with_name("again.npz").exists()


def resume(path: Path, out: Path) -> Any:
    again = out.with_name("again.npz")
    args = ["--interactions", "2", "--out", str(out), "--resume", str(path), "--checkpoint", str(again)]
    return runner.invoke(app, [*TRAIN, *args])


@pytest.mark.parametrize("case", list(CASES))
def test_a_spoilt_checkpoint_is_refused_before_any_training(case: str, trial: Trial, tmp_path: Path) -> None:
    make, what = CASES[case]
    path = tmp_path / "c.npz"
    data = make(trial)
    path.write_bytes(data)
    out = tmp_path / "out.yaml"
    assert_refused(resume(path, out), path, what, out)
    assert path.read_bytes() == data  # the checkpoint is left as it was


@pytest.mark.parametrize("case", ["a header of 16 billion floats", "a deflated 80 MB array"])
def test_an_archive_that_would_inflate_is_refused_in_bounded_memory(case: str, trial: Trial, tmp_path: Path) -> None:
    path = tmp_path / "c.npz"
    path.write_bytes(CASES[case][0](trial))
    out = tmp_path / "out.yaml"
    r = run_capped(*TRAIN, "--interactions", "2", "--out", out, "--resume", path)
    assert r.returncode == 2 and r.stderr.startswith(f"error: --resume {path}: "), r.stderr
    assert r.stderr.count("\n") == 1 and not out.exists()


def test_other_files_are_refused(trial: Trial, tmp_path: Path) -> None:
    out = tmp_path / "out.yaml"
    for path, what in ((tmp_path, "not a regular file"), (tmp_path / "no.npz", "no such file")):
        assert_refused(resume(path, out), path, what, out)
    fifo = tmp_path / "fifo.npz"
    os.mkfifo(fifo)  # no writer: opening it must not block (in a child process with a time limit)
    r = run_capped(*TRAIN, "--interactions", "2", "--out", out, "--resume", fifo)
    assert r.returncode == 2 and r.stderr == f"error: --resume {fifo}: not a regular file\n" and not out.exists()


def test_the_unspoilt_checkpoint_resumes(trial: Trial, tmp_path: Path) -> None:
    state, index, pattern = read_checkpoint(trial.path, trial.learner, trial.fingerprint, 2, batch=1)
    assert index == 1 and len(pattern) == 1 and state.batch == 1
    with pytest.raises(InputError, match="beyond|outside"):  # a trial of fewer interactions than already run
        read_checkpoint(trial.path, trial.learner, trial.fingerprint, 0, batch=1)


# --------------------------------------------------------------------------- fuzz: read_checkpoint
def assert_valid(state: Any, index: int, pattern: str, t: Trial) -> None:
    """What a resumed trial may rely on, checked apart from the reader's own code."""
    assert 0 <= index <= 2 and len(pattern) == index and set(pattern) <= {"H", "F", "U"}
    assert state.batch == 1
    mask = t.learner.model.mask
    for w, e in zip(state.actor.W, state.trace, strict=True):
        assert w.shape == e.shape == (1, *mask.shape) and w.dtype == e.dtype == np.float64
        assert np.isfinite(w).all() and (w >= 0).all() and (w <= 1).all() and (w[:, ~mask] == 0).all()
        assert np.allclose(w.sum(axis=-1)[:, mask.any(axis=-1)], 1.0)
        assert state.diverged[0] or np.isfinite(e).all()
    c = state.critic
    assert c.a.shape == t.arrays["critic_a"].shape and c.b.shape == t.arrays["critic_b"].shape
    assert state.diverged[0] or all(np.isfinite(x).all() for x in (c.a, c.b, c.c))
    if state.plant is not None:
        assert np.isfinite([state.plant.x_mm, state.plant.v_mm_s, state.plant.force_N]).all()
        assert np.isfinite(state.support_s).all() and (state.support_s >= 0).all()


def check_read(path: Path, t: Trial) -> dict[str, np.ndarray] | None:
    """``read_checkpoint`` of ``path``: the arrays of the state it returned, or None for an InputError."""
    try:
        state, index, pattern = read_checkpoint(path, t.learner, t.fingerprint, 2, batch=1)
    except InputError as e:
        assert str(e).startswith(f"--resume {path}: ") and "\n" not in str(e), str(e)
        return None
    assert_valid(state, index, pattern, t)
    return {**state_arrays(state), "next_interaction": np.array(index), "held_pattern": np.array(pattern)}


FUZZ = settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
DTYPES = st.sampled_from(["<f8", ">f8", "<f4", "<i8", "|u1", "|b1", "<U3"])


@FUZZ
@given(data=st.binary(max_size=3000) | st.binary(max_size=3000).map(lambda b: b"PK\x03\x04" + b))
def test_random_bytes_are_refused(data: bytes, trial: Trial, tmp_path: Path) -> None:
    path = tmp_path / "c.npz"
    path.write_bytes(data)
    assert check_read(path, trial) is None


@FUZZ
@given(flips=st.lists(st.integers(0, 10**9), min_size=1, max_size=3), cut=st.none() | st.integers(0, 10**9))
def test_a_damaged_copy_is_refused_or_read_as_written(
    flips: list[int], cut: int | None, trial: Trial, tmp_path: Path
) -> None:
    data = bytearray(trial.raw)
    for f in flips:
        data[f % len(data)] ^= 1 << (f // len(data) % 8)
    path = tmp_path / "c.npz"
    path.write_bytes(bytes(data if cut is None else data[: cut % len(data)]))
    got = check_read(path, trial)
    if got is not None:  # only the zip's unchecked bytes (times, local copies of sizes) changed
        want = {k: v for k, v in trial.arrays.items() if k != "fingerprint"}
        assert sorted(got) == sorted(want)
        for k, v in want.items():
            np.testing.assert_array_equal(got[k], v)


@st.composite
def valid_looking(draw: st.DrawFn, arrays: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
    """The checkpoint's arrays with a few replaced (random kind, shape, values), scaled or left out, and
    perhaps one more."""
    out = dict(arrays)
    for name in draw(st.lists(st.sampled_from(sorted(arrays)), unique=True, max_size=4)):
        how = draw(st.sampled_from(["drop", "random", "same shape", "scale"]))
        if how == "drop":
            out.pop(name)
        elif how == "scale":
            factor = draw(st.sampled_from([0.0, -1.0, 0.5, 2.0, 1e308, np.nan, np.inf]))
            with np.errstate(all="ignore"):
                out[name] = arrays[name] * factor if arrays[name].dtype.kind == "f" else arrays[name]
        else:
            shape = arrays[name].shape if how == "same shape" else draw(hnp.array_shapes(min_dims=0, max_side=3))
            out[name] = draw(hnp.arrays(draw(DTYPES), shape))
    if draw(st.booleans()):
        out[draw(st.sampled_from(["actor_w1", "held_run", "critic_d", "x"]))] = draw(hnp.arrays("<i8", (1,)))
    return out


@FUZZ
@given(data=st.data())
def test_a_valid_looking_archive_gives_a_valid_state_or_an_input_error(
    data: st.DataObject, trial: Trial, tmp_path: Path
) -> None:
    arrays = data.draw(valid_looking(trial.arrays))
    path = tmp_path / "c.npz"
    path.write_bytes(npz(arrays, data.draw(st.sampled_from([zipfile.ZIP_STORED, zipfile.ZIP_DEFLATED]))))
    check_read(path, trial)


@settings(max_examples=8, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(data=st.binary(max_size=500))
def test_random_bytes_through_the_command_line(data: bytes, trial: Trial, tmp_path: Path) -> None:
    path, out = tmp_path / "c.npz", tmp_path / "out.yaml"
    path.write_bytes(b"PK\x03\x04" + data)
    assert_refused(resume(path, out), path, "", out)
