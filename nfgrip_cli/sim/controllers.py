"""Closed-loop controllers built from numeric networks (numpy only)."""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np

from ..errors import InputError
from ..fuzzy import FuzzyNetwork
from .rollout import Controller

SENSORS = ("slip", "force", "acceleration")


def network_controller(net: FuzzyNetwork, label: str = "rule base") -> Controller:
    """Voltage = the network's output on the measured signals named by its inputs.

    A batch of one takes the plain-Python scalar path (the fast one for a single rollout).
    """
    names = net.input_names
    bad = [n for n in names if n not in SENSORS]
    if bad:
        raise InputError(
            f"{label}: input(s) {', '.join(bad)} are not sensor signals; a gripper controller reads "
            f"{', '.join(SENSORS)}"
        )

    def control(readings: Mapping[str, np.ndarray]) -> np.ndarray:
        first = readings[names[0]]
        if first.shape[0] == 1:
            return np.array([net.evaluate(*(float(readings[n][0]) for n in names))])
        return net.forward(np.stack([readings[n] for n in names], axis=1))

    return control
