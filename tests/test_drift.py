"""Issue 9, GARIC drift: the options across interactions (decaying rates, the stop rule).

Off by default (the golden hashes of ``tests/golden_online.py`` hold that bit for bit); on, the
rates really are scaled, a deployed learner really does not change, a mixed batch is each learner
alone, a resumed trial is the uninterrupted one, and the options go through a training file.
"""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import numpy as np
import pytest
import yaml
from test_garic import FEASIBLE
from typer.testing import CliRunner

from nfgrip_cli.build import network_from_spec, setup_from_scenario
from nfgrip_cli.cli import app
from nfgrip_cli.errors import InputError
from nfgrip_cli.experiments.compare import TraceRecorder
from nfgrip_cli.learn.garic import Garic, loop_constants, train_garic
from nfgrip_cli.learn.online.checkpoint import state_arrays, state_from_arrays
from nfgrip_cli.learn.online.loop import constants_at, rate_factor
from nfgrip_cli.learn.online.params import GaricParams
from nfgrip_cli.learn.online.schedule import sensor_failure_schedule
from nfgrip_cli.resources import resolve
from nfgrip_cli.specs import load_spec

runner = CliRunner()
NET = network_from_spec(load_spec(resolve("table-5.1-supervised", "rulebases"), expect="rulebase").spec)
# 2 s interactions: the first healthy and held, the later ones with the failed sensor (the pushes come later)
SHORT = dataclasses.replace(
    setup_from_scenario(load_spec(resolve("sensor-failure", "scenarios"), expect="scenario").spec), duration_s=2.0
)


def test_the_schedule_scales_the_rates_and_nothing_without_it() -> None:
    c = loop_constants(FEASIBLE)
    assert constants_at(c, 7) is c  # no decay: the very same constants
    p = loop_constants(dataclasses.replace(FEASIBLE, decay_interactions=10.0))
    assert constants_at(p, 0) == p
    at = constants_at(p, 30)
    assert rate_factor(30, 10.0) == 0.25
    assert (at.eta, at.critic.beta1, at.critic.beta2, at.sigma0) == (0.1 * 0.25, 0.05 * 0.25, 0.05 * 0.25, 0.25)
    q = loop_constants(dataclasses.replace(FEASIBLE, exploration_decay_interactions=5.0))
    assert constants_at(q, 5).sigma0 == 0.25 * 0.5 and constants_at(q, 5).eta == 0.1
    with pytest.raises(InputError, match="stop_after_held"):
        GaricParams(stop_after_held=-1)
    with pytest.raises(InputError, match="decay_interactions"):
        GaricParams(decay_interactions=0.0)


def test_a_decayed_trial_learns_less_and_resumes_exactly() -> None:
    sched = sensor_failure_schedule(SHORT)
    plain = train_garic(NET, sched, 3, FEASIBLE, [4])
    p = dataclasses.replace(FEASIBLE, decay_interactions=1e-6, exploration_decay_interactions=1e-6)
    frozen = train_garic(NET, sched, 3, p, [4])  # rates ~0 after interaction 0: almost nothing moves
    assert plain.logs[2].largest_change[0] > 1e-3 > 1e-6 > frozen.logs[2].largest_change[0]
    first = train_garic(NET, sched, 2, p, [4])
    rest = train_garic(NET, sched, 1, p, [4], state=first.state, start=2)
    np.testing.assert_array_equal(rest.models[0].weights, frozen.models[0].weights)


def _mixed(seeds: list[int], runs: list[int], recorder: TraceRecorder | None = None):  # type: ignore[no-untyped-def]
    """One interaction without the rule, then learners with the counts ``runs`` and the stop rule (K = 2)."""
    p = dataclasses.replace(FEASIBLE, stop_after_held=2)
    sched = sensor_failure_schedule(SHORT)
    first = train_garic(NET, sched, 1, p, seeds)
    first.state.held_run = np.array(runs)
    cb = None if recorder is None else (lambda log, st: recorder.close())
    rec = None if recorder is None else recorder.record
    return train_garic(NET, sched, 2, p, seeds, state=first.state, start=1, recorder=rec, callback=cb)


def test_a_deployed_learner_does_not_change_and_a_mixed_batch_is_each_learner_alone() -> None:
    seeds, runs = [5, 6, 7], [2, 0, 2]
    trace = TraceRecorder(SHORT.control_period_s)
    batch = _mixed(seeds, runs, trace)
    # learners 0 and 2 are deployed: greedy and frozen (their confidences, critic and trace do not move)
    log = batch.logs[0]
    assert log.largest_change[0] == 0.0 == log.largest_change[2] < log.largest_change[1]
    # that interaction ends 2 s into the failed sensor with the grip still releasing: not held, so the
    # count is back at 0 and the deployed learners learn again in the next
    assert [bool(x) for x in log.held] == [False, False, False]
    assert (batch.logs[1].largest_change > 0).all()
    before = train_garic(NET, sensor_failure_schedule(SHORT), 1, FEASIBLE, seeds).state
    after = batch.state
    assert not np.array_equal(after.critic.b[1], before.critic.b[1])
    assert [bool(x) for x in batch.logs[1].held] == [False, False, False]
    assert after.held_run is not None and after.held_run.tolist() == [0, 0, 0]
    for b, (s, r) in enumerate(zip(seeds, runs, strict=True)):
        alone_trace = TraceRecorder(SHORT.control_period_s) if b == 0 else None
        alone = _mixed([s], [r], alone_trace)
        mine, its = state_arrays(batch.state), state_arrays(alone.state)
        assert mine.keys() == its.keys() and "held_run" in mine
        for k in mine:
            np.testing.assert_array_equal(mine[k][b], its[k][0], err_msg=k)
        for la, lo in zip(batch.logs, alone.logs, strict=True):
            for f in ("held", "failures", "failed_at_s", "slip_mm", "reward", "mean_rhat", "largest_change"):
                np.testing.assert_array_equal(getattr(la, f)[b], getattr(lo, f)[0], err_msg=f)
        if alone_trace is not None:  # the recorder saw the whole batch, step by step, as without a split
            for ta, to in zip(trace.interactions, alone_trace.interactions, strict=True):
                for name in ta:
                    np.testing.assert_array_equal(ta[name], to[name])


def test_the_stop_rule_counts_resume_from_a_checkpoint() -> None:
    p = dataclasses.replace(FEASIBLE, stop_after_held=1)
    sched = sensor_failure_schedule(SHORT)
    whole = train_garic(NET, sched, 4, p, [1, 2])
    first = train_garic(NET, sched, 1, p, [1, 2])  # held: deployed for interaction 2
    saved = state_from_arrays(Garic(NET, p), state_arrays(first.state))
    assert saved.held_run is not None and saved.held_run.tolist() == [1, 1]
    rest = train_garic(NET, sched, 3, p, [1, 2], state=saved, start=1)
    assert rest.logs[0].largest_change.tolist() == [0.0, 0.0]  # deployed: nothing learned
    for a, b in zip(whole.models, rest.models, strict=True):
        np.testing.assert_array_equal(a.weights, b.weights)
    assert whole.state.held_run is not None and rest.state.held_run is not None
    np.testing.assert_array_equal(whole.state.held_run, rest.state.held_run)


def _file(tmp: Path, **options: object) -> Path:
    text = {
        "kind": "training",
        "name": "drift-test",
        "method": "reinforcement",
        "init": "table-5.1-supervised",
        "reinforcement": {
            "scenario": "sensor-failure",
            "interactions": 3,
            "interaction_s": 2.0,
            "eta": 0.1,
            "actor": "output",
            "sgn": "garic",
            "reinforcement_sign": "garic",
            "sigma0_v": 0.25,
            "hold_s": 0.1,
            "rhat_clip": 2.0,
            **options,
        },
        "seed": 3,
    }
    path = tmp / "train.yaml"
    path.write_text(yaml.safe_dump(text))
    return path


def test_the_options_through_a_training_file_resume_and_bad_values(tmp_path: Path) -> None:
    cfg = _file(tmp_path, stop_after_held=1, decay_interactions=2.0, exploration_decay_interactions=4.0)
    full, part, rest = (tmp_path / n for n in ("full.yaml", "part.yaml", "rest.yaml"))
    ckpt = tmp_path / "ckpt.npz"
    args = ["train", "--method", "reinforcement", "--config", str(cfg)]
    r = runner.invoke(app, [*args, "--out", str(full)])
    assert r.exit_code == 0, r.output
    prov = yaml.safe_load(full.read_text())["provenance"]
    hyper = prov["hyperparameters"]
    assert (hyper["stop_after_held"], hyper["decay_interactions"], hyper["exploration_decay_interactions"]) == (
        1,
        2.0,
        4.0,
    )
    r = runner.invoke(app, [*args, "--interactions", "2", "--out", str(part), "--checkpoint", str(ckpt)])
    assert r.exit_code == 0, r.output
    with np.load(ckpt) as z:
        assert "held_run" in z.files
    r = runner.invoke(app, [*args, "--out", str(rest), "--resume", str(ckpt)])
    assert r.exit_code == 0, r.output
    strip = lambda p: [ln for ln in p.read_text().splitlines() if "name:" not in ln]  # noqa: E731
    assert strip(rest) == strip(full)
    # unset, the options are not in the provenance (a file without them writes what it wrote before)
    plain = tmp_path / "plain.yaml"
    r = runner.invoke(app, ["train", "--config", str(_file(tmp_path)), "--interactions", "1", "--out", str(plain)])
    assert r.exit_code == 0, r.output
    assert "stop_after_held" not in yaml.safe_load(plain.read_text())["provenance"]["hyperparameters"]
    assert "pairing" not in yaml.safe_load(plain.read_text())["provenance"]["hyperparameters"]
    # bad values: exit 2 with the file, the place and what is wrong; nothing written
    for option, value, what in (
        ("stop_after_held", 0, "greater than or equal to 1"),
        ("decay_interactions", -1.0, "greater than 0"),
        ("exploration_decay_interactions", "soon", "number"),
        ("pairing", "next", "'previous' or 'current'"),
    ):
        bad = _file(tmp_path, **{option: value})
        out = tmp_path / "never.yaml"
        r = runner.invoke(app, ["train", "--config", str(bad), "--out", str(out)])
        assert r.exit_code == 2, r.output
        assert str(bad) in r.output and f"reinforcement.{option}" in r.output and what in r.output, r.output
        assert not out.exists()
    assert math.isinf(GaricParams().decay_interactions) and GaricParams().stop_after_held == 0
