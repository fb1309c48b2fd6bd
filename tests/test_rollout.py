"""Closed-loop simulation: Sim, rollout, Trace and metrics (nfgrip_cli.sim)."""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable, Mapping

import numpy as np
import pytest

from nfgrip_cli.build import network_from_spec
from nfgrip_cli.errors import InputError
from nfgrip_cli.plant import Fault, GripperParams, ObjectParams, Pulse, accel_blocks
from nfgrip_cli.plant.sensors import quantise
from nfgrip_cli.resources import resolve
from nfgrip_cli.sim import Controller, Sim, SimSetup, Trace, compute_metrics, rollout
from nfgrip_cli.sim.controllers import network_controller
from nfgrip_cli.specs import load_spec

FloatArray = np.ndarray


def proportional(readings: Mapping[str, FloatArray]) -> FloatArray:
    """Test-local P controller: hold 1500 mN, squeeze harder when the object slips."""
    return np.clip(0.004 * (1500.0 - readings["force"]) + 0.05 * readings["slip"], -5.0, 5.0)


def grip_then_hold(readings: Mapping[str, FloatArray]) -> FloatArray:
    """Close at 3 V until the force reads 1500 mN, then 0 V (the worm drive holds; no reaction to slip)."""
    return np.where(readings["force"] < 1500.0, 3.0, 0.0)


def constant(volts: float) -> Callable[[Mapping[str, FloatArray]], FloatArray]:
    return lambda readings: np.full(readings["force"].shape, volts)


STANDARD = SimSetup(
    duration_s=8.0,
    pulses=(Pulse(3.0, 0.002, 10.0), Pulse(5.0, 0.002, -10.0)),
    accel_points=tuple(accel_blocks([(6.0, 6.8, 4.0), (7.0, 7.8, -4.0)])),
)


def assert_traces_equal(a: Trace, b: Trace) -> None:
    for f in dataclasses.fields(Trace):
        np.testing.assert_array_equal(getattr(a, f.name), getattr(b, f.name), err_msg=f.name)


def test_timing_and_shapes() -> None:
    setup = SimSetup(duration_s=1.0)
    tr = rollout(setup, constant(0.0), batch=3)
    T = math.ceil(1.0 / 0.017)
    assert tr.t_s.shape == (T,) and tr.voltage_v.shape == (3, T) and tr.dropped.shape == (3,)
    np.testing.assert_allclose(np.diff(tr.t_s), 0.017)
    assert tr.t_s[0] == 0.0 and tr.end_s == pytest.approx(T * 0.017) and tr.end_s >= 1.0
    with pytest.raises(InputError, match="whole number"):
        SimSetup(control_period_s=0.0175, dt_s=0.001)
    with pytest.raises(InputError, match="mass_kg"):
        Sim(SimSetup(obj=ObjectParams(mass_kg=np.array([0.1, 0.2]))), batch=3)


def test_constant_voltage_makes_contact_when_the_motor_lag_predicts() -> None:
    gp = GripperParams()
    kv, tau, gap, k = (float(v) for v in (gp.kv_mm_s_per_volt, gp.tau_s, gp.gap_mm, gp.stiffness_n_per_mm))
    tr = rollout(SimSetup(duration_s=0.2 + gap / (3.0 * kv)), constant(3.0))
    # x(t) = Kv V (t - tau (1 - exp(-t / tau))) = gap: t_c = gap / (Kv V) + tau while exp(-t_c / tau) ~ 0
    t_c = gap / (3.0 * kv) + tau
    assert math.exp(-t_c / tau) < 1e-3
    first = int(np.argmax(tr.force_true_mn[0] > 0))
    assert tr.t_s[first - 1] < t_c <= tr.t_s[first]
    # in contact the force follows the same exact solution, and the recorded voltage is what was applied
    t = tr.t_s[first:]
    x = 3.0 * kv * (t - tau * (1 - np.exp(-t / tau)))
    np.testing.assert_allclose(tr.force_true_mn[0, first:], 1000 * k * (x - gap), rtol=1e-9)
    expected = quantise(np.minimum(tr.force_true_mn[0], 2500), 2.0)
    np.testing.assert_array_equal(tr.force_measured_mn[0], expected)
    np.testing.assert_array_equal(tr.voltage_v, 3.0)


def test_voltage_is_clipped_and_must_be_finite() -> None:
    tr = rollout(SimSetup(duration_s=0.1), constant(9.0))
    np.testing.assert_array_equal(tr.voltage_v, 5.0)
    with pytest.raises(ValueError, match="non-finite"):
        rollout(SimSetup(duration_s=0.1), constant(math.nan))


def test_proportional_controller_holds_through_a_10n_2ms_pulse() -> None:
    setup = SimSetup(duration_s=4.0, pulses=(Pulse(3.0, 0.002, 10.0),))
    tr = rollout(setup, proportional)
    m = compute_metrics(tr, setup)
    assert m.outcome[0] == "held" and not tr.dropped[0] and not tr.crushed[0]
    assert m.phase_slip_mm["pulse_1"][0] > 0.5  # the pulse did make it slip
    assert m.phase_slip_mm["pulse_1"][0] == pytest.approx(m.slip_total_mm[0])  # and nothing else did
    assert tr.slip_measured_mm_s.max() > 0
    assert 1400 < tr.force_true_mn[0, -1] < 3600


def test_slip_grows_with_pulse_impulse() -> None:
    slips = []
    for force, width in [(5.0, 0.002), (10.0, 0.002), (10.0, 0.003), (15.0, 0.003)]:
        setup = SimSetup(duration_s=3.0, pulses=(Pulse(2.0, width, force),))
        slips.append(compute_metrics(rollout(setup, grip_then_hold), setup).phase_slip_mm["pulse_1"][0])
    assert all(a < b for a, b in zip(slips, slips[1:], strict=False)), slips
    assert slips[0] > 0


def hold_force_n() -> float:
    """The grip force (N) grip_then_hold settles at on the default plant (it does not depend on the mass)."""
    return float(rollout(SimSetup(duration_s=1.0), grip_then_hold).force_true_mn[0, -1]) / 1000.0


def test_pulse_slip_matches_the_impulse_analysis_for_each_mass() -> None:
    # stuck object, grip force F held by the worm drive, kinetic friction ck = 2 mu_k F:
    # during the pulse a1 = (Fp + m g - ck) / m; afterwards it decelerates at (ck - m g) / m and sticks.
    # masses from light to near the kinetic limit m g = ck (a heavy object is hard to stop)
    mu_k = 0.5
    masses = 2 * mu_k * hold_force_n() / 9.81 * np.array([0.15, 0.3, 0.5, 0.7, 0.95])
    fp, w = 10.0, 0.002
    obj = ObjectParams(mass_kg=masses, mu_kinetic=mu_k)
    setup = SimSetup(duration_s=3.0, pulses=(Pulse(2.0, w, fp),), obj=obj)
    tr = rollout(setup, grip_then_hold, batch=masses.size)
    slip = compute_metrics(tr, setup).phase_slip_mm["pulse_1"]
    force = tr.force_true_mn[:, -1] / 1000.0
    np.testing.assert_array_equal(force, force[0])  # the same grip for all
    ck, mg = force * 2 * mu_k, masses * 9.81
    a1 = (fp + mg - ck) / masses
    expected_mm = 1000 * (0.5 * a1 * w**2 + (a1 * w) ** 2 * masses / (2 * (ck - mg)))
    np.testing.assert_allclose(slip, expected_mm, rtol=1e-9)
    assert not tr.dropped.any()
    # the same impulse kicks a light object harder, but a heavy one is closer to the friction limit:
    # the slip is not monotonic in mass (smallest in between)
    assert slip.argmin() not in (0, masses.size - 1)


def test_slip_under_acceleration_grows_with_mass_in_one_batch() -> None:
    # static friction 2 mu_s F carries m* = 2 mu_s F / (g + 6) at 6 m/s^2 up: below m* no slip, above it
    # more slip the heavier the object
    m_star = 2 * float(ObjectParams().mu_static) * hold_force_n() / (9.81 + 6.0)
    masses = m_star * np.array([0.8, 1.02, 1.04, 1.06])
    setup = SimSetup(
        duration_s=3.0,
        accel_points=tuple(accel_blocks([(2.0, 2.1, 6.0)], ramp_s=0.02)),
        obj=ObjectParams(mass_kg=masses),
    )
    tr = rollout(setup, grip_then_hold, batch=masses.size)
    slip = compute_metrics(tr, setup).phase_slip_mm["acceleration"]
    assert slip[0] == 0.0 and np.all(np.diff(slip[1:]) > 0), slip
    assert not tr.dropped.any()


def test_upward_pulse_slips_the_object_upward() -> None:
    fp, w = 10.0, 0.002
    setup = SimSetup(duration_s=3.0, pulses=(Pulse(2.0, w, -fp),))
    tr = rollout(setup, grip_then_hold)
    # upward: a1 = (Fp - m g - ck) / m during the pulse; afterwards gravity and friction both stop it
    m, ck = float(setup.obj.mass_kg), 2 * float(setup.obj.mu_kinetic) * tr.force_true_mn[0, -1] / 1000.0
    a1 = (fp - m * 9.81 - ck) / m
    expected_mm = 1000 * (0.5 * a1 * w**2 + (a1 * w) ** 2 * m / (2 * (ck + m * 9.81)))
    assert tr.slip_position_mm[0, -1] == pytest.approx(-expected_mm, rel=1e-9)
    assert tr.slip_total_mm[0] == pytest.approx(-tr.slip_position_mm[0, -1])


def test_batch_of_identical_rollouts_gives_identical_rows() -> None:
    tr = rollout(STANDARD, proportional, batch=5)
    one = rollout(STANDARD, proportional, batch=1)
    for f in dataclasses.fields(Trace):
        v = getattr(tr, f.name)
        if isinstance(v, np.ndarray) and v.ndim >= 1 and v.shape[0] == 5:
            for i in range(5):
                np.testing.assert_array_equal(v[i], getattr(one, f.name)[0], err_msg=f.name)


def test_same_seed_same_trace_different_seed_differs_with_noise() -> None:
    faults = (Fault("force", "noise", 20.0, start_s=0.5), Fault("slip", "noise", 1.0, start_s=2.0))
    noisy = dataclasses.replace(STANDARD, faults=faults)
    a = rollout(noisy, proportional, batch=2, rng=np.random.default_rng(11))
    b = rollout(noisy, proportional, batch=2, rng=np.random.default_rng(11))
    c = rollout(noisy, proportional, batch=2, rng=np.random.default_rng(12))
    assert_traces_equal(a, b)
    assert not np.array_equal(a.force_measured_mn, c.force_measured_mn)
    assert not np.array_equal(a.voltage_v, c.voltage_v)  # the noise reaches the plant through the loop
    assert not np.array_equal(a.force_measured_mn[0], a.force_measured_mn[1])  # independent per element
    # without noise faults the generator does not matter
    assert_traces_equal(
        rollout(STANDARD, proportional, rng=np.random.default_rng(1)),
        rollout(STANDARD, proportional, rng=np.random.default_rng(2)),
    )


def test_force_gain_fault_seen_by_controller() -> None:
    setup = SimSetup(duration_s=7.0, faults=(Fault("force", "gain", 0.4, start_s=5.5),))
    tr = rollout(setup, proportional)
    after = tr.t_s >= 5.5
    expected = quantise(np.minimum(0.4 * tr.force_true_mn[0, after], 2500.0), 2.0)
    np.testing.assert_array_equal(tr.force_measured_mn[0, after], expected)
    # the controller believes the grip is weak and squeezes harder: the true force rises
    assert tr.force_true_mn[0, -1] > 1.5 * tr.force_true_mn[0, int(np.argmax(after)) - 1]


def test_stepwise_api_matches_rollout() -> None:
    tr = rollout(STANDARD, proportional, batch=2)
    sim = Sim(STANDARD, batch=2)
    res = sim.reset()
    k = 0
    while not res.done:
        np.testing.assert_array_equal(res.readings["force"], tr.force_measured_mn[:, k])
        np.testing.assert_array_equal(res.grip_state, tr.grip_state[:, k])
        assert res.t_s == tr.t_s[k]
        res = sim.step(proportional(res.readings))
        k += 1
    assert k == tr.t_s.size and res.t_s == tr.end_s
    np.testing.assert_array_equal(sim.state.slip_path_mm, tr.slip_total_mm)
    with pytest.raises(RuntimeError):
        sim.step(0.0)
    again = sim.reset()
    assert again.t_s == 0.0 and not again.done


def test_acceleration_loads_the_grip() -> None:
    # an object held at rest (m g = 0.5 of the static capacity) that 15 m/s^2 up overloads (1.26x)
    mass = 0.5 * 2 * float(ObjectParams().mu_static) * hold_force_n() / 9.81
    up = SimSetup(duration_s=3.0, accel_points=tuple(accel_blocks([(2.0, 2.5, 15.0)])), obj=ObjectParams(mass_kg=mass))
    tr = rollout(up, grip_then_hold)
    m = compute_metrics(tr, up)
    assert m.phase_slip_mm["acceleration"][0] > 0  # m (g + 15) > 2 mu_s F
    assert m.phase_slip_mm["acceleration"][0] == pytest.approx(m.slip_total_mm[0])
    win = (tr.t_s >= 2.1) & (tr.t_s < 2.4)
    np.testing.assert_allclose(tr.accel_m_s2[0, win], 15.0)
    np.testing.assert_array_equal(tr.accel_measured_m_s2[0, win], 15.0)
    down = dataclasses.replace(up, accel_points=tuple(accel_blocks([(2.0, 2.5, -8.0)])))
    assert rollout(down, grip_then_hold).slip_total_mm[0] == 0.0  # falling frame unloads the grip


def test_metrics() -> None:
    # 5 N for 20 ms: longer than a control period, so a sample sees the object slipping
    setup = SimSetup(duration_s=2.6, pulses=(Pulse(1.5, 0.02, 5.0),))
    tr = rollout(setup, grip_then_hold, batch=2)
    m = compute_metrics(tr, setup)
    T = tr.t_s.size
    total = m.time_not_touching_s + m.time_slipping_s + m.time_crushing_s + m.time_ok_s
    np.testing.assert_allclose(total, T * 0.017)
    assert m.time_not_touching_s[0] == pytest.approx(0.017 * int(np.sum(tr.force_true_mn[0] == 0)))
    assert m.time_slipping_s[0] > 0
    np.testing.assert_allclose(m.control_effort_vs, np.abs(tr.voltage_v).sum(axis=1) * 0.017)
    contact = tr.t_s >= 1.0
    assert m.peak_force_mn[0] == tr.force_true_mn[0, contact].max()
    assert m.mean_force_mn[0] == pytest.approx(tr.force_true_mn[0, contact].mean())
    assert m.phase_windows_s == {"pulse_1": (1.5, 2.0)}
    assert list(m.outcome) == ["held", "held"]

    # a controller that never closes drops the object at lift-off and has no contact force
    never = compute_metrics(rollout(setup, constant(0.0)), setup)
    assert never.outcome[0] == "dropped" and never.dropped_at_s[0] == pytest.approx(1.001)
    assert math.isnan(never.peak_force_mn[0]) and math.isnan(never.mean_force_mn[0])
    assert never.control_effort_vs[0] == 0.0

    # the run ends 0.48 s after the push: the object still slides in the last 0.5 s, so it is not held
    short = SimSetup(duration_s=2.0, pulses=(Pulse(1.5, 0.02, 5.0),))
    ended = compute_metrics(rollout(short, grip_then_hold, batch=2), short)
    assert list(ended.outcome) == ["unsettled", "unsettled"] and not ended.held.any()
    assert not ended.dropped.any() and not ended.crushed.any()

    squeeze = compute_metrics(rollout(setup, constant(5.0)), setup)
    assert squeeze.outcome[0] == "crushed" and squeeze.crushed[0] and squeeze.time_crushing_s[0] > 0


def test_a_grip_still_releasing_at_the_end_is_not_held() -> None:
    """Held means settled: the fingers opening at 0.3 V over the last 0.6 s (the force falls about 0.5 N
    in the end window, on its way below the 539 mN the can needs) is not held although nothing is
    dropped yet; the same grip kept is held."""
    setup = SimSetup(duration_s=2.6)
    calls = [0]

    def release(readings: Mapping[str, FloatArray]) -> FloatArray:
        calls[0] += 1
        late = calls[0] * setup.control_period_s > 2.0
        return np.where(late, -0.3, grip_then_hold(readings))

    m = compute_metrics(rollout(setup, release), setup)
    assert not m.dropped[0] and not m.crushed[0]
    assert m.outcome[0] == "unsettled" and not m.held[0]
    kept = compute_metrics(rollout(setup, grip_then_hold), setup)
    assert kept.outcome[0] == "held" and kept.held[0]


# ---------------------------------------------------------------- speed paths give the same results


def random_setup(rng: np.random.Generator, batch: int) -> SimSetup:
    """A random trial: plant parameters (per element in a batch, sometimes), timing, lift-off, pulses,
    acceleration blocks and sensor faults of every kind."""

    def p(lo: float, hi: float) -> float | np.ndarray:
        return float(rng.uniform(lo, hi)) if batch == 1 or rng.random() < 0.5 else rng.uniform(lo, hi, batch)

    dt = float(rng.choice([0.001, 0.0005, 0.002]))
    n_sub = int(rng.integers(2, 20))
    duration = float(rng.uniform(1.5, 3.5))
    lift = float(rng.uniform(0.2, 1.2))
    mu_s = p(0.4, 0.9)
    gripper = GripperParams(
        kv_mm_s_per_volt=p(2, 6),
        tau_s=p(0.01, 0.06),
        gap_mm=p(0.5, 6),
        max_squeeze_mm=p(3, 20),
        stiffness_n_per_mm=p(0.2, 1.0),
        finger_length_mm=p(3, 40),
        slip_threshold_mm_s=p(0.5, 2),
    )
    obj = ObjectParams(
        mass_kg=p(0.03, 0.3),
        mu_static=mu_s,
        mu_kinetic=np.asarray(mu_s) * rng.uniform(0.5, 1.0),
        crush_force_n=p(1.5, 8),
    )
    pulses = tuple(
        Pulse(
            float(rng.uniform(lift, duration)),
            float(rng.uniform(0.0005, 0.02)),
            float(rng.choice([-1, 1]) * rng.uniform(0.5, 15)),
        )
        for _ in range(rng.integers(0, 4))
    )
    blocks, t = [], lift
    for _ in range(rng.integers(0, 3)):
        start = t + float(rng.uniform(0.05, 0.5))
        t = start + float(rng.uniform(0.2, 0.6))
        blocks.append((start, t, float(rng.uniform(-12, 12))))
    faults = []
    for _ in range(rng.integers(0, 3)):
        kind = str(rng.choice(["gain", "offset", "stuck", "dead", "noise"]))
        value = {
            "gain": rng.uniform(0.3, 2),
            "offset": rng.uniform(-200, 200),
            "stuck": math.nan if rng.random() < 0.5 else rng.uniform(0, 1000),
            "dead": math.nan,
            "noise": rng.uniform(0, 30),
        }[kind]
        start = float(rng.uniform(0, duration))
        sensor = str(rng.choice(["slip", "force", "acceleration"]))
        faults.append(Fault(sensor, kind, float(value), start, start + float(rng.uniform(0.1, 3))))
    return SimSetup(
        duration_s=duration,
        control_period_s=n_sub * dt,
        dt_s=dt,
        gripper=gripper,
        obj=obj,
        faults=tuple(faults),
        pulses=pulses,
        accel_points=tuple(accel_blocks(blocks, ramp_s=0.04)),
        liftoff_s=lift,
    )


RULEBASES = ("table-5.1-supervised", "table-5.2")
NETS = [network_from_spec(load_spec(resolve(name, "rulebases")).spec) for name in RULEBASES]


def random_controller(rng: np.random.Generator) -> Callable[[], Controller]:
    """A factory of fresh controllers of one random kind (some keep state, so each rollout gets its own)."""
    kind = int(rng.integers(0, 5))
    if kind == 0:  # proportional on force and slip
        target, kf, ks = rng.uniform(300, 3000), rng.uniform(0.001, 0.01), rng.uniform(0, 0.2)
        return lambda: lambda r: np.clip(kf * (target - r["force"]) + ks * r["slip"], -5, 5)
    if kind == 1:  # close, then hold with 0 V
        thr, v = rng.uniform(200, 2400), rng.uniform(1, 5)
        return lambda: lambda r: np.where(r["force"] < thr, v, 0.0)
    if kind == 2:  # a fuzzy rule base (the scalar path for B=1, forward for a batch)
        net = NETS[int(rng.integers(0, len(NETS)))]
        return lambda: network_controller(net)
    if kind == 3:  # a fixed voltage sequence that opens and closes: limits, drops, reversals
        seq = rng.uniform(-6, 6, 400) * (rng.random(400) < 0.6)

        def sequence() -> Controller:
            k = [0]

            def control(r: Mapping[str, FloatArray]) -> FloatArray:
                k[0] += 1
                return np.full(r["force"].shape, seq[(k[0] // 7) % seq.size])

            return control

        return sequence
    thr = rng.uniform(500, 2000)  # three-level: close, hold, ease off
    return lambda: lambda r: np.where(r["force"] < thr, 4.0, np.where(r["force"] > thr + 300, -0.75, 0.0))


def assert_traces_close(a: Trace, b: Trace, rtol: float = 1e-9, atol: float = 1e-9) -> None:
    """Float signals agree to ``rtol``/``atol`` (NaN where NaN); flags, grip states, times exactly."""
    for f in dataclasses.fields(Trace):
        x, y = np.asarray(getattr(a, f.name)), np.asarray(getattr(b, f.name))
        if x.dtype.kind == "f" and not f.name.endswith("_at_s") and f.name not in ("t_s", "end_s"):
            np.testing.assert_allclose(x, y, rtol=rtol, atol=atol, err_msg=f.name)
        else:
            np.testing.assert_array_equal(x, y, err_msg=f.name)


def macro_share(setup: SimSetup, make: Callable[[], Controller], batch: int, seed: int) -> tuple[int, int]:
    """(control periods advanced by the macro step, control periods) in one trial."""
    sim = Sim(setup, batch, np.random.default_rng(seed))
    res, control = sim.reset(), make()
    while not res.done:
        res = sim.step(control(res.readings))
    return sim.macro_periods, sim.n_steps


@pytest.mark.slow
@pytest.mark.parametrize("batch, trials", [(1, 60), (4, 8)])
def test_macro_steps_give_the_physics_steps_results_on_random_trials(batch: int, trials: int) -> None:
    macro = total = 0
    for seed in range(trials):
        rng = np.random.default_rng(1000 * batch + seed)
        setup, make = random_setup(rng, batch), random_controller(rng)
        fast = rollout(setup, make(), batch=batch, rng=np.random.default_rng(seed))
        slow = rollout(setup, make(), batch=batch, rng=np.random.default_rng(seed), macro_steps=False)
        assert_traces_close(fast, slow)
        m, n = macro_share(setup, make, batch, seed)
        macro, total = macro + m, total + n
    assert macro > 0.3 * total  # the macro step did most of the work, so the comparison means something


@pytest.mark.slow
def test_scalar_backend_gives_the_array_backends_numbers_exactly() -> None:
    for seed in range(20):
        rng = np.random.default_rng(seed)
        setup, make = random_setup(rng, 1), random_controller(rng)
        for macro in (True, False):
            a = rollout(setup, make(), rng=np.random.default_rng(seed), macro_steps=macro)
            b = rollout(setup, make(), rng=np.random.default_rng(seed), macro_steps=macro, scalar=False)
            assert_traces_equal(a, b)


def test_a_held_object_is_advanced_by_macro_steps() -> None:
    sim = Sim(STANDARD)
    res = sim.reset()
    while not res.done:
        res = sim.step(grip_then_hold(res.readings))
    assert sim.macro_periods > 0.8 * sim.n_steps
    again = Sim(STANDARD, macro_steps=False)
    assert again.reset().t_s == 0.0 and again.macro_periods == 0


def test_scalar_backend_keeps_the_array_interface() -> None:
    sim = Sim(STANDARD)
    res = sim.reset()
    for _ in range(80):  # into contact
        res = sim.step(3.0)  # a Python float is a valid voltage
    assert res.state.x_mm.shape == (1,) and res.state.dropped.dtype == bool
    assert res.grip_state.shape == (1,) and res.grip_state.dtype == np.int8
    assert all(v.shape == (1,) for v in res.readings.values())
    np.testing.assert_array_equal(sim.voltage, [3.0])
    assert sim.state.x_mm[0] == res.state.x_mm[0] > 0
    res = sim.step(np.array([9.0]))
    np.testing.assert_array_equal(sim.voltage, [5.0])  # clipped
    with pytest.raises(ValueError):
        sim.step(np.array([1.0, 2.0]))  # not a batch of one
    with pytest.raises(ValueError, match="non-finite"):
        sim.step(math.inf)
    with pytest.raises(InputError, match="one plant"):
        Sim(STANDARD, batch=2, scalar=True)


def test_numeric_core_imports_no_spec_or_ui_libraries() -> None:
    import subprocess
    import sys

    # every module of the numeric core, found, not listed: a new one is covered without editing this test.
    # The kernel modules (learn.kernels, sim.kernels) are numba's, which itself imports yaml (for its own
    # configuration file): they are held to importing math, numpy and numba only, read from their source
    kernels = ("nfgrip_cli.learn.kernels", "nfgrip_cli.sim.kernels")
    code = (
        "import sys, importlib, pkgutil\n"
        "for sub in ('fuzzy', 'plant', 'sim', 'learn', 'experiments'):\n"
        "    pkg = importlib.import_module('nfgrip_cli.' + sub)\n"
        "    for m in pkgutil.walk_packages(pkg.__path__, f'nfgrip_cli.{sub}.'):\n"
        f"        if m.name not in {kernels!r}:\n"
        "            importlib.import_module(m.name)\n"
        "front = ('pydantic', 'yaml', 'rich', 'typer', 'gymnasium', 'matplotlib', 'ray', 'numba', 'mujoco')\n"
        "bad = [m for m in front if m in sys.modules]\n"
        "assert not bad, bad\n"
    )
    subprocess.run([sys.executable, "-c", code], check=True)
    import ast
    from pathlib import Path

    import nfgrip_cli

    for module in kernels:
        path = Path(nfgrip_cli.__file__).parent.joinpath(*module.split(".")[1:]).with_suffix(".py")
        tree = ast.parse(path.read_text())
        names = {a.name.split(".")[0] for n in ast.walk(tree) if isinstance(n, ast.Import) for a in n.names}
        names |= {n.module.split(".")[0] for n in ast.walk(tree) if isinstance(n, ast.ImportFrom) and n.module}
        names |= {"." for n in ast.walk(tree) if isinstance(n, ast.ImportFrom) and n.level}  # no package imports
        assert names <= {"__future__", "math", "numpy", "numba"}, (module, names)


def test_only_the_mujoco_plant_imports_mujoco() -> None:
    # mujoco is an extra: one module imports it (inside a function, so the numeric core imports without it;
    # the test above checks that importing every module of the core leaves it out of sys.modules)
    import ast
    from pathlib import Path

    import nfgrip_cli

    root = Path(nfgrip_cli.__file__).parent
    importers = set()
    for path in root.rglob("*.py"):
        tree = ast.parse(path.read_text())
        names = {a.name.split(".")[0] for n in ast.walk(tree) if isinstance(n, ast.Import) for a in n.names}
        names |= {n.module.split(".")[0] for n in ast.walk(tree) if isinstance(n, ast.ImportFrom) and n.module}
        if "mujoco" in names:
            importers.add(path.relative_to(root).as_posix())
    assert importers == {"plant/mujoco_plant.py"}


# ---------------------------------------------------------------- the step contract


def test_terminated_is_drop_or_crush_and_truncated_is_time() -> None:
    sim = Sim([SimSetup(duration_s=2.0), SimSetup(duration_s=2.0)])
    res = sim.reset()
    assert not res.terminated.any() and not res.truncated
    dropped_at = None
    while not res.truncated:
        # element 0 never closes (dropped at lift-off), element 1 squeezes until it crushes
        res = sim.step(np.array([0.0, 5.0]))
        if dropped_at is None and res.terminated[0]:
            dropped_at = res.t_s
    assert res.terminated.tolist() == [True, True]
    assert res.state.dropped.tolist() == [True, False] and res.state.crushed.tolist() == [False, True]
    assert dropped_at is not None and 1.0 <= dropped_at < 1.02
    assert res.done == res.truncated and sim.k == sim.n_steps


def test_an_acceleration_limit_clips_the_desired_profile_and_the_accelerometer_sees_it() -> None:
    from nfgrip_cli.sim.setup import Action

    setup = SimSetup(duration_s=3.0, accel_points=tuple(accel_blocks([(1.5, 2.5, 8.0)], ramp_s=0.05)))

    def limited(signals: Mapping[str, FloatArray]) -> Action:
        return Action(grip_then_hold(signals), 3.0)

    tr = rollout(setup, limited)
    np.testing.assert_allclose(tr.accel_m_s2, np.clip(tr.accel_desired_m_s2, -3.0, 3.0))
    assert tr.accel_desired_m_s2.max() == 8.0 and tr.accel_m_s2.max() == 3.0
    np.testing.assert_array_equal(tr.accel_measured_m_s2, quantise(tr.accel_m_s2, 0.01))
    free = rollout(setup, grip_then_hold)
    np.testing.assert_array_equal(free.accel_m_s2, free.accel_desired_m_s2)
    # the limited arm loads the grip less: no more slip than with the full profile
    assert tr.slip_total_mm[0] <= free.slip_total_mm[0]
    with pytest.raises(ValueError, match="NaN or negative"):
        rollout(setup, lambda s: Action(0.0, -1.0))


def test_a_reward_sees_state_action_next_state_and_readings() -> None:
    calls: list[tuple[float, float]] = []

    class SlipCost:
        def reset(self, batch: int) -> None:
            calls.clear()

        def __call__(self, state, voltage, next_state, readings, grip):  # type: ignore[no-untyped-def]
            calls.append((float(voltage[0]), float(next_state.slip_path_mm[0] - state.slip_path_mm[0])))
            return -(next_state.slip_path_mm - state.slip_path_mm)

    for scalar in (True, False):
        sim = Sim(STANDARD, reward=SlipCost(), scalar=scalar)
        res = sim.reset()
        assert res.reward is None
        total = 0.0
        while not res.truncated:
            res = sim.step(proportional(res.signals))
            assert res.reward is not None
            total += float(res.reward[0])
        assert len(calls) == sim.n_steps
        assert total == pytest.approx(-float(sim.state.slip_path_mm[0]), rel=1e-12)
        assert any(v > 0 for v, _ in calls)


def test_a_noise_fault_needs_a_generator() -> None:
    noisy = SimSetup(duration_s=0.5, faults=(Fault("force", "noise", 10.0),))
    with pytest.raises(InputError, match="random generator"):
        rollout(noisy, proportional)


def test_the_encoder_sees_a_slip_that_the_instant_sample_misses() -> None:
    pulse = (Pulse(3.0005, 0.002, -10.0),)  # upward knock, between two samples (3.009 and 3.026 s)
    base = SimSetup(duration_s=3.5, pulses=pulse)
    instant = dataclasses.replace(base, sensors=dataclasses.replace(base.sensors, slip_mode="instant"))
    enc, ins = rollout(base, grip_then_hold), rollout(instant, grip_then_hold)
    np.testing.assert_array_equal(enc.slip_path_mm, ins.slip_path_mm)  # the same plant, other sensor
    moved = float(enc.slip_total_mm[0])
    assert moved > 0.05  # the knock makes the object slide ...
    assert ins.slip_measured_mm_s.max() == 0.0  # ... between two samples: |u| is 0 at every sample
    # the encoder reads the distance over each period / the period, quantised to 0.5 mm/s and clipped
    period = base.control_period_s
    expected = quantise(np.clip(np.diff(enc.slip_path_mm[0]) / (base.substeps * base.dt_s), 0, 80), 0.5)
    np.testing.assert_array_equal(enc.slip_measured_mm_s[0, 1:], expected)
    assert enc.slip_measured_mm_s[0, 0] == 0.0
    assert enc.slip_measured_mm_s.max() == pytest.approx(quantise(moved / period, 0.5), abs=0.5)
    assert enc.slip_measured_mm_s.max() >= 0.5


def test_a_trial_continues_from_where_another_left_the_plant() -> None:
    # 240 periods of 17 ms = 4.08 s; a held object, no events: two halves make the whole
    whole = SimSetup(duration_s=8.16)
    first = SimSetup(duration_s=4.08)
    second = SimSetup(duration_s=4.08, liftoff_s=0.0)  # the object is already lifted
    full = rollout(whole, proportional)
    sim = Sim(first)
    res = sim.reset()
    while not res.truncated:
        res = sim.step(proportional(res.signals))
    sim2 = Sim(second)
    res = sim2.reset(initial=sim.state)
    volts = []
    while not res.truncated:
        v = proportional(res.signals)
        volts.append(float(v[0]))
        res = sim2.step(v)
    np.testing.assert_array_equal(volts, full.voltage_v[0, 240:])
    sim_whole = Sim(whole)
    res = sim_whole.reset()
    while not res.truncated:
        res = sim_whole.step(proportional(res.signals))
    for f in ("x_mm", "v_mm_s", "force_N", "slip_path_mm", "dropped"):
        np.testing.assert_array_equal(getattr(sim2.state, f), getattr(sim_whole.state, f), err_msg=f)
    # a batch may mix lift-off times: each element as it would be alone
    mixed = rollout([first, second], proportional, scalar=False)
    alone = rollout(second, proportional)
    np.testing.assert_array_equal(mixed.slip_path_mm[1], alone.slip_path_mm[0])
    np.testing.assert_array_equal(mixed.voltage_v[1], alone.voltage_v[0])
    np.testing.assert_array_equal(mixed.voltage_v[0], rollout(first, proportional).voltage_v[0])


def test_regrip_restarts_an_element_as_a_fresh_trial_from_now() -> None:
    quiet = SimSetup(duration_s=4.08)
    sim = Sim(quiet, batch=2)
    res = sim.reset()
    for _ in range(120):  # 2.04 s
        res = sim.step(proportional(res.signals))
    held = sim.state
    res = sim.regrip(np.array([False, True]))
    assert res.state.x_mm[1] == 0.0 and res.state.x_mm[0] == held.x_mm[0]
    after = []
    while not res.truncated:
        v = proportional(res.signals)
        after.append(v)
        res = sim.step(v)
    fresh = rollout(SimSetup(duration_s=2.04), proportional)
    # the restarted element does what a fresh trial does: grips, is supported for liftoff_s, lifts, holds
    np.testing.assert_allclose(np.array(after)[:, 1], fresh.voltage_v[0], atol=1e-9)
    assert not sim.state.dropped.any()
