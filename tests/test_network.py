"""The flat network against a naive per-point loop, its gradient against finite differences.

The reference implementation below works from the *spec* (not from the numeric model), one
point and one rule at a time, in plain Python:

* memberships: triangles in physical units (evenly spaced: peaks lo + j (hi - lo) / (N - 1),
  feet at the neighbouring peaks), input clipped to its range, shoulders on the first and
  last set;
* firing strength of a rule: the product of its antecedents' grades (product AND);
* y = sum_r F_r sum_k w_rk a_k z_k / sum_r F_r sum_k w_rk a_k, or 0 when nothing fires,
  then clipped to the output range if one is given.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from nfgrip_cli.build import network_from_spec
from nfgrip_cli.errors import InputError
from nfgrip_cli.fuzzy import FuzzyNetwork
from nfgrip_cli.specs import load_spec
from nfgrip_cli.specs.rulebase import OutputSet, RulebaseSpec, TriangleSet

RULEBASES = Path(__file__).resolve().parent.parent / "rulebases"
SHIPPED = sorted(p.stem for p in RULEBASES.glob("*.yaml"))


def shipped(name: str) -> RulebaseSpec:
    spec: RulebaseSpec = load_spec(RULEBASES / f"{name}.yaml").spec
    return spec


# --------------------------------------------------------------------------- the reference
def _tri(x: float, a: float, b: float, c: float, left_shoulder: bool, right_shoulder: bool) -> float:
    if x <= b:
        if left_shoulder:
            return 1.0
        return 1.0 if b == a else max(0.0, (x - a) / (b - a))
    if right_shoulder:
        return 1.0
    return 0.0 if c == b else max(0.0, (c - x) / (c - b))


def ref_grade(inp: Any, set_name: str, x: float) -> float:
    lo, hi = inp.range
    x = min(max(x, lo), hi)
    names = inp.set_names()
    j = names.index(set_name)
    n = len(names)
    if isinstance(inp.sets[0], TriangleSet):
        a, b, c = inp.sets[j].points
        shoulders = inp.shoulders
    else:
        if n == 1:
            return 1.0
        step = (hi - lo) / (n - 1)
        b = lo + j * step
        a, c = b - step, b + step
        shoulders = True
    return _tri(x, a, b, c, shoulders and j == 0, shoulders and j == n - 1)


def reference(spec: RulebaseSpec, point: dict[str, float]) -> float:
    centres = {k: (v.centre if isinstance(v, OutputSet) else float(v)) for k, v in spec.output.sets.items()}
    areas = {
        k: (v.width if isinstance(v, OutputSet) and v.width is not None else 1.0) for k, v in spec.output.sets.items()
    }
    num = den = 0.0
    for rule in spec.rules:
        firing = 1.0
        for inp in spec.inputs:
            firing *= ref_grade(inp, rule.if_[inp.name], point[inp.name])
        for k, w in rule.then.items():
            num += firing * w * areas[k] * centres[k]
            den += firing * w * areas[k]
    y = num / den if den > 0 else 0.0
    if spec.output.range is not None:
        y = min(max(y, spec.output.range[0]), spec.output.range[1])
    return y


# --------------------------------------------------------------------------- extra rule bases
def spec_from(data: dict[str, Any]) -> RulebaseSpec:
    return RulebaseSpec.model_validate(data)


# Unequal output widths (areas), uncovered cells, a rule whose confidences are all zero,
# confidences that do not sum to 1, and an output range that clips.
ODD = spec_from(
    {
        "kind": "rulebase",
        "name": "odd",
        "inputs": [
            {"name": "a", "range": [-1, 1], "sets": ["N", "Z", "P"]},
            {
                "name": "b",
                "range": [0, 10],
                "sets": [
                    {"name": "LO", "points": [0, 0, 6]},
                    {"name": "MID", "points": [2, 6, 8]},
                    {"name": "HI", "points": [6, 10, 10]},
                ],
                "shoulders": False,
            },
        ],
        "output": {
            "name": "y",
            "sets": {
                "A": {"centre": -2, "width": 0.5},
                "B": {"centre": 1, "width": 2},
                "C": {"centre": 4, "width": 1},
            },
            "range": [-1.5, 3.5],
        },
        "rules": [
            {"if": {"a": "N", "b": "LO"}, "then": {"A": 0.7, "B": 0.3}},
            {"if": {"a": "N", "b": "HI"}, "then": {"C": 1.0}},
            {"if": {"a": "Z", "b": "MID"}, "then": {"A": 0.2, "B": 0.2, "C": 0.9}},
            {"if": {"a": "Z", "b": "LO"}, "then": {"A": 0.0, "C": 0.0}},
            {"if": {"a": "P", "b": "LO"}, "then": {"B": 0.5, "C": 0.5}},
            {"if": {"a": "P", "b": "HI"}, "then": {"A": 1.0}},
        ],
    }
)

# The same, without the output range: for gradients (no clipping anywhere).
ODD_UNCLIPPED = spec_from(
    {
        **ODD.model_dump(by_alias=True, exclude_none=True),
        "output": {**ODD.output.model_dump(exclude_none=True, exclude={"range"})},
    }
)

SPECS: dict[str, RulebaseSpec] = {name: shipped(name) for name in SHIPPED} | {
    "odd": ODD,
    "odd-unclipped": ODD_UNCLIPPED,
}


def random_points(spec: RulebaseSpec, n: int, seed: int) -> np.ndarray:
    """Uniform points 20 % beyond each range on both sides, plus every set's peak."""
    rng = np.random.default_rng(seed)
    cols = []
    for inp in spec.inputs:
        lo, hi = inp.range
        w = hi - lo
        cols.append(rng.uniform(lo - 0.2 * w, hi + 0.2 * w, size=n))
    X = np.stack(cols, axis=1)
    peaks = []
    for inp in spec.inputs:
        lo, hi = inp.range
        k = len(inp.sets)
        if isinstance(inp.sets[0], TriangleSet):
            peaks.append([s.points[1] for s in inp.sets])
        else:
            peaks.append([lo + j * (hi - lo) / max(k - 1, 1) for j in range(k)])
    grid = np.array([[peaks[i][(r * (i + 1)) % len(peaks[i])] for i in range(len(spec.inputs))] for r in range(12)])
    return np.concatenate([X, grid])


def test_the_shipped_rule_bases_are_all_here() -> None:
    assert len(SHIPPED) == 8
    assert {len(SPECS[n].inputs) for n in SHIPPED} == {1, 2, 3}


def test_odd_rule_base_really_is_odd() -> None:
    net = network_from_spec(ODD)
    assert not net.covered().all()
    assert len(set(net.areas.tolist())) == 3
    assert net.output_range == (-1.5, 3.5)


@pytest.mark.slow
@pytest.mark.parametrize("name", list(SPECS))
def test_forward_matches_naive_loop(name: str) -> None:
    spec = SPECS[name]
    net = network_from_spec(spec)
    X = random_points(spec, 300, seed=sum(map(ord, name)))
    y = net.forward(X)
    assert y.shape == (len(X),)
    want = np.array([reference(spec, dict(zip(net.input_names, row, strict=True))) for row in X])
    np.testing.assert_allclose(y, want, rtol=1e-12, atol=1e-12)


@pytest.mark.parametrize("name", list(SPECS))
def test_forward_with_mapping_equals_matrix(name: str) -> None:
    spec = SPECS[name]
    net = network_from_spec(spec)
    X = random_points(spec, 50, seed=3)
    by_name = {n: X[:, i] for i, n in enumerate(net.input_names)}
    np.testing.assert_array_equal(net.forward(by_name), net.forward(X))


@pytest.mark.parametrize("name", list(SPECS))
def test_evaluate_equals_forward(name: str) -> None:
    spec = SPECS[name]
    net = network_from_spec(spec)
    X = random_points(spec, 200, seed=11)
    y = net.forward(X)
    scalar = np.array([net.evaluate(*row.tolist()) for row in X])
    np.testing.assert_allclose(scalar, y, rtol=1e-12, atol=1e-12)


def test_uncovered_cell_gives_the_fallback() -> None:
    """At a=Z (peak), b=HI (peak, no shoulder) only the uncovered cell (Z, HI) fires: output 0."""
    net = network_from_spec(ODD)
    assert net.forward(np.array([[0.0, 10.0]]))[0] == 0.0
    assert net.evaluate(0.0, 10.0) == 0.0
    # (Z, LO) is listed but with zero confidences: it fires, yet contributes nothing -> fallback too
    assert net.forward(np.array([[0.0, 0.0]]))[0] == 0.0
    assert reference(ODD, {"a": 0.0, "b": 10.0}) == 0.0


def test_output_range_clips() -> None:
    """(N, HI) alone gives C's centre 4, clipped to 3.5 by the output range."""
    assert network_from_spec(ODD_UNCLIPPED).evaluate(-1.0, 10.0) == pytest.approx(4.0)
    net = network_from_spec(ODD)
    assert net.evaluate(-1.0, 10.0) == 3.5
    assert net.forward(np.array([[-1.0, 10.0]]))[0] == 3.5


# --------------------------------------------------------------------------- gradients
GRAD_CASES = {
    "table-5.1-supervised": [[13.0, 700.0], [47.0, 1900.0]],
    "table-5.3": [[13.0, 700.0, -3.3], [61.0, 300.0, 12.5]],
    "table-5.5": [[-7.0], [3.1]],
    "table-5.6": [[900.0, 1.2], [2000.0, 4.2]],
    "odd-unclipped": [[-0.3, 3.0], [0.6, 5.0]],
}


@pytest.mark.parametrize("name", list(GRAD_CASES))
def test_grad_weights_matches_central_differences(name: str) -> None:
    spec = SPECS[name]
    net = network_from_spec(spec)
    X = np.array(GRAD_CASES[name])
    assert net.output_range is None  # no clipping of the output
    g = net.grad_weights(X)
    assert g.shape == (len(X),) + net.weights.shape
    h = 1e-6
    allowed = list(zip(*np.nonzero(net.mask), strict=True))
    assert allowed
    fd = np.zeros_like(g)
    for c, k in allowed:
        wp = net.weights.copy()
        wm = net.weights.copy()
        wp[c, k] += h
        wm[c, k] -= h
        fd[:, c, k] = (net.with_weights(wp).forward(X) - net.with_weights(wm).forward(X)) / (2 * h)
    np.testing.assert_allclose(g, fd, rtol=1e-5, atol=1e-7)
    # the gradient is non-trivial here and zero where the mask forbids a consequent
    assert np.abs(g).max() > 1e-3
    assert np.all(g[:, ~net.mask] == 0.0)


def test_grad_weights_zero_when_nothing_fires() -> None:
    net = network_from_spec(ODD_UNCLIPPED)
    assert np.all(net.grad_weights(np.array([[0.0, 10.0]])) == 0.0)


# --------------------------------------------------------------------------- bad and extreme inputs
@pytest.mark.parametrize("bad", ["slip", "force"])
def test_nan_input_raises_input_error_naming_the_input(bad: str) -> None:
    net = network_from_spec(SPECS["table-5.1-supervised"])
    point = {"slip": 10.0, "force": 500.0, bad: math.nan}
    other = "force" if bad == "slip" else "slip"
    with pytest.raises(InputError, match=bad) as e1:
        net.forward({k: np.array([v]) for k, v in point.items()})
    assert other not in str(e1.value)
    with pytest.raises(InputError, match=bad):
        net.forward(np.array([[10.0, 500.0], [point["slip"], point["force"]]]))
    with pytest.raises(InputError, match=bad):
        net.evaluate(point["slip"], point["force"])
    with pytest.raises(InputError, match=bad):
        net.grad_weights(np.array([[point["slip"], point["force"]]]))


def test_missing_input_and_wrong_shape_raise_input_error() -> None:
    net = network_from_spec(SPECS["table-5.1-supervised"])
    with pytest.raises(InputError, match="force"):
        net.forward({"slip": np.array([1.0])})
    with pytest.raises(InputError):
        net.forward(np.zeros((4, 3)))
    with pytest.raises(InputError):
        net.evaluate(1.0)


@pytest.mark.parametrize("name", ["table-5.1-supervised", "table-5.3", "table-5.5", "table-5.6", "odd"])
def test_out_of_range_equals_clipped(name: str) -> None:
    spec = SPECS[name]
    net = network_from_spec(spec)
    X = random_points(spec, 200, seed=5)
    lo = np.array([i.range[0] for i in spec.inputs])
    hi = np.array([i.range[1] for i in spec.inputs])
    outside = np.less(X, lo) | np.greater(X, hi)
    assert outside.any()
    np.testing.assert_array_equal(net.forward(X), net.forward(np.clip(X, lo, hi)))
    for far in (-math.inf, -1e300, 1e300, math.inf):
        Xf = X.copy()
        Xf[:, 0] = far
        Xc = X.copy()
        Xc[:, 0] = lo[0] if far < 0 else hi[0]
        np.testing.assert_array_equal(net.forward(Xf), net.forward(Xc))
        assert net.evaluate(*Xf[0].tolist()) == pytest.approx(net.evaluate(*Xc[0].tolist()), abs=1e-12)


NETS = {n: network_from_spec(SPECS[n]) for n in ["table-5.1-supervised", "table-5.1-hybrid", "table-5.3", "table-5.6"]}


@settings(max_examples=200, deadline=None)
@given(
    name=st.sampled_from(list(NETS)),
    xs=st.lists(st.floats(allow_nan=False), min_size=3, max_size=3),
)
def test_output_within_centres(name: str, xs: list[float]) -> None:
    net = NETS[name]
    x = xs[: net.n_inputs]
    y = net.forward(np.array([x]))[0]
    assert net.centres.min() - 1e-12 <= y <= net.centres.max() + 1e-12
    assert net.evaluate(*x) == pytest.approx(y, abs=1e-12)


# --------------------------------------------------------------------------- crisp rules at the peaks
def crisp_spec(n_out: int) -> RulebaseSpec:
    """One rule per cell, confidence 1 on one output set chosen by the cell."""
    slip = ["Z", "VS", "S", "M", "L"]
    acc = ["NL", "NS", "Z", "S", "L"]
    force = ["Z", "S", "M", "L"]
    outs = {f"O{k}": float(3 * k - 5) + 0.125 * k for k in range(n_out)}
    rules = []
    for i, s in enumerate(slip):
        for j, a in enumerate(acc):
            for m, f in enumerate(force):
                rules.append(
                    {
                        "if": {"slip": s, "acc": a, "force": f},
                        "then": {f"O{(i + 2 * j + 3 * m) % n_out}": 1.0},
                    }
                )
    return spec_from(
        {
            "kind": "rulebase",
            "name": "crisp",
            "inputs": [
                {"name": "slip", "range": [0, 80], "sets": slip},
                {"name": "acc", "range": [-20, 20], "sets": acc},
                {"name": "force", "range": [0, 2500], "sets": force},
            ],
            "output": {"name": "v", "sets": outs},
            "rules": rules,
        }
    )


def test_crisp_rules_give_exactly_the_centre_at_the_peaks() -> None:
    spec = crisp_spec(7)
    net = network_from_spec(spec)
    centres = list(spec.output.sets.values())
    pts, want = [], []
    for i in range(5):
        for j in range(5):
            for m in range(4):
                pts.append([20.0 * i, -20.0 + 10.0 * j, 2500.0 * m / 3])
                want.append(centres[(i + 2 * j + 3 * m) % 7])
    y = net.forward(np.array(pts))
    np.testing.assert_allclose(y, want, rtol=0, atol=1e-12)
    for p, w in zip(pts, want, strict=True):
        assert net.evaluate(*p) == pytest.approx(w, abs=1e-12)
    # slip and acceleration peaks are exact binary fractions of their ranges: no rounding at all
    exact = [k for k, p in enumerate(pts) if p[2] in (0.0, 2500.0)]
    assert np.array_equal(y[exact], np.array(want)[exact])


def test_with_weights_respects_the_mask() -> None:
    net: FuzzyNetwork = network_from_spec(SPECS["table-5.1-supervised"])
    w = np.ones_like(net.weights)
    net2 = net.with_weights(w)
    assert np.array_equal(net2.weights, net.mask.astype(float))
    # a consequent the rule does not list cannot become active
    assert net2.forward(np.array([[0.0, 0.0]]))[0] == pytest.approx((3.9 + 4.45 + 5.0) / 3)
