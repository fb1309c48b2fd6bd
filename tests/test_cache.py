"""`nfgrip reproduce`'s cache: an entry is served only when it checks out against its job (key, kind,
seeds, arrays' names, dtypes, shapes and values, digest), bounded before anything is decompressed;
anything else is recomputed and replaced, never served and never a traceback. And the report folder's
outputs: checked before the work, written all or none."""

from __future__ import annotations

import io
import json
import os
import shutil
import time
import tracemalloc
import zipfile
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from nfgrip_cli.repro import cache as rc
from nfgrip_cli.repro.plan import Plan, build_plan, calibration_job, code_digest
from nfgrip_cli.specs import load_spec
from tests.test_cli import assert_user_error, run

ROOT = Path(__file__).resolve().parents[1]

EXPERIMENT = """\
kind: experiment
name: two
title: Two frozen controllers judged on two conditions
reproduces: Figure 5.10
claims: ["1"]
quote: "two frozen runs"
figure: "5.10"
seeds: 2
runs:
  - id: supervised
    label: supervised (frozen)
    method: frozen
    training: {training}
    init: table-5.1-supervised
    scenario: sensor-failure
    interactions: 2
  - id: other
    label: hybrid table (frozen)
    method: frozen
    training: {training}
    init: table-5.1-hybrid
    scenario: sensor-failure
    interactions: 2
conditions:
  - {{name: standard (no fault), scenario: standard, duration_s: 2.9}}  # ends before the 3 s push: settled
  - {{name: fault from the start, scenario: sensor-failure, fault_from_start: true, duration_s: 3.0}}
"""


class Clean:
    """One reproduce run of :data:`EXPERIMENT` (its folder, its plan, its report), shared by a module."""

    def __init__(self, base: Path):
        self.exp = base / "two.yaml"
        self.exp.write_text(EXPERIMENT.format(training=ROOT / "training" / "reinforcement-eligibility.yaml"))
        self.dir = base / "clean"
        r = _reproduce(self.exp, self.dir)
        assert r.exit_code == 0, r.output
        self.report = (self.dir / "report.json").read_bytes()
        self.plan: Plan = build_plan([load_spec(self.exp, expect="experiment")], quick=True, seeds=2)
        assert self.plan.calibration is not None
        self.jobs: dict[str, Any] = {
            **self.plan.train,
            **self.plan.judge,
            self.plan.calibration.key: self.plan.calibration,
        }
        assert sorted(p.name for p in (self.dir / "cache").iterdir()) == sorted(f"{k}.npz" for k in self.jobs)

    def key(self, kind: str, i: int = 0) -> str:
        jobs = {"train": self.plan.train, "judge": self.plan.judge}.get(kind)
        return list(jobs)[i] if jobs is not None else self.plan.calibration.key  # type: ignore[union-attr]

    def copy(self, to: Path) -> Path:
        shutil.copytree(self.dir, to, symlinks=True)
        return to


def _reproduce(exp: Path, out: Path) -> Any:
    return run("reproduce", exp, "--quick", "--seeds", "2", "--jobs", "1", "--out", out)


@pytest.fixture(scope="module")
def clean(tmp_path_factory: pytest.TempPathFactory) -> Clean:
    return Clean(tmp_path_factory.mktemp("cache"))


def _entry(d: Path, key: str) -> Path:
    return d / "cache" / f"{key}.npz"


def _load_raw(p: Path) -> tuple[dict[str, np.ndarray], dict[str, Any]]:
    with np.load(p, allow_pickle=False) as z:
        arrays = {k: z[k] for k in z.files if k != "__meta__"}
        record = json.loads(bytes(z["__meta__"]).decode())
    return arrays, record


def _save_raw(p: Path, arrays: dict[str, np.ndarray], record: Any, *, digest: bool = False) -> None:
    """An entry as a tamperer writes it (``digest``: with the digest of the new arrays, so only the
    other checks can find it out)."""
    if digest:
        record = dict(record, sha256=rc.arrays_digest(arrays))
    meta = np.frombuffer(json.dumps(record).encode(), dtype=np.uint8)
    buf = io.BytesIO()
    np.savez(buf, __meta__=meta, **arrays)
    p.unlink()
    p.write_bytes(buf.getvalue())


def _rerun_recomputes(clean: Clean, d: Path, damaged: int) -> None:
    r = _reproduce(clean.exp, d)
    assert r.exit_code == 0, r.output
    assert "Traceback" not in r.output
    assert f"{damaged} damaged cache entr" in r.stderr, r.stderr
    assert (d / "report.json").read_bytes() == clean.report
    for key, job in clean.jobs.items():  # every entry replaced by a good one
        assert rc.read_entry(d / "cache", job) is not None, key


# ----------------------------------------------------------------------------- through the command line
def test_swapped_judge_entries_are_recomputed(clean: Clean, tmp_path: Path) -> None:
    d = clean.copy(tmp_path / "r")
    a, b = _entry(d, clean.key("judge", 0)), _entry(d, clean.key("judge", 1))
    a_bytes = a.read_bytes()
    a.write_bytes(b.read_bytes())
    b.write_bytes(a_bytes)
    _rerun_recomputes(clean, d, 2)


@pytest.mark.slow  # its twin in test_a_damaged_entry_is_not_served is not
def test_zeroed_held_arrays_are_recomputed(clean: Clean, tmp_path: Path) -> None:
    d = clean.copy(tmp_path / "r")
    p = _entry(d, clean.key("judge", 0))
    arrays, record = _load_raw(p)
    _save_raw(p, {k: np.zeros_like(v) if k.endswith("_held") else v for k, v in arrays.items()}, record)
    _rerun_recomputes(clean, d, 1)


@pytest.mark.slow  # its twin in test_a_damaged_entry_is_not_served is not
def test_an_entry_for_other_seeds_is_recomputed(clean: Clean, tmp_path: Path) -> None:
    d = clean.copy(tmp_path / "r")
    p = _entry(d, clean.key("train", 0))
    arrays, record = _load_raw(p)
    record["meta"]["seeds"] = [7, 8]
    _save_raw(p, arrays, record, digest=True)
    _rerun_recomputes(clean, d, 1)


@pytest.mark.slow  # its twin in test_a_damaged_entry_is_not_served is not
def test_an_inflating_entry_is_refused_before_it_inflates(clean: Clean, tmp_path: Path) -> None:
    d = clean.copy(tmp_path / "r")
    p = _entry(d, clean.key("train", 0))
    _inflating(p, "w0.npy", 64 << 20)
    assert p.stat().st_size < 200_000
    _rerun_recomputes(clean, d, 1)


@pytest.mark.slow  # its twin in test_a_damaged_entry_is_not_served is not
def test_truncated_and_bit_flipped_entries_are_recomputed(clean: Clean, tmp_path: Path) -> None:
    d = clean.copy(tmp_path / "r")
    t = _entry(d, clean.key("train", 1))
    t.write_bytes(t.read_bytes()[: t.stat().st_size // 2])
    f = _entry(d, clean.key("judge", 0))
    data = bytearray(f.read_bytes())
    data[len(data) // 3] ^= 0x10
    f.write_bytes(bytes(data))
    _entry(d, clean.key("judge", 1)).write_bytes(_entry(d, clean.key("train", 0)).read_bytes())
    _rerun_recomputes(clean, d, 3)


def test_every_kind_of_damage_at_once_is_recomputed(clean: Clean, tmp_path: Path) -> None:
    d = clean.copy(tmp_path / "r")
    tr0, tr1, j0, j1 = (_entry(d, clean.key(kind, i)) for kind in ("train", "judge") for i in (0, 1))
    j1.write_bytes(b"")  # empty
    arrays, record = _load_raw(tr0)
    _save_raw(tr0, arrays | {"w0": np.full_like(arrays["w0"], np.nan)}, record, digest=True)  # NaN confidences
    arrays, record = _load_raw(tr1)
    _save_raw(tr1, arrays, list(record.items()))  # __meta__ a list
    j0.unlink()
    np.save(j0.with_suffix(".npy"), np.arange(3.0))  # a .npy under the entry's name
    j0.with_suffix(".npy").rename(j0)
    _rerun_recomputes(clean, d, 4)


def test_random_bytes_and_random_npz_under_entry_names_are_recomputed(clean: Clean, tmp_path: Path) -> None:
    d = clean.copy(tmp_path / "r")
    rng = np.random.default_rng(7)
    keys = [*clean.plan.train, *clean.plan.judge]  # (the calibration's would only cost time)
    for i, key in enumerate(keys):
        p = _entry(d, key)
        if i % 2:
            p.write_bytes(rng.bytes(int(rng.integers(0, 5000))))
        else:
            arrays, record = _load_raw(p)
            names = list(arrays)
            fake = {n: rng.random(arrays[n].shape).astype(arrays[n].dtype) for n in names}
            _save_raw(p, fake, record)
    _rerun_recomputes(clean, d, len(keys))


def test_a_link_in_the_cache_is_replaced_never_written_through(clean: Clean, tmp_path: Path) -> None:
    d = clean.copy(tmp_path / "r")
    victim = tmp_path / "victim.yaml"
    victim.write_bytes(clean.exp.read_bytes())
    p = _entry(d, clean.key("train", 0))
    p.unlink()
    p.symlink_to(victim)
    dangling = _entry(d, clean.key("judge", 0))
    dangling.unlink()
    dangling.symlink_to(tmp_path / "nowhere.npz")
    _rerun_recomputes(clean, d, 2)
    assert victim.read_bytes() == clean.exp.read_bytes()
    assert not p.is_symlink() and p.is_file() and not dangling.is_symlink()
    assert not (tmp_path / "nowhere.npz").exists()


def test_a_folder_at_an_entry_name_is_refused_before_any_work(clean: Clean, tmp_path: Path) -> None:
    d = clean.copy(tmp_path / "r")
    (d / "report.json").unlink()
    p = _entry(d, clean.key("judge", 0))
    p.unlink()
    p.mkdir()
    assert_user_error(_reproduce(clean.exp, d), f"{p}: is a folder, not a cache entry")
    assert not (d / "report.json").exists()


def test_the_report_may_not_overwrite_its_experiment_file(clean: Clean, tmp_path: Path) -> None:
    x = tmp_path / "x"
    x.mkdir()
    exp = x / "README.md"
    exp.write_bytes(clean.exp.read_bytes())
    assert_user_error(_reproduce(exp, x), f"--out {exp}: refusing to overwrite an input file")
    assert exp.read_bytes() == clean.exp.read_bytes() and sorted(x.iterdir()) == [exp]


@pytest.mark.parametrize("what", ["file", "dangling link"])
def test_a_file_or_a_dangling_link_at_the_cache_is_refused_before_any_work(
    clean: Clean, tmp_path: Path, what: str
) -> None:
    d = tmp_path / "r"
    d.mkdir()
    if what == "file":
        (d / "cache").write_text("x")
        message = f"{d / 'cache'}: exists and is not a folder"
    else:
        (d / "cache").symlink_to(tmp_path / "nowhere")
        message = f"{d / 'cache'}: is a symbolic link to {tmp_path / 'nowhere'}, which does not exist"
    t0 = time.perf_counter()
    assert_user_error(_reproduce(clean.exp, d), message)
    assert time.perf_counter() - t0 < 5.0
    assert sorted(p.name for p in d.iterdir()) == ["cache"] and not (tmp_path / "nowhere").exists()


def test_out_at_a_dangling_link_is_refused(clean: Clean, tmp_path: Path) -> None:
    d = tmp_path / "dangling"
    d.symlink_to(tmp_path / "nowhere")
    assert_user_error(_reproduce(clean.exp, d), f"--out {d}: is a symbolic link to {tmp_path / 'nowhere'}")
    assert not (tmp_path / "nowhere").exists()


def test_a_folder_at_a_figure_is_refused_before_any_work(clean: Clean, tmp_path: Path) -> None:
    d = tmp_path / "r"
    (d / "figure-5.10.png").mkdir(parents=True)
    assert_user_error(_reproduce(clean.exp, d), f"--out {d / 'figure-5.10.png'}: is a directory")
    assert not (d / "cache").exists() and not (d / "report.json").exists()


def test_a_read_only_cache_is_refused_before_any_work(
    clean: Clean, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    d = clean.copy(tmp_path / "r")
    (d / "report.json").unlink()
    damaged = _entry(d, clean.key("train", 0))
    damaged.write_bytes(b"")
    real_access = os.access
    ro = d / "cache"
    monkeypatch.setattr(os, "access", lambda p, m: False if Path(p) == ro else real_access(p, m))
    assert_user_error(_reproduce(clean.exp, d), f"{ro}: folder is not writable")
    assert damaged.read_bytes() == b"" and not (d / "report.json").exists()


def test_a_fifo_without_a_reader_at_the_readme_leaves_no_report_behind(clean: Clean, tmp_path: Path) -> None:
    d = clean.copy(tmp_path / "r")
    for name in ("README.md", "report.json", "figure-5.10.png"):
        (d / name).unlink()
    os.mkfifo(d / "README.md")
    assert_user_error(_reproduce(clean.exp, d), "is a named pipe with no reader")
    assert not (d / "report.json").exists() and not (d / "figure-5.10.png").exists()
    assert not [p for p in d.iterdir() if p.name.endswith(".tmp")]


# ----------------------------------------------------------------------------- sweep --plot
SWEEP = """\
kind: sweep
name: one
scenario: hold
controllers: [table-5.1-supervised]
parameters: [{path: object.mass_kg, values: [0.1]}]
metrics: [held, peak_force_mn]
"""


def test_sweep_plot_at_a_folder_is_refused_before_the_runs(tmp_path: Path) -> None:
    pytest.importorskip("matplotlib")
    f = tmp_path / "one.yaml"
    f.write_text(SWEEP)
    plots = tmp_path / "p"
    (plots / "held.png").mkdir(parents=True)
    out = tmp_path / "r.csv"
    assert_user_error(run("sweep", f, "--out", out, "--plot", plots, "--jobs", "1"), "held.png: is a directory")
    assert not out.exists()


def test_a_failed_sweep_plot_leaves_no_csv(tmp_path: Path) -> None:
    pytest.importorskip("matplotlib")
    f = tmp_path / "one.yaml"
    f.write_text(SWEEP)
    plots = tmp_path / "p"
    plots.mkdir()
    os.mkfifo(plots / "peak_force_mn.png")
    out = tmp_path / "r.csv"
    assert_user_error(run("sweep", f, "--out", out, "--plot", plots, "--jobs", "1"), "is a named pipe with no reader")
    assert not out.exists() and not (plots / "held.png").exists()
    assert not [p for p in [*tmp_path.iterdir(), *plots.iterdir()] if p.name.endswith(".tmp")]


# ----------------------------------------------------------------------------- load_cached itself
def _inflating(p: Path, member: str, nbytes: int) -> None:
    """Replace ``member`` of the entry at ``p`` by a deflated array of ``nbytes`` zeros (a zip bomb)."""
    header = io.BytesIO()
    np.lib.format.write_array_header_1_0(header, {"descr": "<f8", "fortran_order": False, "shape": (nbytes // 8,)})
    with zipfile.ZipFile(p) as z:
        others = {i.filename: z.read(i.filename) for i in z.infolist() if i.filename != member}
    buf = io.BytesIO()
    with zipfile.ZipFile(buf, "w") as z:
        for name, data in others.items():
            z.writestr(name, data)
        info = zipfile.ZipInfo(member)
        info.compress_type = zipfile.ZIP_DEFLATED
        with z.open(info, "w", force_zip64=True) as fh:
            fh.write(header.getvalue())
            chunk = bytes(1 << 20)
            for _ in range(nbytes >> 20):
                fh.write(chunk)
    p.write_bytes(buf.getvalue())


def test_the_inflating_entry_would_inflate_and_is_refused_without_allocating(clean: Clean, tmp_path: Path) -> None:
    d = clean.copy(tmp_path / "r")
    key = clean.key("train", 0)
    p = _entry(d, key)
    _inflating(p, "w0.npy", 64 << 20)
    with zipfile.ZipFile(p) as z:
        assert z.getinfo("w0.npy").file_size > 64 << 20  # what it would take
    tracemalloc.start()
    t0 = time.perf_counter()
    try:
        assert rc.load_cached(d / "cache", key, clean.jobs[key]) is None
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    assert peak < 4 << 20 and time.perf_counter() - t0 < 2.0


def _damaged(kind: str, clean: Clean, d: Path) -> str:
    """Damage one entry of ``d`` as ``kind`` says; the key whose entry it is."""
    tr, j = clean.key("train", 0), clean.key("judge", 0)
    p = _entry(d, j if kind in ("train-for-judge", "swapped", "zeroed-held") else tr)
    arrays, record = _load_raw(p)
    if kind == "truncated":
        p.write_bytes(p.read_bytes()[:-100])
    elif kind == "bit":
        data = bytearray(p.read_bytes())
        data[len(data) // 2] ^= 1
        p.write_bytes(bytes(data))
    elif kind == "npy":
        p.unlink()
        with open(p, "wb") as fh:
            np.save(fh, arrays["w0"])
    elif kind == "huge-header":
        h = io.BytesIO()
        np.lib.format.write_array_header_2_0(
            h, {"descr": "<f8", "fortran_order": False, "shape": (2, 20, 8), "x": "y" * 200_000}
        )
        buf = io.BytesIO()
        with zipfile.ZipFile(p) as z, zipfile.ZipFile(buf, "w") as out:
            for i in z.infolist():
                out.writestr(i.filename, h.getvalue() + arrays["w0"].tobytes() if i.filename == "w0.npy" else z.read(i))
        p.write_bytes(buf.getvalue())
    elif kind == "huge-shape":
        h = io.BytesIO()
        np.lib.format.write_array_header_1_0(h, {"descr": "<f8", "fortran_order": False, "shape": (10**12,)})
        buf = io.BytesIO()
        with zipfile.ZipFile(p) as z, zipfile.ZipFile(buf, "w") as out:
            for i in z.infolist():
                out.writestr(i.filename, h.getvalue() if i.filename == "w0.npy" else z.read(i))
        p.write_bytes(buf.getvalue())
    elif kind == "meta-list":
        _save_raw(p, arrays, [record])
    elif kind == "meta-missing":
        buf = io.BytesIO()
        np.savez(buf, **arrays)
        p.write_bytes(buf.getvalue())
    elif kind == "nan":
        _save_raw(p, arrays | {"held": np.full_like(arrays["held"], np.nan)}, record, digest=True)
    elif kind == "inf-failure-time":
        _save_raw(p, arrays | {"failed_at_s": np.full_like(arrays["failed_at_s"], np.inf)}, record, digest=True)
    elif kind == "confidence-2":
        _save_raw(p, arrays | {"w0": arrays["w0"] * 2 + 0.5}, record, digest=True)
    elif kind == "bool-2":
        m = arrays["m0"].copy()
        m.view(np.uint8)[0, 0, 0] = 2
        _save_raw(p, arrays | {"m0": m}, record, digest=True)
    elif kind == "train-for-judge":
        p.write_bytes(_entry(d, tr).read_bytes())
    elif kind == "swapped":
        p.write_bytes(_entry(d, clean.key("judge", 1)).read_bytes())
    elif kind == "zeroed-held":
        _save_raw(p, {k: np.zeros_like(v) if k.endswith("held") else v for k, v in arrays.items()}, record)
    elif kind == "seeds":
        record["meta"]["seeds"] = [7, 8]
        _save_raw(p, arrays, record, digest=True)
    elif kind == "extra-array":
        _save_raw(p, arrays | {"extra": np.zeros(3)}, record, digest=True)
    elif kind == "missing-array":
        _save_raw(p, {k: v for k, v in arrays.items() if k != "held"}, record, digest=True)
    elif kind == "wrong-dtype":
        _save_raw(p, arrays | {"held": arrays["held"].astype(np.float32)}, record, digest=True)
    elif kind == "longer-trace":
        _save_raw(p, arrays | {"trace0_t_s": np.zeros(10_000)}, record, digest=True)
    elif kind == "ragged-trace":
        _save_raw(p, arrays | {"trace0_t_s": arrays["trace0_t_s"][:-1]}, record, digest=True)
    elif kind == "compressed":
        buf = io.BytesIO()
        np.savez_compressed(buf, __meta__=np.frombuffer(json.dumps(record).encode(), np.uint8), **arrays)
        p.write_bytes(buf.getvalue())
    elif kind == "format":
        _save_raw(p, arrays, record | {"format": 0})
    elif kind == "kind":
        record["meta"]["kind"] = "judge"
        _save_raw(p, arrays, record)
    elif kind == "interactions-true":
        record["meta"]["interactions"] = True
        _save_raw(p, arrays, record)
    elif kind == "empty":
        p.write_bytes(b"")
    elif kind == "fifo":
        p.unlink()
        os.mkfifo(p)
    elif kind == "link":
        good = p.read_bytes()
        p.unlink()
        (d / "elsewhere.npz").write_bytes(good)
        p.symlink_to(d / "elsewhere.npz")
    else:
        raise AssertionError(kind)
    return j if kind in ("train-for-judge", "swapped", "zeroed-held") else tr


DAMAGE = [
    "truncated", "bit", "npy", "huge-header", "huge-shape", "meta-list", "meta-missing", "nan",
    "inf-failure-time", "confidence-2", "bool-2", "train-for-judge", "swapped", "zeroed-held", "seeds",
    "extra-array", "missing-array", "wrong-dtype", "longer-trace", "ragged-trace", "compressed", "format",
    "kind", "interactions-true", "empty", "fifo", "link",
]  # fmt: skip


@pytest.mark.parametrize("kind", DAMAGE)
def test_a_damaged_entry_is_not_served(clean: Clean, tmp_path: Path, kind: str) -> None:
    d = clean.copy(tmp_path / "r")
    key = _damaged(kind, clean, d)
    with pytest.raises(rc.DamagedEntry):
        rc.read_entry(d / "cache", clean.jobs[key])
    assert rc.load_cached(d / "cache", key, clean.jobs[key]) is None


def test_the_clean_entries_are_served_as_computed(clean: Clean) -> None:
    for key, job in clean.jobs.items():
        got = rc.load_cached(clean.dir / "cache", key, job)
        assert got is not None, key
        arrays, meta = got
        assert set(arrays) == set(rc.expected(job).arrays)
        assert meta["kind"] == rc.expected(job).kind and "sha256" not in meta and "key" not in meta


def test_the_full_calibration_has_a_bounded_expectation() -> None:
    exp = rc.expected(calibration_job(False, code_digest()))
    assert exp.arrays["points"].shape[0] > 100 and exp.arrays["ok"].shape == (5, exp.arrays["points"].shape[0])
    assert exp.max_file_bytes < 10 << 20


# ----------------------------------------------------------------------------- fuzz
@pytest.fixture(scope="module")
def fuzz_dir(clean: Clean, tmp_path_factory: pytest.TempPathFactory) -> Path:
    return tmp_path_factory.mktemp("fuzz") / "cache"


def _served_is_the_clean_one(clean: Clean, key: str, got: Any) -> None:
    """Nothing but the entry's own numbers may be served (a change of a byte the zip does not check,
    a file time, say, keeps them)."""
    if got is None:
        return
    good = rc.load_cached(clean.dir / "cache", key, clean.jobs[key])
    assert good is not None
    assert got[1] == good[1] and set(got[0]) == set(good[0])
    assert all(np.array_equal(got[0][n], good[0][n], equal_nan=True) for n in good[0])


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(data=st.data())
def test_fuzz_random_bytes_and_mutations(clean: Clean, fuzz_dir: Path, data: st.DataObject) -> None:
    key = data.draw(st.sampled_from(sorted(clean.jobs)))
    good = _entry(clean.dir, key).read_bytes()
    how = data.draw(st.sampled_from(["random", "mutate", "truncate", "splice"]))
    if how == "random":
        blob = data.draw(st.binary(max_size=4096))
    elif how == "truncate":
        blob = good[: data.draw(st.integers(0, len(good)))]
    elif how == "splice":
        other = _entry(clean.dir, data.draw(st.sampled_from(sorted(clean.jobs)))).read_bytes()
        cut = data.draw(st.integers(0, min(len(good), len(other))))
        blob = good[:cut] + other[cut:]
    else:
        b = bytearray(good)
        for _ in range(data.draw(st.integers(1, 8))):
            b[data.draw(st.integers(0, len(b) - 1))] = data.draw(st.integers(0, 255))
        blob = bytes(b)
    fuzz_dir.mkdir(parents=True, exist_ok=True)
    p = fuzz_dir / f"{key}.npz"
    p.write_bytes(blob)
    got = rc.load_cached(fuzz_dir, key, clean.jobs[key])
    if blob != good:
        _served_is_the_clean_one(clean, key, got)


_DTYPES = st.sampled_from(["<f8", "<f4", "|b1", "|u1", "<i8"])


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(data=st.data())
def test_fuzz_valid_looking_npz(clean: Clean, fuzz_dir: Path, data: st.DataObject) -> None:
    """Random ``.npz`` files with the entry's names (or some of them, or others), dtypes and shapes near
    the job's, random values, and the real record, a changed one or random JSON as ``__meta__``."""
    key = data.draw(st.sampled_from(sorted(clean.jobs)))
    arrays, record = _load_raw(_entry(clean.dir, key))
    names = data.draw(st.lists(st.sampled_from([*arrays, "extra", "w9"]), unique=True, max_size=len(arrays) + 2))
    fake = {}
    for n in names:
        real = arrays.get(n, np.zeros(3))
        dtype = data.draw(st.one_of(st.just(real.dtype.str), _DTYPES))
        shape = data.draw(st.one_of(st.just(real.shape), st.lists(st.integers(0, 5), max_size=3).map(tuple)))
        values = data.draw(st.sampled_from(["real", "zeros", "nan", "random"]))
        if values == "real" and real.shape == shape:
            with np.errstate(invalid="ignore"):
                a = real.astype(dtype)
        elif values == "nan" and np.dtype(dtype).kind == "f":
            a = np.full(shape, np.nan, dtype=dtype)
        elif values == "random":
            a = np.random.default_rng(data.draw(st.integers(0, 99))).random(shape).astype(dtype)
        else:
            a = np.zeros(shape, dtype=dtype)
        fake[n] = a
    json_values = st.recursive(
        st.none() | st.booleans() | st.integers() | st.floats() | st.text(max_size=5),
        lambda c: st.lists(c, max_size=3) | st.dictionaries(st.text(max_size=5), c, max_size=3),
        max_leaves=10,
    )
    which = data.draw(st.sampled_from(["real", "digest", "random", "changed", "none"]))
    buf = io.BytesIO()
    if which == "none":
        np.savez(buf, **fake)
    else:
        if which == "random":
            rec: Any = data.draw(json_values)
        else:
            rec = dict(record, sha256=rc.arrays_digest(fake)) if which == "digest" else dict(record)
            if which == "changed":
                field = data.draw(st.sampled_from(sorted(rec["meta"])))
                rec["meta"] = dict(rec["meta"], **{field: data.draw(json_values)})
        meta = np.frombuffer(json.dumps(rec).encode(), dtype=np.uint8)
        saver = data.draw(st.sampled_from([np.savez, np.savez_compressed]))
        saver(buf, __meta__=meta, **fake)
    fuzz_dir.mkdir(parents=True, exist_ok=True)
    (fuzz_dir / f"{key}.npz").write_bytes(buf.getvalue())
    got = rc.load_cached(fuzz_dir, key, clean.jobs[key])
    _served_is_the_clean_one(clean, key, got)
