"""``nfgrip schema``: the JSON Schema of a file kind, for editors (or the list of kinds)."""

from __future__ import annotations

from typing import Annotated

import typer

from ..errors import InputError
from .common import emit_json, guarded, out
from .root import app


@app.command()
@guarded
def schema(kind: Annotated[str | None, typer.Argument(help="File kind; omit to list the kinds.")] = None) -> None:
    """Print the JSON Schema of a file kind, for editors."""
    from rich.table import Table

    from ..specs import KINDS

    if kind is None:
        t = Table("kind", "what it declares")
        for k in sorted(KINDS):
            t.add_row(k, KINDS[k].summary)
        out().print(t)
        return
    if kind not in KINDS:
        raise InputError(f"unknown kind {kind!r} (one of: {', '.join(sorted(KINDS))})")
    emit_json(KINDS[kind].model.model_json_schema(by_alias=True))
