r"""On-line reinforcement learning of the rule confidences: GARIC (Section 5.4.2, Figures 5.5–5.7).

Numpy only. ``B`` learners run side by side (one per seed, say): each has its own confidences, critic,
exploration stream and plant; they share nothing, and a learner's numbers do not depend on how many
run beside it (every reduction is per element).

The parts, per learner and control period ``t`` (17 ms):

* **ASN** (actor): the rule model (a :class:`~nfgrip_cli.fuzzy.FuzzyNetwork`, or a
  :class:`~nfgrip_cli.fuzzy.hierarchy.Hierarchy`); its output ``f(t)`` is the provisional voltage and its
  confidences are the learned parameters, kept on each rule's simplex of listed consequents after every
  update (:func:`~nfgrip_cli.learn.confidences.project_simplex`).
* **SAM** (stochastic action modifier): the applied voltage is ``y'(t) ~ N(f(t), sigma(t))`` clipped to
  the motor's ±5 V, ``sigma(t) = sigma0 * clip(exp(-r̂(t-1)), sigma_min, sigma_max)`` (V), and
  ``s(t) = (y'(t) - f(t)) / sigma(t)``; a draw may be held for ``hold_s``.
* **AEN** (critic, Figure 5.7): inputs ``x`` = normalised slip (/80 mm/s), force (/2500 mN), applied
  voltage ((V + 5)/10) and, when the actor reads it, acceleration ((a + 20)/40); ``H`` = 5 sigmoid hidden
  units ``y_j = sig(sum_i a_ij x_i)`` and direct input–output weights: ``v = sum_i b_i x_i + sum_j c_j y_j``.
* **internal reinforcement** (eq. 2): ``r̂ = 0`` at the start; ``sign*r(t) - v(t-1)`` on failure;
  ``sign*r(t) + gamma v(t) - v(t-1)`` otherwise, with ``sign = -1`` as printed (``reinforcement_sign:
  chapter``) or ``+1`` (``garic``, the consistent sign for a reward to be maximised).
* **AEN update** (the chapter's three formulas, ``beta1``, ``beta2``, with ``sgn(c) in {0, 1}`` as printed
  or ``{-1, 1}``, ``sgn: chapter | garic``), with the previous step's inputs and hidden outputs.
* **ASN update** (eq. 1): ``Δw(n) = eta sum_k m^(n-k) r̂(k) s(k) dv(k)/dw``, i.e. a running sum
  ``e = m e + r̂ s dv/dw`` and ``Δw = eta e`` (``actor: value``, ``dv/dw = dv/du · du/dw`` through the
  critic's voltage input). The alternative ``actor: output`` is the eligibility rule
  ``Δw = eta r̂ e``, ``e = lambda e + s du/dw`` with ``lambda = exp(-period / trace_s)``: credit goes to
  the perturbation actually taken, not to the critic's opinion of the voltage.

Credit assignment: the TD error computed after period ``k``'s step, ``r(k) + gamma v(x(k+1)) - v(x(k))``,
scores the action of period ``k``. With ``pairing: current`` the actor's update made then uses that
action's ``s`` and ``du/dw``; with ``previous`` (the default, as nfgrip always did) those of period
``k - 1``, one period before the action scored — the trace rule's 0.3 s spreads the credit over earlier
periods anyway. The chapter's eq. (1) pairs ``r̂(k)`` with ``s(k)``; the limiter's learner pairs the TD
error with period ``k``'s own draw.

A **trial** is a sequence of interactions (Section 5.5: about 6 s each, each with the experimenter's
disturbances); the weights carry over and so does the plant: a learner that still holds its object
goes on holding it (no support), one whose object was dropped or crushed re-grips from open fingers
(the object supported until lift-off). On a **failure** (the measured force falls to zero after
contact — how the chapter's system detects a drop — or a crush, which the chapter's operator signals)
the update with the failure branch of eq. (2) is made, the gripper grips anew at once (fingers open, the
object on its support for the scenario's lift-off time: the operator hands it back) and the next step
is a start state (r̂ = 0). The encoder's first reading of an interaction is 0 (it starts counting
there).

Across interactions (issue 9, "GARIC drift"; both off by default): the rates may decay
(``decay_interactions``: interaction ``i`` runs with eta, beta1, beta2 times ``1 / (1 + i / N)``;
``exploration_decay_interactions``: sigma0 likewise; :func:`params_at`), and a stop rule may deploy a
learner (``stop_after_held = K``: after ``K`` held interactions in a row it runs greedy and frozen, as
``learn=False``, until an interaction with a failure — what the chapter's system sees — then learns
again). Both live in :func:`train_garic`; the step loop receives the constants of the interaction
unchanged, and a batch with deployed and learning learners runs as two sub-batches (:func:`_run_split`).

Speed, without changing a bit of any result (``tests/golden_online.py`` holds the hashes of every
learned array, the critic, the plant state and the logs over flat and hierarchical actors, one learner
and batches): the confidences are projected only where a row's input changed, all blocks in one call
(:class:`_RowProjector`); one learner runs :func:`_learn_one`, the same loop with its scalars on Python
floats and its actor on the compiled kernels of :mod:`.kernels` (numba; ``NFGRIP_NO_JIT=1`` or no numba:
numpy, the same numbers); the simulator steps only the plants that need their physics steps
(:class:`~nfgrip_cli.sim.rollout.Sim`).
"""

from __future__ import annotations

import functools
import math
import os
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass, field, fields, replace
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ..errors import InputError
from ..fuzzy import FuzzyNetwork
from ..fuzzy.defuzz import BoolArray
from ..fuzzy.hierarchy import Hierarchy
from ..fuzzy.membership import FloatArray
from ..plant.gripper import PlantState, initial_state, merge_states
from ..sim.rollout import SIGNAL_ROW, Sim, SimSetup
from .confidences import project
from .online.params import CriticParams, GaricParams

# ----------------------------------------------------------------------------- the actor, batched


try:  # the ufunc behind np.clip, without np.clip's Python wrapper (the same function, the same numbers)
    from numpy._core.umath import clip as _clip  # type: ignore[attr-defined,unused-ignore]
except ImportError:  # numpy < 2
    from numpy.core.umath import clip as _clip  # type: ignore[attr-defined,no-redef,unused-ignore]

_BIG = np.finfo(float).max / 4
_add_reduce = np.add.reduce  # what ndarray.sum calls, without its Python wrapper


def _project_rows(w: FloatArray, m: BoolArray, valid: BoolArray) -> FloatArray:
    """:func:`~nfgrip_cli.learn.confidences.project_simplex` of rows ``w`` (R, K), operation for operation.

    The same arithmetic in the same order, with two things known in advance: ``valid`` (R, K), which
    entries of each sorted row are allowed ones (the first ``mask.sum()``: they are finite, being clipped
    to ``±max / 4`` before the shift), and the rows' indices for picking the threshold out of the cumulative
    sums (instead of ``take_along_axis``).
    """
    R, K = w.shape
    v = _clip(np.where(np.isnan(w), 0.0, w), -_BIG, _BIG)
    top = np.maximum.reduce(np.where(m, v, -np.inf), axis=-1, keepdims=True)  # np.max
    v -= np.where(np.isfinite(top), top, 0.0)
    u = np.where(m, -v, np.inf)
    u.sort(axis=-1)
    np.negative(u, out=u)
    css = np.cumsum(np.where(valid, u, 0.0), axis=-1)
    positive = valid & (u - (css - 1.0) / _steps(K) > 0.0)
    rho = np.maximum(K - 1 - np.argmax(positive[:, ::-1], axis=-1), 0)  # the last True
    theta = (css[np.arange(R), rho] - 1.0) / (rho + 1.0)
    out: FloatArray = np.where(m, _clip(v - theta[:, None], 0.0, 1.0), 0.0)
    return out


@functools.cache
def _steps(k: int) -> NDArray[np.int_]:
    """``1, 2, ..., K`` (the integers project_simplex divides by), made once per ``K``."""
    return np.arange(1, k + 1)


class _RowProjector:
    """:func:`~nfgrip_cli.learn.confidences.project_simplex` of the blocks' ``(B, P_i, K_i)`` confidences.

    The projection of a row depends on that row's entries only (every operation is along the last axis),
    which allows two things without changing a bit:

    * a row whose input is bit for bit the previous call's input gets the previous call's output, and
      only the other rows are projected (an on-line learner's step leaves many rows alone: exactly zero
      change where a rule has not fired since its trace or momentum vanished). The inputs are compared
      as integers (``-0.0`` differs from ``0.0``, a NaN from itself: recomputed);
    * the rows of all blocks are projected in one call, the narrower blocks' rows padded to the widest
      ``K`` with entries outside the mask: such an entry sorts after the allowed ones (``+inf``), is not
      ``valid``, and is set to 0, so the allowed entries see the operations of their own width (the
      divisors ``1..K`` are a prefix, the threshold's index the same). Padded rows are cut back after.
    """

    def __init__(self, masks: Sequence[BoolArray], batch: int):
        self.K = K = max(m.shape[-1] for m in masks)
        self.widths = [m.shape[-1] for m in masks]
        self.masks: list[BoolArray] = []  # (B, P_i, K): padded with False
        self.valid: list[BoolArray] = []
        for m in masks:
            full = np.zeros((batch, m.shape[0], K), dtype=bool)
            full[:, :, : m.shape[-1]] = m
            self.masks.append(full)
            self.valid.append(np.arange(K) < full.sum(axis=-1, keepdims=True))
        self._in: list[FloatArray | None] = [None] * len(masks)
        self._out: list[FloatArray | None] = [None] * len(masks)
        # every row of every block at once: the padded input buffer (padding stays 0), masks and valid
        self._all = (
            np.zeros((sum(m.size // K for m in self.masks), K)),
            np.concatenate([m.reshape(-1, K) for m in self.masks]),
            np.concatenate([v.reshape(-1, K) for v in self.valid]),
        )

    def __call__(self, xs: Sequence[FloatArray]) -> list[FloatArray]:
        """The projections of ``xs`` (one per block; new arrays, which the caller owns).

        A block in which more than half the rows changed is projected whole (the unchanged rows get
        their old output again, it being a function of the input): cheaper than gathering them.
        """
        K = self.K
        selected: list[Any] = []  # per block: None (every row), or the changed rows' (B, P) mask
        for i, x in enumerate(xs):
            last = self._in[i]
            rows: Any = None
            if last is not None:
                rows = (x.view(np.int64) != last.view(np.int64)).any(axis=-1)
                if 2 * int(np.count_nonzero(rows)) > rows.size:
                    rows = None
            selected.append(rows)
        if all(rows is None for rows in selected):
            X, M, V = self._all
            at = 0
            for x in xs:
                n = x.size // x.shape[-1]
                X[at : at + n, : x.shape[-1]] = x.reshape(n, -1)
                at += n
            projected = _project_rows(X, M, V)
            outs = []
            at = 0
            for i, (x, k) in enumerate(zip(xs, self.widths, strict=True)):
                n = x.size // k
                out = projected[at : at + n, :k].reshape(x.shape)
                at += n
                self._in[i], self._out[i] = x, out
                outs.append(out.copy())
            return outs
        xr, mr, vr = [], [], []
        for i, (x, rows) in enumerate(zip(xs, selected, strict=True)):
            if rows is None:
                xr.append(x.reshape(-1, x.shape[-1]))
                mr.append(self.masks[i].reshape(-1, K))
                vr.append(self.valid[i].reshape(-1, K))
            elif rows.any():
                xr.append(x[rows])
                mr.append(self.masks[i][rows])
                vr.append(self.valid[i][rows])
        projected = np.zeros((0, K))
        if len(xr) == 1 and xr[0].shape[-1] == K:
            projected = _project_rows(xr[0], mr[0], vr[0])
        elif xr:
            X = np.zeros((sum(len(r) for r in xr), K))
            at = 0
            for r in xr:
                X[at : at + len(r), : r.shape[-1]] = r
                at += len(r)
            projected = _project_rows(X, np.concatenate(mr), np.concatenate(vr))
        outs = []
        at = 0
        for i, (x, rows, k) in enumerate(zip(xs, selected, self.widths, strict=True)):
            if rows is None:
                n = x.size // k
                out = projected[at : at + n, :k].reshape(x.shape)
            else:
                last_out = self._out[i]
                assert last_out is not None
                n = int(np.count_nonzero(rows))
                if not n:  # the same input bits: the same output (kept as it is)
                    outs.append(last_out.copy())
                    continue
                out = last_out.copy()
                out[rows] = projected[at : at + n, :k]
            at += n
            self._in[i], self._out[i] = x, out
            outs.append(out.copy())
        return outs


class BatchedActor:
    """``B`` copies of a rule model, each with its own confidences: output and d output / d confidences.

    Works for a :class:`FuzzyNetwork` (one block) and a :class:`Hierarchy` (blocks A and B). Every sum is
    over the last axis of a per-element array, so element ``b``'s numbers do not depend on ``B``.
    """

    def __init__(self, model: FuzzyNetwork | Hierarchy, batch: int):
        self.model = model
        self.nets: tuple[FuzzyNetwork, ...] = (model.a, model.b) if isinstance(model, Hierarchy) else (model,)
        self.masks = tuple(n.mask for n in self.nets)
        self.W = [np.broadcast_to(n.weights, (batch, *n.weights.shape)).copy() for n in self.nets]
        # a printed row that does not sum to 1 is rescaled, as the supervised learner does
        self.W = [project(w, np.broadcast_to(m, w.shape)) for w, m in zip(self.W, self.masks, strict=True)]
        self.batch = batch
        self._projector = _RowProjector(self.masks, batch)
        self._layout: Any = None  # the compiled kernels' constants (see _CompiledOneActor), made on first use
        self.compiled: bool | None = None
        """run forward and update on the compiled kernels (None: when they are there, see _compiled_kernels);
        set it before the actor is first used"""
        self._kern: Any = None  # the kernels module, False for the numpy code, None: not looked up yet

    @property
    def input_names(self) -> tuple[str, ...]:
        return tuple(self.model.input_names)

    def _net(self, net: FuzzyNetwork, W: FloatArray, X: FloatArray) -> tuple[FloatArray, FloatArray]:
        """(y (B,), dy/dW (B, P, K)) of one flat network with per-element confidences."""
        if X.shape[0] == 1:
            return self._net_one(net, W, X)
        F = net.firing(X)  # (B, P)
        wa = W * net.areas  # (B, P, K)
        num = (F * (wa * net.centres).sum(axis=-1)).sum(axis=-1)
        den = (F * wa.sum(axis=-1)).sum(axis=-1)
        ok = den > 0.0
        safe = np.where(ok, den, 1.0)
        y = np.where(ok, num / safe, net.fallback)
        g = F[:, :, None] * (net.areas * (net.centres - y[:, None, None])) / safe[:, None, None]
        g = np.where(ok[:, None, None] & net.mask, g, 0.0)
        if net.output_range is not None:
            y = np.clip(y, *net.output_range)
        return y, g

    @staticmethod
    def _net_one(net: FuzzyNetwork, W: FloatArray, X: FloatArray) -> tuple[FloatArray, FloatArray]:
        """:meth:`_net` of one learner: the same operations, the test ``den > 0`` made once in Python.

        The firing strengths come from :meth:`FuzzyNetwork.firing_one` (bit for bit those of ``firing``);
        ``np.add.reduce`` is what ``ndarray.sum`` calls. With ``den > 0`` the ``where``s of :meth:`_net`
        select ``num / den`` and the masked gradient; without, the fallback and zeros.
        """
        F = net.firing_one(X[0].tolist())  # (1, P)
        wa = W * net.areas  # (1, P, K)
        num = _add_reduce(F * _add_reduce(wa * net.centres, axis=-1), axis=-1)
        den = _add_reduce(F * _add_reduce(wa, axis=-1), axis=-1)
        if den[0] > 0.0:
            y = num / den
            g = F[:, :, None] * (net.areas * (net.centres - y[:, None, None])) / den[:, None, None]
            g = np.where(net.mask, g, 0.0)
        else:
            y = np.full(1, net.fallback, dtype=float)
            g = np.zeros(W.shape)
        if net.output_range is not None:
            y = np.clip(y, *net.output_range)
        return y, g

    def _kernels(self) -> Any:
        """The compiled kernels for this actor (:func:`_compiled_kernels`), or None: the numpy code."""
        if self._kern is None:  # looked up on first use (set ``compiled`` before that)
            kernels = _compiled_kernels(self) if self.compiled is not False else None
            self.compiled = kernels is not None
            self._kern = kernels if kernels is not None else False
            if kernels is not None and self._layout is None:
                self._layout = _KernelLayout(self)
        return self._kern if self._kern is not False else None

    def _padded(self, blocks: Sequence[FloatArray]) -> FloatArray:
        """The blocks' ``(B, P_i, K_i)`` arrays stacked as :class:`_KernelLayout` says, ``(B, R, K)``."""
        lay = self._layout
        out = np.zeros((self.batch, int(lay.rows[-1]), lay.K))
        for i, x in enumerate(blocks):
            out[:, lay.rows[i] : lay.rows[i + 1], : lay.widths[i]] = x
        return out

    def _blocks(self, padded: FloatArray, copy: bool) -> list[FloatArray]:
        lay = self._layout
        views = [padded[:, lay.rows[i] : lay.rows[i + 1], : lay.widths[i]] for i in range(len(self.nets))]
        return [v.copy() for v in views] if copy else views

    def forward(self, X: FloatArray) -> tuple[FloatArray, list[FloatArray]]:
        """(output (B,), [du/dW per block, each (B, P, K)]) for inputs X (B, n)."""
        kernels = self._kernels()
        if kernels is not None:  # the compiled kernels: the numbers of the numpy code below
            lay = self._layout
            g = np.zeros((self.batch, int(lay.rows[-1]), lay.K))
            f = kernels.forward_batch(
                np.ascontiguousarray(X, dtype=float),
                *lay.before_w,
                self._padded(self.W),
                *lay.after_w,
                g,
                np.zeros(lay.P),
                np.zeros(lay.K + 2 * lay.P),
            )
            return f, self._blocks(g, copy=False)
        if isinstance(self.model, Hierarchy):
            h = self.model
            n = h.a.n_inputs
            va, ga = self._net(h.a, self.W[0], X[:, :n])
            yb, gb = self._net(h.b, self.W[1], X[:, n:])
            if X.shape[0] == 1:  # one learner: the product on Python floats (the same operations)
                a1, b1 = va[0].item(), yb[0].item()
                factor1 = 1.0 + h.scale * b1
                v = np.array([a1 * factor1])
                grads = [ga * factor1, gb * (a1 * h.scale)]
            else:
                factor = 1.0 + h.scale * yb
                v = va * factor
                grads = [ga * factor[:, None, None], gb * (va * h.scale)[:, None, None]]
            if h.output_range is not None:
                v = _clip(v, *h.output_range)  # np.clip
            return v, grads
        y, g = self._net(self.nets[0], self.W[0], X)
        return y, [g]

    def forward_one(self, values: list[float]) -> tuple[float, list[FloatArray]]:
        """:meth:`forward` of one learner (``B = 1``) at inputs ``values`` (Python floats, in input order)."""
        f, grads = self.forward(np.array([values]))
        return f[0].item(), grads

    def update(self, deltas: Sequence[FloatArray], active: BoolArray) -> None:
        """Add ``deltas`` (one per block) where ``active`` (B,) is set, then project onto the simplices."""
        kernels = self._kernels()
        if kernels is not None:
            lay = self._layout
            W = self._padded(self.W)
            kernels.update_batch(
                W,
                self._padded(deltas),
                np.asarray(active, dtype=bool),
                lay.mask,
                lay.n_valid,
                np.zeros(lay.K),
                np.zeros(2 * lay.K),
            )
            self.W[:] = self._blocks(W, copy=True)
            return
        every = bool(active.all())
        steps = [d if every else np.where(active[:, None, None], d, 0.0) for d in deltas]
        self.W[:] = self._projector([w + step for w, step in zip(self.W, steps, strict=True)])

    def model_of(self, b: int) -> FuzzyNetwork | Hierarchy:
        """Learner ``b``'s rule model with its current confidences."""
        if isinstance(self.model, Hierarchy):
            return self.model.with_weight_blocks([self.W[0][b], self.W[1][b]])
        return self.model.with_weights(self.W[0][b])


# ----------------------------------------------------------------------------- the critic, batched

_NORMALISE = {
    "slip": (0.0, 80.0),
    "force": (0.0, 2500.0),
    "voltage": (-5.0, 5.0),
    "acceleration": (-20.0, 20.0),
}


@functools.cache
def _ranges(inputs: tuple[str, ...]) -> tuple[FloatArray, FloatArray, FloatArray]:
    """(lo, hi, hi - lo) of the critic's inputs, ``(n,)`` each."""
    lo = np.array([_NORMALISE[n][0] for n in inputs])
    hi = np.array([_NORMALISE[n][1] for n in inputs])
    return lo, hi, hi - lo


def _sigmoid(z: FloatArray) -> FloatArray:
    with np.errstate(over="ignore"):  # exp(-z) overflows to inf for z << 0: the sigmoid is then 0
        return np.asarray(1.0 / (1.0 + np.exp(-z)))


@dataclass
class Critic:
    """``B`` action evaluation networks (Figure 5.7): ``v = b·x + c·sig(a^T x)``."""

    inputs: tuple[str, ...]
    a: FloatArray  # (B, n, H)
    b: FloatArray  # (B, n)
    c: FloatArray  # (B, H)

    @staticmethod
    def new(inputs: tuple[str, ...], hidden: int, init: float, rngs: Sequence[np.random.Generator]) -> Critic:
        n = len(inputs)
        draws = [g.uniform(-init, init, size=n * hidden + n + hidden) for g in rngs]
        w = np.stack(draws) if draws else np.zeros((0, n * hidden + n + hidden))
        return Critic(
            inputs,
            w[:, : n * hidden].reshape(-1, n, hidden).copy(),
            w[:, n * hidden : n * hidden + n].copy(),
            w[:, n * hidden + n :].copy(),
        )

    def features(self, signals: dict[str, FloatArray]) -> FloatArray:
        """The normalised inputs x (B, n), each in [0, 1]."""
        cols = []
        for name in self.inputs:
            lo, hi = _NORMALISE[name]
            cols.append((np.minimum(np.maximum(signals[name], lo), hi) - lo) / (hi - lo))
        return np.stack(cols, axis=1)

    def features_with(self, signals: Mapping[str, FloatArray], voltage: FloatArray) -> FloatArray:
        """:meth:`features` of ``signals`` with ``voltage`` for its voltage: the columns stacked first, then
        clipped and normalised together (the same element-wise arithmetic, a few numpy calls instead of
        three per input)."""
        lo, hi, span = _ranges(self.inputs)
        S = np.stack([voltage if name == "voltage" else signals[name] for name in self.inputs], axis=1)
        x: FloatArray = (np.minimum(np.maximum(S, lo), hi) - lo) / span
        return x

    def value(self, x: FloatArray) -> tuple[FloatArray, FloatArray]:
        """(v (B,), hidden outputs y (B, H))."""
        y = _sigmoid((x[:, :, None] * self.a).sum(axis=1))
        return (self.b * x).sum(axis=-1) + (self.c * y).sum(axis=-1), y

    def value_unchecked(self, x: FloatArray) -> tuple[FloatArray, FloatArray]:
        """:meth:`value` for a caller that already ignores overflow (no ``errstate`` of its own)."""
        y = 1.0 / (1.0 + np.exp(-(x[:, :, None] * self.a).sum(axis=1)))
        return (self.b * x).sum(axis=-1) + (self.c * y).sum(axis=-1), y

    def dv_du(self, x: FloatArray, y: FloatArray, which: int, scale: float) -> FloatArray:
        """d v / d (input ``which``, in its physical unit) ``(B,)``; ``scale`` is 1 / (hi - lo)."""
        return (self.b[:, which] + (self.c * y * (1.0 - y) * self.a[:, which, :]).sum(axis=-1)) * scale

    def update(
        self, rhat: FloatArray, x_prev: FloatArray, y_prev: FloatArray, p: CriticParams, active: BoolArray
    ) -> None:
        """The chapter's three formulas with the previous step's x and y, where ``active``."""
        r = np.where(active, rhat, 0.0)
        sg = (self.c > 0.0).astype(float) if p.sgn == "chapter" else np.sign(self.c)
        hidden = (y_prev * (1.0 - y_prev) * sg)[:, None, :]
        self.a = self.a + p.beta1 * r[:, None, None] * hidden * x_prev[:, :, None]
        self.b = self.b + p.beta2 * r[:, None] * x_prev
        self.c = self.c + p.beta2 * r[:, None] * y_prev


# ----------------------------------------------------------------------------- rewards


class SlipReward:
    """``r = -(measured slip distance over the period, mm)`` each step; ``failure_reward`` on a failure.

    A :class:`~nfgrip_cli.sim.rollout.Reward` that knows only what the chapter's system could know: the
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
        """The reward of one learner from Python numbers (see :class:`~nfgrip_cli.sim.rollout.Reward`)."""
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


# ----------------------------------------------------------------------------- interactions


@dataclass(frozen=True, eq=False)
class InteractionLog:
    """What happened to each learner in one interaction (arrays ``(B,)``)."""

    index: int
    held: BoolArray
    """no failure (drop or crush) during the interaction"""
    failures: NDArray[np.int64]
    """failures during the interaction (after each the gripper grips anew)"""
    failed_at_s: FloatArray
    """time of the first failure in the interaction (NaN if none), s"""
    slip_mm: FloatArray
    """true slip distance over the interaction, mm"""
    reward: FloatArray
    """sum of the rewards"""
    mean_rhat: FloatArray
    largest_change: FloatArray
    """largest absolute confidence change over the interaction"""
    diverged: BoolArray
    """the learner's critic has produced non-finite values (its learning stopped there)"""
    weights: tuple[FloatArray, ...] = ()
    """the confidences after the interaction, one ``(B, P, K)`` array per block"""


@dataclass(eq=False)
class GaricState:
    """What carries over from one interaction to the next: the learners and their plants."""

    actor: BatchedActor
    critic: Critic
    trace: list[FloatArray]
    plant: PlantState | None = None
    """where each plant was left (None: every plant starts with open fingers)"""
    regrip: BoolArray | None = None
    """which plants failed (dropped or crushed) and start again with open fingers"""
    support_s: FloatArray | None = None
    """how long each continuing plant's object stays on its support at the next interaction's start, s"""
    diverged: BoolArray = field(default_factory=lambda: np.zeros(0, dtype=bool))
    """learners whose critic produced non-finite values: they stopped learning there"""
    held_run: NDArray[np.int64] | None = None
    """the stop rule's counter (``(B,)``): interactions held in a row so far; a learner whose count has
    reached ``stop_after_held`` is deployed (None: no stop rule)"""


@dataclass(frozen=True, eq=False)
class GaricResult:
    models: tuple[Any, ...]
    """each learner's rule model with its learned confidences"""
    logs: tuple[InteractionLog, ...]
    state: GaricState = field(repr=False)


def critic_inputs(model: FuzzyNetwork | Hierarchy) -> tuple[str, ...]:
    """Slip, force and voltage (Figure 5.7), plus acceleration when the actor reads it (Figure 5.14)."""
    names = ("slip", "force", "voltage")
    return (*names, "acceleration") if "acceleration" in model.input_names else names


def new_state(
    model: FuzzyNetwork | Hierarchy, params: GaricParams, critic_rngs: Sequence[np.random.Generator]
) -> GaricState:
    actor = BatchedActor(model, len(critic_rngs))
    critic = Critic.new(critic_inputs(model), params.hidden, params.critic_init, critic_rngs)
    diverged = np.zeros(len(critic_rngs), dtype=bool)
    return GaricState(actor, critic, [np.zeros_like(w) for w in actor.W], diverged=diverged)


def _np_max(a: float, b: float) -> float:
    """``np.maximum`` of two floats: the second on a tie (``-0.0`` vs ``0.0``), NaN if either is."""
    return a if (a > b or a != a) else b


def _np_min(a: float, b: float) -> float:
    """``np.minimum`` of two floats: the second on a tie, NaN if either is."""
    return a if (a < b or a != a) else b


def _np_sign(x: float) -> float:
    """``np.sign`` of a float (``0.0`` for either zero, NaN for NaN)."""
    return 1.0 if x > 0.0 else -1.0 if x < 0.0 else x if x != x else 0.0


def _seq_sum(terms: Iterable[float]) -> float:
    """numpy's sum of fewer than 8 numbers, in a row or down a middle axis: ``0.0`` plus each in turn."""
    total = 0.0
    for t in terms:
        total += t
    return total


class _NumpyOneActor:
    """One learner's actor in :func:`_learn_one`, on :class:`BatchedActor` (numpy): the reference.

    ``forward(values)`` gives the output and keeps its gradient; ``learn(mode, a, b, c, learning, current)``
    updates the confidences from the previous period's gradient, or this period's with ``current`` (see
    :func:`.kernels.learn` for the arguments) and says whether the step was finite; ``shift()`` makes
    this period's gradient the previous one; ``finish()`` leaves the confidences (and the trace) in the
    actor and the state.
    """

    def __init__(self, state: GaricState):
        self.actor, self.state = state.actor, state
        self.momentum = [np.zeros_like(w) for w in state.actor.W]
        self.grads: list[FloatArray] = []
        self.prev: list[FloatArray] = []
        self._on, self._off = np.ones(1, dtype=bool), np.zeros(1, dtype=bool)

    def forward(self, values: list[float]) -> float:
        f, self.grads = self.actor.forward_one(values)
        return f

    def learn(self, mode: int, a: float, b: float, c: float, learning: bool, current: bool = False) -> bool:
        memory = self.momentum if mode == 0 else self.state.trace
        if mode == 0 or learning:
            for i, g in enumerate(self.grads if current else self.prev):
                memory[i] = a * memory[i] + b * g
        deltas = [c * m for m in memory]
        finite = all(bool(np.isfinite(d).all()) for d in deltas)
        self.actor.update(deltas, self._on if learning and finite else self._off)
        return finite

    def shift(self) -> None:
        self.prev = self.grads

    def finish(self) -> None:
        pass


class _KernelLayout:
    """The constant arguments of :mod:`.kernels` for one rule model (built once per :class:`BatchedActor`).

    The blocks' ``(P_i, K_i)`` confidences are rows ``rows[i]:rows[i + 1]`` of one ``(R, K)`` array,
    narrower blocks padded with entries outside the mask; the input partitions' sets are rows of
    ``(n, N)`` arrays.
    """

    def __init__(self, actor: BatchedActor):
        nets = actor.nets
        widths = [n.weights.shape[1] for n in nets]
        self.K = K = max(widths)
        self.rows = rows = np.cumsum([0] + [n.weights.shape[0] for n in nets])
        self.widths = np.array(widths)
        self.mask = np.zeros((int(rows[-1]), K), dtype=bool)
        nb = len(nets)
        self.areas, self.centres = np.zeros((nb, K)), np.zeros((nb, K))
        for b, net in enumerate(nets):
            self.mask[rows[b] : rows[b + 1], : widths[b]] = net.mask
            self.areas[b, : widths[b]] = net.areas
            self.centres[b, : widths[b]] = net.centres
        self.n_valid = self.mask.sum(axis=1)
        ranges = [n.output_range for n in nets]
        parts = [p for n in nets for p in n.inputs]
        N = max(p.size for p in parts)
        sets = [np.ones((len(parts), N)) for _ in range(4)]  # a, b - a, c, c - b (padding unused)
        for i, part in enumerate(parts):
            for arr, col in zip(sets, part._kernel[:4], strict=True):
                arr[i, : part.size] = col
        model = actor.model
        h_range = model.output_range if isinstance(model, Hierarchy) else None
        # the arguments of kernels.forward after ``values`` and before ``W`` / after ``W`` and before ``g``
        self.before_w = (
            np.cumsum([0] + [n.n_inputs for n in nets])[:-1],
            np.array([n.n_inputs for n in nets]),
            *sets,
            np.array([p.size for p in parts]),
            np.array([p.lo for p in parts], dtype=float),
            np.array([p.hi for p in parts], dtype=float),
        )
        self.after_w = (
            self.rows,
            self.widths,
            self.mask,
            self.areas,
            self.centres,
            np.array([n.fallback for n in nets], dtype=float),
            np.array([r is not None for r in ranges]),
            np.array([r[0] if r is not None else 0.0 for r in ranges], dtype=float),
            np.array([r[1] if r is not None else 0.0 for r in ranges], dtype=float),
            isinstance(model, Hierarchy),
            float(model.scale) if isinstance(model, Hierarchy) else 0.0,
            h_range is not None,
            float(h_range[0]) if h_range is not None else 0.0,
            float(h_range[1]) if h_range is not None else 0.0,
        )
        self.P = max(n.weights.shape[0] for n in nets)


class _CompiledOneActor:
    """:class:`_NumpyOneActor` on the compiled kernels of :mod:`.kernels` (the same numbers).

    The blocks' confidences (and the trace) are stacked as :class:`_KernelLayout` says for the
    interaction, and written back by :meth:`finish`.
    """

    def __init__(self, state: GaricState, kernels: Any, value_actor: bool):
        actor = state.actor
        if actor._layout is None:
            actor._layout = _KernelLayout(actor)
        lay = self.lay = actor._layout
        self.actor, self.state = actor, state
        self.momentum_mode = value_actor  # memory: the interaction's momentum (from 0), else the trace
        R, K, rows, widths = int(lay.rows[-1]), lay.K, lay.rows, lay.widths
        self.W = np.zeros((R, K))
        self.memory = np.zeros((R, K))
        for b, (w, e) in enumerate(zip(actor.W, state.trace, strict=True)):
            self.W[rows[b] : rows[b + 1], : widths[b]] = w[0]
            if not value_actor:
                self.memory[rows[b] : rows[b + 1], : widths[b]] = e[0]
        self.grads, self.prev = np.zeros((R, K)), np.zeros((R, K))
        work = (np.zeros(lay.P), np.zeros(K + 2 * lay.P))  # F and tmp of kernels.forward
        self._args = (lay.before_w, lay.after_w, work)
        self._learn = kernels.learn
        self._learn_args = (lay.mask, lay.n_valid)
        self._work = (np.zeros(K), np.zeros(2 * K))
        self._fw = kernels.forward

    def forward(self, values: list[float]) -> float:
        before, after, work = self._args
        return float(self._fw(np.array(values), *before, self.W, *after, self.grads, *work))

    def learn(self, mode: int, a: float, b: float, c: float, learning: bool, current: bool = False) -> bool:
        mask, n_valid = self._learn_args
        out, u = self._work
        g = self.grads if current else self.prev
        return bool(self._learn(self.W, mask, n_valid, g, self.memory, mode, a, b, c, learning, out, u))

    def shift(self) -> None:
        self.grads, self.prev = self.prev, self.grads

    def finish(self) -> None:
        rows, widths = self.lay.rows, self.lay.widths
        for b in range(len(self.actor.W)):
            self.actor.W[b] = self.W[rows[b] : rows[b + 1], : widths[b]][None].copy()
            if not self.momentum_mode:
                self.state.trace[b] = self.memory[rows[b] : rows[b + 1], : widths[b]][None].copy()


def _compiled_kernels(actor: BatchedActor) -> Any:
    """:mod:`.kernels` when numba is there and every input partition of ``actor`` is regular, else None.

    ``NFGRIP_NO_JIT=1`` in the environment chooses the numpy code (the same numbers, slower).
    """
    if os.environ.get("NFGRIP_NO_JIT", "") not in ("", "0"):
        return None
    if any(p._kernel[4] for n in actor.nets for p in n.inputs):  # an irregular set: numpy only
        return None
    try:
        from . import kernels
    except Exception:  # numba is missing, or cannot cache here (no writable place): the numpy code, same numbers
        return None
    return kernels


def _one_actor(state: GaricState, value_actor: bool) -> _NumpyOneActor | _CompiledOneActor:
    """The compiled actor when :func:`_compiled_kernels` has the kernels (and the actor may use them),
    else the numpy one."""
    kernels = _compiled_kernels(state.actor) if state.actor.compiled is not False else None
    if kernels is None:
        return _NumpyOneActor(state)
    return _CompiledOneActor(state, kernels, value_actor)


def _learn_one(
    state: GaricState,
    sim: Sim,
    rew: Any,
    res: Any,
    z: list[float],
    hold: int,
    p: GaricParams,
    lam: float,
    recorder: Callable[[FloatArray, FloatArray, Any, BoolArray], None] | None,
    regrip_support: FloatArray,
) -> tuple[NDArray[np.int64], FloatArray, FloatArray, FloatArray, FloatArray, FloatArray]:
    """The learning loop of :func:`run_interaction` for one learner, its scalars on Python floats.

    Everything that is one number per learner — the SAM, the critic (a few inputs, fewer than 8 hidden
    units), r̂, the bookkeeping — is computed on Python floats, the plant's signals read as floats
    (``sim.signal_row``), and the actor's ``(P, K)`` arrays are worked by :func:`_one_actor` (the compiled
    kernels, or numpy): the same IEEE operations in the same order as the batched loop, with numpy's
    conventions where Python's differ (``_np_max``/``_np_min``/``_np_sign``; sums start from ``0.0`` and
    add in turn, as numpy does below 8 terms; ``exp`` is numpy's, which gives a scalar the bits it gives
    an array element). So it returns, and leaves in ``state``, what the batched loop does with ``B = 1``,
    in a fraction of the time (numpy's per-call cost dwarfs arithmetic on one-element arrays). Returns
    ``(failures, failed_at, slip, total reward, sum of r̂, number of r̂)`` as ``(1,)`` arrays.
    """
    actor, critic = state.actor, state.critic
    inputs = critic.inputs
    # where each actor and critic input is in ``sim.signal_row`` (the critic's voltage: the applied one, -1)
    actor_at = [SIGNAL_ROW.index(n) for n in actor.input_names]
    critic_at = [-1 if n == "voltage" else SIGNAL_ROW.index(n) for n in inputs]
    norm = [(lo, hi, hi - lo) for lo, hi in (_NORMALISE[n] for n in inputs)]
    which_u = inputs.index("voltage")
    u_scale = 1.0 / (_NORMALISE["voltage"][1] - _NORMALISE["voltage"][0])
    # the critic on Python floats: ``caT[j][i]`` is a[i, j] (a hidden unit's input weights in a row)
    caT: list[list[float]] = critic.a[0].T.tolist()  # (H, n)
    cb: list[float] = critic.b[0].tolist()
    cc: list[float] = critic.c[0].tolist()
    H = len(cc)
    gamma, clip_r, sigma0, sigma_lo, sigma_hi = p.gamma, p.rhat_clip, p.sigma0_v, p.sigma_min, p.sigma_max
    sign = -1.0 if p.reinforcement_sign == "chapter" else 1.0
    chapter_sgn = p.sgn == "chapter"
    value_actor = p.actor == "value"
    current = p.pairing == "current"
    beta1, beta2, eta, mom_rate = p.beta1, p.beta2, p.eta, p.momentum
    beyond = float(np.finfo(float).max)
    exp = np.exp
    diverged = bool(state.diverged[0])
    one = _one_actor(state, value_actor)
    started = False
    failures, failed_at = 0, math.nan
    total_r = sum_rhat = n_rhat = slip = 0.0
    rhat_prev = 0.0
    path = sim.slip_path_one_mm
    prev_x: list[float] = []
    prev_y: list[float] = []
    prev_dy: list[float] = []
    prev_v = prev_s = 0.0
    one_true = np.ones(1, dtype=bool)
    with np.errstate(over="ignore", invalid="ignore"):
        for k in range(sim.n_steps):
            sig_before = res.signals if recorder is not None else None
            row = sim.signal_row
            values = [row[i] for i in actor_at]
            f = one.forward(values)
            # the SAM
            spread = exp(-_np_min(_np_max(rhat_prev, -clip_r), clip_r)).item()
            sigma = sigma0 * _np_min(_np_max(spread, sigma_lo), sigma_hi)
            if not math.isfinite(sigma):
                sigma = beyond
            applied = _np_min(_np_max(f + sigma * z[k // hold], -5.0), 5.0)
            s = (applied - f) / sigma if sigma > 0.0 else 0.0
            res = sim.step(applied)
            slip += sim.slip_path_one_mm - path
            r = res.reward[0].item()
            failed = bool(rew.failed[0])
            # the critic after the step (its inputs clipped and scaled to [0, 1], as Critic.features_with)
            row = sim.signal_row
            x_now = []
            for i, (lo, hi, span) in zip(critic_at, norm, strict=True):
                raw = applied if i < 0 else row[i]
                x_now.append((_np_min(_np_max(raw, lo), hi) - lo) / span)
            neg = []
            for col in caT:
                h = 0.0
                for xi, a in zip(x_now, col, strict=True):
                    h += xi * a
                neg.append(-h)
            y_now = [1.0 / (1.0 + e) for e in exp(neg).tolist()]
            v_b = v_c = 0.0
            for bi, xi in zip(cb, x_now, strict=True):
                v_b += bi * xi
            for ci, yi in zip(cc, y_now, strict=True):
                v_c += ci * yi
            v_now = v_b + v_c
            if started:
                target = 0.0 if failed else gamma * v_now
                rhat = _np_min(_np_max(sign * r + target - prev_v, -clip_r), clip_r)
                if not math.isfinite(rhat):
                    diverged = True
                learning = not diverged
                if not learning:
                    rhat = 0.0
                # the critic's three formulas (rhat is 0 where not learning, as in Critic.update)
                if chapter_sgn:
                    hidden = [dy if c > 0.0 else dy * 0.0 for dy, c in zip(prev_dy, cc, strict=True)]
                else:
                    hidden = [dy * _np_sign(c) for dy, c in zip(prev_dy, cc, strict=True)]
                r1, r2 = beta1 * rhat, beta2 * rhat
                s_paired = s if current else prev_s
                rows = zip(caT, [r1 * h for h in hidden], strict=True)
                caT = [[a + rh * xi for a, xi in zip(col, prev_x, strict=True)] for col, rh in rows]
                cb = [bi + r2 * xi for bi, xi in zip(cb, prev_x, strict=True)]
                cc = [ci + r2 * yi for ci, yi in zip(cc, prev_y, strict=True)]
                if value_actor:
                    slope = _seq_sum(cc[j] * prev_y[j] * (1.0 - prev_y[j]) * caT[j][which_u] for j in range(H))
                    dvdu = (cb[which_u] + slope) * u_scale
                    finite = one.learn(0, mom_rate, rhat * s_paired * dvdu, eta, learning, current)
                else:
                    finite = one.learn(1, lam, (1.0 - lam) * s_paired, eta * rhat, learning, current)
                if learning and not finite:
                    diverged = True
                sum_rhat += rhat
                n_rhat += 1.0
            else:
                rhat = 0.0
            total_r += r
            rhat_prev = 0.0 if failed else rhat
            prev_x, prev_y, prev_v, prev_s = x_now, y_now, v_now, s
            one.shift()
            prev_dy = [y * (1.0 - y) for y in y_now]
            started = not failed
            if recorder is not None:
                recorder(np.array([values]), np.array([applied]), sig_before, np.array([failed]))
            if failed:
                if failed_at != failed_at:
                    failed_at = res.t_s
                failures += 1
                if not res.truncated:  # the operator hands the object back: grip anew
                    rew.restart(one_true)
                    res = sim.regrip(one_true, regrip_support)
            path = sim.slip_path_one_mm
    one.finish()
    critic.a, critic.b, critic.c = np.array([caT]).transpose(0, 2, 1).copy(), np.array([cb]), np.array([cc])
    state.diverged[0] = diverged
    return (
        np.array([failures], dtype=np.int64),
        np.array([failed_at]),
        np.array([slip]),
        np.array([total_r]),
        np.array([sum_rhat]),
        np.array([n_rhat]),
    )


def start_interaction(
    state: Any, setups: Sequence[SimSetup], noise: Sequence[np.random.Generator] | None, reward: Any
) -> tuple[Sim, Any, PlantState | None, FloatArray]:
    """The simulator of an interaction of ``state``'s learners (a :class:`GaricState`, or any state with
    ``plant``, ``regrip`` and ``support_s``): ``(sim, reward, start state, the support of a re-grip)``.

    A plant that continues where the last interaction left it keeps what is left of its support (none once
    its object is lifted); one that re-grips (or starts) gets the scenario's. ``reward`` None: the
    :class:`SlipReward`. Call ``sim.reset(initial=start_state)`` to begin; :func:`finish_interaction` after.
    """
    B = len(setups)
    if state.plant is None or state.regrip is None or state.support_s is None:
        start_state = None
        support = np.array([s.liftoff_s for s in setups])
    else:
        start_state = merge_states(state.regrip, initial_state(B), state.plant)
        support = np.where(state.regrip, [s.liftoff_s for s in setups], state.support_s)
    per_element = [replace(s, liftoff_s=float(support[b])) for b, s in enumerate(setups)]
    regrip_support = np.array([s.liftoff_s for s in setups])
    rew = reward if reward is not None else SlipReward(per_element[0].control_period_s)
    return Sim(per_element, rng=noise, reward=rew), rew, start_state, regrip_support


def finish_interaction(state: Any, sim: Sim) -> None:
    """Leave in ``state`` where each plant ended (and which re-grip, and what is left of their support)."""
    st = sim.state
    state.plant = st
    state.regrip = st.dropped | st.crushed
    state.support_s = np.maximum(sim.liftoff_s - sim.t_s, 0.0)


def run_interaction(
    state: GaricState,
    setups: Sequence[SimSetup],
    params: GaricParams,
    exploration: Sequence[np.random.Generator],
    noise: Sequence[np.random.Generator] | None,
    index: int = 0,
    learn: bool = True,
    reward: Any = None,
    recorder: Callable[[FloatArray, FloatArray, Any, BoolArray], None] | None = None,
) -> InteractionLog:
    """One interaction of every learner (learner ``b`` on ``setups[b]``); updates ``state`` in place.

    ``exploration[b]`` drives learner ``b``'s SAM; ``noise`` the sensor noise. ``reward``: a simulator
    :class:`~nfgrip_cli.sim.rollout.Reward` with ``failed`` and ``restart(mask)`` (:class:`SlipReward`, the
    default, or :class:`~nfgrip_cli.learn.mdp.MdpReward`). With ``learn=False`` the controller is greedy
    (no SAM noise, no update): the learned controller as it would be deployed. ``recorder(X, applied,
    signals, restarted)`` sees every step: the actor's inputs, the voltage applied, the loop signals the
    inputs came from and which learners re-gripped after the step (the hybrid collects good windows).
    """
    B = len(setups)
    sim, rew, start_state, regrip_support = start_interaction(state, setups, noise, reward)
    T = sim.n_steps
    period = sim.period_s
    actor, critic, p = state.actor, state.critic, params
    hold = max(1, int(round(p.hold_s / period))) if p.hold_s > 0 else 1
    z = np.stack([g.standard_normal(T // hold + 1) for g in exploration])  # (B, draws)
    sign = -1.0 if p.reinforcement_sign == "chapter" else 1.0
    lam = math.exp(-period / p.trace_s) if p.trace_s > 0 else 0.0
    which_u = critic.inputs.index("voltage")
    u_scale = 1.0 / (_NORMALISE["voltage"][1] - _NORMALISE["voltage"][0])
    res = sim.reset(initial=start_state)
    started = np.zeros(B, dtype=bool)  # the learner has a previous step to score (False: a start state)
    failures = np.zeros(B, dtype=np.int64)
    failed_at = np.full(B, np.nan)
    total_r = np.zeros(B)
    sum_rhat = np.zeros(B)
    n_rhat = np.zeros(B)
    slip = np.zeros(B)
    path = sim.slip_path_mm.copy()
    w_start = [w.copy() for w in actor.W]
    rhat_prev = np.zeros(B)
    momentum = [np.zeros_like(w) for w in actor.W]
    # the previous step's critic inputs, hidden outputs and value, SAM perturbation and actor gradients
    prev_x = prev_y = prev_v = prev_s = np.zeros(0)
    prev_grads: list[FloatArray] = []
    # the loop's constants, looked up once (the arithmetic below is written as before, operation for operation)
    names = actor.input_names
    gamma, clip_r, sigma0, sigma_lo, sigma_hi = p.gamma, p.rhat_clip, p.sigma0_v, p.sigma_min, p.sigma_max
    beyond = np.finfo(float).max
    value_actor = p.actor == "value"
    diverged = state.diverged
    if B == 1 and learn and p.hidden < 8 and sim.scalar:
        one = _learn_one(state, sim, rew, res, z[0].tolist(), hold, p, lam, recorder, regrip_support)
        failures, failed_at, slip, total_r, sum_rhat, n_rhat = one
    else:
        # a critic that blows up (the chapter's constants can) is detected and reported per learner, not warned about
        with np.errstate(over="ignore", invalid="ignore"):
            for k in range(T):
                sig = res.signals
                X = np.stack([sig[n] for n in names], axis=1)
                f, grads = actor.forward(X)
                if learn:
                    spread = np.exp(-np.minimum(np.maximum(rhat_prev, -clip_r), clip_r))
                    sigma = sigma0 * np.minimum(np.maximum(spread, sigma_lo), sigma_hi)
                    sigma = np.where(np.isfinite(sigma), sigma, beyond)
                    applied = np.minimum(np.maximum(f + sigma * z[:, k // hold], -5.0), 5.0)
                    explores = sigma > 0.0
                    s = np.where(explores, (applied - f) / np.where(explores, sigma, 1.0), 0.0)
                else:
                    applied, s = np.minimum(np.maximum(f, -5.0), 5.0), np.zeros(B)
                res = sim.step(applied)
                slip += sim.slip_path_mm - path
                r = np.asarray(res.reward)
                failed = rew.failed.copy()
                any_failed = bool(failed.any())
                if learn:
                    # the critic's view of the state after the step: the applied voltage is that of the period
                    x_now = critic.features_with(res.signals, applied)
                    v_now, y_now = critic.value_unchecked(x_now)
                    if started.any():
                        target = np.where(failed, 0.0, gamma * v_now) if any_failed else gamma * v_now
                        rhat = np.where(started, sign * r + target - prev_v, 0.0)
                        rhat = np.minimum(np.maximum(rhat, -clip_r), clip_r)
                        # a learner whose critic has blown up (non-finite values) stops learning: reported, not hidden
                        diverged |= started & ~np.isfinite(rhat)
                        learning = started & ~diverged
                        rhat = np.where(learning, rhat, 0.0)
                        critic.update(rhat, prev_x, prev_y, p, learning)
                        s_paired, g_paired = (s, grads) if p.pairing == "current" else (prev_s, prev_grads)
                        if value_actor:
                            dvdu = critic.dv_du(prev_x, prev_y, which_u, u_scale)
                            coef = (rhat * s_paired * dvdu)[:, None, None]
                            for i, g in enumerate(g_paired):
                                momentum[i] = p.momentum * momentum[i] + coef * g
                            deltas = [p.eta * mom for mom in momentum]
                        else:
                            scaled_s = (1.0 - lam) * s_paired[:, None, None]
                            every = bool(learning.all())
                            for i, g in enumerate(g_paired):
                                e = lam * state.trace[i] + scaled_s * g
                                state.trace[i] = e if every else np.where(learning[:, None, None], e, state.trace[i])
                            step_size = p.eta * rhat[:, None, None]
                            deltas = [step_size * e for e in state.trace]
                        finite = np.isfinite(deltas[0]).reshape(B, -1).all(axis=1)
                        for d in deltas[1:]:
                            finite &= np.isfinite(d).reshape(B, -1).all(axis=1)
                        diverged |= learning & ~finite
                        actor.update(deltas, learning & finite)
                    else:
                        rhat = np.zeros(B)
                    total_r += r
                    sum_rhat += np.where(started, rhat, 0.0)
                    n_rhat += started
                    rhat_prev = np.where(failed, 0.0, rhat) if any_failed else rhat
                    prev_x, prev_y, prev_v, prev_s, prev_grads = x_now, y_now, v_now, s, grads
                    started = ~failed
                if recorder is not None:
                    recorder(X, np.asarray(applied), sig, failed)
                if any_failed:
                    failed_at = np.where(failed & np.isnan(failed_at), res.t_s, failed_at)
                    failures += failed
                    if not res.truncated:  # the operator hands the object back: grip anew
                        rew.restart(failed)
                        res = sim.regrip(failed, regrip_support)
                path = sim.slip_path_mm.copy()
    finish_interaction(state, sim)
    change = np.zeros(B)
    for w0, w in zip(w_start, actor.W, strict=True):
        change = np.maximum(change, np.abs(w - w0).reshape(B, -1).max(axis=1))
    return InteractionLog(
        index=index,
        held=failures == 0,
        failures=failures,
        failed_at_s=failed_at,
        slip_mm=slip,
        reward=total_r,
        mean_rhat=np.where(n_rhat > 0, sum_rhat / np.maximum(n_rhat, 1), 0.0),
        largest_change=change,
        diverged=state.diverged.copy(),
        weights=tuple(w.copy() for w in actor.W),
    )


def with_fault_from_start(setup: SimSetup) -> SimSetup:
    """The setup with every fault active from t = 0 (a sensor that failed in an earlier interaction)."""
    return replace(setup, faults=tuple(replace(f, start_s=0.0) for f in setup.faults))


Schedule = Callable[[int], SimSetup]
"""interaction index -> the setup it runs"""


def sensor_failure_schedule(setup: SimSetup) -> Schedule:
    """Section 5.5's protocol: interaction 0 is ``setup`` (its faults from their start times); every later
    interaction starts with the sensor already failed (the faults from t = 0)."""
    failed = with_fault_from_start(setup)
    return lambda i: setup if i == 0 else failed


def rate_factor(i: int, interactions: float) -> float:
    """The decay schedule: ``1 / (1 + i / interactions)`` in interaction ``i`` (1 with no decay, ``inf``)."""
    return 1.0 if math.isinf(interactions) else 1.0 / (1.0 + i / interactions)


def params_at(params: GaricParams, i: int) -> GaricParams:
    """The constants interaction ``i`` runs with: ``params`` itself without a decay, else its rates (and,
    with ``exploration_decay_interactions``, its sigma0) scaled by :func:`rate_factor`."""
    out = params
    if not math.isinf(params.decay_interactions):
        f = rate_factor(i, params.decay_interactions)
        out = replace(out, eta=params.eta * f, beta1=params.beta1 * f, beta2=params.beta2 * f)
    if not math.isinf(params.exploration_decay_interactions):
        out = replace(out, sigma0_v=params.sigma0_v * rate_factor(i, params.exploration_decay_interactions))
    return out


def deployed(state: GaricState, params: GaricParams) -> BoolArray:
    """Which learners the stop rule deploys in the next interaction (greedy and frozen): ``(B,)``."""
    B = state.actor.batch
    if params.stop_after_held <= 0 or state.held_run is None:
        return np.zeros(B, dtype=bool)
    return np.asarray(state.held_run >= params.stop_after_held)


def _take(state: GaricState, idx: NDArray[np.intp]) -> GaricState:
    """The learners ``idx`` of ``state`` as a state of their own (copies)."""
    actor = BatchedActor(state.actor.model, len(idx))
    actor.W = [w[idx].copy() for w in state.actor.W]
    c = state.critic
    sub = GaricState(
        actor,
        Critic(c.inputs, c.a[idx].copy(), c.b[idx].copy(), c.c[idx].copy()),
        [e[idx].copy() for e in state.trace],
        diverged=state.diverged[idx].copy(),
    )
    if state.plant is not None and state.regrip is not None and state.support_s is not None:
        sub.plant = PlantState(*(np.asarray(getattr(state.plant, f))[idx].copy() for f in PlantState.__slots__))
        sub.regrip = state.regrip[idx].copy()
        sub.support_s = state.support_s[idx].copy()
    return sub


def _scatter(parts: Sequence[tuple[NDArray[np.intp], Any]], B: int) -> Any:
    """One ``(B, ...)`` array from per-group arrays: ``parts`` = [(indices, values)], covering ``0..B-1``."""
    first = np.asarray(parts[0][1])
    out = np.empty((B, *first.shape[1:]), dtype=first.dtype)
    for idx, v in parts:
        out[idx] = v
    return out


def _run_split(
    state: GaricState,
    frozen: BoolArray,
    setup: SimSetup,
    params: GaricParams,
    exploration: Sequence[np.random.Generator],
    noise: Sequence[np.random.Generator],
    index: int,
    reward: Callable[[int], Any] | None,
    recorder: Callable[[FloatArray, FloatArray, Any, BoolArray], None] | None,
) -> InteractionLog:
    """One interaction with the learners ``~frozen`` learning and the ``frozen`` ones greedy
    (``learn=False``): each group runs :func:`run_interaction` as a batch of its own, and the results are put
    back in place. A learner's numbers do not depend on the learners beside it, so this is what one batch
    with a per-learner ``learn`` would give. The recorder sees every step of the whole batch, in order."""
    B = len(frozen)
    groups = [(np.flatnonzero(~frozen), True), (np.flatnonzero(frozen), False)]
    subs, logs, steps = [], [], []
    for idx, learn in groups:
        sub = _take(state, idx)
        rows: list[tuple[FloatArray, FloatArray, dict[str, FloatArray], BoolArray]] = []

        def keep(X: FloatArray, applied: FloatArray, sig: Any, restarted: BoolArray, rows: Any = rows) -> None:
            rows.append((np.array(X), np.array(applied), {k: np.array(v) for k, v in sig.items()}, np.array(restarted)))

        log = run_interaction(
            sub,
            [setup] * len(idx),
            params,
            [exploration[b] for b in idx.tolist()],
            [noise[b] for b in idx.tolist()],
            index=index,
            learn=learn,
            reward=None if reward is None else reward(len(idx)),
            recorder=None if recorder is None else keep,
        )
        subs.append(sub)
        logs.append(log)
        steps.append(rows)
    where = [idx for idx, _ in groups]

    def merge(arrays: Sequence[Any]) -> Any:
        return _scatter(list(zip(where, arrays, strict=True)), B)

    state.actor.W = [merge([s.actor.W[i] for s in subs]) for i in range(len(state.actor.W))]
    state.critic.a = merge([s.critic.a for s in subs])
    state.critic.b = merge([s.critic.b for s in subs])
    state.critic.c = merge([s.critic.c for s in subs])
    state.trace = [merge([s.trace[i] for s in subs]) for i in range(len(state.trace))]
    state.diverged = merge([s.diverged for s in subs])
    state.plant = PlantState(*(merge([getattr(s.plant, f) for s in subs]) for f in PlantState.__slots__))
    state.regrip = merge([s.regrip for s in subs])
    state.support_s = merge([s.support_s for s in subs])
    if recorder is not None:
        for k in range(len(steps[0])):
            at = [rows[k] for rows in steps]
            sig = {n: merge([r[2][n] for r in at]) for n in at[0][2]}
            recorder(merge([r[0] for r in at]), merge([r[1] for r in at]), sig, merge([r[3] for r in at]))

    def log_field(name: str) -> Any:
        return _scatter([(idx, getattr(lg, name)) for idx, lg in zip(where, logs, strict=True)], B)

    names = [f.name for f in fields(InteractionLog) if f.name not in ("index", "weights")]
    return InteractionLog(
        index=index, **{n: log_field(n) for n in names}, weights=tuple(w.copy() for w in state.actor.W)
    )


def train_garic(
    model: FuzzyNetwork | Hierarchy,
    schedule: Schedule,
    interactions: int,
    params: GaricParams,
    seeds: Sequence[int],
    *,
    state: GaricState | None = None,
    start: int = 0,
    callback: Callable[[InteractionLog, GaricState], None] | None = None,
    reward: Callable[[int], Any] | None = None,
    learn: bool = True,
    recorder: Callable[[FloatArray, FloatArray, Any, BoolArray], None] | None = None,
) -> GaricResult:
    """On-line learning over ``interactions`` interactions, one learner per seed (see the module docstring).

    Learner ``b`` draws its critic's start and its exploration from ``streams(seeds[b])["exploration"]``
    and interaction ``i``'s sensor noise from ``streams(seeds[b], setup.seed, i)["sensor_noise"]``.
    ``learn=False`` runs the same interactions with the initial controller, greedy and frozen (the
    supervised controller's trial). ``reward(batch)`` makes the reward (default :class:`SlipReward`);
    ``recorder`` is passed to :func:`run_interaction`; ``callback(log, state)`` runs after each
    interaction and may change the actor's confidences (the hybrid's transfer lands there).
    ``state``/``start`` resume a trial
    (the exploration streams are then re-derived by skipping the
    draws of the interactions already run, so a resumed trial equals an uninterrupted one).

    Across interactions (both off by default): interaction ``i`` runs with :func:`params_at` (the decaying
    rates of ``decay_interactions`` / ``exploration_decay_interactions``), and with ``stop_after_held = K``
    the stop rule: a learner that has held ``K`` interactions in a row runs greedy and frozen (as
    ``learn=False``) until an interaction with a failure, then learns again with its count at 0. Its
    count is ``state.held_run`` (in the checkpoint); a deployed learner still draws its exploration
    numbers (unused), so the streams and a resume are as without the rule.
    """
    from ..seeding import streams

    if interactions < 0:
        raise InputError(f"interactions must be >= 0, not {interactions}")
    seeds = [int(s) for s in seeds]
    explore = [streams(s)["exploration"] for s in seeds]
    st = state or new_state(model, params, explore)
    if state is not None:  # replay the draws the earlier interactions used
        _ = Critic.new(st.critic.inputs, params.hidden, params.critic_init, explore)
        for i in range(start):
            setup = schedule(i)
            n = setup.n_control_steps
            hold = max(1, int(round(params.hold_s / setup.control_period_s))) if params.hold_s > 0 else 1
            for g in explore:
                g.standard_normal(n // hold + 1)
    stop = learn and params.stop_after_held > 0
    if stop and st.held_run is None:
        st.held_run = np.zeros(len(seeds), dtype=np.int64)
    logs = []
    for i in range(start, start + interactions):
        setup = schedule(i)
        noise = [streams(s, setup.seed, i)["sensor_noise"] for s in seeds]
        p_i = params_at(params, i)
        frozen = deployed(st, params) if stop else np.zeros(len(seeds), dtype=bool)
        if frozen.any() and not frozen.all():
            log = _run_split(st, frozen, setup, p_i, explore, noise, i, reward, recorder)
        else:
            rew = None if reward is None else reward(len(seeds))
            log = run_interaction(
                st,
                [setup] * len(seeds),
                p_i,
                explore,
                noise,
                index=i,
                learn=learn and not frozen.any(),
                reward=rew,
                recorder=recorder,
            )
        if stop:
            assert st.held_run is not None
            st.held_run = np.where(log.held, st.held_run + 1, 0).astype(np.int64)
        logs.append(log)
        if callback is not None:
            callback(log, st)
    return GaricResult(tuple(st.actor.model_of(b) for b in range(len(seeds))), tuple(logs), st)


def state_arrays(state: GaricState) -> dict[str, np.ndarray]:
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


def state_from_arrays(model: FuzzyNetwork | Hierarchy, arrays: dict[str, np.ndarray]) -> GaricState:
    """The learners' state from :func:`state_arrays` for ``model`` (shapes are checked)."""
    try:
        blocks = len(BatchedActor(model, 1).W)
        B = arrays["actor_w0"].shape[0]
        actor = BatchedActor(model, B)
        for i in range(blocks):
            w = np.asarray(arrays[f"actor_w{i}"], dtype=float)
            if w.shape != actor.W[i].shape:
                raise InputError(f"checkpoint: confidences of shape {w.shape}, the rule base needs {actor.W[i].shape}")
            actor.W[i] = w
        trace = [np.asarray(arrays[f"actor_trace{i}"], dtype=float) for i in range(blocks)]
        a, b, c = (np.asarray(arrays[k], dtype=float) for k in ("critic_a", "critic_b", "critic_c"))
        critic = Critic(critic_inputs(model), a, b, c)
        st = GaricState(actor, critic, trace, diverged=np.asarray(arrays["diverged"], dtype=bool))
        if "held_run" in arrays:
            st.held_run = np.asarray(arrays["held_run"], dtype=np.int64)
        if "regrip" in arrays:
            st.plant = PlantState(*(np.asarray(arrays[f"plant_{f}"]) for f in PlantState.__slots__))
            st.regrip = np.asarray(arrays["regrip"], dtype=bool)
            st.support_s = np.asarray(arrays["support_s"], dtype=float)
    except KeyError as e:
        raise InputError(f"checkpoint: missing {e.args[0]!r}; not a checkpoint of this trial") from None
    return st
