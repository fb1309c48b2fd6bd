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
from ...plant.gripper import PlantState
from .critic import Critic
from .loop import OnlineLearner, OnlineState


def state_arrays(state: OnlineState) -> dict[str, np.ndarray]:
    """The learners' state as named arrays (a checkpoint's content; see :func:`state_from_arrays`)."""
    out: dict[str, np.ndarray] = {}
    for i, (w, e) in enumerate(zip(state.actor.W, state.trace, strict=True)):
        out[f"actor_w{i}"] = w
        out[f"actor_trace{i}"] = e
    out |= {"critic_a": state.critic.a, "critic_b": state.critic.b, "critic_c": state.critic.c}
    out["diverged"] = state.diverged
    if state.held_run is not None:
        out["held_run"] = state.held_run
    if state.plant is not None and state.regrip is not None and state.support_s is not None:
        for f in PlantState.__slots__:
            out[f"plant_{f}"] = np.asarray(getattr(state.plant, f))
        out["regrip"] = state.regrip
        out["support_s"] = state.support_s
    return out


def state_from_arrays(learner: OnlineLearner, arrays: dict[str, np.ndarray]) -> OnlineState:
    """The learners' state from :func:`state_arrays` for ``learner`` (shapes are checked)."""
    from .actor import BatchedActor

    try:
        blocks = len(BatchedActor(learner.model, 1).W)
        B = arrays["actor_w0"].shape[0]
        actor = BatchedActor(learner.model, B)
        for i in range(blocks):
            w = np.asarray(arrays[f"actor_w{i}"], dtype=float)
            if w.shape != actor.W[i].shape:
                raise InputError(f"checkpoint: confidences of shape {w.shape}, the rule base needs {actor.W[i].shape}")
            actor.W[i] = w
        trace = [np.asarray(arrays[f"actor_trace{i}"], dtype=float) for i in range(blocks)]
        a, b, c = (np.asarray(arrays[k], dtype=float) for k in ("critic_a", "critic_b", "critic_c"))
        critic = Critic(learner.critic_inputs, a, b, c)
        st = OnlineState(actor, critic, trace, diverged=np.asarray(arrays["diverged"], dtype=bool))
        if "held_run" in arrays:
            st.held_run = np.asarray(arrays["held_run"], dtype=np.int64)
        if "regrip" in arrays:
            st.plant = PlantState(*(np.asarray(arrays[f"plant_{f}"]) for f in PlantState.__slots__))
            st.regrip = np.asarray(arrays["regrip"], dtype=bool)
            st.support_s = np.asarray(arrays["support_s"], dtype=float)
    except KeyError as e:
        raise InputError(f"checkpoint: missing {e.args[0]!r}; not a checkpoint of this trial") from None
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


def read_checkpoint(path: Path, learner: OnlineLearner, fingerprint: str) -> tuple[OnlineState, int, str]:
    """(state for ``learner``, next interaction, held pattern) from a checkpoint of the configuration with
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
    return state_from_arrays(learner, arrays), index, pattern
