"""``nfgrip eval``: a rule base at one point (with the rules that fired) or on a CSV batch."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Annotated

import typer

from ..errors import InputError
from .common import (
    emit_json,
    guarded,
    load_rulebase,
    name_values,
    network_from_spec,
    nonempty_path,
    out,
    write_or_print,
)
from .root import app

if TYPE_CHECKING:
    from ..fuzzy import FuzzyNetwork

MAX_EVAL_FIRING = 200_000_000  # eval --csv: rows x antecedents (a few seconds of work)


@app.command("eval")
@guarded
def eval_cmd(
    rulebase: Annotated[str, typer.Argument(help="Rule-base file, or the name of a shipped one.")],
    inputs: Annotated[
        list[str] | None, typer.Option("--input", "-i", help="NAME=VALUE in the input's unit; once per input.")
    ] = None,
    csv_in: Annotated[
        Path | None, typer.Option("--csv", parser=nonempty_path, help="Batch: CSV with one column per input.")
    ] = None,
    out_path: Annotated[
        Path | None, typer.Option("--out", parser=nonempty_path, help="Where to write the batch result CSV.")
    ] = None,
    top: Annotated[int, typer.Option(help="Show at most this many fired rules.")] = 10,
    as_json: Annotated[bool, typer.Option("--json", help="Print the result as JSON.")] = False,
) -> None:
    """Evaluate a rule base at one point (with the rules that fired) or on a CSV batch."""
    from ..report import console

    loaded = load_rulebase(rulebase)
    net = network_from_spec(loaded.spec)
    if csv_in is not None:
        if inputs:
            raise InputError("give either --input or --csv, not both")
        _batch(net, csv_in, out_path, loaded.path)
        return
    if out_path is not None:
        raise InputError("--out is for --csv batches")
    names = net.input_names
    values = name_values(inputs or [], "--input", f"{names[0]}=12.5", names)
    missing = [n for n in names if n not in values]
    if missing:
        raise InputError(f"missing --input for {', '.join(missing)}")
    result = console.explain_point(net, values)
    if as_json:
        emit_json(result)
    else:
        console.print_explanation(out(), result, top)


def _batch(net: FuzzyNetwork, csv_in: Path, out_path: Path | None, rulebase_path: Path) -> None:
    """The network on every row of ``csv_in``: the rows with the output appended, as CSV."""
    import numpy as np

    from ..io import check_destination
    from ..tabular import fmt_float, read_csv, to_csv

    dest = check_destination(out_path, "--out", protect=(csv_in, rulebase_path), stdout_ok=True)
    units = {p.name: p.unit for p in net.inputs}
    table = read_csv(csv_in, required=net.input_names, units=units)
    if net.output_name in table.names:
        raise InputError(f"{csv_in}: already has a column {net.output_name!r}")
    if len(table.rows) * net.n_cells > MAX_EVAL_FIRING:
        raise InputError(
            f"{csv_in}: {len(table.rows):,} rows x {net.n_cells:,} antecedents = "
            f"{len(table.rows) * net.n_cells:,} firing strengths, above the limit of {MAX_EVAL_FIRING:,}; "
            "split the file"
        )
    X = np.stack([table.floats(n) for n in net.input_names], axis=1)
    y = net.forward(X)
    header = table.header + [f"{net.output_name} [{net.output_unit}]" if net.output_unit else net.output_name]
    text = to_csv(header, [row + [fmt_float(v)] for row, v in zip(table.rows, y, strict=True)])
    write_or_print(dest, text, f"wrote {len(y)} row(s) to {out_path}")
