"""``nfgrip calibrate``: sweep the plant's free parameters; where each of the chapter's facts holds."""

from __future__ import annotations

import math
import os
import time
from pathlib import Path
from typing import Annotated, Any

import typer

from ..errors import InputError
from .common import (
    PLANT_HELP,
    check_folder,
    check_jobs,
    check_plant,
    guarded,
    load_rulebase,
    load_scenario,
    network_from_spec,
    nonempty_path,
    out,
    with_plant,
)
from .root import app


@app.command()
@guarded
def calibrate(
    levels: Annotated[int, typer.Option(help="Levels per parameter in the sweeps and the pair grids (3-41).")] = 9,
    jobs: Annotated[int, typer.Option(help="Worker processes, at most 4 per core (0: one per core).")] = 0,
    out_dir: Annotated[
        Path,
        typer.Option("--out", parser=nonempty_path, help="Folder for region.png and margins.csv (made if missing)."),
    ] = Path("calibration"),
    quick: Annotated[
        bool, typer.Option(help="Sweeps only (3 levels, no pair grids, no figure), in process: a smoke test.")
    ] = False,
    centre: Annotated[
        list[str] | None,
        typer.Option("--at", help="Sweep around NAME=VALUE instead of the shipped value (repeat; names as printed)."),
    ] = None,
    plot: Annotated[bool, typer.Option(help="Draw region.png (needs matplotlib, the 'plot' extra).")] = True,
    quiet: Annotated[bool, typer.Option(help="No progress on stderr (the summary and the last line stay).")] = False,
    plant: Annotated[
        str | None,
        typer.Option(
            help=PLANT_HELP + " On mujoco the swept parameters are the MuJoCo plant's own: its friction "
            "coefficient, the pads' springs, the contact's solref time constant and damping and its solimp width."
        ),
    ] = None,
) -> None:
    """Sweep the plant's free parameters and report where each of the chapter's qualitative facts holds."""
    from ..build import setup_from_scenario
    from ..experiments import calibration as cal_mod
    from ..experiments.grid import local_pool
    from ..io import check_destination, write_bytes, write_text
    from ..report.calibration import margins_csv, print_calibration
    from ..sim.controllers import NetworkController

    if quick:
        levels, plot = 3, False
    if levels < 3 or levels > 41:
        raise InputError(f"--levels {levels}: must be between 3 and 41")
    if jobs < 0:
        raise InputError(f"--jobs {jobs}: must be >= 0 (0: one per core)")
    check_jobs(jobs)
    check_plant(plant)
    check_folder(out_dir, "--out")
    scen = {s: with_plant(setup_from_scenario(load_scenario(s).spec), plant) for s in cal_mod.SCENARIOS}
    ctrls = {c: NetworkController(network_from_spec(load_rulebase(c).spec), c) for c in cal_mod.CONTROLLERS}
    params = cal_mod.MUJOCO_PARAMETERS if scen["standard"].plant == "mujoco" else cal_mod.PARAMETERS
    point = _centre(cal_mod.point_of(scen["standard"], params), params, centre or [])
    if plot:
        from ..report.plots import _pyplot

        _pyplot()  # fail now, not after the sweep
    n_jobs = 1 if quick else (jobs or os.cpu_count() or 1)
    t0, c0 = time.perf_counter(), os.times()
    from .progress import count_progress

    points, _ = cal_mod.design(params, point, levels, not quick)
    title = f"calibrate: {len(points)} plant points on {n_jobs} process(es)"
    with count_progress(0, title, quiet) as on_runs:
        if n_jobs == 1:
            cal = cal_mod.calibrate(
                scen, ctrls, params=params, centre=point, levels=levels, pairs=not quick, progress=on_runs
            )
        else:
            with local_pool(n_jobs) as pool:
                cal = cal_mod.calibrate(
                    scen, ctrls, params=params, centre=point, levels=levels, executor=pool, progress=on_runs
                )
    wall = time.perf_counter() - t0
    c1 = os.times()
    cpu = (c1.user + c1.system + c1.children_user + c1.children_system) - (
        c0.user + c0.system + c0.children_user + c0.children_system
    )
    image = None
    if plot:
        from ..report.calibration import plot_region
        from ..report.plots import figure_bytes

        image = figure_bytes(plot_region(cal))
    out_dir.mkdir(exist_ok=True)
    write_text(check_destination(out_dir / "margins.csv", "--out"), margins_csv(cal))
    if image is not None:
        write_bytes(check_destination(out_dir / "region.png", "--out"), image)
    print_calibration(out(), cal)
    typer.echo(
        f"{cal.runs} runs in {wall:.1f} s on {n_jobs} process(es), {cpu:.1f} s CPU; "
        f"wrote {out_dir / 'margins.csv'}" + (f" and {out_dir / 'region.png'}" if image is not None else ""),
        err=True,
    )


def _centre(point: Any, params: Any, items: list[str]) -> Any:
    """The shipped point with the ``--at NAME=VALUE`` values put in (each within its swept range)."""
    names = [p.name for p in params]
    for item in items:
        name, sep, value = item.partition("=")
        if not sep or name.strip() not in names:
            raise InputError(f"--at {item!r}: expected NAME=VALUE with NAME one of {', '.join(names)}")
        try:
            v = float(value)
        except ValueError:
            raise InputError(f"--at {item!r}: {value!r} is not a number") from None
        p = params[names.index(name.strip())]
        if not (math.isfinite(v) and p.low <= v <= p.high):
            raise InputError(f"--at {item!r}: {p.name} must be within the swept range [{p.low:g}, {p.high:g}]")
        point[names.index(name.strip())] = v
    return point
