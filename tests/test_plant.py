"""Plant physics, sensors and disturbances (nfgrip_cli.plant)."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from nfgrip_cli.errors import InputError
from nfgrip_cli.plant import (
    CRUSHING,
    GRAVITY_M_S2,
    NOT_TOUCHING,
    OK,
    SLIPPING,
    Fault,
    GripperParams,
    ObjectParams,
    PlantState,
    Pulse,
    SensorParams,
    accel_at,
    accel_blocks,
    grip_state,
    initial_state,
    measure,
    pulse_force_avg,
    quantise,
    step,
)
from nfgrip_cli.plant.disturbances import pulse_force_interval
from nfgrip_cli.plant.gripper import advance, advance_period, grip_code, prepare, slip_reading
from nfgrip_cli.plant.ops import ARRAY, SCALAR
from nfgrip_cli.plant.sensors import channel, read, read_channel
from nfgrip_cli.specs.scenario import ObjectSpec

GP = GripperParams()
OP = ObjectParams()
DT = 0.001
AFTER_LIFTOFF = 2.0  # a time after the default lift-off (1 s)


def x_open_loop(volts: float, t: float, p: GripperParams = GP) -> float:
    """Analytic finger travel from rest at x = 0 under constant voltage (no limits reached)."""
    tau = float(p.tau_s)
    return float(p.kv_mm_s_per_volt) * volts * (t - tau * (1.0 - math.exp(-t / tau)))


def held_state(force_n: float | np.ndarray, batch: int = 1, u_m_s: float = 0.0) -> PlantState:
    """A state with the fingers at rest squeezing with ``force_n`` and the object moving at ``u_m_s``."""
    st0 = initial_state(batch)
    force = np.broadcast_to(np.asarray(force_n, dtype=float), (batch,))
    x = float(GP.gap_mm) + force / float(GP.stiffness_n_per_mm)
    return PlantState(
        x_mm=x.copy(),
        v_mm_s=st0.v_mm_s,
        u_m_s=np.full(batch, u_m_s),
        s_m=st0.s_m,
        slip_path_mm=st0.slip_path_mm,
        force_N=np.asarray(GP.stiffness_n_per_mm * (x - GP.gap_mm), dtype=float),
        dropped=st0.dropped,
        dropped_at_s=st0.dropped_at_s,
        crushed=st0.crushed,
        crushed_at_s=st0.crushed_at_s,
    )


def run(
    state: PlantState,
    n: int,
    volts: float = 0.0,
    t0: float = AFTER_LIFTOFF,
    obj: ObjectParams = OP,
    accel: float = 0.0,
    f_ext: float = 0.0,
) -> PlantState:
    for k in range(n):
        state = step(GP, obj, state, volts, accel, f_ext, t0 + k * DT, DT)
    return state


# ---------------------------------------------------------------- motor and worm drive


def test_motor_lag_is_integrated_exactly_whatever_dt() -> None:
    for dt, n in ((0.001, 300), (0.0005, 600), (0.003, 100)):
        s = initial_state(1)
        for k in range(n):
            s = step(GP, OP, s, 3.0, 0.0, 0.0, k * dt, dt)
        t = n * dt
        assert s.x_mm[0] == pytest.approx(x_open_loop(3.0, t), rel=1e-12)
        kv, tau = float(GP.kv_mm_s_per_volt), float(GP.tau_s)
        assert s.v_mm_s[0] == pytest.approx(kv * 3.0 * (1.0 - math.exp(-t / tau)), rel=1e-12)


def test_voltage_is_clipped_to_motor_limit() -> None:
    a = run(initial_state(1), 100, volts=50.0, t0=0.0)
    b = run(initial_state(1), 100, volts=5.0, t0=0.0)
    assert a.x_mm[0] == b.x_mm[0]


def test_contact_time_matches_motor_lag() -> None:
    # x(t) = Kv V (t - tau (1 - exp(-t/tau))) reaches the 5 mm gap at t_c; solve by bisection
    lo, hi = 0.0, 2.0
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if x_open_loop(3.0, mid) < GP.gap_mm else (lo, mid)
    t_c = hi
    # gap / (Kv V) + tau: exp(-t/tau) is negligible by then
    kv, tau = float(GP.kv_mm_s_per_volt), float(GP.tau_s)
    assert math.exp(-t_c / tau) < 1e-4
    assert t_c == pytest.approx(float(GP.gap_mm) / (kv * 3.0) + tau, abs=1e-6)
    s = initial_state(1)
    k = 0
    while s.force_N[0] == 0.0:
        s = step(GP, OP, s, 3.0, 0.0, 0.0, k * DT, DT)
        k += 1
    assert t_c <= k * DT < t_c + DT


def test_zero_voltage_holds_finger_position_and_force() -> None:
    s = run(initial_state(1), 600, volts=3.0, t0=0.0)  # 0.6 s: in contact, still closing
    assert s.force_N[0] > 0
    x1, v1 = s.x_mm[0], s.v_mm_s[0]
    s = run(s, 300, volts=0.0, t0=0.6)  # the lag runs out: x -> x1 + v1 tau (1 - exp(-t / tau))
    tau = float(GP.tau_s)
    assert s.x_mm[0] == pytest.approx(x1 + v1 * tau * (1 - math.exp(-0.3 / tau)), rel=1e-12)
    # energy-free sanity: nothing pushes the fingers back, even with the object loaded after lift-off
    s = run(s, 1000, volts=0.0, t0=0.9, f_ext=0.3)
    f_hold, x_hold = s.force_N[0], s.x_mm[0]
    assert x_hold == pytest.approx(x1 + v1 * tau, rel=1e-12)
    assert f_hold == pytest.approx(GP.stiffness_n_per_mm * (x_hold - GP.gap_mm), rel=1e-12)
    s = run(s, 1000, volts=0.0, t0=1.9, f_ext=0.3)
    assert abs(s.x_mm[0] - x_hold) < 1e-12
    assert abs(s.force_N[0] - f_hold) < 1e-12
    assert abs(s.v_mm_s[0]) < 1e-12 and not s.dropped[0]


def test_travel_limits_stop_the_fingers() -> None:
    s = run(initial_state(1), 3000, volts=5.0, t0=0.0, obj=ObjectParams(crush_force_n=100.0))
    assert s.x_mm[0] == GP.x_max_mm and s.v_mm_s[0] == 0.0
    assert s.force_N[0] == pytest.approx(GP.stiffness_n_per_mm * GP.max_squeeze_mm)
    s = run(initial_state(1), 200, volts=-5.0, t0=0.0)
    assert s.x_mm[0] == 0.0 and s.v_mm_s[0] == 0.0


# ---------------------------------------------------------------- stick / slip


@pytest.mark.parametrize("force_n", [0.5, 1.0, 2.0])
def test_object_sticks_iff_static_friction_carries_the_load(force_n: float) -> None:
    masses = np.array([0.02, 0.05, 0.08, 0.1, 0.12, 0.15, 0.2, 0.3])
    accels = np.array([-5.0, 0.0, 2.0, 5.0])
    m = np.repeat(masses, accels.size)
    a = np.tile(accels, masses.size)
    cap = 2 * float(OP.mu_static) * force_n
    load = m * (GRAVITY_M_S2 + a)
    assert not np.any(np.isclose(load, cap))  # keep clear of the boundary
    s = step(GP, ObjectParams(mass_kg=m), held_state(force_n, m.size), 0.0, a, 0.0, AFTER_LIFTOFF, DT)
    sticks = cap >= load
    assert sticks.any() and (~sticks).any()
    np.testing.assert_array_equal(s.u_m_s == 0.0, sticks)
    np.testing.assert_array_equal(s.s_m == 0.0, sticks)
    assert np.all(s.u_m_s[~sticks] > 0)  # slips downward, out of the grip


def test_slip_starts_with_kinetic_friction() -> None:
    m, mu_k, force, f_ext = 0.1, 0.5, 1.0, 2.0
    obj = ObjectParams(mass_kg=m, mu_kinetic=mu_k)
    s = step(GP, obj, held_state(force), 0.0, 0.0, f_ext, AFTER_LIFTOFF, DT)
    acc = (m * GRAVITY_M_S2 + f_ext - 2 * mu_k * force) / m
    assert s.u_m_s[0] == pytest.approx(acc * DT, rel=1e-12)
    assert s.s_m[0] == pytest.approx(0.5 * acc * DT**2, rel=1e-12)
    assert s.slip_path_mm[0] == pytest.approx(1000 * 0.5 * acc * DT**2, rel=1e-12)
    up = step(GP, obj, held_state(force), 0.0, 0.0, -5.0, AFTER_LIFTOFF, DT)
    assert up.u_m_s[0] < 0  # a push upward slips the object upward


def test_slipping_object_decelerates_and_sticks_at_the_analytic_distance() -> None:
    m, mu_k, force, u0 = 0.1, 0.5, 1.5, 0.1
    obj = ObjectParams(mass_kg=m, mu_kinetic=mu_k)
    dec = (2 * mu_k * force - m * GRAVITY_M_S2) / m  # kinetic friction beats gravity
    s = held_state(force, u_m_s=u0)
    s = run(s, 100, obj=obj)
    assert s.u_m_s[0] == 0.0
    assert s.s_m[0] == pytest.approx(u0**2 / (2 * dec), rel=1e-9)
    assert s.slip_path_mm[0] == pytest.approx(1000 * u0**2 / (2 * dec), rel=1e-9)
    s2 = run(s, 100, obj=obj, t0=AFTER_LIFTOFF + 0.1)
    assert s2.s_m[0] == s.s_m[0] and s2.u_m_s[0] == 0.0


def test_reversal_counts_path_both_ways() -> None:
    # moving down at 5 mm/s while a 20 N upward push acts: stops inside the step, then slips upward
    m, mu_k, force = 0.1, 0.5, 1.0
    obj = ObjectParams(mass_kg=m, mu_kinetic=mu_k)
    s = step(GP, obj, held_state(force, u_m_s=0.005), 0.0, 0.0, -20.0, AFTER_LIFTOFF, DT)
    load, kinetic = m * GRAVITY_M_S2 - 20.0, 2 * mu_k * force
    a1 = (load - kinetic) / m
    t_star = -0.005 / a1
    a2 = (load + kinetic) / m
    assert s.u_m_s[0] == pytest.approx(a2 * (DT - t_star), rel=1e-12)
    down, up = 0.5 * 0.005 * t_star, 0.5 * a2 * (DT - t_star) ** 2
    assert s.s_m[0] == pytest.approx(down + up, rel=1e-12)
    assert s.slip_path_mm[0] == pytest.approx(1000 * (abs(down) + abs(up)), rel=1e-12)


def test_no_slip_while_supported() -> None:
    s = run(held_state(0.2), 500, t0=0.0, f_ext=20.0)  # t < lift-off: the table carries the load
    assert s.u_m_s[0] == 0.0 and s.s_m[0] == 0.0 and not s.dropped[0]


def test_batched_step_equals_a_loop_of_single_steps() -> None:
    rng = np.random.default_rng(7)
    B = 64
    m = rng.uniform(0.03, 0.3, B)
    obj = ObjectParams(mass_kg=m, mu_static=0.6, mu_kinetic=rng.uniform(0.2, 0.6, B))
    base = held_state(rng.uniform(0.0, 4.5, B), B)
    dropped = rng.random(B) < 0.1
    state = PlantState(  # a valid state: a dropped object has u = 0
        x_mm=base.x_mm + rng.uniform(-6, 1, B),
        v_mm_s=rng.uniform(-20, 20, B),
        u_m_s=np.where((rng.random(B) < 0.5) | dropped, 0.0, rng.normal(0, 0.05, B)),
        s_m=rng.normal(0, 0.01, B),
        slip_path_mm=rng.uniform(0, 10, B),
        force_N=base.force_N,
        dropped=dropped,
        dropped_at_s=np.where(dropped, 1.5, np.nan),
        crushed=np.zeros(B, bool),
        crushed_at_s=np.full(B, np.nan),
    )
    volts, acc, fext = rng.uniform(-6, 6, B), rng.normal(0, 5, B), rng.normal(0, 3, B)
    batched = step(GP, obj, state, volts, acc, fext, AFTER_LIFTOFF, DT)
    for i in range(B):
        one = PlantState(*(np.asarray(getattr(state, f))[i : i + 1] for f in PlantState.__slots__))
        single = step(
            GP,
            ObjectParams(mass_kg=float(m[i]), mu_static=0.6, mu_kinetic=float(obj.mu_kinetic[i])),  # type: ignore[index]
            one,
            volts[i],
            acc[i],
            fext[i],
            AFTER_LIFTOFF,
            DT,
        )
        for f in PlantState.__slots__:
            want = np.asarray(getattr(batched, f))[i : i + 1]
            np.testing.assert_array_equal(getattr(single, f), want, err_msg=f)


def random_state(rng: np.random.Generator, B: int, gp: GripperParams, supported: bool = False) -> PlantState:
    """A valid state: force from x, u = 0 when dropped or still on the support, |s| < finger length,
    flags with their times."""
    gap, xmax = np.broadcast_to(gp.gap_mm, (B,)), np.broadcast_to(gp.x_max_mm, (B,))
    where = rng.integers(0, 4, B)  # open, near the gap, in contact, near the end stop
    x = np.select(
        [where == 0, where == 1, where == 2],
        [
            rng.uniform(0, 0.5, B) * (rng.random(B) < 0.7),
            gap + rng.uniform(-0.5, 0.5, B),
            rng.uniform(gap, xmax),
        ],
        xmax - rng.uniform(0, 0.5, B) * (rng.random(B) < 0.9),
    )
    x = np.clip(x, 0.0, xmax)
    dropped = ~np.array(supported) & (rng.random(B) < 0.15)
    crushed = rng.random(B) < 0.15
    moving = rng.random(B) < 0.3
    return PlantState(
        x_mm=x,
        v_mm_s=np.where(rng.random(B) < 0.3, 0.0, rng.uniform(-20, 20, B)),
        u_m_s=np.where(moving & ~dropped & ~np.array(supported), rng.normal(0, 0.02, B), 0.0),
        s_m=np.where(supported, 0.0, rng.uniform(-0.9, 0.9, B) * gp.finger_length_mm / 1000.0),  # still held
        slip_path_mm=rng.uniform(0, 10, B),
        force_N=np.where(dropped, 0.0, gp.stiffness_n_per_mm * np.maximum(x - gap, 0.0)),
        dropped=dropped,
        dropped_at_s=np.where(dropped, 1.5, np.nan),
        crushed=crushed,
        crushed_at_s=np.where(crushed, 1.2, np.nan),
    )


def element(state: PlantState, i: int, scalar: bool = False) -> PlantState:
    """Element ``i`` of a batched state: a batch of one, or Python numbers for the scalar backend."""
    if scalar:
        return PlantState(*(np.asarray(getattr(state, f))[i].item() for f in PlantState.__slots__))
    return PlantState(*(np.asarray(getattr(state, f))[i : i + 1] for f in PlantState.__slots__))


def random_params(rng: np.random.Generator, B: int) -> tuple[GripperParams, ObjectParams]:
    mu_s = rng.uniform(0.3, 0.9, B)
    gp = GripperParams(
        kv_mm_s_per_volt=rng.uniform(2, 6, B),
        tau_s=rng.uniform(0.01, 0.06, B),
        gap_mm=rng.uniform(0.5, 6, B),
        max_squeeze_mm=rng.uniform(3, 20, B),
        stiffness_n_per_mm=rng.uniform(0.2, 1.0, B),
        finger_length_mm=rng.uniform(3, 40, B),
    )
    obj = ObjectParams(
        mass_kg=rng.uniform(0.02, 0.3, B),
        mu_static=mu_s,
        mu_kinetic=mu_s * rng.uniform(0.5, 1.0, B),
        crush_force_n=rng.uniform(1.0, 8.0, B),
    )
    return gp, obj


def params_of(gp: GripperParams, obj: ObjectParams, i: int) -> tuple[GripperParams, ObjectParams]:
    def pick(v: object) -> object:
        a = np.asarray(v)
        return float(a) if a.ndim == 0 else float(a[i])

    g = GripperParams(**{f: pick(getattr(gp, f)) for f in gp.__dataclass_fields__})  # type: ignore[arg-type]
    o = ObjectParams(**{f: pick(getattr(obj, f)) for f in obj.__dataclass_fields__})  # type: ignore[arg-type]
    return g, o


def test_default_friction_is_the_scenario_default() -> None:
    # one set of defaults (the calibrated point, pinned by tests/test_calibration.py)
    assert ObjectParams().mu_kinetic == ObjectSpec().mu_kinetic
    assert ObjectParams().mu_static == ObjectSpec().mu_static


def test_scalar_backend_steps_exactly_like_the_array_backend() -> None:
    rng = np.random.default_rng(3)
    B = 48
    for rnd in range(12):
        gp, obj = random_params(rng, B)
        t = AFTER_LIFTOFF if rnd % 3 else 0.5  # a third of the rounds before lift-off
        state = random_state(rng, B, gp, supported=t < 1.0)
        volts, acc = rng.uniform(-6, 6, B), rng.normal(0, 8, B)
        fext = rng.normal(0, 3, B) * (rng.random(B) < 0.5)
        batched = advance(prepare(gp, obj, DT), state, volts, acc, fext, t)
        for i in range(B):
            g, o = params_of(gp, obj, i)
            inputs = float(volts[i]), float(acc[i]), float(fext[i])
            one = advance(prepare(g, o, DT, scalar=True), element(state, i, scalar=True), *inputs, t)
            for f in PlantState.__slots__:
                got, want = getattr(one, f), np.asarray(getattr(batched, f))[i]
                assert type(got) in (float, bool), f  # Python numbers throughout
                np.testing.assert_array_equal(got, want, err_msg=f)
            assert (
                grip_code(SCALAR, one.force_N, one.u_m_s, one.dropped, 1.0, 3.6)
                == grip_state(GripperParams(), ObjectParams(), batched)[i]
            )
            assert slip_reading(SCALAR, one.force_N, one.u_m_s) == true_slip(batched)[i]


def true_slip(state: PlantState) -> np.ndarray:
    return np.asarray(slip_reading(ARRAY, state.force_N, state.u_m_s))


def period_inputs(rng: np.random.Generator, n: int) -> tuple[np.ndarray, np.ndarray]:
    """Per physics step acceleration (m/s^2) and average pulse force (N) over one control period."""
    kind = rng.integers(0, 4)
    if kind == 0:
        acc = np.zeros(n)
    elif kind == 1:
        acc = np.full(n, rng.uniform(-12, 12))
    else:  # a ramp
        acc = np.linspace(rng.uniform(-12, 12), rng.uniform(-12, 12), n)
    fext = np.zeros(n)
    if rng.random() < 0.25:  # a pulse somewhere in the period
        j = rng.integers(0, n)
        fext[j : j + rng.integers(1, 4)] = rng.choice([-1, 1]) * rng.uniform(0.01, 12)
    return acc, fext


def aim_a_turn(
    rng: np.random.Generator, gp: GripperParams, obj: ObjectParams, state: PlantState
) -> tuple[PlantState, float, int]:
    """Fingers moving one way and driven the other, so that ``v`` passes 0 inside the period; ``x0`` is
    placed so that the extreme there lands just either side of a threshold (end stops, first contact,
    crush, the static capacity for 1 g). Returns the state, the voltage and the period's step count."""
    sign = float(rng.choice([-1.0, 1.0]))  # +1: closing, peaks; -1: opening, dips
    v0, volts = sign * rng.uniform(3, 20), -sign * float(rng.uniform(0.5, 5))
    gap, k, tau = float(gp.gap_mm), float(gp.stiffness_n_per_mm), float(gp.tau_s)
    v_ss = float(gp.kv_mm_s_per_volt) * volts
    t_turn = tau * math.log((v0 - v_ss) / -v_ss)
    excursion = tau * v0 + v_ss * t_turn  # x at the turn minus x0
    if sign > 0:
        thresholds = [float(gp.x_max_mm), gap + float(obj.crush_force_n) / k]
    else:
        hold = float(obj.mass_kg) * GRAVITY_M_S2 / (2 * float(obj.mu_static) * k)
        thresholds = [0.0, gap, gap + hold]
    x0 = thresholds[rng.integers(0, len(thresholds))] - excursion * rng.uniform(0.7, 1.3)
    x0 = float(np.clip(x0, 0.0, gp.x_max_mm))
    force = 0.0 if state.dropped[0] else k * max(x0 - gap, 0.0)
    moved = dataclasses.replace(state, x_mm=np.full(1, x0), v_mm_s=np.full(1, v0), force_N=np.full(1, force))
    return moved, volts, math.ceil(t_turn / DT) + int(rng.integers(1, 8))


@pytest.mark.slow
def test_macro_step_equals_the_physics_steps_it_replaces() -> None:
    # random single plants around every threshold the macro step tests (travel limits, contact, crush,
    # the static capacity): whenever it takes the period in one update, the result is what the steps give
    rng = np.random.default_rng(11)
    taken = refused = 0
    N = 2000
    pool_gp, pool_obj = random_params(rng, N)
    pool_state = random_state(rng, N, pool_gp)
    for i in range(N):
        gp, obj = params_of(pool_gp, pool_obj, i)
        n = int(rng.integers(2, 25))
        supported = bool(rng.random() < 0.25)
        lift = 1.0
        t0 = lift - n * DT - rng.uniform(0, 0.1) if supported else lift + rng.uniform(-(n - 1) * DT, 1.0)
        state = element(pool_state, i)
        if supported:  # still on the support: not dropped, not moving
            state = dataclasses.replace(
                state,
                u_m_s=np.zeros(1),
                force_N=contact(gp, state.x_mm),
                dropped=np.zeros(1, bool),
                dropped_at_s=np.full(1, math.nan),
            )
        if rng.random() < 0.5 and state.force_N[0] > 0:  # a load near the static capacity
            m = 2 * float(obj.mu_static) * state.force_N[0] * rng.uniform(0.7, 1.3) / GRAVITY_M_S2
            obj = dataclasses.replace(obj, mass_kg=m)
        volts = 0.0 if rng.random() < 0.3 else float(rng.uniform(-5, 5))
        if rng.random() < 0.3:
            state, volts, n = aim_a_turn(rng, gp, obj, state)
            t0 = lift - n * DT - 0.01 if supported else t0
        acc, fext = period_inputs(rng, n)
        g_max, f_max = float(np.max(np.abs(GRAVITY_M_S2 + acc))), float(np.max(np.abs(fext)))
        want = state
        c = prepare(gp, obj, DT)
        for j in range(n):
            want = advance(c, want, volts, acc[j], fext[j], t0 + j * DT, liftoff_s=lift)
        macro = advance_period(prepare(gp, obj, n * DT), state, volts, g_max, f_max, supported)
        one = element(state, 0, scalar=True)
        scalar = advance_period(prepare(gp, obj, n * DT, scalar=True), one, volts, g_max, f_max, supported)
        assert (macro is None) == (scalar is None)
        if macro is None or scalar is None:
            refused += 1
            continue
        taken += 1
        for f in PlantState.__slots__:
            w = np.asarray(getattr(want, f))
            for got in (np.asarray(getattr(macro, f)), np.asarray([getattr(scalar, f)])):
                if w.dtype == bool:
                    np.testing.assert_array_equal(got, w, err_msg=f)
                else:
                    np.testing.assert_allclose(got, w, rtol=1e-12, atol=1e-12, err_msg=f)
    assert taken > 400 and refused > 400, (taken, refused)  # both branches well exercised


def contact(gp: GripperParams, x: np.ndarray) -> np.ndarray:
    """Contact force for finger travel ``x``, N."""
    return np.asarray(gp.stiffness_n_per_mm * np.maximum(x - gp.gap_mm, 0.0))


def test_macro_step_refuses_what_only_the_physics_steps_get_right() -> None:
    n, c1 = 17, prepare(GP, OP, DT)
    cp = prepare(GP, OP, n * DT)
    g = GRAVITY_M_S2
    held = held_state(1.8 / (2 * float(OP.mu_static)))  # capacity 1.8 N against 0.981 N
    assert advance_period(cp, held, 0.0, g, 0.0, False) is not None
    assert advance_period(cp, held, 0.0, g, 10.0, False) is None  # a 10 N pulse breaks it loose
    assert advance_period(cp, held, 0.0, g + 10.0, 0.0, False) is None  # 2 g: 1.96 N > 1.8 N
    slipping = held_state(1.8 / (2 * float(OP.mu_static)), u_m_s=0.01)
    assert advance_period(cp, slipping, 0.0, g, 0.0, False) is None
    assert advance_period(cp, held_state(3.98), 5.0, g, 0.0, False) is None  # squeezes past the crush force
    assert advance_period(cp, held_state(3.95), 0.0, g, 0.0, False) is not None  # holds just below it
    light = prepare(GP, ObjectParams(mass_kg=0.001), n * DT)  # 9.8 mN, held by 20 mN of grip
    assert advance_period(light, held_state(0.02), 0.0, g, 0.0, False) is not None
    assert advance_period(light, held_state(0.02), -5.0, g, 0.0, False) is None  # lets go: a drop
    assert advance_period(cp, held_state(0.05), -2.0, g, 0.0, True) is not None  # on the support
    end = dataclasses.replace(held, x_mm=np.full(1, GP.x_max_mm - 0.01), v_mm_s=np.full(1, 2.0))
    assert advance_period(cp, end, 1.0, g, 0.0, True) is None  # the end stop
    opened = initial_state(1)
    assert advance_period(cp, opened, 0.0, g, 0.0, True) is not None  # at rest, fully open
    assert advance_period(cp, opened, -1.0, g, 0.0, True) is None  # pushing against the open stop
    # closing at v0 = 20 mm/s, then -5 V (v_ss = -5 Kv): v passes 0 at t* = tau ln((v0 - v_ss) / -v_ss), where
    # x peaks further on than where it ends after 40 ms, so the end points alone would miss the end stop
    # between the two (the macro step's bound is tau v0)
    n, strong = 40, ObjectParams(crush_force_n=100.0)
    tau, v0, v_ss = float(GP.tau_s), 20.0, -5.0 * float(GP.kv_mm_s_per_volt)

    def travel(t: float) -> float:
        return v_ss * t + (v0 - v_ss) * tau * (1 - math.exp(-t / tau))

    peak, end_travel = travel(tau * math.log((v0 - v_ss) / -v_ss)), travel(n * DT)
    assert 0 < end_travel < peak - 0.02 and peak < tau * v0
    c1, cp = prepare(GP, strong, DT), prepare(GP, strong, n * DT)
    for x0, refused in ((GP.x_max_mm - (peak + end_travel) / 2, True), (GP.x_max_mm - 1.2 * tau * v0, False)):
        near = dataclasses.replace(held, x_mm=np.full(1, x0), v_mm_s=np.full(1, 20.0))
        macro = advance_period(cp, near, -5.0, g, 0.0, True)
        s, x_peak = near, 0.0
        for j in range(n):
            s = advance(c1, s, -5.0, 0.0, 0.0, 0.1 + j * DT)
            x_peak = max(x_peak, float(s.x_mm[0]))
        assert s.x_mm[0] < GP.x_max_mm and (x_peak == GP.x_max_mm) == refused
        assert (macro is None) == refused
        if macro is not None:
            assert macro.x_mm[0] == pytest.approx(s.x_mm[0], rel=1e-13)


def test_sensor_channel_reads_like_read_on_both_backends() -> None:
    sp = SensorParams()
    faults = (
        Fault("force", "gain", 1.3, 0.0, 1.0),
        Fault("force", "offset", -40.0, 0.5, 2.0),
        Fault("force", "stuck", math.nan, 1.5, 2.5),
        Fault("force", "noise", 25.0, 2.2, 3.0),
        Fault("force", "dead", start_s=3.5),
        Fault("slip", "stuck", 12.3, 0.0, 1.0),
    )
    true = np.random.default_rng(1).uniform(-100, 3000, 400)
    for name in ("force", "slip", "acceleration"):
        ch = channel(sp, faults, name)
        last: float | None = None
        r1, r2 = np.random.default_rng(5), np.random.default_rng(5)
        for k, x in enumerate(true):
            t = k * 0.01
            want = read(name, sp, faults, np.array([x]), t, r1, None if last is None else np.array([last]))
            got = read_channel(SCALAR, ch, float(x), t, r2, last)
            assert type(got) is float and got == want[0], (name, t)
            last = got


# ---------------------------------------------------------------- outcomes and grip state


def test_dropped_at_liftoff_without_contact() -> None:
    s = run(initial_state(2), 1001, t0=0.0)  # last step starts at 1.0 s
    assert s.dropped.all()
    np.testing.assert_allclose(s.dropped_at_s, 1.001)


def test_drop_when_fingers_open_after_liftoff() -> None:
    s = run(held_state(1.5), 10, t0=AFTER_LIFTOFF)
    assert not s.dropped[0]
    s = run(s, 200, volts=-5.0, t0=AFTER_LIFTOFF)
    assert s.dropped[0] and s.force_N[0] == 0.0
    assert AFTER_LIFTOFF < s.dropped_at_s[0] < AFTER_LIFTOFF + 0.2


def test_drop_when_object_slides_off_the_fingers_then_it_is_gone() -> None:
    obj = ObjectParams(mass_kg=0.1, mu_static=0.6, mu_kinetic=0.5)
    s = run(held_state(0.3), 400, obj=obj)  # capacity 0.36 N < 0.981 N: slides out
    assert s.dropped[0]
    t_drop = s.dropped_at_s[0]
    acc = GRAVITY_M_S2 - 2 * 0.5 * 0.3 / 0.1
    assert t_drop - AFTER_LIFTOFF == pytest.approx(math.sqrt(2 * 0.030 / acc), abs=2 * DT)
    path = s.slip_path_mm[0]
    later = run(s, 200, volts=5.0, t0=AFTER_LIFTOFF + 0.4, obj=obj)  # the fingers keep closing on nothing
    assert later.x_mm[0] > s.x_mm[0]
    assert later.force_N[0] == 0.0 and later.u_m_s[0] == 0.0
    assert later.slip_path_mm[0] == path and later.s_m[0] == s.s_m[0]
    assert later.dropped[0] and later.dropped_at_s[0] == t_drop
    assert grip_state(GP, OP, later)[0] == NOT_TOUCHING


def test_crush_is_latched() -> None:
    s = run(held_state(3.9), 200, volts=1.0)
    assert s.crushed[0] and not np.isnan(s.crushed_at_s[0])
    t_crush = s.crushed_at_s[0]
    s = run(s, 100, volts=-3.0, t0=AFTER_LIFTOFF + 0.2)
    assert s.force_N[0] < OP.crush_force_n
    assert s.crushed[0] and s.crushed_at_s[0] == t_crush


def test_grip_state_codes() -> None:
    force = np.array([0.0, 1.0, 1.0, 3.7, 3.7, 1.0])
    s = held_state(force, 6)
    s.u_m_s[:] = [0.0, 0.0, 0.0015, 0.0, 0.0015, 0.0005]
    codes = grip_state(GP, OP, s)
    np.testing.assert_array_equal(codes, [NOT_TOUCHING, OK, SLIPPING, CRUSHING, CRUSHING, OK])
    s.dropped[1] = True
    assert grip_state(GP, OP, s)[1] == NOT_TOUCHING
    strict = grip_state(GripperParams(slip_threshold_mm_s=0.1, crush_warning_fraction=0.95), OP, s)
    np.testing.assert_array_equal(strict, [NOT_TOUCHING, NOT_TOUCHING, SLIPPING, OK, SLIPPING, SLIPPING])


def test_parameters_are_validated() -> None:
    with pytest.raises(InputError, match="mass_kg"):
        ObjectParams(mass_kg=np.array([0.1, 0.0]))
    with pytest.raises(InputError, match="mu_static"):
        ObjectParams(mu_static=0.4, mu_kinetic=0.5)
    with pytest.raises(InputError, match="tau_s"):
        GripperParams(tau_s=0.0)
    with pytest.raises(InputError, match="sensor"):
        Fault("torque", "gain", 0.5)
    with pytest.raises(InputError, match="kind"):
        Fault("force", "drift", 0.5)
    with pytest.raises(InputError, match="width"):
        Pulse(3.0, 0.0, 10.0)


# ---------------------------------------------------------------- sensors


def test_force_sensor_clips_and_quantises() -> None:
    sp = SensorParams()
    rng = np.random.default_rng(0)
    true = np.array([-5.0, 0.0, 0.9, 1.0, 1234.5, 1235.1, 2499.2, 2500.0, 3000.0])
    got = read("force", sp, (), true, 0.0, rng)
    np.testing.assert_array_equal(got, [0.0, 0.0, 0.0, 2.0, 1234.0, 1236.0, 2500.0, 2500.0, 2500.0])


def test_slip_sensor_clips_and_quantises() -> None:
    sp = SensorParams()
    true = np.array([0.0, 0.24, 0.25, 0.74, 0.76, 12.3, 79.9, 80.0, 250.0])
    got = measure(sp, (), true, np.zeros(9), np.zeros(9), 0.0, np.random.default_rng(0))["slip"]
    np.testing.assert_array_equal(got, [0.0, 0.0, 0.5, 0.5, 1.0, 12.5, 80.0, 80.0, 80.0])


def test_accelerometer_clips_and_quantises_to_exact_decimals() -> None:
    true = np.array([-25.0, -0.004, 0.006, 0.07, 3.14159, 19.999, 21.0])
    got = read("acceleration", SensorParams(), (), true, 0.0, np.random.default_rng(0))
    np.testing.assert_array_equal(got, [-20.0, 0.0, 0.01, 0.07, 3.14, 20.0, 20.0])
    assert quantise(0.3, 0.1) == 0.3  # not 3 * 0.1 = 0.30000000000000004


def test_faults() -> None:
    sp, rng = SensorParams(), np.random.default_rng(0)
    true = np.array([1000.0, 2000.0])
    gain = (Fault("force", "gain", 0.5, start_s=5.5),)
    np.testing.assert_array_equal(read("force", sp, gain, true, 5.0, rng), [1000.0, 2000.0])
    np.testing.assert_array_equal(read("force", sp, gain, true, 5.5, rng), [500.0, 1000.0])
    windowed = (Fault("force", "offset", 101.0, start_s=1.0, end_s=2.0),)
    np.testing.assert_array_equal(read("force", sp, windowed, true, 1.5, rng), [1102.0, 2102.0])
    np.testing.assert_array_equal(read("force", sp, windowed, true, 2.0, rng), true)
    dead = (Fault("force", "dead", start_s=0.0),)
    np.testing.assert_array_equal(read("force", sp, dead, true, 1.0, rng), [0, 0])
    stuck_at = (Fault("force", "stuck", 777.0, start_s=0.0),)
    np.testing.assert_array_equal(read("force", sp, stuck_at, true, 1.0, rng), [778.0, 778.0])  # quantised
    stuck_last = (Fault("slip", "stuck", math.nan, start_s=1.0),)
    last = {"slip": np.array([3.5, 7.0]), "force": true, "acceleration": np.zeros(2)}
    r = measure(sp, stuck_last, np.array([40.0, 50.0]), true, np.zeros(2), 1.2, rng, last)
    np.testing.assert_array_equal(r["slip"], [3.5, 7.0])
    np.testing.assert_array_equal(r["force"], true)  # other sensors unaffected
    composed = (Fault("force", "gain", 2.0), Fault("force", "offset", -100.0))  # applied in list order
    np.testing.assert_array_equal(read("force", sp, composed, true, 0.0, rng), [1900.0, 2500.0])


def test_noise_fault_uses_the_generator_passed_in() -> None:
    sp = SensorParams()
    noisy = (Fault("force", "noise", 50.0, start_s=0.0),)
    true = np.full(1000, 1000.0)
    a = read("force", sp, noisy, true, 0.0, np.random.default_rng(1))
    b = read("force", sp, noisy, true, 0.0, np.random.default_rng(1))
    c = read("force", sp, noisy, true, 0.0, np.random.default_rng(2))
    np.testing.assert_array_equal(a, b)
    assert not np.array_equal(a, c)
    assert np.all(a % 2 == 0)  # still quantised
    assert 40 < a.std() < 60 and abs(a.mean() - 1000) < 10


# ---------------------------------------------------------------- disturbances


@settings(max_examples=200, deadline=None)
@given(
    start=st.floats(0.0, 1.0),
    width=st.floats(1e-4, 0.05),
    force=st.floats(-50.0, 50.0),
    dt=st.sampled_from([0.0005, 0.001, 0.002, 0.003]),
    offset=st.floats(0.0, 0.003),
)
def test_pulse_impulse_is_independent_of_step_alignment(
    start: float, width: float, force: float, dt: float, offset: float
) -> None:
    pulses = (Pulse(start, width, force),)
    n = int((width + offset + 3 * dt) / dt) + 2
    edges = (start - offset - dt) + np.arange(n + 1) * dt  # steps tile the pulse, shifted by the offset
    impulse = float(np.sum(pulse_force_interval(pulses, edges[:-1], edges[1:]) * np.diff(edges)))
    assert impulse == pytest.approx(force * width, rel=1e-9, abs=1e-12)
    # the public helper over one step agrees with the interval form
    t0 = start + 0.3 * width
    assert float(pulse_force_avg(pulses, t0, dt)) == pytest.approx(
        float(pulse_force_interval(pulses, t0, t0 + dt)), rel=1e-12
    )


def test_pulse_force_avg_examples() -> None:
    p = (Pulse(3.0, 0.002, 10.0),)
    assert float(pulse_force_avg(p, 2.999, 0.001)) == 0.0
    assert float(pulse_force_avg(p, 3.0, 0.001)) == pytest.approx(10.0)
    assert float(pulse_force_avg(p, 3.0015, 0.001)) == pytest.approx(5.0)
    assert float(pulse_force_avg(p, 2.9995, 0.017)) == pytest.approx(10.0 * 0.002 / 0.017)
    both = (Pulse(3.0, 0.002, 10.0), Pulse(3.001, 0.002, -4.0))
    assert float(pulse_force_avg(both, 3.001, 0.001)) == pytest.approx(6.0)


def test_acceleration_profile() -> None:
    pts = accel_blocks([(6.0, 7.0, 5.0), (8.0, 9.0, -3.0)], ramp_s=0.1)
    assert pts[:4] == [(6.0, 0.0), (6.1, 5.0), (6.9, 5.0), (7.0, 0.0)]
    got = accel_at(pts, np.array([0.0, 6.0, 6.05, 6.5, 6.95, 7.5, 8.5, 9.0, 12.0]))
    np.testing.assert_allclose(got, [0.0, 0.0, 2.5, 5.0, 2.5, 0.0, -3.0, 0.0, 0.0])
    assert float(accel_at([(1.0, 2.0), (2.0, 2.0)], 0.5)) == 0.0  # zero outside the points
    with pytest.raises(InputError):
        accel_blocks([(6.0, 6.1, 1.0)], ramp_s=0.1)
    with pytest.raises(InputError):
        accel_blocks([(6.0, 7.0, 1.0), (6.5, 8.0, 1.0)], ramp_s=0.1)
