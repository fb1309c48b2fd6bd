"""``nfgrip study``: a training over a grid of its parameters and the protocol, seeds, a pre-registered
selection re-run on fresh seeds; CSVs, a figure and a README in one folder."""

from __future__ import annotations

import contextlib
import shlex
import sys
import time
from pathlib import Path
from typing import Annotated, Any

import typer

from ..errors import InputError
from ..resources import resolve
from .common import PLANT_HELP, check_folder, check_jobs, check_plant, guarded, load_spec, nonempty_path
from .root import app


@app.command()
@guarded
def study(
    file: Annotated[str, typer.Argument(help="A kind: study file, or a shipped study's name (eta-sigma).")],
    out_dir: Annotated[
        Path, typer.Option("--out", parser=nonempty_path, help="Folder of the results (made if missing).")
    ] = Path("study"),
    executor_name: Annotated[
        str, typer.Option("--executor", help="local (a process pool) or ray (pip install 'nfgrip[ray]').")
    ] = "local",
    jobs: Annotated[
        int,
        typer.Option(min=0, help="Workers, at most 4 per core (0: one per core; with ray: CPUs of a local instance)."),
    ] = 0,
    ray_address: Annotated[
        str | None, typer.Option(help="Ray cluster to connect to (default: $RAY_ADDRESS, else start one locally).")
    ] = None,
    quiet: Annotated[bool, typer.Option(help="No progress on stderr.")] = False,
    plant: Annotated[str | None, typer.Option(help=PLANT_HELP + " Every trial of every cell runs on it.")] = None,
) -> None:
    """Train every cell of a study's grid on its seeds (cached by content), summarise each cell with
    bootstrap intervals, apply the file's selection rule and re-run its cell on fresh seeds."""
    from ..experiments.executors import EXECUTORS, executor
    from ..io import check_destinations_in, write_all
    from ..report.study import figure, readme, table_csv
    from ..repro.cache import check_cache, present
    from ..repro.plan import default_jobs, execute
    from ..repro.study import plan_study
    from ..repro.study_results import metric_of, run_study
    from .progress import cache_word, done_line, job_progress

    if executor_name not in EXECUTORS:
        raise InputError(f"--executor {executor_name!r}: one of {', '.join(EXECUTORS)}")
    check_jobs(jobs)
    check_plant(plant)
    if plant == "mujoco":
        from ..plant.mujoco_plant import load_mujoco

        load_mujoco()
    check_folder(out_dir, "--out")
    loaded = load_spec(resolve(file, "studies"), expect="study")
    sp = plan_study(loaded, plant)  # every cell checked before any work
    metric = metric_of(sp)
    n_jobs = jobs or default_jobs()
    names = ["study.csv", "summary.csv", "README.md", "figure.png"]
    if sp.spec.select is not None:
        names.append("fresh.csv")
    # every output and the cache checked before the work (no input overwritten)
    dests = check_destinations_in(out_dir, names, "--out", protect=[loaded.path])
    cache = out_dir / "cache"
    check_cache(cache, [*sp.train, *sp.judge])
    out_dir.mkdir(exist_ok=True)
    t0 = time.perf_counter()
    computed: set[str] = set()
    damaged: set[str] = set()

    def run(blocks: list[Any], title: str) -> dict[str, Any]:
        plan = sp.jobs(blocks)
        keys = [*plan.train, *plan.judge]
        check_cache(cache, keys)  # the fresh seeds' jobs, planned once the grid's have chosen the cell
        there = present(cache, keys)
        with job_progress(len(keys), title, quiet, cache_word(there)) as on_done:
            outcome = execute(plan, cache, n_jobs, on_done, executor=executor_name, ray_address=ray_address)
        computed.update(outcome.computed)
        damaged.update(outcome.computed & there)
        return outcome.payloads

    # one Ray instance for the grid and the fresh seeds
    with executor(executor_name, n_jobs, ray_address) if executor_name == "ray" else contextlib.nullcontext():
        res = run_study(sp, run)

    picture = figure(sp, res.summary, metric)
    everything = sp.jobs()
    total = len(everything.train) + len(everything.judge)
    provenance = {
        "jobs": total,
        "computed": len(computed),
        "cached": total - len(computed),
        "cache": str(cache),
        "wall_s": time.perf_counter() - t0,
        "workers": n_jobs,
        "executor": executor_name,
    }
    command = "nfgrip study " + shlex.join([file, "--out", str(out_dir), *(["--plant", plant] if plant else [])])
    outputs = [
        (dests["study.csv"], table_csv(res.rows).encode()),
        (dests["summary.csv"], table_csv(res.summary + res.fresh_summary).encode()),
    ]
    if sp.spec.select is not None:  # no cell selected: the header alone (no fresh.csv of an earlier run left)
        header = [*sp.fields, "seed", *sp.columns()]
        outputs.append((dests["fresh.csv"], table_csv(res.fresh_rows, header).encode()))
    if picture is not None:
        outputs.append((dests["figure.png"], picture))
    text = readme(sp, res, metric, command, "figure.png" if picture is not None else None, provenance)
    outputs.append((dests["README.md"], text.encode()))
    write_all(outputs)  # all or none
    seconds = time.perf_counter() - t0
    line = done_line(total, len(computed), len(damaged), seconds, f"{n_jobs} worker(s)", out_dir / "README.md")
    print(line, file=sys.stderr)
