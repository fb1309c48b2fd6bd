"""``nfgrip sweep`` and the ``kind: sweep`` file: plan, CSV, executors, heat maps, errors with file:line."""

from __future__ import annotations

import csv
import dataclasses
import importlib.util
import io
from pathlib import Path

import pytest

from nfgrip_cli.build import network_from_spec, setup_from_scenario, sweep_plan
from nfgrip_cli.errors import SpecError
from nfgrip_cli.experiments.grid import local_pool, run_grid
from nfgrip_cli.experiments.sweep import balanced_chunk, run_sweep
from nfgrip_cli.report.sweep import sweep_csv
from nfgrip_cli.resources import resolve
from nfgrip_cli.sim.controllers import NetworkController
from nfgrip_cli.sim.results import flat, run_dict, run_keys
from nfgrip_cli.specs import load_spec
from tests.test_cli import assert_user_error, run

REPO = Path(__file__).resolve().parent.parent
PNG = b"\x89PNG\r\n\x1a\n"

SCENARIO = """\
kind: scenario
name: short-noisy
duration_s: 4.0
disturbances:
  pulses: [{start_s: 2.0, width_s: 0.002, force_n: 10.0}]
  acceleration: {ramp_s: 0.1, blocks: [{start_s: 2.8, end_s: 3.6, value_m_s2: 10.0}]}
faults: [{sensor: force, kind: noise, value: 20.0}]
"""

SWEEP = """\
kind: sweep
name: small
scenario: short.yaml
controllers: [table-5.1-supervised, table-5.2]
parameters:
  - path: object.mass_kg
    values: [0.08, 0.12]
  - path: faults[0].value
    values: {from: 5, to: 45, steps: 3}
seed: 3
seeds: 2
metrics: [outcome, held, slip_total_mm, slip_phase_mm, time_in_state_s.OK, dropped_at_s]
"""


@pytest.fixture()
def small(tmp_path: Path) -> Path:
    (tmp_path / "short.yaml").write_text(SCENARIO)
    path = tmp_path / "small.yaml"
    path.write_text(SWEEP)
    return path


def rows(text: str) -> list[dict[str, str]]:
    return list(csv.DictReader(io.StringIO(text)))


def test_run_keys_are_the_keys_of_run_dict() -> None:
    setup = setup_from_scenario(load_spec(resolve("standard", "scenarios")).spec)
    net = network_from_spec(load_spec(resolve("table-5.1-supervised", "rulebases")).spec)
    m = run_grid({"s": setup}, {"c": NetworkController(net)}, [0]).metrics[("s", "c")]
    assert list(flat(run_dict(m, 0))) == run_keys(tuple(m.phase_slip_mm))


def test_csv_columns_rows_and_values(small: Path, tmp_path: Path) -> None:
    out = tmp_path / "runs.csv"
    result = run("sweep", small, "--out", out, "--jobs", "1")
    assert result.exit_code == 0, result.stderr
    assert "small: 24 runs (6 setups x 2 controllers x 2 seeds)" in result.stderr
    text = out.read_text()
    header = text.splitlines()[0].split(",")
    assert header == [
        "object.mass_kg", "faults[0].value", "controller", "seed", "outcome", "held", "slip_total_mm",
        "slip_phase_mm.pulse_1", "slip_phase_mm.acceleration", "time_in_state_s.OK", "dropped_at_s",
    ]  # fmt: skip
    got = rows(text)
    assert len(got) == 2 * 3 * 2 * 2
    # product order (first parameter slowest), then controllers in file order, then seeds
    keys = [(r["object.mass_kg"], r["faults[0].value"], r["controller"], r["seed"]) for r in got]
    expected = [
        (m, f, c, s)
        for m in ("0.08", "0.12")
        for f in ("5.0", "25.0", "45.0")
        for c in ("table-5.1-supervised", "table-5.2")
        for s in ("3", "4")
    ]
    assert keys == expected
    assert {r["held"] for r in got} <= {"true", "false"}
    # each row is the run of the base scenario with the values set on the setup directly
    base = setup_from_scenario(load_spec(small.parent / "short.yaml").spec)
    net = network_from_spec(load_spec(resolve("table-5.2", "rulebases")).spec)
    setup = dataclasses.replace(
        base,
        obj=dataclasses.replace(base.obj, mass_kg=0.12),
        faults=(dataclasses.replace(base.faults[0], value=25.0),),
    )
    m = run_grid({"s": setup}, {"c": NetworkController(net)}, [4]).metrics[("s", "c")]
    want = flat(run_dict(m, 0))
    row = got[expected.index(("0.12", "25.0", "table-5.2", "4"))]
    assert float(row["slip_total_mm"]) == want["slip_total_mm"]
    assert float(row["time_in_state_s.OK"]) == want["time_in_state_s.OK"]
    assert row["outcome"] == want["outcome"]
    # the seeds matter (sensor noise), so the two seeds of a cell differ somewhere
    assert any(got[i]["slip_total_mm"] != got[i + 1]["slip_total_mm"] for i in range(0, len(got), 2))


@pytest.mark.slow
def test_same_numbers_on_every_executor_and_chunk(small: Path) -> None:
    plan, _ = sweep_plan(load_spec(small, expect="sweep"))
    ref = sweep_csv(run_sweep(plan))
    assert sweep_csv(run_sweep(plan, chunk=5)) == ref
    with local_pool(2) as pool:
        assert sweep_csv(run_sweep(plan, executor=pool, chunk=balanced_chunk(plan.n_runs, 2))) == ref


@pytest.mark.slow
def test_same_file_and_seed_give_the_same_bytes(small: Path, tmp_path: Path) -> None:
    a, b = tmp_path / "a.csv", tmp_path / "b.csv"
    assert run("sweep", small, "--out", a).exit_code == 0
    assert run("sweep", small, "--out", b, "--jobs", "1").exit_code == 0
    assert a.read_bytes() == b.read_bytes()
    other = run("sweep", small, "--seed", "10", "--seeds", "1", "--jobs", "1")
    assert other.exit_code == 0, other.stderr
    assert {r["seed"] for r in rows(other.stdout)} == {"10"}


@pytest.mark.slow
@pytest.mark.skipif(importlib.util.find_spec("ray") is None, reason="ray is not installed (pip install 'nfgrip[ray]')")
def test_ray_gives_the_same_csv_byte_for_byte(small: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.delenv("RAY_ADDRESS", raising=False)
    local, remote = tmp_path / "local.csv", tmp_path / "ray.csv"
    assert run("sweep", small, "--out", local, "--executor", "local", "--jobs", "2").exit_code == 0
    result = run("sweep", small, "--out", remote, "--executor", "ray", "--jobs", "2")
    assert result.exit_code == 0, result.stderr
    assert "on ray" in result.stderr
    assert remote.read_bytes() == local.read_bytes()


@pytest.mark.slow
def test_heat_maps_one_per_numeric_metric(small: Path, tmp_path: Path) -> None:
    pytest.importorskip("matplotlib")
    import matplotlib.image

    plots = tmp_path / "plots"
    result = run("sweep", small, "--out", tmp_path / "r.csv", "--plot", plots, "--jobs", "1")
    assert result.exit_code == 0, result.stderr
    names = sorted(p.name for p in plots.iterdir())
    assert names == sorted(
        f"{m}.png"
        for m in ("held", "slip_total_mm", "slip_phase_mm.pulse_1", "slip_phase_mm.acceleration",
                  "time_in_state_s.OK", "dropped_at_s")
    )  # fmt: skip
    for p in plots.iterdir():
        assert p.read_bytes().startswith(PNG)
        img = matplotlib.image.imread(p)
        assert img.shape[0] > 200 and img.shape[1] > 300


def test_one_parameter_plots_curves_three_are_refused(tmp_path: Path) -> None:
    pytest.importorskip("matplotlib")
    one = tmp_path / "one.yaml"
    one.write_text(
        "kind: sweep\nname: one\nscenario: hold\ncontrollers: [table-5.1-supervised]\n"
        "parameters: [{path: object.mass_kg, values: [0.1, 0.2]}]\nmetrics: [peak_force_mn]\n"
    )
    result = run("sweep", one, "--plot", tmp_path / "p", "--plot-format", "svg", "--jobs", "1")
    assert result.exit_code == 0, result.stderr
    assert (tmp_path / "p" / "peak_force_mn.svg").read_text().lstrip().startswith("<?xml")
    three = tmp_path / "three.yaml"
    three.write_text(
        "kind: sweep\nname: three\nscenario: hold\ncontrollers: [table-5.1-supervised]\n"
        "parameters: [{path: object.mass_kg, values: [0.1]}, {path: object.mu_static, values: [0.95]},"
        " {path: gripper.tau_s, values: [0.03]}]\nmetrics: [held]\n"
    )
    out = tmp_path / "three.csv"
    assert_user_error(run("sweep", three, "--out", out, "--plot", tmp_path / "q"), "varies 3 parameters")
    assert not out.exists() and not (tmp_path / "q").exists()


@pytest.mark.slow
def test_shipped_sweep_runs_by_name(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.chdir(tmp_path)
    result = run("sweep", "friction-mass", "--seeds", "1", "--jobs", "1")
    assert result.exit_code == 0, result.stderr
    got = rows(result.stdout)
    assert len(got) == 5 * 5 * 2
    cell = [r for r in got if r["object.mu_kinetic"] == "0.86" and r["object.mass_kg"] == "0.1"]
    assert [r["held"] for r in cell] == ["true", "true"]  # the standard pattern's own point holds


def bad_sweep(tmp_path: Path, body: str) -> Path:
    p = tmp_path / "bad.yaml"
    p.write_text("kind: sweep\nname: bad\ncontrollers: [table-5.1-supervised]\n" + body)
    return p


@pytest.mark.parametrize(
    ("body", "where", "message"),
    [
        ("parameters: [{path: 'faults[0].value', values: [1]}]\nmetrics: [held]\n", ":4: parameters[0].path:",
         "has 0 entries in faults: no [0]"),
        ("parameters:\n  - path: object.mass_kg\n    values: [0.1, -1]\nmetrics: [held]\n",
         ":6: parameters[0].values[1]:", "object.mass_kg = -1: Input should be greater than 0"),
        ("parameters: [{path: object.mu_static, values: [0.5, 0.6]}]\nmetrics: [held]\n", ":4: parameters:",
         "object.mu_static=0.5: kinetic friction must not exceed static friction"),
        ("parameters: [{path: sensors.slip_mode, values: [1]}]\nmetrics: [held]\n", ":4: parameters[0].path:",
         "not a numeric parameter"),
        ("parameters: [{path: object.mass_kg, values: [0.1]}]\nmetrics: [held, slip_phase_mm.pulse_3]\n",
         ":5: metrics[1]:", "the scenario has no slip phase 'pulse_3'"),
        ("scenario: nosuch\nparameters: [{path: object.mass_kg, values: [0.1]}]\nmetrics: [held]\n",
         ":4: scenario:", "no shipped scenario of that name"),
        ("parameters: [{path: object.mass_kg, values: [0.1]}]\nmetrics: [time_in_state_s, time_in_state_s.OK]\n",
         ":5: metrics[1]:", "already collected"),
    ],
)  # fmt: skip
def test_bad_sweep_exit_2_with_file_line_and_field(tmp_path: Path, body: str, where: str, message: str) -> None:
    p = bad_sweep(tmp_path, body)
    out = tmp_path / "out.csv"
    assert_user_error(run("sweep", p, "--out", out), f"{p}{where}", message)
    assert not out.exists()


def test_not_a_voltage_controller_is_named(tmp_path: Path) -> None:
    p = tmp_path / "bad.yaml"
    p.write_text(
        "kind: sweep\nname: bad\ncontrollers:\n  - table-5.1-supervised\n  - table-5.6\n"
        "parameters: [{path: object.mass_kg, values: [0.1]}]\nmetrics: [held]\n"
    )
    assert_user_error(run("sweep", p), f"{p}:5: controllers[1]:", "cannot be used as a voltage controller")


def test_bad_options(small: Path, tmp_path: Path) -> None:
    assert_user_error(run("sweep", small, "--executor", "dask"), "--executor 'dask'")
    assert_user_error(run("sweep", small, "--plot-format", "jpg"), "--plot-format 'jpg'")
    assert_user_error(run("sweep", small, "--out", tmp_path / "no" / "x.csv"), "does not exist")
    assert_user_error(run("sweep", small, "--out", small), "refusing to overwrite an input file")
    assert_user_error(run("sweep", tmp_path / "nosuch.yaml"), "no such file")
    assert_user_error(run("sweep", REPO / "scenarios" / "standard.yaml"), "expected a sweep file")


def test_plan_errors_are_spec_errors_with_lines(tmp_path: Path) -> None:
    p = bad_sweep(tmp_path, "parameters: [{path: 'pulses[5].width_s', values: [0.001]}]\nmetrics: [held]\n")
    with pytest.raises(SpecError) as info:
        sweep_plan(load_spec(p, expect="sweep"))
    assert [(q.loc, q.line) for q in info.value.problems] == [("parameters[0].path", 4)]


def test_numeric_core_imports_neither_ray_nor_matplotlib() -> None:
    import subprocess
    import sys

    code = (
        "import sys; import nfgrip_cli.experiments.sweep, nfgrip_cli.experiments.grid, nfgrip_cli.fuzzy, "
        "nfgrip_cli.plant, nfgrip_cli.learn; "
        "bad = [m for m in ('pydantic', 'yaml', 'rich', 'typer', 'ray', 'matplotlib') if m in sys.modules]; "
        "print(bad); sys.exit(1 if bad else 0)"
    )
    done = subprocess.run([sys.executable, "-c", code], cwd=REPO, capture_output=True, text=True)
    assert done.returncode == 0, done.stdout + done.stderr


def test_validate_summarises_a_sweep() -> None:
    result = run("validate", REPO / "sweeps" / "friction-mass.yaml")
    assert result.exit_code == 0, result.stderr
    assert "runs: 50 (25 setups x 2 controllers x 1 seeds)" in result.stdout
    assert "controllers: table-5.1-supervised, table-5.2" in result.stdout


# --------------------------------------------------------------------------- strict numbers
@pytest.mark.parametrize(
    ("body", "where", "message"),
    [
        ("parameters: [{path: object.mass_kg, values: [true, 0.1]}]\nmetrics: [held]\n",
         ":4: parameters[0].values[0]:", "valid number (got True)"),
        ("parameters: [{path: object.mass_kg, values: [0.05, '0.1']}]\nmetrics: [held]\n",
         ":4: parameters[0].values[1]:", "valid number (got '0.1')"),
        ("parameters:\n  - path: object.mass_kg\n    values: {from: '0.05', to: 0.1, steps: 2}\nmetrics: [held]\n",
         ":6: parameters[0].values.from:", "valid number"),
        ("parameters:\n  - path: object.mass_kg\n    values: {from: 0.05, to: true, steps: 2}\nmetrics: [held]\n",
         ":6: parameters[0].values.to:", "valid number"),
        ("parameters:\n  - path: object.mass_kg\n    values: {from: 0.05, to: 0.1, steps: 2.0}\nmetrics: [held]\n",
         ":6: parameters[0].values.steps:", "valid integer"),
        ("parameters: [{path: object.mass_kg, values: [0.1]}]\nseed: '3'\nmetrics: [held]\n",
         ":5: seed:", "valid integer (got '3')"),
        ("parameters: [{path: object.mass_kg, values: [0.1]}]\nseeds: true\nmetrics: [held]\n",
         ":5: seeds:", "valid integer (got True)"),
        ("parameters: [{path: object.mass_kg, values: [0.1, .inf]}]\nmetrics: [held]\n",
         ":4: parameters[0].values[1]:", "finite number"),
    ],
)  # fmt: skip
def test_numbers_in_a_sweep_file_are_strict(tmp_path: Path, body: str, where: str, message: str) -> None:
    p = bad_sweep(tmp_path, body)
    out = tmp_path / "out.csv"
    assert_user_error(run("validate", p), f"{p}{where}", message)
    assert_user_error(run("sweep", p, "--jobs", "1", "--out", out), f"{p}{where}", message)
    assert not out.exists()


# --------------------------------------------------------------------------- --jobs
@pytest.mark.parametrize(
    "args",
    [
        ["sweep", "friction-mass", "--jobs", "9"],
        ["sweep", "friction-mass", "--executor", "ray", "--jobs", "128"],
        ["calibrate", "--jobs", "9"],
        ["reproduce", "table-5.2", "--jobs", "100000"],
    ],
)
def test_jobs_are_at_most_four_per_core(args: list[str], tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    import os

    monkeypatch.setattr(os, "cpu_count", lambda: 2)
    monkeypatch.chdir(tmp_path)
    r = run(*args)
    assert_user_error(r, f"--jobs {int(args[-1]):,}: at most 8 worker processes (4 per core; this machine has 2 cores)")
    assert list(tmp_path.iterdir()) == []  # before any work: nothing written
