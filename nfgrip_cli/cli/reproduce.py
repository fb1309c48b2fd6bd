"""``nfgrip reproduce``: the chapter end to end, every claim decided, a report folder written."""

from __future__ import annotations

import time
from pathlib import Path
from typing import Annotated, Any

import typer

from ..errors import InputError
from .common import PLANT_HELP, check_folder, check_jobs, check_plant, guarded, load_spec, nonempty_path, out
from .progress import done_line
from .root import app


@app.command()
@guarded
def reproduce(
    experiments: Annotated[
        list[str] | None,
        typer.Argument(help="Experiment files or shipped names (figure-5.11, table-5.1, ...); none: all of them."),
    ] = None,
    out_dir: Annotated[
        Path, typer.Option("--out", parser=nonempty_path, help="Folder of the report (made if missing).")
    ] = Path("report"),
    quick: Annotated[
        bool, typer.Option(help="Fewer seeds and shorter budgets (each file's quick block), the same code paths.")
    ] = False,
    seeds: Annotated[int | None, typer.Option(min=1, max=1000, help="Seeds per experiment (overrides files).")] = None,
    seed: Annotated[
        int | None, typer.Option(min=0, max=2**32 - 1, help="First seed of every experiment (overrides files).")
    ] = None,
    jobs: Annotated[int, typer.Option(min=0, help="Worker processes, at most 4 per core (0: one per core).")] = 0,
    executor_name: Annotated[
        str, typer.Option("--executor", help="local (a process pool) or ray (pip install 'nfgrip[ray]').")
    ] = "local",
    ray_address: Annotated[
        str | None, typer.Option(help="Ray cluster to connect to (default: $RAY_ADDRESS, else start one locally).")
    ] = None,
    quiet: Annotated[bool, typer.Option(help="No progress on stderr (the summary and the last line stay).")] = False,
    plant: Annotated[
        str | None,
        typer.Option(
            help=PLANT_HELP + " Every trial, training and judging, runs on it (the calibration stays nfgrip's)."
        ),
    ] = None,
) -> None:
    """The chapter end to end: train, judge, decide every claim, write DIR/README.md and DIR/report.json."""
    from ..experiments.executors import EXECUTORS
    from ..io import check_destination, check_destinations_in, write_all
    from ..report.reproduce import figure_names, figures, readme
    from ..repro.cache import check_cache, present
    from ..repro.plan import build_plan, default_jobs, experiment_files
    from ..repro.results import report_dict, report_json

    check_jobs(jobs)
    check_plant(plant)
    if plant == "mujoco":
        from ..plant.mujoco_plant import load_mujoco

        load_mujoco()
    if executor_name not in EXECUTORS:
        raise InputError(f"--executor {executor_name!r}: one of {', '.join(EXECUTORS)}")
    check_folder(out_dir, "--out")
    files = experiment_files(experiments or [])
    if not files:
        raise InputError("no experiment files found")
    loaded = [load_spec(f, expect="experiment") for f in files]
    names = [lo.spec.name for lo in loaded]
    dup = next((n for n in names if names.count(n) > 1), None)
    if dup is not None:
        raise InputError(f"experiment {dup!r} is given twice")
    t0 = time.perf_counter()
    # every file read and checked before anything is written
    plan = build_plan(loaded, quick=quick, seeds=seeds, seed=seed, plant=plant)
    n_jobs = jobs or default_jobs()
    # every output and the cache checked before the work (no input overwritten)
    dests = check_destinations_in(
        out_dir, ["README.md", "report.json", *figure_names(plan)], "--out", protect=[lo.path for lo in loaded]
    )
    keys = [*plan.train, *plan.judge, *([plan.calibration.key] if plan.calibration is not None else [])]
    check_cache(out_dir / "cache", keys)
    out_dir.mkdir(exist_ok=True)
    there = present(out_dir / "cache", keys)
    total = len(plan.train) + len(plan.judge) + (plan.calibration is not None)
    outcome, rows = _execute(plan, out_dir, n_jobs, total, len(loaded), there, executor_name, ray_address, quiet)
    damaged = len(outcome.computed & there)
    for row in rows:
        row["wall_s"] = float(outcome.payloads[row["key"]][1].get("wall_s", 0.0))
    report, tables = report_dict(plan, outcome.payloads)
    if plant is not None:
        report["plant"] = plant  # the default's report is as it was before there was a choice
    images = figures(plan, outcome.payloads)
    changed = _changed_constants(plan)
    provenance = {
        "computed": len(outcome.computed),
        "cached": total - len(outcome.computed),
        "cache": str(out_dir / "cache"),
        "jobs": n_jobs,
        "wall_s": time.perf_counter() - t0,
        "rows": rows,
        "changed": changed,
        "out": str(out_dir),
    }
    outputs = [(dests.get(n) or check_destination(out_dir / n, "--out"), data) for n, data in images.items()]
    outputs.append((dests["report.json"], report_json(report).encode()))
    outputs.append((dests["README.md"], readme(report, tables, plan, list(images), provenance).encode()))
    write_all(outputs)  # all or none
    _print_summary(report, quick, plan, provenance, plant)
    seconds = time.perf_counter() - t0
    workers = f"{n_jobs} process(es)"
    typer.echo(done_line(total, len(outcome.computed), damaged, seconds, workers, out_dir / "README.md"), err=True)


def _execute(
    plan: Any,
    out_dir: Path,
    n_jobs: int,
    total: int,
    n_files: int,
    there: set[str],
    executor: str,
    ray_address: str | None,
    quiet: bool,
) -> tuple[Any, list[dict[str, Any]]]:
    """The plan's jobs with their progress on stderr (:func:`.progress.job_progress`): the outcome, and a
    row per job as it finished (``there``: the keys with an entry in the cache before the run; one not
    served was damaged)."""
    from ..repro.plan import execute
    from .progress import cache_word, job_progress

    rows: list[dict[str, Any]] = []
    seeds_text = ", ".join(sorted({f"{len(ep.seeds)} seeds" for ep in plan.experiments}))
    with job_progress(total, f"{n_files} experiment(s) ({seeds_text})", quiet, cache_word(there)) as progress:

        def on_done(key: str, label: str, cached: bool) -> None:
            progress(key, label, cached)
            rows.append({"key": key, "label": label, "cached": cached})

        outcome = execute(plan, out_dir / "cache", n_jobs, on_done, executor=executor, ray_address=ray_address)
    return outcome, rows


def _print_summary(
    report: dict[str, Any],
    quick: bool,
    plan: Any = None,
    provenance: dict[str, Any] | None = None,
    plant: str | None = None,
) -> None:
    """What departs from the chapter (a line each), then one row per claim: its verdict, the conditions
    that hold, the experiments that decide it."""
    from rich.table import Table

    from ..report.console import safe
    from ..report.reproduce import departures, preview_word, summary_rows
    from ..repro.claims import SHORT

    items = departures(plan, report, provenance) if plan is not None and provenance is not None else []
    if items and provenance is not None:
        where = Path(provenance["out"]) / "README.md"
        out().print(safe(f"What departs from the chapter (evidence: {where}, its first section):"))
        for title, _, evidence in items:
            files = ", ".join(t for p, t in evidence if not str(p).startswith("#"))
            out().print(safe(f"  - {title}" + (f" ({files})" if files else "")))

    preview = report.get("preview")
    cols = ["claim", "verdict", "conditions", "experiments", *(["quick = full?"] if preview else [])]
    title = "nfgrip reproduce" + (" --quick" if quick else "") + (f" --plant {plant}" if plant else "")
    t = Table(*cols, title=title)
    for k, v, e, n in summary_rows(report):
        exps = report["claims"][k]["experiments"]
        shown = e if len(exps) <= 2 else f"{exps[0]} … {exps[-1]} ({len(exps)})"
        row = [f"{k}: {SHORT[k]}", v, n.replace(" conditions hold", " hold"), safe(shown)]
        if preview:
            row.append(preview_word(preview[k]))
        t.add_row(*row)
    out().print(t)


def _changed_constants(plan: Any) -> dict[str, Any]:
    """Per training file used: the GARIC options it sets away from the chapter's defaults."""
    from ..specs.training import with_overrides

    defaults = with_overrides(None, None, {}, {}, {}).reinforcement.model_dump()
    seen: dict[str, Any] = {}
    for ep in plan.experiments:
        for rp in ep.runs.values():
            if rp.training_file is None or rp.method == "supervised":
                continue
            name = Path(rp.training_file).name
            if name in seen:
                continue
            if rp.method == "limiter":
                seen[name] = "controller (2)'s learner: every constant is nfgrip's (the chapter gives none)"
                continue
            own = load_spec(rp.training_file, expect="training").spec.reinforcement.model_dump()
            skip = ("scenario", "protocol", "interactions", "interaction_s")
            seen[name] = {k: v for k, v in own.items() if k not in skip and v != defaults.get(k)}
    return seen
