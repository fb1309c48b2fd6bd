"""Rendering of on-line training: the per-interaction log as CSV.

The data is :class:`~nfgrip_cli.learn.online.loop.InteractionLog`.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np

from ..learn.online.loop import InteractionLog
from ..tabular import fmt_float, to_csv

LOG_COLUMNS = (
    "interaction",
    "held",
    "failures",
    "first_failure [s]",
    "slip [mm]",
    "return",
    "mean_rhat",
    "max_abs_rhat",
    "largest_change",
    "diverged",
    "largest rule changes",
)


def _blocks(model: Any) -> list[Any]:
    return [model.a, model.b] if hasattr(model, "a") and hasattr(model, "b") else [model]


def rule_changes(before: Sequence[np.ndarray], after: Sequence[np.ndarray], model: Any, top: int = 3) -> str:
    """The ``top`` largest confidence changes, e.g. ``slip Z, force L: NVS -0.52``."""
    items = []
    for w0, w1, net in zip(before, after, _blocks(model), strict=True):
        labels = net.cell_labels()
        d = w1 - w0
        for c, k in np.argwhere(np.abs(d) > 1e-12):
            cell = ", ".join(f"{n} {v}" for n, v in zip(net.input_names, labels[c], strict=True))
            items.append((abs(float(d[c, k])), f"{cell}: {net.output_names[k]} {float(d[c, k]):+.2f}"))
    items.sort(key=lambda t: -t[0])
    return "; ".join(text for _, text in items[:top])


class InteractionLogRows:
    """The rows of :func:`interaction_log_csv` built one interaction at a time, as a trial runs (an
    ``on_interaction`` callback): only the last confidences are kept, not every interaction's."""

    def __init__(self, initial: Any, learner: int = 0):
        self.initial, self.learner = initial, learner
        self.before = [np.asarray(b.weights) for b in _blocks(initial)]
        self.rows: list[list[Any]] = []

    def add(self, log: InteractionLog) -> None:
        """Add the row of ``log`` (with its confidences: the rule changes are from the row before)."""
        b = self.learner
        after = [w[b] for w in log.weights]
        first = float(log.failed_at_s[b])
        self.rows.append(
            [
                log.index + 1,
                "yes" if log.held[b] else "no",
                int(log.failures[b]),
                "" if math.isnan(first) else fmt_float(first),
                fmt_float(float(log.slip_mm[b])),
                fmt_float(float(log.reward[b])),
                fmt_float(float(log.mean_rhat[b])),
                fmt_float(float(log.max_abs_rhat[b])),
                fmt_float(float(log.largest_change[b])),
                "yes" if log.diverged[b] else "no",
                rule_changes(self.before, after, self.initial) if after else "",
            ]
        )
        self.before = after

    def csv(self) -> str:
        return to_csv(LOG_COLUMNS, self.rows)


def interaction_log_csv(logs: Sequence[InteractionLog], initial: Any, learner: int = 0) -> str:
    """One row per interaction of learner ``learner``: outcome, slip, return, r̂, and the largest rule changes."""
    rows = InteractionLogRows(initial, learner)
    for log in logs:
        rows.add(log)
    return rows.csv()
