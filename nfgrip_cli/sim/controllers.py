"""Closed-loop controllers: small frozen dataclasses over rule models (numpy only; picklable).

A controller is called once per control period with the loop signals (``(B,)`` arrays keyed as in
:data:`~nfgrip_cli.sim.signals.LOOP_SIGNALS`) and returns a voltage or an
:class:`~nfgrip_cli.sim.setup.Action`. These are plain data (a closure cannot go to a process pool or
a Ray worker), so a grid of runs can be shipped to other processes.

* :class:`NetworkController` — the voltage is a rule model's output on the signals its inputs name
  (Figure 5.9's flat network, Table 5.3's three-input one, or the hierarchy of Section 5.6.3);
* :class:`LimiterController` — Figure 5.21: controller (1) sets the voltage; controller (2), a rule model
  of force and applied voltage (Table 5.6), gives ``|a_max|``, which limits the arm.

Units are checked when a controller is built: every input must be a loop signal in the loop's unit,
and the output must be what the loop takes (V for a voltage, m/s^2 for ``|a_max|``); a mismatch (e.g.
Table 5.5's "% increase" driving the motor) is refused with the mismatch named.

Exactness: a batch takes the same arithmetic, in the same order, as the plain-Python scalar path
(:meth:`FuzzyNetwork.evaluate`) element by element (:func:`exact_forward`), so an element of a batch
gets exactly the voltages it would get alone (a BLAS matrix product would not: its summation order
depends on the batch size). A big batch runs it compiled (:func:`nfgrip_cli.sim.kernels.exact_forward`, the
same numbers; the model's arguments made once by :func:`forward_layout`).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any, Literal

import numpy as np

from ..errors import InputError
from ..fuzzy import FuzzyNetwork
from ..fuzzy.hierarchy import Hierarchy
from ..fuzzy.membership import FloatArray
from .jit import sim_kernels
from .setup import Action
from .signals import LOOP_SIGNALS, canonical_unit

SENSORS = ("slip", "force", "acceleration")


def _input_units(model: Any) -> list[tuple[str, str]]:
    return [(p.name, p.unit) for block in model.blocks for p in block.inputs]


def check_units(model: Any, label: str, output_unit: str, role: str) -> None:
    """Refuse a model whose inputs are not loop signals in the loop's units, or whose output unit is wrong."""
    problems = []
    for name, unit in _input_units(model):
        if name not in LOOP_SIGNALS:
            problems.append(f"input {name!r} is not a signal of the loop ({', '.join(LOOP_SIGNALS)})")
        elif unit and canonical_unit(unit) != LOOP_SIGNALS[name]:
            problems.append(f"input {name!r} is in {unit!r}, the loop gives {LOOP_SIGNALS[name]!r}")
    unit = canonical_unit(getattr(model, "output_unit", "") or "")
    if unit and unit != output_unit:
        problems.append(f"its output is in {unit!r}; {role} needs {output_unit!r}")
    if problems:
        raise InputError(f"{label}: cannot be used as {role}: " + "; ".join(problems))


def _column_blocks(model: Any) -> list[tuple[FuzzyNetwork, slice]]:
    """The model's blocks, each with its columns of X (the blocks' inputs, in order, are the model's)."""
    out, at = [], 0
    for block in model.blocks:
        out.append((block, slice(at, at + block.n_inputs)))
        at += block.n_inputs
    return out


def exact_forward(model: Any, X: FloatArray) -> FloatArray:
    """``model.evaluate`` on every row of ``X`` (B, n), vectorised, bit for bit (independent of B).

    Each block's output is its defuzzifier's ``finish_in_order`` (the scalar path's sums, in its order;
    a BLAS product would add in an order that depends on the batch size), and the model combines them
    (``combine``: a network's is its one output, the hierarchy's the scalar path's product). A flat
    network or a hierarchy with regular input sets runs on the compiled kernel
    (:func:`nfgrip_cli.sim.kernels.exact_forward`, the same numbers) when :func:`.jit.sim_kernels` gives it.
    """
    kern = sim_kernels(len(X))
    if kern is not None:
        lay = forward_layout(model)
        if lay is not None:
            return lay.run(kern, X)
    return numpy_forward(model, X)


def numpy_forward(model: Any, X: FloatArray) -> FloatArray:
    """:func:`exact_forward` on numpy (the reference the kernel is held to)."""
    outputs = []
    for block, cols in _column_blocks(model):
        num_c, den_c = block.cell_tables
        outputs.append(block.defuzzifier.finish_in_order(block.firing(X[:, cols]), np.stack([num_c, den_c], axis=1)))
    return model.combine(outputs)


@dataclass(frozen=True, eq=False)
class ForwardLayout:
    """A rule model as the arguments of :func:`nfgrip_cli.sim.kernels.exact_forward` (numpy arrays; see there).

    Per input (in the model's column order): its range and its sets' ``Partition._kernel`` (padded to the
    widest input); per block: its first column and input count, its cell tables ``(T, blocks, P)`` (padded
    with zeros; T = 1: one model), fallback and clip; the hierarchy's scale and clip.
    """

    n_inputs: int
    inputs: tuple[Any, ...]
    """(in_lo, in_hi, n_sets, set_a, set_da, set_c, set_dc, first, n_inputs)"""
    num: FloatArray
    den: FloatArray
    outputs: tuple[Any, ...]
    """(fallback, has_clip, clip_lo, clip_hi, hierarchy, scale, h_clip, h_lo, h_hi)"""

    def stacked(self, tables: Sequence[FloatArray]) -> ForwardLayout:
        """This layout with row ``b``'s own cell tables: ``tables[k]`` (B, P_k, 2) for block ``k``."""
        T, width = tables[0].shape[0], self.num.shape[2]
        num, den = np.zeros((T, len(tables), width)), np.zeros((T, len(tables), width))
        for k, tab in enumerate(tables):
            num[:, k, : tab.shape[1]] = tab[:, :, 0]
            den[:, k, : tab.shape[1]] = tab[:, :, 1]
        return ForwardLayout(self.n_inputs, self.inputs, num, den, self.outputs)

    def run(self, kern: Any, X: FloatArray) -> FloatArray:
        """The kernel's outputs for the rows of ``X`` (B, n)."""
        X = np.ascontiguousarray(X, dtype=float)
        if X.ndim != 2 or X.shape[1] != self.n_inputs:
            raise InputError(f"expected inputs of shape (B, {self.n_inputs}), got {X.shape}")
        if self.num.shape[0] > 1 and X.shape[0] != self.num.shape[0]:
            raise InputError(f"{X.shape[0]} rows of inputs for {self.num.shape[0]} stacked rule models")
        out: FloatArray = kern.exact_forward(X, *self.inputs, self.num, self.den, *self.outputs)
        return out


def forward_layout(model: Any) -> ForwardLayout | None:
    """``model``'s :class:`ForwardLayout`, made once and kept with the model (like its cell tables); None when
    the kernel cannot evaluate it (an input set that is not a regular triangle, or a model of another kind)."""
    cached = model.__dict__.get("_forward_layout")
    if cached is not None:
        return cached if cached is not False else None
    lay = _make_layout(model)
    model.__dict__["_forward_layout"] = False if lay is None else lay  # a cached_property's slot: frozen as well
    return lay


def _make_layout(model: Any) -> ForwardLayout | None:
    if isinstance(model, Hierarchy):
        rng = model.output_range
        hier = (True, float(model.scale), rng is not None, *(rng if rng is not None else (0.0, 0.0)))
    elif isinstance(model, FuzzyNetwork):
        hier = (False, 1.0, False, 0.0, 0.0)
    else:
        return None
    parts = [p for block in model.blocks for p in block.inputs]
    if any(p._kernel[4] for p in parts):  # an irregular set: Partition.grades takes the general formula
        return None
    n, width = len(parts), max(p.size for p in parts)
    sets = np.ones((4, n, width))
    for i, p in enumerate(parts):
        for row, values in zip(sets, p._kernel[:4], strict=True):
            row[i, : p.size] = values
    blocks = model.blocks
    firsts = np.cumsum([0] + [b.n_inputs for b in blocks])[:-1]
    cells = max(b.n_cells for b in blocks)
    num, den = np.zeros((1, len(blocks), cells)), np.zeros((1, len(blocks), cells))
    for k, b in enumerate(blocks):
        num_c, den_c = b.cell_tables
        num[0, k, : num_c.size], den[0, k, : den_c.size] = num_c, den_c
    ranges = [b.output_range for b in blocks]
    inputs = (
        np.array([p.lo for p in parts]),
        np.array([p.hi for p in parts]),
        np.array([p.size for p in parts], dtype=np.int64),
        *(np.ascontiguousarray(a) for a in sets),
        np.asarray(firsts, dtype=np.int64),
        np.array([b.n_inputs for b in blocks], dtype=np.int64),
    )
    outputs = (
        np.array([float(b.fallback) for b in blocks]),
        np.array([r is not None for r in ranges]),
        np.array([r[0] if r is not None else 0.0 for r in ranges], dtype=float),
        np.array([r[1] if r is not None else 0.0 for r in ranges], dtype=float),
        *hier,
    )
    return ForwardLayout(n, inputs, num, den, outputs)


def structure_key(model: Any) -> tuple[Any, ...]:
    """What a rule model's output depends on besides its confidences: models with equal keys differ only in
    their confidences (see :class:`StackedForward`)."""
    blocks = []
    for block in model.blocks:
        parts = tuple((p.name, p.lo, p.hi, p.names, p.points.tobytes(), p.shoulders) for p in block.inputs)
        arrays = tuple(np.ascontiguousarray(a).tobytes() for a in (block.centres, block.areas, block.mask))
        blocks.append((parts, arrays, block.output_range, block.fallback, block.output_unit))
    return (type(model).__name__, model.output_range, tuple(blocks))


class StackedForward:
    """:func:`exact_forward` of ``B`` rule models of one structure (:func:`structure_key`), model ``b`` on row
    ``b`` of ``X``, in one batched evaluation: the per-cell tables of every model are stacked once, and the
    running sums run per row as in :func:`exact_forward`, so row ``b`` gets the bits ``exact_forward`` gives
    model ``b`` alone (the models being frozen: their tables are read here once)."""

    def __init__(self, models: Sequence[Any]):
        first = models[0]
        if any(structure_key(m) != structure_key(first) for m in models[1:]):
            raise InputError("StackedForward: the rule models differ in more than their confidences")
        self.model = first
        # per block: the block, its columns of X and every model's tables of it, (B, P, 2)
        self.blocks = [
            (block, cols, np.stack([np.stack(m.blocks[i].cell_tables, axis=1) for m in models]))
            for i, (block, cols) in enumerate(_column_blocks(first))
        ]
        self._layout: ForwardLayout | Literal[False] | None = (
            None  # the kernel's (False: numpy only), made on first use
        )

    def __call__(self, X: FloatArray) -> FloatArray:
        kern = sim_kernels(len(X))
        if kern is not None:
            if self._layout is None:
                lay = forward_layout(self.model)
                self._layout = False if lay is None else lay.stacked([tables for _, _, tables in self.blocks])
            if self._layout is not False:
                return self._layout.run(kern, X)
        return self.model.combine(
            [b.defuzzifier.finish_in_order(b.firing(X[:, cols]), tables) for b, cols, tables in self.blocks]
        )


def _evaluate(model: Any, signals: Mapping[str, FloatArray], names: tuple[str, ...]) -> FloatArray:
    first = signals[names[0]]
    if first.shape[0] == 1:
        return np.array([model.evaluate(*(float(signals[n][0]) for n in names))])
    return exact_forward(model, np.stack([signals[n] for n in names], axis=1))


@dataclass(frozen=True)
class NetworkController:
    """Voltage (V) = the rule model's output on the loop signals named by its inputs."""

    model: FuzzyNetwork | Hierarchy
    label: str = "rule base"

    def __post_init__(self) -> None:
        check_units(self.model, self.label, "V", "a voltage controller")

    def __call__(self, signals: Mapping[str, FloatArray]) -> FloatArray:
        return _evaluate(self.model, signals, tuple(self.model.input_names))


@dataclass(frozen=True)
class LimiterController:
    """Figure 5.21: controller (1) sets the voltage; controller (2) limits the arm's acceleration.

    Controller (2) reads the loop signals with ``voltage`` replaced by the voltage controller (1) just
    chose (the applied motor voltage of Table 5.6), and its output is ``|a_max|`` (m/s^2): the arm then
    follows ``a = min(|a_max|, |a_d|) sgn(a_d)`` (the absolute value of the output is used).
    """

    controller: NetworkController
    limiter: FuzzyNetwork
    """controller (2): a rule model of loop signals (Table 5.6: force, voltage) giving ``|a_max|`` in m/s^2"""
    label: str = "limiter"

    def __post_init__(self) -> None:
        check_units(self.limiter, self.label, "m/s^2", "an acceleration limiter")

    def __call__(self, signals: Mapping[str, FloatArray]) -> Action:
        v = self.controller(signals)
        a_max = _evaluate(self.limiter, {**signals, "voltage": np.asarray(v, dtype=float)}, self.limiter.input_names)
        return Action(v, np.abs(a_max))


def network_controller(net: FuzzyNetwork, label: str = "rule base") -> NetworkController:
    """A :class:`NetworkController` for ``net`` (kept for callers of the first version)."""
    return NetworkController(net, label)
