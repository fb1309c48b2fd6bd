"""Section 5.6's composite controllers from files: `kind: hierarchy` and `kind: limiter` in closed loop."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
from test_cli import assert_user_error, run

from nfgrip_cli.build import load_controller
from nfgrip_cli.fuzzy.hierarchy import Hierarchy
from nfgrip_cli.sim.controllers import LimiterController

CONTROLLERS = Path(__file__).resolve().parents[1] / "controllers"


def test_validate_counts_the_hierarchys_188_possible_rules() -> None:
    r = run("validate", "--json", CONTROLLERS / "hierarchy-5.4-5.5.yaml", CONTROLLERS / "limiter-5.6.yaml")
    assert r.exit_code == 0, r.stderr
    h, lim = json.loads(r.stdout)
    assert (h["kind"], h["antecedents"], h["possible_rules"]) == ("hierarchy", 27, 188)  # 20 + 7, 160 + 28
    assert (lim["kind"], lim["antecedents"], lim["possible_rules"]) == ("limiter", 27 + 32, 188 + 128)


def test_the_shipped_composites_build_the_chapters_structures() -> None:
    h = load_controller("hierarchy-5.4-5.5")
    assert isinstance(h.model, Hierarchy) and h.model.input_names == ("slip", "force", "acceleration")
    lim = load_controller("limiter-5.6")
    assert isinstance(lim.controller, LimiterController) and lim.limiter.input_names == ("force", "voltage")
    assert [p.name for p in lim.files] == [
        "limiter-5.6.yaml",
        "hierarchy-5.4-5.5.yaml",
        "table-5.4.yaml",
        "table-5.5.yaml",
        "table-5.6.yaml",
    ]


def test_the_limiter_removes_the_slip_under_acceleration_at_a_cost_in_path_following() -> None:
    r = run("simulate", "-r", "hierarchy-5.4-5.5", "-r", "limiter-5.6", "-s", "standard", "--json")
    assert r.exit_code == 0, r.stderr
    hier, lim = json.loads(r.stdout)
    assert hier["held"] and lim["held"]
    assert hier["slip_phase_mm"]["acceleration"] > 1.0  # the hierarchy slips under the +20 m/s^2 blocks
    assert lim["slip_phase_mm"]["acceleration"] < 0.1 * hier["slip_phase_mm"]["acceleration"]
    assert hier["path_error_m_s"] == 0.0 and hier["path_lag_m"] == 0.0  # nothing limits the arm
    assert lim["path_error_m_s"] > 1.0  # the price: the arm does not follow the planned acceleration
    # the pulses (before the arm moves) are the same for both: only the arm is limited
    np.testing.assert_allclose(lim["slip_phase_mm"]["pulse_1"], hier["slip_phase_mm"]["pulse_1"])


def test_composites_refer_to_files_that_must_exist_and_fit(tmp_path: Path) -> None:
    bad = tmp_path / "h.yaml"
    bad.write_text("kind: hierarchy\nname: h\na: no-such-table\nb: table-5.5\n")
    assert_user_error(run("simulate", "-r", bad), "no-such-table", "no shipped rule base or controller")
    nested = tmp_path / "l.yaml"
    nested.write_text(f"kind: limiter\nname: l\ncontroller: {CONTROLLERS / 'limiter-5.6.yaml'}\nlimiter: table-5.6\n")
    assert_user_error(run("simulate", "-r", nested), "is a limiter; give a voltage controller")
    wrong = tmp_path / "w.yaml"
    wrong.write_text("kind: limiter\nname: w\ncontroller: table-5.1-supervised\nlimiter: table-5.1-supervised\n")
    assert_user_error(run("simulate", "-r", wrong), "acceleration limiter")  # its output is in V, not m/s^2
    scenario = Path(__file__).resolve().parents[1] / "scenarios" / "standard.yaml"
    assert_user_error(run("simulate", "-r", scenario), "not a controller")
