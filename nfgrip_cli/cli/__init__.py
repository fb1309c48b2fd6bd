"""The ``nfgrip`` command line: thin commands that parse flags, call the library and render the results.

One module per command group (:mod:`.validate`, :mod:`.evaluate`, :mod:`.table`, :mod:`.simulate`,
:mod:`.data`, :mod:`.train`, :mod:`.compare`, :mod:`.reproduce`, :mod:`.schema`, :mod:`.mdp`,
:mod:`.calibrate`, :mod:`.sweep`, :mod:`.plot`), the typer application in :mod:`.root`, the shared helpers
(the error funnel, JSON output, the console) in :mod:`.common`. Errors the user can act on
(:class:`~nfgrip_cli.errors.NfgripError`) are printed to stderr and exit with code 2; anything else is a
bug and keeps its traceback.

Start-up (benchmarks/bench_startup.py): importing this package imports nothing else; ``nfgrip --version``
is answered by :func:`main` before typer is imported; the commands import rich, pydantic, numpy and the
numeric core inside their functions, when they run.
"""

from __future__ import annotations

import os
import sys
from typing import TYPE_CHECKING, Any

# Scripts (output not a terminal) get typer's plain help and usage errors, which start in half the time
# of the rich ones; a terminal gets rich. TYPER_USE_RICH set by the user wins. (Set before typer is imported.)
os.environ.setdefault("TYPER_USE_RICH", "1" if sys.stdout.isatty() else "0")

if TYPE_CHECKING:
    import typer


COMMANDS = {
    "validate": "validate",
    "eval": "evaluate",
    "table": "table",
    "export": "table",
    "simulate": "simulate",
    "data": "data",
    "train": "train",
    "compare": "compare",
    "reproduce": "reproduce",
    "study": "study",
    "schema": "schema",
    "mdp": "mdp",
    "calibrate": "calibrate",
    "sweep": "sweep",
    "plot": "plot",
}
"""command (or sub-application) -> the module that registers it; the modules' order is ``--help``'s"""


def _app(command: str | None = None) -> typer.Typer:
    """The application with ``command`` registered, or every command when it is not one of
    :data:`COMMANDS` (``--help``, completion, a misspelt name); importing a command module registers it."""
    import importlib

    modules = [COMMANDS[command]] if command in COMMANDS else dict.fromkeys(COMMANDS.values())
    for name in modules:
        importlib.import_module(f"{__name__}.{name}")
    from .root import app

    return app


def __getattr__(name: str) -> Any:
    if name == "app":
        return _app()
    raise AttributeError(f"module 'nfgrip_cli.cli' has no attribute {name!r}")


def main() -> None:
    """The ``nfgrip`` script. ``--version`` is answered here, before typer is imported (typer's eager
    option would print the same); a command named first gets an application with only that command
    registered (typer inspects every registered command's signature before it parses: start-up); anything
    else the whole application."""
    args = sys.argv[1:]
    if args[:1] == ["--version"]:
        from .. import __version__

        sys.stdout.write(f"nfgrip {__version__}\n")
        return
    _app(args[0] if args else None)()


__all__ = ["main"]
