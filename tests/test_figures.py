"""The figures show what the claims are about: medians over the runs with a band, true or measured axes with
their units, faults and drops marked, the condition where controllers differ, traces past the drop, the
learning curves' intervals."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

pytest.importorskip("matplotlib")

from nfgrip_cli.build import network_from_spec, setup_from_scenario, training_config  # noqa: E402
from nfgrip_cli.experiments.grid import run_grid  # noqa: E402
from nfgrip_cli.repro.results import frozen_figure, pick_condition, wilson  # noqa: E402
from nfgrip_cli.resources import resolve  # noqa: E402
from nfgrip_cli.sim.controllers import NetworkController  # noqa: E402
from nfgrip_cli.sim.results import SimResult  # noqa: E402
from nfgrip_cli.specs import load_spec  # noqa: E402


def _start() -> object:
    return network_from_spec(load_spec(resolve("table-5.1-supervised", "rulebases")).spec)


def test_simulate_plot_draws_the_median_with_a_band_on_true_axes_with_the_fault_and_drops() -> None:
    from nfgrip_cli.report.plots import plot_results

    setup = setup_from_scenario(load_spec(resolve("sensor-failure", "scenarios")).spec)
    grid = run_grid({"sf": setup}, {"t51": NetworkController(_start(), "t51")}, [0, 1, 2], keep_traces=True)
    assert grid.traces is not None
    tr = grid.traces[("sf", "t51")]
    fig = plot_results([SimResult("t51", "sf", 0, grid.metrics[("sf", "t51")], tr)], {"sf": setup.faults})
    axes = fig.axes
    assert [ax.get_ylabel() for ax in axes] == [
        "(a) true slip distance (mm)",
        "(b) applied voltage (V)",
        "(c) true grip force (mN)",
        "(d) true arm acceleration (m/s²)",
    ]
    median = next(ln for ln in axes[0].get_lines() if ln.get_label() == "t51")
    assert np.allclose(median.get_ydata(), np.median(tr.slip_path_mm, axis=0))
    assert axes[0].collections, "the interquartile band"
    faults = [ln for ln in axes[1].get_lines() if list(ln.get_xdata()) == [5.5, 5.5]]
    assert faults, "the fault's start is a vertical line"
    drops = next(ln for ln in axes[0].get_lines() if str(ln.get_label()).startswith("drop"))
    assert len(drops.get_xdata()) == int(tr.dropped.sum()) == 3 and "(3 of 3)" in str(drops.get_label())
    assert "median of 3 runs" in axes[0].get_title()


def test_the_figure_condition_is_where_the_runs_differ_or_says_there_is_none() -> None:
    conds = ["standard", "heavy", "light"]
    slips = {
        "(i)": {"standard": np.zeros(4), "heavy": np.array([9.0, 9.2, 9.4, 9.1]), "light": np.zeros(4)},
        "(ii)": {"standard": np.zeros(4), "heavy": np.array([3.0, 2.0, 4.0, 3.5]), "light": np.zeros(4)},
    }
    i, why = pick_condition(conds, slips)
    assert i == 1 and "differ most (5.9 mm)" in why
    same = {k: {c: np.zeros(4) for c in conds} for k in slips}
    i, why = pick_condition(conds, same)
    assert i == 0 and why.startswith("no difference")


def test_wilson_interval() -> None:
    lo, hi = wilson(np.array([0, 4, 2]), 4)
    assert lo[0] == 0.0 and hi[0] == pytest.approx(0.4899, abs=1e-3)
    assert hi[1] == 1.0 and lo[1] == pytest.approx(0.5101, abs=1e-3)
    assert lo[2] == pytest.approx(0.1500, abs=1e-3) and hi[2] == pytest.approx(0.8500, abs=1e-3)


def test_figure_5_10_follows_the_scenarios_duration_past_the_drop() -> None:
    spec = load_spec(resolve("reinforcement-eligibility", "training"), expect="training").spec
    cfg, _, _ = training_config(spec)
    src = cfg.source
    assert src.scenario_s == 12.0 and src.setup.duration_s == 6.0  # the trial's interactions are shorter
    data = frozen_figure(_start(), src, [0, 1])
    (normal, _, _), (failed, _, _) = data.curves
    assert failed["t_s"][-1] > 11.9 and failed["slip_path_mm"].shape[0] == 2
    label, drops, of = data.failures[1]
    assert of == 2 and np.isfinite(drops).all() and (drops > 6.0).all()  # past the interaction's 6 s
    longer = dataclasses.replace(src, scenario_s=12.0)
    assert frozen_figure(_start(), longer, [0]).curves[0][0]["t_s"][-1] > 11.9


def test_the_trace_recorder_keeps_every_learner_and_its_failures() -> None:
    from nfgrip_cli.experiments import compare as cmp
    from nfgrip_cli.learn.online.params import GaricParams

    spec = load_spec(resolve("reinforcement-eligibility", "training"), expect="training").spec
    cfg, _, _ = training_config(spec)
    schedule = cfg.source.schedule()
    rec = cmp.TraceRecorder(schedule(0).control_period_s)
    cmp.garic_trainer(GaricParams())(cfg.init, schedule, 2, [0, 1, 2], rec)
    first = rec.interactions[1]
    T = len(first["t_s"])
    assert all(first[k].shape == (3, T) for k in ("slip_mm_s", "force_mn", "voltage_v", "failed"))
    assert set(np.unique(first["failed"])) <= {0.0, 1.0}
