"""``nfgrip simulate``: rule-base controllers in closed loop on the simulated gripper, with grip metrics."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from ..errors import InputError
from .common import PLANT_HELP, check_plant, emit_json, guarded, load_scenario, nonempty_path, out, with_plant
from .root import app

DEFAULT_RULEBASE = "table-5.1-supervised"
DEFAULT_SCENARIO = "standard"


@app.command()
@guarded
def simulate(
    rulebase: Annotated[
        list[str] | None,
        typer.Option(
            "--rulebase",
            "-r",
            help="Controller: a rule base, hierarchy or limiter (file or shipped name; repeat). "
            f"Default: {DEFAULT_RULEBASE}.",
        ),
    ] = None,
    scenario: Annotated[
        list[str] | None,
        typer.Option("--scenario", "-s", help=f"Scenario file or shipped name (repeat). Default: {DEFAULT_SCENARIO}."),
    ] = None,
    seed: Annotated[int, typer.Option(min=0, help="Seed of every random draw (sensor noise).")] = 0,
    seeds: Annotated[
        int, typer.Option(min=1, help="Run seeds SEED, SEED+1, ... as vectorised batches; report mean and spread.")
    ] = 1,
    trace: Annotated[
        Path | None, typer.Option(parser=nonempty_path, help="Write the time series as CSV (units in the header).")
    ] = None,
    plot: Annotated[
        Path | None,
        typer.Option(
            parser=nonempty_path,
            help=(
                "Draw the four panels (true slip distance, applied voltage, true grip force, true arm "
                "acceleration; many seeds: median and interquartile band): .png, .svg or .pdf."
            ),
        ),
    ] = None,
    as_json: Annotated[bool, typer.Option("--json", help="Print the metrics as JSON.")] = False,
    plant: Annotated[str | None, typer.Option(help=PLANT_HELP)] = None,
) -> None:
    """Run rule-base controllers in closed loop on the simulated gripper and report grip metrics."""
    from ..build import load_controller, setup_from_scenario
    from ..experiments.grid import MAX_RUN_STEPS, MAX_RUNS, run_grid
    from ..io import check_destination, write_bytes, write_text
    from ..report.plots import plot_format
    from ..report.simulation import iter_trace_csv, print_results
    from ..sim.results import SimResult, result_dict

    check_plant(plant)
    plot_fmt = plot_format(plot) if plot is not None else "png"
    rbs = [load_controller(r) for r in (rulebase or [DEFAULT_RULEBASE])]
    scs = [load_scenario(s) for s in (scenario or [DEFAULT_SCENARIO])]
    controllers = dict(zip(labels([c.name for c in rbs]), [c.controller for c in rbs], strict=True))
    built = [with_plant(setup_from_scenario(sc.spec), plant, f"{sc.path} (--plant {plant})") for sc in scs]
    setups = dict(zip(labels([sc.spec.name for sc in scs]), built, strict=True))
    inputs = tuple(p for c in rbs for p in c.files) + tuple(sc.path for sc in scs)
    trace_dest = check_destination(trace, "--trace", protect=inputs, stdout_ok=True)
    plot_dest = check_destination(plot, "--plot", protect=inputs)
    steps = sum(setup.n_control_steps for setup in setups.values()) * len(controllers)
    if seeds * steps > MAX_RUN_STEPS:
        raise InputError(
            f"--seeds {seeds}: {seeds:,} runs x {steps:,} control steps (over the scenarios and rule bases) = "
            f"{seeds * steps:,}, above the limit of {MAX_RUN_STEPS:,} held in memory; "
            f"use at most --seeds {max(1, MAX_RUN_STEPS // steps)}"
        )
    per_seed = len(setups) * len(controllers)
    if seeds * per_seed > MAX_RUNS:
        raise InputError(
            f"--seeds {seeds}: {seeds:,} seeds x {per_seed} scenario-controller pairs = {seeds * per_seed:,} runs, "
            f"above the limit of {MAX_RUNS:,}; use at most --seeds {max(1, MAX_RUNS // per_seed)}"
        )
    keep = trace is not None or plot is not None
    grid = run_grid(setups, controllers, range(seed, seed + seeds), keep_traces=keep)
    results = [
        SimResult(c, s, seed, grid.metrics[(s, c)], None if grid.traces is None else grid.traces[(s, c)])
        for s in setups
        for c in controllers
    ]
    image = None
    if plot is not None:
        from ..report.plots import figure_bytes, plot_results

        faults = {name: setup.faults for name, setup in setups.items()}
        image = figure_bytes(plot_results(results, faults), plot_fmt)  # before anything is written: it may fail
    if trace_dest is not None:
        write_text(trace_dest, iter_trace_csv(results))
    if plot_dest is not None and image is not None:
        write_bytes(plot_dest, image)
    if as_json:
        emit_json([result_dict(r) for r in results])
    else:
        print_results(out(), results)


def labels(names: list[str]) -> list[str]:
    """Names made unique in order: a repeated name gets ``#2``, ``#3``, ..."""
    seen: dict[str, int] = {}
    unique = []
    for n in names:
        seen[n] = seen.get(n, 0) + 1
        unique.append(n if seen[n] == 1 else f"{n}#{seen[n]}")
    return unique
