""" "Held" means held: a run (a judged trial or a learner's interaction) that ends while the object still
slides or the grip force still falls is not held (:func:`nfgrip_cli.sim.metrics.settled`, one rule)."""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path

import numpy as np
import pytest

from nfgrip_cli.build import training_config
from nfgrip_cli.learn.garic import train_garic
from nfgrip_cli.plant.gripper import ObjectParams
from nfgrip_cli.sim.metrics import SETTLE_HORIZON_S, SETTLE_S, SETTLE_SLIP_MM, holding_force_mn, settled
from nfgrip_cli.specs import load_spec
from nfgrip_cli.specs.training import with_overrides

ROOT = Path(__file__).resolve().parents[1]


def test_the_printed_hybrid_drops_sensor_failure_run_long_enough() -> None:
    """Table 5.1 (iii) "held" the 8 s sensor-failure scenario with the can still sliding; run to 12 s it drops."""
    from test_cli import run

    r = run("simulate", "-r", "table-5.1-hybrid", "-s", "sensor-failure", "--json")
    assert r.exit_code == 0, r.output
    (row,) = json.loads(r.stdout)
    assert row["outcome"] == "dropped" and not row["held"]
    assert row["dropped_at_s"] == pytest.approx(8.21, abs=0.01)


def test_a_run_that_ends_while_the_can_slides_is_not_held(tmp_path: Path) -> None:
    from test_cli import run

    text = (ROOT / "scenarios" / "sensor-failure.yaml").read_text()
    short = tmp_path / "short.yaml"
    short.write_text(text.replace("duration_s: 12.0", "duration_s: 8.0").replace("name: sensor-failure", "name: short"))
    r = run("simulate", "-r", "table-5.1-hybrid", "-s", str(short), "--json")
    assert r.exit_code == 0, r.output
    (row,) = json.loads(r.stdout)
    assert not row["dropped"] and not row["crushed"]
    assert row["outcome"] == "unsettled" and not row["held"]
    text_out = run("simulate", "-r", "table-5.1-hybrid", "-s", str(short))
    assert "not settled at the end" in text_out.stdout


def test_the_rule_thresholds() -> None:
    assert (SETTLE_S, SETTLE_SLIP_MM, SETTLE_HORIZON_S) == (0.5, 0.5, 2.0)
    assert float(holding_force_mn(ObjectParams())) == pytest.approx(539.0, abs=0.5)  # 0.1 kg, mu_s 0.91
    slip = np.array([0.0, 0.5, 0.51, 0.0, 0.0, 0.0])
    end = np.array([1600.0, 1600.0, 1600.0, 1000.0, 1600.0, 700.0])
    change = np.array([0.0, -100.0, 0.0, -120.0, -265.0, 300.0])
    # a dither well above the need settles; a fall that, kept for 2 s, passes below 539 mN does not
    assert settled(slip, end, change, 539.0).tolist() == [True, True, False, False, True, True]
    assert not settled(0.0, 1600.0, -266.0, 539.0)


def test_an_interaction_that_ends_releasing_is_not_held() -> None:
    """The learners' interactions use the same rule: the supervised table, frozen, in the first
    sensor-failure interaction (fault at 5.5 s, the interaction ends at 6 s) fails nowhere yet is still
    releasing at its end, so it is not held; on the healthy section-5.5 pattern it is."""
    spec = load_spec(ROOT / "training" / "reinforcement-eligibility.yaml", expect="training").spec
    cfg, _, _ = training_config(with_overrides(spec, None, {}, {}, {"interactions": 1}))
    src = cfg.source
    res = train_garic(cfg.init, src.schedule(), 1, cfg.garic, [0, 1], learn=False)
    (log,) = res.logs
    assert (log.failures == 0).all() and not log.held.any()
    healthy = dataclasses.replace(src.setup, faults=())
    ok = train_garic(cfg.init, lambda i: healthy, 1, cfg.garic, [0, 1], learn=False)
    assert ok.logs[0].held.all()
