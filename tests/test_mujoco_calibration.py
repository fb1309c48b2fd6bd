"""Calibration on the MuJoCo plant: its own free parameters (MUJOCO_PARAMETERS) reach its model (the two
plants' verdicts side by side: tests/test_two_plants.py)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from nfgrip_cli.experiments import calibration as cal
from nfgrip_cli.plant import mujoco_plant as mp
from nfgrip_cli.sim.setup import SimSetup

ROOT = Path(__file__).resolve().parents[1]


def test_the_mujoco_parameters_are_the_plants_own_and_reach_a_setup() -> None:
    names = {p.target for p in cal.MUJOCO_PARAMETERS}
    assert names == {f"mujoco.{k}" for k in mp.CONTACT_DEFAULTS}
    base = SimSetup(plant="mujoco")
    shipped = cal.point_of(base, cal.MUJOCO_PARAMETERS)
    assert shipped.tolist() == list(mp.CONTACT_DEFAULTS.values())
    q = np.array([0.6, 2.0, 0.01, 0.7, 0.002])
    s = cal.apply_point(base, cal.MUJOCO_PARAMETERS, q, pattern=False)
    assert (s.obj, s.gripper) == (base.obj, base.gripper)  # the scenario's own numbers stay
    assert dict(s.contact) == dict(zip(mp.CONTACT_DEFAULTS, q.tolist(), strict=True))
    assert cal.point_of(s, cal.MUJOCO_PARAMETERS).tolist() == q.tolist()
    eff = mp.effective_params({"mu_static": 0.9, "stiffness_n_per_mm": 1.5}, s.contact)
    assert eff["mu_static"] == pytest.approx(0.54) and eff["stiffness_n_per_mm"] == 3.0
    assert eff["solref_time_s"] == 0.01


def test_the_contact_parameters_fill_the_model() -> None:
    p = {name: 1.0 for name in mp.PARAMS} | {"width_mm": 66.0, "mass_kg": 0.1, "mu_static": 0.9}
    shipped = mp.model_xml(p, 0.001)
    assert 'solref="0.005 1.0"' in shipped and "0.95 0.99 0.001 0.5 2.0" in shipped
    xml = mp.model_xml(p | {"solref_time_s": 0.01, "solref_damping": 0.7, "solimp_width_m": 0.002}, 0.001)
    assert 'solref="0.01 0.7"' in xml and "0.95 0.99 0.002 0.5 2.0" in xml


def test_a_setups_contact_changes_the_mujoco_trial() -> None:
    pytest.importorskip("mujoco", reason="mujoco is not installed (pip install 'nfgrip[mujoco]')")
    from nfgrip_cli.sim.rollout import Sim

    def squeeze(setup: SimSetup) -> float:
        sim = Sim(setup)
        sim.reset()
        for _ in range(20):
            res = sim.step(np.full(1, 5.0))
        return float(res.state.force_N[0])

    base = SimSetup(plant="mujoco", duration_s=0.5, liftoff_s=10.0)
    soft = SimSetup(plant="mujoco", duration_s=0.5, liftoff_s=10.0, contact=(("solref_time_s", 0.02),))
    assert squeeze(base) != squeeze(soft)
    with pytest.raises(Exception, match="unknown parameter 'bogus'"):
        Sim(SimSetup(plant="mujoco", contact=(("bogus", 1.0),)))


def test_the_summary_says_when_no_point_satisfies_every_constraint() -> None:
    import io

    from rich.console import Console

    from nfgrip_cli.report.calibration import print_calibration

    params = cal.MUJOCO_PARAMETERS[:1]
    points, slices = cal.design(params, [1.0], 3, pairs=False)
    ok = np.array([[True] * len(points), [False] * len(points)])
    c = cal.Calibration(params, cal.CONSTRAINTS[:2], np.array([1.0]), 3, points, ok, ok - 0.5, tuple(slices), 1)
    buf = io.StringIO()
    print_calibration(Console(file=buf, width=200), c)
    assert "no point of the sweeps satisfies every constraint" in buf.getvalue()
    assert "centre of the region where all hold" not in buf.getvalue()


def test_calibrate_on_mujoco_takes_the_mujoco_parameters(tmp_path: Path) -> None:
    pytest.importorskip("mujoco", reason="mujoco is not installed (pip install 'nfgrip[mujoco]')")
    from typer.testing import CliRunner

    from nfgrip_cli.cli import app

    out = tmp_path / "cal"
    args = ["calibrate", "--plant", "mujoco", "--quick", "--at", "solref_t=1", "--out", str(out)]
    res = CliRunner().invoke(app, args)
    assert res.exit_code == 2 and "solref_t must be within the swept range [0.002, 0.02]" in res.output
    res = CliRunner().invoke(app, ["calibrate", "--quick", "--at", "solref_t=0.01", "--out", str(out)])
    assert res.exit_code == 2 and "NAME one of mu_s" in res.output  # the nfgrip plant's table
    assert not out.exists()
