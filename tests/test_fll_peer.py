"""The FLL export runs in pyfuzzylite and gives nfgrip's outputs (peer test).

pyfuzzylite 8 needs numpy < 2, so this runs in its own environment (``.ci/peer``); in the main suite
it is skipped.  Each shipped rule base with two or three inputs is exported through the CLI, imported
with ``fl.FllImporter`` and evaluated, vectorised and point by point, on seeded random points over
the inputs' ranges, points outside the ranges and the exact set peaks; the outputs must equal
``net.forward`` (and ``net.evaluate``) within 1e-9.  Synthetic rule bases cover what the shipped
ones do not: output-set widths (areas folded into the rule weights), explicit triangles without
shoulders, zero-confidence and uncovered cells (fuzzylite's NaN replaced by the default), and an
output range.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import pytest
from typer.testing import CliRunner

from nfgrip_cli.build import network_from_spec
from nfgrip_cli.cli import app
from nfgrip_cli.fuzzy import FuzzyNetwork
from nfgrip_cli.specs import load_spec

fl = pytest.importorskip("fuzzylite", reason="pyfuzzylite not installed: the peer test runs via .ci/peer")

pytestmark = pytest.mark.peer

RULEBASES = Path(__file__).resolve().parent.parent / "rulebases"
PEER_FILES = [
    "table-5.1-supervised",
    "table-5.1-reinforcement",
    "table-5.1-hybrid",
    "table-5.2",
    "table-5.3",
    "table-5.4",
    "table-5.6",
]
TOL = 1e-9
N_RANDOM = 1000
N_OUTSIDE = 200


def export(path: Path) -> str:
    result = CliRunner().invoke(app, ["export", "fll", str(path)])
    assert result.exit_code == 0, result.stderr
    return result.stdout


def load_net(path: Path) -> FuzzyNetwork:
    return network_from_spec(load_spec(path, expect="rulebase").spec)


def sample_points(net: FuzzyNetwork, seed: int) -> np.ndarray:
    """(B, n): uniform in range; outside it (one coordinate, or all); the grid of peaks and range ends."""
    rng = np.random.default_rng(seed)
    inside = np.stack([rng.uniform(p.lo, p.hi, N_RANDOM) for p in net.inputs], axis=1)
    beyond = np.stack(
        [
            np.where(
                rng.random(N_OUTSIDE) < 0.5,
                rng.uniform(p.lo - (p.hi - p.lo), p.lo, N_OUTSIDE),
                rng.uniform(p.hi, p.hi + (p.hi - p.lo), N_OUTSIDE),
            )
            for p in net.inputs
        ],
        axis=1,
    )
    half = N_OUTSIDE // 2
    one = np.arange(half)
    col = rng.integers(0, net.n_inputs, half)
    beyond[:half] = inside[:half]
    beyond[one, col] = np.where(rng.random(half) < 0.5, [net.inputs[j].lo - 1.0 for j in col], 1e9)
    axes = [np.unique(np.concatenate([p.lo + p.points[:, 1] * (p.hi - p.lo), [p.lo, p.hi]])) for p in net.inputs]
    grid = np.stack([g.reshape(-1) for g in np.meshgrid(*axes, indexing="ij")], axis=1)
    return np.concatenate([inside, beyond, grid])


def fuzzylite_batch(engine: Any, net: FuzzyNetwork, X: np.ndarray) -> np.ndarray:
    for name, col in zip(net.input_names, X.T, strict=True):
        engine.input_variable(name).value = col.copy()
    engine.process()
    return np.asarray(engine.output_variable(net.output_name).value, dtype=float).reshape(-1)


def fuzzylite_point(engine: Any, net: FuzzyNetwork, row: np.ndarray) -> float:
    for name, v in zip(net.input_names, row, strict=True):
        engine.input_variable(name).value = float(v)
    engine.process()
    return float(np.asarray(engine.output_variable(net.output_name).value).reshape(-1)[-1])


def check_agreement(path: Path, seed: int) -> float:
    net = load_net(path)
    engine = fl.FllImporter().from_string(export(path))
    errors: list[str] = []
    assert engine.is_ready(errors), errors
    X = sample_points(net, seed)
    expected = net.forward(X)
    got = fuzzylite_batch(engine, net, X)
    assert got.shape == expected.shape
    assert not np.isnan(got).any()
    diff = np.abs(got - expected)
    worst = int(np.argmax(diff))
    assert diff.max() <= TOL, f"{path.name}: max |fuzzylite - nfgrip| = {diff.max():.3g} at {X[worst]}"
    scalar = np.array([net.evaluate(*row) for row in X])
    np.testing.assert_allclose(scalar, expected, rtol=0, atol=TOL)
    rng = np.random.default_rng(seed + 1)
    for i in rng.choice(len(X), 40, replace=False):
        assert abs(fuzzylite_point(engine, net, X[i]) - expected[i]) <= TOL, X[i]
    return float(diff.max())


@pytest.mark.parametrize("name", PEER_FILES)
def test_shipped_rulebase_agrees_with_fuzzylite(name: str) -> None:
    check_agreement(RULEBASES / f"{name}.yaml", seed=sum(map(ord, name)))


SYNTHETIC = """\
kind: rulebase
name: synthetic
source: "test: widths, explicit triangles without shoulders, gaps"
inputs:
  - {name: a, unit: mm, range: [-3, 7], sets: [N, Z, P]}
  - name: b
    range: [10, 30]
    shoulders: false
    sets:
      - {name: LO, points: [10, 10, 18]}
      - {name: MID, points: [12, 19, 26]}
      - {name: HI, points: [20, 30, 30]}
output:
  name: y
  sets: {NEG: {centre: -2, width: 0.5}, ZER: {centre: 0, width: 2}, POS: {centre: 3, width: 1}}
  RANGE
rules:
  - if: {a: N, b: LO}
    then: {NEG: 0.7, ZER: 0.3}
  - if: {a: N, b: MID}
    then: {NEG: 0.0, ZER: 0.0}
  - if: {a: Z, b: LO}
    then: {ZER: 0.5, POS: 0.5}
  - if: {a: Z, b: HI}
    then: {POS: 1.0}
  - if: {a: P, b: MID}
    then: {NEG: 0.2, POS: 0.8}
  - if: {a: P, b: HI}
    then: {ZER: 0.1, POS: 0.9}
"""


@pytest.mark.parametrize(
    ("out_range", "fallback"),
    [("", 0.0), ("range: [0.5, 2.5]", 0.5)],
    ids=["no-output-range", "output-range"],
)
def test_synthetic_rulebase_agrees_with_fuzzylite(tmp_path: Path, out_range: str, fallback: float) -> None:
    path = tmp_path / "synthetic.yaml"
    path.write_text(SYNTHETIC.replace("RANGE", out_range), encoding="utf-8")
    net = load_net(path)
    assert not net.covered().all() and (net.areas != 1).any()
    # only a zero-confidence or an uncovered cell fires: the fallback (clipped to the output range) in both
    engine = fl.FllImporter().from_string(export(path))
    X = np.array([[-3.0, 19.0], [2.0, 19.0], [7.0, 10.0], [-10.0, 25.0]])
    np.testing.assert_array_equal(net.forward(X), fallback)
    np.testing.assert_allclose(fuzzylite_batch(engine, net, X), net.forward(X), rtol=0, atol=TOL)
    check_agreement(path, seed=7)
