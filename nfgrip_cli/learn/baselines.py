"""Baselines on the interaction loop, to measure what a learner's parts add.

``critic-only``: GARIC with its actor frozen (eta 0): the SAM explores and the critic learns as in GARIC,
but the confidences never move, so whatever it holds after a failure it holds with the start's table.
Against it, GARIC's verdicts show what the actor's learning adds beyond exploration.
"""

from __future__ import annotations

from dataclasses import replace
from typing import Any

from .garic import Garic
from .online.loop import LoopConstants


class CriticOnly(Garic):
    """GARIC's learner with the actor's rate at 0."""

    def constants(self) -> LoopConstants:
        return replace(super().constants(), eta=0.0)


def critic_only(config: Any) -> CriticOnly:
    """The ``critic-only`` learner of a training configuration (GARIC's constants, the actor frozen)."""
    return CriticOnly(config.init, config.garic)
