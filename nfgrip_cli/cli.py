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
    add_completion=False,
    pretty_exceptions_enable=False,
)
table_app = typer.Typer(help="Rule tables in the chapter's layout.", no_args_is_help=True)
export_app = typer.Typer(help="Export rule bases to other fuzzy tools.", no_args_is_help=True)
app.add_typer(table_app, name="table")
data_app = typer.Typer(help="Demonstration data for supervised learning.", no_args_is_help=True)
app.add_typer(export_app, name="export")
app.add_typer(data_app, name="data")

out = Console(highlight=False, soft_wrap=True, emoji=False)  # user text is printed as it is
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
        except OSError as e:  # the file system refused a path the user gave (a bug has no file name)
            if e.filename is None:
                raise
            typer.echo(f"error: {str(e.filename)[:200]}: {e.strerror or e}", err=True)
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
    from rich.markup import escape  # every user string (names, paths, fault texts) is text, not markup

    out.print(f"[bold]{escape(r['file'])}[/bold]: {r['kind']} ok")
    skip = {"file", "kind", "ok", "warnings"}
    for k, v in r.items():
        if k in skip:
            continue
        if isinstance(v, dict):
            inner = "; ".join(f"{kk}: {_short(vv)}" for kk, vv in v.items())
            out.print(f"  {k}: {escape(inner)}")
        else:
            out.print(f"  {k}: {escape(_short(v))}")
    for w in r["warnings"]:
        out.print(f"  [yellow]warning[/yellow]: {escape(w)}")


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


MAX_EVAL_FIRING = 200_000_000  # eval --csv: rows x antecedents (a few seconds of work)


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
        from .report.io import check_destination, write_text

        dest = check_destination(out_path, "--out", protect=(csv_in, loaded.path), stdout_ok=True)
        units = {p.name: p.unit for p in net.inputs}
        table = read_csv(csv_in, required=net.input_names, units=units)
        if net.output_name in table.names:
            raise InputError(f"{csv_in}: already has a column {net.output_name!r}")
        if len(table.rows) * net.n_cells > MAX_EVAL_FIRING:
            raise InputError(
                f"{csv_in}: {len(table.rows):,} rows x {net.n_cells:,} antecedents = "
                f"{len(table.rows) * net.n_cells:,} firing strengths, above the limit of {MAX_EVAL_FIRING:,}; "
                "split the file"
            )
        X = np.stack([table.floats(n) for n in net.input_names], axis=1)
        y = net.forward(X)
        header = table.header + [f"{net.output_name} [{net.output_unit}]" if net.output_unit else net.output_name]
        text = to_csv(header, [row + [fmt_float(v)] for row, v in zip(table.rows, y, strict=True)])
        if dest is None:
            sys.stdout.write(text)
        else:
            write_text(dest, text)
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
    from .report.io import check_destination, write_text
    from .report.markdown import rule_table

    loaded = [load_rulebase(f) for f in files]
    dest = check_destination(out_path, "--out", protect=[lo.path for lo in loaded], stdout_ok=True)
    specs: list[RulebaseSpec] = [lo.spec for lo in loaded]
    text = rule_table(specs, list(files), rows=rows, columns=columns, digits=digits)
    if dest is None:
        sys.stdout.write(text)
    else:
        write_text(dest, text)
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
    from .report.io import check_destination, write_text

    loaded = load_rulebase(rulebase)
    dest = check_destination(out_path, "--out", protect=(loaded.path,), stdout_ok=True)
    text = to_fll(network_from_spec(loaded.spec), name=loaded.spec.name, description=loaded.spec.source)
    if dest is None:
        sys.stdout.write(text)
    else:
        write_text(dest, text)
        typer.echo(f"wrote {out_path}", err=True)


# ----------------------------------------------------------------------------- simulate
DEFAULT_RULEBASE = "table-5.1-supervised"
DEFAULT_SCENARIO = "standard"
MAX_SEED_STEPS = 4_000_000  # runs x control steps held in memory by one simulate (about 100 bytes each)


def _check_out_dir(path: Path | None, option: str) -> None:
    from .report.io import check_destination

    check_destination(path, option, stdout_ok=True)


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
        int, typer.Option(min=1, help="Run this many seeded rollouts as one batch; report mean and spread.")
    ] = 1,
    trace: Annotated[Path | None, typer.Option(help="Write the time series as CSV (units in the header).")] = None,
    plot: Annotated[
        Path | None, typer.Option(help="Draw the four panels (slip, voltage, force, acceleration) as PNG.")
    ] = None,
    as_json: Annotated[bool, typer.Option("--json", help="Print the metrics as JSON.")] = False,
) -> None:
    """Run rule-base controllers in closed loop on the simulated gripper and report grip metrics."""
    from .build import setup_from_scenario
    from .report.io import check_destination, write_bytes, write_text
    from .report.plots import plot_format
    from .report.simulation import SimResult, iter_trace_csv, print_results, result_dict
    from .seeding import streams
    from .sim.controllers import network_controller
    from .sim.metrics import compute_metrics
    from .sim.rollout import rollout

    plot_fmt = plot_format(plot) if plot is not None else "png"
    rbs = [load_rulebase(r) for r in (rulebase or [DEFAULT_RULEBASE])]
    scs = [load_spec(resolve(s, "scenarios"), expect="scenario") for s in (scenario or [DEFAULT_SCENARIO])]
    controllers = [(lo.spec.name, network_controller(network_from_spec(lo.spec), str(lo.path))) for lo in rbs]
    inputs = tuple(lo.path for lo in rbs + scs)
    trace_dest = check_destination(trace, "--trace", protect=inputs, stdout_ok=True)
    plot_dest = check_destination(plot, "--plot", protect=inputs)
    steps = sum(setup_from_scenario(sc.spec).n_control_steps for sc in scs) * len(rbs)
    if seeds * steps > MAX_SEED_STEPS:
        raise InputError(
            f"--seeds {seeds}: {seeds:,} runs x {steps:,} control steps (over the scenarios and rule bases) = "
            f"{seeds * steps:,}, above the limit of {MAX_SEED_STEPS:,} held in memory; "
            f"use at most --seeds {max(1, MAX_SEED_STEPS // steps)}"
        )
    results: list[SimResult] = []
    for sc in scs:
        setup = setup_from_scenario(sc.spec)
        for name, ctrl in controllers:
            rng = streams(seed, sc.spec.seed)["sensor_noise"]
            tr = rollout(setup, ctrl, batch=seeds, rng=rng)
            results.append(SimResult(name, sc.spec.name, seed, tr, compute_metrics(tr, setup)))
    png = None
    if plot is not None:
        from .report.plots import plot_results

        png = plot_results(results, plot_fmt)  # before anything is written: it may fail (no matplotlib)
    if trace_dest is not None:
        write_text(trace_dest, iter_trace_csv(results))
    if plot_dest is not None and png is not None:
        write_bytes(plot_dest, png)
    if as_json:
        emit_json([result_dict(r) for r in results])
    else:
        print_results(out, results)


# ----------------------------------------------------------------------------- data record / train
DEFAULT_DEMO_SCENARIOS = ("can-50g", "can-125g", "can-210g")


def _demo_setups(scenarios: list[str], masses: list[float]) -> tuple[list[Any], tuple[Path, ...]]:
    """Simulator setups for the operator (each scenario once per mass), and the scenario files read."""
    import dataclasses

    from .build import setup_from_scenario
    from .specs.scenario import MAX_MASS_KG

    bad = [m for m in masses if not 0 < m <= MAX_MASS_KG]  # NaN and inf fail too
    if bad:
        raise InputError(f"--mass {bad[0]}: a mass must be a finite number in (0, {MAX_MASS_KG:g}] kg")
    loaded = [load_spec(resolve(s, "scenarios"), expect="scenario") for s in scenarios]
    setups = []
    for lo in loaded:
        base = setup_from_scenario(lo.spec)
        if not masses:
            setups.append(base)
        setups += [dataclasses.replace(base, obj=dataclasses.replace(base.obj, mass_kg=m)) for m in masses]
    return setups, tuple(lo.path for lo in loaded)


def _record(setups: list[Any], trials: int, max_attempts: int, seed: int) -> Any:
    from .learn.teacher import OperatorParams, record_demonstrations
    from .seeding import streams

    return record_demonstrations(setups, trials, OperatorParams(), streams(seed)["operator"], max_attempts)


def _check_new_output(path: Path | None, option: str, force: bool, protect: tuple[Path, ...] = ()) -> None:
    """Before any work: the folder exists, an existing file needs --force, inputs are never overwritten."""
    from .report.io import check_destination

    check_destination(path, option, force=force, protect=protect)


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
    trials: Annotated[int, typer.Option(min=1, max=1000, help="Successful trials to keep (chapter: 15).")] = 15,
    max_attempts: Annotated[int, typer.Option(min=1, max=100_000, help="Give up after this many trials.")] = 200,
    seed: Annotated[int, typer.Option(min=0, help="Seed of the operator, disturbances and noise.")] = 0,
    force: Annotated[bool, typer.Option(help="Overwrite an existing output file.")] = False,
) -> None:
    """Record demonstrations: a simulated operator grips with the chapter's keys; keeps held trials only."""
    from .datasets import demonstrations_csv
    from .report.io import check_destination, write_text

    scen = scenario or list(DEFAULT_DEMO_SCENARIOS)
    setups, inputs = _demo_setups(scen, mass or [])
    dest = check_destination(out_path, "--out", force=force, protect=inputs, stdout_ok=True)
    demos = _record(setups, trials, max_attempts, seed)
    comment = f"nfgrip {__version__} data record --seed {seed}; scenarios: {', '.join(scen)}" + (
        f"; masses (kg): {', '.join(map(str, mass))}" if mass else ""
    )
    write_text(dest, demonstrations_csv(demos, comment))
    d = demos.discarded
    typer.echo(
        f"kept {demos.n_kept} of {demos.attempts} trials (discarded: dropped {d['dropped']}, crushed "
        f"{d['crushed']}, not held OK {d['not_ok']}); wrote {demos.n_rows} rows to {out_path}",
        err=True,
    )


def _training_spec(config: Path | None, top: dict[str, Any], supervised: dict[str, Any]) -> Any:
    """The training file (or the defaults) with command-line overrides, validated, paths made absolute.

    Paths in the file are relative to the file; a name that is no file there is taken as given
    (a shipped name, or a path from the working directory).
    """
    from pydantic import ValidationError

    from .specs.training import TrainingSpec

    if config is None:
        data: dict[str, Any] = TrainingSpec(kind="training", name="cli").model_dump()
    else:
        lo = load_spec(config, expect="training")
        data = lo.spec.model_dump()

        def rel(name: str) -> str:
            p = config.parent / name
            return str(p) if p.exists() else name

        data["init"] = rel(data["init"])
        if data["data"] is not None:
            data["data"] = rel(data["data"])
        data["record"]["scenarios"] = [rel(s) for s in data["record"]["scenarios"]]
    data |= {k: v for k, v in top.items() if v is not None}
    data["supervised"] |= {k: v for k, v in supervised.items() if v is not None}
    try:
        return TrainingSpec.model_validate(data)
    except ValidationError as e:
        msgs = "; ".join(f"--{str(err['loc'][-1]).replace('_', '-')}: {err['msg']}" for err in e.errors())
        raise InputError(f"bad option value: {msgs}") from None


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
    import hashlib
    import time

    from rich.progress import BarColumn, Progress, TextColumn

    from .build import rules_from_network, supervised_params_from_spec
    from .datasets import demonstrations_csv, read_dataset
    from .learn.confidences import from_scratch as scratch
    from .learn.supervised import train_supervised
    from .report.io import check_destination, write_text
    from .report.rulebase_file import rulebase_text
    from .seeding import streams
    from .tabular import fmt_float, to_csv

    if method != "supervised":
        raise InputError(
            f"--method {method!r}: this version trains 'supervised' (reinforcement and hybrid are planned)"
        )
    tspec = _training_spec(
        config,
        {"init": init, "from_scratch": from_scratch, "seed": seed, "data": None if data is None else str(data)},
        {"eta": eta, "momentum": momentum, "target_mse": target_mse, "max_epochs": max_epochs, "mode": mode},
    )
    sp = tspec.supervised
    init_lo = load_rulebase(tspec.init)
    data_path = Path(tspec.data) if tspec.data is not None else None
    setups, scenario_files = ([], ()) if data_path is not None else _demo_setups(tspec.record.scenarios, [])
    protect = tuple(p for p in (init_lo.path, data_path, config, *scenario_files) if p is not None)
    out_dest = check_destination(out_path, "--out", force=force, protect=protect)
    hist_dest = check_destination(history, "--history", force=force, protect=protect)
    net0 = network_from_spec(init_lo.spec)
    rngs = streams(tspec.seed)
    if data_path is not None:
        ds = read_dataset(data_path, net0)
        X, y, digest, data_desc = ds.X, ds.y, ds.sha256, str(data_path)
    else:
        rec = tspec.record
        typer.echo(
            f"no --data: recording {rec.trials} demonstrations with the operator model (seed {tspec.seed})",
            err=True,
        )
        demos = _record(setups, rec.trials, rec.max_attempts, tspec.seed)
        X, y = demos.inputs(net0.input_names), demos.voltage_v
        digest = hashlib.sha256(demonstrations_csv(demos).encode()).hexdigest()
        data_desc = (
            f"recorded: nfgrip data record --seed {tspec.seed} ({', '.join(rec.scenarios)}, {rec.trials} trials)"
        )
    from .specs.training import MAX_FIRING_VALUES

    if len(y) * net0.n_cells > MAX_FIRING_VALUES:
        raise InputError(
            f"{len(y):,} rows x {net0.n_cells:,} antecedents = {len(y) * net0.n_cells:,} firing strengths, above "
            f"the limit of {MAX_FIRING_VALUES:,} held in memory; use fewer rows or a rule base with fewer sets"
        )
    net = scratch(net0, sp.init, rngs["exploration"]) if tspec.from_scratch else net0
    t0 = time.perf_counter()
    with Progress(
        TextColumn("epoch {task.completed:>5.0f}"),
        BarColumn(),
        TextColumn("MSE {task.fields[mse]:.4f} V²"),
        transient=True,
        console=Console(stderr=True),
    ) as prog:
        task = prog.add_task("train", total=sp.max_epochs, mse=float("nan"))

        def cb(epoch: int, mse: float) -> None:
            prog.update(task, completed=epoch, mse=mse)

        res = train_supervised(net, X, y, supervised_params_from_spec(sp), rngs["shuffle"], cb)
    wall = time.perf_counter() - t0
    provenance = {
        "method": "supervised",
        "data": data_desc,
        "data_sha256": digest,
        "rows": int(len(y)),
        "init": init_lo.spec.name,
        "from_scratch": bool(tspec.from_scratch),
        "seed": int(tspec.seed),
        "hyperparameters": sp.model_dump(),
        "epochs": int(res.epochs),
        "converged": bool(res.converged),
        "final_mse_v2": float(res.final_mse),
        "nfgrip_version": __version__,
    }
    text = rulebase_text(
        init_lo.spec,
        out_path.stem,
        f"nfgrip train --method supervised ({data_desc})",
        rules_from_network(res.network),
        provenance,
    )
    hist_text = to_csv(["epoch", "mse [V^2]"], [[i + 1, fmt_float(v)] for i, v in enumerate(res.history)])
    write_text(out_dest, text)
    write_text(hist_dest, hist_text)
    status = "converged" if res.converged else "NOT converged"
    typer.echo(
        f"{status}: MSE {res.final_mse:.4f} V² (target {sp.target_mse}) after {res.epochs} epoch(s) "
        f"in {wall:.2f} s on {len(y)} rows; wrote {out_path}",
        err=True,
    )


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


if __name__ == "__main__":
    main()
