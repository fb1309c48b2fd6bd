"""What the commands share: the error funnel (:func:`guarded`), JSON output, the console, spec loading
(imported on first use), ``NAME=VALUE`` options and writing a text result to a file or standard output."""

from __future__ import annotations

import functools
import json
import math
import os
import sys
from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING, Any, TypeVar

import typer

from ..errors import InputError, NfgripError, SpecError, printable
from ..resources import resolve

if TYPE_CHECKING:
    from rich.console import Console

    from ..fuzzy import FuzzyNetwork
    from ..io import Destination
    from ..sim.setup import SimSetup
    from ..specs import Loaded

F = TypeVar("F", bound=Callable[..., Any])

JOBS_PER_CORE = 4
"""``--jobs`` is at most this many worker processes per core (README, "Limits"): beyond the cores more
workers only cost memory and time"""


def max_jobs() -> int:
    """The largest ``--jobs``: :data:`JOBS_PER_CORE` x the cores of this machine."""
    return JOBS_PER_CORE * max(1, os.cpu_count() or 1)


def check_jobs(jobs: int | None, option: str = "--jobs") -> None:
    """``jobs`` (None or 0: the default) is at most :func:`max_jobs`."""
    if jobs is not None and jobs > max_jobs():
        cores = max(1, os.cpu_count() or 1)
        raise InputError(
            f"{option} {jobs:,}: at most {max_jobs()} worker processes ({JOBS_PER_CORE} per core; "
            f"this machine has {cores} {'core' if cores == 1 else 'cores'})"
        )


def nonempty_path(value: str | Path) -> Path:
    """The ``parser`` of every path option and argument (``typer.Option(..., parser=nonempty_path)``): a
    path, not an empty string, which ``Path('')`` would make the current folder."""
    if isinstance(value, Path):
        return value
    if not value:
        raise typer.BadParameter("an empty path (the current folder is '.')")
    return Path(value)


def guarded(fn: F) -> F:
    """The one error funnel: NfgripError -> message on stderr, exit code 2, nothing written. The message
    is :func:`~nfgrip_cli.errors.printable`: a name or path holding ESC or U+202E is shown escaped."""

    @functools.wraps(fn)
    def wrapper(*args: Any, **kwargs: Any) -> Any:
        try:
            return fn(*args, **kwargs)
        except NfgripError as e:
            typer.echo(printable(f"error: {e}" if not isinstance(e, SpecError) else str(e)), err=True)
            raise typer.Exit(2) from None
        except OSError as e:  # the file system refused a path the user gave (a bug has no file name)
            if e.filename is None:
                raise
            typer.echo(printable(f"error: {str(e.filename)[:200]}: {e.strerror or e}"), err=True)
            raise typer.Exit(2) from None

    return wrapper  # type: ignore[return-value]


@functools.cache
def out() -> Console:
    """The console of the results on standard output (rich, imported on first use)."""
    from rich.console import Console

    return Console(highlight=False, soft_wrap=True, emoji=False)  # user text is printed as it is


def emit_json(obj: Any) -> None:
    sys.stdout.write(json.dumps(obj, indent=2, sort_keys=True, allow_nan=False) + "\n")


def load_spec(path: str | Path, *, expect: str | None = None, strict: bool = False) -> Loaded:
    """:func:`nfgrip_cli.specs.load_spec`, imported on first use."""
    from ..specs import load_spec as load

    return load(path, expect=expect, strict=strict)


def network_from_spec(spec: Any) -> FuzzyNetwork:
    """:func:`nfgrip_cli.build.network_from_spec`, imported on first use."""
    from ..build import network_from_spec as build

    return build(spec)


def load_rulebase(name: str) -> Loaded:
    return load_spec(resolve(name, "rulebases"), expect="rulebase")


def load_scenario(name: str) -> Loaded:
    return load_spec(resolve(name, "scenarios"), expect="scenario")


PLANT_HELP = (
    "The plant's mechanics: nfgrip (the one-dimensional Coulomb model) or mujoco (the MuJoCo model; "
    "pip install 'nfgrip[mujoco]'). Default: each scenario's plant (nfgrip unless it says plant: mujoco)."
)


def check_plant(plant: str | None, option: str = "--plant") -> None:
    """``--plant`` is a plant's name (or not given); mujoco needs the package (checked before any work)."""
    from ..sim.setup import PLANTS

    if plant is not None and plant not in PLANTS:
        raise InputError(f"{option} {plant!r}: one of {', '.join(PLANTS)}")


def with_plant(setup: SimSetup, plant: str | None, where: str = "--plant") -> SimSetup:
    """``setup`` on ``plant`` (None: its own); a MuJoCo setup is checked for the package and its step here."""
    import dataclasses

    if plant is not None and plant != setup.plant:
        setup = dataclasses.replace(setup, plant=plant)
    if setup.plant == "mujoco":
        from ..plant.mujoco_plant import check_setup, load_mujoco

        load_mujoco()
        try:
            check_setup(setup.dt_s, setup.gripper.stiffness_n_per_mm)
        except InputError as e:
            raise InputError(f"{where}: {e}") from None
    return setup


def name_values(values: list[str], option: str, example: str, names: tuple[str, ...] | None = None) -> dict[str, float]:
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


def check_folder(path: Path, option: str) -> None:
    """``path`` can be made a folder: it is one or does not exist, and its parent does."""
    if path.is_symlink() and not path.exists():
        raise InputError(f"{option} {path}: is a symbolic link to {os.readlink(path)}, which does not exist")
    if path.exists() and not path.is_dir():
        raise InputError(f"{option} {path}: exists and is not a folder")
    if not (path.parent if str(path.parent) else Path(".")).is_dir():
        raise InputError(f"{option} {path}: folder {path.parent} does not exist")


def write_or_print(dest: Destination | None, text: str, note: str) -> None:
    """``text`` to ``dest`` (then ``note`` on stderr), or to standard output when ``dest`` is None."""
    from ..io import write_text

    if dest is None:
        sys.stdout.write(text)
    else:
        write_text(dest, text)
        typer.echo(note, err=True)
