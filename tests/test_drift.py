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
from nfgrip_cli.learn.online.schedule import sensor_failure_schedule, with_healthy_phase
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
    # that interaction ends 2 s into the failed sensor with the grip still releasing: not held (the settle
    # rule), but no learner observed a failure (a drop or crush), so the deployed ones stay deployed
    assert [bool(x) for x in log.held] == [False, False, False] and log.failures.tolist() == [0, 0, 0]
    second = batch.logs[1]
    assert second.largest_change[0] == 0.0 == second.largest_change[2] < second.largest_change[1]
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
                for name in ta:  # time (T,), then every learner's (B, T)
                    mine_t, its_t = np.asarray(ta[name]), np.asarray(to[name])
                    assert mine_t.ndim == its_t.ndim and (mine_t.ndim == 1 or mine_t.shape[0] == len(seeds))
                    np.testing.assert_array_equal(
                        mine_t if mine_t.ndim == 1 else mine_t[b], its_t[0] if its_t.ndim > 1 else its_t
                    )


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


# ----------------------------------------------------------------------------- decay_from: failure
RESTART = dataclasses.replace(
    FEASIBLE, decay_interactions=2.0, exploration_decay_interactions=4.0, decay_from="failure", stop_after_held=0
)


def test_a_decay_from_the_failure_scales_each_learner_by_its_own_count() -> None:
    c = loop_constants(RESTART)
    at = constants_at(c, np.array([0, 2, 6]))
    np.testing.assert_array_equal(at.eta, 0.1 * np.array([1.0, 0.5, 0.25]))
    np.testing.assert_array_equal(at.critic.beta1, 0.05 * np.array([1.0, 0.5, 0.25]))
    np.testing.assert_array_equal(at.sigma0, 0.25 * np.array([1.0, 2 / 3, 0.4]))
    assert at.restart_rates == (0.1, 0.05, 0.05, 0.25)  # what a failure restores from the next period on
    back = at.restarted(np.array([False, True, False]))
    np.testing.assert_array_equal(back.eta, 0.1 * np.array([1.0, 1.0, 0.25]))
    np.testing.assert_array_equal(back.sigma0, 0.25 * np.array([1.0, 1.0, 0.4]))
    assert constants_at(loop_constants(FEASIBLE), 3).restart_rates is None
    one = at.take(np.array([1]))  # one learner: plain numbers (the float copy of the loop reads them)
    assert (one.eta, one.critic.beta2, one.sigma0) == (0.05, 0.025, 0.25 * 2 / 3)
    assert loop_constants(FEASIBLE).decay_from_failure is False
    with pytest.raises(InputError, match="decay_from"):
        GaricParams(decay_from="never")  # type: ignore[arg-type]


def _restarted(seeds: list[int], counts: list[int], p: GaricParams = RESTART):  # type: ignore[no-untyped-def]
    """Two healthy interactions, then the failed sensor; after the first, the learners' decay counts are
    set to ``counts``."""
    sched = with_healthy_phase(sensor_failure_schedule(SHORT), SHORT, 2)
    first = train_garic(NET, sched, 1, p, seeds)
    assert first.state.since_failure is not None and first.state.since_failure.tolist() == [1] * len(seeds)
    first.state.since_failure = np.array(counts)
    return train_garic(NET, sched, 4, p, seeds, state=first.state, start=1)


@pytest.mark.parametrize(("actor", "stop"), [("output", 0), ("value", 0), ("output", 2)])
def test_the_count_restarts_at_a_failure_and_each_learner_runs_with_its_own_rates(actor: str, stop: int) -> None:
    p = dataclasses.replace(RESTART, actor=actor, stop_after_held=stop)  # stop: deployed and learning groups
    seeds, counts = [5, 6, 7], [0, 3, 40]
    batch = _restarted(seeds, counts, p)
    # (4, 3) no failure the learner observed: healthy, the fault at 5.5 s, failed sensor
    ok = np.array([log.failures == 0 for log in batch.logs])
    assert ok[:3].all() and not ok[3].any()
    # three interactions more without a failure, then one: each count is back at 0 after the failure
    assert batch.state.since_failure is not None and batch.state.since_failure.tolist() == [0, 0, 0]
    # learner b of the mixed batch is learner b of a batch where every count is its count
    for b, n in enumerate(counts):
        same = _restarted(seeds, [n] * 3, p)
        mine, its = state_arrays(batch.state), state_arrays(same.state)
        assert mine.keys() == its.keys() and "since_failure" in mine
        for k in mine:
            np.testing.assert_array_equal(mine[k][b], its[k][b], err_msg=k)
    # the learner whose count restarted learns at full rates, the one 40 interactions on at a 21st of them
    assert batch.logs[0].largest_change[0] > 5 * batch.logs[0].largest_change[2]


def test_a_mixed_batch_is_each_learner_alone() -> None:
    seeds, counts = [5, 6, 7], [0, 3, 40]
    batch = _restarted(seeds, counts)
    for b, (s, n) in enumerate(zip(seeds, counts, strict=True)):
        alone = _restarted([s], [n])  # one learner: the float copy of the loop
        mine, its = state_arrays(batch.state), state_arrays(alone.state)
        for k in mine:
            np.testing.assert_array_equal(mine[k][b], its[k][0], err_msg=k)
        for la, lo in zip(batch.logs, alone.logs, strict=True):
            np.testing.assert_array_equal(la.largest_change[b], lo.largest_change[0])


def test_a_decay_from_the_failure_resumes_exactly_and_differs_from_one_from_the_start() -> None:
    sched = with_healthy_phase(sensor_failure_schedule(SHORT), SHORT, 3)
    whole = train_garic(NET, sched, 8, RESTART, [1, 2])
    first = train_garic(NET, sched, 4, RESTART, [1, 2])
    saved = state_from_arrays(Garic(NET, RESTART), state_arrays(first.state))
    assert saved.since_failure is not None and saved.since_failure.tolist() == [4, 4]  # held 4 times
    rest = train_garic(NET, sched, 4, RESTART, [1, 2], state=saved, start=4)
    for a, b in zip(whole.models, rest.models, strict=True):
        np.testing.assert_array_equal(a.weights, b.weights)
    assert whole.state.since_failure is not None and rest.state.since_failure is not None
    np.testing.assert_array_equal(whole.state.since_failure, rest.state.since_failure)
    # learner 0 fails in interaction 5, learner 1 holds on: learner 0 learns at full rates in interaction 6
    # (counted from the start: at a quarter of them), learner 1 as counted from the start
    start = train_garic(NET, sched, 8, dataclasses.replace(RESTART, decay_from="start"), [1, 2])
    assert start.state.since_failure is None
    assert whole.logs[5].failures.tolist()[1] == 0 < whole.logs[5].failures[0] and whole.logs[6].failures[1] == 0
    assert whole.logs[6].largest_change[0] > start.logs[6].largest_change[0]
    assert whole.logs[6].largest_change[1] == start.logs[6].largest_change[1]
    # and from the period after its drop in interaction 5 on already (the count restarts at the failure)
    assert whole.logs[5].largest_change[0] != start.logs[5].largest_change[0]
    assert whole.logs[5].largest_change[1] == start.logs[5].largest_change[1]
    bad = dict(state_arrays(first.state)) | {"since_failure": np.array([-1, 0])}
    with pytest.raises(InputError, match="since_failure holds a negative count"):
        state_from_arrays(Garic(NET, RESTART), bad)


def test_decay_from_through_a_training_file(tmp_path: Path) -> None:
    out = tmp_path / "out.yaml"
    cfg = _file(tmp_path, decay_interactions=2.0, decay_from="failure")
    r = runner.invoke(app, ["train", "--method", "reinforcement", "--config", str(cfg), "--out", str(out)])
    assert r.exit_code == 0, r.output
    assert yaml.safe_load(out.read_text())["provenance"]["hyperparameters"]["decay_from"] == "failure"
    plain = tmp_path / "plain.yaml"
    r = runner.invoke(app, ["train", "--config", str(_file(tmp_path)), "--interactions", "1", "--out", str(plain)])
    assert r.exit_code == 0, r.output
    assert "decay_from" not in yaml.safe_load(plain.read_text())["provenance"]["hyperparameters"]
    bad = _file(tmp_path, decay_from="later")
    r = runner.invoke(app, ["train", "--config", str(bad), "--out", str(tmp_path / "never.yaml")])
    assert r.exit_code == 2 and "reinforcement.decay_from" in r.output and "'start' or 'failure'" in r.output, r.output
    assert not (tmp_path / "never.yaml").exists()
