"""Checkpoints of an on-line (GARIC) trial: save the learners after every interaction, resume later.

A checkpoint is one NumPy ``.npz`` archive (no pickles) holding

* the learners' state as named arrays (:func:`nfgrip_cli.learn.garic.state_arrays`: the actor's
  confidences and eligibility traces, the critic, the plant state carried between interactions);
* ``next_interaction``: the index (from 0) of the interaction the trial continues with;
* ``fingerprint``: :func:`training_fingerprint` of the configuration that wrote it (a checkpoint resumes
  only the same configuration);
* ``held_pattern``: ``H`` (held) or ``F`` (failed) per interaction so far, for the provenance of the whole
  trial.

Numpy only; the training spec arrives as plain data (``nfgrip_cli.build.training_dump``).
"""

from __future__ import annotations

import hashlib
import io
import json
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any

import numpy as np

from ...errors import InputError
from ..garic import state_arrays, state_from_arrays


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


def read_checkpoint(path: Path, model: Any, fingerprint: str) -> tuple[Any, int, str]:
    """(state for ``model``, next interaction, held pattern) from a checkpoint of the configuration with
    ``fingerprint``; :class:`InputError` (naming ``--resume``) for a missing, foreign or other file."""
    try:
        with np.load(path, allow_pickle=False) as z:
            arrays = {k: z[k] for k in z.files}
    except FileNotFoundError:
        raise InputError(f"--resume {path}: no such file") from None
    except (OSError, ValueError) as e:
        raise InputError(f"--resume {path}: not a checkpoint nfgrip wrote ({e})") from None
    if str(arrays.pop("fingerprint", "")) != fingerprint:
        raise InputError(f"--resume {path}: the checkpoint is of another configuration (files or options differ)")
    try:
        index = int(arrays.pop("next_interaction"))
        pattern = str(arrays.pop("held_pattern"))
    except KeyError as e:
        raise InputError(f"--resume {path}: not a checkpoint nfgrip wrote (no {e.args[0]})") from None
    return state_from_arrays(model, arrays), index, pattern
