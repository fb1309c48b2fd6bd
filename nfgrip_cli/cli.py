"""The ``nfgrip`` command line: thin wrappers that load specs, call the core and render results.

Errors the user can act on (:class:`NfgripError`) are printed to stderr and exit with code 2;
anything else is a bug and keeps its traceback.
"""

from __future__ import annotations

import dataclasses
import functools
import json
import math
import os
import sys
from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING, Annotated, Any, TypeVar

# Scripts (output not a terminal) get typer's plain help and usage errors, which start in half the time
# of the rich ones; a terminal gets rich. TYPER_USE_RICH set by the user wins.
os.environ.setdefault("TYPER_USE_RICH", "1" if sys.stdout.isatty() else "0")

import typer  # noqa: E402
from rich.console import Console  # noqa: E402

from . import __version__  # noqa: E402
from .errors import InputError, NfgripError, SpecError  # noqa: E402
from .resources import resolve  # noqa: E402

if TYPE_CHECKING:
    from .fuzzy import FuzzyNetwork
    from .specs import Loaded

# Start-up: numpy, pydantic and the numeric core are imported by the commands that need them, not here,
# so `nfgrip --version`, `--help` and shell completion start fast (benchmarks/bench_startup.py).


def load_spec(path: str | Path, *, expect: str | None = None, strict: bool = False) -> Loaded:
    """:func:`nfgrip_cli.specs.load_spec`, imported on first use."""
    from .specs import load_spec as load

    return load(path, expect=expect, strict=strict)


def network_from_spec(spec: Any) -> FuzzyNetwork:
    """:func:`nfgrip_cli.build.network_from_spec`, imported on first use."""
    from .build import network_from_spec as build

    return build(spec)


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
def _name_values(
    values: list[str], option: str, example: str, names: tuple[str, ...] | None = None
) -> dict[str, float]:
    """``NAME=VALUE`` options as numbers: each name once, finite values, names among ``names`` if given."""
    got: dict[str, float] = {}
    for item in values:
        k, eq, v = item.partition("=")
        k = k.strip()
        if not eq or not k:
            raise InputError(f"{option} {item!r}: write NAME=VALUE, e.g. {option} {example}")
        if names is not None and k not in names:
            raise InputError(f"{option} {item!r}: unknown input {k!r} (inputs: {', '.join(names)})")
        if k in got:
            raise InputError(f"{option} {k} given twice")
        try:
            got[k] = float(v)
        except ValueError:
            raise InputError(f"{option} {item!r}: {v.strip()!r} is not a number") from None
        if not math.isfinite(got[k]):
            raise InputError(f"{option} {item!r}: give a finite number (values outside the range are clipped)")
    return got


def _parse_assignments(values: list[str], names: tuple[str, ...]) -> dict[str, float]:
    got = _name_values(values, "--input", f"{names[0]}=12.5", names)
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
        from .io import check_destination, write_text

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
        import numpy as np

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
    from .io import check_destination, write_text
    from .report.markdown import rule_table

    loaded = [load_rulebase(f) for f in files]
    dest = check_destination(out_path, "--out", protect=[lo.path for lo in loaded], stdout_ok=True)
    specs = [lo.spec for lo in loaded]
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
    from .io import check_destination, write_text
    from .report.fll import to_fll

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


@app.command()
@guarded
def simulate(
    rulebase: Annotated[
        list[str] | None,
        typer.Option(
            "--rulebase",
            "-r",
            help="Controller: a rule base, hierarchy or limiter (file or shipped name; repeat). "
            f"Default: {DEFAULT_RULEBASE}.",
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
    from .build import load_controller, setup_from_scenario
    from .experiments.grid import run_grid
    from .io import check_destination, write_bytes, write_text
    from .report.plots import plot_format
    from .report.simulation import iter_trace_csv, print_results
    from .sim.results import SimResult, result_dict

    plot_fmt = plot_format(plot) if plot is not None else "png"
    rbs = [load_controller(r) for r in (rulebase or [DEFAULT_RULEBASE])]
    scs = [load_spec(resolve(s, "scenarios"), expect="scenario") for s in (scenario or [DEFAULT_SCENARIO])]
    controllers = dict(zip(_labels([c.name for c in rbs]), [c.controller for c in rbs], strict=True))
    setups = dict(zip(_labels([sc.spec.name for sc in scs]), [setup_from_scenario(sc.spec) for sc in scs], strict=True))
    inputs = tuple(p for c in rbs for p in c.files) + tuple(sc.path for sc in scs)
    trace_dest = check_destination(trace, "--trace", protect=inputs, stdout_ok=True)
    plot_dest = check_destination(plot, "--plot", protect=inputs)
    steps = sum(setup.n_control_steps for setup in setups.values()) * len(controllers)
    if seeds * steps > MAX_SEED_STEPS:
        raise InputError(
            f"--seeds {seeds}: {seeds:,} runs x {steps:,} control steps (over the scenarios and rule bases) = "
            f"{seeds * steps:,}, above the limit of {MAX_SEED_STEPS:,} held in memory; "
            f"use at most --seeds {max(1, MAX_SEED_STEPS // steps)}"
        )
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

        image = figure_bytes(plot_results(results), plot_fmt)  # before anything is written: it may fail
    if trace_dest is not None:
        write_text(trace_dest, iter_trace_csv(results))
    if plot_dest is not None and image is not None:
        write_bytes(plot_dest, image)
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


# ----------------------------------------------------------------------------- data record / train
DEFAULT_DEMO_SCENARIOS = ("can-50g", "can-125g", "can-210g")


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
    from .build import demo_setups
    from .datasets import demonstrations_csv
    from .io import check_destination, write_text
    from .learn.train import RecordSource, record

    scen = scenario or list(DEFAULT_DEMO_SCENARIOS)
    setups, inputs = demo_setups(scen, mass or [])
    dest = check_destination(out_path, "--out", force=force, protect=inputs, stdout_ok=True)
    demos = record(RecordSource(tuple(setups), trials, max_attempts, ", ".join(scen)), seed)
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


@app.command()
@guarded
def train(
    out_path: Annotated[Path, typer.Option("--out", help="Learned rule base (kind: rulebase) to write.")],
    method: Annotated[
        str | None,
        typer.Option(
            help="supervised (default), reinforcement (GARIC, on-line), hybrid, or limiter (controller (2) of "
            "Figure 5.21 on-line; --init a kind: limiter file)."
        ),
    ] = None,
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
    eta: Annotated[float | None, typer.Option(help="(Largest) learning rate (chapter: 0.5; GARIC 0.75).")] = None,
    momentum: Annotated[float | None, typer.Option(help="Momentum (chapter: 0.5; GARIC 0.75).")] = None,
    target_mse: Annotated[
        float | None, typer.Option(help="Stop at this mean squared error, V^2 (chapter: 0.2).")
    ] = None,
    max_epochs: Annotated[int | None, typer.Option(min=1, help="Epoch limit (then: not converged).")] = None,
    mode: Annotated[str | None, typer.Option(help="batch or online.")] = None,
    history: Annotated[Path | None, typer.Option(help="Write the error curve (epoch, MSE) as CSV.")] = None,
    scenario: Annotated[
        str | None, typer.Option("--scenario", "-s", help="reinforcement: the scenario of the interactions.")
    ] = None,
    interactions: Annotated[int | None, typer.Option(min=1, help="reinforcement: interactions to run.")] = None,
    minutes: Annotated[
        float | None, typer.Option(min=0.01, help="reinforcement: simulated minutes (instead of --interactions).")
    ] = None,
    log: Annotated[Path | None, typer.Option(help="reinforcement: per-interaction log as CSV.")] = None,
    checkpoint: Annotated[
        Path | None, typer.Option(help="reinforcement: save the learner after every interaction (.npz).")
    ] = None,
    resume: Annotated[
        Path | None, typer.Option(help="reinforcement: continue from a checkpoint of the same configuration.")
    ] = None,
    force: Annotated[bool, typer.Option(help="Allow overwriting an existing output (never an input).")] = False,
) -> None:
    """Learn rule confidences and write a rule base: from demonstrations (delta rule) or on-line (GARIC)."""
    import time

    from rich.progress import BarColumn, Progress, TextColumn

    from .build import rules_from_network, training_config
    from .io import check_destination, write_bytes, write_text
    from .learn.train import METHODS, history_rows
    from .learn.train import train as run_training
    from .report.rulebase_file import rulebase_text
    from .specs.training import with_overrides
    from .tabular import fmt_float, to_csv

    if method is not None and method not in METHODS:
        raise InputError(f"--method {method!r}: this version trains {', '.join(map(repr, METHODS))}")
    if interactions is not None and minutes is not None:
        raise InputError("give --interactions or --minutes, not both")
    loaded = None if config is None else load_spec(config, expect="training")
    if loaded is None and method == "limiter":  # its interactions are whole standard patterns, not 6 s grips
        from .resources import resolve

        loaded = load_spec(resolve("limiter-standard", "training"), expect="training")
    base = None if loaded is None else loaded.spec
    # --eta and --momentum set the learner of the method being run: the delta rule for supervised, the
    # actor for reinforcement and hybrid (the hybrid's background network keeps the file's supervised block)
    chosen = method or (base.method if base is not None else "supervised")
    rates = {"eta": eta, "momentum": momentum}
    sup_rates, rl_rates = (rates, {}) if chosen == "supervised" else ({}, rates)
    lim_flags: dict[str, Any] = {}
    if chosen == "limiter":  # --eta is the limiter's actor rate; --from-scratch its uniform start
        if momentum is not None:
            raise InputError("--momentum: the limiter's actor has no momentum (it learns by an eligibility trace)")
        lim_flags = {"eta": eta, "start": None if from_scratch is None else ("uniform" if from_scratch else "file")}
        rl_rates, from_scratch = {}, None
    rl_flags: dict[str, Any] = {"scenario": scenario, "interactions": interactions, **rl_rates}
    tspec = with_overrides(
        base,
        None if config is None else config.parent,
        {
            "method": method,
            "init": init,
            "from_scratch": from_scratch,
            "seed": seed,
            "data": None if data is None else str(data),
        },
        {**sup_rates, "target_mse": target_mse, "max_epochs": max_epochs, "mode": mode},
        rl_flags,
        lim_flags,
    )
    if minutes is not None:
        n = max(1, math.ceil(minutes * 60.0 / tspec.reinforcement.interaction_s - 1e-9))
        tspec = with_overrides(tspec, None, {}, {}, {"interactions": n})
    online = tspec.method in ("reinforcement", "hybrid", "limiter")
    for flag, value in (("--log", log), ("--checkpoint", checkpoint), ("--resume", resume)):
        if value is not None and not online:
            raise InputError(f"{flag} is for the on-line methods (reinforcement, hybrid, limiter)")
    if history is not None and online:
        raise InputError("--history is for supervised training (reinforcement writes --log)")
    cfg, files, start_specs = training_config(tspec)
    protect = tuple(p for p in (*files, config, resume) if p is not None)
    out_dest = check_destination(out_path, "--out", force=force, protect=protect)
    from .fuzzy.hierarchy import Hierarchy

    learned_hierarchy = isinstance(cfg.init, Hierarchy)
    sub_dests = []
    if learned_hierarchy:  # a learned hierarchy is three files: OUT (kind: hierarchy), OUT-a.yaml, OUT-b.yaml
        for part in ("a", "b"):
            sub = out_path.with_name(f"{out_path.stem}-{part}.yaml")
            sub_dests.append((sub, check_destination(sub, "--out", force=force, protect=protect)))
    hist_dest = check_destination(history, "--history", force=force, protect=protect)
    log_dest = check_destination(log, "--log", force=force, protect=protect, stdout_ok=True)
    ckpt_dest = check_destination(checkpoint, "--checkpoint", force=True, protect=protect)
    fingerprint = _training_fingerprint(tspec, files)
    options: dict[str, Any] = {}
    pattern = [""]  # H/F per interaction so far: a checkpoint keeps it for the provenance of the whole trial
    if resume is not None:
        from .learn.train import learner_of

        options["resume"] = _read_checkpoint(resume, learner_of(cfg), fingerprint)
        pattern[0] = options["resume"][2]
    if checkpoint is not None:

        def save(lg: Any, st: Any) -> None:
            pattern[0] += "H" if lg.held[0] else "F"
            write_bytes(ckpt_dest, _checkpoint_bytes(st, lg.index + 1, fingerprint, pattern[0]))

        options["on_interaction"] = save
    if tspec.data is None and not online:
        rec = tspec.record
        typer.echo(
            f"no --data: recording {rec.trials} demonstrations with the operator model (seed {tspec.seed})",
            err=True,
        )
    t0 = time.perf_counter()
    if online:
        columns = (
            TextColumn("interaction {task.completed:>4.0f}/{task.total:.0f}"),
            BarColumn(),
            TextColumn("last: {task.fields[last]}"),
        )
        total = tspec.reinforcement.interactions
    else:
        columns = (TextColumn("epoch {task.completed:>5.0f}"), BarColumn(), TextColumn("MSE {task.fields[last]} V²"))
        total = tspec.supervised.max_epochs
    with Progress(*columns, transient=True, console=Console(stderr=True)) as prog:
        task = prog.add_task("train", total=total, last="–")

        def cb(step: int, value: float) -> None:
            last = ("held" if value else "failure") if online else f"{value:.4f}"
            prog.update(task, completed=step, last=last)

        res = run_training(cfg, cb, **options)
    wall = time.perf_counter() - t0
    source = f"nfgrip train --method {cfg.method} ({res.provenance.get('data') or res.provenance.get('scenario')})"
    if learned_hierarchy:
        from .report.rulebase_file import hierarchy_text

        model = res.network
        for (sub, dest), net, base in zip(sub_dests, (model.a, model.b), start_specs, strict=True):
            write_text(dest, rulebase_text(base, sub.stem, source, rules_from_network(net), res.provenance))
        names = [sub.name for sub, _ in sub_dests]
        text = hierarchy_text(out_path.stem, source, names[0], names[1], model.output_range)
    else:
        text = rulebase_text(start_specs[0], out_path.stem, source, rules_from_network(res.network), res.provenance)
    write_text(out_dest, text)
    if hist_dest is not None:
        write_text(hist_dest, to_csv(["epoch", "mse [V^2]"], [[i, fmt_float(v)] for i, v in history_rows(res)]))
    if log_dest is not None:
        from .report.training import interaction_log_csv

        write_text(log_dest, interaction_log_csv(res.interactions, cfg.init))
    typer.echo(f"{res.summary} in {wall:.2f} s; wrote {out_path}", err=True)


def _training_fingerprint(tspec: Any, files: tuple[Path, ...]) -> str:
    """SHA-256 of what determines a trial (the spec without its interaction count, the files' bytes)."""
    import hashlib

    from .specs.training import reinforcement_dump

    spec = tspec.model_dump()
    spec["reinforcement"] = reinforcement_dump(tspec.reinforcement)  # unset new options: as before they existed
    spec["reinforcement"].pop("interactions", None)
    h = hashlib.sha256(json.dumps(spec, sort_keys=True, default=str).encode())
    for f in files:
        h.update(Path(f).read_bytes())
    return h.hexdigest()


def _checkpoint_bytes(state: Any, next_index: int, fingerprint: str, pattern: str) -> bytes:
    """The learner's state, the next interaction, the configuration's fingerprint and the held pattern (.npz)."""
    import io

    import numpy as np

    from .learn.online.checkpoint import state_arrays

    buf = io.BytesIO()
    arrays = {
        **state_arrays(state),
        "next_interaction": np.array(next_index),
        "fingerprint": np.array(fingerprint),
        "held_pattern": np.array(pattern),
    }
    np.savez(buf, **arrays)  # type: ignore[arg-type]
    return buf.getvalue()


def _read_checkpoint(path: Path, learner: Any, fingerprint: str) -> tuple[Any, int, str]:
    import numpy as np

    from .learn.online.checkpoint import state_from_arrays

    try:
        with np.load(path, allow_pickle=False) as z:
            arrays = {k: z[k] for k in z.files}
    except FileNotFoundError:
        raise InputError(f"--resume {path}: no such file") from None
    except (OSError, ValueError) as e:
        raise InputError(f"--resume {path}: not a checkpoint nfgrip wrote ({e})") from None
    if str(arrays.pop("fingerprint", "")) != fingerprint:
        raise InputError(f"--resume {path}: the checkpoint is of another configuration (files or options differ)")
    try:
        index = int(arrays.pop("next_interaction"))
        pattern = str(arrays.pop("held_pattern"))
    except KeyError as e:
        raise InputError(f"--resume {path}: not a checkpoint nfgrip wrote (no {e.args[0]})") from None
    return state_from_arrays(learner, arrays), index, pattern


# ----------------------------------------------------------------------------- compare
@app.command()
@guarded
def compare(
    config: Annotated[
        Path | None, typer.Option(help="A `kind: training` file: its reinforcement, hybrid and supervised blocks.")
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
        Path | None, typer.Option(help="Draw Figures 5.10-5.12's panels from seed SEED's trials (.png/.svg/.pdf).")
    ] = None,
    as_json: Annotated[bool, typer.Option("--json", help="Print the result as JSON.")] = False,
) -> None:
    """Supervised vs reinforcement vs hybrid on the sensor-failure protocol, with the chapter's claims judged."""
    from .build import setup_from_scenario, training_config
    from .experiments import compare as cmp
    from .learn.train import prelabelled_pairs
    from .report.compare import print_comparison
    from .specs.training import with_overrides

    chosen = method or ["supervised", "reinforcement", "hybrid"]
    bad = [m for m in chosen if m not in ("supervised", "reinforcement", "hybrid")]
    if bad:
        raise InputError(f"--method {bad[0]!r}: compare knows supervised, reinforcement, hybrid")
    loaded = None if config is None else load_spec(config, expect="training")
    tspec = with_overrides(
        None if loaded is None else loaded.spec,
        None if config is None else config.parent,
        {"method": "hybrid", "init": init, "seed": seed},
        {},
        {"scenario": scenario, "interactions": interactions},
    )
    cfg, _, _ = training_config(tspec)
    src = cfg.source
    from .learn.train import OnlineSource

    if not isinstance(src, OnlineSource):
        raise InputError("compare runs interactions of a scenario")
    reward = src.reward
    trainers: dict[str, Any] = {}
    if "supervised" in chosen:
        trainers["supervised"] = cmp.supervised_trainer()
    if "reinforcement" in chosen:
        trainers["reinforcement"] = cmp.garic_trainer(cfg.garic, reward)
    if "hybrid" in chosen:
        trainers["hybrid"] = cmp.hybrid_trainer(cfg.garic, cfg.hybrid, prelabelled_pairs(cfg), reward)
    healthy_setups = {
        h: setup_from_scenario(load_spec(resolve(h, "scenarios"), expect="scenario").spec)
        for h in (healthy or ["section-5.5", "standard"])
    }
    schedule = src.schedule()
    seed_list = list(range(seed, seed + seeds))
    held_out = cmp.held_out_conditions(schedule(1)) if src.setup.faults else {}
    plot_fmt = None
    plot_dest = None
    if plot is not None:
        from .io import check_destination
        from .report.plots import _pyplot, plot_format

        plot_fmt = plot_format(plot)
        plot_dest = check_destination(plot, "--plot")
        _pyplot()  # matplotlib present, before the runs
    results = cmp.compare(cfg.init, schedule, interactions, seed_list, trainers, healthy_setups, held_out)
    claim_rows = cmp.claims(results)
    if plot_dest is not None and plot_fmt is not None:
        from .io import write_bytes
        from .report.compare import plot_figures
        from .report.plots import figure_bytes
        from .sim.controllers import NetworkController
        from .sim.rollout import rollout

        normal = rollout(dataclasses.replace(src.setup, faults=()), NetworkController(cfg.init, "supervised"))
        write_bytes(plot_dest, figure_bytes(plot_figures(results, normal), plot_fmt))
    if as_json:
        emit_json(cmp.result_dict(results, claim_rows))
    else:
        faulty = src.protocol == "sensor-failure" and bool(src.setup.faults)
        print_comparison(out, results, claim_rows, src.description, seed_list, faulty)


# ----------------------------------------------------------------------------- reproduce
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
    jobs: Annotated[int, typer.Option(min=0, max=256, help="Worker processes (0: one per core).")] = 0,
) -> None:
    """The chapter end to end: train, judge, decide every claim, write DIR/README.md and DIR/report.json."""
    import time

    from rich.progress import (
        BarColumn,
        MofNCompleteColumn,
        Progress,
        TextColumn,
        TimeElapsedColumn,
        TimeRemainingColumn,
    )
    from rich.table import Table

    from .io import check_destination, write_bytes, write_text
    from .report.reproduce import figures, readme, summary_rows
    from .repro.plan import build_plan, default_jobs, execute, experiment_files
    from .repro.results import report_dict, report_json
    from .specs.training import with_overrides

    if out_dir.exists() and not out_dir.is_dir():
        raise InputError(f"--out {out_dir}: exists and is not a folder")
    parent = out_dir.parent if str(out_dir.parent) else Path(".")
    if not parent.is_dir():
        raise InputError(f"--out {out_dir}: folder {parent} does not exist")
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
    rows: list[dict[str, Any]] = []
    total = len(plan.train) + len(plan.judge) + (plan.calibration is not None)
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
        task = bar.add_task(f"{len(loaded)} experiment(s) ({seeds_text}), {total} job(s)", total=total)

        def on_done(key: str, label: str, cached: bool) -> None:
            bar.advance(task)
            bar.update(task, description=f"{'cached' if cached else 'done'}: {label[:60]}")
            rows.append({"key": key, "label": label, "cached": cached})

        outcome = execute(plan, out_dir / "cache", n_jobs, on_done)
    for row in rows:
        row["wall_s"] = float(outcome.payloads[row["key"]][1].get("wall_s", 0.0))
    report, tables = report_dict(plan, outcome.payloads)
    images = figures(plan, outcome.payloads)
    changed = _changed_constants(plan, with_overrides)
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
    from .repro.claims import SHORT

    t = Table("claim", "verdict", "conditions", "experiments", title="nfgrip reproduce" + (" --quick" if quick else ""))
    for k, v, e, n in summary_rows(report):
        exps = report["claims"][k]["experiments"]
        shown = e if len(exps) <= 2 else f"{exps[0]} … {exps[-1]} ({len(exps)})"
        t.add_row(f"{k}: {SHORT[k]}", v, n.replace(" conditions hold", " hold"), shown)
    out.print(t)
    typer.echo(
        f"{total} job(s): {len(outcome.computed)} computed, {total - len(outcome.computed)} from the cache, in "
        f"{time.perf_counter() - t0:.1f} s on {n_jobs} process(es); wrote {out_dir / 'README.md'}",
        err=True,
    )


def _changed_constants(plan: Any, with_overrides: Any) -> dict[str, Any]:
    """Per training file used: the GARIC options it sets away from the chapter's defaults."""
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


# ----------------------------------------------------------------------------- schema
@app.command()
@guarded
def schema(kind: Annotated[str | None, typer.Argument(help="File kind; omit to list the kinds.")] = None) -> None:
    """Print the JSON Schema of a file kind, for editors."""
    from rich.table import Table

    from .specs import KINDS

    if kind is None:
        t = Table("kind", "what it declares")
        for k in sorted(KINDS):
            t.add_row(k, KINDS[k].summary)
        out.print(t)
        return
    if kind not in KINDS:
        raise InputError(f"unknown kind {kind!r} (one of: {', '.join(sorted(KINDS))})")
    emit_json(KINDS[kind].model.model_json_schema(by_alias=True))


# ----------------------------------------------------------------------------- mdp
mdp_app = typer.Typer(help="The MDP transition graph (kind: mdp): check a hand-designed graph.", no_args_is_help=True)
app.add_typer(mdp_app, name="mdp")


@mdp_app.command("solve")
@guarded
def mdp_solve(
    file: Annotated[str, typer.Argument(help="A kind: mdp file, or the name of a shipped one (mdp-gripper).")],
    gamma: Annotated[
        float | None, typer.Option(help="Discount factor in [0, 1) (default: the file's solve.gamma; chapter 0.47).")
    ] = None,
    time_in_state: Annotated[
        float | None,
        typer.Option("--time-in-state", help="Nominal time in the origin state for time-scaled rewards, s."),
    ] = None,
    force_mn: Annotated[
        float | None, typer.Option("--force", help="Nominal measured force for the OK reward, mN.")
    ] = None,
    as_json: Annotated[bool, typer.Option("--json", help="Print the result as JSON.")] = False,
) -> None:
    """Value iteration on the graph: each state's value, best action and expected one-step reward per action."""
    from rich.markup import escape

    from .build import mdp_from_spec
    from .learn.mdp import value_iteration

    loaded = load_spec(resolve(file, "mdp"), expect="mdp")
    spec = loaded.spec
    g = spec.solve.gamma if gamma is None else gamma
    t = spec.solve.time_in_state_s if time_in_state is None else time_in_state
    f = spec.solve.force_mn if force_mn is None else force_mn
    if not (math.isfinite(g) and 0.0 <= g < 1.0):
        raise InputError(f"--gamma {g}: give a discount in [0, 1) (the graph is continuing: 1 diverges)")
    if not (math.isfinite(t) and t >= 0):
        raise InputError(f"--time-in-state {t}: give a finite time >= 0 s")
    if not (math.isfinite(f) and f >= 0):
        raise InputError(f"--force {f}: give a finite force >= 0 mN")
    mdp = mdp_from_spec(spec)
    res = value_iteration(mdp, g, time_in_state_s=t, force_mn=f)
    rows = []
    for s, name in enumerate(mdp.states):
        er = {
            a: (None if math.isnan(res.expected_reward[s, k]) else float(res.expected_reward[s, k]))
            for k, a in enumerate(mdp.actions)
        }
        q = {a: (None if math.isinf(res.q[s, k]) else float(res.q[s, k])) for k, a in enumerate(mdp.actions)}
        rows.append(
            {
                "state": name,
                "value": float(res.values[s]),
                "best_action": mdp.actions[res.best_action[s]],
                "expected_reward": er,
                "q": q,
            }
        )
    if as_json:
        emit_json(
            {
                "file": str(loaded.path),
                "name": spec.name,
                "gamma": g,
                "time_in_state_s": t,
                "force_mn": f,
                "iterations": res.iterations,
                "converged": res.converged,
                "states": rows,
                "warnings": loaded.render_warnings(),
            }
        )
        return
    out.print(
        f"[bold]{escape(spec.name)}[/bold] ({escape(str(loaded.path))}): value iteration, gamma {g:g}, "
        f"{'converged' if res.converged else 'NOT converged'} in {res.iterations} iteration(s)"
    )
    out.print(f"time-scaled rewards at {t:g} s in the origin state; OK reward at F = {f:g} mN")
    from rich.table import Table

    table = Table("state", "value", "best action", *(escape(f"E[r | {a}]") for a in mdp.actions))
    for r in rows:
        table.add_row(
            escape(r["state"]),
            f"{r['value']:.4f}",
            escape(r["best_action"]),
            *("-" if v is None else f"{v:.4f}" for v in r["expected_reward"].values()),
        )
    out.print(table)
    for w in loaded.render_warnings():
        out.print(f"[yellow]warning[/yellow]: {escape(w)}")


# ----------------------------------------------------------------------------- calibrate
@app.command()
@guarded
def calibrate(
    levels: Annotated[int, typer.Option(help="Levels per parameter in the sweeps and the pair grids (3-41).")] = 9,
    jobs: Annotated[int, typer.Option(help="Worker processes (0: one per core).")] = 0,
    out_dir: Annotated[
        Path, typer.Option("--out", help="Folder for region.png and margins.csv (made if missing).")
    ] = Path("calibration"),
    quick: Annotated[
        bool, typer.Option(help="Sweeps only (3 levels, no pair grids, no figure), in process: a smoke test.")
    ] = False,
    centre: Annotated[
        list[str] | None,
        typer.Option("--at", help="Sweep around NAME=VALUE instead of the shipped value (repeat; names as printed)."),
    ] = None,
    plot: Annotated[bool, typer.Option(help="Draw region.png (needs matplotlib, the 'plot' extra).")] = True,
) -> None:
    """Sweep the plant's free parameters and report where each of the chapter's qualitative facts holds."""
    import os
    import time

    from .build import setup_from_scenario
    from .experiments import calibration as cal_mod
    from .experiments.grid import local_pool
    from .io import check_destination, write_bytes, write_text
    from .report.calibration import margins_csv, print_calibration
    from .sim.controllers import NetworkController

    if quick:
        levels, plot = 3, False
    if levels < 3 or levels > 41:
        raise InputError(f"--levels {levels}: must be between 3 and 41")
    if jobs < 0:
        raise InputError(f"--jobs {jobs}: must be >= 0 (0: one per core)")
    if out_dir.exists() and not out_dir.is_dir():
        raise InputError(f"--out {out_dir}: exists and is not a folder")
    if not (out_dir.parent if str(out_dir.parent) else Path(".")).is_dir():
        raise InputError(f"--out {out_dir}: folder {out_dir.parent} does not exist")
    params = cal_mod.PARAMETERS
    scen = {
        s: setup_from_scenario(load_spec(resolve(s, "scenarios"), expect="scenario").spec) for s in cal_mod.SCENARIOS
    }
    ctrls = {c: NetworkController(network_from_spec(load_rulebase(c).spec), c) for c in cal_mod.CONTROLLERS}
    point = cal_mod.point_of(scen["standard"], params)
    names = [p.name for p in params]
    for item in centre or []:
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
    if plot:
        from .report.plots import _pyplot

        _pyplot()  # fail now, not after the sweep
    n_jobs = 1 if quick else (jobs or os.cpu_count() or 1)
    t0, c0 = time.perf_counter(), os.times()
    if n_jobs == 1:
        cal = cal_mod.calibrate(scen, ctrls, centre=point, levels=levels, pairs=not quick)
    else:
        with local_pool(n_jobs) as pool:
            cal = cal_mod.calibrate(scen, ctrls, centre=point, levels=levels, executor=pool)
    wall = time.perf_counter() - t0
    c1 = os.times()
    cpu = (c1.user + c1.system + c1.children_user + c1.children_system) - (
        c0.user + c0.system + c0.children_user + c0.children_system
    )
    image = None
    if plot:
        from .report.calibration import plot_region
        from .report.plots import figure_bytes

        image = figure_bytes(plot_region(cal))
    out_dir.mkdir(exist_ok=True)
    write_text(check_destination(out_dir / "margins.csv", "--out"), margins_csv(cal))
    if image is not None:
        write_bytes(check_destination(out_dir / "region.png", "--out"), image)
    print_calibration(out, cal)
    typer.echo(
        f"{cal.runs} runs in {wall:.1f} s on {n_jobs} process(es), {cpu:.1f} s CPU; "
        f"wrote {out_dir / 'margins.csv'}" + (f" and {out_dir / 'region.png'}" if image is not None else ""),
        err=True,
    )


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
    from .experiments.executors import EXECUTORS, executor, workers
    from .experiments.sweep import balanced_chunk, run_sweep
    from .io import check_destination, write_bytes, write_text
    from .report.plots import FORMATS
    from .report.sweep import plot_sweep_metric, plottable, sweep_csv

    if executor_name not in EXECUTORS:
        raise InputError(f"--executor {executor_name!r}: one of {', '.join(EXECUTORS)}")
    if plot_format not in FORMATS.values():
        raise InputError(f"--plot-format {plot_format!r}: one of {', '.join(FORMATS.values())}")
    if plot is not None:
        if plot.exists() and not plot.is_dir():
            raise InputError(f"--plot {plot}: exists and is not a folder")
        if not (plot.parent if str(plot.parent) else Path(".")).is_dir():
            raise InputError(f"--plot {plot}: folder {plot.parent} does not exist")
    loaded = _resolve_sweep(file)
    plan, inputs = sweep_plan(loaded, seed=seed, seeds=seeds)
    out_dest = check_destination(out_path, "--out", protect=inputs, stdout_ok=True)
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
    if out_dest is not None:
        write_text(out_dest, text)
    else:
        sys.stdout.write(text)
    if plot is not None:
        plot.mkdir(exist_ok=True)
        for path, data in images.items():
            write_bytes(check_destination(path, "--plot", protect=inputs), data)
    runs = f"{len(plan.combos)} setups x {len(plan.controllers)} controllers x {len(plan.seeds)} seeds"
    where = f"; wrote {out_path}" if out_path is not None else ""
    if plot is not None:
        where += f" and {len(images)} plot(s) in {plot}"
    typer.echo(f"{plan.name}: {plan.n_runs} runs ({runs}) in {wall:.2f} s on {executor_name}{where}", err=True)


# ----------------------------------------------------------------------------- plot
plot_app = typer.Typer(help="Look at a controller: its output surface and its fuzzy sets.", no_args_is_help=True)
app.add_typer(plot_app, name="plot")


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
    from .io import check_destination, write_bytes
    from .report.plots import figure_bytes, plot_format
    from .report.rulebase_plots import plot_surface

    fmt = plot_format(out_path, "--out")
    lo = load_rulebase(rulebase)
    dest = check_destination(out_path, "--out", protect=(lo.path,))
    fig = plot_surface(network_from_spec(lo.spec), lo.spec.name, x, y, _name_values(at or [], "--at", "acceleration=0"))
    write_bytes(dest, figure_bytes(fig, fmt))


@plot_app.command("sets")
@guarded
def plot_sets_cmd(
    rulebase: Annotated[str, typer.Argument(help="Rule base file or shipped name.")],
    out_path: Annotated[Path, typer.Option("--out", help="Image file: .png, .svg or .pdf.")],
) -> None:
    """Each input's fuzzy sets and the output's sets (stems at their centres, as tall as their widths)."""
    from .io import check_destination, write_bytes
    from .report.plots import figure_bytes, plot_format
    from .report.rulebase_plots import plot_sets

    fmt = plot_format(out_path, "--out")
    lo = load_rulebase(rulebase)
    dest = check_destination(out_path, "--out", protect=(lo.path,))
    fig = plot_sets(network_from_spec(lo.spec), lo.spec.name)
    write_bytes(dest, figure_bytes(fig, fmt))


if __name__ == "__main__":
    main()
