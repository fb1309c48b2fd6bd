"""Calibration (nfgrip_cli.experiments.calibration, ``nfgrip calibrate``): the chapter's qualitative constraints
over the plant's free parameters, and the shipped defaults inside every constraint's region."""

from __future__ import annotations

import csv
import dataclasses
from pathlib import Path

import numpy as np
import pytest
from test_cli import make_runner

from nfgrip_cli.build import network_from_spec, setup_from_scenario
from nfgrip_cli.cli import app
from nfgrip_cli.errors import InputError
from nfgrip_cli.experiments import calibration as C
from nfgrip_cli.resources import resolve
from nfgrip_cli.sim.controllers import NetworkController
from nfgrip_cli.specs import load_spec

runner = make_runner()


@pytest.fixture(scope="module")
def quick(tmp_path_factory: pytest.TempPathFactory) -> tuple[str, list[dict[str, str]], Path]:
    out = tmp_path_factory.mktemp("cal")
    res = runner.invoke(app, ["calibrate", "--quick", "--out", str(out)])
    assert res.exit_code == 0, res.stderr
    with open(out / "margins.csv", newline="") as fh:
        rows = list(csv.DictReader(fh))
    return res.stdout, rows, out


def by(rows: list[dict[str, str]], constraint: str, parameter: str) -> dict[str, str]:
    (row,) = [r for r in rows if r["constraint"] == constraint and r["parameter"] == parameter]
    return row


Quick = tuple[str, list[dict[str, str]], Path]


@pytest.mark.slow
def test_quick_run_reports_every_constraint_along_every_parameter(quick: Quick) -> None:
    stdout, rows, out = quick
    names = [c.name for c in C.CONSTRAINTS] + ["all"]
    assert [r["constraint"] for r in rows] == [n for n in names for _ in C.PARAMETERS]
    assert [r["parameter"] for r in rows] == [p.name for _ in names for p in C.PARAMETERS]
    for c in C.CONSTRAINTS:
        assert c.name in stdout and c.rule[:30] in stdout
    assert not (out / "region.png").exists()  # --quick draws no figure (no pair grids)
    # three levels plus the shipped value on every sweep
    assert all(len(r["levels_ok"]) in (3, 4) for r in rows)


def test_the_shipped_point_satisfies_every_constraint(quick: Quick) -> None:
    """Fails when a change moves the defaults (plant, standard.yaml) out of the calibrated region."""
    _, rows, _ = quick
    for r in rows:
        assert r["holds_at_shipped"] == "True", r
        assert float(r["constraint_margin"]) > 0, r
        assert float(r["parameter_margin_fraction"]) > 0, r
        lo, hi, centre = float(r["holds_from"]), float(r["holds_to"]), float(r["shipped"])
        assert lo < centre < hi, r


def test_documented_structure_of_the_region(quick: Quick) -> None:
    _, rows, _ = quick
    # too little friction cannot hold the 210 g can (hold force ~1.6 N): the cans fail at mu_s 0.45
    assert by(rows, "cans", "mu_s")["levels_ok"][0] == "."
    # slip under acceleration needs enough acceleration (5 m/s^2: none) and too much drops the object
    accel = by(rows, "accel-slip", "accel")["levels_ok"]
    assert accel[0] == "." and accel[-1] == "." and "#" in accel
    # the +10/-10 N slips are of the same order only with high kinetic friction: fails at mu_k/mu_s 0.7
    assert by(rows, "pulse-symmetry", "mu_k/mu_s")["levels_ok"][0] == "."
    # the pulse width and the acceleration magnitude do not touch the Section 5.5 experiments
    for c in ("cans", "fault-drop", "operator"):
        for p in ("pulse width", "accel"):
            assert set(by(rows, c, p)["levels_ok"]) == {"#"}


def test_bad_input_exits_2_and_writes_nothing(tmp_path: Path) -> None:
    for args, msg in (
        (["--levels", "2"], "--levels 2"),
        (["--jobs", "-1"], "--jobs -1"),
        (["--at", "friction=0.5"], "NAME=VALUE"),
        (["--at", "mu_s=abc"], "not a number"),
        (["--at", "mu_s=5"], "swept range"),
    ):
        res = runner.invoke(app, ["calibrate", "--out", str(tmp_path / "o"), *args])
        assert res.exit_code == 2, (args, res.stdout)
        assert msg in res.stderr
    assert not (tmp_path / "o").exists()
    (tmp_path / "file").write_text("x")
    res = runner.invoke(app, ["calibrate", "--quick", "--out", str(tmp_path / "file")])
    assert res.exit_code == 2 and "not a folder" in res.stderr


def test_design_sweeps_and_pair_grids() -> None:
    params = C.PARAMETERS[:3]
    centre = [0.9, 0.95, 3.5]
    pts, slices = C.design(params, centre, 5)
    sweeps = [s for s in slices if s.j is None]
    grids = [s for s in slices if s.j is not None]
    assert len(sweeps) == 3 and len(grids) == 3
    assert all(s.index.shape == (6,) for s in sweeps)  # 5 levels + the centre
    assert all(s.index.shape == (5, 5) for s in grids)
    assert len(np.unique(pts, axis=0)) == len(pts)  # every point once
    assert np.any(np.all(pts == np.asarray(centre), axis=1))
    for s in grids:  # the other parameters sit at the centre
        other = ({0, 1, 2} - {s.i, s.j}).pop()
        assert np.all(pts[s.index.ravel(), other] == centre[other])
    np.testing.assert_allclose(C.PARAMETERS[2].values(3), [1.5, np.sqrt(1.5 * 12.0), 12.0])  # log scale
    with pytest.raises(Exception, match="levels"):
        C.design(params, centre, 2)


def test_apply_point_changes_only_what_it_names() -> None:
    std = setup_from_scenario(load_spec(resolve("standard", "scenarios")).spec)
    can = setup_from_scenario(load_spec(resolve("can-125g", "scenarios")).spec)
    point = [0.8, 0.9, 6.0, 0.05, 2.0, 0.004, 12.0]
    s = C.apply_point(std, C.PARAMETERS, point, pattern=True)
    assert (s.obj.mu_static, s.obj.mu_kinetic) == (0.8, pytest.approx(0.72))
    assert (s.gripper.kv_mm_s_per_volt, s.gripper.tau_s, s.gripper.stiffness_n_per_mm) == (6.0, 0.05, 2.0)
    assert all(p.width_s == 0.004 for p in s.pulses) and [p.force_N for p in s.pulses] == [10.0, -10.0]
    assert {abs(a) for _, a in s.accel_points} == {0.0, 12.0}
    np.testing.assert_allclose(C.point_of(s, C.PARAMETERS), point)
    c = C.apply_point(can, C.PARAMETERS, point, pattern=False)
    assert c.pulses == can.pulses and c.accel_points == can.accel_points and c.obj.mass_kg == can.obj.mass_kg


@pytest.mark.slow
def test_region_figure_has_one_panel_per_pair() -> None:
    pytest.importorskip("matplotlib")
    from nfgrip_cli.report.calibration import plot_region
    from nfgrip_cli.report.plots import figure_bytes

    names = (*C.TABLE_51, C.TABLE_52)
    ctrls = {n: NetworkController(network_from_spec(load_spec(resolve(n, "rulebases")).spec), n) for n in names}
    scen = {s: setup_from_scenario(load_spec(resolve(s, "scenarios")).spec) for s in C.SCENARIOS}
    params = C.PARAMETERS[5:]  # pulse width and acceleration: the cheap pair
    cal = C.calibrate(scen, ctrls, params=params, levels=3)
    assert cal.ok.shape == (len(C.CONSTRAINTS), len(cal.points)) == cal.margin.shape
    fig = plot_region(cal)
    drawn = [ax for ax in fig.axes if ax.axison]
    assert len(drawn) == 1 and drawn[0].get_xlabel().startswith("pulse width")
    assert figure_bytes(fig).startswith(b"\x89PNG")
    sweeps_only = dataclasses.replace(cal, slices=tuple(s for s in cal.slices if s.j is None))
    with pytest.raises(InputError, match="pair grids"):
        plot_region(sweeps_only)
