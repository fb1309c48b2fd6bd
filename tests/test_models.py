"""Rule models: the hierarchy of Section 5.6.3 against a naive loop, gradients, the protocol, pickling.

The reference below works from the rule-base *specs* (not the numeric models), one point and one
rule at a time, in plain Python: evenly spaced triangles in physical units (peaks
lo + j (hi - lo) / (N - 1), feet at the neighbouring peaks, shoulders on the first and last set,
input clipped to its range), product AND, the firing-weighted mean of the rules' centroids (the
shipped Tables 5.4 and 5.5 have equal output areas), and V = V_A (1 + y_B / 100).
"""

from __future__ import annotations

import dataclasses
import math
import pickle
from typing import Any, TypeVar

import numpy as np
import pytest

from nfgrip_cli.build import network_from_spec
from nfgrip_cli.errors import InputError
from nfgrip_cli.fuzzy import Defuzzifier, FuzzyNetwork, Hierarchy, Partition, RuleModel
from nfgrip_cli.fuzzy.hierarchy import fraction_scale
from nfgrip_cli.learn.confidences import project_simplex
from nfgrip_cli.resources import resolve
from nfgrip_cli.specs import load_spec
from nfgrip_cli.specs.rulebase import OutputSet, RulebaseSpec


def spec(name: str) -> RulebaseSpec:
    s: RulebaseSpec = load_spec(resolve(name, "rulebases"), expect="rulebase").spec
    return s


def net(name: str) -> FuzzyNetwork:
    return network_from_spec(spec(name))


A_SPEC, B_SPEC = spec("table-5.4"), spec("table-5.5")
A, B, LIMITER = net("table-5.4"), net("table-5.5"), net("table-5.6")
H = Hierarchy(A, B)
H_CLIPPED = Hierarchy(A, B, (-5.0, 5.0))


# --------------------------------------------------------------------------- the reference
def naive_grade(inp: Any, j: int, x: float) -> float:
    lo, hi = inp.range
    n = len(inp.sets)
    x = min(max(x, lo), hi)
    step = (hi - lo) / (n - 1)
    b = lo + j * step
    a, c = b - step, b + step
    if x <= b:
        return 1.0 if j == 0 else max(0.0, (x - a) / (b - a))
    return 1.0 if j == n - 1 else max(0.0, (c - x) / (c - b))


def naive_output(s: RulebaseSpec, point: dict[str, float]) -> float:
    # bare centres (every area 1: checked below for the shipped tables)
    centres = {k: v.centre if isinstance(v, OutputSet) else float(v) for k, v in s.output.sets.items()}
    num = den = 0.0
    for rule in s.rules:
        firing = 1.0
        for inp in s.inputs:
            firing *= naive_grade(inp, list(inp.sets).index(rule.if_[inp.name]), point[inp.name])
        for k, w in rule.then.items():
            num += firing * w * centres[k]
            den += firing * w
    return num / den if den > 0 else 0.0


def naive_hierarchy(point: dict[str, float]) -> float:
    return naive_output(A_SPEC, point) * (1.0 + naive_output(B_SPEC, point) / 100.0)


def peaks(inp: Any) -> list[float]:
    lo, hi = inp.range
    n = len(inp.sets)
    return [lo + j * (hi - lo) / (n - 1) for j in range(n)]


def points() -> np.ndarray:
    """~260 rows (slip, force, acceleration): seeded draws beyond the ranges, set peaks, +-inf."""
    rng = np.random.default_rng(20261215)
    drawn = np.stack([rng.uniform(-10, 90, 100), rng.uniform(-300, 2800, 100), rng.uniform(-26, 26, 100)], axis=1)
    slip, force = A_SPEC.inputs
    (acc,) = B_SPEC.inputs
    at_peaks = np.array(
        [(s, f, peaks(acc)[(i + 3 * k) % 7]) for i, s in enumerate(peaks(slip)) for k, f in enumerate(peaks(force))]
        + [(peaks(slip)[i % 5], peaks(force)[i % 4], a) for i, a in enumerate(peaks(acc))]
    )
    extremes = np.array([[-math.inf, math.inf, -math.inf], [math.inf, -math.inf, math.inf], [80.0, 0.0, 20.0]])
    inside = np.stack([rng.uniform(0, 80, 120), rng.uniform(0, 2500, 120), rng.uniform(-20, 20, 120)], axis=1)
    return np.concatenate([drawn, at_peaks, extremes, inside])


X = points()
BY_NAME = dict(zip(("slip", "force", "acceleration"), X.T, strict=True))  # for models of any inputs


def as_point(row: np.ndarray) -> dict[str, float]:
    return dict(zip(H.input_names, (float(v) for v in row), strict=True))


# --------------------------------------------------------------------------- the hierarchy's output
def test_shipped_subnetworks_have_equal_areas_so_the_reference_applies() -> None:
    assert all(isinstance(v, (int, float)) for v in [*A_SPEC.output.sets.values(), *B_SPEC.output.sets.values()])
    assert np.all(A.areas == 1.0) and np.all(B.areas == 1.0)


def test_hierarchy_matches_the_naive_loop() -> None:
    ref = np.array([naive_hierarchy(as_point(r)) for r in X])
    np.testing.assert_allclose(H.forward(X), ref, rtol=0, atol=1e-12)
    v, va, yb = H.forward_parts(X)
    np.testing.assert_allclose(va, [naive_output(A_SPEC, as_point(r)) for r in X], rtol=0, atol=1e-12)
    np.testing.assert_allclose(yb, [naive_output(B_SPEC, as_point(r)) for r in X], rtol=0, atol=1e-12)
    assert np.array_equal(v, H.forward(X))
    assert yb.max() > 40.0  # B really raises V by tens of percent somewhere


def test_hierarchy_scalar_evaluate_equals_batched_forward() -> None:
    fwd = H.forward(X)
    ev = np.array([H.evaluate(*(float(v) for v in r)) for r in X])
    np.testing.assert_allclose(ev, fwd, rtol=0, atol=1e-12)


def test_hierarchy_output_clip() -> None:
    raw = np.array([naive_hierarchy(as_point(r)) for r in X])
    assert (raw > 5.0).any()  # the clip acts on these points
    np.testing.assert_allclose(H_CLIPPED.forward(X), np.clip(raw, -5.0, 5.0), rtol=0, atol=1e-12)
    ev = np.array([H_CLIPPED.evaluate(*(float(v) for v in r)) for r in X])
    np.testing.assert_allclose(ev, np.clip(raw, -5.0, 5.0), rtol=0, atol=1e-12)
    assert H_CLIPPED.forward(X).max() == 5.0


def test_forward_takes_a_mapping_in_any_order() -> None:
    by_name = {"acceleration": X[:, 2], "force": X[:, 1], "slip": X[:, 0]}
    assert np.array_equal(H.forward(by_name), H.forward(X))


def test_scale_comes_from_b_output_unit() -> None:
    assert fraction_scale("%") == 0.01 and fraction_scale(" % ") == 0.01
    assert fraction_scale("") == 1.0 and fraction_scale("V") == 1.0
    assert H.scale == 0.01
    as_fraction = Hierarchy(A, dataclasses.replace(B, output_unit=""))
    assert as_fraction.scale == 1.0
    va, yb = A.forward(X[:, :2]), B.forward(X[:, 2:])
    np.testing.assert_array_equal(as_fraction.forward(X), va * (1.0 + yb))


def test_rule_counts_are_the_chapters() -> None:
    assert (A.n_antecedents, A.n_possible_rules) == (20, 160)
    assert (B.n_antecedents, B.n_possible_rules) == (7, 28)
    assert (H.n_antecedents, H.n_possible_rules) == (27, 188)
    assert H.input_names == ("slip", "force", "acceleration") and H.n_inputs == 3
    assert (H.output_name, H.output_unit) == ("voltage", "V")


def test_hierarchy_refuses_a_shared_input_name() -> None:
    with pytest.raises(InputError, match="slip, force"):
        Hierarchy(A, A)
    b_slip = dataclasses.replace(B, inputs=(dataclasses.replace(B.inputs[0], name="slip"),))
    with pytest.raises(InputError, match="slip"):
        Hierarchy(A, b_slip)


@pytest.mark.parametrize("bad", [(5.0, -5.0), (0.0, 0.0), (-math.inf, 5.0), (math.nan, 1.0)])
def test_hierarchy_refuses_a_bad_output_range(bad: tuple[float, float]) -> None:
    with pytest.raises(InputError, match="output_range"):
        Hierarchy(A, B, bad)


def test_hierarchy_input_errors() -> None:
    with pytest.raises(InputError, match="expected 3 inputs"):
        H.evaluate(1.0, 2.0)
    with pytest.raises(InputError, match="acceleration is NaN"):
        H.evaluate(1.0, 2.0, math.nan)
    with pytest.raises(InputError, match="force is NaN"):
        H.forward(np.array([[1.0, math.nan, 0.0]]))
    with pytest.raises(InputError, match="missing input"):
        H.forward({"slip": np.array([1.0]), "force": np.array([2.0])})
    with pytest.raises(InputError, match=r"shape \(B, 3\)"):
        H.forward(np.zeros((4, 2)))


# --------------------------------------------------------------------------- gradients
def central_differences(model: RuleModel, Xp: np.ndarray, h: float = 1e-6) -> list[np.ndarray]:
    """d forward / d w for every entry of every block (entries outside the mask included)."""
    out = []
    blocks = [w.copy() for w in model.weight_blocks]
    for i, w in enumerate(blocks):
        fd = np.zeros((Xp.shape[0], *w.shape))
        for idx in np.ndindex(*w.shape):
            plus = [b.copy() for b in blocks]
            minus = [b.copy() for b in blocks]
            plus[i][idx] += h
            minus[i][idx] -= h
            fd[(slice(None), *idx)] = (
                model.with_weight_blocks(plus).forward(Xp) - model.with_weight_blocks(minus).forward(Xp)
            ) / (2 * h)
        out.append(fd)
    return out


def test_hierarchy_gradient_matches_central_differences() -> None:
    # the output is a smooth (rational) function of the confidences wherever something fires and
    # the clip is inactive: the unclipped hierarchy, points inside the ranges
    Xp = X[-25:]
    grads = H.grad_blocks(Xp)
    fds = central_differences(H, Xp)
    assert [g.shape for g in grads] == [(25, 20, 8), (25, 7, 4)]
    for g, fd in zip(grads, fds, strict=True):
        np.testing.assert_allclose(g, fd, rtol=0, atol=1e-7)
    assert all(np.abs(g).max() > 1e-3 for g in grads)


def test_hierarchy_gradient_is_the_chain_rule() -> None:
    ga, gb = H.grad_blocks(X)
    va, yb = A.forward(X[:, :2]), B.forward(X[:, 2:])
    np.testing.assert_array_equal(ga, A.grad_weights(X[:, :2]) * (1.0 + 0.01 * yb)[:, None, None])
    np.testing.assert_array_equal(gb, B.grad_weights(X[:, 2:]) * (va * 0.01)[:, None, None])


def test_gradient_is_zero_outside_the_masks() -> None:
    rng = np.random.default_rng(5)
    mask_b = rng.random(B.mask.shape) < 0.6
    mask_b[:, 0] = True  # every rule keeps one consequent
    b_partial = dataclasses.replace(B, mask=mask_b, weights=np.where(mask_b, B.weights + 0.1, 0.0))
    h = Hierarchy(A, b_partial)
    assert not all(m.all() for m in h.mask_blocks)
    for g, m in zip(h.grad_blocks(X), h.mask_blocks, strict=True):
        assert np.all(g[:, ~m] == 0.0)
        assert np.abs(g[:, m]).max() > 0.0


def test_defuzzifier_vjp_is_the_contracted_gradient() -> None:
    F = A.firing(X[:, :2])
    num_c, den_c = A.cell_tables
    d = A.defuzzifier
    y, den = d.raw(F @ num_c, F @ den_c), F @ den_c
    v = np.random.default_rng(2).normal(size=len(X))
    expected = np.einsum("b,bpk->pk", v, d.grad(F, y, den, A.mask))
    np.testing.assert_allclose(d.vjp(F, y, den, v, A.mask), expected, rtol=1e-12, atol=1e-12)


# --------------------------------------------------------------------------- the protocol
@pytest.mark.parametrize("model", [A, B, LIMITER, H, H_CLIPPED], ids=["A", "B", "limiter", "H", "H-clipped"])
def test_models_satisfy_the_protocol(model: RuleModel) -> None:
    assert isinstance(model, RuleModel)
    blocks, masks = model.weight_blocks, model.mask_blocks
    Xm = model.as_matrix(np.zeros((3, len(model.input_names))))
    fire = model.firing_blocks(Xm)
    grads = model.grad_blocks(Xm)
    assert len(blocks) == len(masks) == len(fire) == len(grads)
    for w, m, f, g in zip(blocks, masks, fire, grads, strict=True):
        assert w.shape == m.shape and m.dtype == bool
        assert f.shape == (3, w.shape[0]) and g.shape == (3, *w.shape)
    assert model.forward(Xm).shape == (3,)
    assert model.n_antecedents == sum(w.shape[0] for w in blocks)
    assert model.n_possible_rules == sum(w.size for w in blocks)


def test_things_that_are_not_models_are_not() -> None:
    assert not isinstance(A.inputs[0], RuleModel)
    assert not isinstance(A.defuzzifier, RuleModel)


@pytest.mark.parametrize("model", [A, H], ids=["flat", "hierarchy"])
def test_with_weight_blocks_round_trips(model: RuleModel) -> None:
    same = model.with_weight_blocks(model.weight_blocks)
    assert type(same) is type(model)
    assert np.array_equal(same.forward(BY_NAME), model.forward(BY_NAME))
    rng = np.random.default_rng(9)
    new = [rng.random(w.shape) for w in model.weight_blocks]
    changed = model.with_weight_blocks(new)
    for got, given, m in zip(changed.weight_blocks, new, model.mask_blocks, strict=True):
        assert np.array_equal(got, np.where(m, given, 0.0))  # outside the mask: 0
    back = changed.with_weight_blocks(model.weight_blocks)
    assert np.array_equal(back.forward(BY_NAME), model.forward(BY_NAME))
    with pytest.raises(ValueError, match="weight block"):
        model.with_weight_blocks([*model.weight_blocks, model.weight_blocks[0]])
    with pytest.raises(ValueError, match="shape"):
        model.with_weight_blocks([np.zeros((2, 2))] * len(model.weight_blocks))


def test_flat_network_blocks_are_its_weights() -> None:
    assert A.weight_blocks[0] is A.weights and A.mask_blocks[0] is A.mask
    np.testing.assert_array_equal(A.firing_blocks(X[:, :2])[0], A.firing(X[:, :2]))
    np.testing.assert_array_equal(A.grad_blocks(X[:, :2])[0], A.grad_weights(X[:, :2]))


def test_with_weights_shares_structure_and_gives_fresh_tables() -> None:
    A.evaluate(1.0, 2.0)  # populate the caches
    w = np.where(A.mask, np.random.default_rng(4).random(A.weights.shape), 0.0)
    updated = A.with_weights(w)
    assert updated.defuzzifier is A.defuzzifier and updated._strides is A._strides
    built = FuzzyNetwork(A.inputs, A.output_name, A.output_names, A.centres, A.areas, w, A.mask)
    Xa = X[:, :2]
    assert np.array_equal(updated.forward(Xa), built.forward(Xa))
    assert [updated.evaluate(*r) for r in Xa.tolist()] == [built.evaluate(*r) for r in Xa.tolist()]
    assert not np.array_equal(updated.forward(Xa), A.forward(Xa))


M = TypeVar("M", bound=RuleModel)


def projected_step(model: M, Xs: np.ndarray, target: np.ndarray, eta: float) -> M:
    """One projected gradient step on the squared error, on every block, knowing only the protocol."""
    e = target - model.forward(Xs)
    blocks = [
        project_simplex(w + eta * np.mean(e[:, None, None] * g, axis=0), m)
        for w, g, m in zip(model.weight_blocks, model.grad_blocks(Xs), model.mask_blocks, strict=True)
    ]
    return model.with_weight_blocks(blocks)


@pytest.mark.parametrize("model", [A, H], ids=["flat", "hierarchy"])
def test_a_generic_learner_step_works_on_both_kinds(model: RuleModel) -> None:
    rng = np.random.default_rng(11)
    Xs = model.as_matrix(np.stack([rng.uniform(p.lo, p.hi, 400) for p in _partitions(model)], axis=1))
    teacher = model.with_weight_blocks([project_simplex(rng.random(w.shape), m) for w, m in _pairs(model)])
    target = teacher.forward(Xs)
    start = model.with_weight_blocks([project_simplex(w, m) for w, m in _pairs(model)])
    mse0 = float(np.mean((target - start.forward(Xs)) ** 2))
    current = start
    for _ in range(5):
        current = projected_step(current, Xs, target, eta=0.2)
    assert type(current) is type(model)
    mse5 = float(np.mean((target - current.forward(Xs)) ** 2))
    assert mse5 < 0.9 * mse0
    for w, m in _pairs(current):  # still on the constraint set
        assert np.all(w[~m] == 0.0) and np.all(w >= 0.0)
        np.testing.assert_allclose(w.sum(axis=1)[m.any(axis=1)], 1.0, atol=1e-12)


def _pairs(model: RuleModel) -> list[tuple[np.ndarray, np.ndarray]]:
    return list(zip(model.weight_blocks, model.mask_blocks, strict=True))


def _partitions(model: RuleModel) -> list[Partition]:
    return [p for block in model.blocks for p in block.inputs]


# --------------------------------------------------------------------------- the limiter network
def test_limiter_is_a_plain_network_over_force_and_voltage() -> None:
    assert LIMITER.input_names == ("force", "voltage")
    assert (LIMITER.output_name, LIMITER.output_unit) == ("a_max", "m/s^2")
    assert (LIMITER.n_antecedents, LIMITER.n_possible_rules) == (32, 128)
    rng = np.random.default_rng(3)
    Xl = np.stack([rng.uniform(-100, 2600, 300), rng.uniform(-6, 6, 300)], axis=1)  # negative voltages too
    ev = np.array([LIMITER.evaluate(*r) for r in Xl.tolist()])
    np.testing.assert_allclose(ev, LIMITER.forward(Xl), rtol=0, atol=1e-12)
    assert ev.min() >= 0.0 and ev.max() <= 15.0
    # the voltage an upstream controller applies is just a number to it: feed the hierarchy's V in
    V = H_CLIPPED.forward(X[-20:])
    a_max = LIMITER.forward({"force": X[-20:, 1], "voltage": V})
    assert a_max.shape == (20,) and np.all(np.isfinite(a_max))


# --------------------------------------------------------------------------- pickling
def _round_trip(obj: Any) -> Any:
    return pickle.loads(pickle.dumps(obj))


@pytest.mark.parametrize("warm", [False, True], ids=["fresh", "caches-filled"])
def test_pickle_round_trip_gives_identical_outputs(warm: bool) -> None:
    a, b, lim = net("table-5.4"), net("table-5.5"), net("table-5.6")
    h = Hierarchy(a, b, (-5.0, 5.0))
    if warm:
        h.evaluate(10.0, 100.0, 3.0)
        h.forward(X)
        lim.evaluate(100.0, 1.0)
        h = h.with_weight_blocks(h.weight_blocks)  # the cache-sharing path
    h2, a2, lim2 = _round_trip(h), _round_trip(a), _round_trip(lim)
    assert np.array_equal(h2.forward(X), h.forward(X))
    assert [h2.evaluate(*r) for r in X.tolist()] == [h.evaluate(*r) for r in X.tolist()]
    for g2, g in zip(h2.grad_blocks(X), h.grad_blocks(X), strict=True):
        assert np.array_equal(g2, g)
    assert np.array_equal(a2.forward(X[:, :2]), a.forward(X[:, :2]))
    Xl = np.stack([X[:, 1], X[:, 2] / 4], axis=1)
    assert [lim2.evaluate(*r) for r in Xl.tolist()] == [lim.evaluate(*r) for r in Xl.tolist()]
    for p in [*a.inputs, *b.inputs, *lim.inputs]:
        p2 = _round_trip(p)
        assert p2.name == p.name and p2.names == p.names
        col = X[:, 0] * (p.hi - p.lo) / 80 + p.lo
        assert np.array_equal(p2.grades(col), p.grades(col))
        assert [p2.grades_scalar(v) for v in col.tolist()] == [p.grades_scalar(v) for v in col.tolist()]


def test_defuzzifier_finish_fallback_and_clip() -> None:
    d = Defuzzifier(np.array([-1.0, 0.0, 2.0]), np.ones(3), fallback=0.5, output_range=(-0.5, 1.5))
    num = np.array([3.0, -4.0, 1.0, 0.0, 0.7])
    den = np.array([2.0, 2.0, 0.0, -1.0, 1.0])
    assert d.raw(num, den).tolist() == [1.5, -2.0, 0.5, 0.5, 0.7]
    assert d.finish(num, den).tolist() == [1.5, -0.5, 0.5, 0.5, 0.7]


def test_evaluate_inlines_the_same_finish() -> None:
    # fallback and clip both reached: an uncovered cell, and an output range inside the centres
    w = A.weights.copy()
    w[0] = 0.0  # slip Z, force Z fires nothing
    odd = dataclasses.replace(A, weights=w, output_range=(0.0, 3.0), fallback=0.25)
    Xa = np.concatenate([X[:, :2], [[0.0, 0.0]]])
    fwd = odd.forward(Xa)
    assert fwd[-1] == 0.25 and (fwd == 3.0).any() and (fwd == 0.0).any()
    np.testing.assert_allclose([odd.evaluate(*r) for r in Xa.tolist()], fwd, rtol=0, atol=1e-12)
