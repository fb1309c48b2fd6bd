"""The two number backends the plant's one copy of its equations runs on.

The physics (:mod:`.gripper`) and the sensor model (:mod:`.sensors`) are written once, against the small
set of element-wise operations below, and evaluated either on ``(B,)`` numpy arrays (:data:`ARRAY`, any
batch) or on plain Python floats and bools (:data:`SCALAR`, one plant). A numpy call on a one-element
array costs about as much as twenty float operations, so a single closed-loop trial runs several times
faster on floats. Both backends give the same numbers: every operation is IEEE double arithmetic done in
the same order, ``where``/``minimum``/``maximum``/``sign`` follow numpy's conventions, and the
transcendental constants are computed once, with numpy, for both (see :func:`.gripper.prepare`).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

_count_nonzero = np.count_nonzero


@dataclass(frozen=True, slots=True)
class Ops:
    """Element-wise operations of one backend (see the module docstring)."""

    name: str
    where: Callable[[Any, Any, Any], Any]
    minimum: Callable[[Any, Any], Any]
    maximum: Callable[[Any, Any], Any]
    abs: Callable[[Any], Any]
    sign: Callable[[Any], Any]
    floor: Callable[[Any], Any]
    any: Callable[[Any], bool]
    """true if any element of a mask is set"""
    all: Callable[[Any], bool]
    """true if every element of a mask is set"""
    full_like: Callable[[Any, float], Any]
    """an array (or float) shaped like the first argument filled with the second"""
    broadcast_like: Callable[[Any, Any], Any]
    """the first argument as a float array (or float) shaped like the second"""
    normal: Callable[[np.random.Generator, float, Any], Any]
    """``N(0, sd)`` draws shaped like the last argument, from the generator"""


def _any(m: Any) -> bool:
    return bool(_count_nonzero(m))


def _all(m: Any) -> bool:
    return bool(_count_nonzero(m) == np.size(m))


ARRAY = Ops(
    name="array",
    where=np.where,
    minimum=np.minimum,
    maximum=np.maximum,
    abs=np.abs,
    sign=np.sign,
    floor=np.floor,
    any=_any,
    all=_all,
    full_like=lambda x, value: np.full(np.shape(x), value, dtype=float),
    broadcast_like=lambda prev, x: np.broadcast_to(np.asarray(prev, dtype=float), np.shape(x)).astype(float),
    normal=lambda rng, sd, x: rng.normal(0.0, sd, size=np.shape(x)),
)
"""numpy arrays, any shape that broadcasts"""


def _where(cond: Any, a: Any, b: Any) -> Any:
    return a if cond else b


def _minimum(a: Any, b: Any) -> Any:  # numpy's rule: the second argument unless the first is smaller
    return a if a < b else b


def _maximum(a: Any, b: Any) -> Any:
    return a if a > b else b


def _sign(x: float) -> float:
    return 1.0 if x > 0.0 else -1.0 if x < 0.0 else 0.0


def _floor(x: float) -> float:
    return float(math.floor(x))


SCALAR = Ops(
    name="scalar",
    where=_where,
    minimum=_minimum,
    maximum=_maximum,
    abs=abs,
    sign=_sign,
    floor=_floor,
    any=bool,
    all=bool,
    full_like=lambda x, value: float(value),
    broadcast_like=lambda prev, x: float(prev),
    normal=lambda rng, sd, x: float(rng.normal(0.0, sd)),
)
"""Python floats and bools: one plant (``rng.normal(0, sd)`` draws the same number, from the same stream
position, as ``rng.normal(0, sd, size=(1,))``)"""
