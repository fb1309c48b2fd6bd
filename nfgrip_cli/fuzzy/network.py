"""The flat neurofuzzy network of the chapter's Figure 5.9 (numpy only).

Layers, for inputs x_1..x_n (batched over a leading axis B):

* fuzzification: grades mu_ij(x_i) of each input's sets (:mod:`.membership`);
* rule layer: one cell per antecedent, c = (j_1, ..., j_n) in row-major order (the first input
  varies slowest), firing strength F_c = prod_i mu_{i j_i}(x_i) (product AND);
* defuzzification (:class:`.defuzz.Defuzzifier`): confidence-weighted centre of sums over the
  output sets k with centres z_k and areas a_k (all 1 unless widths are given):

      y = sum_c F_c sum_k w_ck a_k z_k  /  sum_c F_c sum_k w_ck a_k

  (with equal areas and confidences summing to 1 this is the weighted mean of centres).  When no
  rule fires (an uncovered cell, or all its confidences zero) the output is ``fallback`` (0 V: the
  worm drive holds the fingers).

The confidences w (P, K) are the only learned parameters; ``mask`` (P, K) marks the consequents a
rule may use (the ones listed in the file).  ``grad_weights`` returns dy/dw:

      dy/dw_ck = F_c a_k (z_k - y) / D,   D = sum_c F_c sum_k w_ck a_k.

The inputs are whatever the partitions name: the gripper controller's slip and force, the
limiter's force and applied voltage (Table 5.6), subnetwork B's acceleration.  A network is a
:class:`.model.RuleModel` with one weight block.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Sequence
from dataclasses import dataclass
from functools import cached_property

import numpy as np

from ..errors import InputError
from .defuzz import BoolArray, Defuzzifier
from .membership import FloatArray, Partition
from .model import InputLike, check_block_count, input_matrix

_BLOCK_ELEMENTS = 1 << 17  # firing strengths per row block in ``forward`` (1 MiB of float64)
_ScalarTables = tuple[list[float], list[float], list[int], float, tuple[float, float] | None]
# structure-only caches: :meth:`FuzzyNetwork.with_weights` hands them to the new network
_STRUCTURE_CACHES = ("defuzzifier", "_strides")


@dataclass(frozen=True)
class FuzzyNetwork:
    """A flat neurofuzzy network (Figure 5.9): n inputs -> one output, confidences learned.

    ==================  ==========  =======================================================
    field               shape       meaning
    ==================  ==========  =======================================================
    ``inputs``          n           one :class:`.Partition` per input (name, range, sets)
    ``output_name``                 e.g. ``voltage``; ``output_unit`` e.g. ``V``
    ``output_names``    K           the output sets' names
    ``centres``         (K,)        z_k, output units
    ``areas``           (K,)        a_k (1 unless the sets have widths)
    ``weights``         (P, K)      confidences w_ck, P = prod_i N_i cells in row-major order
    ``mask``            (P, K)      consequents each cell may use (0 weight elsewhere)
    ``output_range``                clip of y, or None
    ``fallback``                    y when nothing fires
    ==================  ==========  =======================================================

    Output y = sum_c F_c n_c / sum_c F_c d_c with n_c = sum_k w_ck a_k z_k and
    d_c = sum_k w_ck a_k (see :mod:`.defuzz`), F_c = prod_i mu_{i j_i}(x_i).

    API: ``forward(x)`` (B,) and ``evaluate(*values)`` (one point, plain Python, the hot path);
    ``firing(X)`` (B, P); ``forward_with_firing(X)`` (y, F, D); ``grad_weights(x)`` dy/dw
    (B, P, K); ``with_weights(w)`` a new network sharing this one's structure caches;
    ``as_matrix(x)`` for mappings or arrays.  As a :class:`.model.RuleModel` it has one block:
    ``weight_blocks == (weights,)`` and so on.
    """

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

    @property
    def n_antecedents(self) -> int:
        """Antecedent cells P (the chapter's "combinations in the antecedent part")."""
        return self.n_cells

    @property
    def n_possible_rules(self) -> int:
        """P K: every (antecedent, consequent) pair (the chapter's "possible number of rules")."""
        return self.n_cells * len(self.output_names)

    def cell_labels(self) -> list[tuple[str, ...]]:
        return list(itertools.product(*(p.names for p in self.inputs)))

    def covered(self) -> BoolArray:
        return np.asarray(self.mask.any(axis=1), dtype=bool)

    @cached_property
    def defuzzifier(self) -> Defuzzifier:
        return Defuzzifier(self.centres, self.areas, self.fallback, self.output_range)

    @cached_property
    def _strides(self) -> list[int]:
        """Cell-index stride of each input (row-major)."""
        shape = self.shape
        return [math.prod(shape[i + 1 :]) for i in range(len(shape))]

    def with_weights(self, weights: FloatArray) -> FuzzyNetwork:
        """The same network with confidences ``weights`` (P, K), zeroed outside the mask.

        The new network shares the partitions and the structure-only caches (defuzzifier,
        strides); only the per-cell tables are recomputed, here rather than on first use (an
        on-line learner calls this every control period and then evaluates once).
        """
        w = np.asarray(weights, dtype=float)
        if w.shape != self.weights.shape:
            raise ValueError(f"weights shape {w.shape} != {self.weights.shape}")
        new = FuzzyNetwork(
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
        cache, shared = self.__dict__, new.__dict__
        for key in _STRUCTURE_CACHES:
            if key in cache:
                shared[key] = cache[key]
        # fill the cached_property slots directly: cheaper than its first, locked, lookup
        num_c, den_c = shared["cell_tables"] = new.defuzzifier.tables(new.weights)
        shared["_scalar_tables"] = (num_c.tolist(), den_c.tolist(), new._strides, new.fallback, new.output_range)
        return new

    # ---------------------------------------------------------------- the rule-model protocol
    @property
    def weight_blocks(self) -> tuple[FloatArray, ...]:
        return (self.weights,)

    @property
    def mask_blocks(self) -> tuple[BoolArray, ...]:
        return (self.mask,)

    def with_weight_blocks(self, blocks: Sequence[FloatArray]) -> FuzzyNetwork:
        check_block_count(self, blocks)
        return self.with_weights(blocks[0])

    def firing_blocks(self, X: FloatArray) -> tuple[FloatArray, ...]:
        return (self.firing(X),)

    @property
    def blocks(self) -> tuple[FuzzyNetwork, ...]:
        return (self,)

    def with_blocks(self, blocks: Sequence[FuzzyNetwork]) -> FuzzyNetwork:
        """The model of this kind over ``blocks``: the one network itself."""
        (net,) = blocks
        return net

    def combine(self, outputs: Sequence[FloatArray]) -> FloatArray:
        """The output from the blocks' outputs: one block, its output."""
        return outputs[0]

    def combine_grad(self, outputs: Sequence[FloatArray], grads: Sequence[FloatArray]) -> tuple[FloatArray, ...]:
        """d output / d w from the blocks' outputs and gradients: one block, its gradient."""
        return (grads[0],)

    def grad_blocks(self, x: InputLike) -> tuple[FloatArray, ...]:
        return (self.grad_weights(x),)

    # ---------------------------------------------------------------- batched
    def as_matrix(self, x: InputLike) -> FloatArray:
        """Inputs as a (B, n) float matrix, columns in input order; NaN is rejected."""
        return input_matrix(self.input_names, x)

    def firing(self, X: FloatArray) -> FloatArray:
        """Rule firing strengths F, shape (B, P)."""
        B = X.shape[0]
        F = self.inputs[0].grades(X[:, 0])
        for i in range(1, self.n_inputs):
            mu = self.inputs[i].grades(X[:, i])
            F = (F[:, :, None] * mu[:, None, :]).reshape(B, -1)
        return F

    def firing_one(self, values: Sequence[float]) -> FloatArray:
        """:meth:`firing` of one point (Python floats, in input order) as a (1, P) array, bit for bit.

        The grades come from :meth:`.Partition.grades_list` and the products are formed in the same order
        (input by input); only the cells where every grade is non-zero are multiplied out (the others
        are ``0.0`` either way: the grades are never negative, never ``-0.0``). Falls back to
        :meth:`firing` for a partition with an irregular set.
        """
        grades = [p.grades_list(v) for p, v in zip(self.inputs, values, strict=True)]
        if any(g is None for g in grades):
            return self.firing(np.array([values], dtype=float))
        terms: list[tuple[int, float]] = [(0, 1.0)]
        first = True
        for g, stride in zip(grades, self._strides, strict=True):
            assert g is not None
            nonzero = [(j, m) for j, m in enumerate(g) if m != 0.0]
            if first:  # the first input's grades are the products so far (no 1.0 * m)
                terms = [(j * stride, m) for j, m in nonzero]
                first = False
            else:
                terms = [(c + j * stride, f * m) for c, f in terms for j, m in nonzero]
        F = np.zeros((1, self.weights.shape[0]))
        for c, f in terms:
            F[0, c] = f
        return F

    @cached_property
    def cell_tables(self) -> tuple[FloatArray, FloatArray]:
        """Per cell: sum_k w a z (numerator) and sum_k w a (denominator) of the defuzzifier, (P,) each."""
        return self.defuzzifier.tables(self.weights)

    @cached_property
    def _scalar_tables(self) -> _ScalarTables:
        """For :meth:`evaluate`: the per-cell sums and the strides as plain lists, fallback and clip."""
        num_c, den_c = self.cell_tables
        return num_c.tolist(), den_c.tolist(), self._strides, self.fallback, self.output_range

    def forward(self, x: InputLike) -> FloatArray:
        """Output y, shape (B,).

        Large batches go through in row blocks of about a megabyte of firing strengths, so the
        temporaries stay in cache (every row's arithmetic is the same as in one block).
        """
        X = self.as_matrix(x)
        num_c, den_c = self.cell_tables
        finish = self.defuzzifier.finish
        rows = max(512, _BLOCK_ELEMENTS // max(1, self.n_cells) // 256 * 256)
        if X.shape[0] <= rows:
            F = self.firing(X)
            return finish(F @ num_c, F @ den_c)
        y = np.empty(X.shape[0])
        for start in range(0, X.shape[0], rows):
            F = self.firing(X[start : start + rows])
            y[start : start + rows] = finish(F @ num_c, F @ den_c)
        return y

    def forward_with_firing(self, X: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
        """(y, F, D) for learners: output, firing strengths and the defuzzifier's denominator."""
        F = self.firing(X)
        num_c, den_c = self.cell_tables
        den = F @ den_c
        return self.defuzzifier.finish(F @ num_c, den), F, den

    def grad_weights(self, x: InputLike) -> FloatArray:
        """dy/dw, shape (B, P, K); zero where the mask forbids a consequent or nothing fired.

        The output clip (``output_range``) is ignored: this is the gradient of the defuzzifier.
        """
        X = self.as_matrix(x)
        F = self.firing(X)
        num_c, den_c = self.cell_tables
        den = F @ den_c
        num = F @ num_c
        d = self.defuzzifier
        return d.grad(F, d.raw(num, den), den, self.mask)

    # ---------------------------------------------------------------- scalar fast path
    def evaluate(self, *values: float) -> float:
        """One point, positional in input order, in plain Python (the controller's hot path).

        Only the sets an input value touches are visited; two inputs take an unrolled loop with
        the same arithmetic, in the same order, as the general one.
        """
        num_l, den_l, strides, fallback, clip = self._scalar_tables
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
        # Defuzzifier.finish for one point, inline (see :mod:`.defuzz`)
        y = num / den if den > 0.0 else fallback
        if clip is not None:
            lo, hi = clip
            y = lo if y < lo else hi if y > hi else y
        return y
