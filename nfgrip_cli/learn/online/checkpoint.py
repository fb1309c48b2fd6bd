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
from ...plant.gripper import PlantState, initial_state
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


def _checked(arrays: dict[str, np.ndarray], key: str, shape: tuple[int, ...], kind: str) -> np.ndarray:
    """``arrays[key]`` if it has ``shape`` and a dtype of ``kind`` (numpy's kind letters), as that kind."""
    a = np.asarray(arrays[key])
    if a.shape != shape or a.dtype.kind not in kind:
        raise InputError(f"checkpoint: {key} is {a.dtype} {a.shape}, the trial needs {kind!r}-kind {shape}")
    return a.astype({"b": bool, "i": np.int64}.get(kind[0], float))


def state_from_arrays(learner: OnlineLearner, arrays: dict[str, np.ndarray]) -> OnlineState:
    """The learners' state from :func:`state_arrays` for ``learner``, checked before use: every array's
    shape and kind against the rule base, the critic and the batch; the confidences finite, in [0, 1], zero
    outside each rule's listed consequents and summing to 1 over them; the traces and the critic finite for
    every learner that has not diverged (a diverged learner's critic may hold what made it diverge); the
    stop rule's counts >= 0, the plant's state finite (its drop and crush times aside) and its support >= 0.
    Anything else is an :class:`InputError`."""
    from .actor import BatchedActor

    try:
        B = int(np.asarray(arrays["actor_w0"]).shape[0]) if np.asarray(arrays["actor_w0"]).ndim else -1
        if B < 1:
            raise InputError("checkpoint: actor_w0 holds no learners")
        actor = BatchedActor(learner.model, B)
        diverged = _checked(arrays, "diverged", (B,), "b")
        alive = ~diverged
        trace = []
        for i, w0 in enumerate(actor.W):
            w = _checked(arrays, f"actor_w{i}", w0.shape, "f")
            mask = np.broadcast_to(actor.masks[i], w.shape)
            listed = mask.any(axis=-1)
            if not (np.isfinite(w).all() and (w >= 0).all() and (w <= 1).all() and (w[~mask] == 0).all()):
                raise InputError(f"checkpoint: actor_w{i} holds confidences outside [0, 1] or off the listed ones")
            if not np.allclose(w.sum(axis=-1)[listed], 1.0, rtol=0.0, atol=1e-9):
                raise InputError(f"checkpoint: actor_w{i} holds rules whose confidences do not sum to 1")
            actor.W[i] = w
            e = _checked(arrays, f"actor_trace{i}", w0.shape, "f")
            if not np.isfinite(e[alive]).all():
                raise InputError(f"checkpoint: actor_trace{i} is not finite for a learner that has not diverged")
            trace.append(e)
        n, H = len(learner.critic_inputs), learner.constants().hidden
        a = _checked(arrays, "critic_a", (B, n, H), "f")
        b = _checked(arrays, "critic_b", (B, n), "f")
        c = _checked(arrays, "critic_c", (B, H), "f")
        if not all(np.isfinite(x[alive]).all() for x in (a, b, c)):
            raise InputError("checkpoint: the critic is not finite for a learner that has not diverged")
        st = OnlineState(actor, Critic(learner.critic_inputs, a, b, c), trace, diverged=diverged)
        if "held_run" in arrays:
            st.held_run = _checked(arrays, "held_run", (B,), "iu")
            if (st.held_run < 0).any():
                raise InputError("checkpoint: held_run holds a negative count")
        if "regrip" in arrays:
            fresh = initial_state(B)
            st.plant = PlantState(
                *(
                    _checked(arrays, f"plant_{f}", (B,), np.asarray(getattr(fresh, f)).dtype.kind)
                    for f in PlantState.__slots__
                )
            )
            moving = [
                f for f in PlantState.__slots__ if getattr(fresh, f).dtype.kind == "f" and not f.endswith("_at_s")
            ]
            if not all(np.isfinite(getattr(st.plant, f)).all() for f in moving):
                raise InputError(f"checkpoint: the plant state ({', '.join(moving)}) is not finite")
            st.regrip = _checked(arrays, "regrip", (B,), "b")
            st.support_s = _checked(arrays, "support_s", (B,), "f")
            if not (np.isfinite(st.support_s).all() and (st.support_s >= 0).all()):
                raise InputError("checkpoint: support_s must be finite and >= 0")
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
    if index < 0 or len(pattern) != index or set(pattern) - {"H", "F"}:
        raise InputError(f"--resume {path}: its held pattern does not match its {index} interactions")
    return state_from_arrays(learner, arrays), index, pattern
