"""``nfgrip train``: learn rule confidences and write the learned rule base (or hierarchy).

What each flag means for each method is :func:`nfgrip_cli.specs.flags.train_spec`'s; the checkpoint
format is :mod:`nfgrip_cli.learn.online.checkpoint`'s. This module checks the outputs, runs the training
behind a progress bar and writes the files.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Annotated, Any

import typer

from .common import guarded, nonempty_path
from .root import app

if TYPE_CHECKING:
    from ..io import Destination
    from ..learn.train import TrainingConfig, TrainingResult
    from ..specs.training import TrainingSpec


@app.command()
@guarded
def train(
    out_path: Annotated[
        Path, typer.Option("--out", parser=nonempty_path, help="Learned rule base (kind: rulebase) to write.")
    ],
    method: Annotated[
        str | None,
        typer.Option(
            help="supervised (default), reinforcement (GARIC, on-line), hybrid, or limiter (controller (2) of "
            "Figure 5.21 on-line; --init a kind: limiter file)."
        ),
    ] = None,
    config: Annotated[
        Path | None, typer.Option(parser=nonempty_path, help="A `kind: training` file; flags override it.")
    ] = None,
    data: Annotated[
        Path | None,
        typer.Option(parser=nonempty_path, help="Demonstration CSV (default: record with the operator model)."),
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
    history: Annotated[
        Path | None, typer.Option(parser=nonempty_path, help="Write the error curve (epoch, MSE) as CSV.")
    ] = None,
    scenario: Annotated[
        str | None, typer.Option("--scenario", "-s", help="reinforcement: the scenario of the interactions.")
    ] = None,
    interactions: Annotated[int | None, typer.Option(min=1, help="reinforcement: interactions to run.")] = None,
    minutes: Annotated[
        float | None, typer.Option(min=0.01, help="reinforcement: simulated minutes (instead of --interactions).")
    ] = None,
    log: Annotated[
        Path | None, typer.Option(parser=nonempty_path, help="reinforcement: per-interaction log as CSV.")
    ] = None,
    checkpoint: Annotated[
        Path | None,
        typer.Option(parser=nonempty_path, help="reinforcement: save the learner after every interaction (.npz)."),
    ] = None,
    resume: Annotated[
        Path | None,
        typer.Option(parser=nonempty_path, help="reinforcement: continue from a checkpoint of the same configuration."),
    ] = None,
    force: Annotated[bool, typer.Option(help="Allow overwriting an existing output (never an input).")] = False,
) -> None:
    """Learn rule confidences and write a rule base: from demonstrations (delta rule) or on-line (GARIC)."""
    # Over 80 lines only by its flags: typer reads them from this signature, and they are passed on as given.
    from ..build import training_config
    from ..specs.flags import TrainFlags, train_spec

    flags = TrainFlags(
        method=method,
        config=config,
        data=data,
        init=init,
        from_scratch=from_scratch,
        seed=seed,
        eta=eta,
        momentum=momentum,
        target_mse=target_mse,
        max_epochs=max_epochs,
        mode=mode,
        scenario=scenario,
        interactions=interactions,
        minutes=minutes,
        log=log,
        checkpoint=checkpoint,
        resume=resume,
        history=history,
    )
    tspec = train_spec(flags)
    cfg, files, start_specs = training_config(tspec)
    outputs = _Outputs.check(out_path, flags, cfg, (*files, config, resume), force)
    options = _online_options(tspec, cfg, files, resume, outputs)
    if tspec.data is None and tspec.method == "supervised":
        rec = tspec.record
        typer.echo(
            f"no --data: recording {rec.trials} demonstrations with the operator model (seed {tspec.seed})",
            err=True,
        )
    t0 = time.perf_counter()
    res = _run(cfg, tspec, options)
    wall = time.perf_counter() - t0
    outputs.write(res, cfg, start_specs)
    # an F is any interaction not held: a failure, or one that ended with the grip not settled
    summary = res.summary.replace("; F: a failure)", "; F: not held: a failure, or not settled at the end)")
    typer.echo(f"{summary} in {wall:.2f} s; wrote {out_path}", err=True)


@dataclass
class _Outputs:
    """The files ``train`` writes, each checked before the training starts (None: not asked for)."""

    out_path: Path
    out: Destination | None
    parts: list[tuple[Path, Destination | None]]  # a learned hierarchy: OUT-a.yaml, OUT-b.yaml (given, checked)
    history: Destination | None
    log: Destination | None
    checkpoint: Destination | None
    log_rows: Any = None
    """``--log``: its rows (:class:`~nfgrip_cli.report.training.InteractionLogRows`), added as the trial runs"""

    @classmethod
    def check(
        cls, out_path: Path, flags: Any, cfg: TrainingConfig, protect: tuple[Path | None, ...], force: bool
    ) -> _Outputs:
        from ..fuzzy.hierarchy import Hierarchy
        from ..io import check_destination

        keep = tuple(p for p in protect if p is not None)
        out_dest = check_destination(out_path, "--out", force=force, protect=keep)
        parts = []
        if isinstance(cfg.init, Hierarchy):  # a learned hierarchy is three files: OUT (kind: hierarchy) and two
            for part in ("a", "b"):
                sub = out_path.with_name(f"{out_path.stem}-{part}.yaml")
                parts.append((sub, check_destination(sub, "--out", force=force, protect=keep)))
        return cls(
            out_path,
            out_dest,
            parts,
            check_destination(flags.history, "--history", force=force, protect=keep),
            check_destination(flags.log, "--log", force=force, protect=keep, stdout_ok=True),
            check_destination(flags.checkpoint, "--checkpoint", force=True, protect=keep),
        )

    def write(self, res: TrainingResult, cfg: TrainingConfig, start_specs: tuple[Any, ...]) -> None:
        from ..build import rules_from_network
        from ..io import write_text
        from ..report.rulebase_file import hierarchy_text, rulebase_text
        from ..tabular import fmt_float, to_csv

        source = f"nfgrip train --method {cfg.method} ({res.provenance.get('data') or res.provenance.get('scenario')})"
        if self.parts:
            model = res.network
            for (sub, dest), net, base in zip(self.parts, (model.a, model.b), start_specs, strict=True):
                write_text(dest, rulebase_text(base, sub.stem, source, rules_from_network(net), res.provenance))
            names = [sub.name for sub, _ in self.parts]
            text = hierarchy_text(self.out_path.stem, source, names[0], names[1], model.output_range)
        else:
            rules = rules_from_network(res.network)
            text = rulebase_text(start_specs[0], self.out_path.stem, source, rules, res.provenance)
        write_text(self.out, text)
        if self.history is not None:
            from ..learn.train import history_rows

            rows = [[i, fmt_float(v)] for i, v in history_rows(res)]
            write_text(self.history, to_csv(["epoch", "mse [V^2]"], rows))
        if self.log is not None and self.log_rows is not None:
            write_text(self.log, self.log_rows.csv())


def _online_options(
    tspec: TrainingSpec, cfg: TrainingConfig, files: tuple[Path, ...], resume: Path | None, outputs: _Outputs
) -> dict[str, Any]:
    """The training's ``resume`` and ``on_interaction`` options for ``--resume``, ``--checkpoint`` and
    ``--log`` (``outputs``: the checked destinations; the rows of ``--log`` are kept in it)."""
    from ..build import training_dump
    from ..io import write_bytes
    from ..learn.online.checkpoint import checkpoint_saver, read_checkpoint, training_fingerprint
    from ..learn.train import learner_of

    if tspec.method == "supervised":
        return {}
    fingerprint = training_fingerprint(training_dump(tspec), files)
    options: dict[str, Any] = {}
    pattern = ""  # H/F per interaction so far: a checkpoint keeps it for the provenance of the whole trial
    if resume is not None:
        trial = getattr(cfg.source, "interactions", None)  # of one learner, the seed's
        options["resume"] = read_checkpoint(resume, learner_of(cfg), fingerprint, trial, batch=1)
        pattern = options["resume"][2]
    each: list[Any] = []
    if outputs.checkpoint is not None:
        dest = outputs.checkpoint

        def write(data: bytes) -> None:
            write_bytes(dest, data)

        each.append(checkpoint_saver(write, fingerprint, pattern))
    if outputs.log is not None:
        from ..report.training import InteractionLogRows

        outputs.log_rows = InteractionLogRows(cfg.init)
        each.append(lambda log, state, rows=outputs.log_rows: rows.add(log))
    if each:

        def on_interaction(log: Any, state: Any) -> None:
            for fn in each:
                fn(log, state)

        options["on_interaction"] = on_interaction
    return options


def _run(cfg: TrainingConfig, tspec: TrainingSpec, options: dict[str, Any]) -> TrainingResult:
    """The training behind a progress bar on stderr: interactions (on-line) or epochs (supervised)."""
    from rich.console import Console
    from rich.progress import BarColumn, Progress, TextColumn

    from ..learn.train import train as run_training

    online = tspec.method != "supervised"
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

        return run_training(cfg, cb, **options)
