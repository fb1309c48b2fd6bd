"""Closed-loop simulation: Sim, rollout, Trace and metrics (nfgrip_cli.sim)."""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable, Mapping

import numpy as np
import pytest

from nfgrip_cli.errors import InputError
from nfgrip_cli.plant import Fault, ObjectParams, Pulse, accel_blocks
from nfgrip_cli.plant.sensors import quantise
from nfgrip_cli.sim import Sim, SimSetup, Trace, compute_metrics, rollout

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
    tr = rollout(SimSetup(duration_s=0.8), constant(3.0))
    # x(t) = Kv V (t - tau (1 - exp(-t / tau))) = gap: t_c = 5/12 + 0.03 s (exp(-t_c / tau) ~ 1e-6)
    t_c = 5.0 / 12.0 + 0.03
    first = int(np.argmax(tr.force_true_mn[0] > 0))
    assert tr.t_s[first - 1] < t_c <= tr.t_s[first]
    # in contact the force follows the same exact solution, and the recorded voltage is what was applied
    t = tr.t_s[first:]
    x = 12.0 * (t - 0.03 * (1 - np.exp(-t / 0.03)))
    np.testing.assert_allclose(tr.force_true_mn[0, first:], 1000 * 0.5 * (x - 5.0), rtol=1e-9)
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


def test_pulse_slip_matches_the_impulse_analysis_for_each_mass() -> None:
    # stuck object, grip force F held by the worm drive, kinetic friction ck = 2 mu_k F:
    # during the pulse a1 = (Fp + m g - ck) / m; afterwards it decelerates at (ck - m g) / m and sticks.
    masses, mu_k = np.array([0.03, 0.05, 0.08, 0.1, 0.12]), 0.5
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
    # grip force ~1.68 N: static friction carries 0.1 kg at 6 m/s^2 up, not 0.13 kg and more
    masses = np.array([0.1, 0.13, 0.135, 0.14])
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
    setup = SimSetup(duration_s=3.0, pulses=(Pulse(2.0, 0.002, -10.0),))
    tr = rollout(setup, grip_then_hold)
    assert tr.slip_position_mm[0, -1] < -0.5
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
    up = SimSetup(duration_s=3.0, accel_points=tuple(accel_blocks([(2.0, 2.5, 15.0)])))
    tr = rollout(up, grip_then_hold)
    m = compute_metrics(tr, up)
    assert m.phase_slip_mm["acceleration"][0] > 0  # 0.1 (9.81 + 15) N > 2 * 0.6 * F (F ~ 1.6 N)
    assert m.phase_slip_mm["acceleration"][0] == pytest.approx(m.slip_total_mm[0])
    win = (tr.t_s >= 2.1) & (tr.t_s < 2.4)
    np.testing.assert_allclose(tr.accel_m_s2[0, win], 15.0)
    np.testing.assert_array_equal(tr.accel_measured_m_s2[0, win], 15.0)
    down = dataclasses.replace(up, accel_points=tuple(accel_blocks([(2.0, 2.5, -8.0)])))
    assert rollout(down, grip_then_hold).slip_total_mm[0] == 0.0  # falling frame unloads the grip


def test_metrics() -> None:
    setup = SimSetup(duration_s=2.0, pulses=(Pulse(1.5, 0.002, 10.0),))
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

    squeeze = compute_metrics(rollout(setup, constant(5.0)), setup)
    assert squeeze.outcome[0] == "crushed" and squeeze.crushed[0] and squeeze.time_crushing_s[0] > 0


def test_numeric_core_imports_no_spec_or_ui_libraries() -> None:
    import subprocess
    import sys

    code = (
        "import sys, nfgrip_cli.plant, nfgrip_cli.sim; "
        "bad = [m for m in ('pydantic', 'yaml', 'rich', 'typer') if m in sys.modules]; "
        "assert not bad, bad"
    )
    subprocess.run([sys.executable, "-c", code], check=True)
