"""``nfgrip reproduce``: the chapter end to end, every claim decided, a report folder written."""

from __future__ import annotations

import time
from collections import Counter
from dataclasses import dataclass, field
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
    plants: Annotated[
        list[str] | None,
        typer.Option(
            "--plant",
            help=PLANT_HELP
            + " Every trial, training and judging, runs on it (the calibration stays nfgrip's). Given twice"
            " (--plant nfgrip --plant mujoco): both plants' jobs in one run, each plant's report in DIR/PLANT/"
            " and their verdicts side by side in DIR/README.md and DIR/two-plants.json.",
        ),
    ] = None,
) -> None:
    """The chapter end to end: train, judge, decide every claim, write DIR/README.md and DIR/report.json."""
    from ..experiments.executors import EXECUTORS
    from ..io import check_destinations_in, write_all
    from ..report.reproduce import figure_names
    from ..repro.cache import check_cache, present
    from ..repro.plan import build_plan, combined, default_jobs, experiment_files, keys_of

    check_jobs(jobs)
    chosen = list(plants or [])
    for p in chosen:
        check_plant(p)
    twice = next((p for p in chosen if chosen.count(p) > 1), None)
    if twice is not None:
        raise InputError(f"--plant {twice!r} is given twice (give each plant once)")
    if "mujoco" in chosen:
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
    protect = [lo.path for lo in loaded]
    several = len(chosen) > 1
    reports: list[_Report] = []
    each: list[str | None] = [*chosen] or [None]
    for plant in each:
        plan = build_plan(loaded, quick=quick, seeds=seeds, seed=seed, plant=plant)
        folder = out_dir / plant if several and plant is not None else out_dir
        # every output and the cache checked before the work (no input overwritten)
        dests = _destinations(out_dir, folder, ["README.md", "report.json", *figure_names(plan)], protect)
        reports.append(_Report(plant, plan, folder, dests))
    top = check_destinations_in(out_dir, ["README.md", "two-plants.json"], "--out", protect=protect) if several else {}
    n_jobs = jobs or default_jobs()
    whole = combined([r.plan for r in reports]) if several else reports[0].plan
    keys = sorted(keys_of(whole))
    check_cache(out_dir / "cache", keys)
    for folder in [out_dir, *(r.folder for r in reports)]:
        folder.mkdir(exist_ok=True)
    there = present(out_dir / "cache", keys)
    total = len(keys)
    # a job of one plant's plan only is shown with its plant (the calibration is every plant's)
    tags = [(k, r.plant) for r in reports for k in keys_of(r.plan)] if several else []
    shared = {k for k, n in Counter(k for k, _ in tags).items() if n > 1}
    where = {k: p for k, p in tags if k not in shared}
    outcome, rows = _execute(
        whole, out_dir, n_jobs, total, len(loaded), there, executor_name, ray_address, quiet, where, len(reports)
    )
    damaged = len(outcome.computed & there)
    for row in rows:
        row["wall_s"] = float(outcome.payloads[row["key"]][1].get("wall_s", 0.0))
    outputs: list[tuple[Any, bytes]] = []
    made = []
    for r in reports:
        report, lines = _report_outputs(r, outcome, rows, out_dir, n_jobs, t0)
        outputs += lines
        made.append((r, report))
    side = None
    if several:
        from ..report.two_plants import readme as side_readme
        from ..repro.results import report_json
        from ..repro.two_plants import side_by_side

        side = side_by_side({str(r.plant): report for r, report in made})
        side["provenance"] = {
            "command": _command(experiments or [], chosen, quick, seeds, seed, jobs, executor_name, out_dir),
            "jobs": n_jobs,
            "computed": len(outcome.computed),
            "cached": total - len(outcome.computed),
            "cache": str(out_dir / "cache"),
            "wall_s": round(time.perf_counter() - t0, 1),
        }
        outputs.append((top["two-plants.json"], report_json(side).encode()))
        outputs.append((top["README.md"], side_readme(side, side["provenance"]).encode()))
    write_all(outputs)  # all or none
    for r, report in made:
        _print_summary(report, quick, r.plan, r.provenance, r.plant)
    if side is not None:
        from ..report.console import safe
        from ..report.two_plants import summary_line

        out().print(safe(summary_line(side)))
    seconds = time.perf_counter() - t0
    workers = f"{n_jobs} process(es)"
    typer.echo(done_line(total, len(outcome.computed), damaged, seconds, workers, out_dir / "README.md"), err=True)


@dataclass
class _Report:
    """One plant's report of a run: its plan, its folder, its outputs checked before the work."""

    plant: str | None
    plan: Any
    folder: Path
    dests: dict[str, Any]
    provenance: dict[str, Any] = field(default_factory=dict)


def _destinations(out_dir: Path, folder: Path, names: list[str], protect: list[Path]) -> dict[str, Any]:
    """The report files ``names`` in ``folder`` (``out_dir`` or a plant's folder in it), checked before the
    work: a plant's folder in an ``out_dir`` not made yet has nothing in the way."""
    from ..io import check_destinations_in

    if folder == out_dir or out_dir.is_dir():
        if folder != out_dir:
            check_folder(folder, "--out")
        return check_destinations_in(folder, names, "--out", protect=protect)
    rel = folder.relative_to(out_dir).as_posix()
    got = check_destinations_in(out_dir, [f"{rel}/{n}" for n in names], "--out", protect=protect)
    return {n: got[f"{rel}/{n}"] for n in names}


def _report_outputs(
    r: _Report, outcome: Any, rows: list[dict[str, Any]], out_dir: Path, n_jobs: int, t0: float
) -> tuple[dict[str, Any], list[tuple[Any, bytes]]]:
    """A plant's report (report.json's content) and its files: the figures, report.json, README.md (its
    provenance: the jobs of its plan)."""
    from ..io import check_destination
    from ..report.reproduce import figures, readme
    from ..repro.plan import keys_of
    from ..repro.results import report_dict, report_json

    plan, own = r.plan, keys_of(r.plan)
    report, tables = report_dict(plan, outcome.payloads)
    if r.plant is not None:
        report["plant"] = r.plant  # the default's report is as it was before there was a choice
    images = figures(plan, outcome.payloads)
    computed = len(outcome.computed & own)
    r.provenance = {
        "computed": computed,
        "cached": len(own) - computed,
        "cache": str(out_dir / "cache"),
        "jobs": n_jobs,
        "wall_s": time.perf_counter() - t0,
        "rows": [row for row in rows if row["key"] in own],
        "changed": _changed_constants(plan),
        "out": str(r.folder),
    }
    outputs = [(r.dests.get(n) or check_destination(r.folder / n, "--out"), data) for n, data in images.items()]
    outputs.append((r.dests["report.json"], report_json(report).encode()))
    outputs.append((r.dests["README.md"], readme(report, tables, plan, list(images), r.provenance).encode()))
    return report, outputs


def _command(
    experiments: list[str],
    plants: list[str],
    quick: bool,
    seeds: int | None,
    seed: int | None,
    jobs: int,
    executor: str,
    out_dir: Path,
) -> str:
    """The command line of this run (what a rerun types)."""
    import shlex

    words = ["nfgrip", "reproduce", *experiments]
    words += [w for p in plants for w in ("--plant", p)]
    words += ["--quick"] if quick else []
    words += ["--seeds", str(seeds)] if seeds is not None else []
    words += ["--seed", str(seed)] if seed is not None else []
    words += ["--jobs", str(jobs)] if jobs else []
    words += ["--executor", executor] if executor != "local" else []
    words += ["--out", str(out_dir)]
    return shlex.join(words)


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
    where: dict[str, str | None] | None = None,
    n_plants: int = 1,
) -> tuple[Any, list[dict[str, Any]]]:
    """The plan's jobs with their progress on stderr (:func:`.progress.job_progress`): the outcome, and a
    row per job as it finished (``there``: the keys with an entry in the cache before the run; one not
    served was damaged; ``where``: a job's plant, shown in the progress, for a run on several plants)."""
    from ..repro.plan import execute
    from .progress import cache_word, job_progress

    rows: list[dict[str, Any]] = []
    seeds_text = ", ".join(sorted({f"{len(ep.seeds)} seeds" for ep in plan.experiments}))
    title = f"{n_files} experiment(s) ({seeds_text})" + (f" on {n_plants} plants" if n_plants > 1 else "")
    with job_progress(total, title, quiet, cache_word(there)) as progress:

        def on_done(key: str, label: str, cached: bool) -> None:
            plant = (where or {}).get(key)
            progress(key, f"[{plant}] {label}" if plant else label, cached)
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
