"""The on-line learners' default reward: minus the measured slip distance, a fixed reward on a failure."""

from __future__ import annotations

from typing import Any

import numpy as np

from ...errors import InputError
from ...fuzzy.defuzz import BoolArray
from ...fuzzy.membership import FloatArray
from ...plant.gripper import PlantState


class SlipReward:
    """``r = -(measured slip distance over the period, mm)`` each step; ``failure_reward`` on a failure.

    A :class:`~nfgrip_cli.sim.setup.Reward` that knows only what the chapter's system could know: the
    slip sensor's reading times the period, and a drop seen as the measured force falling to zero after
    contact; a crush is the operator's flag (the true crush stands in for it). Like
    :class:`~nfgrip_cli.learn.mdp.MdpReward` it exposes ``failed`` (``(B,)``, latched: afterwards the element
    earns 0) and ``restart(mask)`` (those elements grip anew).
    """

    def __init__(self, control_period_s: float, failure_reward: float = -10.0):
        if not control_period_s > 0:
            raise InputError(f"control_period_s must be > 0, got {control_period_s}")
        self.control_period_s = float(control_period_s)
        self.failure_reward = float(failure_reward)
        self.reset(1)

    @property
    def r_max(self) -> float:
        """The largest ``|r|`` of one step: the failure reward or a full-range slip reading (the slip
        sensor's 80 mm/s) over the period (:mod:`.divergence`)."""
        from .critic import NORMALISE

        return max(abs(self.failure_reward), NORMALISE["slip"][1] * self.control_period_s)

    def reset(self, batch: int) -> None:
        self.touched = np.zeros(batch, dtype=bool)
        self.failed = np.zeros(batch, dtype=bool)

    def restart(self, mask: BoolArray) -> None:
        """The elements in ``mask`` grip anew (no contact seen yet, not failed)."""
        self.touched = self.touched & ~mask
        self.failed = self.failed & ~mask

    def __call__(
        self, state: PlantState, voltage: FloatArray, next_state: PlantState, readings: Any, grip: Any
    ) -> FloatArray:
        if self.failed.shape == (1,):
            return self._one(readings, next_state)
        force = np.asarray(readings["force"], dtype=float)
        new = ~self.failed & ((self.touched & (force <= 0.0)) | np.asarray(next_state.crushed))
        r = np.where(new, self.failure_reward, -np.asarray(readings["slip"], dtype=float) * self.control_period_s)
        r = np.where(self.failed, 0.0, r)
        self.failed = self.failed | new
        self.touched = self.touched | (force > 0.0)
        return np.asarray(r)

    def _one(self, readings: Any, next_state: PlantState) -> FloatArray:
        """:meth:`__call__` of one learner (the same numbers)."""
        crushed = bool(next_state.crushed[0])
        return np.array([self._scalar(crushed, float(readings["slip"][0]), float(readings["force"][0]))])

    def scalar(self, next_state: PlantState, slip_mm_s: float, force_mn: float) -> float:
        """The reward of one learner from Python numbers (see :class:`~nfgrip_cli.sim.setup.Reward`)."""
        return self._scalar(bool(next_state.crushed), slip_mm_s, force_mn)

    def _scalar(self, crushed: bool, slip: float, force: float) -> float:
        failed, touched = bool(self.failed[0]), bool(self.touched[0])
        new = not failed and ((touched and force <= 0.0) or crushed)
        r = 0.0 if failed else self.failure_reward if new else -slip * self.control_period_s
        if new:  # the flags change rarely: new arrays only then
            self.failed = np.array([True])
        if not touched and force > 0.0:
            self.touched = np.array([True])
        return r
