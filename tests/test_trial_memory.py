"""What a long on-line trial keeps per interaction: a few small arrays, not the confidences of every
learner after every interaction, nor every interaction's trace.

The logs returned without the confidences (``log_weights=False``) are the same trial field for field; the
callback still sees every confidence; ``--log`` is written as the trial runs and is the CSV of the full
logs; a trace recorder keeps the first :data:`TRACED_INTERACTIONS` interactions.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
from test_garic import FEASIBLE
from typer.testing import CliRunner

from nfgrip_cli.build import network_from_spec, setup_from_scenario, training_config
from nfgrip_cli.cli import app
from nfgrip_cli.experiments import compare as cmp
from nfgrip_cli.learn.garic import train_garic
from nfgrip_cli.learn.online import loop
from nfgrip_cli.learn.online.schedule import sensor_failure_schedule
from nfgrip_cli.learn.train import learner_of
from nfgrip_cli.report.training import interaction_log_csv
from nfgrip_cli.resources import resolve
from nfgrip_cli.specs import load_spec
from nfgrip_cli.specs.flags import TrainFlags, train_spec

runner = CliRunner()
NET = network_from_spec(load_spec(resolve("table-5.1-supervised", "rulebases"), expect="rulebase").spec)
SHORT = dataclasses.replace(
    setup_from_scenario(load_spec(resolve("sensor-failure", "scenarios"), expect="scenario").spec), duration_s=1.0
)


def test_logs_without_the_confidences_are_the_same_trial() -> None:
    sched = sensor_failure_schedule(SHORT)
    full = train_garic(NET, sched, 3, FEASIBLE, [0, 1])
    seen: list[loop.InteractionLog] = []
    lean = train_garic(NET, sched, 3, FEASIBLE, [0, 1], log_weights=False, callback=lambda log, st: seen.append(log))
    for a, b, c in zip(full.logs, lean.logs, seen, strict=True):
        assert b.weights == () and len(c.weights) == 1
        np.testing.assert_array_equal(a.weights[0], c.weights[0])  # the callback sees them
        for f in dataclasses.fields(a):
            if f.name != "weights":
                np.testing.assert_array_equal(getattr(a, f.name), getattr(b, f.name))
    for ma, mb in zip(full.models, lean.models, strict=True):
        np.testing.assert_array_equal(ma.weights, mb.weights)


def test_a_frozen_trial_keeps_no_confidences_and_the_first_traces() -> None:
    sched = sensor_failure_schedule(SHORT)
    n = cmp.TRACED_INTERACTIONS + 2
    rec = cmp.TraceRecorder(SHORT.control_period_s)
    _, logs = cmp.supervised_trainer()(NET, sched, n, [0, 1, 2], rec)
    assert len(logs) == n and all(log.weights == () for log in logs)
    assert len(rec.interactions) == cmp.TRACED_INTERACTIONS
    assert all(len(tr["t_s"]) == SHORT.n_control_steps for tr in rec.interactions)


def test_a_trace_recorder_passes_every_step_on() -> None:
    steps: list[int] = []
    rec = cmp.TraceRecorder(0.01, inner=lambda *a: steps.append(1), keep=2)
    signals = {"slip": np.array([1.0]), "force": np.array([2.0])}
    for _ in range(3):
        for _ in range(4):
            rec.record(np.zeros((1, 2)), np.array([0.5]), signals, np.array([False]))
        rec.close()
    assert len(rec.interactions) == 2 and len(steps) == 12
    np.testing.assert_allclose(rec.interactions[1]["t_s"], [0.0, 0.01, 0.02, 0.03])
    np.testing.assert_array_equal(rec.interactions[1]["voltage_v"], [[0.5] * 4])  # (learners, steps)
    np.testing.assert_array_equal(rec.interactions[1]["failed"], [[0.0] * 4])


def test_the_log_written_as_the_trial_runs_is_the_log_of_the_whole_trial(tmp_path: Path) -> None:
    flags = TrainFlags(method="reinforcement", init="table-5.1-supervised", scenario="sensor-failure", seed=3)
    log = tmp_path / "log.csv"
    args = ["train", "--method", "reinforcement", "--init", "table-5.1-supervised", "--scenario", "sensor-failure"]
    args += ["--seed", "3", "--interactions", "2", "--out", str(tmp_path / "o.yaml"), "--log", str(log)]
    r = runner.invoke(app, args)
    assert r.exit_code == 0, r.output
    cfg, _, _ = training_config(train_spec(dataclasses.replace(flags, interactions=2)))
    src = cfg.source
    whole = loop.train(learner_of(cfg), src.schedule(), 2, [3], reward=src.reward)  # every log with its confidences
    assert log.read_text() == interaction_log_csv(whole.logs, cfg.init)
    assert all(row.split(",")[-1] for row in log.read_text().splitlines()[1:])  # the rule changes are there
