"""``nfgrip sweep``: a grid of scenario parameters x controllers x seeds, one CSV row per run."""

from __future__ import annotations

import time
from pathlib import Path
from typing import Annotated

import typer

from ..errors import InputError
from ..resources import resolve
from .common import PLANT_HELP, check_folder, check_jobs, check_plant, guarded, load_spec, nonempty_path, with_plant
from .root import app


@app.command()
@guarded
def sweep(
    file: Annotated[str, typer.Argument(help="A kind: sweep file, or a shipped sweep's name (friction-mass).")],
    out_path: Annotated[
        Path | None,
        typer.Option("--out", parser=nonempty_path, help="Write the runs as CSV here (default: standard output)."),
    ] = None,
    plot: Annotated[
        Path | None,
        typer.Option(
            parser=nonempty_path,
            help="Folder for one plot per metric (mean over seeds): heat maps over two parameters.",
        ),
    ] = None,
    plot_format: Annotated[str, typer.Option(help="Format of the --plot files: png, svg or pdf.")] = "png",
    executor_name: Annotated[
        str, typer.Option("--executor", help="local (a process pool) or ray (pip install 'nfgrip[ray]').")
    ] = "local",
    jobs: Annotated[
        int | None,
        typer.Option(
            min=1, help="Workers, at most 4 per core (default: all cores; with ray: CPUs of a local instance)."
        ),
    ] = None,
    ray_address: Annotated[
        str | None, typer.Option(help="Ray cluster to connect to (default: $RAY_ADDRESS, else start one locally).")
    ] = None,
    seed: Annotated[int | None, typer.Option(min=0, help="First seed (overrides the file's).")] = None,
    seeds: Annotated[
        int | None, typer.Option(min=1, help="Runs per setup and controller (overrides the file's).")
    ] = None,
    quiet: Annotated[bool, typer.Option(help="No progress on stderr (the last line stays).")] = False,
    plant: Annotated[str | None, typer.Option(help=PLANT_HELP)] = None,
) -> None:
    """Run a grid of scenario parameters x controllers x seeds and write one CSV row per run."""
    from ..build import sweep_plan
    from ..experiments.executors import EXECUTORS, executor, workers
    from ..experiments.sweep import balanced_chunk, run_sweep
    from ..io import check_destination, check_destinations_in, write_all
    from ..report.plots import FORMATS
    from ..report.sweep import plot_sweep_metric, plottable, sweep_csv

    if executor_name not in EXECUTORS:
        raise InputError(f"--executor {executor_name!r}: one of {', '.join(EXECUTORS)}")
    if plot_format not in FORMATS.values():
        raise InputError(f"--plot-format {plot_format!r}: one of {', '.join(FORMATS.values())}")
    check_jobs(jobs)
    check_plant(plant)
    if plot is not None:
        check_folder(plot, "--plot")
    loaded = load_spec(resolve(file, "sweeps"), expect="sweep")
    plan, inputs = sweep_plan(loaded, seed=seed, seeds=seeds)
    if plant is not None or any(s.plant == "mujoco" for s in plan.setups.values()):
        import dataclasses

        setups = {k: with_plant(s, plant) for k, s in plan.setups.items()}
        plan = dataclasses.replace(plan, setups=setups)
    out_dest = check_destination(out_path or "-", "--out", protect=inputs, stdout_ok=True)
    plot_dests = {}
    if plot is not None:
        from ..report.plots import _pyplot

        _pyplot()  # matplotlib present, before the runs
        if len(plan.parameters) > 2:
            raise InputError(
                f"--plot: {loaded.path} varies {len(plan.parameters)} parameters; "
                "plots show one (curves) or two (heat maps)"
            )
        names = [f"{m}.{plot_format}" for m in plottable(plan)]
        plot_dests = check_destinations_in(plot, names, "--plot", protect=inputs)  # before the runs
    n_workers = 1 if executor_name == "local" and jobs == 1 else workers(executor_name, jobs)
    chunk = balanced_chunk(plan.n_runs, n_workers)
    t0 = time.perf_counter()
    from .progress import count_progress

    title = f"sweep {plan.name} on {n_workers} worker(s)"
    with executor(executor_name, jobs, ray_address) as ex, count_progress(plan.n_runs, title, quiet) as on_runs:
        result = run_sweep(plan, executor=ex, chunk=chunk, progress=on_runs)
    wall = time.perf_counter() - t0
    files = [(out_dest, sweep_csv(result).encode())]
    if plot is not None:
        from ..report.plots import figure_bytes

        for m in plottable(plan):
            files.append((plot_dests[f"{m}.{plot_format}"], figure_bytes(plot_sweep_metric(result, m), plot_format)))
        plot.mkdir(exist_ok=True)
    write_all(files)  # the CSV and the plots, all or none
    runs = f"{len(plan.combos)} setups x {len(plan.controllers)} controllers x {len(plan.seeds)} seeds"
    where = f"; wrote {out_path}" if out_path is not None else ""
    if plot is not None:
        where += f" and {len(plot_dests)} plot(s) in {plot}"
    typer.echo(f"{plan.name}: {plan.n_runs} runs ({runs}) in {wall:.2f} s on {executor_name}{where}", err=True)
