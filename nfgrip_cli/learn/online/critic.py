r"""The action evaluation network (AEN, Figure 5.7; the limiter's, Figure 5.22): ``B`` critics side by side.

Inputs ``x``: loop signals clipped to their range and scaled to [0, 1] (:data:`NORMALISE`); ``H`` sigmoid
hidden units ``y_j = sig(sum_i a_ij x_i)`` and direct input–output weights: ``v = sum_i b_i x_i + sum_j c_j
y_j``. The update is the chapter's three formulas with the previous step's ``x`` and ``y``:
``a += beta1 r̂ y(1 - y) sgn(c) x``, ``b += beta2 r̂ x``, ``c += beta2 r̂ y``, with ``sgn(c)`` in {0, 1} as
printed (``chapter``) or ±1 (``garic``).
"""

from __future__ import annotations

import functools
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from ...fuzzy.defuzz import BoolArray
from ...fuzzy.membership import FloatArray

NORMALISE: dict[str, tuple[float, float]] = {
    "slip": (0.0, 80.0),
    "force": (0.0, 2500.0),
    "voltage": (-5.0, 5.0),
    "acceleration": (-20.0, 20.0),
    "acceleration_magnitude": (0.0, 20.0),
    "demand": (0.0, 20.0),
}
"""each critic input's physical range (mm/s, mN, V, m/s^2): the sensors' ranges, the motor's, the
accelerometer's (signed, or its magnitude |a|, or the planner's demand |a_d|)"""


@functools.cache
def _ranges(inputs: tuple[str, ...]) -> tuple[FloatArray, FloatArray, FloatArray]:
    """(lo, hi, hi - lo) of the critic's inputs, ``(n,)`` each."""
    lo = np.array([NORMALISE[n][0] for n in inputs])
    hi = np.array([NORMALISE[n][1] for n in inputs])
    return lo, hi, hi - lo


@dataclass(frozen=True)
class CriticRates:
    """What the critic's update reads."""

    beta1: Any
    """hidden-layer rate (a float, or one per critic ``(B,)``)"""
    beta2: Any
    """output-layer rate (a float, or one per critic ``(B,)``)"""
    chapter_sgn: bool
    """sgn(c) in {0, 1} (the chapter) rather than ±1 (GARIC)"""


@dataclass
class Critic:
    """``B`` action evaluation networks: ``v = b·x + c·sig(a^T x)``."""

    inputs: tuple[str, ...]
    a: FloatArray  # (B, n, H)
    b: FloatArray  # (B, n)
    c: FloatArray  # (B, H)

    @staticmethod
    def new(inputs: tuple[str, ...], hidden: int, init: float, rngs: Sequence[np.random.Generator]) -> Critic:
        """Weights uniform in ``[-init, init]``, learner ``b``'s from ``rngs[b]`` (a, then b, then c)."""
        unknown = [n for n in inputs if n not in NORMALISE]
        if unknown:
            raise ValueError(f"critic inputs without a range: {unknown}")
        n = len(inputs)
        draws = [g.uniform(-init, init, size=n * hidden + n + hidden) for g in rngs]
        w = np.stack(draws) if draws else np.zeros((0, n * hidden + n + hidden))
        return Critic(
            inputs,
            w[:, : n * hidden].reshape(-1, n, hidden).copy(),
            w[:, n * hidden : n * hidden + n].copy(),
            w[:, n * hidden + n :].copy(),
        )

    @property
    def hidden(self) -> int:
        return int(self.c.shape[1])

    def take(self, idx: Sequence[int] | np.ndarray) -> Critic:
        """The critics ``idx`` as a batch of their own (copies)."""
        return Critic(self.inputs, self.a[idx].copy(), self.b[idx].copy(), self.c[idx].copy())

    def features(self, columns: Mapping[str, FloatArray]) -> FloatArray:
        """The normalised inputs x ``(B, n)``, each in [0, 1], from each input's column ``(B,)``: the columns
        stacked, then clipped and normalised together."""
        lo, hi, span = _ranges(self.inputs)
        S = np.stack([columns[name] for name in self.inputs], axis=1)
        x: FloatArray = (np.minimum(np.maximum(S, lo), hi) - lo) / span
        return x

    def value(self, x: FloatArray) -> tuple[FloatArray, FloatArray]:
        """(v ``(B,)``, hidden outputs y ``(B, H)``); ``exp`` may overflow (the sigmoid is then 0): call it
        under ``np.errstate(over="ignore")``."""
        y = 1.0 / (1.0 + np.exp(-(x[:, :, None] * self.a).sum(axis=1)))
        return (self.b * x).sum(axis=-1) + (self.c * y).sum(axis=-1), y

    def dv_du(self, x: FloatArray, y: FloatArray, which: int) -> FloatArray:
        """d v / d (input ``which``, in its physical unit) ``(B,)``."""
        lo, hi = NORMALISE[self.inputs[which]]
        scale = 1.0 / (hi - lo)
        return (self.b[:, which] + (self.c * y * (1.0 - y) * self.a[:, which, :]).sum(axis=-1)) * scale

    def update(
        self, rhat: FloatArray, x_prev: FloatArray, y_prev: FloatArray, p: CriticRates, active: BoolArray
    ) -> None:
        """The chapter's three formulas with the previous step's x and y, where ``active``."""
        r = np.where(active, rhat, 0.0)
        sg = (self.c > 0.0).astype(float) if p.chapter_sgn else np.sign(self.c)
        hidden = (y_prev * (1.0 - y_prev) * sg)[:, None, :]
        # a rate may be one per critic (a decay counted from each learner's last failure)
        self.a = self.a + (p.beta1 * r)[:, None, None] * hidden * x_prev[:, :, None]
        self.b = self.b + (p.beta2 * r)[:, None] * x_prev
        self.c = self.c + (p.beta2 * r)[:, None] * y_prev
