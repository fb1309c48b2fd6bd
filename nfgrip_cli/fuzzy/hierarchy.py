"""The hierarchical controller of Section 5.6.3 (Figure 5.18): V = V_A (1 + b_B).

Two flat subnetworks, each with its own rule base and confidences, whose outputs are multiplied
(not fed into a third network, as in the "traditional" hierarchy of Figure 5.17):

=========  ==================================  ================================  ==========
signal     meaning                             from                              shape
=========  ==================================  ================================  ==========
x_A        A's inputs (slip, force)            columns 0 .. n_A - 1 of X         (B, n_A)
x_B        B's inputs (acceleration)           columns n_A .. n_A + n_B - 1      (B, n_B)
V_A        A's output (voltage, V; Table 5.4)  ``a.forward(x_A)``                (B,)
y_B        B's output (increase, %; Table 5.5) ``b.forward(x_B)``                (B,)
b_B        y_B as a fraction                   s y_B, s = ``scale``               (B,)
V          the hierarchy's output (V)          V_A (1 + s y_B), clipped to       (B,)
                                               ``output_range`` if given
=========  ==================================  ================================  ==========

The scale s comes from B's output unit: ``"%"`` -> 0.01, any other unit -> 1 (B's output is then
taken to be a fraction already).  The inputs are A's followed by B's; an input name may not appear
in both.  The subnetworks' own output clips (if any) apply to V_A and y_B; ``output_range`` (the
motor's -5..5 V) applies to V.

As a :class:`.model.RuleModel` the hierarchy has two weight blocks, (w_A (P_A, K_A), w_B (P_B, K_B)),
and its gradient is the chain rule through the product (clips treated as the identity):

    dV/dw_A = (1 + s y_B) dV_A/dw_A,        dV/dw_B = V_A s dy_B/dw_B.

The combination is written once, here: ``combine`` (V from (V_A, y_B), batched), ``combine_grad`` (the
two gradients from the subnetworks') and ``combine_one`` (one point on Python floats, ``evaluate``'s).
Every user (the controllers' exact batch, the on-line actor) calls them; ``learn/kernels.py`` holds
their compiled one-point forms and ``sim/kernels.py`` the batched simulator's ``combine``, tested against
them byte for byte.

Rule counts: ``n_antecedents`` = P_A + P_B and ``n_possible_rules`` = P_A K_A + P_B K_B; with
Tables 5.4 and 5.5, 20 + 7 = 27 and 20 x 8 + 7 x 4 = 160 + 28 = 188, the chapter's 188.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from functools import cached_property

import numpy as np

from ..errors import InputError
from .defuzz import BoolArray
from .membership import FloatArray
from .model import InputLike, check_block_count, input_matrix
from .network import FuzzyNetwork

# structure-only caches: :meth:`Hierarchy.with_weight_blocks` hands them to the new hierarchy
_STRUCTURE_CACHES = ("input_names", "scale", "_n_a")


def fraction_scale(unit: str) -> float:
    """Factor that turns an output in ``unit`` into a fraction: 0.01 for ``"%"``, else 1."""
    return 0.01 if unit.strip() == "%" else 1.0


@dataclass(frozen=True)
class Hierarchy:
    """V = V_A (1 + s y_B): subnetwork ``a`` scaled by the fractional increase of subnetwork ``b``."""

    a: FuzzyNetwork  # subnetwork A: the base output V_A (Table 5.4: slip, force -> voltage)
    b: FuzzyNetwork  # subnetwork B: the increase y_B (Table 5.5: acceleration -> %)
    output_range: tuple[float, float] | None = None  # clip of V, e.g. (-5.0, 5.0) V

    def __post_init__(self) -> None:
        shared = [name for name in self.a.input_names if name in self.b.input_names]
        if shared:
            raise InputError(
                f"subnetworks A and B both have input(s) {', '.join(shared)}: the hierarchy's inputs are "
                "A's followed by B's, so their names must differ"
            )
        if self.output_range is not None:
            lo, hi = self.output_range
            if not (math.isfinite(lo) and math.isfinite(hi) and lo < hi):
                raise InputError(f"output_range must be two finite numbers lo < hi, not {self.output_range}")

    # ---------------------------------------------------------------- structure
    @cached_property
    def input_names(self) -> tuple[str, ...]:
        return self.a.input_names + self.b.input_names

    @property
    def n_inputs(self) -> int:
        return len(self.input_names)

    @cached_property
    def _n_a(self) -> int:
        return self.a.n_inputs

    @cached_property
    def scale(self) -> float:
        """s: B's output unit to a fraction (``"%"`` -> 0.01, otherwise 1)."""
        return fraction_scale(self.b.output_unit)

    @property
    def output_name(self) -> str:
        return self.a.output_name

    @property
    def output_unit(self) -> str:
        return self.a.output_unit

    @property
    def n_antecedents(self) -> int:
        return self.a.n_antecedents + self.b.n_antecedents

    @property
    def n_possible_rules(self) -> int:
        return self.a.n_possible_rules + self.b.n_possible_rules

    # ---------------------------------------------------------------- the rule-model protocol
    @property
    def weight_blocks(self) -> tuple[FloatArray, ...]:
        return (self.a.weights, self.b.weights)

    @property
    def mask_blocks(self) -> tuple[BoolArray, ...]:
        return (self.a.mask, self.b.mask)

    @property
    def blocks(self) -> tuple[FuzzyNetwork, ...]:
        """(A, B): the subnetworks, whose inputs are the hierarchy's in order."""
        return (self.a, self.b)

    def with_blocks(self, blocks: Sequence[FuzzyNetwork]) -> Hierarchy:
        """A hierarchy with this one's output clip over the subnetworks ``blocks`` = (A, B)."""
        a, b = blocks
        return Hierarchy(a, b, self.output_range)

    def combine(self, outputs: Sequence[FloatArray]) -> FloatArray:
        """V = V_A (1 + s y_B) (B,), clipped to ``output_range``, from ``outputs`` = (V_A, y_B)."""
        va, yb = outputs
        v = va * (1.0 + self.scale * yb)
        return v if self.output_range is None else np.clip(v, *self.output_range)

    def combine_grad(self, outputs: Sequence[FloatArray], grads: Sequence[FloatArray]) -> tuple[FloatArray, ...]:
        """(dV/dw_A, dV/dw_B) = ((1 + s y_B) dV_A/dw_A, V_A s dy_B/dw_B) from ``outputs`` = (V_A, y_B) (B,)
        and ``grads`` = (dV_A/dw_A (B, P_A, K_A), dy_B/dw_B (B, P_B, K_B))."""
        va, yb = outputs
        ga, gb = grads
        return ga * (1.0 + self.scale * yb)[:, None, None], gb * (va * self.scale)[:, None, None]

    def combine_one(self, va: float, yb: float) -> float:
        """:meth:`combine` of one point on Python floats (the clip as ``FuzzyNetwork.evaluate`` clips)."""
        v = va * (1.0 + self.scale * yb)
        if self.output_range is not None:
            lo, hi = self.output_range
            v = lo if v < lo else hi if v > hi else v
        return v

    def with_weight_blocks(self, blocks: Sequence[FloatArray]) -> Hierarchy:
        """A new hierarchy with confidences (w_A, w_B); the subnetworks' structure caches are shared."""
        check_block_count(self, blocks)
        new = Hierarchy(self.a.with_weights(blocks[0]), self.b.with_weights(blocks[1]), self.output_range)
        cache, shared = self.__dict__, new.__dict__
        for key in _STRUCTURE_CACHES:
            if key in cache:
                shared[key] = cache[key]
        return new

    def as_matrix(self, x: InputLike) -> FloatArray:
        """Inputs as a (B, n_A + n_B) matrix, A's columns then B's; NaN is rejected."""
        return input_matrix(self.input_names, x)

    def _split(self, X: FloatArray) -> tuple[FloatArray, FloatArray]:
        n = self._n_a
        return X[:, :n], X[:, n:]

    def forward_parts(self, x: InputLike) -> tuple[FloatArray, FloatArray, FloatArray]:
        """(V, V_A, y_B), each (B,): the output and the two subnetworks' outputs (y_B in B's unit)."""
        XA, XB = self._split(self.as_matrix(x))
        va = self.a.forward(XA)
        yb = self.b.forward(XB)
        return self.combine((va, yb)), va, yb

    def forward(self, x: InputLike) -> FloatArray:
        """Output V, shape (B,)."""
        return self.forward_parts(x)[0]

    def firing_blocks(self, X: FloatArray) -> tuple[FloatArray, ...]:
        """(F_A (B, P_A), F_B (B, P_B)) for inputs X (B, n_A + n_B)."""
        XA, XB = self._split(X)
        return self.a.firing(XA), self.b.firing(XB)

    def grad_blocks(self, x: InputLike) -> tuple[FloatArray, ...]:
        """(dV/dw_A (B, P_A, K_A), dV/dw_B (B, P_B, K_B)) by the chain rule; zero outside the masks."""
        XA, XB = self._split(self.as_matrix(x))
        outputs = (self.a.forward(XA), self.b.forward(XB))
        return self.combine_grad(outputs, (self.a.grad_weights(XA), self.b.grad_weights(XB)))

    # ---------------------------------------------------------------- scalar fast path
    def evaluate(self, *values: float) -> float:
        """One point, positional (A's inputs then B's), in plain Python: the subnetworks' ``evaluate``."""
        n = self._n_a
        if len(values) != n + self.b.n_inputs:
            raise InputError(f"expected {self.n_inputs} inputs ({', '.join(self.input_names)}), got {len(values)}")
        return self.combine_one(self.a.evaluate(*values[:n]), self.b.evaluate(*values[n:]))
