"""The ``nfgrip`` command line: thin wrappers that load specs, call the core and render results.

Errors the user can act on (:class:`NfgripError`) are printed to stderr and exit with code 2;
anything else is a bug and keeps its traceback.
"""

from __future__ import annotations

import functools
import json
import math
import sys
from collections.abc import Callable
from pathlib import Path
from typing import Annotated, Any, TypeVar

import numpy as np
import typer
from rich.console import Console
from rich.table import Table

from . import __version__
from .build import network_from_spec
from .errors import InputError, NfgripError, SpecError
from .resources import resolve
from .specs import KINDS, Loaded, load_spec
from .specs.rulebase import RulebaseSpec

app = typer.Typer(
    name="nfgrip",
    help="Neurofuzzy grip control: validate, evaluate, simulate, train and export rule bases.",
    no_args_is_help=True,
    add_completion=True,
    pretty_exceptions_enable=False,
)
table_app = typer.Typer(help="Rule tables in the chapter's layout.", no_args_is_help=True)
export_app = typer.Typer(help="Export rule bases to other fuzzy tools.", no_args_is_help=True)
app.add_typer(table_app, name="table")
data_app = typer.Typer(help="Demonstration data for supervised learning.", no_args_is_help=True)
app.add_typer(export_app, name="export")
app.add_typer(data_app, name="data")

out = Console(highlight=False, soft_wrap=True)
F = TypeVar("F", bound=Callable[..., Any])


def guarded(fn: F) -> F:
    """The one error funnel: NfgripError -> message on stderr, exit code 2, nothing written."""

    @functools.wraps(fn)
    def wrapper(*args: Any, **kwargs: Any) -> Any:
        try:
            return fn(*args, **kwargs)
        except NfgripError as e:
            typer.echo(f"error: {e}" if not isinstance(e, SpecError) else str(e), err=True)
            raise typer.Exit(2) from None

    return wrapper  # type: ignore[return-value]


def emit_json(obj: Any) -> None:
    sys.stdout.write(json.dumps(obj, indent=2, sort_keys=True, allow_nan=False) + "\n")


def load_rulebase(name: str) -> Loaded:
    return load_spec(resolve(name, "rulebases"), expect="rulebase")


def version_callback(value: bool) -> None:
    if value:
        typer.echo(f"nfgrip {__version__}")
        raise typer.Exit()


@app.callback()
def _root(
    version: Annotated[
        bool, typer.Option("--version", callback=version_callback, is_eager=True, help="Print the version.")
    ] = False,
) -> None:
    pass


# ----------------------------------------------------------------------------- validate
@app.command()
@guarded
def validate(
    files: Annotated[list[Path], typer.Argument(help="YAML files of any kind nfgrip knows.")],
    strict: Annotated[bool, typer.Option(help="Treat coverage warnings as errors.")] = False,
    as_json: Annotated[bool, typer.Option("--json", help="Print the summaries as JSON.")] = False,
) -> None:
    """Check files and print a summary of each: inputs, sets, antecedents, possible and listed rules."""
    from .report.summary import describe

    results: list[dict[str, Any]] = []
    failed = 0
    for f in files:
        try:
            loaded = load_spec(f, strict=strict)
        except SpecError as e:
            failed += 1
            results.append({"file": str(f), "ok": False, "errors": [p.render(str(f)) for p in e.problems]})
            typer.echo(str(e), err=True)
            continue
        results.append(describe(loaded))
    if as_json:
        emit_json(results)
    else:
        for r in results:
            if r["ok"]:
                _print_summary(r)
        out.print(f"{len(files) - failed} of {len(files)} file(s) valid")
    if failed:
        raise typer.Exit(2)


def _print_summary(r: dict[str, Any]) -> None:
    out.print(f"[bold]{r['file']}[/bold]: {r['kind']} ok")
    skip = {"file", "kind", "ok", "warnings"}
    for k, v in r.items():
        if k in skip:
            continue
        if isinstance(v, dict):
            inner = "; ".join(f"{kk}: {_short(vv)}" for kk, vv in v.items())
            out.print(f"  {k}: {inner}")
        else:
            out.print(f"  {k}: {_short(v)}")
    for w in r["warnings"]:
        out.print(f"  [yellow]warning[/yellow]: {w}")


def _short(v: Any) -> str:
    if isinstance(v, dict):
        return ", ".join(f"{k}={_short(x)}" for k, x in v.items())
    if isinstance(v, list):
        return "[" + ", ".join(_short(x) for x in v) + "]"
    return str(v)


# ----------------------------------------------------------------------------- eval
def _parse_assignments(values: list[str], names: tuple[str, ...]) -> dict[str, float]:
    got: dict[str, float] = {}
    for item in values:
        if "=" not in item:
            raise InputError(f"--input {item!r}: write NAME=VALUE, e.g. --input {names[0]}=12.5")
        k, _, v = item.partition("=")
        k = k.strip()
        if k not in names:
            raise InputError(f"--input {item!r}: unknown input {k!r} (inputs: {', '.join(names)})")
        if k in got:
            raise InputError(f"--input {k} given twice")
        try:
            got[k] = float(v)
        except ValueError:
            raise InputError(f"--input {item!r}: {v!r} is not a number") from None
        if not math.isfinite(got[k]):
            raise InputError(f"--input {item!r}: give a finite number (values outside the range are clipped)")
    missing = [n for n in names if n not in got]
    if missing:
        raise InputError(f"missing --input for {', '.join(missing)}")
    return got


@app.command("eval")
@guarded
def eval_cmd(
    rulebase: Annotated[str, typer.Argument(help="Rule-base file, or the name of a shipped one.")],
    inputs: Annotated[
        list[str] | None, typer.Option("--input", "-i", help="NAME=VALUE in the input's unit; once per input.")
    ] = None,
    csv_in: Annotated[Path | None, typer.Option("--csv", help="Batch: CSV with one column per input.")] = None,
    out_path: Annotated[Path | None, typer.Option("--out", help="Where to write the batch result CSV.")] = None,
    top: Annotated[int, typer.Option(help="Show at most this many fired rules.")] = 10,
    as_json: Annotated[bool, typer.Option("--json", help="Print the result as JSON.")] = False,
) -> None:
    """Evaluate a rule base at one point (with the rules that fired) or on a CSV batch."""
    from .report import console
    from .tabular import fmt_float, read_csv, to_csv

    loaded = load_rulebase(rulebase)
    net = network_from_spec(loaded.spec)
    if csv_in is not None:
        if inputs:
            raise InputError("give either --input or --csv, not both")
        units = {p.name: p.unit for p in net.inputs}
        table = read_csv(csv_in, required=net.input_names, units=units)
        if net.output_name in table.names:
            raise InputError(f"{csv_in}: already has a column {net.output_name!r}")
        X = np.stack([table.floats(n) for n in net.input_names], axis=1)
        y = net.forward(X)
        header = table.header + [f"{net.output_name} [{net.output_unit}]" if net.output_unit else net.output_name]
        text = to_csv(header, [row + [fmt_float(v)] for row, v in zip(table.rows, y, strict=True)])
        if out_path is None:
            sys.stdout.write(text)
        else:
            from .report.io import atomic_write_text

            atomic_write_text(out_path, text, protect=(csv_in, loaded.path))
            typer.echo(f"wrote {len(y)} row(s) to {out_path}", err=True)
        return
    if out_path is not None:
        raise InputError("--out is for --csv batches")
    values = _parse_assignments(inputs or [], net.input_names)
    result = console.explain_point(net, values)
    if as_json:
        emit_json(result)
    else:
        console.print_explanation(out, result, top)


# ----------------------------------------------------------------------------- table export
@table_app.command("export")
@guarded
def table_export(
    files: Annotated[list[str], typer.Argument(help="Rule bases; several of one structure give one tuple per cell.")],
    rows: Annotated[str | None, typer.Option(help="Input on the rows (default: the first).")] = None,
    columns: Annotated[str | None, typer.Option(help="Input on the columns (default: the second).")] = None,
    digits: Annotated[int, typer.Option(min=0, max=6, help="Decimals of the confidences.")] = 2,
    out_path: Annotated[Path | None, typer.Option("--out", help="Write the Markdown here.")] = None,
) -> None:
    """Print rule tables as Markdown in the chapter's layout (Tables 5.1-5.6)."""
    from .report.markdown import rule_table

    loaded = [load_rulebase(f) for f in files]
    specs: list[RulebaseSpec] = [lo.spec for lo in loaded]
    text = rule_table(specs, list(files), rows=rows, columns=columns, digits=digits)
    if out_path is None:
        sys.stdout.write(text)
    else:
        from .report.io import atomic_write_text

        atomic_write_text(out_path, text, protect=tuple(lo.path for lo in loaded))
        typer.echo(f"wrote {out_path}", err=True)


# ----------------------------------------------------------------------------- export fll
@export_app.command("fll")
@guarded
def export_fll(
    rulebase: Annotated[str, typer.Argument(help="Rule-base file, or the name of a shipped one.")],
    out_path: Annotated[Path | None, typer.Option("--out", help="Write the FLL here.")] = None,
) -> None:
    """The rule base in the FuzzyLite Language (runs unchanged in fuzzylite C++, Java, Python)."""
    from .report.fll import to_fll

    loaded = load_rulebase(rulebase)
    text = to_fll(network_from_spec(loaded.spec), name=loaded.spec.name, description=loaded.spec.source)
    if out_path is None:
        sys.stdout.write(text)
    else:
        from .report.io import atomic_write_text

        atomic_write_text(out_path, text, protect=(loaded.path,))
        typer.echo(f"wrote {out_path}", err=True)


# ----------------------------------------------------------------------------- simulate
DEFAULT_RULEBASE = "table-5.1-supervised"
DEFAULT_SCENARIO = "standard"


def _check_out_dir(path: Path | None, option: str) -> None:
    if path is not None and not (path.parent if str(path.parent) else Path(".")).is_dir():
        raise InputError(f"{option} {path}: folder {path.parent} does not exist")


@app.command()
@guarded
def simulate(
    rulebase: Annotated[
        list[str] | None,
        typer.Option(
            "--rulebase", "-r", help=f"Controller rule base (repeat to compare). Default: {DEFAULT_RULEBASE}."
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
    trace: Annotated[Path | None, typer.Option(help="Write the time series as CSV (units in the header).")] = None,
    plot: Annotated[
        Path | None, typer.Option(help="Draw the four panels (slip, voltage, force, acceleration): .png, .svg or .pdf.")
    ] = None,
    as_json: Annotated[bool, typer.Option("--json", help="Print the metrics as JSON.")] = False,
) -> None:
    """Run rule-base controllers in closed loop on the simulated gripper and report grip metrics."""
    from .build import setup_from_scenario
    from .report.io import atomic_write_bytes, atomic_write_text
    from .report.simulation import print_results, trace_csv
    from .sim.controllers import NetworkController
    from .sim.experiments import run_grid
    from .sim.results import SimResult, result_dict

    _check_out_dir(trace, "--trace")
    _check_out_dir(plot, "--plot")
    plot_format = _plot_format(plot)
    rbs = [load_rulebase(r) for r in (rulebase or [DEFAULT_RULEBASE])]
    scs = [load_spec(resolve(s, "scenarios"), expect="scenario") for s in (scenario or [DEFAULT_SCENARIO])]
    controllers = dict(
        zip(
            _labels([lo.spec.name for lo in rbs]),
            [NetworkController(network_from_spec(lo.spec), str(lo.path)) for lo in rbs],
            strict=True,
        )
    )
    setups = dict(zip(_labels([sc.spec.name for sc in scs]), [setup_from_scenario(sc.spec) for sc in scs], strict=True))
    inputs = tuple(lo.path for lo in rbs + scs)
    keep = trace is not None or plot is not None
    grid = run_grid(setups, controllers, range(seed, seed + seeds), keep_traces=keep)
    results = [
        SimResult(c, s, seed, grid.metrics[(s, c)], None if grid.traces is None else grid.traces[(s, c)])
        for s in setups
        for c in controllers
    ]
    image = None
    if plot is not None:
        from .report.plots import figure_bytes, plot_results

        image = figure_bytes(plot_results(results), plot_format)  # before anything is written: it may fail
    if trace is not None:
        atomic_write_text(trace, trace_csv(results), protect=inputs)
    if plot is not None and image is not None:
        atomic_write_bytes(plot, image, protect=inputs)
    if as_json:
        emit_json([result_dict(r) for r in results])
    else:
        print_results(out, results)


def _labels(names: list[str]) -> list[str]:
    """Names made unique in order: a repeated name gets ``#2``, ``#3``, ..."""
    seen: dict[str, int] = {}
    out = []
    for n in names:
        seen[n] = seen.get(n, 0) + 1
        out.append(n if seen[n] == 1 else f"{n}#{seen[n]}")
    return out


PLOT_FORMATS = {".png": "png", ".svg": "svg", ".pdf": "pdf"}


def _plot_format(path: Path | None) -> str:
    if path is None:
        return "png"
    fmt = PLOT_FORMATS.get(path.suffix.lower())
    if fmt is None:
        raise InputError(f"--plot {path}: give a .png, .svg or .pdf file name (the suffix picks the format)")
    return fmt


# ----------------------------------------------------------------------------- data record / train
DEFAULT_DEMO_SCENARIOS = ("can-50g", "can-125g", "can-210g")


def _check_new_output(path: Path | None, option: str, force: bool, protect: tuple[Path, ...] = ()) -> None:
    """Before any work: the folder exists, an existing file needs --force, inputs are never overwritten."""
    if path is None:
        return
    _check_out_dir(path, option)
    if any(q.exists() and path.exists() and path.resolve() == q.resolve() for q in protect):
        raise InputError(f"{option} {path}: refusing to overwrite an input file")
    if path.exists() and not force:
        raise InputError(f"{option} {path}: exists; use --force to overwrite")


@data_app.command("record")
@guarded
def data_record(
    out_path: Annotated[Path, typer.Option("--out", help="Demonstration CSV to write.")],
    scenario: Annotated[
        list[str] | None, typer.Option("--scenario", "-s", help="Scenarios the operator grips in turn (repeat).")
    ] = None,
    mass: Annotated[
        list[float] | None, typer.Option(help="Object mass, kg, applied to each scenario (repeat).")
    ] = None,
    trials: Annotated[int, typer.Option(min=1, help="Successful trials to keep (chapter: 15).")] = 15,
    max_attempts: Annotated[int, typer.Option(min=1, help="Give up after this many trials.")] = 200,
    seed: Annotated[int, typer.Option(min=0, help="Seed of the operator, disturbances and noise.")] = 0,
    force: Annotated[bool, typer.Option(help="Overwrite an existing output file.")] = False,
) -> None:
    """Record demonstrations: a simulated operator grips with the chapter's keys; keeps held trials only."""
    from .build import demo_setups
    from .datasets import demonstrations_csv
    from .learn.train import RecordSource, record
    from .report.io import atomic_write_text

    scen = scenario or list(DEFAULT_DEMO_SCENARIOS)
    setups, inputs = demo_setups(scen, mass or [])
    _check_new_output(out_path, "--out", force, inputs)
    demos = record(RecordSource(tuple(setups), trials, max_attempts, ", ".join(scen)), seed)
    comment = f"nfgrip {__version__} data record --seed {seed}; scenarios: {', '.join(scen)}" + (
        f"; masses (kg): {', '.join(map(str, mass))}" if mass else ""
    )
    atomic_write_text(out_path, demonstrations_csv(demos, comment), protect=inputs, force=True)
    d = demos.discarded
    typer.echo(
        f"kept {demos.n_kept} of {demos.attempts} trials (discarded: dropped {d['dropped']}, crushed "
        f"{d['crushed']}, not held OK {d['not_ok']}); wrote {demos.n_rows} rows to {out_path}",
        err=True,
    )


@app.command()
@guarded
def train(
    out_path: Annotated[Path, typer.Option("--out", help="Learned rule base (kind: rulebase) to write.")],
    method: Annotated[str, typer.Option(help="Learning method.")] = "supervised",
    config: Annotated[Path | None, typer.Option(help="A `kind: training` file; flags override it.")] = None,
    data: Annotated[
        Path | None, typer.Option(help="Demonstration CSV (default: record with the operator model).")
    ] = None,
    init: Annotated[
        str | None, typer.Option(help="Rule base giving the structure (and the start with --no-from-scratch).")
    ] = None,
    from_scratch: Annotated[
        bool | None,
        typer.Option(
            "--from-scratch/--no-from-scratch", help="Every cell may use every output set, confidences uniform."
        ),
    ] = None,
    seed: Annotated[int | None, typer.Option(min=0, help="Seed of every random draw.")] = None,
    eta: Annotated[float | None, typer.Option(help="(Largest) learning rate (chapter: 0.5).")] = None,
    momentum: Annotated[float | None, typer.Option(help="Momentum (chapter: 0.5).")] = None,
    target_mse: Annotated[
        float | None, typer.Option(help="Stop at this mean squared error, V^2 (chapter: 0.2).")
    ] = None,
    max_epochs: Annotated[int | None, typer.Option(min=1, help="Epoch limit (then: not converged).")] = None,
    mode: Annotated[str | None, typer.Option(help="batch or online.")] = None,
    history: Annotated[Path | None, typer.Option(help="Write the error curve (epoch, MSE) as CSV.")] = None,
    force: Annotated[bool, typer.Option(help="Allow overwriting an existing output (never an input).")] = False,
) -> None:
    """Learn rule confidences from demonstrations (delta rule with momentum) and write a rule base."""
    import time

    from rich.progress import BarColumn, Progress, TextColumn

    from .build import rules_from_network, training_config
    from .learn.train import METHODS, history_rows
    from .learn.train import train as run_training
    from .report.io import atomic_write_text
    from .report.rulebase_file import rulebase_text
    from .specs.training import with_overrides
    from .tabular import fmt_float, to_csv

    if method not in METHODS:
        raise InputError(f"--method {method!r}: this version trains {', '.join(map(repr, METHODS))}")
    loaded = None if config is None else load_spec(config, expect="training")
    tspec = with_overrides(
        None if loaded is None else loaded.spec,
        None if config is None else config.parent,
        {"init": init, "from_scratch": from_scratch, "seed": seed, "data": None if data is None else str(data)},
        {"eta": eta, "momentum": momentum, "target_mse": target_mse, "max_epochs": max_epochs, "mode": mode},
    )
    cfg, files = training_config(tspec)
    protect = tuple(p for p in (*files, config) if p is not None)
    _check_new_output(out_path, "--out", force, protect)
    _check_new_output(history, "--history", force, protect)
    if tspec.data is None:
        rec = tspec.record
        typer.echo(
            f"no --data: recording {rec.trials} demonstrations with the operator model (seed {tspec.seed})",
            err=True,
        )
    t0 = time.perf_counter()
    with Progress(
        TextColumn("epoch {task.completed:>5.0f}"),
        BarColumn(),
        TextColumn("MSE {task.fields[mse]:.4f} V²"),
        transient=True,
        console=Console(stderr=True),
    ) as prog:
        task = prog.add_task("train", total=tspec.supervised.max_epochs, mse=float("nan"))

        def cb(epoch: int, mse: float) -> None:
            prog.update(task, completed=epoch, mse=mse)

        res = run_training(cfg, cb)
    wall = time.perf_counter() - t0
    text = rulebase_text(
        load_rulebase(tspec.init).spec,
        out_path.stem,
        f"nfgrip train --method {cfg.method} ({res.provenance['data']})",
        rules_from_network(res.network),
        res.provenance,
    )
    hist_text = to_csv(["epoch", "mse [V^2]"], [[i, fmt_float(v)] for i, v in history_rows(res)])
    atomic_write_text(out_path, text, protect=protect, force=True)
    if history is not None:
        atomic_write_text(history, hist_text, protect=protect, force=True)
    typer.echo(f"{res.summary} in {wall:.2f} s; wrote {out_path}", err=True)


# ----------------------------------------------------------------------------- schema
@app.command()
@guarded
def schema(kind: Annotated[str | None, typer.Argument(help="File kind; omit to list the kinds.")] = None) -> None:
    """Print the JSON Schema of a file kind, for editors."""
    if kind is None:
        t = Table("kind", "what it declares")
        for k in sorted(KINDS):
            t.add_row(k, KINDS[k].summary)
        out.print(t)
        return
    if kind not in KINDS:
        raise InputError(f"unknown kind {kind!r} (one of: {', '.join(sorted(KINDS))})")
    emit_json(KINDS[kind].model.model_json_schema(by_alias=True))


def main() -> None:
    app()


# ----------------------------------------------------------------------------- sweep
def _resolve_sweep(name: str) -> Loaded:
    return load_spec(resolve(name, "sweeps"), expect="sweep")


@app.command()
@guarded
def sweep(
    file: Annotated[str, typer.Argument(help="A kind: sweep file, or a shipped sweep's name (friction-mass).")],
    out_path: Annotated[
        Path | None, typer.Option("--out", help="Write the runs as CSV here (default: standard output).")
    ] = None,
    plot: Annotated[
        Path | None,
        typer.Option(help="Folder for one plot per metric (mean over seeds): heat maps over two parameters."),
    ] = None,
    plot_format: Annotated[str, typer.Option(help="Format of the --plot files: png, svg or pdf.")] = "png",
    executor_name: Annotated[
        str, typer.Option("--executor", help="local (a process pool) or ray (pip install 'nfgrip[ray]').")
    ] = "local",
    jobs: Annotated[
        int | None, typer.Option(min=1, help="Workers (default: all cores; with ray: CPUs of a local instance).")
    ] = None,
    ray_address: Annotated[
        str | None, typer.Option(help="Ray cluster to connect to (default: $RAY_ADDRESS, else start one locally).")
    ] = None,
    seed: Annotated[int | None, typer.Option(min=0, help="First seed (overrides the file's).")] = None,
    seeds: Annotated[
        int | None, typer.Option(min=1, help="Runs per setup and controller (overrides the file's).")
    ] = None,
) -> None:
    """Run a grid of scenario parameters x controllers x seeds and write one CSV row per run."""
    import time

    from .build import sweep_plan
    from .executors import EXECUTORS, executor, workers
    from .report.io import atomic_write_bytes, atomic_write_text
    from .report.sweep import plot_sweep_metric, plottable, sweep_csv
    from .sim.sweep import balanced_chunk, run_sweep

    if executor_name not in EXECUTORS:
        raise InputError(f"--executor {executor_name!r}: one of {', '.join(EXECUTORS)}")
    if plot_format not in PLOT_FORMATS.values():
        raise InputError(f"--plot-format {plot_format!r}: one of {', '.join(PLOT_FORMATS.values())}")
    _check_out_dir(out_path, "--out")
    if plot is not None:
        if plot.exists() and not plot.is_dir():
            raise InputError(f"--plot {plot}: exists and is not a folder")
        _check_out_dir(plot, "--plot")
    loaded = _resolve_sweep(file)
    plan, inputs = sweep_plan(loaded, seed=seed, seeds=seeds)
    if plot is not None:
        from .report.plots import _pyplot

        _pyplot()  # matplotlib present, before the runs
        if len(plan.parameters) > 2:
            raise InputError(
                f"--plot: {loaded.path} varies {len(plan.parameters)} parameters; "
                "plots show one (curves) or two (heat maps)"
            )
    n_workers = 1 if executor_name == "local" and jobs == 1 else workers(executor_name, jobs)
    chunk = balanced_chunk(plan.n_runs, n_workers)
    t0 = time.perf_counter()
    with executor(executor_name, jobs, ray_address) as ex:
        result = run_sweep(plan, executor=ex, chunk=chunk)
    wall = time.perf_counter() - t0
    text = sweep_csv(result)
    images: dict[Path, bytes] = {}
    if plot is not None:
        from .report.plots import figure_bytes

        for m in plottable(result):
            images[plot / f"{m}.{plot_format}"] = figure_bytes(plot_sweep_metric(result, m), plot_format)
    if out_path is not None:
        atomic_write_text(out_path, text, protect=inputs)
    else:
        sys.stdout.write(text)
    if plot is not None:
        plot.mkdir(exist_ok=True)
        for path, data in images.items():
            atomic_write_bytes(path, data, protect=inputs)
    runs = f"{len(plan.combos)} setups x {len(plan.controllers)} controllers x {len(plan.seeds)} seeds"
    where = f"; wrote {out_path}" if out_path is not None else ""
    if plot is not None:
        where += f" and {len(images)} plot(s) in {plot}"
    typer.echo(f"{plan.name}: {plan.n_runs} runs ({runs}) in {wall:.2f} s on {executor_name}{where}", err=True)


# ----------------------------------------------------------------------------- plot
plot_app = typer.Typer(help="Look at a controller: its output surface and its fuzzy sets.", no_args_is_help=True)
app.add_typer(plot_app, name="plot")


def _figure_format(path: Path) -> str:
    fmt = PLOT_FORMATS.get(path.suffix.lower())
    if fmt is None:
        raise InputError(f"--out {path}: give a .png, .svg or .pdf file name (the suffix picks the format)")
    return fmt


def _parse_at(values: list[str]) -> dict[str, float]:
    got: dict[str, float] = {}
    for item in values:
        k, eq, v = item.partition("=")
        k = k.strip()
        if not eq or not k:
            raise InputError(f"--at {item!r}: write NAME=VALUE, e.g. --at acceleration=0")
        if k in got:
            raise InputError(f"--at {k} given twice")
        try:
            got[k] = float(v)
        except ValueError:
            raise InputError(f"--at {item!r}: {v.strip()!r} is not a number") from None
        if not math.isfinite(got[k]):
            raise InputError(f"--at {item!r}: give a finite number (values outside the range are clipped)")
    return got


@plot_app.command("surface")
@guarded
def plot_surface_cmd(
    rulebase: Annotated[str, typer.Argument(help="Rule base file or shipped name.")],
    out_path: Annotated[Path, typer.Option("--out", help="Image file: .png, .svg or .pdf.")],
    x: Annotated[str | None, typer.Option("--x", help="Input across (default: the first).")] = None,
    y: Annotated[str | None, typer.Option("--y", help="Input up (default: the next one).")] = None,
    at: Annotated[
        list[str] | None,
        typer.Option(help="Fix another input: NAME=VALUE (repeat; default: the middle of its range)."),
    ] = None,
) -> None:
    """The output over two inputs, the others fixed (like MATLAB's gensurf); one input gives a curve."""
    from .report.io import atomic_write_bytes
    from .report.plots import figure_bytes
    from .report.rulebase_plots import plot_surface

    fmt = _figure_format(out_path)
    _check_out_dir(out_path, "--out")
    lo = load_rulebase(rulebase)
    fig = plot_surface(network_from_spec(lo.spec), lo.spec.name, x, y, _parse_at(at or []))
    atomic_write_bytes(out_path, figure_bytes(fig, fmt), protect=(lo.path,))


@plot_app.command("sets")
@guarded
def plot_sets_cmd(
    rulebase: Annotated[str, typer.Argument(help="Rule base file or shipped name.")],
    out_path: Annotated[Path, typer.Option("--out", help="Image file: .png, .svg or .pdf.")],
) -> None:
    """Each input's fuzzy sets and the output's sets (stems at their centres, as tall as their widths)."""
    from .report.io import atomic_write_bytes
    from .report.plots import figure_bytes
    from .report.rulebase_plots import plot_sets

    fmt = _figure_format(out_path)
    _check_out_dir(out_path, "--out")
    lo = load_rulebase(rulebase)
    fig = plot_sets(network_from_spec(lo.spec), lo.spec.name)
    atomic_write_bytes(out_path, figure_bytes(fig, fmt), protect=(lo.path,))


if __name__ == "__main__":
    main()
