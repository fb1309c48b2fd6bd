"""The on-line learners' actor: ``B`` copies of a rule model, each with its own confidences.

:class:`BatchedActor` gives the output of every learner's rule model and d output / d confidences
(``forward``), and adds the learners' steps and projects each rule's confidences back onto its simplex
of listed consequents (``update``; :func:`~nfgrip_cli.learn.confidences.project_simplex`). Every sum is
per element, so a learner's numbers do not depend on how many run beside it.

Speed, without changing a bit of any result (``tests/golden_online.py`` holds the learners' hashes):

* the confidences are projected only where a row's input changed, all blocks in one call
  (:class:`RowProjector`, :func:`project_rows`);
* one learner (the loop's float copy, :func:`~.scalar.learn_one`) works its actor through
  :func:`one_actor`: the compiled kernels of :mod:`.kernels` (numba; :class:`CompiledOneActor`) or, with
  ``NFGRIP_NO_JIT=1``, without numba or for an irregular input set, numpy (:class:`NumpyOneActor`):
  the same numbers; a batch runs :meth:`BatchedActor.forward` and ``update`` on the kernels too.
"""

from __future__ import annotations

import functools
from collections.abc import Sequence
from typing import Any, Protocol

import numpy as np
from numpy.typing import NDArray

from ...fuzzy import FuzzyNetwork
from ...fuzzy.defuzz import BoolArray
from ...fuzzy.hierarchy import Hierarchy
from ...fuzzy.membership import FloatArray
from ..confidences import project
from ..jit import compiled_kernels


class OneLearnerState(Protocol):
    """What the one-learner actors read and leave: the actor and the eligibility trace (one per block)."""

    actor: BatchedActor
    trace: list[FloatArray]


try:  # the ufunc behind np.clip, without np.clip's Python wrapper (the same function, the same numbers)
    from numpy._core.umath import clip as _clip  # type: ignore[attr-defined,unused-ignore]
except ImportError:  # numpy < 2
    from numpy.core.umath import clip as _clip  # type: ignore[attr-defined,no-redef,unused-ignore]

_BIG = np.finfo(float).max / 4


def project_rows(w: FloatArray, m: BoolArray, valid: BoolArray) -> FloatArray:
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


class RowProjector:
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
            projected = project_rows(X, M, V)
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
            projected = project_rows(xr[0], mr[0], vr[0])
        elif xr:
            X = np.zeros((sum(len(r) for r in xr), K))
            at = 0
            for r in xr:
                X[at : at + len(r), : r.shape[-1]] = r
                at += len(r)
            projected = project_rows(X, np.concatenate(mr), np.concatenate(vr))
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
        self.nets: tuple[FuzzyNetwork, ...] = model.blocks
        at = np.cumsum([0] + [n.n_inputs for n in self.nets])
        self._columns = [slice(int(lo), int(hi)) for lo, hi in zip(at[:-1], at[1:], strict=True)]  # block i's X
        self.masks = tuple(n.mask for n in self.nets)
        self.W = [np.broadcast_to(n.weights, (batch, *n.weights.shape)).copy() for n in self.nets]
        # a printed row that does not sum to 1 is rescaled, as the supervised learner does
        self.W = [project(w, np.broadcast_to(m, w.shape)) for w, m in zip(self.W, self.masks, strict=True)]
        self.batch = batch
        self._projector = RowProjector(self.masks, batch)
        self._layout: Any = None  # the compiled kernels' constants (see CompiledOneActor), made on first use
        self.compiled: bool | None = None
        """run forward and update on the compiled kernels (None: when they are there, see _compiled_kernels);
        set it before the actor is first used"""
        self._kern: Any = None  # the kernels module, False for the numpy code, None: not looked up yet

    @property
    def input_names(self) -> tuple[str, ...]:
        return tuple(self.model.input_names)

    @staticmethod
    def _net(net: FuzzyNetwork, W: FloatArray, X: FloatArray) -> tuple[FloatArray, FloatArray]:
        """(y (B,), dy/dW (B, P, K)) of one flat network with per-element confidences W (B, P, K):
        :meth:`~nfgrip_cli.fuzzy.defuzz.Defuzzifier.output_and_grad` of its firing strengths (one learner's
        from :meth:`FuzzyNetwork.firing_one`, bit for bit those of ``firing``)."""
        F = net.firing_one(X[0].tolist()) if X.shape[0] == 1 else net.firing(X)  # (B, P)
        return net.defuzzifier.output_and_grad(F, W, net.mask)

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
        parts = [self._net(n, W, X[:, c]) for n, W, c in zip(self.nets, self.W, self._columns, strict=True)]
        outputs = [y for y, _ in parts]
        return self.model.combine(outputs), list(self.model.combine_grad(outputs, [g for _, g in parts]))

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
        return self.model.with_weight_blocks([w[b] for w in self.W])


class NumpyOneActor:
    """One learner's actor in :func:`~.scalar.learn_one`, on :class:`BatchedActor` (numpy): the reference.

    ``forward(values)`` gives the output and keeps its gradient; ``learn(mode, a, b, c, learning, current)``
    updates the confidences from the previous period's gradient, or this period's with ``current`` (see
    :func:`.kernels.learn` for the arguments) and says whether the step was finite; ``shift()`` makes
    this period's gradient the previous one; ``finish()`` leaves the confidences (and the trace) in the
    actor and the state.
    """

    def __init__(self, state: OneLearnerState):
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
        # the kernels hold the compiled forms of Hierarchy.combine / combine_grad (numba cannot call the
        # model's own): the one place the actor asks which kind of model it has, to pick them and their constants
        h = model if isinstance(model, Hierarchy) else None
        h_range = h.output_range if h is not None else None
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
            h is not None,
            float(h.scale) if h is not None else 0.0,
            h_range is not None,
            float(h_range[0]) if h_range is not None else 0.0,
            float(h_range[1]) if h_range is not None else 0.0,
        )
        self.P = max(n.weights.shape[0] for n in nets)


class CompiledOneActor:
    """:class:`NumpyOneActor` on the compiled kernels of :mod:`.kernels` (the same numbers).

    The blocks' confidences (and the trace) are stacked as :class:`_KernelLayout` says for the
    interaction, and written back by :meth:`finish`.
    """

    def __init__(self, state: OneLearnerState, kernels: Any, value_actor: bool):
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
    if any(p._kernel[4] for n in actor.nets for p in n.inputs):  # an irregular set: numpy only
        return None
    return compiled_kernels()


def one_actor(state: OneLearnerState, value_actor: bool) -> NumpyOneActor | CompiledOneActor:
    """The compiled actor when :func:`_compiled_kernels` has the kernels (and the actor may use them),
    else the numpy one."""
    kernels = _compiled_kernels(state.actor) if state.actor.compiled is not False else None
    if kernels is None:
        return NumpyOneActor(state)
    return CompiledOneActor(state, kernels, value_actor)
