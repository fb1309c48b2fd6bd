"""``nfgrip data record``: demonstrations of the simulated operator for supervised learning."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from .. import __version__
from .common import guarded, nonempty_path
from .root import app

data_app = typer.Typer(help="Demonstration data for supervised learning.", no_args_is_help=True)
app.add_typer(data_app, name="data")

DEFAULT_DEMO_SCENARIOS = ("can-50g", "can-125g", "can-210g")


@data_app.command("record")
@guarded
def data_record(
    out_path: Annotated[Path, typer.Option("--out", parser=nonempty_path, help="Demonstration CSV to write.")],
    scenario: Annotated[
        list[str] | None, typer.Option("--scenario", "-s", help="Scenarios the operator grips in turn (repeat).")
    ] = None,
    mass: Annotated[
        list[float] | None, typer.Option(help="Object mass, kg, applied to each scenario (repeat).")
    ] = None,
    trials: Annotated[int, typer.Option(min=1, max=1000, help="Successful trials to keep (chapter: 15).")] = 15,
    max_attempts: Annotated[int, typer.Option(min=1, max=100_000, help="Give up after this many trials.")] = 200,
    seed: Annotated[int, typer.Option(min=0, help="Seed of the operator, disturbances and noise.")] = 0,
    force: Annotated[bool, typer.Option(help="Overwrite an existing output file.")] = False,
) -> None:
    """Record demonstrations: a simulated operator grips with the chapter's keys; keeps held trials only."""
    from ..build import demo_setups
    from ..datasets import demonstrations_csv
    from ..io import check_destination, write_text
    from ..learn.train import RecordSource, record

    scen = scenario or list(DEFAULT_DEMO_SCENARIOS)
    setups, inputs = demo_setups(scen, mass or [])
    dest = check_destination(out_path, "--out", force=force, protect=inputs, stdout_ok=True)
    demos = record(RecordSource(tuple(setups), trials, max_attempts, ", ".join(scen)), seed)
    comment = f"nfgrip {__version__} data record --seed {seed}; scenarios: {', '.join(scen)}" + (
        f"; masses (kg): {', '.join(map(str, mass))}" if mass else ""
    )
    write_text(dest, demonstrations_csv(demos, comment))
    d = demos.discarded
    typer.echo(
        f"kept {demos.n_kept} of {demos.attempts} trials (discarded: dropped {d['dropped']}, crushed "
        f"{d['crushed']}, not held OK {d['not_ok']}); wrote {demos.n_rows} rows to {out_path}",
        err=True,
    )
