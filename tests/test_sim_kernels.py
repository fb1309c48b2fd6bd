"""The batched simulator's compiled kernels (sim/kernels.py) against the numpy code they stand in for, bit for bit:
the exact batched inference, the plant's physics step and macro step, whole control periods through ``Sim``,
whole rollouts of the shipped scenarios with noise and faults, and ``nfgrip simulate``'s output."""

from __future__ import annotations

import dataclasses
import math
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from test_cli import run

from nfgrip_cli.build import load_controller, network_from_spec, setup_from_scenario
from nfgrip_cli.fuzzy.hierarchy import Hierarchy
from nfgrip_cli.fuzzy.membership import Partition
from nfgrip_cli.plant import Fault, GripperParams, ObjectParams, Pulse, SensorParams, accel_blocks
from nfgrip_cli.plant.gripper import PlantState, advance, advance_period_where, prepare
from nfgrip_cli.plant.ops import SCALAR
from nfgrip_cli.resources import resolve
from nfgrip_cli.sim import Sim, SimSetup, Trace, jit, rollout
from nfgrip_cli.sim.controllers import (
    NetworkController,
    StackedForward,
    exact_forward,
    forward_layout,
    network_controller,
    numpy_forward,
)
from nfgrip_cli.sim.observation import scalar_state
from nfgrip_cli.sim.rollout import kernel_coeffs
from nfgrip_cli.sim.setup import Action
from nfgrip_cli.specs import load_spec

kernels = pytest.importorskip("nfgrip_cli.sim.kernels")

SPECIAL = [0.0, -0.0, 1e300, -1e300, np.inf, -np.inf, np.nan, 1e-300, 5e-324]
REPO = Path(__file__).resolve().parents[1]
SCENARIOS = sorted(p.stem for p in (REPO / "scenarios").glob("*.yaml"))


def bits(a: object) -> bytes:
    return np.ascontiguousarray(a).tobytes()


def net(name: str):  # type: ignore[no-untyped-def]
    return network_from_spec(load_spec(resolve(name, "rulebases"), expect="rulebase").spec)


def _models() -> list[object]:
    h = Hierarchy(net("table-5.4"), net("table-5.5"))
    return [
        net("table-5.1-supervised"),
        net("table-5.3"),
        net("table-5.5"),  # one input: as many cells as sets
        net("table-5.6"),
        h,
        Hierarchy(h.a, h.b, (-5.0, 5.0)),
        Hierarchy(dataclasses.replace(h.a, output_range=(-1.0, 0.5)), h.b, (0.0, 2.0)),
    ]


MODELS = _models()


def _confidences(model, rng: np.random.Generator):  # type: ignore[no-untyped-def]
    """The model with random confidences (rows on their simplices, some rows all zero: nothing fires)."""
    blocks = []
    for w, m in zip(model.weight_blocks, model.mask_blocks, strict=True):
        r = rng.random(w.shape) * m
        r[rng.random(w.shape[0]) < 0.2] = 0.0
        blocks.append(r / np.maximum(r.sum(axis=1, keepdims=True), 1e-300))
    return model.with_weight_blocks(blocks)


def _inputs(rng: np.random.Generator, rows: int, n: int, awkward: bool) -> np.ndarray:
    X = rng.uniform(-0.2, 1.2, (rows, n)) * rng.choice([1.0, 20.0, 80.0, 2500.0, 30.0], (rows, n))
    X[rng.random((rows, n)) < 0.1] = 0.0
    X[rng.random((rows, n)) < 0.1] = -0.0
    if awkward:
        pick = rng.random((rows, n)) < 0.2
        X[pick] = rng.choice(np.array(SPECIAL), size=int(pick.sum()))
    return X


@settings(max_examples=150, deadline=None)
@given(st.integers(0, len(MODELS) - 1), st.integers(1, 40), st.integers(0, 2**31 - 1), st.booleans(), st.booleans())
def test_exact_forward_is_the_numpy_one(which: int, rows: int, seed: int, awkward: bool, shipped: bool) -> None:
    """Random rows (in and beyond the ranges; zeros of both signs; with ``awkward`` inf, NaN, huge, tiny),
    the shipped confidences or random ones."""
    rng = np.random.default_rng(seed)
    model = MODELS[which] if shipped else _confidences(MODELS[which], rng)
    X = _inputs(rng, rows, len(model.input_names), awkward)
    with np.errstate(invalid="ignore", over="ignore"):
        want = numpy_forward(model, X)
    lay = forward_layout(model)
    assert lay is not None
    assert bits(lay.run(kernels, X)) == bits(want)


@settings(max_examples=100, deadline=None)
@given(st.integers(0, len(MODELS) - 1), st.integers(1, 30), st.integers(0, 2**31 - 1), st.booleans())
def test_firing_is_the_networks(which: int, rows: int, seed: int, awkward: bool) -> None:
    """Each block's firing strengths (the grades, then the products), zeros' signs included: inputs at the
    ends of the ranges and at -0.0 give ``-0.0`` grades where numpy's conventions say so."""
    rng = np.random.default_rng(seed)
    model = MODELS[which]
    X = _inputs(rng, rows, len(model.input_names), awkward)
    X[rng.random(X.shape) < 0.2] = -0.0
    lay = forward_layout(model)
    assert lay is not None
    in_lo, in_hi, n_sets, set_a, set_da, set_c, set_dc, first, n_inputs = lay.inputs
    F = np.full((lay.num.shape[2] + 1, rows), 7.0)  # a row past the widest block's cells: never written
    G, u = np.empty((set_a.shape[1], rows)), np.empty(rows)
    for k, block in enumerate(model.blocks):
        with np.errstate(invalid="ignore"):
            want = block.firing(X[:, first[k] : first[k] + n_inputs[k]])
        P = kernels.firing(X, first[k], n_inputs[k], in_lo, in_hi, n_sets, set_a, set_da, set_c, set_dc, F, G, u)
        assert want.shape[1] == P
        assert bits(F[:P].T) == bits(want)
        assert (F[lay.num.shape[2]] == 7.0).all()


@pytest.mark.parametrize("which", [0, 2, 4])
def test_stacked_models_on_the_kernel_are_the_numpy_ones(which: int, monkeypatch: pytest.MonkeyPatch) -> None:
    """StackedForward: row b with model b's confidences, on the kernel and on numpy."""
    rng = np.random.default_rng(which)
    models = [_confidences(MODELS[which], rng) for _ in range(9)]
    X = _inputs(rng, 9, len(models[0].input_names), False)
    monkeypatch.setenv("NFGRIP_NO_JIT", "1")
    want = StackedForward(models)(X)
    monkeypatch.setenv("NFGRIP_NO_JIT", "0")
    stacked = StackedForward(models)
    assert bits(stacked(X)) == bits(want)
    assert stacked._layout not in (None, False)  # it ran on the kernel
    for b in range(9):
        assert bits(exact_forward(models[b], X[b : b + 1])) == bits(want[b : b + 1])


def test_an_irregular_set_runs_on_numpy() -> None:
    """A set with a vertical inner side takes Partition's general formula, which the kernel does not have."""
    base = MODELS[0]
    p = base.inputs[0]
    pts = p.points.copy() * (p.hi - p.lo) + p.lo
    pts[1, 0] = pts[1, 1]  # the second set's left side vertical
    odd = Partition.explicit(p.name, p.lo, p.hi, p.names, pts, p.shoulders, p.unit)
    model = dataclasses.replace(base, inputs=(odd, *base.inputs[1:]))
    assert forward_layout(model) is None
    X = _inputs(np.random.default_rng(0), 50, 2, False)
    assert bits(exact_forward(model, X)) == bits(numpy_forward(model, X))


# ---------------------------------------------------------------- the plant


def _params(rng: np.random.Generator, B: int, per_element: bool) -> tuple[GripperParams, ObjectParams]:
    if not per_element:
        return GripperParams(), ObjectParams()

    def vary(value: float, spread: float) -> np.ndarray:
        return value * (1.0 + spread * rng.uniform(-1.0, 1.0, B))

    g = GripperParams(tau_s=vary(0.035, 0.3), gap_mm=vary(5.0, 0.2), stiffness_n_per_mm=vary(1.0, 0.3))
    mu_k = vary(0.87, 0.1)
    return g, ObjectParams(mass_kg=vary(0.1, 0.5), mu_static=mu_k + 0.04, mu_kinetic=mu_k, crush_force_n=vary(4.0, 0.2))


def _choose(rng: np.random.Generator, share: float, options: list[float], default: np.ndarray) -> np.ndarray:
    pick = rng.random(default.shape) < share
    return np.where(pick, rng.choice(np.array(options), default.shape), default)


def _state(rng: np.random.Generator, B: int) -> PlantState:
    """States near every threshold: travel limits, contact, signed zeros, the finger length, the crush force."""
    x = _choose(rng, 0.4, [0.0, -0.0, 5.0, 25.0, 24.9999, 9.0, 9.0000001, 1e-10], rng.uniform(-0.5, 26.0, B))
    v = _choose(rng, 0.3, [0.0, -0.0, 17.5, -17.5], rng.uniform(-20.0, 20.0, B))
    u = _choose(rng, 0.4, [0.0, -0.0], rng.normal(0.0, 0.05, B))
    s = _choose(rng, 0.3, [0.0, -0.0, 0.0299999, -0.03, 0.03], rng.normal(0.0, 0.01, B))
    path = _choose(rng, 0.2, [0.0], np.abs(rng.normal(0.0, 5.0, B)))
    force = rng.uniform(0.0, 5.0, B)
    dropped = rng.random(B) < 0.2
    crushed = rng.random(B) < 0.2
    dropped_at = np.where(dropped, rng.uniform(0.0, 1.0, B), np.nan)
    crushed_at = np.where(crushed, rng.uniform(0.0, 1.0, B), np.nan)
    return PlantState(x, v, u, s, path, force, dropped, dropped_at, crushed, crushed_at)


def _per_step(rng: np.random.Generator, B: int, options: list[float], spread: float) -> float | np.ndarray:
    """A shared Python float or a per-element array."""
    if rng.random() < 0.5:
        return float(_choose(rng, 0.5, options, rng.uniform(-spread, spread, 1))[0])
    return _choose(rng, 0.5, options, rng.uniform(-spread, spread, B))


def _kernel_state(st: PlantState) -> list[np.ndarray]:
    return [np.array(getattr(st, f), copy=True) for f in PlantState.__slots__]


def _work(B: int) -> tuple[np.ndarray, np.ndarray]:
    return np.zeros((8, B)), np.zeros((6, B), dtype=bool)


def _assert_states(got: list[np.ndarray], want: PlantState, where: object = None) -> None:
    for f, arr in zip(PlantState.__slots__, got, strict=True):
        w = np.broadcast_to(np.asarray(getattr(want, f)), arr.shape)
        assert bits(arr.astype(w.dtype)) == bits(w), (f, where, arr, w)


@settings(max_examples=300, deadline=None)
@given(st.integers(1, 12), st.integers(0, 2**31 - 1), st.booleans())
def test_the_physics_step_is_the_numpy_one(B: int, seed: int, per_element: bool) -> None:
    """``advance`` of a whole batch: the batch's any/all tests decide the where/minimum calls, as numpy's."""
    rng = np.random.default_rng(seed)
    g, o = _params(rng, B, per_element)
    dt, t = 0.001, 1.0
    c = prepare(g, o, dt)
    state = _state(rng, B)
    volt = _choose(rng, 0.3, [0.0, -0.0, 5.0, -5.0, 6.0], rng.uniform(-6.0, 6.0, B))
    acc = _per_step(rng, B, [0.0, -9.81, 20.0], 30.0)
    fext = _per_step(rng, B, [0.0, 10.0, -10.0, 2.0], 3.0)
    lift = _per_step(rng, B, [0.5, 1.0, 1.0005, 2.0], 2.0)
    want = advance(c, state, volt, acc, fext, t, liftoff_s=lift)
    got = _kernel_state(state)
    x, v, u, s, path, force, dropped, dropped_at, crushed, crushed_at = got
    args = (volt, np.atleast_1d(acc), np.atleast_1d(fext), t, dt, np.atleast_1d(np.asarray(lift, dtype=float)))
    C = kernel_coeffs(c, B)
    kernels.advance(
        np.arange(B), C, x, v, u, s, path, force, dropped, dropped_at, crushed, crushed_at, *args, *_work(B)
    )
    _assert_states(got, want)
    # one element at a time (the few that need the physics steps in Sim): the scalar backend's step
    c1 = prepare(g, o, dt, scalar=True) if not per_element else None
    for b in range(B) if c1 is not None else ():
        one = _kernel_state(state)
        x, v, u, s, path, force, dropped, dropped_at, crushed, crushed_at = one
        member = np.array([b])
        kernels.advance(member, C, x, v, u, s, path, force, dropped, dropped_at, crushed, crushed_at, *args, *_work(B))
        a_b = args[1][b if args[1].size > 1 else 0]
        f_b = args[2][b if args[2].size > 1 else 0]
        l_b = args[5][b if args[5].size > 1 else 0]
        ref = advance(
            c1, scalar_state(_slice(state, b)), float(volt[b]), float(a_b), float(f_b), t, liftoff_s=float(l_b)
        )
        assert c1.ops is SCALAR
        _assert_states([arr[b : b + 1] for arr in one], ref, b)


def _slice(state: PlantState, b: int) -> PlantState:
    return PlantState(*(np.asarray(getattr(state, f))[b : b + 1] for f in PlantState.__slots__))


@settings(max_examples=300, deadline=None)
@given(st.integers(1, 12), st.integers(0, 2**31 - 1), st.booleans())
def test_the_macro_step_is_the_numpy_one(B: int, seed: int, per_element: bool) -> None:
    rng = np.random.default_rng(seed)
    g, o = _params(rng, B, per_element)
    cp = prepare(g, o, 0.017)
    state = _state(rng, B)
    volt = _choose(rng, 0.4, [0.0, -0.0, 5.0, -5.0], rng.uniform(-5.0, 5.0, B))
    state.v_mm_s[rng.random(B) < 0.3] = 0.0  # at rest: with V = 0 the macro step holds anywhere
    g_max = np.abs(_per_step(rng, B, [9.81, 29.81], 30.0))  # the period's largest |g + a| and |F_ext|
    f_max = np.abs(_per_step(rng, B, [0.0, 10.0], 3.0))
    supported = bool(rng.random() < 0.3) if rng.random() < 0.5 else rng.random(B) < 0.5
    nxt, ok = advance_period_where(cp, state, volt, g_max, f_max, supported)
    x, v, force, got_ok = np.empty(B), np.empty(B), np.empty(B), np.empty(B, dtype=bool)
    n_ok = kernels.advance_period_where(
        kernel_coeffs(cp, B), state.x_mm, state.v_mm_s, state.u_m_s, state.dropped, state.crushed, volt,
        np.atleast_1d(g_max), np.atleast_1d(f_max), np.atleast_1d(supported), x, v, force, got_ok,
    )  # fmt: skip
    assert bits(x) == bits(nxt.x_mm) and bits(v) == bits(nxt.v_mm_s) and bits(force) == bits(nxt.force_N)
    assert bits(got_ok) == bits(np.broadcast_to(ok, (B,))) and n_ok == int(np.count_nonzero(ok))


# ---------------------------------------------------------------- whole periods and rollouts


@settings(max_examples=150, deadline=None)
@given(st.integers(1, 14), st.integers(0, 2**31 - 1), st.booleans(), st.booleans())
def test_a_control_period_is_the_numpy_one(B: int, seed: int, varied: bool, limited: bool) -> None:
    """``Sim``'s plant over one period from states near every threshold (signed zeros included): the macro
    step where it holds, the few others one by one or everyone's physics steps and the merge — as numpy
    decides and computes them, and the macro-step counters."""
    rng = np.random.default_rng(seed)
    sim = Sim(_setups(rng, B, varied), scalar=False)
    assert sim._kern is kernels
    k = int(rng.integers(0, sim.n_steps))
    j0 = k * sim.n_sub
    prev = _state(rng, B)
    stuck = rng.random(B) < 0.4
    prev.u_m_s[stuck] = rng.choice(np.array([0.0, -0.0]), int(stuck.sum()))
    prev.x_mm[stuck] = rng.uniform(6.0, 8.0, int(stuck.sum()))  # in contact, holding: frozen, or the macro step
    v = np.where(rng.random(B) < 0.4, rng.choice(np.array([0.0, -0.0]), B), rng.uniform(-5.0, 5.0, B))
    prev.v_mm_s[rng.random(B) < 0.3] = 0.0
    acc, g_max, offset = sim._accel, sim._g_max[k], 0
    if limited:
        sim._limit = rng.uniform(0.0, 15.0, B)
        acc, g_max = sim._accel_block(j0)
        offset = j0
    got = []
    for period in (sim._numpy_period, sim._kernel_period):
        sim.macro_periods = sim.macro_element_periods = 0
        st_ = period(prev, v, acc, offset, g_max, k, j0)
        got.append(
            [bits(getattr(st_, f)) for f in PlantState.__slots__] + [sim.macro_periods, sim.macro_element_periods]
        )
    assert got[0] == got[1]


def _faults(rng: np.random.Generator) -> tuple[Fault, ...]:
    """A force noise, and a few faults of every kind on every sensor, some of them over windows."""
    pool = [
        Fault("force", "gain", 3.0, 0.9),
        Fault("force", "offset", -300.0, 0.5, 0.8),
        Fault("force", "stuck", math.nan, 0.7, 1.0),
        Fault("slip", "stuck", 4.0, 0.6, 0.7),
        Fault("slip", "noise", 0.5, 0.4),
        Fault("slip", "dead", start_s=1.1),
        Fault("acceleration", "noise", 0.3),
        Fault("acceleration", "stuck", math.nan, 0.9),
        Fault("force", "noise", 5.0, 0.2, 0.6),
    ]
    picked = [pool[i] for i in sorted(rng.choice(len(pool), int(rng.integers(0, 4)), replace=False))]
    return (Fault("force", "noise", 20.0), *picked)


def _setups(rng: np.random.Generator, B: int, varied: bool) -> list[SimSetup]:
    """Short trials (lift-off at 0.3 s, a knock at 0.6 s, arm moves from 0.8 s), with sensor faults shared
    by every element; per-element objects, pulses, profiles, lift-offs and faults when ``varied``."""
    out = []
    shared = _faults(rng)
    sensors = SensorParams(slip_mode=str(rng.choice(["encoder", "instant"])))
    for _ in range(B):
        mass = float(rng.choice([0.05, 0.1, 0.2])) if varied else 0.1
        knock = float(rng.choice([2.0, 10.0, 30.0])) if varied else 10.0
        high = float(rng.choice([10.0, 25.0])) if varied else 20.0
        faults = _faults(rng) if varied else shared
        out.append(
            SimSetup(
                duration_s=1.4,
                liftoff_s=float(rng.choice([0.3, 0.35])) if varied else 0.3,
                obj=ObjectParams(mass_kg=mass),
                pulses=(Pulse(0.6, 0.003, knock), Pulse(0.7, 0.002, -knock)),
                accel_points=tuple(accel_blocks([(0.8, 1.0, high), (1.05, 1.25, -high)], ramp_s=0.05)),
                faults=faults,
                sensors=sensors,
            )
        )
    return out


def _drive(sim: Sim, rng: np.random.Generator) -> list[bytes]:
    """Random actions (voltages with zeros, some arm limits), a re-grip now and then; every result's numbers."""
    out = []
    res = sim.reset(rng=[np.random.default_rng(i) for i in range(sim.batch)])
    while not res.done:
        v = np.where(rng.random(sim.batch) < 0.2, 0.0, rng.uniform(-2.0, 6.0, sim.batch))
        action: object = v
        if rng.random() < 0.2:
            action = Action(v, np.where(rng.random(sim.batch) < 0.5, np.inf, rng.uniform(0.0, 15.0, sim.batch)))
        res = sim.step(action)  # type: ignore[arg-type]
        if rng.random() < 0.03:
            res = sim.regrip(rng.random(sim.batch) < 0.5)
        st_ = res.state
        out.extend(bits(getattr(st_, f)) for f in PlantState.__slots__)
        out.extend(bits(r) for r in res.readings.values())
        out.append(bits(res.grip_state))
    out.append(f"{sim.macro_periods} {sim.macro_element_periods}".encode())
    return out


@settings(max_examples=25, deadline=None)
@given(st.integers(1, 12), st.integers(0, 2**31 - 1), st.booleans())
def test_sim_steps_on_the_kernels_are_the_numpy_steps(B: int, seed: int, varied: bool) -> None:
    """``Sim.step`` (macro step, few elements one by one, all elements' physics steps and the merge; now and
    then without the macro step) with random actions and re-grips: every state, reading and grip code, and
    the macro-step counters."""
    setups = _setups(np.random.default_rng(seed), B, varied)
    runs = {}
    for no_jit in ("0", "1"):
        with pytest.MonkeyPatch.context() as mp:
            mp.setenv("NFGRIP_NO_JIT", no_jit)
            sim = Sim(setups, scalar=False, macro_steps=seed % 4 != 0)  # B = 1 too: the array backend
            assert (sim._kern is None) == (no_jit == "1")
            runs[no_jit] = _drive(sim, np.random.default_rng(seed + 1))
    assert runs["0"] == runs["1"]


def _trace_bits(tr: Trace) -> list[bytes]:
    return [bits(getattr(tr, f.name)) for f in dataclasses.fields(Trace)]


def _rollout_both(setup: SimSetup, controller: object, batch: int, monkeypatch: pytest.MonkeyPatch) -> None:
    traces = {}
    for no_jit in ("0", "1"):
        monkeypatch.setenv("NFGRIP_NO_JIT", no_jit)
        traces[no_jit] = rollout(setup, controller, batch=batch, rng=np.random.default_rng(3))  # type: ignore[arg-type]
    for f in dataclasses.fields(Trace):
        np.testing.assert_array_equal(getattr(traces["0"], f.name), getattr(traces["1"], f.name), err_msg=f.name)
    assert _trace_bits(traces["0"]) == _trace_bits(traces["1"])


def _scenario(name: str, noise: bool = True) -> SimSetup:
    setup = setup_from_scenario(load_spec(resolve(name, "scenarios"), expect="scenario").spec)
    if noise:
        setup = dataclasses.replace(setup, faults=(*setup.faults, Fault("force", "noise", 20.0)))
    return setup


QUICK = {"standard", "sensor-failure", "standard-fault"}


@pytest.mark.parametrize("name", [pytest.param(n, marks=[] if n in QUICK else [pytest.mark.slow]) for n in SCENARIOS])
def test_rollouts_of_the_shipped_scenarios_are_the_numpy_ones(name: str, monkeypatch: pytest.MonkeyPatch) -> None:
    """Table 5.1 (i) on every shipped scenario, force noise on, its faults kept: 12 seeds as one batch."""
    _rollout_both(_scenario(name), network_controller(net("table-5.1-supervised")), 12, monkeypatch)


@pytest.mark.parametrize(("controller", "name"), [("hierarchy-5.4-5.5", "standard-fault"), ("limiter-5.6", "standard")])
def test_rollouts_of_the_section_56_controllers_are_the_numpy_ones(
    controller: str, name: str, monkeypatch: pytest.MonkeyPatch
) -> None:
    """The hierarchy (two blocks, the product) and the limiter (controller (2) and the arm's limit)."""
    _rollout_both(_scenario(name), load_controller(controller).controller, 10, monkeypatch)


def test_per_element_setups_roll_out_as_on_numpy(monkeypatch: pytest.MonkeyPatch) -> None:
    """Every element its own object, pulses, profile, lift-off and faults (per-element coefficients and inputs)."""
    setups = _setups(np.random.default_rng(7), 9, True)
    traces = {}
    for no_jit in ("0", "1"):
        monkeypatch.setenv("NFGRIP_NO_JIT", no_jit)
        traces[no_jit] = rollout(setups, NetworkController(MODELS[0]), rng=np.random.default_rng(1))
    assert _trace_bits(traces["0"]) == _trace_bits(traces["1"])


# ---------------------------------------------------------------- which code runs


def test_the_kernels_constants_are_the_numpy_codes() -> None:
    from nfgrip_cli.plant import gripper
    from nfgrip_cli.plant.sensors import FAULT_KINDS

    assert (kernels.GRAVITY_M_S2, kernels.MACRO_MARGIN) == (gripper.GRAVITY_M_S2, gripper.MACRO_MARGIN)
    assert [FAULT_KINDS.index(k) for k in ("gain", "offset", "stuck", "dead", "noise")] == [
        kernels.GAIN,
        kernels.OFFSET,
        kernels.STUCK,
        kernels.DEAD,
        kernels.NOISE,
    ]
    codes = (gripper.NOT_TOUCHING, gripper.SLIPPING, gripper.CRUSHING, gripper.OK)
    assert codes == (kernels.NOT_TOUCHING, kernels.SLIPPING, kernels.CRUSHING, kernels.OK)
    assert set(kernels.COEFFS) == set(f.name for f in dataclasses.fields(gripper.StepCoeffs)) - {"ops", "dt", "mass_kg"}


def test_the_kernels_are_the_default_and_numpy_the_fallback(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.delenv("NFGRIP_NO_JIT", raising=False)
    assert Sim(SimSetup(duration_s=0.1), 3)._kern is kernels
    assert Sim(SimSetup(duration_s=0.1), 1)._kern is None  # one plant: the scalar backend, plain Python
    assert Sim(SimSetup(duration_s=0.1), 1, scalar=False)._kern is kernels
    monkeypatch.setenv("NFGRIP_NO_JIT", "1")
    assert Sim(SimSetup(duration_s=0.1), 3)._kern is None
    monkeypatch.delenv("NFGRIP_NO_JIT")
    monkeypatch.setattr(jit, "_loaded", [None])  # as without numba: the import failed
    assert Sim(SimSetup(duration_s=0.1), 3)._kern is None
    X = _inputs(np.random.default_rng(0), 5, 2, False)
    assert bits(exact_forward(MODELS[0], X)) == bits(numpy_forward(MODELS[0], X))


def test_a_small_job_in_a_process_without_numba_runs_on_numpy() -> None:
    """Importing numba and loading the kernels costs more than a few seeds save: they wait for a big job."""
    code = (
        "import sys\n"
        "from nfgrip_cli.sim import Sim, SimSetup\n"
        "from nfgrip_cli.sim.jit import MIN_WORK\n"
        "small = Sim(SimSetup(duration_s=1.0), 8)\n"
        "assert small._kern is None and 'numba' not in sys.modules\n"
        "big = Sim(SimSetup(duration_s=1.0), MIN_WORK // small.n_steps + 1)\n"
        "assert big._kern is not None and 'numba' in sys.modules\n"
        "assert Sim(SimSetup(duration_s=1.0), 8)._kern is big._kern  # loaded now: every batch uses them\n"
    )
    env = {k: v for k, v in os.environ.items() if k != "NFGRIP_NO_JIT"}
    subprocess.run([sys.executable, "-c", code], check=True, env=env, cwd=REPO)


def test_simulate_writes_the_same_with_and_without_the_kernels(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """``nfgrip simulate`` over seeds (one batch per controller and scenario): the same JSON and trace CSV."""
    text = (REPO / "scenarios" / "standard-fault.yaml").read_text()
    scenario = tmp_path / "noisy.yaml"
    scenario.write_text(
        text.replace("name: standard-fault", "name: noisy")
        + "  - {sensor: force, kind: noise, value: 20.0}\n  - {sensor: slip, kind: noise, value: 0.5, start_s: 2.0}\n"
    )
    out = {}
    for no_jit in ("0", "1"):
        monkeypatch.setenv("NFGRIP_NO_JIT", no_jit)
        trace = tmp_path / f"trace-{no_jit}.csv"
        args = ["simulate", "-r", "hierarchy-5.4-5.5", "-r", "limiter-5.6", "-s", scenario, "--seeds", "7"]
        result = run(*args, "--json", "--trace", trace)
        assert result.exit_code == 0, result.output
        out[no_jit] = (result.stdout, trace.read_bytes())
    assert out["0"] == out["1"]
    assert len(out["0"][1]) > 100_000 and math.isfinite(float(out["0"][1].splitlines()[1].split(b",")[4]))
