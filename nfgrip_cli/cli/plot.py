"""``nfgrip plot surface`` and ``nfgrip plot sets``: a controller's output surface and its fuzzy sets."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from .common import guarded, load_rulebase, name_values, network_from_spec, nonempty_path
from .root import app

plot_app = typer.Typer(help="Look at a controller: its output surface and its fuzzy sets.", no_args_is_help=True)
app.add_typer(plot_app, name="plot")


@plot_app.command("surface")
@guarded
def plot_surface_cmd(
    rulebase: Annotated[str, typer.Argument(help="Rule base file or shipped name.")],
    out_path: Annotated[Path, typer.Option("--out", parser=nonempty_path, help="Image file: .png, .svg or .pdf.")],
    x: Annotated[str | None, typer.Option("--x", help="Input across (default: the first).")] = None,
    y: Annotated[str | None, typer.Option("--y", help="Input up (default: the next one).")] = None,
    at: Annotated[
        list[str] | None,
        typer.Option(help="Fix another input: NAME=VALUE (repeat; default: the middle of its range)."),
    ] = None,
) -> None:
    """The output over two inputs, the others fixed (like MATLAB's gensurf); one input gives a curve."""
    from ..io import check_destination, write_bytes
    from ..report.plots import figure_bytes, plot_format
    from ..report.rulebase_plots import plot_surface

    fmt = plot_format(out_path, "--out")
    lo = load_rulebase(rulebase)
    dest = check_destination(out_path, "--out", protect=(lo.path,))
    fig = plot_surface(network_from_spec(lo.spec), lo.spec.name, x, y, name_values(at or [], "--at", "acceleration=0"))
    write_bytes(dest, figure_bytes(fig, fmt))


@plot_app.command("sets")
@guarded
def plot_sets_cmd(
    rulebase: Annotated[str, typer.Argument(help="Rule base file or shipped name.")],
    out_path: Annotated[Path, typer.Option("--out", parser=nonempty_path, help="Image file: .png, .svg or .pdf.")],
) -> None:
    """Each input's fuzzy sets and the output's sets (stems at their centres, as tall as their widths)."""
    from ..io import check_destination, write_bytes
    from ..report.plots import figure_bytes, plot_format
    from ..report.rulebase_plots import plot_sets

    fmt = plot_format(out_path, "--out")
    lo = load_rulebase(rulebase)
    dest = check_destination(out_path, "--out", protect=(lo.path,))
    fig = plot_sets(network_from_spec(lo.spec), lo.spec.name)
    write_bytes(dest, figure_bytes(fig, fmt))
