"""``nfgrip reproduce``: the chapter end to end, every claim decided, a report folder written."""

from __future__ import annotations

import time
from pathlib import Path
from typing import Annotated, Any

import typer

from ..errors import InputError
from .common import check_folder, check_jobs, guarded, load_spec, out
from .root import app


@app.command()
@guarded
def reproduce(
    experiments: Annotated[
        list[str] | None,
        typer.Argument(help="Experiment files or shipped names (figure-5.11, table-5.1, ...); none: all of them."),
    ] = None,
    out_dir: Annotated[Path, typer.Option("--out", help="Folder of the report (made if missing).")] = Path("report"),
    quick: Annotated[
        bool, typer.Option(help="Fewer seeds and shorter budgets (each file's quick block), the same code paths.")
    ] = False,
    seeds: Annotated[int | None, typer.Option(min=1, max=1000, help="Seeds per experiment (overrides files).")] = None,
    seed: Annotated[int | None, typer.Option(min=0, help="First seed of every experiment (overrides files).")] = None,
    jobs: Annotated[int, typer.Option(min=0, help="Worker processes, at most 4 per core (0: one per core).")] = 0,
) -> None:
    """The chapter end to end: train, judge, decide every claim, write DIR/README.md and DIR/report.json."""
    from ..io import check_destination, write_bytes, write_text
    from ..report.reproduce import figures, readme
    from ..repro.plan import build_plan, default_jobs, experiment_files
    from ..repro.results import report_dict, report_json

    check_jobs(jobs)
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
    plan = build_plan(loaded, quick=quick, seeds=seeds, seed=seed)
    n_jobs = jobs or default_jobs()
    out_dir.mkdir(exist_ok=True)
    dests = {n: check_destination(out_dir / n, "--out", force=True) for n in ("README.md", "report.json")}
    total = len(plan.train) + len(plan.judge) + (plan.calibration is not None)
    outcome, rows = _execute(plan, out_dir, n_jobs, total, len(loaded))
    for row in rows:
        row["wall_s"] = float(outcome.payloads[row["key"]][1].get("wall_s", 0.0))
    report, tables = report_dict(plan, outcome.payloads)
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
    }
    for name, data in images.items():
        write_bytes(check_destination(out_dir / name, "--out", force=True), data)
    write_text(dests["report.json"], report_json(report))
    write_text(dests["README.md"], readme(report, tables, plan, list(images), provenance))
    _print_summary(report, quick)
    typer.echo(
        f"{total} job(s): {len(outcome.computed)} computed, {total - len(outcome.computed)} from the cache, in "
        f"{time.perf_counter() - t0:.1f} s on {n_jobs} process(es); wrote {out_dir / 'README.md'}",
        err=True,
    )


def _execute(plan: Any, out_dir: Path, n_jobs: int, total: int, n_files: int) -> tuple[Any, list[dict[str, Any]]]:
    """The plan's jobs behind a progress bar on stderr: the outcome, and a row per job as it finished."""
    from rich.console import Console
    from rich.progress import (
        BarColumn,
        MofNCompleteColumn,
        Progress,
        TextColumn,
        TimeElapsedColumn,
        TimeRemainingColumn,
    )

    from ..repro.plan import execute

    rows: list[dict[str, Any]] = []
    err = Console(stderr=True, highlight=False)
    with Progress(
        TextColumn("{task.description}"),
        BarColumn(),
        MofNCompleteColumn(),
        TimeElapsedColumn(),
        TextColumn("left"),
        TimeRemainingColumn(),
        console=err,
        transient=True,
    ) as bar:
        seeds_text = ", ".join(sorted({f"{len(ep.seeds)} seeds" for ep in plan.experiments}))
        task = bar.add_task(f"{n_files} experiment(s) ({seeds_text}), {total} job(s)", total=total)

        def on_done(key: str, label: str, cached: bool) -> None:
            bar.advance(task)
            bar.update(task, description=f"{'cached' if cached else 'done'}: {label[:60]}")
            rows.append({"key": key, "label": label, "cached": cached})

        outcome = execute(plan, out_dir / "cache", n_jobs, on_done)
    return outcome, rows


def _print_summary(report: dict[str, Any], quick: bool) -> None:
    """One row per claim: its verdict, the conditions that hold, the experiments that decide it."""
    from rich.table import Table

    from ..report.reproduce import summary_rows
    from ..repro.claims import SHORT

    t = Table("claim", "verdict", "conditions", "experiments", title="nfgrip reproduce" + (" --quick" if quick else ""))
    for k, v, e, n in summary_rows(report):
        exps = report["claims"][k]["experiments"]
        shown = e if len(exps) <= 2 else f"{exps[0]} … {exps[-1]} ({len(exps)})"
        t.add_row(f"{k}: {SHORT[k]}", v, n.replace(" conditions hold", " hold"), shown)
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
