"""``nfgrip compare``: supervised vs reinforcement vs hybrid on the sensor-failure protocol (Section 5.5)."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Annotated, Any

import typer

from ..errors import InputError
from .common import emit_json, guarded, load_scenario, nonempty_path, out
from .root import app

if TYPE_CHECKING:
    pass


@app.command()
@guarded
def compare(
    config: Annotated[
        Path | None,
        typer.Option(
            parser=nonempty_path, help="A `kind: training` file: its reinforcement, hybrid and supervised blocks."
        ),
    ] = None,
    init: Annotated[str | None, typer.Option(help="Start rule base of every method. Default: Table 5.1 (i).")] = None,
    scenario: Annotated[
        str | None, typer.Option("--scenario", "-s", help="The interactions' scenario. Default: sensor-failure.")
    ] = None,
    method: Annotated[
        list[str] | None,
        typer.Option("--method", "-m", help="supervised, reinforcement, hybrid (repeat; default all three)."),
    ] = None,
    seeds: Annotated[int, typer.Option(min=1, max=1000, help="Learners (seeds SEED, SEED+1, ...).")] = 20,
    seed: Annotated[int, typer.Option(min=0, help="The first seed.")] = 0,
    interactions: Annotated[int, typer.Option(min=2, max=1000, help="Interactions per trial.")] = 8,
    healthy: Annotated[
        list[str] | None,
        typer.Option(help="No-fault scenarios the final controllers are judged on, greedy (repeat)."),
    ] = None,
    plot: Annotated[
        Path | None,
        typer.Option(
            parser=nonempty_path,
            help="Draw Figures 5.10-5.12 over every learner and the learning curves (.png/.svg/.pdf).",
        ),
    ] = None,
    as_json: Annotated[bool, typer.Option("--json", help="Print the result as JSON.")] = False,
    quiet: Annotated[bool, typer.Option(help="No progress on stderr.")] = False,
) -> None:
    """Supervised vs reinforcement vs hybrid on the sensor-failure protocol, with the chapter's claims judged."""
    from ..build import setup_from_scenario, training_config
    from ..experiments import compare as cmp
    from ..learn.train import OnlineSource
    from ..report.compare import print_comparison
    from ..specs.flags import compare_spec

    chosen = method or list(cmp.COMPARED)
    bad = [m for m in chosen if m not in cmp.COMPARED]
    if bad:
        raise InputError(f"--method {bad[0]!r}: compare knows supervised, reinforcement, hybrid")
    spec = compare_spec(config, init, scenario, seed, interactions)
    cfg, _, _ = training_config(spec)
    # the hybrid's start may be widened to the whole rule grid (hybrid.consequents: all); the other methods
    # start from the init file's rules, as `train` and `reproduce` run them
    plain = training_config(spec.model_copy(update={"method": "reinforcement"}))[0].init
    trainers = cmp.trainers(chosen, cfg)
    src = cfg.source
    assert isinstance(src, OnlineSource)  # cmp.trainers refused any other
    healthy_setups = {h: setup_from_scenario(load_scenario(h).spec) for h in (healthy or ["section-5.5", "standard"])}
    schedule = src.schedule()
    seed_list = list(range(seed, seed + seeds))
    held_out = cmp.held_out_conditions(schedule(1)) if src.setup.faults else {}
    plot_fmt = plot_dest = None
    if plot is not None:
        from ..io import check_destination
        from ..report.plots import _pyplot, plot_format

        plot_fmt = plot_format(plot)
        plot_dest = check_destination(plot, "--plot")
        _pyplot()  # matplotlib present, before the runs
    from .progress import job_progress

    title = f"compare: {len(trainers)} method(s) x {seeds} seed(s), {interactions} interactions"
    with job_progress(len(trainers), title, quiet) as progress:
        done = lambda name: progress(name, f"{name} ({seeds} learners, judged)", False)  # noqa: E731
        results = []
        for name, trainer in trainers.items():  # in order; each from its own start
            start = cfg.init if name == "hybrid" else plain
            one = {name: trainer}
            results += cmp.compare(start, schedule, interactions, seed_list, one, healthy_setups, held_out, done)
    claim_rows = cmp.claims(results)
    if plot_dest is not None and plot_fmt is not None:
        _plot(plot_dest, plot_fmt, results, src, plain, seed_list)
    if as_json:
        emit_json(cmp.result_dict(results, claim_rows))
    else:
        faulty = src.protocol == "sensor-failure" and bool(src.setup.faults)
        print_comparison(out(), results, claim_rows, src.description, seed_list, faulty)


def _plot(dest: Any, fmt: str, results: Any, source: Any, start: Any, seeds: list[int]) -> None:
    """Figures 5.10-5.12 over every learner, with the learning curves (:func:`..report.compare.plot_figures`)."""
    from ..io import write_bytes
    from ..report.compare import plot_figures
    from ..report.plots import figure_bytes

    write_bytes(dest, figure_bytes(plot_figures(results, start, source, seeds), fmt))
