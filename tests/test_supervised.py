"""Supervised learning of the rule confidences (delta rule with momentum) and the confidence projections."""

from __future__ import annotations

import dataclasses
import time
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from nfgrip_cli.build import network_from_spec
from nfgrip_cli.errors import InputError
from nfgrip_cli.fuzzy import FuzzyNetwork, Partition
from nfgrip_cli.learn import (
    SupervisedParams,
    error_gradient,
    from_scratch,
    project,
    project_simplex,
    supervised,
    train_supervised,
)
from nfgrip_cli.specs import load_spec

ROOT = Path(__file__).resolve().parents[1]
TABLE_51 = ROOT / "rulebases" / "table-5.1-supervised.yaml"


# ---------------------------------------------------------------- helpers
def small_net(rng: np.random.Generator, areas: bool = True, uncovered: bool = True) -> FuzzyNetwork:
    """3 x 2 cells, 4 output sets with random centres (and areas), a random mask."""
    parts = (Partition.even("a", 0.0, 10.0, ("Z", "M", "L")), Partition.even("b", -1.0, 1.0, ("N", "P")))
    P, K = 6, 4
    mask = rng.random((P, K)) < 0.6
    mask[np.arange(P), rng.integers(0, K, P)] = True
    if uncovered:
        mask[4] = False  # one uncovered cell: its samples may fire nothing covered
    weights = np.where(mask, rng.uniform(0.05, 1.0, (P, K)), 0.0)
    centres = np.sort(rng.uniform(-1.0, 5.0, K))
    a = rng.uniform(0.5, 2.0, K) if areas else np.ones(K)
    return FuzzyNetwork(parts, "v", ("A", "B", "C", "D"), centres, a, weights, mask)


def small_data(rng: np.random.Generator, n: int = 40) -> tuple[np.ndarray, np.ndarray]:
    X = np.stack([rng.uniform(-1.0, 11.0, n), rng.uniform(-1.2, 1.2, n)], axis=1)
    return X, rng.uniform(-1.0, 5.0, n)


def repeated_data(rng: np.random.Generator, n: int = 200, points: int = 12) -> tuple[np.ndarray, np.ndarray]:
    """``n`` rows drawn from ``points`` distinct inputs (some beyond the ranges, where inputs that differ fire
    the same), with targets that differ: many rows share a firing row, as the hybrid's windows do."""
    pool, _ = small_data(rng, points)
    X = pool[rng.integers(0, points, n)]
    beyond = rng.random(n) < 0.2
    X[beyond, 0] = rng.uniform(10.0, 12.0, int(beyond.sum()))  # all fire the last set of input a
    return X, rng.uniform(-1.0, 5.0, n)


def half_mse(net: FuzzyNetwork, X: np.ndarray, y: np.ndarray) -> float:
    return float(np.mean((y - net.forward(X)) ** 2) / 2.0)


def table51() -> FuzzyNetwork:
    return network_from_spec(load_spec(TABLE_51).spec)


def teacher_dataset(teacher: FuzzyNetwork, rng: np.random.Generator, n: int = 4500, sigma: float = 0.3):
    """Slip 0-80 mm/s (60 % exponential, scale 8 mm/s: denser near 0), force 0-2500 mN, noise sigma V."""
    k = int(0.6 * n)
    slip = np.concatenate([np.minimum(rng.exponential(8.0, k), 80.0), rng.uniform(0.0, 80.0, n - k)])
    X = np.stack([slip, rng.uniform(0.0, 2500.0, n)], axis=1)
    return X, teacher.forward(X) + rng.normal(0.0, sigma, n)


def one_hot_teacher(rng: np.random.Generator, two_listed: bool):
    """A Table 5.1-shaped network whose every cell has one consequent with confidence 1."""
    base = table51()
    P, K = base.weights.shape
    known = rng.integers(0, K, P)
    W = np.zeros((P, K))
    W[np.arange(P), known] = 1.0
    if two_listed:  # each rule lists its known consequent and one neighbour
        other = np.where(known == K - 1, known - 1, known + 1)
        mask = np.zeros((P, K), dtype=bool)
        mask[np.arange(P), known] = True
        mask[np.arange(P), other] = True
    else:
        mask = np.ones((P, K), dtype=bool)
    net = FuzzyNetwork(base.inputs, "voltage", base.output_names, base.centres, base.areas, W, mask)
    return net, known


# ---------------------------------------------------------------- gradient
@pytest.mark.parametrize("seed", range(4))
def test_gradient_matches_central_differences(seed: int) -> None:
    rng = np.random.default_rng(seed)
    net = small_net(rng)
    X, y = small_data(rng)
    E, dE = error_gradient(net, X, y)
    np.testing.assert_allclose(E, half_mse(net, X, y), rtol=1e-12)
    assert dE.shape == net.weights.shape
    assert np.all(dE[~net.mask] == 0.0)
    h = 1e-6
    fd = np.zeros_like(dE)
    for c, k in zip(*np.nonzero(net.mask), strict=True):
        wp, wm = net.weights.copy(), net.weights.copy()
        wp[c, k] += h
        wm[c, k] -= h
        fd[c, k] = (half_mse(net.with_weights(wp), X, y) - half_mse(net.with_weights(wm), X, y)) / (2 * h)
    np.testing.assert_allclose(dE, fd, rtol=1e-5, atol=1e-8)


@pytest.mark.parametrize("seed", range(3))
def test_gradient_on_repeated_firing_rows_matches_central_differences(seed: int) -> None:
    """The batch epoch's gradient summed over the distinct firing rows (counts, mean targets): still the
    derivative of the rows' half MSE, and the MSE still the rows'."""
    rng = np.random.default_rng(100 + seed)
    net = small_net(rng, uncovered=bool(seed % 2))
    X, y = repeated_data(rng)
    assert len(np.unique(net.firing(X), axis=0)) < len(y) / 5  # the rows do group
    E, dE = error_gradient(net, X, y)
    np.testing.assert_allclose(E, half_mse(net, X, y), rtol=1e-13)
    h = 1e-6
    fd = np.zeros_like(dE)
    for c, k in zip(*np.nonzero(net.mask), strict=True):
        wp, wm = net.weights.copy(), net.weights.copy()
        wp[c, k] += h
        wm[c, k] -= h
        fd[c, k] = (half_mse(net.with_weights(wp), X, y) - half_mse(net.with_weights(wm), X, y)) / (2 * h)
    assert np.all(dE[~net.mask] == 0.0)
    np.testing.assert_allclose(dE, fd, rtol=1e-6, atol=1e-9)


@pytest.mark.parametrize("seed", range(4))
@pytest.mark.parametrize("clip", [False, True])
def test_grouped_epochs_are_the_row_by_row_descent(seed: int, clip: bool, monkeypatch: pytest.MonkeyPatch) -> None:
    """Batch training on the grouped rows against the same training with every epoch summed row by row
    (``_Problem.descent``, the formula before grouping): the same epochs and halvings, MSE history within
    1e-12 relative, confidences within 1e-12."""
    rng = np.random.default_rng(200 + seed)
    base = small_net(rng, uncovered=bool(seed % 2))
    net = dataclasses.replace(base, output_range=(0.5, 3.0) if clip else None, fallback=1.5).with_weights(base.weights)
    X, y = repeated_data(rng, 600, 25)
    p = SupervisedParams(eta=2.0, target_mse=0.0, max_epochs=60)  # a rate that overshoots now and then
    start = from_scratch(net, consequents="listed")
    grouped = train_supervised(start, X, y, p)

    class RowByRow:
        def __init__(self, net: FuzzyNetwork, X: np.ndarray, y: np.ndarray, kernels: object = None):
            self.problem = supervised._Problem(net, X, y)

        def descent(self, W: np.ndarray) -> tuple[float, np.ndarray]:
            return self.problem.descent(W)

    monkeypatch.setattr(supervised, "_Groups", RowByRow)
    rows = train_supervised(start, X, y, p)
    assert grouped.epochs == rows.epochs == 60
    accepted = np.diff(rows.history) != 0.0
    assert np.array_equal(np.diff(grouped.history) != 0.0, accepted) and not accepted.all()  # the same halvings
    np.testing.assert_allclose(grouped.history, rows.history, rtol=1e-12, atol=0.0)
    np.testing.assert_allclose(grouped.network.weights, rows.network.weights, rtol=0.0, atol=1e-12)
    assert grouped.history.tobytes() != rows.history.tobytes()  # summed in another order


@pytest.mark.parametrize("seed", range(3))
def test_fast_gradient_equals_grad_weights_route(seed: int) -> None:
    rng = np.random.default_rng(seed)
    nets = [small_net(rng), table51()]
    for net in nets:
        if net.n_cells == 6:
            X, y = small_data(rng, 60)
        else:
            X, y = teacher_dataset(net, rng, n=300)
        e = y - net.forward(X)
        slow = -np.mean(e[:, None, None] * net.grad_weights(X), axis=0)
        _, fast = error_gradient(net, X, y)
        np.testing.assert_allclose(fast, slow, rtol=1e-10, atol=1e-13)


# ---------------------------------------------------------------- projections
weight_arrays = arrays(np.float64, (5, 4), elements=st.floats(-3.0, 3.0, allow_nan=False))
mask_arrays = arrays(np.bool_, (5, 4))


@pytest.mark.slow
@pytest.mark.parametrize("proj", [project, project_simplex])
@settings(max_examples=200, deadline=None)
@given(w=weight_arrays, mask=mask_arrays)
def test_projection_invariants(proj, w: np.ndarray, mask: np.ndarray) -> None:
    w0, m0 = w.copy(), mask.copy()
    out = proj(w, mask)
    assert np.array_equal(w, w0) and np.array_equal(mask, m0)  # inputs untouched
    assert np.all(out >= 0.0) and np.all(out <= 1.0)
    assert np.all(out[~mask] == 0.0)
    rows = mask.any(axis=1)
    np.testing.assert_allclose(out[rows].sum(axis=1), 1.0, rtol=0, atol=1e-12)
    assert np.all(out[~rows] == 0.0)
    np.testing.assert_allclose(proj(out, mask), out, rtol=0, atol=1e-12)  # idempotent


def test_project_clips_and_renormalises() -> None:
    mask = np.array([[True, True, False], [True, True, True], [False, False, False], [True, False, True]])
    w = np.array([[0.2, 0.6, 0.9], [-1.0, 3.0, 1.0], [0.5, 0.5, 0.5], [-0.5, 0.7, -0.1]])
    out = project(w, mask)
    np.testing.assert_allclose(out[0], [0.25, 0.75, 0.0])  # outside the mask dropped first
    np.testing.assert_allclose(out[1], [0.0, 0.5, 0.5])  # clip to [0, 1], then divide
    np.testing.assert_array_equal(out[2], [0.0, 0.0, 0.0])  # uncovered stays 0
    np.testing.assert_allclose(out[3], [0.5, 0.0, 0.5])  # all allowed clipped to 0 -> uniform


def test_project_simplex_is_the_nearest_point() -> None:
    rng = np.random.default_rng(3)
    mask = rng.random((30, 6)) < 0.7
    w = rng.normal(0.3, 1.0, (30, 6))
    out = project_simplex(w, mask)
    for r in np.nonzero(mask.any(axis=1))[0]:
        ks = np.nonzero(mask[r])[0]
        best = np.sum((out[r, ks] - w[r, ks]) ** 2)
        # random points of the same simplex are never nearer
        cand = rng.dirichlet(np.ones(len(ks)), 200)
        assert np.all(np.sum((cand - w[r, ks]) ** 2, axis=1) >= best - 1e-12)


# ---------------------------------------------------------------- from_scratch
def test_from_scratch() -> None:
    net = table51()
    w0, m0 = net.weights.copy(), net.mask.copy()
    s = from_scratch(net)
    P, K = net.weights.shape
    assert s.mask.all() and s.weights.shape == (P, K)
    np.testing.assert_allclose(s.weights, 1.0 / K)
    r1 = from_scratch(net, "random", np.random.default_rng(5))
    r2 = from_scratch(net, "random", np.random.default_rng(5))
    assert np.array_equal(r1.weights, r2.weights)
    np.testing.assert_allclose(r1.weights.sum(axis=1), 1.0)
    listed = from_scratch(net, consequents="listed")
    assert np.array_equal(listed.mask, net.mask)
    np.testing.assert_allclose(listed.weights.sum(axis=1), 1.0)
    np.testing.assert_allclose(listed.weights[net.mask], np.repeat(1.0 / net.mask.sum(1), net.mask.sum(1)))
    assert np.array_equal(net.weights, w0) and np.array_equal(net.mask, m0)
    with pytest.raises(ValueError):
        from_scratch(net, "random")


# ---------------------------------------------------------------- training
def test_realistic_table51_teacher_batch_default_converges() -> None:
    """4,500 noisy samples of the Table 5.1 controller; the chapter's eta = m = 0.5 and 0.2 V^2."""
    teacher = table51()
    X, y = teacher_dataset(teacher, np.random.default_rng(0))
    t0 = time.perf_counter()
    res = train_supervised(from_scratch(teacher), X, y, SupervisedParams(), np.random.default_rng(1))
    elapsed = time.perf_counter() - t0
    assert res.converged and res.final_mse <= 0.2
    assert res.epochs <= 10
    assert elapsed < 2.0
    assert res.initial_mse > 1.0  # it did have to learn
    assert res.history.shape == (res.epochs,) and res.history[-1] == res.final_mse
    np.testing.assert_allclose(np.mean((y - res.network.forward(X)) ** 2), res.final_mse, rtol=1e-12)


@pytest.mark.parametrize("seed", range(3))
def test_recovers_known_rule_base(seed: int) -> None:
    """Noise-free data from a one-hot rule base whose rules list two consequents each.

    With two allowed consequents a cell's centroid fixes its confidences, so the known answer is
    identifiable; training from uniform must find the known consequent in every cell.
    """
    rng = np.random.default_rng(seed)
    teacher, known = one_hot_teacher(rng, two_listed=True)
    X = np.stack([rng.uniform(0, 80, 1000), rng.uniform(0, 2500, 1000)], axis=1)
    y = teacher.forward(X)
    start = from_scratch(teacher, consequents="listed")
    assert teacher.firing(X).sum(axis=0).min() > 0.0  # data fire every cell
    res = train_supervised(start, X, y, SupervisedParams(target_mse=1e-3, max_epochs=5000))
    assert res.converged and res.final_mse <= 1e-3
    assert np.array_equal(res.network.weights.argmax(axis=1), known)
    # with the chapter's target it converges too
    assert train_supervised(start, X, y, SupervisedParams()).converged


@pytest.mark.parametrize("seed", range(2))
def test_all_consequents_recover_the_centroids(seed: int) -> None:
    """From scratch with every output set allowed, only each cell's centroid is identifiable."""
    rng = np.random.default_rng(seed)
    teacher, known = one_hot_teacher(rng, two_listed=False)
    X = np.stack([rng.uniform(0, 80, 1000), rng.uniform(0, 2500, 1000)], axis=1)
    y = teacher.forward(X)
    res = train_supervised(from_scratch(teacher), X, y, SupervisedParams(target_mse=1e-4, max_epochs=5000))
    assert res.converged
    centroid = res.network.weights @ teacher.centres  # areas are 1, rows sum to 1
    np.testing.assert_allclose(centroid, teacher.centres[known], atol=0.2)


@pytest.mark.slow
def test_renormalise_projection_can_stall() -> None:
    """Documented behaviour: clip + divide is not a projection for gradient steps; simplex is."""
    rng = np.random.default_rng(0)
    teacher, known = one_hot_teacher(rng, two_listed=True)
    X = np.stack([rng.uniform(0, 80, 1000), rng.uniform(0, 2500, 1000)], axis=1)
    y = teacher.forward(X)
    start = from_scratch(teacher, consequents="listed")
    p = SupervisedParams(target_mse=1e-4, max_epochs=3000)
    simplex = train_supervised(start, X, y, p)
    renorm = train_supervised(start, X, y, SupervisedParams(target_mse=1e-4, max_epochs=3000, projection="renormalise"))
    assert simplex.converged
    assert not renorm.converged and renorm.final_mse > 10 * simplex.final_mse


def test_first_step_and_momentum() -> None:
    rng = np.random.default_rng(11)
    net = small_net(rng, uncovered=False)
    net = net.with_weights(project(net.weights, net.mask))
    X, y = small_data(rng, 80)
    for proj_name, proj in (("simplex", project_simplex), ("renormalise", project)):
        p0 = SupervisedParams(momentum=0.0, target_mse=0.0, max_epochs=1, projection=proj_name)
        p5 = SupervisedParams(momentum=0.5, target_mse=0.0, max_epochs=1, projection=proj_name)
        _, dE = error_gradient(net, X, y)
        expected = proj(net.weights - 0.5 * dE, net.mask)
        for p in (p0, p5):
            w1 = train_supervised(net, X, y, p).network.weights
            np.testing.assert_allclose(w1, expected, rtol=0, atol=1e-14)
        # second step: the momentum term is the change actually applied in step 1
        w1 = expected
        _, dE1 = error_gradient(net.with_weights(w1), X, y)
        w2 = proj(w1 - 0.5 * dE1 + 0.5 * (w1 - net.weights), net.mask)
        p2 = SupervisedParams(target_mse=0.0, max_epochs=2, projection=proj_name)
        got = train_supervised(net, X, y, p2)
        np.testing.assert_allclose(got.network.weights, w2, rtol=0, atol=1e-14)
        a = train_supervised(net, X, y, SupervisedParams(0.5, 0.0, 0.0, 5, projection=proj_name))
        b = train_supervised(net, X, y, SupervisedParams(0.5, 0.5, 0.0, 5, projection=proj_name))
        assert not np.allclose(a.network.weights, b.network.weights)
        assert not np.allclose(a.history, b.history)


@pytest.mark.slow
@pytest.mark.parametrize("mode", ["batch", "online"])
def test_same_seed_same_weights(mode: str) -> None:
    teacher = table51()
    X, y = teacher_dataset(teacher, np.random.default_rng(2), n=400)
    p = SupervisedParams(mode=mode, eta=0.05, target_mse=0.0, max_epochs=3)
    start = from_scratch(teacher)
    a = train_supervised(start, X, y, p, np.random.default_rng(7))
    b = train_supervised(start, X, y, p, np.random.default_rng(7))
    assert np.array_equal(a.network.weights, b.network.weights)
    assert np.array_equal(a.history, b.history)
    if mode == "online":
        c = train_supervised(start, X, y, p, np.random.default_rng(8))
        assert not np.array_equal(a.network.weights, c.network.weights)
        unshuffled = SupervisedParams(mode="online", eta=0.05, target_mse=0.0, max_epochs=3, shuffle=False)
        d = train_supervised(start, X, y, unshuffled)  # data order: no generator needed
        assert np.array_equal(d.network.weights, train_supervised(start, X, y, unshuffled).network.weights)


def test_online_minibatches_cover_every_sample_once_per_epoch() -> None:
    """batch_size >= N in online mode is one full-batch step per epoch (order does not matter)."""
    rng = np.random.default_rng(4)
    net = small_net(rng)
    X, y = small_data(rng, 50)
    full = train_supervised(net, X, y, SupervisedParams(target_mse=0.0, max_epochs=4))
    mb = train_supervised(net, X, y, SupervisedParams(mode="online", batch_size=50, target_mse=0.0, max_epochs=4), rng)
    np.testing.assert_allclose(mb.network.weights, full.network.weights, rtol=0, atol=1e-12)


def test_not_converged_and_callback() -> None:
    teacher = table51()
    X, y = teacher_dataset(teacher, np.random.default_rng(3), n=500)
    seen: list[tuple[int, float]] = []
    res = train_supervised(
        from_scratch(teacher),
        X,
        y,
        SupervisedParams(target_mse=0.0, max_epochs=1),
        callback=lambda e, m: seen.append((e, m)),
    )
    assert res.converged is False and res.epochs == 1 and res.history.shape == (1,)
    assert seen == [(1, res.final_mse)]
    seen.clear()
    res = train_supervised(
        from_scratch(teacher),
        X,
        y,
        SupervisedParams(max_epochs=50),
        callback=lambda e, m: seen.append((e, m)),
    )
    assert res.converged and [e for e, _ in seen] == list(range(1, res.epochs + 1))
    np.testing.assert_array_equal([m for _, m in seen], res.history)


def test_already_converged_runs_no_epoch() -> None:
    teacher = table51()
    X = teacher_dataset(teacher, np.random.default_rng(3), n=200)[0]
    res = train_supervised(teacher, X, teacher.forward(X), SupervisedParams())
    assert res.converged and res.epochs == 0 and res.history.shape == (0,)
    # the start is put on the constraint set by proportional rescaling (project), here a no-op
    expected = project(teacher.weights, teacher.mask)
    np.testing.assert_allclose(res.network.weights, expected, rtol=0, atol=1e-15)
    np.testing.assert_allclose(res.network.weights, teacher.weights, rtol=0, atol=1e-15)


@pytest.mark.parametrize("mode", ["batch", "online"])
def test_inputs_are_not_modified_and_mask_is_kept(mode: str) -> None:
    rng = np.random.default_rng(9)
    net = small_net(rng)
    X, y = small_data(rng, 60)
    copies = (X.copy(), y.copy(), net.weights.copy(), net.mask.copy())
    for a in (X, y, net.weights, net.mask):
        a.flags.writeable = False  # any in-place write raises
    res = train_supervised(net, X, y, SupervisedParams(mode=mode, target_mse=0.0, max_epochs=3), rng)
    for a, c in zip((X, y, net.weights, net.mask), copies, strict=True):
        assert np.array_equal(a, c)
    out = res.network
    assert np.array_equal(out.mask, net.mask)
    assert np.all(out.weights[~net.mask] == 0.0)
    assert not np.array_equal(out.weights, net.weights)
    assert out.inputs is net.inputs and np.array_equal(out.centres, net.centres)


def test_bad_parameters_and_data() -> None:
    for bad in (
        {"eta": 0.0},
        {"eta": float("nan")},
        {"momentum": 1.0},
        {"momentum": -0.1},
        {"target_mse": -1.0},
        {"max_epochs": -1},
        {"max_epochs": 1.5},
        {"mode": "stochastic"},
        {"batch_size": 0},
        {"projection": "l1"},
    ):
        with pytest.raises(InputError):
            SupervisedParams(**bad)  # type: ignore[arg-type]
    net = small_net(np.random.default_rng(0))
    X, y = small_data(np.random.default_rng(0), 10)
    with pytest.raises(InputError):
        train_supervised(net, X, y[:-1])
    with pytest.raises(InputError):
        train_supervised(net, X, np.where(np.arange(10) == 3, np.nan, y))
    with pytest.raises(InputError):
        train_supervised(net, X[:, :1], y)
    with pytest.raises(ValueError):
        train_supervised(net, X, y, SupervisedParams(mode="online"))  # shuffling needs a generator
