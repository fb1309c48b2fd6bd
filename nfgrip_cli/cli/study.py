"""``nfgrip study``: a training over a grid of its parameters and the protocol, seeds, a pre-registered
selection re-run on fresh seeds; CSVs, a figure and a README in one folder."""

from __future__ import annotations

import shlex
import sys
import time
from pathlib import Path
from typing import Annotated, Any

import typer

from ..errors import InputError
from ..resources import resolve
from .common import check_folder, check_jobs, guarded, load_spec, nonempty_path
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
) -> None:
    """Train every cell of a study's grid on its seeds (cached by content), summarise each cell with
    bootstrap intervals, apply the file's selection rule and re-run its cell on fresh seeds."""
    from ..experiments.executors import EXECUTORS
    from ..io import check_destinations_in, write_all
    from ..report.study import figure, readme, table_csv
    from ..repro.cache import check_cache
    from ..repro.plan import default_jobs, execute
    from ..repro.study import metric_of, plan_study, run_study
    from .progress import job_progress

    if executor_name not in EXECUTORS:
        raise InputError(f"--executor {executor_name!r}: one of {', '.join(EXECUTORS)}")
    check_jobs(jobs)
    check_folder(out_dir, "--out")
    loaded = load_spec(resolve(file, "studies"), expect="study")
    sp = plan_study(loaded)  # every cell checked before any work
    metric = metric_of(sp)
    n_jobs = jobs or default_jobs()
    names = ["study.csv", "summary.csv", "README.md", "figure.png"]
    if sp.spec.select is not None:
        names.append("fresh.csv")
    # every output and the cache checked before the work (no input overwritten)
    dests = check_destinations_in(out_dir, names, "--out", protect=[loaded.path])
    cache = out_dir / "cache"
    check_cache(cache, [*sp.train, *sp.judge])  # the fresh seeds' jobs are checked when they are planned
    out_dir.mkdir(exist_ok=True)
    t0 = time.perf_counter()
    computed = 0

    def run(blocks: list[Any], title: str) -> dict[str, Any]:
        nonlocal computed
        plan = sp.jobs(blocks)
        total = len(plan.train) + len(plan.judge)
        with job_progress(total, title, quiet) as on_done:
            outcome = execute(plan, cache, n_jobs, on_done, executor=executor_name, ray_address=ray_address)
        computed += len(outcome.computed)
        return outcome.payloads

    import contextlib

    from ..experiments.executors import executor

    stack = contextlib.ExitStack()
    if executor_name == "ray":  # one Ray instance for the grid and the fresh seeds
        stack.enter_context(executor("ray", n_jobs, ray_address))
    with stack:
        res = run_study(sp, run)

    picture = figure(sp, res.summary, metric)
    total = len(sp.jobs().train) + len(sp.jobs().judge)
    provenance = {
        "jobs": total,
        "computed": computed,
        "cached": total - computed,
        "cache": str(cache),
        "wall_s": time.perf_counter() - t0,
        "workers": n_jobs,
        "executor": executor_name,
    }
    command = "nfgrip study " + shlex.join([file, "--out", str(out_dir)])
    outputs = [
        (dests["study.csv"], table_csv(res.rows).encode()),
        (dests["summary.csv"], table_csv(res.summary + res.fresh_summary).encode()),
    ]
    if res.selection is not None:
        outputs.append((dests["fresh.csv"], table_csv(res.fresh_rows).encode()))
    if picture is not None:
        outputs.append((dests["figure.png"], picture))
    text = readme(sp, res, metric, command, "figure.png" if picture is not None else None, provenance)
    outputs.append((dests["README.md"], text.encode()))
    write_all(outputs)  # all or none
    print(
        f"{total} job(s): {computed} computed, {total - computed} from the cache, in "
        f"{time.perf_counter() - t0:.1f} s on {n_jobs} worker(s); wrote {out_dir / 'README.md'}",
        file=sys.stderr,
    )
