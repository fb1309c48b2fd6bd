"""``nfgrip validate``: check files of any kind and print a summary of each."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated, Any

import typer

from ..errors import SpecError, printable
from .common import emit_json, guarded, load_spec, nonempty_path
from .root import app


@app.command()
@guarded
def validate(
    files: Annotated[list[Path], typer.Argument(parser=nonempty_path, help="YAML files of any kind nfgrip knows.")],
    strict: Annotated[bool, typer.Option(help="Treat coverage warnings as errors.")] = False,
    as_json: Annotated[bool, typer.Option("--json", help="Print the summaries as JSON.")] = False,
) -> None:
    """Check files and print a summary of each: inputs, sets, antecedents, possible and listed rules."""
    from ..report.summary import describe

    results: list[dict[str, Any]] = []
    failed = 0
    for f in files:
        try:  # an experiment is checked with every file it names, as reproduce plans it (describe)
            results.append(describe(load_spec(f, strict=strict)))
        except SpecError as e:
            failed += 1
            results.append({"file": str(f), "ok": False, "errors": [p.render(e.file) for p in e.problems]})
            typer.echo(printable(str(e)), err=True)
    if as_json:
        emit_json(results)
    else:
        for r in results:
            if r["ok"]:
                _print_summary(r)
        typer.echo(f"{len(files) - failed} of {len(files)} file(s) valid")
    if failed:
        raise typer.Exit(2)


def _print_summary(r: dict[str, Any]) -> None:
    """The summary as plain lines; the file name bold and ``warning`` yellow on a terminal (click's styles,
    which scripts do not see: rich is not imported, start-up)."""
    typer.echo(f"{typer.style(printable(r['file']), bold=True)}: {r['kind']} ok")
    skip = {"file", "kind", "ok", "warnings"}
    for k, v in r.items():
        if k in skip:
            continue
        if isinstance(v, dict):
            inner = "; ".join(f"{kk}: {_short(vv)}" for kk, vv in v.items())
            typer.echo(printable(f"  {k}: {inner}", keep=""))
        else:
            typer.echo(printable(f"  {k}: {_short(v)}", keep=""))
    for w in r["warnings"]:
        typer.echo(f"  {typer.style('warning', fg='yellow')}: {printable(w, keep='')}")


def _short(v: Any) -> str:
    if isinstance(v, dict):
        return ", ".join(f"{k}={_short(x)}" for k, x in v.items())
    if isinstance(v, list):
        return "[" + ", ".join(_short(x) for x in v) + "]"
    return str(v)
