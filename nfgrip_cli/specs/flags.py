"""Command-line flags -> training specs: what each flag of ``nfgrip train`` and ``nfgrip compare`` means
for each method, and which flags a method refuses.

A flag left out (None) keeps the training file's value (or the default); every refusal is an
:class:`~nfgrip_cli.errors.InputError` naming the flag.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any, get_args

from ..errors import InputError
from ..learn.methods import ONLINE
from ..resources import resolve
from .loader import load_spec
from .training import MAX_INTERACTIONS, TrainingSpec, with_overrides

METHODS: tuple[str, ...] = get_args(TrainingSpec.model_fields["method"].annotation)
"""the methods ``nfgrip train`` knows"""


@dataclass(frozen=True)
class TrainFlags:
    """The flags of ``nfgrip train`` that shape the training spec (None: not given)."""

    method: str | None = None
    config: Path | None = None
    data: Path | None = None
    init: str | None = None
    from_scratch: bool | None = None
    seed: int | None = None
    eta: float | None = None
    momentum: float | None = None
    target_mse: float | None = None
    max_epochs: int | None = None
    mode: str | None = None
    scenario: str | None = None
    interactions: int | None = None
    minutes: float | None = None
    log: Path | None = None
    checkpoint: Path | None = None
    resume: Path | None = None
    history: Path | None = None


def train_spec(flags: TrainFlags) -> TrainingSpec:
    """The training spec ``nfgrip train`` runs: the ``--config`` file (``limiter-standard`` for
    ``--method limiter`` without one) with the flags applied.

    ``--eta`` and ``--momentum`` set the learner of the method being run: the delta rule for supervised,
    the actor for reinforcement and hybrid (the hybrid's background network keeps the file's supervised
    block), the limiter's actor (which has no momentum; ``--from-scratch`` is its uniform start).
    ``--minutes`` becomes whole interactions; ``--log``, ``--checkpoint`` and ``--resume`` are for the
    on-line methods, ``--history`` for supervised.
    """
    f = flags
    if f.method is not None and f.method not in METHODS:
        raise InputError(f"--method {f.method!r}: this version trains {', '.join(map(repr, METHODS))}")
    if f.interactions is not None and f.minutes is not None:
        raise InputError("give --interactions or --minutes, not both")
    loaded = None if f.config is None else load_spec(f.config, expect="training")
    if loaded is None and f.method == "limiter":  # its interactions are whole standard patterns, not 6 s grips
        loaded = load_spec(resolve("limiter-standard", "training"), expect="training")
    base = None if loaded is None else loaded.spec
    chosen = f.method or (base.method if base is not None else "supervised")
    rates = {"eta": f.eta, "momentum": f.momentum}
    sup_rates, rl_rates = (rates, {}) if chosen == "supervised" else ({}, rates)
    from_scratch = f.from_scratch
    lim_flags: dict[str, Any] = {}
    if chosen == "limiter":
        if f.momentum is not None:
            raise InputError("--momentum: the limiter's actor has no momentum (it learns by an eligibility trace)")
        lim_flags = {"eta": f.eta, "start": None if from_scratch is None else ("uniform" if from_scratch else "file")}
        rl_rates, from_scratch = {}, None
    tspec = with_overrides(
        base,
        None if f.config is None else f.config.parent,
        {
            "method": f.method,
            "init": f.init,
            "from_scratch": from_scratch,
            "seed": f.seed,
            "data": None if f.data is None else str(f.data),
        },
        {**sup_rates, "target_mse": f.target_mse, "max_epochs": f.max_epochs, "mode": f.mode},
        {"scenario": f.scenario, "interactions": f.interactions, **rl_rates},
        lim_flags,
    )
    if f.minutes is not None:
        per = tspec.reinforcement.interaction_s
        exact = f.minutes * 60.0 / per - 1e-9
        if not exact <= MAX_INTERACTIONS:  # inf and NaN too
            most = f"{MAX_INTERACTIONS:,} interactions of {per:g} s, {MAX_INTERACTIONS * per / 60.0:,.0f} minutes"
            raise InputError(f"--minutes {f.minutes:g}: above the limit of {most}")
        tspec = with_overrides(tspec, None, {}, {}, {"interactions": max(1, math.ceil(exact))})
    _check_outputs(f, tspec.method)
    return tspec


def _check_reads(f: TrainFlags, method: str) -> None:
    """A flag the chosen method does not read is an error (naming the flag and the method), not dropped."""
    supervised_block = ("supervised", "hybrid")  # the hybrid's background network reads the supervised block
    online = tuple(ONLINE)
    reads: list[tuple[str, Any, tuple[str, ...]]] = [
        ("--data", f.data, ("supervised",)),
        ("--from-scratch", f.from_scratch, ("supervised", "limiter")),
        ("--target-mse", f.target_mse, supervised_block),
        ("--max-epochs", f.max_epochs, supervised_block),
        ("--mode", f.mode, supervised_block),
        ("--scenario", f.scenario, online),
        ("--interactions", f.interactions, online),
        ("--minutes", f.minutes, online),
    ]
    for flag, value, methods in reads:
        if value is not None and method not in methods:
            raise InputError(f"{flag}: --method {method} does not read it (it is for {', '.join(methods)})")


def _check_outputs(f: TrainFlags, method: str) -> None:
    _check_reads(f, method)
    online = method in ONLINE
    for flag, value in (("--log", f.log), ("--checkpoint", f.checkpoint), ("--resume", f.resume)):
        if value is not None and not online:
            raise InputError(f"{flag} is for the on-line methods ({', '.join(ONLINE)})")
    if f.history is not None and online:
        raise InputError("--history is for supervised training (reinforcement writes --log)")


def compare_spec(
    config: Path | None, init: str | None, scenario: str | None, seed: int, interactions: int
) -> TrainingSpec:
    """The training spec ``nfgrip compare`` draws its methods from: the ``--config`` file (or the
    defaults) as a hybrid, with the start rule base, the scenario, the first seed and the interactions."""
    loaded = None if config is None else load_spec(config, expect="training")
    return with_overrides(
        None if loaded is None else loaded.spec,
        None if config is None else config.parent,
        {"method": "hybrid", "init": init, "seed": seed},
        {},
        {"scenario": scenario, "interactions": interactions},
    )
