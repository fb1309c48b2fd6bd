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
depends on the batch size).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..errors import InputError
from ..fuzzy import FuzzyNetwork
from ..fuzzy.hierarchy import Hierarchy
from ..fuzzy.membership import FloatArray
from .setup import Action
from .signals import LOOP_SIGNALS, canonical_unit

SENSORS = ("slip", "force", "acceleration")


def _input_units(model: Any) -> list[tuple[str, str]]:
    if isinstance(model, Hierarchy):
        return _input_units(model.a) + _input_units(model.b)
    return [(p.name, p.unit) for p in model.inputs]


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


def exact_forward(model: Any, X: FloatArray) -> FloatArray:
    """``model.evaluate`` on every row of ``X`` (B, n), vectorised, bit for bit (independent of B).

    For a :class:`FuzzyNetwork` the scalar path adds each fired cell's ``F_c num_c`` and ``F_c den_c`` in
    row-major cell order; adding the cells that did not fire (exact zeros) in between changes nothing,
    so running sums over all cells in the same order give the same sums (a BLAS product would not: its
    summation order depends on the batch size). A :class:`Hierarchy` combines its
    subnetworks' exact outputs with the scalar path's formula.
    """
    if isinstance(model, Hierarchy):
        n = model.a.n_inputs
        v = exact_forward(model.a, X[:, :n]) * (1.0 + model.scale * exact_forward(model.b, X[:, n:]))
        return v if model.output_range is None else np.clip(v, *model.output_range)
    if not isinstance(model, FuzzyNetwork):
        raise InputError(f"cannot evaluate a {type(model).__name__} in the loop")
    F = model.firing(X)
    num_c, den_c = model.cell_tables
    # running sums over the cells in order: add.accumulate adds left to right, one term at a time
    # (a reduction such as sum() would add pairwise)
    sums = np.add.accumulate(F[:, :, None] * np.stack([num_c, den_c], axis=1)[None, :, :], axis=1)[:, -1, :]
    return model.defuzzifier.finish(np.ascontiguousarray(sums[:, 0]), np.ascontiguousarray(sums[:, 1]))


def structure_key(model: Any) -> tuple[Any, ...]:
    """What a rule model's output depends on besides its confidences: models with equal keys differ only in
    their confidences (see :class:`StackedForward`)."""
    if isinstance(model, Hierarchy):
        return ("hierarchy", structure_key(model.a), structure_key(model.b), model.scale, model.output_range)
    if not isinstance(model, FuzzyNetwork):
        raise InputError(f"cannot evaluate a {type(model).__name__} in the loop")
    parts = tuple((p.name, p.lo, p.hi, p.names, p.points.tobytes(), p.shoulders) for p in model.inputs)
    arrays = tuple(np.ascontiguousarray(a).tobytes() for a in (model.centres, model.areas, model.mask))
    return ("network", parts, arrays, model.output_range, model.fallback)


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
        if isinstance(first, Hierarchy):
            self.parts: tuple[StackedForward, StackedForward] | None = (
                StackedForward([m.a for m in models]),
                StackedForward([m.b for m in models]),
            )
        else:
            self.parts = None
            self.tables = np.stack([np.stack(m.cell_tables, axis=1) for m in models])  # (B, P, 2)

    def __call__(self, X: FloatArray) -> FloatArray:
        m = self.model
        if self.parts is not None:
            n = m.a.n_inputs
            v = self.parts[0](X[:, :n]) * (1.0 + m.scale * self.parts[1](X[:, n:]))
            return v if m.output_range is None else np.clip(v, *m.output_range)
        F = m.firing(X)
        sums = np.add.accumulate(F[:, :, None] * self.tables, axis=1)[:, -1, :]
        return m.defuzzifier.finish(np.ascontiguousarray(sums[:, 0]), np.ascontiguousarray(sums[:, 1]))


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
