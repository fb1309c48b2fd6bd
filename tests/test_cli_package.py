"""The command line as a thin package: what its start-up imports, and the library modules it calls
(the checkpoint format of nfgrip_cli.learn.online.checkpoint, the flag meanings of nfgrip_cli.specs.flags)."""

from __future__ import annotations

import dataclasses
import subprocess
import sys
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from test_garic import FEASIBLE

from nfgrip_cli.build import network_from_spec, setup_from_scenario, training_dump
from nfgrip_cli.errors import InputError
from nfgrip_cli.learn.garic import Garic, train_garic
from nfgrip_cli.learn.online.checkpoint import (
    checkpoint_bytes,
    checkpoint_saver,
    read_checkpoint,
    training_fingerprint,
)
from nfgrip_cli.learn.online.schedule import sensor_failure_schedule
from nfgrip_cli.resources import resolve
from nfgrip_cli.specs import load_spec
from nfgrip_cli.specs.flags import TrainFlags, train_spec

REPO = Path(__file__).resolve().parents[1]
HEAVY = ("typer", "rich", "pydantic", "yaml", "numpy")


def modules_after(args: list[str]) -> tuple[set[str], str]:
    """The top-level packages and nfgrip_cli modules imported by ``nfgrip ARGS`` (run as the script
    would, output not a terminal), and what it printed."""
    code = (
        "import sys\n"
        f"sys.argv = ['nfgrip', *{args!r}]\n"
        "from nfgrip_cli.cli import main\n"
        "try:\n"
        "    main()\n"
        "except SystemExit:\n"
        "    pass\n"
        "print('MODULES', ' '.join(sorted(m for m in sys.modules if '.' not in m or m.startswith('nfgrip_cli'))))\n"
    )
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=REPO, check=True)
    head, _, mods = r.stdout.rpartition("MODULES ")
    return set(mods.split()), head


def test_importing_the_package_imports_no_dependency() -> None:
    code = f"import sys, nfgrip_cli.cli; bad = [m for m in {HEAVY!r} if m in sys.modules]; assert not bad, bad"
    subprocess.run([sys.executable, "-c", code], check=True, cwd=REPO)


def test_version_imports_neither_typer_nor_pydantic() -> None:
    mods, printed = modules_after(["--version"])
    assert printed.strip().startswith("nfgrip ")
    assert not mods & set(HEAVY)
    r = subprocess.run([sys.executable, "-m", "nfgrip_cli", "--version"], capture_output=True, text=True, cwd=REPO)
    assert r.returncode == 0 and r.stdout == printed


def test_help_needs_typer_only() -> None:
    mods, printed = modules_after(["--help"])
    assert "typer" in mods and "validate" in printed and "reproduce" in printed
    assert not mods & {"rich", "pydantic", "yaml", "numpy"}


def test_validate_builds_only_the_model_of_the_kind_it_reads() -> None:
    mods, printed = modules_after(["validate", str(REPO / "rulebases" / "table-5.1-supervised.yaml")])
    assert "1 of 1 file(s) valid" in printed
    assert "nfgrip_cli.specs.rulebase" in mods
    others = {f"nfgrip_cli.specs.{k}" for k in ("scenario", "training", "mdp", "sweep", "controllers", "experiment")}
    assert not mods & others
    assert not mods & {"rich", "numpy"}
    commands = {m for m in mods if m.startswith("nfgrip_cli.cli.")}
    assert commands == {"nfgrip_cli.cli.common", "nfgrip_cli.cli.root", "nfgrip_cli.cli.validate"}


@pytest.mark.slow
def test_a_checkpoint_round_trips_and_resumes_the_trial(tmp_path: Path) -> None:
    model = network_from_spec(load_spec(resolve("table-5.1-supervised", "rulebases"), expect="rulebase").spec)
    fail = load_spec(resolve("sensor-failure", "scenarios"), expect="scenario").spec
    sched = sensor_failure_schedule(dataclasses.replace(setup_from_scenario(fail), duration_s=6.0))
    written: list[bytes] = []
    first = train_garic(model, sched, 2, FEASIBLE, [5, 6], callback=checkpoint_saver(written.append, "abc"))
    assert len(written) == 2
    path = tmp_path / "ckpt.npz"
    path.write_bytes(written[-1])
    learner = Garic(model, FEASIBLE)
    state, index, pattern = read_checkpoint(path, learner, "abc")
    assert index == 2 and pattern == "".join("H" if log.held[0] else "F" for log in first.logs)
    again = tmp_path / "again.npz"  # the state read back writes the same arrays
    again.write_bytes(checkpoint_bytes(state, index, "abc", pattern))
    with np.load(path) as za, np.load(again) as zb:
        assert sorted(za.files) == sorted(zb.files)
        for k in za.files:
            np.testing.assert_array_equal(za[k], zb[k])
    whole = train_garic(model, sched, 3, FEASIBLE, [5, 6])
    rest = train_garic(model, sched, 1, FEASIBLE, [5, 6], state=state, start=index)
    for a, b in zip(whole.models, rest.models, strict=True):
        np.testing.assert_array_equal(a.weights, b.weights)
    with pytest.raises(InputError, match="another configuration"):
        read_checkpoint(path, learner, "other")
    (tmp_path / "bad.npz").write_bytes(b"not a checkpoint")
    with pytest.raises(InputError, match="not a checkpoint nfgrip wrote"):
        read_checkpoint(tmp_path / "bad.npz", learner, "abc")
    with pytest.raises(InputError, match="no such file"):
        read_checkpoint(tmp_path / "missing.npz", learner, "abc")


def test_the_fingerprint_ignores_the_interaction_count_only() -> None:
    files = (REPO / "rulebases" / "table-5.1-supervised.yaml",)
    flags = TrainFlags(method="reinforcement", interactions=3)
    a = training_fingerprint(training_dump(train_spec(flags)), files)
    b = training_fingerprint(training_dump(train_spec(dataclasses.replace(flags, interactions=7))), files)
    c = training_fingerprint(training_dump(train_spec(dataclasses.replace(flags, seed=4))), files)
    assert a == b != c


def test_flags_of_another_method_are_refused() -> None:
    with pytest.raises(InputError, match="--momentum: the limiter's actor has no momentum"):
        train_spec(TrainFlags(method="limiter", momentum=0.5))
    with pytest.raises(InputError, match="--history is for supervised"):
        train_spec(TrainFlags(method="reinforcement", history=Path("h.csv")))
    with pytest.raises(InputError, match="--checkpoint is for the on-line methods"):
        train_spec(TrainFlags(checkpoint=Path("c.npz")))
    with pytest.raises(InputError, match="this version trains"):
        train_spec(TrainFlags(method="genetic"))
    rl = train_spec(TrainFlags(method="reinforcement", eta=0.3))
    sup = train_spec(TrainFlags(method="supervised", eta=0.3))
    assert rl.reinforcement.eta == 0.3 and rl.supervised.eta != 0.3
    assert sup.supervised.eta == 0.3 and sup.reinforcement.eta != 0.3


def test_a_checkpoint_is_checked_before_use(tmp_path: Path) -> None:
    """What a checkpoint holds is checked against the rule base, the critic and the batch before a trial
    resumes from it: a wrong value or shape is refused with what is wrong, never used."""
    from nfgrip_cli.learn.online.checkpoint import state_arrays, state_from_arrays

    model = network_from_spec(load_spec(resolve("table-5.1-supervised", "rulebases"), expect="rulebase").spec)
    fail = load_spec(resolve("sensor-failure", "scenarios"), expect="scenario").spec
    sched = sensor_failure_schedule(dataclasses.replace(setup_from_scenario(fail), duration_s=2.0))
    p = dataclasses.replace(FEASIBLE, stop_after_held=2)
    first = train_garic(model, sched, 1, p, [5, 6])
    learner = Garic(model, p)
    good = {k: np.array(v) for k, v in state_arrays(first.state).items()}
    state_from_arrays(learner, good)  # the arrays as written are accepted

    def spoilt(key: str, change: Any) -> dict[str, np.ndarray]:
        out = {k: v.copy() for k, v in good.items()}
        out[key] = change(out[key])
        return out

    cases = {
        "NaN confidence": spoilt("actor_w0", lambda a: np.where(a > 0.5, np.nan, a)),
        "confidence 5": spoilt("actor_w0", lambda a: a * 5.0),
        "confidence off its rule": spoilt("actor_w0", lambda a: np.where(np.broadcast_to(model.mask, a.shape), a, 0.3)),
        "rows not summing to 1": spoilt("actor_w0", lambda a: a * 0.5),
        "trace of another shape": spoilt("actor_trace0", lambda a: a[:, :3]),
        "infinite trace": spoilt("actor_trace0", lambda a: a + np.inf),
        "critic of another batch": spoilt("critic_a", lambda a: a[:1]),
        "NaN critic": spoilt("critic_c", lambda a: a * np.nan),
        "negative count": spoilt("held_run", lambda a: a - 5),
        "NaN plant": spoilt("plant_x_mm", lambda a: a * np.nan),
        "negative support": spoilt("support_s", lambda a: a - 1.0),
        "float flags": spoilt("regrip", lambda a: a.astype(float)),
    }
    for what, arrays in cases.items():
        with pytest.raises(InputError, match="checkpoint"):
            state_from_arrays(learner, arrays)
            raise AssertionError(f"{what}: accepted")
    # a diverged learner's critic may hold what made it diverge
    diverged = spoilt("critic_c", lambda a: np.where(np.arange(len(a))[:, None] == 0, np.nan, a))
    diverged["diverged"] = np.array([True, False])
    assert state_from_arrays(learner, diverged).diverged.tolist() == [True, False]
    # the held pattern must be one letter per interaction already run
    saved = tmp_path / "c.npz"
    saved.write_bytes(checkpoint_bytes(first.state, 1, "abc", "HH"))
    with pytest.raises(InputError, match="held pattern"):
        read_checkpoint(saved, learner, "abc")
