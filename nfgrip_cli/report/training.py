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


def interaction_log_csv(logs: Sequence[InteractionLog], initial: Any, learner: int = 0) -> str:
    """One row per interaction of learner ``learner``: outcome, slip, return, r̂, and the largest rule changes."""
    rows = []
    before = [np.asarray(b.weights) for b in _blocks(initial)]
    for log in logs:
        after = [w[learner] for w in log.weights]
        first = float(log.failed_at_s[learner])
        rows.append(
            [
                log.index + 1,
                "yes" if log.held[learner] else "no",
                int(log.failures[learner]),
                "" if math.isnan(first) else fmt_float(first),
                fmt_float(float(log.slip_mm[learner])),
                fmt_float(float(log.reward[learner])),
                fmt_float(float(log.mean_rhat[learner])),
                fmt_float(float(log.largest_change[learner])),
                "yes" if log.diverged[learner] else "no",
                rule_changes(before, after, initial) if after else "",
            ]
        )
        before = after
    return to_csv(LOG_COLUMNS, rows)
