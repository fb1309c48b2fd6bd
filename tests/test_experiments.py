"""The experiments layer: a grid as one vectorised batch equals its runs made one by one, on any executor."""

from __future__ import annotations

import dataclasses
import pickle

import numpy as np
import pytest

from nfgrip_cli.build import network_from_spec, setup_from_scenario
from nfgrip_cli.experiments.grid import GroupedController, local_pool, noise_generator, run_grid
from nfgrip_cli.plant import Fault
from nfgrip_cli.resources import resolve
from nfgrip_cli.sim import SimSetup, Trace, compute_metrics, rollout
from nfgrip_cli.sim.controllers import LimiterController, NetworkController
from nfgrip_cli.sim.metrics import Metrics
from nfgrip_cli.specs import load_spec


def net(name: str):  # type: ignore[no-untyped-def]
    return network_from_spec(load_spec(resolve(name, "rulebases"), expect="rulebase").spec)


def scenario(name: str) -> SimSetup:
    return setup_from_scenario(load_spec(resolve(name, "scenarios"), expect="scenario").spec)


BASE = dataclasses.replace(scenario("standard"), duration_s=7.0)
SETUPS = {
    "light": BASE,
    "heavy-noisy": dataclasses.replace(
        BASE,
        obj=dataclasses.replace(BASE.obj, mass_kg=0.16),
        faults=(Fault("force", "noise", 30.0, 2.0), Fault("slip", "noise", 1.5, 2.5, 4.0)),
    ),
    "fault": dataclasses.replace(
        BASE, seed=7, liftoff_s=0.8, faults=(Fault("force", "gain", 2.0, 4.0), Fault("slip", "noise", 2.0, 3.0))
    ),
}
CONTROLLERS = {
    "5.1": NetworkController(net("table-5.1-supervised"), "table-5.1-supervised"),
    "5.2": NetworkController(net("table-5.2"), "table-5.2"),
}
SEEDS = (0, 1, 5, 9)


def assert_metrics_equal(a: Metrics, b: Metrics) -> None:
    for f in dataclasses.fields(Metrics):
        x, y = getattr(a, f.name), getattr(b, f.name)
        if isinstance(x, dict):
            assert x.keys() == y.keys()
            for k in x:
                np.testing.assert_array_equal(x[k], y[k], err_msg=f"{f.name}.{k}")
        else:
            np.testing.assert_array_equal(x, y, err_msg=f.name)


def assert_traces_equal(a: Trace, b: Trace) -> None:
    for f in dataclasses.fields(Trace):
        np.testing.assert_array_equal(getattr(a, f.name), getattr(b, f.name), err_msg=f.name)


@pytest.fixture(scope="module")
def grid():  # type: ignore[no-untyped-def]
    return run_grid(SETUPS, CONTROLLERS, SEEDS, keep_traces=True, chunk=24)  # 24 runs: one batch


def test_a_grid_in_one_batch_equals_every_run_made_alone(grid) -> None:  # type: ignore[no-untyped-def]
    assert set(grid.metrics) == {(s, c) for s in SETUPS for c in CONTROLLERS}
    outcomes = set()
    for s_name, setup in SETUPS.items():
        for c_name, ctrl in CONTROLLERS.items():
            for seed in SEEDS:
                alone = rollout(setup, ctrl, rng=noise_generator(seed, setup))  # B = 1: the scalar backend
                m, tr = grid.run(s_name, c_name, seed)
                assert tr is not None
                assert_traces_equal(tr, alone)
                assert_metrics_equal(m, compute_metrics(alone, setup))
                outcomes.add(str(m.outcome[0]))
    # the grid is not trivial: the seeds matter where there is noise, and outcomes differ
    noisy = grid.metrics[("heavy-noisy", "5.1")].slip_total_mm
    assert len(set(noisy.tolist())) > 1
    assert len(outcomes) > 1


@pytest.mark.slow
def test_the_process_pool_and_other_chunk_sizes_give_the_same_numbers(grid) -> None:  # type: ignore[no-untyped-def]
    with local_pool(2) as pool:
        pooled = run_grid(SETUPS, CONTROLLERS, SEEDS, executor=pool, chunk=5)
    small = run_grid(SETUPS, CONTROLLERS, SEEDS, chunk=1)
    for key, m in grid.metrics.items():
        assert_metrics_equal(pooled.metrics[key], m)
        assert_metrics_equal(small.metrics[key], m)
    assert pooled.traces is None


def test_grid_rejects_empty_and_repeated_seeds() -> None:
    from nfgrip_cli.errors import InputError

    with pytest.raises(InputError):
        run_grid(SETUPS, CONTROLLERS, ())
    with pytest.raises(InputError, match="distinct"):
        run_grid(SETUPS, CONTROLLERS, (1, 1))


def test_every_controller_kind_and_a_setup_pickle() -> None:
    limiter = LimiterController(CONTROLLERS["5.1"], net("table-5.6"), "table-5.6")
    grouped = GroupedController((CONTROLLERS["5.1"], limiter), ((0,), (1,)))
    signals = {
        "slip": np.array([3.0, 12.5]),
        "force": np.array([800.0, 1900.0]),
        "acceleration": np.array([0.0, 4.0]),
        "voltage": np.array([0.0, 1.0]),
        "desired_acceleration": np.array([0.0, 8.0]),
    }
    for obj in (*CONTROLLERS.values(), limiter, grouped):
        back = pickle.loads(pickle.dumps(obj))
        a, b = obj(signals), back(signals)
        va = getattr(a, "voltage_v", a)
        vb = getattr(b, "voltage_v", b)
        np.testing.assert_array_equal(va, vb)
    for setup in SETUPS.values():
        assert pickle.loads(pickle.dumps(setup)) == setup


def test_the_hierarchy_and_the_limiter_run_in_closed_loop_exactly_in_a_batch() -> None:
    from nfgrip_cli.fuzzy.hierarchy import Hierarchy

    hier = NetworkController(Hierarchy(net("table-5.4"), net("table-5.5"), (-5.0, 5.0)), "hierarchy")
    lim = LimiterController(hier, net("table-5.6"), "table-5.6")
    setups = {"std": BASE, "heavy": SETUPS["heavy-noisy"]}
    g = run_grid(setups, {"h": hier, "lim": lim}, (0, 3), keep_traces=True)
    for s_name, setup in setups.items():
        for c_name, ctrl in (("h", hier), ("lim", lim)):
            for seed in (0, 3):
                alone = rollout(setup, ctrl, rng=noise_generator(seed, setup))
                _, tr = g.run(s_name, c_name, seed)
                assert tr is not None
                assert_traces_equal(tr, alone)
    # the limiter limits: |a| <= |a_d| everywhere, and strictly less somewhere in the acceleration blocks
    tr = g.traces[("std", "lim")]  # type: ignore[index]
    assert np.all(np.abs(tr.accel_m_s2) <= np.abs(tr.accel_desired_m_s2) + 1e-12)
    assert np.any(np.abs(tr.accel_m_s2) < np.abs(tr.accel_desired_m_s2) - 0.5)
    plain = g.traces[("std", "h")]  # type: ignore[index]
    np.testing.assert_array_equal(plain.accel_m_s2, plain.accel_desired_m_s2)


@pytest.mark.slow
@pytest.mark.parametrize(
    "name", ["table-5.1-supervised", "table-5.1-hybrid", "table-5.2", "table-5.3", "table-5.6", "table-5.5"]
)
def test_the_batched_controller_path_is_the_scalar_path_bit_for_bit(name: str) -> None:
    from nfgrip_cli.sim.controllers import exact_forward

    model = net(name)
    rng = np.random.default_rng(sum(map(ord, name)))
    cols = []
    for p in model.inputs:
        x = rng.uniform(p.lo - 0.1 * (p.hi - p.lo), p.hi + 0.1 * (p.hi - p.lo), 3000)
        x[::3] = np.round(x[::3] * 2) / 2  # sensor-like quantised values, set peaks among them
        x[::11] = p.lo
        cols.append(x)
    X = np.stack(cols, axis=1)
    scalar = np.array([model.evaluate(*row) for row in X.tolist()])
    for B in (1, 7, 3000):
        got = np.concatenate([exact_forward(model, X[i : i + B]) for i in range(0, len(X), B)])
        assert np.array_equal(got, scalar) and np.array_equal(np.signbit(got), np.signbit(scalar))
