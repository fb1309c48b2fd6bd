"""The flat neurofuzzy network of the chapter's Figure 5.9 (numpy only).

Layers, for inputs x_1..x_n (batched over a leading axis B):

* fuzzification: grades mu_ij(x_i) of each input's sets (:mod:`.membership`);
* rule layer: one cell per antecedent, c = (j_1, ..., j_n) in row-major order (the first input
  varies slowest), firing strength F_c = prod_i mu_{i j_i}(x_i) (product AND);
* defuzzification: confidence-weighted centre of sums over the output sets k with centres z_k and
  areas a_k (all 1 unless widths are given):

      y = sum_c F_c sum_k w_ck a_k z_k  /  sum_c F_c sum_k w_ck a_k

  (with equal areas and confidences summing to 1 this is the weighted mean of centres).  When no
  rule fires (an uncovered cell, or all its confidences zero) the output is ``fallback`` (0 V: the
  worm drive holds the fingers).

The confidences w (P, K) are the only learned parameters; ``mask`` (P, K) marks the consequents a
rule may use (the ones listed in the file).  ``grad_weights`` returns dy/dw:

      dy/dw_ck = F_c a_k (z_k - y) / D,   D = sum_c F_c sum_k w_ck a_k.
"""

from __future__ import annotations

import itertools
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from functools import cached_property

import numpy as np
from numpy.typing import NDArray

from ..errors import InputError
from .membership import FloatArray, Partition

BoolArray = NDArray[np.bool_]
_BLOCK_ELEMENTS = 1 << 17  # firing strengths per row block in ``forward`` (1 MiB of float64)


@dataclass(frozen=True)
class FuzzyNetwork:
    inputs: tuple[Partition, ...]
    output_name: str
    output_names: tuple[str, ...]
    centres: FloatArray  # (K,)
    areas: FloatArray  # (K,)
    weights: FloatArray  # (P, K) confidences
    mask: BoolArray  # (P, K) which consequents each cell may use
    output_range: tuple[float, float] | None = None
    output_unit: str = ""
    fallback: float = 0.0

    # ---------------------------------------------------------------- structure
    @property
    def n_inputs(self) -> int:
        return len(self.inputs)

    @property
    def input_names(self) -> tuple[str, ...]:
        return tuple(p.name for p in self.inputs)

    @property
    def shape(self) -> tuple[int, ...]:
        return tuple(p.size for p in self.inputs)

    @property
    def n_cells(self) -> int:
        return int(np.prod(self.shape))

    def cell_labels(self) -> list[tuple[str, ...]]:
        return list(itertools.product(*(p.names for p in self.inputs)))

    def covered(self) -> BoolArray:
        return np.asarray(self.mask.any(axis=1), dtype=bool)

    def with_weights(self, weights: FloatArray) -> FuzzyNetwork:
        w = np.asarray(weights, dtype=float)
        if w.shape != self.weights.shape:
            raise ValueError(f"weights shape {w.shape} != {self.weights.shape}")
        return FuzzyNetwork(
            self.inputs,
            self.output_name,
            self.output_names,
            self.centres,
            self.areas,
            np.where(self.mask, w, 0.0),
            self.mask,
            self.output_range,
            self.output_unit,
            self.fallback,
        )

    # ---------------------------------------------------------------- batched
    def as_matrix(self, x: Mapping[str, FloatArray] | FloatArray | Sequence[Sequence[float]]) -> FloatArray:
        """Inputs as a (B, n) float matrix, columns in input order; NaN is rejected."""
        if isinstance(x, Mapping):
            missing = [n for n in self.input_names if n not in x]
            if missing:
                raise InputError(f"missing input(s): {', '.join(missing)} (inputs: {', '.join(self.input_names)})")
            cols = [np.asarray(x[n], dtype=float).reshape(-1) for n in self.input_names]
            lengths = {len(c) for c in cols}
            if len(lengths) > 1:
                raise InputError("inputs have different lengths")
            X = np.stack(cols, axis=1)
        else:
            X = np.asarray(x, dtype=float)
            if X.ndim == 1:
                X = X[None, :]
            if X.ndim != 2 or X.shape[1] != self.n_inputs:
                raise InputError(f"expected inputs of shape (B, {self.n_inputs}), got {X.shape}")
        if np.isnan(X).any():
            bad = sorted({self.input_names[j] for j in np.nonzero(np.isnan(X).any(axis=0))[0]})
            raise InputError(f"input {', '.join(bad)} is NaN; give a number")
        return X

    def firing(self, X: FloatArray) -> FloatArray:
        """Rule firing strengths F, shape (B, P)."""
        B = X.shape[0]
        F = self.inputs[0].grades(X[:, 0])
        for i in range(1, self.n_inputs):
            mu = self.inputs[i].grades(X[:, i])
            F = (F[:, :, None] * mu[:, None, :]).reshape(B, -1)
        return F

    @cached_property
    def _num_den(self) -> tuple[FloatArray, FloatArray]:
        """Per cell: sum_k w a z (numerator) and sum_k w a (denominator) of the defuzzifier."""
        wa = self.weights * self.areas[None, :]
        return wa @ self.centres, wa.sum(axis=1)

    @cached_property
    def _scalar_tables(self) -> tuple[list[float], list[float], list[int]]:
        """The per-cell sums and the cell-index strides as plain Python lists, for :meth:`evaluate`."""
        num_c, den_c = self._num_den
        strides = [int(np.prod(self.shape[i + 1 :])) for i in range(self.n_inputs)]
        return num_c.tolist(), den_c.tolist(), strides

    def _finish(self, num: FloatArray, den: FloatArray) -> FloatArray:
        with np.errstate(divide="ignore", invalid="ignore"):
            y = np.where(den > 0.0, num / np.where(den > 0.0, den, 1.0), self.fallback)
        if self.output_range is not None:
            y = np.clip(y, *self.output_range)
        return y

    def forward(self, x: Mapping[str, FloatArray] | FloatArray) -> FloatArray:
        """Output y, shape (B,).

        Large batches go through in row blocks of about a megabyte of firing strengths, so the
        temporaries stay in cache (every row's arithmetic is the same as in one block).
        """
        X = self.as_matrix(x)
        num_c, den_c = self._num_den
        rows = max(512, _BLOCK_ELEMENTS // max(1, self.n_cells) // 256 * 256)
        if X.shape[0] <= rows:
            F = self.firing(X)
            return self._finish(F @ num_c, F @ den_c)
        y = np.empty(X.shape[0])
        for start in range(0, X.shape[0], rows):
            F = self.firing(X[start : start + rows])
            y[start : start + rows] = self._finish(F @ num_c, F @ den_c)
        return y

    def forward_with_firing(self, X: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
        """(y, F, D) for learners: output, firing strengths and the defuzzifier's denominator."""
        F = self.firing(X)
        num_c, den_c = self._num_den
        den = F @ den_c
        return self._finish(F @ num_c, den), F, den

    def grad_weights(self, x: Mapping[str, FloatArray] | FloatArray) -> FloatArray:
        """dy/dw, shape (B, P, K); zero where the mask forbids a consequent or nothing fired.

        The output clip (``output_range``) is ignored: this is the gradient of the defuzzifier.
        """
        X = self.as_matrix(x)
        F = self.firing(X)
        num_c, den_c = self._num_den
        den = F @ den_c
        num = F @ num_c
        safe = np.where(den > 0.0, den, 1.0)
        y = np.where(den > 0.0, num / safe, self.fallback)
        g = F[:, :, None] * (self.areas[None, None, :] * (self.centres[None, None, :] - y[:, None, None]))
        g = g / safe[:, None, None]
        g = np.where((den > 0.0)[:, None, None] & self.mask[None, :, :], g, 0.0)
        return g

    # ---------------------------------------------------------------- scalar fast path
    def evaluate(self, *values: float) -> float:
        """One point, positional in input order, in plain Python (the controller's hot path).

        Only the sets an input value touches are visited; two inputs (the gripper's slip and force)
        take an unrolled loop with the same arithmetic, in the same order, as the general one.
        """
        num_l, den_l, strides = self._scalar_tables
        parts = self.inputs
        if len(values) != len(parts):
            raise InputError(f"expected {self.n_inputs} inputs ({', '.join(self.input_names)}), got {len(values)}")
        num = 0.0
        den = 0.0
        if len(parts) == 2:
            v0, v1 = values
            if v0 != v0 or v1 != v1:
                raise InputError(f"input {parts[0 if v0 != v0 else 1].name} is NaN; give a number")
            g1 = parts[1].grades_scalar(v1)
            s0 = strides[0]
            for j0, m0 in parts[0].grades_scalar(v0):
                base = j0 * s0
                for j1, m1 in g1:
                    f = m0 * m1
                    num += f * num_l[base + j1]
                    den += f * den_l[base + j1]
        else:
            terms: list[tuple[int, float]] = [(0, 1.0)]
            for part, stride, v in zip(parts, strides, values, strict=True):
                if v != v:
                    raise InputError(f"input {part.name} is NaN; give a number")
                g = part.grades_scalar(v)
                terms = [(c + j * stride, f * m) for c, f in terms for j, m in g]
            for c, f in terms:
                num += f * num_l[c]
                den += f * den_l[c]
        y = num / den if den > 0.0 else self.fallback
        if self.output_range is not None:
            lo, hi = self.output_range
            y = lo if y < lo else hi if y > hi else y
        return y
