"""``nfgrip table export`` (rule tables as Markdown) and ``nfgrip export fll`` (the FuzzyLite Language)."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from .common import guarded, load_rulebase, network_from_spec, nonempty_path, write_or_print
from .root import app

table_app = typer.Typer(help="Rule tables in the chapter's layout.", no_args_is_help=True)
export_app = typer.Typer(help="Export rule bases to other fuzzy tools.", no_args_is_help=True)
app.add_typer(table_app, name="table")
app.add_typer(export_app, name="export")


@table_app.command("export")
@guarded
def table_export(
    files: Annotated[list[str], typer.Argument(help="Rule bases; several of one structure give one tuple per cell.")],
    rows: Annotated[str | None, typer.Option(help="Input on the rows (default: the first).")] = None,
    columns: Annotated[str | None, typer.Option(help="Input on the columns (default: the second).")] = None,
    digits: Annotated[int, typer.Option(min=0, max=6, help="Decimals of the confidences.")] = 2,
    out_path: Annotated[
        Path | None, typer.Option("--out", parser=nonempty_path, help="Write the Markdown here.")
    ] = None,
) -> None:
    """Print rule tables as Markdown in the chapter's layout (Tables 5.1-5.6)."""
    from ..io import check_destination
    from ..report.markdown import rule_table

    loaded = [load_rulebase(f) for f in files]
    dest = check_destination(out_path, "--out", protect=[lo.path for lo in loaded], stdout_ok=True)
    specs = [lo.spec for lo in loaded]
    text = rule_table(specs, list(files), rows=rows, columns=columns, digits=digits)
    write_or_print(dest, text, f"wrote {out_path}")


@export_app.command("fll")
@guarded
def export_fll(
    rulebase: Annotated[str, typer.Argument(help="Rule-base file, or the name of a shipped one.")],
    out_path: Annotated[Path | None, typer.Option("--out", parser=nonempty_path, help="Write the FLL here.")] = None,
) -> None:
    """The rule base in the FuzzyLite Language (runs unchanged in fuzzylite C++, Java, Python)."""
    from ..io import check_destination
    from ..report.fll import to_fll

    loaded = load_rulebase(rulebase)
    dest = check_destination(out_path, "--out", protect=(loaded.path,), stdout_ok=True)
    text = to_fll(network_from_spec(loaded.spec), name=loaded.spec.name, description=loaded.spec.source)
    write_or_print(dest, text, f"wrote {out_path}")
