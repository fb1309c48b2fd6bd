"""Off-line supervised learning of the rule confidences: the delta rule with momentum (Section 5.4.1).

The chapter trains the weights between the rule layer and the defuzzification layer (Figure 5.9) by
back-propagation with momentum,

    dw(n) = eta * delta(n) * x(n) + m * dw(n - 1),      eta = m = 0.5,

and stops when the mean squared error between the desired and the actual voltage is <= 0.2 V^2.
Here ``delta * x`` is the descent direction -dE/dw of the half mean squared error

    E(w) = mean_n (yhat_n - y_n(w))^2 / 2,

so with e_n = yhat_n - y_n (desired minus actual) and the defuzzifier's derivative
dy_n/dw_ck = F_nc a_k (z_k - y_n) / D_n,

    -dE/dw_ck = mean_n e_n dy_n/dw_ck = a_k [ (F^T (e/D))_c z_k - (F^T (e y/D))_c ] / N.

The firing matrix F (N, P) depends only on the inputs, so it is computed once.  Rows that fire the
same have the same output, so a batch epoch sums over the distinct firing rows, each with its count
of rows and its targets' mean (and, once, the targets' squares about the means): the same MSE and
gradient as row by row, summed in another order (:class:`_Groups`).  Demonstration data fire few
distinct rows (the hybrid's 6,600 rows: about 270).  Samples that fire no covered cell (D = 0) get
the network's fallback output and contribute no gradient.

After every update the confidences are put back on the constraint set (entries in [0, 1], zero
outside the mask, each rule summing to 1 over its allowed consequents).  Two projections are
offered (``SupervisedParams.projection``):

``"simplex"`` (default)
    :func:`.confidences.project_simplex`, the Euclidean projection of each rule onto its simplex:
    projected gradient descent, whose fixed points are exactly the constrained optima.
``"renormalise"``
    :func:`.confidences.project` (clip to [0, 1], then divide by the row sum), the rule written in
    the design notes.  Dividing by the row sum discards the gradient's component along the row
    itself rather than along (1, ..., 1), so ``w`` is a fixed point whenever ``-dE/dw_c`` is
    parallel to ``w_c``: training can stall away from the optimum (on noise-free data with a
    one-hot answer, rows stall at e.g. (0.69, 0.31) with MSE 0.008 V^2 for 20,000 epochs, where the
    simplex projection reaches 1e-4 V^2 in about 1,000).  Both reach the chapter's 0.2 V^2 in the
    same few epochs.

The momentum term ``dw(n - 1)`` is the change that was actually applied, i.e. the projected step
``w(n) - w(n - 1)``: a confidence held at a bound does not build up velocity against it.  The first
step is therefore ``proj(w + eta * (-dE/dw)) - w``.

Step control (``SupervisedParams.adaptive``, batch mode, default on): an epoch whose update would
raise the error is undone, the momentum is reset and the rate halved; each accepted epoch raises the
rate by 10 % up to ``eta``.  The chapter's eta = 0.5 is thus the largest rate.  Without it, on
operator demonstrations (most rows in a few antecedent cells, so those cells' gradients are large)
eta = 0.5 oscillates with period 2 between about 0.8 and 1.8 V^2 and never settles.

Modes (``SupervisedParams.mode``):

``"batch"`` (default)
    one update per epoch with the gradient averaged over the whole data set.  Deterministic (the
    generator is not used); an epoch costs O(G P) for G <= N distinct firing rows.  With eta = m =
    0.5, on 4,500 noisy samples of the Table 5.1 teacher, it reaches 0.2 V^2 from scratch in 3
    epochs in every one of 40 seeded runs, well under a second, and keeps decreasing monotonically
    to the noise floor.
``"online"``
    ``ceil(N / batch_size)`` updates per epoch, each with the gradient averaged over a mini-batch
    of ``batch_size`` samples (1: the classic per-pattern delta rule) taken in a fresh permutation
    drawn from ``rng`` every epoch (``shuffle=True``) or in data order.  Per-pattern updates with
    eta = 0.5 do not settle: one sample's error of a few volts moves a confidence by order 1, and
    the MSE wanders between about 0.3 and 3 V^2 without reaching 0.2 in 200 epochs (and an epoch
    is a Python loop over the samples, ~0.25 s for 4,500).  They need eta of about 0.01, or
    mini-batches of a few dozen samples.

The reported error, the history and the stop criterion are the MSE (V^2) of the whole data set
after each epoch's updates.  The network's output clip (``output_range``), if any, is applied to the
output that the error is measured on but ignored in the gradient, as in
:meth:`FuzzyNetwork.grad_weights` (with centres inside the range the clip never acts, because the
output is a convex combination of the centres).

The batch epoch runs compiled (:func:`.kernels.grouped_descent` and :func:`.kernels.delta_step`, numba;
``NFGRIP_NO_JIT=1`` or no numba: the numpy code, the same bits, ``tests/test_kernels.py``): every sum runs
in index order from its first term (``np.add.accumulate``'s order; no BLAS, whose order is the library's
and the CPU's). The on-line mode's mini-batches are summed row by row with numpy's products.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, Literal

import numpy as np
from numpy.typing import NDArray

from ..errors import InputError
from ..fuzzy import FuzzyNetwork
from ..fuzzy.membership import FloatArray
from .confidences import project, project_simplex
from .jit import compiled_kernels

MAX_FIRING_VALUES = 20_000_000
"""data rows x antecedents: the learner holds one firing strength for each (160 MB)"""

Mode = Literal["batch", "online"]
Projection = Literal["simplex", "renormalise"]
Callback = Callable[[int, float], None]


@dataclass(frozen=True)
class SupervisedParams:
    """Hyperparameters of :func:`train_supervised` (defaults: the chapter's)."""

    eta: float = 0.5  # learning rate
    momentum: float = 0.5  # momentum constant m, 0 <= m < 1
    target_mse: float = 0.2  # stop when the mean squared error (V^2) is <= this
    max_epochs: int = 5000  # passes over the data set; stop there, not converged
    mode: Mode = "batch"
    shuffle: bool = True  # online mode: a fresh permutation every epoch
    batch_size: int = 1  # online mode: samples per update (1 = per-pattern delta rule)
    projection: Projection = "simplex"  # after each update: Euclidean, or clip + divide ("renormalise")
    adaptive: bool = True  # batch mode: undo an epoch that raised the error, halve eta (eta is the maximum)

    def __post_init__(self) -> None:
        problems = []
        if not (np.isfinite(self.eta) and self.eta > 0.0):
            problems.append(f"eta must be a positive number, not {self.eta}")
        if not (np.isfinite(self.momentum) and 0.0 <= self.momentum < 1.0):
            problems.append(f"momentum must be in [0, 1), not {self.momentum}")
        if not (np.isfinite(self.target_mse) and self.target_mse >= 0.0):
            problems.append(f"target_mse must be >= 0 (V^2), not {self.target_mse}")
        if int(self.max_epochs) != self.max_epochs or self.max_epochs < 0:
            problems.append(f"max_epochs must be a whole number >= 0, not {self.max_epochs}")
        if self.mode not in ("batch", "online"):
            problems.append(f'mode must be "batch" or "online", not {self.mode!r}')
        if int(self.batch_size) != self.batch_size or self.batch_size < 1:
            problems.append(f"batch_size must be a whole number >= 1, not {self.batch_size}")
        if self.projection not in ("simplex", "renormalise"):
            problems.append(f'projection must be "simplex" or "renormalise", not {self.projection!r}')
        if problems:
            raise InputError("; ".join(problems))


@dataclass(frozen=True)
class SupervisedResult:
    """What :func:`train_supervised` returns (plain data; rendering lives elsewhere)."""

    network: FuzzyNetwork  # the input network with the learned confidences
    history: FloatArray  # (epochs,) MSE (V^2) of the whole data set after each epoch
    epochs: int  # epochs run
    converged: bool  # final_mse <= target_mse
    final_mse: float  # MSE (V^2) of the returned network on the data set
    initial_mse: float  # MSE (V^2) of the input network on the data set


class _Problem:
    """A data set bound to one network structure, with the firing matrix computed once: the on-line
    mode's mini-batches, row by row (``F @ n``, ``F @ d`` and the two products of ``Defuzzifier.vjp``)."""

    def __init__(self, net: FuzzyNetwork, X: FloatArray, y: FloatArray):
        self.F = net.firing(X)  # (N, P)
        self.target = y
        self.mask = net.mask
        self.defuzz = net.defuzzifier

    def outputs(self, W: FloatArray, F: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
        """(clipped output, defuzzifier output, denominator D) for the rows F."""
        num_c, den_c = self.defuzz.tables(W)
        num = F @ num_c
        den = F @ den_c
        raw = self.defuzz.raw(num, den)
        return self.defuzz.clip(raw), raw, den

    def mse(self, W: FloatArray) -> float:
        out, _, _ = self.outputs(W, self.F)
        return float(np.mean((self.target - out) ** 2))

    def descent(self, W: FloatArray, idx: NDArray[np.intp] | None = None) -> tuple[float, FloatArray]:
        """(MSE over the rows, -dE/dw averaged over them, shape (P, K), zero outside the mask)."""
        F = self.F if idx is None else self.F[idx]
        t = self.target if idx is None else self.target[idx]
        out, raw, den = self.outputs(W, F)
        e = t - out
        return float(np.mean(e**2)), self.defuzz.vjp(F, raw, den, e, self.mask) / F.shape[0]


class _Groups:
    """A data set for the batch epoch: its rows grouped by their firing strengths (rows whose firing rows are
    the same bits have the same output), so that an epoch's sums run over the G distinct firing rows.

    Per group g, once (in data order, ``np.bincount``): the firing row F_g (the columns of ``FgT``; a batch
    epoch holds at most one copy of the firing matrix), the number of rows n_g, their mean target m_g and
    their deviations' sum R_g = sum_i (t_i - m_g) (zero but for rounding); and Q = sum_i (t_i - m_g(i))^2
    over all rows. With the group's output y_g, its clip c_g and e_g = m_g - c_g, the rows' error sum and
    squares are exactly

        S_g = sum_i (t_i - c_g) = n_g e_g + R_g,      sum_i (t_i - c_g)^2 = e_g (S_g + R_g) + sum_i (t_i - m_g)^2,

    so :meth:`descent` is the row-by-row MSE and gradient, summed in another order:

        MSE = (sum_g e_g (S_g + R_g) + Q) / N,    -dE/dw_ck = a_k [ sum_g F_gc u_g z_k - sum_g F_gc u_g y_g ] / N,

    u_g = S_g / D_g (0 where D_g is not > 0). Every sum runs in index order from its first term
    (``np.add.accumulate``; no BLAS), and the compiled form (:func:`~.kernels.grouped_descent`, with
    ``kernels``) sums in the same order: the numpy code's bits. The groups are in the order of their first
    row.
    """

    def __init__(self, net: FuzzyNetwork, X: FloatArray, y: FloatArray, kernels: Any = None):
        F = np.ascontiguousarray(net.firing(X))  # (N, P)
        N, P = F.shape
        keys = F.view(np.dtype((np.void, 8 * P))).ravel()  # a row's bytes
        _, first, inverse = np.unique(keys, return_index=True, return_inverse=True)
        order = np.argsort(first)  # the groups by their first row
        rank = np.empty_like(order)
        rank[order] = np.arange(order.shape[0])
        group = rank[inverse.ravel()]
        G = order.shape[0]
        self.FgT = np.ascontiguousarray(F[first[order]].T)  # (P, G): the distinct firing rows as columns
        del F, keys
        self.count = np.bincount(group, minlength=G).astype(float)
        self.mean = np.bincount(group, weights=y, minlength=G) / self.count
        dev = y - self.mean[group]
        self.resid = np.bincount(group, weights=dev, minlength=G)
        self.square_sum = float(np.add.reduce(dev * dev))  # Q
        self.n_rows = float(N)
        self.mask = net.mask
        self.defuzz = d = net.defuzzifier
        self.kernels = kernels
        if kernels is not None:
            self._work = np.empty((6, max(P, G)))
            rng = d.output_range
            self._clip = (rng is not None, *((float(rng[0]), float(rng[1])) if rng is not None else (0.0, 0.0)))

    def descent(self, W: FloatArray) -> tuple[float, FloatArray]:
        """(MSE over the rows, -dE/dw averaged over them, shape (P, K), zero outside the mask)."""
        d = self.defuzz
        if self.kernels is not None:
            g = np.empty(self.mask.shape)
            has_clip, lo, hi = self._clip
            mse = self.kernels.grouped_descent(
                W, d.areas, d.centres, self.mask, self.FgT, self.count, self.mean, self.resid,
                self.square_sum, self.n_rows, d.fallback, has_clip, lo, hi, self._work, g,
            )  # fmt: skip
            return float(mse), g
        with np.errstate(all="ignore"):
            wa = W * d.areas
            num = _in_order(self.FgT * _in_order(wa * d.centres, 1)[:, None], 0)
            den = _in_order(self.FgT * _in_order(wa, 1)[:, None], 0)
            y = d.raw(num, den)
            e = self.mean - d.clip(y)
            es = self.count * e + self.resid  # S_g
            total = _in_order(e * (es + self.resid), 0) + self.square_sum
            ok = den > 0.0
            u = np.where(ok, es / np.where(ok, den, 1.0), 0.0)
            s1 = _in_order(self.FgT * u, 1)
            s2 = _in_order(self.FgT * (u * y), 1)
            g = np.where(self.mask, d.areas * (s1[:, None] * d.centres - s2[:, None]), 0.0) / self.n_rows
        return float(total / self.n_rows), g


def _in_order(a: FloatArray, axis: int) -> FloatArray:
    """The sums of ``a`` along ``axis`` term by term from the first (``np.add.accumulate``'s last entry)."""
    out: FloatArray = np.take(np.add.accumulate(a, axis=axis), -1, axis=axis)
    return out


def _check_data(net: FuzzyNetwork, X: object, y: object) -> tuple[FloatArray, FloatArray]:
    Xm = net.as_matrix(X)  # type: ignore[arg-type]
    yv = np.asarray(y, dtype=float)
    if yv.ndim != 1 or yv.shape[0] != Xm.shape[0]:
        raise InputError(f"desired outputs must have shape ({Xm.shape[0]},), got {yv.shape}")
    if Xm.shape[0] == 0:
        raise InputError("the training set is empty")
    if not np.isfinite(yv).all():
        raise InputError(f"desired {net.output_name} has {int((~np.isfinite(yv)).sum())} non-finite value(s)")
    return Xm, yv


def error_gradient(net: FuzzyNetwork, X: FloatArray, y: FloatArray) -> tuple[float, FloatArray]:
    """(E, dE/dw) at the network's confidences, E = mean((yhat - y)^2) / 2, dE/dw shape (P, K).

    The unconstrained gradient (no projection), zero outside the mask; computed as a batch epoch of
    :func:`train_supervised` computes it (the rows grouped by their firing).
    """
    Xm, yv = _check_data(net, X, y)
    mse, g = _Groups(net, Xm, yv, compiled_kernels()).descent(net.weights)
    return mse / 2.0, -g


def train_supervised(
    net: FuzzyNetwork,
    X: FloatArray,
    y: FloatArray,
    params: SupervisedParams | None = None,
    rng: np.random.Generator | None = None,
    callback: Callback | None = None,
) -> SupervisedResult:
    """Train ``net``'s confidences on inputs X (N, n_inputs) and desired outputs y (N,).

    Starts from ``net.weights`` (use :func:`.confidences.from_scratch` for the chapter's
    condition (i)), first rescaled onto the constraint set with :func:`.confidences.project`
    (rows of a file whose confidences do not sum to 1 are scaled proportionally); only entries
    inside ``net.mask`` change.  If the start already meets ``target_mse`` no epoch is run.
    ``callback(epoch, mse)`` is called once per epoch, epoch counting from 1.  ``rng`` is needed
    only in online mode with shuffling.  Neither ``net`` nor the arrays passed in are modified.
    """
    p = SupervisedParams() if params is None else params
    Xm, yv = _check_data(net, X, y)
    if p.mode == "online" and p.shuffle and rng is None:
        raise ValueError("online training with shuffle=True needs a numpy.random.Generator")
    batch = p.mode == "batch"
    kernels = compiled_kernels() if batch else None
    groups = _Groups(net, Xm, yv, kernels) if batch else None
    prob = None if batch else _Problem(net, Xm, yv)
    step = _Step(p, net, kernels)
    N = Xm.shape[0]
    W = project(net.weights, net.mask)
    velocity = np.zeros_like(W)
    eta = p.eta
    if groups is not None:
        mse, g = groups.descent(W)
    else:
        assert prob is not None
        mse, g = prob.mse(W), None
    initial = mse
    history: list[float] = []
    converged = mse <= p.target_mse
    epoch = 0
    while not converged and epoch < p.max_epochs:
        epoch += 1
        if groups is not None:
            assert g is not None
            W_try, v_try = step(W, g, velocity, eta)
            mse_try, g_try = groups.descent(W_try)  # the new MSE and the next epoch's gradient in one pass
            if p.adaptive and mse_try > mse:
                # the step overshot: keep the weights, forget the momentum, halve the rate
                eta *= 0.5
                velocity = np.zeros_like(W)
            else:
                W, velocity, mse, g = W_try, v_try, mse_try, g_try
                if p.adaptive:
                    eta = min(p.eta, eta * 1.1)
        else:
            assert prob is not None
            order = rng.permutation(N) if (p.shuffle and rng is not None) else np.arange(N)
            bs = int(p.batch_size)
            for start in range(0, N, bs):
                _, gb = prob.descent(W, order[start : start + bs])
                W, velocity = step(W, gb, velocity, p.eta)
            mse = prob.mse(W)
        history.append(mse)
        if callback is not None:
            callback(epoch, mse)
        converged = mse <= p.target_mse
    return SupervisedResult(
        network=net.with_weights(W),
        history=np.asarray(history, dtype=float),
        epochs=epoch,
        converged=bool(converged),
        final_mse=float(mse),
        initial_mse=float(initial),
    )


class _Step:
    """One delta-rule update with momentum, projected: ``(W, g, velocity, eta) -> (new weights, applied change)``.

    ``proj(W + eta g + m velocity) `` and its difference from ``W``; with ``kernels`` and the simplex
    projection, compiled (:func:`~.kernels.delta_step`: the numbers of the numpy code).
    """

    def __init__(self, p: SupervisedParams, net: FuzzyNetwork, kernels: Any = None):
        self.p, self.mask = p, net.mask
        self.kernels = kernels if p.projection == "simplex" else None
        K = self.mask.shape[-1]
        self._n_valid = self.mask.sum(axis=-1).astype(np.int64)
        self._work = (np.empty(K), np.empty(K), np.empty(K))

    def __call__(self, W: FloatArray, g: FloatArray, velocity: FloatArray, eta: float) -> tuple[FloatArray, FloatArray]:
        p = self.p
        if self.kernels is not None:
            W_new, v_new = np.empty_like(W), np.empty_like(W)
            m, n_valid = self.mask, self._n_valid
            self.kernels.delta_step(W, g, velocity, eta, p.momentum, m, n_valid, W_new, v_new, *self._work)
            return W_new, v_new
        proj = project_simplex if p.projection == "simplex" else project
        W_new = proj(W + eta * g + p.momentum * velocity, self.mask)
        return W_new, W_new - W
