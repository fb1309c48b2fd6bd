"""Membership functions against x -> mu tables, partition of unity, and the scalar fast path.

The tables are worked out by hand from the definitions (triangles with feet at the
neighbouring peaks, shoulders on the first and last set, inputs clipped to the range),
in the style of fuzzylite's ``tests/test_term.py``.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from nfgrip_cli.build import partition_from_spec
from nfgrip_cli.fuzzy.membership import Partition
from nfgrip_cli.specs.rulebase import InputVar

INF = math.inf

# Five evenly spaced sets over slip [0, 80] mm/s: peaks at 0, 20, 40, 60, 80.
SLIP = Partition.even("slip", 0.0, 80.0, ("Z", "VS", "S", "M", "L"), "mm/s")

#   x          Z     VS    S     M     L
SLIP_TABLE = [
    (0.0, [1.0, 0.0, 0.0, 0.0, 0.0]),  # peak Z
    (20.0, [0.0, 1.0, 0.0, 0.0, 0.0]),  # peak VS
    (40.0, [0.0, 0.0, 1.0, 0.0, 0.0]),  # peak S
    (60.0, [0.0, 0.0, 0.0, 1.0, 0.0]),  # peak M
    (80.0, [0.0, 0.0, 0.0, 0.0, 1.0]),  # peak L
    (10.0, [0.5, 0.5, 0.0, 0.0, 0.0]),  # midpoints
    (30.0, [0.0, 0.5, 0.5, 0.0, 0.0]),
    (50.0, [0.0, 0.0, 0.5, 0.5, 0.0]),
    (70.0, [0.0, 0.0, 0.0, 0.5, 0.5]),
    (5.0, [0.75, 0.25, 0.0, 0.0, 0.0]),  # quarter points
    (15.0, [0.25, 0.75, 0.0, 0.0, 0.0]),
    (45.0, [0.0, 0.0, 0.75, 0.25, 0.0]),
    (75.0, [0.0, 0.0, 0.0, 0.25, 0.75]),
    (1.0, [0.95, 0.05, 0.0, 0.0, 0.0]),
    (-0.001, [1.0, 0.0, 0.0, 0.0, 0.0]),  # below the range: clipped to 0
    (-10.0, [1.0, 0.0, 0.0, 0.0, 0.0]),
    (-1e300, [1.0, 0.0, 0.0, 0.0, 0.0]),
    (-INF, [1.0, 0.0, 0.0, 0.0, 0.0]),
    (80.001, [0.0, 0.0, 0.0, 0.0, 1.0]),  # above the range: clipped to 80
    (120.0, [0.0, 0.0, 0.0, 0.0, 1.0]),
    (1e300, [0.0, 0.0, 0.0, 0.0, 1.0]),
    (INF, [0.0, 0.0, 0.0, 0.0, 1.0]),
]

# Table 5.6's voltage input: explicit triangles peaking at the output-voltage centres, range [-5, 5] V.
VOLTAGE_SETS = [
    ("NVS", (-5.0, -0.75, 0.0)),
    ("Z", (-0.75, 0.0, 0.75)),
    ("VS", (0.0, 0.75, 1.5)),
    ("S", (0.75, 1.5, 2.7)),
    ("M", (1.5, 2.7, 3.9)),
    ("L", (2.7, 3.9, 4.45)),
    ("VL", (3.9, 4.45, 5.0)),
    ("VVL", (4.45, 5.0, 5.0)),
]


def voltage_partition(shoulders: bool = True) -> Partition:
    inp = InputVar.model_validate(
        {
            "name": "voltage",
            "unit": "V",
            "range": [-5, 5],
            "sets": [{"name": n, "points": list(p)} for n, p in VOLTAGE_SETS],
            "shoulders": shoulders,
        }
    )
    return partition_from_spec(inp)


#   x          NVS    Z     VS    S     M     L       VL      VVL
VOLTAGE_TABLE = [
    (-5.0, [1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]),  # shoulder: 1 below the peak
    (-3.0, [1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]),
    (-0.75, [1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]),  # peak NVS = left foot of Z
    (-0.375, [0.5, 0.5, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]),
    (0.0, [0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]),
    (0.375, [0.0, 0.5, 0.5, 0.0, 0.0, 0.0, 0.0, 0.0]),
    (0.75, [0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 0.0]),
    (1.125, [0.0, 0.0, 0.5, 0.5, 0.0, 0.0, 0.0, 0.0]),
    (1.5, [0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0]),
    (1.8, [0.0, 0.0, 0.0, 0.75, 0.25, 0.0, 0.0, 0.0]),  # unequal widths: S falls over 1.2 V
    (2.1, [0.0, 0.0, 0.0, 0.5, 0.5, 0.0, 0.0, 0.0]),
    (2.7, [0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0]),
    (3.9, [0.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0]),
    (4.0, [0.0, 0.0, 0.0, 0.0, 0.0, 9 / 11, 2 / 11, 0.0]),  # L falls over 0.55 V
    (4.45, [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0]),
    (4.725, [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.5, 0.5]),
    (5.0, [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0]),
    (9.0, [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0]),  # clipped to 5
    (INF, [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0]),
    (-INF, [1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]),
]


@pytest.mark.parametrize(("x", "expected"), SLIP_TABLE)
def test_even_sets_table(x: float, expected: list[float]) -> None:
    mu = SLIP.grades(np.array([x]))
    assert mu.shape == (1, 5)
    assert mu[0] == pytest.approx(expected, abs=1e-12)


def test_even_sets_table_batched_shape() -> None:
    xs = np.array([x for x, _ in SLIP_TABLE]).reshape(2, -1)
    mu = SLIP.grades(xs)
    assert mu.shape == xs.shape + (5,)
    expected = np.array([e for _, e in SLIP_TABLE]).reshape(2, -1, 5)
    np.testing.assert_allclose(mu, expected, atol=1e-12)


def test_even_sets_peaks_are_exact() -> None:
    mu = SLIP.grades(np.array([0.0, 20.0, 40.0, 60.0, 80.0]))
    assert np.array_equal(mu, np.eye(5))


@pytest.mark.parametrize(("x", "expected"), VOLTAGE_TABLE)
def test_explicit_triangles_with_shoulders_table(x: float, expected: list[float]) -> None:
    part = voltage_partition()
    assert part.names == tuple(n for n, _ in VOLTAGE_SETS)
    assert part.grades(np.array([x]))[0] == pytest.approx(expected, abs=1e-12)


@pytest.mark.parametrize(
    ("x", "nvs", "vvl"),
    [(-5.0, 0.0, 0.0), (-2.875, 0.5, 0.0), (-0.75, 1.0, 0.0), (5.0, 0.0, 1.0), (4.725, 0.0, 0.5), (-9.0, 0.0, 0.0)],
)
def test_explicit_triangles_without_shoulders(x: float, nvs: float, vvl: float) -> None:
    """Without shoulders the first set falls to 0 at its left foot (-5 V)."""
    mu = voltage_partition(shoulders=False).grades(np.array([x]))[0]
    assert mu[0] == pytest.approx(nvs, abs=1e-12)
    assert mu[-1] == pytest.approx(vvl, abs=1e-12)


def test_single_set_is_always_one() -> None:
    part = Partition.even("a", -1.0, 1.0, ("ALL",))
    xs = np.array([-INF, -5.0, -1.0, 0.0, 0.3, 1.0, 7.0, INF])
    assert np.array_equal(part.grades(xs)[:, 0], np.ones(len(xs)))


finite_or_inf = st.floats(allow_nan=False)  # includes +-inf, +-1e308 and subnormals


@settings(max_examples=300, deadline=None)
@given(
    x=finite_or_inf,
    n=st.integers(min_value=1, max_value=9),
    lo=st.floats(min_value=-1e6, max_value=1e6),
    width=st.floats(min_value=1e-3, max_value=1e6),
)
def test_even_sets_partition_of_unity(x: float, n: int, lo: float, width: float) -> None:
    part = Partition.even("x", lo, lo + width, tuple(f"s{i}" for i in range(n)))
    mu = part.grades(np.array([x]))[0]
    assert np.all(mu >= 0.0) and np.all(mu <= 1.0)
    assert mu.sum() == pytest.approx(1.0, abs=1e-9)
    assert np.count_nonzero(mu > 1e-12) <= 2  # at most two neighbouring sets


@settings(max_examples=200, deadline=None)
@given(x=finite_or_inf)
def test_table_5_6_voltage_sets_partition_of_unity(x: float) -> None:
    """The shipped voltage triangles have their feet at the neighbouring peaks, so they sum to 1 too."""
    assert voltage_partition().grades(np.array([x]))[0].sum() == pytest.approx(1.0, abs=1e-9)


def _dense(part: Partition, x: float) -> np.ndarray:
    out = np.zeros(part.size)
    for j, m in part.grades_scalar(x):
        out[j] = m
    return out


@settings(max_examples=300, deadline=None)
@given(x=finite_or_inf, n=st.integers(min_value=1, max_value=8))
def test_grades_scalar_agrees_with_grades_even(x: float, n: int) -> None:
    part = Partition.even("slip", 0.0, 80.0, tuple(f"s{i}" for i in range(n)))
    scalar = part.grades_scalar(x)
    assert all(m > 0.0 for _, m in scalar)  # only non-zero grades are returned
    assert [j for j, _ in scalar] == sorted(j for j, _ in scalar)
    np.testing.assert_allclose(_dense(part, x), part.grades(np.array([x]))[0], rtol=0, atol=1e-12)


@settings(max_examples=300, deadline=None)
@given(x=st.one_of(finite_or_inf, st.sampled_from([p[1] for _, p in VOLTAGE_SETS])), shoulders=st.booleans())
def test_grades_scalar_agrees_with_grades_explicit(x: float, shoulders: bool) -> None:
    part = voltage_partition(shoulders)
    np.testing.assert_allclose(_dense(part, x), part.grades(np.array([x]))[0], rtol=0, atol=1e-12)


@pytest.mark.parametrize(("x", "expected"), SLIP_TABLE)
def test_grades_scalar_table(x: float, expected: list[float]) -> None:
    assert _dense(SLIP, x) == pytest.approx(expected, abs=1e-12)
