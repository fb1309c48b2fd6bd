"""The typer application of ``nfgrip``: the root with ``--version``; the command modules register their
commands and sub-applications on it when imported (:func:`nfgrip_cli.cli._app`)."""

from __future__ import annotations

from typing import Annotated

import typer

from .. import __version__

app = typer.Typer(
    name="nfgrip",
    help="Neurofuzzy grip control: validate, evaluate, simulate, train and export rule bases.",
    no_args_is_help=True,
    add_completion=True,
    pretty_exceptions_enable=False,
)


def version_callback(value: bool) -> None:
    if value:
        typer.echo(f"nfgrip {__version__}")
        raise typer.Exit()


@app.callback()
def _root(
    version: Annotated[
        bool, typer.Option("--version", callback=version_callback, is_eager=True, help="Print the version.")
    ] = False,
) -> None:
    pass
