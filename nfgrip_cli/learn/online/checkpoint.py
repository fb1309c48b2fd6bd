"""Checkpoints of an on-line trial, for every learner on the loop: save the learners after every
interaction, resume later.

A checkpoint is one NumPy ``.npz`` archive (no pickles) holding

* the learners' state as named arrays (:func:`state_arrays`: the actor's confidences and eligibility
  traces, the critic, the stop rule's counts, the plant state carried between interactions);
* ``next_interaction``: the index (from 0) of the interaction the trial continues with;
* ``fingerprint``: :func:`training_fingerprint` of the configuration that wrote it (a checkpoint resumes
  only the same configuration);
* ``held_pattern``: ``H`` (held) or ``F`` (failed) per interaction so far, for the provenance of the whole
  trial.

A checkpoint read back (:func:`read_checkpoint`) is trusted in nothing: its size, its zip directory and
every array's ``.npy`` header (kind and shape against the trial, :func:`layout`) are checked before
anything is inflated, then every value (:func:`state_from_arrays`); a file that fails is refused with
what is wrong, never used.

Numpy only; the training spec arrives as plain data (``nfgrip_cli.build.training_dump``).
"""

from __future__ import annotations

import hashlib
import io
import json
import math
import os
import stat
import struct
import zipfile
import zlib
from collections.abc import Callable, Collection, Mapping
from pathlib import Path
from typing import Any

import numpy as np

from ...errors import InputError
from ...plant.gripper import PlantState, initial_state
from .critic import Critic
from .loop import MAX_INTERACTIONS, OnlineLearner, OnlineState


def state_arrays(state: OnlineState) -> dict[str, np.ndarray]:
    """The learners' state as named arrays (a checkpoint's content; see :func:`state_from_arrays`)."""
    out: dict[str, np.ndarray] = {}
    for i, (w, e) in enumerate(zip(state.actor.W, state.trace, strict=True)):
        out[f"actor_w{i}"] = w
        out[f"actor_trace{i}"] = e
    out |= {"critic_a": state.critic.a, "critic_b": state.critic.b, "critic_c": state.critic.c}
    out["diverged"] = state.diverged
    if state.diverged_at is not None:
        out["diverged_at"] = state.diverged_at
    if state.held_run is not None:
        out["held_run"] = state.held_run
    if state.since_failure is not None:
        out["since_failure"] = state.since_failure
    if state.plant is not None and state.regrip is not None and state.support_s is not None:
        for f in PlantState.__slots__:
            out[f"plant_{f}"] = np.asarray(getattr(state.plant, f))
        out["regrip"] = state.regrip
        out["support_s"] = state.support_s
    return out


MAX_CHECKPOINT_BYTES = 64 * 2**20
"""a checkpoint file, and the arrays it holds once read, at most (one learner of the largest rule base
holds about 2 MB)"""
_MAX_DIRECTORY_BYTES = 64 * 1024
"""the zip archive's central directory, at most (a checkpoint's few dozen entries take a few KB)"""
_KINDS = "biufU"
"""numpy dtype kinds a checkpoint may hold: flags, counts, numbers and text (no objects, no records)"""
SCALARS: dict[str, str] = {"next_interaction": "iu", "fingerprint": "U", "held_pattern": "U"}
"""the checkpoint's own 0-d arrays beside the learners' state, with their numpy kinds"""


def layout(learner: OnlineLearner, batch: int) -> dict[str, tuple[tuple[int, ...], str]]:
    """Every array :func:`state_arrays` writes for ``batch`` learners of ``learner``: name -> (shape, numpy
    kinds). ``diverged_at`` (once a learner has crossed the divergence bound), ``held_run`` (a stop rule),
    ``since_failure`` (a decay counted from the last failure) and the plant's arrays (``plant_*``, ``regrip``,
    ``support_s``, once an interaction has run) may be absent."""
    out: dict[str, tuple[tuple[int, ...], str]] = {}
    for i, net in enumerate(learner.model.blocks):
        shape = (batch, *net.weights.shape)
        out[f"actor_w{i}"] = out[f"actor_trace{i}"] = (shape, "f")
    n, H = len(learner.critic_inputs), learner.constants().hidden
    out |= {"critic_a": ((batch, n, H), "f"), "critic_b": ((batch, n), "f"), "critic_c": ((batch, H), "f")}
    out |= {"diverged": ((batch,), "b"), "diverged_at": ((batch,), "iu"), "held_run": ((batch,), "iu")}
    out |= {"since_failure": ((batch,), "iu")}
    fresh = initial_state(1)
    out |= {f"plant_{f}": ((batch,), np.asarray(getattr(fresh, f)).dtype.kind) for f in PlantState.__slots__}
    out |= {"regrip": ((batch,), "b"), "support_s": ((batch,), "f")}
    return out


class _Bad(Exception):
    """What is wrong with a checkpoint (the callers name the file)."""


def _checked(arrays: Mapping[str, np.ndarray], key: str, want: tuple[tuple[int, ...], str]) -> np.ndarray:
    """``arrays[key]`` if it has ``want``'s shape and a dtype of its kind (numpy's kind letters), as that kind."""
    a = np.asarray(arrays[key])
    _same(key, a.shape, a.dtype, want)
    return a.astype({"b": bool, "i": np.int64}.get(want[1][0], float))


def state_from_arrays(learner: OnlineLearner, arrays: Mapping[str, np.ndarray]) -> OnlineState:
    """The learners' state from :func:`state_arrays` for ``learner``, checked before use: every array's
    shape and kind against the rule base, the critic and the batch (:func:`layout`; no other array); the
    confidences finite, in [0, 1], zero outside each rule's listed consequents and summing to 1 over them;
    the traces and the critic finite for every learner that has not diverged (a diverged learner's critic
    may hold what made it diverge); the stop rule's counts >= 0, the plant's state finite (its drop and
    crush times finite or NaN), re-gripping the plants that dropped or crushed their object, and its
    support >= 0. Anything else is an :class:`InputError`."""
    try:
        return _state(learner, arrays)
    except _Bad as e:
        raise InputError(f"checkpoint: {e}") from None


def _state(learner: OnlineLearner, arrays: Mapping[str, np.ndarray]) -> OnlineState:
    from .actor import BatchedActor

    if "actor_w0" not in arrays:
        raise _Bad("no actor_w0; not a checkpoint of this trial")
    w0 = np.asarray(arrays["actor_w0"])
    B = int(w0.shape[0]) if w0.ndim else 0
    if B < 1:
        raise _Bad(f"actor_w0 is {w0.dtype} {w0.shape}: not the confidences of a batch of learners")
    lay = layout(learner, B)
    unknown = sorted(set(arrays) - set(lay))
    if unknown:
        raise _Bad(f"holds {unknown[0]!r}, not an array of this trial's checkpoint")
    plant = [k for k in lay if k.startswith(("plant_", "regrip", "support_s"))]  # all or none
    has_plant = any(k in arrays for k in plant)
    optional = ("held_run", "diverged_at", "since_failure")
    missing = [k for k in lay if k not in arrays and k not in optional and (has_plant or k not in plant)]
    if missing:
        raise _Bad(f"no {missing[0]}; not a checkpoint of this trial")
    actor = BatchedActor(learner.model, B)
    diverged = _checked(arrays, "diverged", lay["diverged"])
    alive = ~diverged
    trace = []
    for i in range(len(actor.W)):
        w = _checked(arrays, f"actor_w{i}", lay[f"actor_w{i}"])
        mask = np.broadcast_to(actor.masks[i], w.shape)
        listed = mask.any(axis=-1)
        if not (np.isfinite(w).all() and (w >= 0).all() and (w <= 1).all() and (w[~mask] == 0).all()):
            raise _Bad(f"actor_w{i} holds confidences outside [0, 1] or off the listed ones")
        if not np.allclose(w.sum(axis=-1)[listed], 1.0, rtol=0.0, atol=1e-9):
            raise _Bad(f"actor_w{i} holds rules whose confidences do not sum to 1")
        actor.W[i] = w
        e = _checked(arrays, f"actor_trace{i}", lay[f"actor_trace{i}"])
        if not np.isfinite(e[alive]).all():
            raise _Bad(f"actor_trace{i} is not finite for a learner that has not diverged")
        trace.append(e)
    a, b, c = (_checked(arrays, k, lay[k]) for k in ("critic_a", "critic_b", "critic_c"))
    if not all(np.isfinite(x[alive]).all() for x in (a, b, c)):
        raise _Bad("the critic is not finite for a learner that has not diverged")
    st = OnlineState(actor, Critic(learner.critic_inputs, a, b, c), trace, diverged=diverged)
    if "diverged_at" in arrays:
        st.diverged_at = _checked(arrays, "diverged_at", lay["diverged_at"])
        if (st.diverged_at < 0).any() or (st.diverged_at > MAX_INTERACTIONS).any():
            raise _Bad(f"diverged_at holds an interaction outside 0-{MAX_INTERACTIONS}")
    if "held_run" in arrays:
        st.held_run = _checked(arrays, "held_run", lay["held_run"])
        if (st.held_run < 0).any():
            raise _Bad("held_run holds a negative count")
    if "since_failure" in arrays:
        st.since_failure = _checked(arrays, "since_failure", lay["since_failure"])
        if (st.since_failure < 0).any():
            raise _Bad("since_failure holds a negative count")
    if has_plant:
        st.plant = PlantState(*(_checked(arrays, f"plant_{f}", lay[f"plant_{f}"]) for f in PlantState.__slots__))
        floats = [f for f in PlantState.__slots__ if lay[f"plant_{f}"][1] == "f"]
        moving = [f for f in floats if not f.endswith("_at_s")]
        if not all(np.isfinite(getattr(st.plant, f)).all() for f in moving):
            raise _Bad(f"the plant state ({', '.join(moving)}) is not finite")
        if np.isinf([getattr(st.plant, f) for f in floats if f.endswith("_at_s")]).any():
            raise _Bad("the plant's drop or crush time is infinite")
        st.regrip = _checked(arrays, "regrip", lay["regrip"])
        if not np.array_equal(st.regrip, st.plant.dropped | st.plant.crushed):
            raise _Bad("regrip does not say which plants dropped or crushed their object")
        st.support_s = _checked(arrays, "support_s", lay["support_s"])
        if not (np.isfinite(st.support_s).all() and (st.support_s >= 0).all()):
            raise _Bad("support_s must be finite and >= 0")
    return st


def training_fingerprint(spec: Mapping[str, Any], files: tuple[Path, ...]) -> str:
    """SHA-256 of what determines a trial: the training spec as plain data without its interaction count
    (``spec["reinforcement"]["interactions"]``), and the bytes of the files it reads."""
    dump = dict(spec)
    dump["reinforcement"] = dict(dump["reinforcement"])
    dump["reinforcement"].pop("interactions", None)
    h = hashlib.sha256(json.dumps(dump, sort_keys=True, default=str).encode())
    for f in files:
        h.update(Path(f).read_bytes())
    return h.hexdigest()


def checkpoint_bytes(state: Any, next_index: int, fingerprint: str, pattern: str) -> bytes:
    """The learner's state, the next interaction, the configuration's fingerprint and the held pattern (.npz)."""
    buf = io.BytesIO()
    arrays = {
        **state_arrays(state),
        "next_interaction": np.array(next_index),
        "fingerprint": np.array(fingerprint),
        "held_pattern": np.array(pattern),
    }
    np.savez(buf, **arrays)  # type: ignore[arg-type]
    return buf.getvalue()


def checkpoint_saver(write: Callable[[bytes], None], fingerprint: str, pattern: str = "") -> Callable[[Any, Any], None]:
    """An ``on_interaction(log, state)`` callback that appends the interaction's ``H``/``F`` to ``pattern``
    (the pattern of the interactions before, for a resumed trial) and passes the checkpoint to ``write``."""
    held = [pattern]

    def save(log: Any, state: Any) -> None:
        held[0] += "H" if log.held[0] else "F"
        write(checkpoint_bytes(state, log.index + 1, fingerprint, held[0]))

    return save


def read_checkpoint(
    path: Path,
    learner: OnlineLearner,
    fingerprint: str,
    interactions: int | None = None,
    batch: int | None = None,
) -> tuple[OnlineState, int, str]:
    """(state for ``learner``, next interaction, held pattern) from a checkpoint of the configuration with
    ``fingerprint``, for a trial of ``interactions`` interactions and ``batch`` learners when given.

    Nothing is inflated before its size is known to be right: the file is a regular file of at most
    :data:`MAX_CHECKPOINT_BYTES`, a zip archive (stored or deflated members, a small directory) of ``.npy``
    arrays with the names of :func:`layout` (and :data:`SCALARS`), each of a plain kind, of the shape the
    trial needs (its held pattern no longer than the trial), at most :data:`MAX_CHECKPOINT_BYTES` in all;
    then every value (:func:`state_from_arrays`), the next interaction in ``[0, interactions]`` and the
    held pattern, one ``H``/``F`` per interaction run. Anything else, a missing, foreign or damaged file
    included, is an :class:`InputError` naming ``--resume`` and the file."""
    try:
        return _read(path, learner, fingerprint, MAX_INTERACTIONS if interactions is None else interactions, batch)
    except FileNotFoundError:
        raise InputError(f"--resume {path}: no such file") from None
    except _Bad as e:
        raise InputError(f"--resume {path}: {e}") from None
    except OSError as e:
        raise InputError(f"--resume {path}: {e.strerror or e}") from None


def _read(
    path: Path, learner: OnlineLearner, fingerprint: str, interactions: int, batch: int | None
) -> tuple[OnlineState, int, str]:
    names = set(layout(learner, 1)) | set(SCALARS)

    def check(heads: dict[str, tuple[tuple[int, ...], np.dtype[Any]]]) -> None:
        for k, kinds in SCALARS.items():
            if k not in heads:
                raise _Bad(f"no {k}; not a checkpoint nfgrip wrote")
            _same(k, *heads[k], ((), kinds))
        letters = heads["held_pattern"][1].itemsize // 4
        if letters > max(interactions, 1):  # "" is written as <U1
            trial = f"the trial of {interactions:,} interactions"
            raise _Bad(f"its held pattern of {letters:,} letters is longer than {trial}")
        shape = heads["actor_w0"][0] if "actor_w0" in heads else ()
        learners = int(shape[0]) if shape else 0
        if batch is not None and learners != batch:
            raise _Bad(f"actor_w0 holds {learners} learner(s), the trial runs {batch}")
        lay = layout(learner, max(learners, 1))
        for k, (shape, dtype) in heads.items():
            if k not in SCALARS:
                _same(k, shape, dtype, lay[k])

    arrays = load_npz(path, names, check)
    if str(arrays.pop("fingerprint")) != fingerprint:
        raise _Bad("the checkpoint is of another configuration (files or options differ)")
    index = int(arrays.pop("next_interaction"))
    pattern = str(arrays.pop("held_pattern"))
    if not 0 <= index <= interactions:
        raise _Bad(f"the checkpoint is at interaction {index}, outside the trial's 0-{interactions}")
    if len(pattern) != index or set(pattern) - {"H", "F"}:
        raise _Bad(f"its held pattern does not match its {index} interactions")
    return _state(learner, arrays), index, pattern


_KIND_NAMES = {"b": "flags", "iu": "integers", "f": "floats", "U": "text"}


def _same(key: str, shape: tuple[int, ...], dtype: np.dtype[Any], want: tuple[tuple[int, ...], str]) -> None:
    """Refuse ``key`` unless its ``shape`` and ``dtype``'s kind are what ``want`` = (shape, kinds) says."""
    if shape != want[0] or dtype.kind not in want[1]:
        need = _KIND_NAMES.get(want[1], want[1])
        raise _Bad(f"{key} is {dtype} of shape {shape}, the trial needs {need} of shape {want[0]}")


Headers = dict[str, tuple[tuple[int, ...], "np.dtype[Any]"]]


def load_npz(path: Path, names: Collection[str], check: Callable[[Headers], None]) -> dict[str, np.ndarray]:
    """The arrays of the ``.npz`` archive at ``path``, sized before anything is inflated: a regular file of at
    most :data:`MAX_CHECKPOINT_BYTES`, its zip directory at most 64 KiB, every member a stored or deflated
    ``NAME.npy`` with ``NAME`` in ``names`` (once), whose ``.npy`` header (format 1.0 or 2.0) gives a dtype of
    a kind in ``biufU`` and a shape that make the member's size, at most :data:`MAX_CHECKPOINT_BYTES` in all;
    ``check(headers)`` (name -> (shape, dtype)) may refuse the file (raising ``_Bad``) before the data is
    read. A damaged file (a bad CRC, a truncated member) is refused too."""
    fd = os.open(path, os.O_RDONLY | getattr(os, "O_NONBLOCK", 0))  # a FIFO must not block
    st = os.fstat(fd)
    if not stat.S_ISREG(st.st_mode):
        os.close(fd)
        raise _Bad("not a regular file")
    with os.fdopen(fd, "rb") as fh:
        if st.st_size > MAX_CHECKPOINT_BYTES:
            raise _Bad(f"{st.st_size:,} bytes, above the limit of {MAX_CHECKPOINT_BYTES:,} for a checkpoint")
        try:
            _check_directory(fh, st.st_size)
            with zipfile.ZipFile(fh) as zf:
                members = _members(zf, names)
                heads: Headers = {}
                for key, info in members.items():
                    with zf.open(info) as f:
                        heads[key] = _npy_header(f, key, info.file_size)
                check(heads)
                out = {}
                for key, info in members.items():
                    with zf.open(info) as f:
                        out[key] = np.lib.format.read_array(f, allow_pickle=False)  # to its end: CRC checked
                return out
        except (zipfile.BadZipFile, zlib.error, EOFError, OSError, ValueError, struct.error, RuntimeError) as e:
            raise _Bad(f"not a checkpoint nfgrip wrote, or a damaged one ({str(e)[:200]})") from None


def _check_directory(fh: Any, size: int) -> None:
    """The zip archive's end record as :mod:`zipfile` finds it: there, not zip64, with a directory of at most
    :data:`_MAX_DIRECTORY_BYTES` (so that reading it is bounded)."""
    n = min(size, 22 + 0xFFFF + 20)
    fh.seek(size - n)
    tail = fh.read(n)
    at = n - 22 if tail[-22:-18] == b"PK\x05\x06" and tail[-2:] == b"\0\0" else tail.rfind(b"PK\x05\x06")
    if at < 0 or n - at < 22:
        raise _Bad("not an .npz archive (no zip directory), not a checkpoint nfgrip wrote")
    if at >= 20 and tail[at - 20 : at - 16] == b"PK\x06\x07":
        raise _Bad("a zip64 archive, not a checkpoint nfgrip wrote")
    directory = int.from_bytes(tail[at + 12 : at + 16], "little")
    if directory > _MAX_DIRECTORY_BYTES:
        raise _Bad(f"its zip directory of {directory:,} bytes is above the limit of {_MAX_DIRECTORY_BYTES:,}")


def _members(zf: zipfile.ZipFile, names: Collection[str]) -> dict[str, zipfile.ZipInfo]:
    out: dict[str, zipfile.ZipInfo] = {}
    total = 0
    for info in zf.infolist():
        key = info.filename.removesuffix(".npy")
        if not info.filename.endswith(".npy") or key not in names:
            raise _Bad(f"holds {info.filename[:80]!r}, not an array of this trial's checkpoint")
        if key in out:
            raise _Bad(f"holds {key} twice")
        if info.compress_type not in (zipfile.ZIP_STORED, zipfile.ZIP_DEFLATED) or info.flag_bits & 0x1:
            raise _Bad(f"{key} is encrypted or compressed in a way nfgrip does not write")
        total += info.file_size
        if total > MAX_CHECKPOINT_BYTES:
            raise _Bad(f"its arrays take more than the limit of {MAX_CHECKPOINT_BYTES:,} bytes")
        out[key] = info
    return out


def _npy_header(f: Any, key: str, size: int) -> tuple[tuple[int, ...], np.dtype[Any]]:
    """(shape, dtype) of the ``.npy`` member ``f`` of ``size`` bytes, read from its header alone."""
    fmt = np.lib.format
    version = fmt.read_magic(f)
    if version == (1, 0):
        shape, _, dtype = fmt.read_array_header_1_0(f)
    elif version == (2, 0):
        shape, _, dtype = fmt.read_array_header_2_0(f)
    else:
        raise _Bad(f"{key} is in .npy format {version}, which nfgrip does not write")
    if dtype.kind not in _KINDS:
        raise _Bad(f"{key} holds {dtype}, not flags, numbers or text")
    if f.tell() + math.prod(shape) * dtype.itemsize != size:
        raise _Bad(f"{key}'s header ({dtype} {shape}) does not match its {size:,} bytes")
    return tuple(shape), dtype
