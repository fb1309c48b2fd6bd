"""Shared pieces of every file kind: strict frozen models, and strict finite numbers.

Numbers are strict: ``0.1`` and ``1`` are numbers, ``"0.1"`` and ``true`` are not (YAML would
otherwise let a quoted string or a boolean through as a number).  Every float is finite and every
field says its physical range in its ``Field``, so an impossible value is reported at load time with
its file and line, never later by the simulator.

Strings are strict too, and hold nothing a terminal would act on: a control character (ESC starts a
terminal escape sequence), a bidirectional override (U+202E shows text reversed), a zero-width or
line-separator character is refused with its file and line. Prose (``description``, ``quote``) may
hold tabs and line breaks; a :data:`Name` (of a file, an input, a set, a run, a condition, a
table...), printed in summaries and tables one per line, may not.
"""

from __future__ import annotations

import types
import typing
from typing import Annotated, Any, Union

from pydantic import AfterValidator, AllowInfNan, BaseModel, ConfigDict, Field
from pydantic import Strict as _StrictType
from pydantic_core import PydanticCustomError

from ..errors import describe_character, unsafe_character

Real = Annotated[float, _StrictType(), AllowInfNan(False)]
"""A finite number (an integer is accepted: ``1`` means ``1.0``); not a string, not a boolean."""
Int = Annotated[int, _StrictType()]
"""An integer; not ``1.0``, not a string, not a boolean."""
Bool = Annotated[bool, _StrictType()]
"""``true`` or ``false``; not ``"yes"``, not ``1``."""


def _check_safe(value: str, allow: str) -> str:
    """``value``, or a validation error if it holds a character :func:`~nfgrip_cli.errors.unsafe_character`
    finds (but ``allow``)."""
    ch = unsafe_character(value, allow)
    if ch is not None and not allow and ch in "\t\n\r\v\f\u2028\u2029":
        raise PydanticCustomError(
            "unsafe_character",
            "contains a line break or tab ({char}): a name is one line",
            {"char": describe_character(ch)},
        )
    if ch is not None:
        raise PydanticCustomError(
            "unsafe_character",
            "contains {char}, a control or formatting character (a terminal would act on it)",
            {"char": describe_character(ch)},
        )
    return value


def _safe(allow: str) -> AfterValidator:
    """Refuse a string holding a character :func:`~nfgrip_cli.errors.unsafe_character` finds (but ``allow``)."""
    return AfterValidator(lambda value: _check_safe(value, allow))


def check_name(value: str) -> str:
    """``value`` if it is a :data:`Name` (one line, nothing a terminal acts on), else a validation error."""
    return _check_safe(value, "")


Text = Annotated[str, _StrictType(), _safe("\t\n")]
"""A string (not a number); tabs and line breaks allowed, no other control or formatting character."""
Name = Annotated[str, _StrictType(), _safe("")]
"""A one-line string: no line break, tab or other control or formatting character."""

COORD_LIMIT = 1e9
"""Largest magnitude of a range end, set point or centre, in the variable's unit (arithmetic on two
such values stays far from overflow)."""


class Strict(BaseModel):
    """Unknown keys are errors; specs never change once loaded."""

    model_config = ConfigDict(extra="forbid", frozen=True, populate_by_name=True)


class EvenRange(Strict):
    """``steps`` evenly spaced values from ``from`` to ``to``, both included (a kind bounds ``steps``)."""

    start: Real = Field(alias="from")
    to: Real
    steps: Int = Field(ge=2, description="number of values, both ends included")

    def values(self) -> list[float]:
        # rounded to 12 significant digits: 0.15, not 0.15000000000000002, in the CSV and the labels
        n = self.steps - 1
        return [float(f"{self.start + (self.to - self.start) * i / n:.12g}") for i in range(self.steps)]


def strip_optional(ann: Any) -> Any:
    """``X | None`` -> ``X``, and ``Annotated[X, ...]`` (the strict number types) -> ``X``."""
    if typing.get_origin(ann) in (Union, types.UnionType):
        args = [a for a in typing.get_args(ann) if a is not type(None)]
        if len(args) == 1:
            ann = args[0]
    if typing.get_origin(ann) is typing.Annotated:
        ann = typing.get_args(ann)[0]
    return ann
