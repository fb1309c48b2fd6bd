"""The learners' state as named arrays: what a checkpoint holds, for every learner on the loop."""

from __future__ import annotations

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
