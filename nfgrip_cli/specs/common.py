"""Shared pieces of every file kind: strict frozen models."""

from __future__ import annotations

from pydantic import BaseModel, ConfigDict


class Strict(BaseModel):
    """Unknown keys are errors; specs never change once loaded."""

    model_config = ConfigDict(extra="forbid", frozen=True, populate_by_name=True)
