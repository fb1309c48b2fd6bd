"""Invariants, checked with hypothesis on generated inputs.

* the YAML loader, fed random mutations of every shipped file, raises nothing but ``SpecError``
  and stays within a time budget;
* memberships: in [0, 1] for every finite input; evenly spaced sets sum to 1;
* the network's output lies in the hull of the output centres (every cell covered);
* confidences stay on each rule's simplex after any learning update;
* the plant keeps force >= 0 and the finger travel within its stops, whatever the voltage;
* a rollout's metrics do not depend on how the batch is split.
"""

from __future__ import annotations

import time
import warnings
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st

from nfgrip_cli.build import network_from_spec, setup_from_scenario
from nfgrip_cli.errors import SpecError
from nfgrip_cli.fuzzy import FuzzyNetwork, Partition
from nfgrip_cli.learn.confidences import from_scratch
from nfgrip_cli.learn.supervised import SupervisedParams, train_supervised
from nfgrip_cli.sim.metrics import compute_metrics
from nfgrip_cli.sim.rollout import rollout
from nfgrip_cli.specs import load_spec
from nfgrip_cli.specs.scenario import ScenarioSpec

REPO = Path(__file__).resolve().parent.parent
SHIPPED = sorted((REPO / "rulebases").glob("*.yaml")) + sorted((REPO / "scenarios").glob("*.yaml"))
TRAINING = "kind: training\nname: t\nsupervised: {eta: 0.5, max_epochs: 10}\nrecord: {trials: 3}\n"

finite = st.floats(allow_nan=False, allow_infinity=False, min_value=-1e12, max_value=1e12)
FAST = settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])


# --------------------------------------------------------------------------- loader fuzzing
def _sources() -> list[str]:
    return [p.read_text(encoding="utf-8") for p in SHIPPED] + [TRAINING]


SOURCES = _sources()
SNIPPETS = [
    "&a",
    "*a",
    "[",
    "]",
    "{",
    "}",
    ":",
    "- ",
    "\n",
    "  ",
    "'",
    '"',
    "!!python/object:os.system",
    "!!binary",
    ".inf",
    "-.nan",
    "1e999",
    "-0.0",
    "true",
    "~",
    "0x1F",
    "2020-02-30",
    "9" * 5000,
    "<<: *a",
    "? ",
    "|",
    ">",
    "\t",
    "\x00",
    "\ufeff",
    "%YAML 1.1\n---\n",
    "...\n",
    "---\n",
    "&a [*a]",
    "[" * 200,
    "{a: " * 150,
]


@st.composite
def mutated(draw: st.DrawFn) -> str:
    text = draw(st.sampled_from(SOURCES))
    for _ in range(draw(st.integers(1, 6))):
        i = draw(st.integers(0, len(text)))
        op = draw(st.sampled_from(["insert", "delete", "replace", "duplicate"]))
        if op == "insert":
            text = text[:i] + draw(st.one_of(st.sampled_from(SNIPPETS), st.text(max_size=8))) + text[i:]
        elif op == "delete":
            text = text[:i] + text[i + draw(st.integers(1, 40)) :]
        elif op == "replace":
            text = text[:i] + draw(st.sampled_from(SNIPPETS)) + text[i + draw(st.integers(1, 10)) :]
        else:
            j = draw(st.integers(i, min(len(text), i + 200)))
            text = text[:j] + text[i:j] * draw(st.integers(1, 20)) + text[j:]
    return text


@pytest.mark.slow
@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(text=mutated())
def test_loader_on_mutated_files_raises_only_spec_errors_within_budget(
    tmp_path_factory: pytest.TempPathFactory, text: str
) -> None:
    f = tmp_path_factory.mktemp("fuzz") / "f.yaml"
    f.write_bytes(text.encode("utf-8", errors="surrogatepass"))
    t0 = time.perf_counter()
    try:
        load_spec(f)
    except SpecError as e:
        assert e.problems and all(line.startswith(str(f)) for line in str(e).splitlines())
    assert time.perf_counter() - t0 < 5.0


# --------------------------------------------------------------------------- memberships
@FAST
@given(n=st.integers(1, 12), lo=st.floats(-1e6, 1e6), width=st.floats(1e-3, 1e6), x=st.lists(finite, max_size=20))
def test_even_memberships_sum_to_one_and_lie_in_the_unit_interval(n: int, lo: float, width: float, x: list) -> None:
    part = Partition.even("x", lo, lo + width, tuple(f"S{i}" for i in range(n)))
    xs = np.array(x + [lo, lo + width, lo + width / 2, lo - 1, lo + width + 1])
    mu = part.grades(xs)
    assert mu.shape == (len(xs), n)
    assert np.all((mu >= 0) & (mu <= 1))
    np.testing.assert_allclose(mu.sum(axis=1), 1.0, rtol=0, atol=1e-12)


@FAST
@given(
    pts=st.lists(st.tuples(st.floats(0, 1), st.floats(0, 1), st.floats(0, 1)), min_size=1, max_size=6),
    shoulders=st.booleans(),
    x=st.lists(finite, min_size=1, max_size=20),
)
def test_explicit_memberships_lie_in_the_unit_interval(pts: list, shoulders: bool, x: list) -> None:
    tri = np.array([sorted(p) for p in pts]) * 100.0
    assume(np.all(tri[:, 0] < tri[:, 2]))
    part = Partition.explicit("x", 0.0, 100.0, tuple(f"S{i}" for i in range(len(tri))), tri, shoulders)
    mu = part.grades(np.array(x))
    assert np.all(np.isfinite(mu)) and np.all((mu >= 0) & (mu <= 1))


def test_a_subnormal_side_gives_the_grades_without_an_overflow() -> None:
    # found by the property above: a side 5e-324 wide overflowed the fast quotient (the grades were right)
    pts = np.array([[0.0, 5e-324, 0.5], [0.25, 0.5, 0.5 + 5e-324]])
    part = Partition("x", 0.0, 1.0, ("A", "B"), pts, shoulders=False)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        mu = part.grades(np.array([0.0, 0.25, 0.5, 0.75]))
    np.testing.assert_array_equal(mu, [[0.0, 0.0], [0.5, 0.0], [0.0, 1.0], [0.0, 0.0]])


# --------------------------------------------------------------------------- network output
def _network(seed: int, n_sets: tuple[int, ...], centres: list[float]) -> FuzzyNetwork:
    rb = load_spec(REPO / "rulebases" / "table-5.1-supervised.yaml").spec
    base = network_from_spec(rb)
    parts = tuple(Partition.even(f"x{i}", 0.0, 10.0, tuple(f"S{j}" for j in range(n))) for i, n in enumerate(n_sets))
    K = len(centres)
    P = int(np.prod(n_sets))
    net = FuzzyNetwork(
        parts,
        "y",
        tuple(f"O{k}" for k in range(K)),
        np.array(centres),
        np.ones(K),
        np.zeros((P, K)),
        np.ones((P, K), dtype=bool),
        None,
        base.output_unit,
    )
    return from_scratch(net, "random", np.random.default_rng(seed))


@pytest.mark.slow
@FAST
@given(
    seed=st.integers(0, 2**32 - 1),
    n_sets=st.lists(st.integers(1, 5), min_size=1, max_size=3).map(tuple),
    centres=st.lists(st.floats(-100, 100), min_size=1, max_size=6),
    x=st.lists(st.floats(-50, 60), min_size=3, max_size=3),
)
def test_network_output_lies_in_the_hull_of_the_centres(seed: int, n_sets: tuple, centres: list, x: list) -> None:
    net = _network(seed, n_sets, centres)
    X = np.array([x[: len(n_sets)]])
    y = net.forward(X)
    assert min(centres) - 1e-9 <= y[0] <= max(centres) + 1e-9


# --------------------------------------------------------------------------- learning keeps the simplex
@pytest.mark.slow
@FAST
@given(
    seed=st.integers(0, 2**32 - 1),
    eta=st.floats(1e-3, 100),
    momentum=st.floats(0, 0.99),
    projection=st.sampled_from(["simplex", "renormalise"]),
    mode=st.sampled_from(["batch", "online"]),
    epochs=st.integers(1, 3),
)
def test_confidences_stay_on_each_rules_simplex(
    seed: int, eta: float, momentum: float, projection: str, mode: str, epochs: int
) -> None:
    rng = np.random.default_rng(seed)
    net = _network(seed, (3, 2), [-1.0, 0.0, 2.0, 5.0])
    # a random mask: each rule may use some of the output sets (at least one)
    mask = rng.random(net.weights.shape) < 0.6
    mask[np.arange(mask.shape[0]), rng.integers(0, mask.shape[1], mask.shape[0])] = True
    net = net.with_weights(np.where(mask, net.weights, 0.0))
    net = FuzzyNetwork(net.inputs, net.output_name, net.output_names, net.centres, net.areas, net.weights, mask)
    X = rng.uniform(-1, 11, size=(40, 2))
    y = rng.uniform(-5, 8, size=40)
    params = SupervisedParams(
        eta=eta,
        momentum=momentum,
        target_mse=0.0,
        max_epochs=epochs,
        mode=mode,
        projection=projection,  # type: ignore[arg-type]
    )
    W = train_supervised(net, X, y, params, np.random.default_rng(seed)).network.weights
    assert np.all(W >= 0) and np.all(W <= 1)
    assert np.all(W[~mask] == 0)
    np.testing.assert_allclose(W.sum(axis=1), 1.0, atol=1e-9)


# --------------------------------------------------------------------------- plant and rollout
def _scenario(mass: float, pulse: float, noise: bool) -> ScenarioSpec:
    data: dict = {
        "kind": "scenario",
        "name": "h",
        "duration_s": 1.6,
        "liftoff_s": 0.3,
        "object": {"mass_kg": mass},
        "disturbances": {
            "pulses": [{"start_s": 0.8, "width_s": 0.004, "force_n": pulse}],
            "acceleration": {"points": [[1.0, 0.0], [1.2, 15.0], [1.4, -15.0], [1.5, 0.0]]},
        },
    }
    if noise:
        data["faults"] = [{"sensor": "force", "kind": "noise", "value": 50.0}]
    return ScenarioSpec.model_validate(data)


@settings(max_examples=12, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    mass=st.floats(0.01, 2.0),
    pulse=st.floats(-50, 50),
    seed=st.integers(0, 2**32 - 1),
    batch=st.integers(1, 4),
)
def test_plant_keeps_force_nonnegative_and_fingers_within_their_stops(
    mass: float, pulse: float, seed: int, batch: int
) -> None:
    setup = setup_from_scenario(_scenario(mass, pulse, noise=True))
    rng = np.random.default_rng(seed)

    def random_voltage(readings: dict) -> np.ndarray:  # anything from -limit to +limit, any order
        return rng.choice([-1.0, 1.0, 0.3, -0.2], size=len(readings["force"])) * setup.gripper.voltage_limit_v

    tr = rollout(setup, random_voltage, batch=batch, rng=np.random.default_rng(seed))
    x_max = setup.gripper.gap_mm + setup.gripper.max_squeeze_mm
    assert np.all(tr.force_true_mn >= 0)
    assert np.all(tr.finger_travel_mm >= 0) and np.all(tr.finger_travel_mm <= x_max + 1e-9)


@settings(max_examples=6, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(mass=st.floats(0.03, 0.3), pulse=st.floats(-20, 20), split=st.integers(1, 3))
def test_rollout_metrics_do_not_depend_on_splitting_the_batch(mass: float, pulse: float, split: int) -> None:
    spec = load_spec(REPO / "rulebases" / "table-5.1-supervised.yaml").spec
    from nfgrip_cli.sim.controllers import network_controller

    ctrl = network_controller(network_from_spec(spec))
    setup = setup_from_scenario(_scenario(mass, pulse, noise=False))  # deterministic: every run the same
    whole = compute_metrics(rollout(setup, ctrl, batch=4), setup)
    parts = [compute_metrics(rollout(setup, ctrl, batch=b), setup) for b in (split, 4 - split)]
    parts.append(compute_metrics(rollout(setup, ctrl, batch=1), setup))  # the scalar path too
    for m in parts:
        for i in range(len(m.outcome)):
            assert m.outcome[i] == whole.outcome[0]
            for name in ("slip_total_mm", "peak_force_mn", "mean_force_mn", "time_ok_s", "control_effort_vs"):
                np.testing.assert_allclose(getattr(m, name)[i], getattr(whole, name), rtol=1e-9, atol=1e-12)
