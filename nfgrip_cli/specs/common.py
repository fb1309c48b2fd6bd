"""Shared pieces of every file kind: strict frozen models, and strict finite numbers.

Numbers are strict: ``0.1`` and ``1`` are numbers, ``"0.1"`` and ``true`` are not (YAML would
otherwise let a quoted string or a boolean through as a number).  Every float is finite and every
field says its physical range in its ``Field``, so an impossible value is reported at load time with
its file and line, never later by the simulator.
"""

from __future__ import annotations

from typing import Annotated

from pydantic import AllowInfNan, BaseModel, ConfigDict
from pydantic import Strict as _StrictType

Real = Annotated[float, _StrictType(), AllowInfNan(False)]
"""A finite number (an integer is accepted: ``1`` means ``1.0``); not a string, not a boolean."""
Int = Annotated[int, _StrictType()]
"""An integer; not ``1.0``, not a string, not a boolean."""
Bool = Annotated[bool, _StrictType()]
"""``true`` or ``false``; not ``"yes"``, not ``1``."""
Text = Annotated[str, _StrictType()]

COORD_LIMIT = 1e9
"""Largest magnitude of a range end, set point or centre, in the variable's unit (arithmetic on two
such values stays far from overflow)."""


class Strict(BaseModel):
    """Unknown keys are errors; specs never change once loaded."""

    model_config = ConfigDict(extra="forbid", frozen=True, populate_by_name=True)
