r"""Hybrid supervised/reinforcement learning (Section 5.4.3, Figure 5.8, eq. 3). Numpy only.

GARIC (:mod:`.garic`) runs on-line; beside it a supervised learning network (SLN) learns in the
background from a labelled set that grows with the good control the on-line learner finds:

* **good windows**: when a learner has been in the MDP's OK state — touching (measured force > 0), not
  slipping (measured slip 0), not failed — for ``ok_window_s`` (the chapter: t_OK reaches 3 s), the
  (inputs, applied voltage) pairs of those 3 s are appended to its labelled set, and its OK clock
  starts again (a longer calm period gives consecutive windows);
* **background training**: at the end of every interaction in which a learner's set grew (the result
  "lands" at that defined step, so a trial is deterministic), its SLN is loaded with the ASN's current
  confidences and trained by back-propagation (:func:`.supervised.train_supervised`, the chapter's
  η = m = 0.5, until the MSE is ≤ 0.2 V² or ``max_epochs``) on the pre-labelled data (if any) plus the
  windows collected so far;
* **transfer** (eq. 3): each confidence is transferred only where the ASN's and SLN's agree to within
  ``threshold`` (5 %): ``0.95 w_SLN < w_ASN < 1.05 w_SLN``; then ``w_ASN <- 0.95 w_SLN`` (``transfer:
  chapter``, as printed) or ``w_ASN <- w_SLN`` (``replace``); or, not the chapter's, every confidence
  moves toward the SLN's by at most ``threshold`` (``step``: ``w_ASN <- w_ASN + clip(w_SLN - w_ASN,
  +-threshold)``, no agreement needed); the rows are put back on their simplices.

:class:`HybridTransfer` records per interaction and learner the rows in the set, the SLN's epochs and
final MSE and the number of confidences transferred, so an inert hybrid shows as one.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..errors import InputError
from ..fuzzy import FuzzyNetwork
from ..fuzzy.defuzz import BoolArray
from ..fuzzy.membership import FloatArray
from .confidences import project_simplex
from .online.loop import InteractionLog, OnlineState
from .online.params import HybridParams
from .supervised import train_supervised

Prelabelled = tuple[FloatArray, FloatArray]
"""pre-labelled (inputs (N, n), voltage (N,)) pairs"""


def transfer(
    w_asn: np.ndarray, w_sln: np.ndarray, mask: np.ndarray, rule: str, threshold: float
) -> tuple[np.ndarray, np.ndarray]:
    """Eq. (3): the ASN's confidences after the transfer from the SLN's (before the simplex projection),
    and where they changed. ``chapter``: ``0.95 w_SLN`` where ``0.95 w_SLN < w_ASN < 1.05 w_SLN`` (the
    threshold's 5 %); ``replace``: ``w_SLN`` where ``|w_ASN - w_SLN| <= threshold |w_SLN|``; ``step``:
    every confidence of the mask a step toward ``w_SLN`` of at most ``threshold``."""
    if rule == "step":
        new = np.where(mask, w_asn + np.clip(w_sln - w_asn, -threshold, threshold), w_asn)
        return new, mask & (new != w_asn)
    lo, hi = (1.0 - threshold) * w_sln, (1.0 + threshold) * w_sln
    agree = (
        mask & (w_asn > lo) & (w_asn < hi)
        if rule == "chapter"
        else mask & (np.abs(w_asn - w_sln) <= threshold * np.abs(w_sln))
    )
    return np.where(agree, 0.95 * w_sln if rule == "chapter" else w_sln, w_asn), agree


@dataclass
class HybridTransfer:
    """What the background network did after one interaction, per learner."""

    index: int
    rows: list[int]
    epochs: list[int]
    final_mse: list[float]
    transferred: list[int]


class Hybrid:
    """The background SLN of ``B`` learners: pass :meth:`record` and :meth:`after` to ``train_garic``."""

    def __init__(
        self,
        model: FuzzyNetwork,
        params: HybridParams,
        batch: int,
        control_period_s: float,
        prelabelled: Prelabelled | Sequence[Prelabelled | None] | None = None,
    ):
        if not isinstance(model, FuzzyNetwork):
            raise InputError("the hybrid learner trains a flat rule base (one network)")
        self.model, self.params, self.batch = model, params, batch
        self.window = max(1, int(round(params.ok_window_s / control_period_s)))
        n = model.n_inputs
        none: Prelabelled = (np.zeros((0, n)), np.zeros(0))
        if isinstance(prelabelled, list):  # one set per learner (each seed's own demonstrations)
            if len(prelabelled) != batch:
                raise ValueError(f"{len(prelabelled)} pre-labelled sets for {batch} learners")
            self.bases: list[Prelabelled] = [none if p is None else p for p in prelabelled]
        else:
            self.bases = [none if prelabelled is None else prelabelled] * batch  # type: ignore[list-item]
        self.windows_X: list[list[FloatArray]] = [[] for _ in range(batch)]
        self.windows_y: list[list[FloatArray]] = [[] for _ in range(batch)]
        self.grew = np.zeros(batch, dtype=bool)
        self._buf_X: list[FloatArray] = []
        self._buf_y: list[FloatArray] = []
        self._ok = np.zeros(batch, dtype=np.int64)
        self.history: list[HybridTransfer] = []

    def record(self, X: FloatArray, applied: FloatArray, signals: Any, restarted: BoolArray) -> None:
        """One step of every learner: extend the OK runs; a run reaching the window becomes a labelled window."""
        ok = (np.asarray(signals["force"]) > 0.0) & (np.asarray(signals["slip"]) <= 0.0) & ~restarted
        self._buf_X.append(np.array(X, dtype=float))
        self._buf_y.append(np.array(applied, dtype=float))
        if len(self._buf_X) > self.window:
            self._buf_X.pop(0)
            self._buf_y.pop(0)
        self._ok = np.where(ok, self._ok + 1, 0)
        full = self._ok >= self.window
        if full.any():
            Xw = np.stack(self._buf_X[-self.window :], axis=1)  # (B, window, n)
            yw = np.stack(self._buf_y[-self.window :], axis=1)  # (B, window)
            for b in np.nonzero(full)[0]:
                self.windows_X[b].append(Xw[b])
                self.windows_y[b].append(yw[b])
            self.grew |= full
            self._ok = np.where(full, 0, self._ok)

    def after(self, log: InteractionLog, state: OnlineState) -> None:
        """Background training where the labelled set grew, and the transfer of eq. (3), into ``state``."""
        p = self.params
        rows, epochs, mses, moved = [], [], [], []
        W = state.actor.W[0]
        mask = self.model.mask
        for b in range(self.batch):
            base = self.bases[b]
            X = np.concatenate([base[0], *self.windows_X[b]]) if self.windows_X[b] else base[0]
            y = np.concatenate([base[1], *self.windows_y[b]]) if self.windows_y[b] else base[1]
            rows.append(int(len(y)))
            if not self.grew[b] or len(y) == 0:
                epochs.append(0)
                mses.append(float("nan"))
                moved.append(0)
                continue
            sln = train_supervised(self.model.with_weights(W[b]), X, y, p.supervised)
            new, agree = transfer(W[b], sln.network.weights, mask, p.transfer, p.threshold)
            W[b] = project_simplex(new, mask)
            epochs.append(int(sln.epochs))
            mses.append(float(sln.final_mse))
            moved.append(int(agree.sum()))
        self.grew[:] = False
        self.history.append(HybridTransfer(log.index, rows, epochs, mses, moved))
