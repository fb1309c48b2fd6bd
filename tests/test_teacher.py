"""The simulated keyboard operator of Section 5.4.1 (nfgrip_cli.learn.teacher)."""

from __future__ import annotations

import dataclasses
import subprocess
import sys

import numpy as np
import pytest

from nfgrip_cli.build import setup_from_scenario
from nfgrip_cli.errors import InputError
from nfgrip_cli.learn.teacher import (
    FIXED_KEYS_V,
    STEP_KEYS_V,
    DemonstrationError,
    Demonstrations,
    DisturbanceParams,
    OperatorParams,
    choose_key,
    randomise_disturbances,
    record_demonstrations,
)
from nfgrip_cli.plant.gripper import GRAVITY_M_S2, OK
from nfgrip_cli.resources import resolve
from nfgrip_cli.sim.rollout import Sim, SimSetup, Trace, rollout
from nfgrip_cli.specs.loader import load_spec

ROW_ARRAYS = ("trial", "t_s", "slip_mm_s", "force_mn", "accel_m_s2", "voltage_v")
TRIAL_ARRAYS = ("trial_setup", "trial_mass_kg", "trial_attempt", "trial_delay_s")


@pytest.fixture(scope="module")
def cans() -> list[SimSetup]:
    return [setup_from_scenario(load_spec(resolve(f"can-{m}g", "scenarios")).spec) for m in (50, 125, 210)]


@pytest.fixture(scope="module")
def demos(cans: list[SimSetup]) -> Demonstrations:
    return record_demonstrations(cans, 6, OperatorParams(), np.random.default_rng(3), max_attempts=60)


@pytest.fixture(scope="module")
def clumsy(cans: list[SimSetup]) -> tuple[OperatorParams, Demonstrations]:
    """An operator who grips too lightly (below what friction needs): many cans fall."""
    params = OperatorParams(hold_ratio=0.8)
    return params, record_demonstrations(cans[:1], 2, params, np.random.default_rng(2), max_attempts=40)


def replay(setup: SimSetup, t_rows: np.ndarray, v_rows: np.ndarray) -> Trace:
    """Re-run a trial with the recorded voltages; a paused period keeps the last recorded voltage."""
    times = Sim(setup).sample_times()
    idx = np.searchsorted(t_rows, times + 1e-9, side="right") - 1
    assert idx[0] == 0, "the first control period is always recorded"
    volts = iter(v_rows[idx])
    return rollout(setup, lambda readings: next(volts))


def test_numeric_core_imports_no_front_end_libraries() -> None:
    code = (
        "import sys, nfgrip_cli.learn.teacher\n"
        "bad = [m for m in ('pydantic', 'yaml', 'rich', 'typer') if m in sys.modules]\n"
        "assert not bad, bad\n"
    )
    subprocess.run([sys.executable, "-c", code], check=True)


def test_same_seed_same_data_other_seed_other_data(cans: list[SimSetup], demos: Demonstrations) -> None:
    again = record_demonstrations(cans, 6, OperatorParams(), np.random.default_rng(3), max_attempts=60)
    for name in ROW_ARRAYS + TRIAL_ARRAYS:
        assert np.array_equal(getattr(demos, name), getattr(again, name)), name
    assert again.attempt_outcomes == demos.attempt_outcomes
    assert again.trial_setups == demos.trial_setups
    other = record_demonstrations(cans, 6, OperatorParams(), np.random.default_rng(4), max_attempts=60)
    assert not (
        other.n_rows == demos.n_rows
        and np.array_equal(other.voltage_v, demos.voltage_v)
        and np.array_equal(other.force_mn, demos.force_mn)
    )


def test_shapes_and_bookkeeping(cans: list[SimSetup], demos: Demonstrations) -> None:
    n = demos.n_rows
    assert n > 0
    for name in ROW_ARRAYS:
        assert getattr(demos, name).shape == (n,), name
    assert demos.n_kept == 6
    assert np.array_equal(np.unique(demos.trial), np.arange(6))
    assert np.all(np.diff(demos.trial) >= 0)
    assert demos.rows_per_trial.sum() == n
    # kept trials are spread evenly over the setups, in turn
    assert demos.trial_setup.tolist() == [0, 1, 2, 0, 1, 2]
    assert np.allclose(demos.trial_mass_kg, [0.05, 0.125, 0.21] * 2)
    assert demos.attempts == demos.n_kept + sum(demos.discarded.values())
    assert [demos.attempt_outcomes[a] for a in demos.trial_attempt] == ["kept"] * 6
    assert [demos.attempt_setup[a] for a in demos.trial_attempt] == demos.trial_setup.tolist()
    # the operator's delay is a whole number of control periods
    steps = demos.trial_delay_s / 0.017
    assert np.allclose(steps, np.round(steps))
    # within a trial, time increases by whole control periods
    for i in range(demos.n_kept):
        t = demos.t_s[demos.trial == i]
        assert t[0] == 0.0
        gaps = np.diff(t) / 0.017
        assert np.all(gaps > 0.5) and np.allclose(gaps, np.round(gaps))


def test_kept_trials_end_with_the_can_held(demos: Demonstrations) -> None:
    for i, setup in enumerate(demos.trial_setups):
        rows = demos.trial == i
        trace = replay(setup, demos.t_s[rows], demos.voltage_v[rows])
        assert not trace.dropped[0] and not trace.crushed[0]
        assert trace.grip_state[0, -1] == OK
        # the recorded rows are exactly what the sensors read at those times
        k = np.searchsorted(trace.t_s, demos.t_s[rows] - 1e-9)
        assert np.allclose(trace.t_s[k], demos.t_s[rows])
        assert np.array_equal(trace.slip_measured_mm_s[0, k], demos.slip_mm_s[rows])
        assert np.array_equal(trace.force_measured_mn[0, k], demos.force_mn[rows])
        assert np.array_equal(trace.voltage_v[0, k], demos.voltage_v[rows])


def test_randomised_disturbances_differ_per_trial_and_leave_the_setup_alone(
    cans: list[SimSetup], demos: Demonstrations
) -> None:
    original = [c.pulses for c in cans]
    pulses = [s.pulses for s in demos.trial_setups]
    assert all(pulses) and len(set(pulses)) == len(pulses)
    assert [c.pulses for c in cans] == original  # the scenarios' own pulses are untouched
    for setup, mass in zip(demos.trial_setups, demos.trial_mass_kg, strict=True):
        sizes = np.abs([p.force_N for p in setup.pulses]) / (mass * GRAVITY_M_S2)
        assert np.all((sizes >= 0.5 - 1e-9) & (sizes <= 3.0 + 1e-9))
        starts = np.array([p.start_s for p in setup.pulses])
        assert np.all(starts >= setup.liftoff_s + 1.0) and np.all(starts + 0.002 <= setup.duration_s - 1.0)
        assert np.all(np.diff(starts) > 0)
    # the same draw twice from equal generators: equal setups; the input setup is not mutated
    a = randomise_disturbances(cans[0], np.random.default_rng(7), DisturbanceParams())
    b = randomise_disturbances(cans[0], np.random.default_rng(7), DisturbanceParams())
    assert a == b and a.pulses != cans[0].pulses and cans[0].pulses == original[0]
    assert dataclasses.replace(a, pulses=cans[0].pulses) == cans[0]


def test_discarded_trials_are_counted_and_never_kept(cans: list[SimSetup], clumsy) -> None:
    params, demos = clumsy
    assert demos.n_kept == 2
    assert demos.discarded["dropped"] > 0
    assert demos.attempts == 2 + sum(demos.discarded.values())
    assert demos.attempt_outcomes.count("kept") == 2
    assert set(demos.attempt_outcomes) <= {"kept", "dropped", "crushed", "not_ok"}
    for i, setup in enumerate(demos.trial_setups):
        rows = demos.trial == i
        trace = replay(setup, demos.t_s[rows], demos.voltage_v[rows])
        assert not trace.dropped[0] and not trace.crushed[0] and trace.grip_state[0, -1] == OK
    # too few attempts allowed: an error that says how many were kept
    message = r"kept only [0-2] of 3 trials in 3 attempts \(dropped [1-3]"
    with pytest.raises(DemonstrationError, match=message):
        record_demonstrations(cans[:1], 3, params, np.random.default_rng(2), max_attempts=3)


def test_the_operator_only_uses_the_keys(demos: Demonstrations) -> None:
    v = demos.voltage_v
    assert np.all((v >= -5.0) & (v <= 5.0))
    fixed = np.array(FIXED_KEYS_V)
    steps = np.array([0.0, *STEP_KEYS_V, *(-s for s in STEP_KEYS_V)])
    used_fixed, used_step = set(), set()
    for i in range(demos.n_kept):
        vt = np.concatenate([[0.0], v[demos.trial == i]])  # the motor starts at 0 V
        for before, after in zip(vt[:-1], vt[1:], strict=True):
            is_fixed = np.isclose(after, fixed, atol=1e-9).any()
            is_step = np.isclose(after - before, steps, atol=1e-9).any()
            assert is_fixed or is_step, (before, after)
            if after != before and is_fixed:
                used_fixed.add(round(after, 2))
            elif after != before:
                used_step.add(round(after - before, 2))
    assert {5.0, 0.0, 1.5} <= used_fixed
    assert used_step  # fine adjustments through the step keys


def test_paused_periods_are_not_recorded(cans: list[SimSetup], demos: Demonstrations) -> None:
    gaps = np.concatenate([np.diff(demos.t_s[demos.trial == i]) for i in range(demos.n_kept)])
    assert np.any(gaps > 1.5 * 0.017)  # pauses leave holes in the data
    full = Sim(cans[0]).n_steps
    assert np.any(demos.rows_per_trial < full)
    calm = record_demonstrations(cans, 3, OperatorParams(pause_prob=0.0), np.random.default_rng(3), 30)
    gaps = np.concatenate([np.diff(calm.t_s[calm.trial == i]) for i in range(calm.n_kept)])
    assert np.allclose(gaps, 0.017)
    assert np.all(calm.rows_per_trial == full)


@pytest.fixture(scope="module")
def demos15(cans: list[SimSetup]) -> Demonstrations:
    """What ``nfgrip data record`` records by default: 15 kept trials (the chapter's 15 collections)."""
    return record_demonstrations(cans, 15, OperatorParams(), np.random.default_rng(3), max_attempts=60)


def test_the_data_are_informative(demos15: Demonstrations) -> None:
    # 15 trials, not 6: at the calibrated friction (mu_s 0.91) the knocks (0.5-3 x the can's weight) make the
    # can slip visibly less often than at mu_s 0.6; 6 trials of seed 3 hold only 2 rows above 5 mm/s
    demos = demos15
    slip = demos.slip_mm_s > 5.0
    held = (demos.slip_mm_s == 0.0) & (demos.force_mn > np.median(demos.force_mn))
    assert slip.sum() >= 10 and held.sum() >= 100
    assert demos.voltage_v[slip].mean() > demos.voltage_v[held].mean() + 0.2
    # without contact the operator closes the fingers fast
    assert demos.voltage_v[demos.force_mn == 0.0].mean() > 3.0
    x = demos.inputs(("slip", "force", "acceleration"))
    assert x.shape == (demos.n_rows, 3) and np.array_equal(x[:, 1], demos.force_mn)


def test_choose_key() -> None:
    p = OperatorParams()
    assert choose_key(0.0, 5.0, p) == 5.0
    assert choose_key(0.0, 0.0, p) is None
    assert choose_key(5.0, 5.0, p) is None
    assert choose_key(3.9, 0.3, p) == 0.0  # a fixed key beats many steps
    assert choose_key(0.0, 0.3, p) == 0.25
    assert choose_key(0.25, 0.3, p) is None  # no key gets closer than staying (0.35 is as far)
    assert choose_key(1.5, 1.4, p) == pytest.approx(1.4)
    assert choose_key(0.0, -0.6, p) == -0.25
    assert choose_key(4.9, 6.0, p) == 5.0


def test_parameter_checks(cans: list[SimSetup]) -> None:
    with pytest.raises(InputError, match="reaction_delay_s"):
        OperatorParams(reaction_delay_s=-0.1)
    with pytest.raises(InputError, match="pause_prob"):
        OperatorParams(pause_prob=1.5)
    with pytest.raises(InputError, match="at least one pulse"):
        DisturbanceParams(pulses=(0, 3))
    rng = np.random.default_rng(0)
    with pytest.raises(InputError, match="n_keep"):
        record_demonstrations(cans, 0, OperatorParams(), rng, 10)
    with pytest.raises(InputError, match="no setups"):
        record_demonstrations([], 1, OperatorParams(), rng, 10)
