"""The cache of ``nfgrip reproduce``: a job's result stored under its key, served again only when it checks out.

An **entry** is ``DIR/cache/<key>.npz``, an uncompressed zip of ``.npy`` members: the payload's arrays by
name, and ``__meta__``, a JSON record of the entry's format, its key, the SHA-256 of its arrays and the
payload's metadata (among it the job's kind, ``train``, ``judge`` or ``calibration``, and its seeds).

Before an entry is served it is checked against the job that asks for it (:func:`expected`: the
arrays the job writes, their dtypes and shapes from its seeds, interactions, model blocks and
conditions), and nothing is decompressed or allocated beyond what the job implies:

* the file is a regular file (not a link, a FIFO or a folder) no larger than the job's arrays need;
* the zip directory lists exactly the job's members, each stored (not compressed), each no larger
  than its array needs; every ``.npy`` header (at most 10,000 bytes) gives the job's dtype and shape;
* the data: every member's CRC, the arrays' digest, the numbers where they must be finite (held and
  fault flags 0 or 1, confidences in [0, 1], counts whole; NaN only where it means something: the
  acceleration-phase slip of a condition without an acceleration phase, the failure time of an
  interaction without a failure), and the metadata: format, key, kind, seeds, method, interactions,
  conditions, exactly the fields the job writes.

An entry that does not check out (truncated, a flipped bit, another job's, a file of another kind, ...)
is not served: the job is recomputed and the entry replaced. The digest detects damage, not forgery.
Entries are written atomically (a temporary file, then a rename over the entry's name: a symbolic
link there is replaced by the entry, its target is never written).
"""

from __future__ import annotations

import contextlib
import hashlib
import io
import json
import math
import os
import stat
import struct
import zipfile
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numpy.lib import format as npy

from ..errors import InputError
from ..experiments.compare import TRACED_INTERACTIONS
from .jobs import CalibrationJob, JudgeJob, Payload, TrainJob, judge_meta

Job = TrainJob | JudgeJob | CalibrationJob

FORMAT = 1
"""the entry format this version writes and reads"""
META = "__meta__"
MAX_META_BYTES = 1 << 20
"""``__meta__``'s JSON"""
MAX_HEADER_BYTES = 10_000
"""a ``.npy`` header (numpy's own limit)"""
_MEMBER_OVERHEAD = 512
"""a zip member's local and central headers and extra fields, besides its name twice"""
TRACE_FIELDS = ("t_s", "slip_mm_s", "force_mn", "voltage_v", "failed")
"""the columns of a training's trace of one interaction: time ``(T,)``, then ``(seeds, T)`` each"""
JUDGED_FIELDS = ("held", "accel_slip_mm", "total_slip_mm", "path_error_m_s", "path_lag_m")
"""what a judging job records per condition and controller"""


class DamagedEntry(Exception):
    """A cache entry that does not check out; the message says why."""


@dataclass(frozen=True)
class ArraySpec:
    """What one array of an entry must be."""

    dtype: str
    """``np.dtype.str``: ``<f8`` or ``|b1``"""
    shape: tuple[int, ...]
    values: str = "any"
    """``any``, ``finite``, ``nonneg`` (finite, >= 0), ``nan-or-finite``, ``nan-or-nonneg``, ``binary``
    (0 or 1), ``unit`` (finite, in [0, 1]) or ``count`` (whole numbers in [0, ``hi``])"""
    hi: float = math.inf
    ragged: bool = False
    """the last dimension of any length up to ``shape[-1]`` (the others as ``shape``)"""

    @property
    def max_bytes(self) -> int:
        return math.prod(self.shape) * np.dtype(self.dtype).itemsize


@dataclass(frozen=True)
class Expected:
    """What the entry of a job must hold (:func:`expected`)."""

    key: str
    kind: str
    seeds: tuple[int, ...]
    arrays: dict[str, ArraySpec]
    meta: dict[str, Any]
    """metadata fields with the value they must have"""
    numbers: dict[str, tuple[str, int | None]] = field(default_factory=dict)
    """metadata fields that are numbers: (``int``, ``float`` (>= 0, NaN allowed)), and the list's
    length (None: one number)"""
    exact: dict[str, np.ndarray] = field(default_factory=dict)
    """arrays whose values the job determines beforehand (the calibration's design)"""
    groups: tuple[tuple[str, ...], ...] = ()
    """arrays that must have one length (a trace's columns)"""

    @property
    def max_file_bytes(self) -> int:
        members = [(f"{n}.npy", s.max_bytes) for n, s in self.arrays.items()] + [(f"{META}.npy", MAX_META_BYTES)]
        return 22 + sum(_MEMBER_OVERHEAD + 2 * len(n.encode()) + MAX_HEADER_BYTES + b for n, b in members)


def _blocks(model: Any) -> list[tuple[tuple[int, ...], tuple[int, ...]]]:
    return [(w.shape, m.shape) for w, m in zip(model.weight_blocks, model.mask_blocks, strict=True)]


def _model_arrays(prefix: str, model: Any, n: int) -> dict[str, ArraySpec]:
    out = {}
    for b, (ws, ms) in enumerate(_blocks(model)):
        out[f"{prefix}w{b}"] = ArraySpec("<f8", (n, *ws), "unit")
        out[f"{prefix}m{b}"] = ArraySpec("|b1", (n, *ms))
    return out


def _train_expected(job: TrainJob) -> Expected:
    S, n = len(job.seeds), job.interactions
    arrays = _model_arrays("", job.config.init, S)
    meta: dict[str, Any] = {"kind": "train", "method": job.method, "seeds": list(job.seeds), "interactions": n}
    numbers: dict[str, tuple[str, int | None]] = {"wall_s": ("float", None)}
    groups: list[tuple[str, ...]] = []
    if job.method == "supervised":
        numbers |= {"mse_v2": ("float", S), "epochs": ("int", S)}
    else:
        log = (n, S) if n else (0,)
        arrays |= {
            "held": ArraySpec("<f8", log, "binary"),
            "failed_at_s": ArraySpec("<f8", log, "nan-or-nonneg"),
            "failures": ArraySpec("<f8", log, "count"),
            "diverged": ArraySpec("<f8", (S,), "binary"),
        }
        if job.method == "limiter":
            c1 = job.upstream_start if job.upstream is not None else job.config.controller_1
            arrays |= _model_arrays("c1_", c1, S)
        else:
            steps = job.config.source.setup.n_control_steps  # type: ignore[union-attr]
            # the trial keeps the traces of the first interactions from the fault's on (a healthy phase's are not kept)
            healthy = int(getattr(job.config.source, "healthy", 0))
            traced = min(max(n - healthy, 0), TRACED_INTERACTIONS)
            for i in range(traced):
                names = tuple(f"trace{i}_{f}" for f in TRACE_FIELDS)
                arrays[names[0]] = ArraySpec("<f8", (steps,), "finite", ragged=True)
                arrays |= {a: ArraySpec("<f8", (S, steps), "finite", ragged=True) for a in names[1:-1]}
                arrays[names[-1]] = ArraySpec("<f8", (S, steps), "binary", ragged=True)
                groups.append(names)
            meta["traces"] = traced
    return Expected(job.key, "train", job.seeds, arrays, meta, numbers, groups=tuple(groups))


def _judge_expected(job: JudgeJob) -> Expected:
    S = len(job.seeds)
    arrays: dict[str, ArraySpec] = {}
    for i, _ in enumerate(job.conditions):
        for prefix, n in ((f"c{i}_", S), (f"p{i}_", 1)):
            arrays |= {
                prefix + "held": ArraySpec("<f8", (n,), "binary"),
                prefix + "accel_slip_mm": ArraySpec("<f8", (n,), "nan-or-nonneg"),
                prefix + "total_slip_mm": ArraySpec("<f8", (n,), "nonneg"),
                prefix + "path_error_m_s": ArraySpec("<f8", (n,), "nonneg"),
                prefix + "path_lag_m": ArraySpec("<f8", (n,), "finite"),
            }
        arrays[f"c{i}_faulty"] = ArraySpec("<f8", (1,), "binary")
    cells = sum(math.prod(ws) for ws, _ in _blocks(job.start))
    arrays["nonzero_rules"] = ArraySpec("<f8", (S,), "count", hi=cells)
    return Expected(job.key, "judge", job.seeds, arrays, judge_meta(job), {"wall_s": ("float", None)})


def _calibration_expected(job: CalibrationJob) -> Expected:
    from ..experiments.calibration import CONSTRAINTS, PARAMETERS, design, point_of

    centre = point_of(job.scenarios["standard"], PARAMETERS)
    points, _ = design(PARAMETERS, centre, job.levels, job.pairs)
    C, P = len(CONSTRAINTS), points.shape[0]
    arrays = {
        "centre": ArraySpec("<f8", centre.shape, "finite"),
        "points": ArraySpec("<f8", points.shape, "finite"),
        "ok": ArraySpec("<f8", (C, P), "binary"),
        "margin": ArraySpec("<f8", (C, P)),
    }
    meta = {"kind": "calibration", "seeds": [], "levels": job.levels, "pairs": job.pairs}
    numbers: dict[str, tuple[str, int | None]] = {"runs": ("int", None), "wall_s": ("float", None)}
    return Expected(job.key, "calibration", (), arrays, meta, numbers, {"centre": centre, "points": points})


def expected(job: Job) -> Expected:
    """What the entry of ``job`` must hold: its key, kind, seeds, arrays (dtype, shape, values) and metadata."""
    if isinstance(job, TrainJob):
        return _train_expected(job)
    if isinstance(job, JudgeJob):
        return _judge_expected(job)
    return _calibration_expected(job)


# ----------------------------------------------------------------------------- checking
def arrays_digest(arrays: Mapping[str, np.ndarray]) -> str:
    """SHA-256 over the arrays in name order: name, dtype, shape and bytes."""
    h = hashlib.sha256()
    for name in sorted(arrays):
        a = np.ascontiguousarray(arrays[name])
        h.update(f"{name}\0{a.dtype.str}\0{a.shape}\0".encode())
        h.update(a.tobytes())
    return h.hexdigest()


def _values_ok(a: np.ndarray, spec: ArraySpec) -> bool:
    if a.dtype == bool:
        return bool(np.all(a.view(np.uint8) <= 1))
    v, nan = spec.values, np.isnan(a)
    if v == "any":
        return True
    if v in ("nan-or-finite", "nan-or-nonneg"):
        a = a[~nan]
        v = v.removeprefix("nan-or-")
    elif nan.any():
        return False
    if not np.all(np.isfinite(a)):
        return False
    if v == "finite":
        return True
    if v == "nonneg":
        return bool(np.all(a >= 0))
    if v == "binary":
        return bool(np.all((a == 0) | (a == 1)))
    if v == "unit":
        return bool(np.all((a >= 0) & (a <= 1)))
    return bool(np.all((a >= 0) & (a <= spec.hi) & (a == np.floor(a))))  # count


def _same(a: Any, b: Any) -> bool:
    """Equal JSON values, types included (``true`` is not ``1``)."""
    if isinstance(b, list):
        return isinstance(a, list) and len(a) == len(b) and all(_same(x, y) for x, y in zip(a, b, strict=True))
    return type(a) is type(b) and a == b


def _number_ok(x: Any, kind: str) -> bool:
    if kind == "int":
        return type(x) is int and x >= 0
    return type(x) in (int, float) and (math.isnan(x) or (math.isfinite(x) and x >= 0))


def _check_meta(meta: Any, exp: Expected) -> None:
    if not isinstance(meta, dict):
        raise DamagedEntry("its metadata is not a record")
    if set(meta) != set(exp.meta) | set(exp.numbers):
        raise DamagedEntry("its metadata are not this job's")
    for name, want in exp.meta.items():
        if not _same(meta[name], want):
            raise DamagedEntry(f"its {name} is not this job's")
    for name, (kind, n) in exp.numbers.items():
        x = meta[name]
        ok = _number_ok(x, kind) if n is None else isinstance(x, list) and len(x) == n
        if not ok or (n is not None and not all(_number_ok(v, kind) for v in x)):
            raise DamagedEntry(f"its {name} is not valid")


def _fits(dtype: str, shape: tuple[int, ...], spec: ArraySpec) -> bool:
    if dtype != spec.dtype:
        return False
    if spec.ragged:
        return len(shape) == len(spec.shape) and shape[:-1] == spec.shape[:-1] and shape[-1] <= spec.shape[-1]
    return shape == spec.shape


def _npy(raw: bytes, spec: ArraySpec, name: str) -> np.ndarray:
    f = io.BytesIO(raw)
    version = npy.read_magic(f)
    if version == (1, 0):
        shape, fortran, dtype = npy.read_array_header_1_0(f, max_header_size=MAX_HEADER_BYTES)
    elif version == (2, 0):
        shape, fortran, dtype = npy.read_array_header_2_0(f, max_header_size=MAX_HEADER_BYTES)
    else:
        raise DamagedEntry(f"{name}: .npy version {version}")
    if fortran or not _fits(dtype.str, tuple(shape), spec):
        raise DamagedEntry(f"{name}: {dtype.str} {shape}, not {spec.dtype} {spec.shape}")
    body = raw[f.tell() :]
    if len(body) != math.prod(shape) * dtype.itemsize:
        raise DamagedEntry(f"{name}: {len(body)} bytes of data for shape {shape}")
    return np.frombuffer(body, dtype=dtype).reshape(shape).copy()


def _read_bounded(path: Path, limit: int) -> bytes | None:
    """The file's bytes (at most ``limit``), None if there is none; a link or a special file is damage."""
    try:
        st = os.lstat(path)
    except FileNotFoundError:
        return None
    if not stat.S_ISREG(st.st_mode):
        raise DamagedEntry("not a regular file")
    if st.st_size > limit:
        raise DamagedEntry(f"{st.st_size} bytes, more than this job's results take ({limit})")
    flags = os.O_RDONLY | getattr(os, "O_NOFOLLOW", 0) | getattr(os, "O_NONBLOCK", 0) | getattr(os, "O_CLOEXEC", 0)
    fd = os.open(path, flags)
    with os.fdopen(fd, "rb") as fh:
        if not stat.S_ISREG(os.fstat(fh.fileno()).st_mode):
            raise DamagedEntry("not a regular file")
        data = fh.read(limit + 1)
    if len(data) > limit:
        raise DamagedEntry(f"more than this job's results take ({limit} bytes)")
    return data


def _parse(data: bytes, exp: Expected) -> Payload:
    zf = zipfile.ZipFile(io.BytesIO(data))
    infos = zf.infolist()
    names = [i.filename for i in infos]
    want = {f"{n}.npy": n for n in exp.arrays} | {f"{META}.npy": META}
    if len(names) != len(set(names)) or set(names) != set(want):
        raise DamagedEntry("its arrays are not this job's")
    for info in infos:
        name = want[info.filename]
        limit = MAX_HEADER_BYTES + (MAX_META_BYTES if name == META else exp.arrays[name].max_bytes)
        if info.compress_type != zipfile.ZIP_STORED or info.flag_bits & 0x1:
            raise DamagedEntry(f"{name}: compressed or encrypted")
        if info.file_size > limit or info.compress_size != info.file_size:
            raise DamagedEntry(f"{name}: {info.file_size} bytes, more than it takes ({limit})")
    raw_meta = _npy(zf.read(f"{META}.npy"), ArraySpec("|u1", (MAX_META_BYTES,), ragged=True), META)
    record = json.loads(raw_meta.tobytes().decode("utf-8"))
    if not isinstance(record, dict) or set(record) != {"format", "key", "sha256", "meta"}:
        raise DamagedEntry("not an entry of this version")
    if not _same(record["format"], FORMAT):
        raise DamagedEntry(f"entry format {record['format']!r}, not {FORMAT}")
    if not _same(record["key"], exp.key):
        raise DamagedEntry("it is another job's entry")
    meta = record["meta"]
    _check_meta(meta, exp)
    arrays = {n: _npy(zf.read(f"{n}.npy"), spec, n) for n, spec in exp.arrays.items()}
    if not _same(record["sha256"], arrays_digest(arrays)):
        raise DamagedEntry("its arrays do not match their digest")
    check_arrays(arrays, exp)
    return arrays, meta


def check_arrays(arrays: Mapping[str, np.ndarray], exp: Expected) -> None:
    """The arrays' names, dtypes, shapes and values against the job's (raises :class:`DamagedEntry`)."""
    if set(arrays) != set(exp.arrays):
        raise DamagedEntry("its arrays are not this job's")
    for n, spec in exp.arrays.items():
        a = arrays[n]
        if not _fits(a.dtype.str, a.shape, spec):
            raise DamagedEntry(f"{n}: {a.dtype.str} {a.shape}, not {spec.dtype} {spec.shape}")
        if not _values_ok(a, spec):
            raise DamagedEntry(f"{n}: values out of range")
    for group in exp.groups:
        if len({arrays[n].shape[-1] for n in group}) > 1:
            raise DamagedEntry(f"{group[0]}: the columns of one trace differ in length")
    for n, want in exp.exact.items():
        if not np.array_equal(arrays[n], want):
            raise DamagedEntry(f"{n}: not this job's")


_PARSE_ERRORS = (
    zipfile.BadZipFile,
    zipfile.LargeZipFile,
    OSError,
    EOFError,
    ValueError,  # a bad .npy header, JSON, UTF-8
    KeyError,
    IndexError,
    TypeError,
    OverflowError,
    NotImplementedError,  # a compression method zipfile does not know
    RuntimeError,  # an encrypted member
    RecursionError,
    struct.error,
)


# ----------------------------------------------------------------------------- reading and writing
def cache_path(cache: Path, key: str) -> Path:
    return cache / f"{key}.npz"


def read_entry(cache: Path, job: Job) -> Payload | None:
    """The payload cached for ``job``; None if it has no entry; :class:`DamagedEntry` if it does not check out."""
    exp = expected(job)
    try:
        data = _read_bounded(cache_path(cache, job.key), exp.max_file_bytes)
        if data is None:
            return None
        return _parse(data, exp)
    except DamagedEntry:
        raise
    except _PARSE_ERRORS as e:
        raise DamagedEntry(f"unreadable ({type(e).__name__}: {str(e)[:100]})") from None


def load_cached(cache: Path, key: str, job: Job) -> Payload | None:
    """The payload cached for ``job`` (under ``key``, its key) if its entry checks out, else None: a job
    without an entry and a job whose entry is damaged are recomputed (and the entry replaced)."""
    if key != job.key:
        raise ValueError(f"key {key} is not the job's ({job.key})")
    try:
        return read_entry(cache, job)
    except DamagedEntry:
        return None


def store(cache: Path, key: str, payload: Payload) -> None:
    """Write the entry (atomically; a link or anything else at its name is replaced, never written through)."""
    from ..io import Destination, write_bytes

    arrays, meta = payload
    record = {"format": FORMAT, "key": key, "sha256": arrays_digest(arrays), "meta": meta}
    meta_bytes = np.frombuffer(json.dumps(record, sort_keys=True).encode(), dtype=np.uint8)
    buf = io.BytesIO()
    np.savez(buf, **({META: meta_bytes} | arrays))  # type: ignore[arg-type]
    cache.mkdir(parents=True, exist_ok=True)
    path = cache_path(cache, key)
    write_bytes(Destination(str(path), "cache entry", path, "replace"), buf.getvalue())


def present(cache: Path, keys: Iterable[str]) -> set[str]:
    """The keys that have something at their entry's name (to tell a damaged entry from a missing one)."""
    return {k for k in keys if os.path.lexists(cache_path(cache, k))}


def check_cache(cache: Path, keys: Iterable[str]) -> None:
    """Before any work: the cache can hold the entries of ``keys`` (a writable folder, or none yet in a
    writable folder; no folder at an entry's name). Raises :class:`InputError`."""
    if os.path.islink(cache) and not cache.exists():
        raise InputError(f"{cache}: is a symbolic link to {os.readlink(cache)}, which does not exist")
    if os.path.lexists(cache):
        if not cache.is_dir():
            raise InputError(f"{cache}: exists and is not a folder (the results' cache); move it away")
        if not os.access(cache, os.W_OK | os.X_OK):
            raise InputError(f"{cache}: folder is not writable (the results' cache)")
        for k in keys:
            p = cache_path(cache, k)
            with contextlib.suppress(FileNotFoundError):
                if stat.S_ISDIR(os.lstat(p).st_mode):  # a link or a file there is replaced, a folder is not
                    raise InputError(f"{p}: is a folder, not a cache entry; move it away")
    else:
        parent = cache.parent
        if parent.is_dir() and not os.access(parent, os.W_OK | os.X_OK):
            raise InputError(f"{cache}: folder {parent} is not writable")
