"""The rule-model protocol: what a learner or a controller may use of any rule model.

A rule model maps n named inputs to one output through one or more *blocks*; a block is a flat
neurofuzzy subnetwork (Figure 5.9) with P_i antecedent cells, K_i output sets and a confidence
matrix w_i (P_i, K_i), the only learned parameters.  The flat network (:class:`.FuzzyNetwork`,
also the limiter of Section 5.6.4) has one block; the hierarchy of Section 5.6.3
(:class:`.Hierarchy`, V = V_A (1 + b_B)) has two.  The inputs are whatever the model's partitions
name (sensor readings, the applied voltage, ...): nothing here knows what they measure.

=====================================  =====================================================
member                                 meaning (B points, blocks i)
=====================================  =====================================================
``input_names``                        the inputs, in the column order of X (B, n)
``as_matrix(x)``                       a mapping name -> values or a (B, n) array -> X (B, n);
                                       missing inputs, wrong shapes and NaN raise InputError
``forward(x)``                         the output, (B,)
``evaluate(*values)``                  one point, plain Python (the control loop's hot path)
``firing_blocks(X)``                   firing strengths per block, ((B, P_i), ...)
``weight_blocks``                      the confidences, ((P_i, K_i), ...)
``mask_blocks``                        which consequents each rule may use, ((P_i, K_i), ...)
``grad_blocks(x)``                     d output / d w_i, ((B, P_i, K_i), ...), zero outside the
                                       masks (output clips are treated as the identity)
``with_weight_blocks(blocks)``         a new model of the same kind with these confidences
                                       (entries outside the masks set to 0); the structure and
                                       its caches are shared, only per-cell tables are redone
``blocks``                             the blocks as flat networks (:class:`.FuzzyNetwork`);
                                       their inputs, in order, are the model's
``with_blocks(nets)``                  the model of the same kind over these flat networks
``combine(outputs)``                   the output (B,) from the blocks' outputs ((B,), ...)
``combine_grad(outputs, grads)``       d output / d w_i from the blocks' outputs and their
                                       own gradients ((B, P_i, K_i), ...)
``n_antecedents``, ``n_possible_rules``  sum_i P_i and sum_i P_i K_i (the chapter's rule counts)
=====================================  =====================================================

Models are immutable: a learner holds a model, computes new blocks from ``weight_blocks``,
``mask_blocks`` and ``grad_blocks`` and calls ``with_weight_blocks``; it never needs to know which
kind of model it updates; a controller or an actor evaluates each block and combines the outputs
(``combine``, ``combine_grad``): a flat network's combination is the identity, the hierarchy's the
product of :mod:`.hierarchy`.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import TYPE_CHECKING, Protocol, Self, runtime_checkable

import numpy as np

from ..errors import InputError
from .defuzz import BoolArray
from .membership import FloatArray

if TYPE_CHECKING:
    from .network import FuzzyNetwork

InputLike = Mapping[str, FloatArray] | FloatArray | Sequence[Sequence[float]]


@runtime_checkable
class RuleModel(Protocol):
    """Structural type of every rule model (see the module docstring for the contract)."""

    @property
    def input_names(self) -> tuple[str, ...]: ...

    @property
    def weight_blocks(self) -> tuple[FloatArray, ...]: ...

    @property
    def mask_blocks(self) -> tuple[BoolArray, ...]: ...

    @property
    def n_antecedents(self) -> int: ...

    @property
    def n_possible_rules(self) -> int: ...

    def as_matrix(self, x: InputLike) -> FloatArray: ...

    def forward(self, x: InputLike) -> FloatArray: ...

    def evaluate(self, *values: float) -> float: ...

    def firing_blocks(self, X: FloatArray) -> tuple[FloatArray, ...]: ...

    def grad_blocks(self, x: InputLike) -> tuple[FloatArray, ...]: ...

    def with_weight_blocks(self, blocks: Sequence[FloatArray]) -> Self: ...

    @property
    def blocks(self) -> tuple[FuzzyNetwork, ...]: ...

    def with_blocks(self, blocks: Sequence[FuzzyNetwork]) -> Self: ...

    def combine(self, outputs: Sequence[FloatArray]) -> FloatArray: ...

    def combine_grad(self, outputs: Sequence[FloatArray], grads: Sequence[FloatArray]) -> tuple[FloatArray, ...]: ...


def input_matrix(names: tuple[str, ...], x: InputLike) -> FloatArray:
    """Inputs as a (B, n) float matrix with columns in the order of ``names``; NaN is rejected.

    ``x`` is a mapping name -> values (extra names are ignored) or anything array-like of shape
    (B, n) or (n,).
    """
    n = len(names)
    if isinstance(x, Mapping):
        missing = [name for name in names if name not in x]
        if missing:
            raise InputError(f"missing input(s): {', '.join(missing)} (inputs: {', '.join(names)})")
        cols = [np.asarray(x[name], dtype=float).reshape(-1) for name in names]
        lengths = {len(c) for c in cols}
        if len(lengths) > 1:
            raise InputError("inputs have different lengths")
        X = np.stack(cols, axis=1)
    else:
        X = np.asarray(x, dtype=float)
        if X.ndim == 1:
            X = X[None, :]
        if X.ndim != 2 or X.shape[1] != n:
            raise InputError(f"expected inputs of shape (B, {n}), got {X.shape}")
    if np.isnan(X).any():
        bad = sorted({names[j] for j in np.nonzero(np.isnan(X).any(axis=0))[0]})
        raise InputError(f"input {', '.join(bad)} is NaN; give a number")
    return X


def check_block_count(model: RuleModel, blocks: Sequence[FloatArray]) -> None:
    """Raise ValueError unless ``blocks`` has one array per weight block of ``model``."""
    n = len(model.weight_blocks)
    if len(blocks) != n:
        raise ValueError(f"{type(model).__name__} has {n} weight block(s), got {len(blocks)}")
