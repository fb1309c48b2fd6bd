"""The simulated keyboard operator of Section 5.4.1 (nfgrip_cli.plant.operator)."""

from __future__ import annotations

import dataclasses
import subprocess
import sys

import numpy as np
import pytest

from nfgrip_cli import errors
from nfgrip_cli.build import setup_from_scenario
from nfgrip_cli.errors import InputError
from nfgrip_cli.plant import operator
from nfgrip_cli.plant.gripper import GRAVITY_M_S2, OK, ObjectParams
from nfgrip_cli.plant.operator import (
    ATTEMPT_STREAMS,
    FIXED_KEYS_V,
    STEP_KEYS_V,
    DemonstrationError,
    Demonstrations,
    DisturbanceParams,
    OperatorParams,
    Perception,
    attempt_streams,
    choose_key,
    intended_voltage,
    random_pulses,
    randomise_disturbances,
    record_demonstrations,
)
from nfgrip_cli.resources import resolve
from nfgrip_cli.sim.rollout import Sim, rollout
from nfgrip_cli.sim.setup import SimSetup
from nfgrip_cli.sim.trace import Trace
from nfgrip_cli.specs.loader import load_spec

ROW_ARRAYS = ("trial", "t_s", "slip_mm_s", "force_mn", "accel_m_s2", "voltage_v")
TRIAL_ARRAYS = ("trial_setup", "trial_mass_kg", "trial_attempt", "trial_delay_s")


@pytest.fixture(scope="module")
def cans() -> list[SimSetup]:
    return [setup_from_scenario(load_spec(resolve(f"can-{m}g", "scenarios")).spec) for m in (50, 125, 210)]


def seq(n: int) -> np.random.SeedSequence:
    return np.random.SeedSequence(n)


@pytest.fixture(scope="module")
def demos(cans: list[SimSetup]) -> Demonstrations:
    return record_demonstrations(cans, 6, OperatorParams(), seq(3), max_attempts=60)


@pytest.fixture(scope="module")
def clumsy(cans: list[SimSetup]) -> tuple[OperatorParams, Demonstrations]:
    """An operator who grips the 210 g can barely above what friction needs, never harder: many cans fall."""
    need_mn = 0.21 * GRAVITY_M_S2 / (2 * float(ObjectParams().mu_static)) * 1000.0  # the plant's, not a number
    params = OperatorParams(hold_mn=1.2 * need_mn, slip_gain_v_per_mm_s=0.0)  # 20 % above: knocks drop some
    return params, record_demonstrations(cans[2:], 2, params, seq(2), max_attempts=40)


def replay(setup: SimSetup, t_rows: np.ndarray, v_rows: np.ndarray) -> Trace:
    """Re-run a trial with the recorded voltages; a paused period keeps the last recorded voltage."""
    times = Sim(setup, 1, np.random.default_rng(0)).sample_times()
    idx = np.searchsorted(t_rows, times + 1e-9, side="right") - 1
    assert idx[0] == 0, "the first control period is always recorded"
    volts = iter(v_rows[idx])
    return rollout(setup, lambda readings: next(volts), rng=np.random.default_rng(0))


def test_numeric_core_imports_no_front_end_libraries() -> None:
    code = (
        "import sys, nfgrip_cli.plant.operator\n"
        "bad = [m for m in ('pydantic', 'yaml', 'rich', 'typer') if m in sys.modules]\n"
        "assert not bad, bad\n"
    )
    subprocess.run([sys.executable, "-c", code], check=True)


def test_same_seed_same_data_other_seed_other_data(cans: list[SimSetup], demos: Demonstrations) -> None:
    again = record_demonstrations(cans, 6, OperatorParams(), seq(3), max_attempts=60)
    for name in ROW_ARRAYS + TRIAL_ARRAYS:
        assert np.array_equal(getattr(demos, name), getattr(again, name)), name
    assert again.attempt_outcomes == demos.attempt_outcomes
    assert again.trial_setups == demos.trial_setups
    other = record_demonstrations(cans, 6, OperatorParams(), seq(4), max_attempts=60)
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
        record_demonstrations(cans[2:], 3, params, seq(2), max_attempts=3)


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
    assert {2.7, 0.0} <= used_fixed
    assert used_step  # fine adjustments through the step keys


def test_paused_periods_are_not_recorded(cans: list[SimSetup], demos: Demonstrations) -> None:
    gaps = np.concatenate([np.diff(demos.t_s[demos.trial == i]) for i in range(demos.n_kept)])
    assert np.any(gaps > 1.5 * 0.017)  # pauses leave holes in the data
    full = Sim(cans[0]).n_steps
    assert np.any(demos.rows_per_trial < full)
    calm = record_demonstrations(cans, 3, OperatorParams(pause_prob=0.0), seq(3), 30)
    gaps = np.concatenate([np.diff(calm.t_s[calm.trial == i]) for i in range(calm.n_kept)])
    assert np.allclose(gaps, 0.017)
    assert np.all(calm.rows_per_trial == full)


@pytest.fixture(scope="module")
def demos15(cans: list[SimSetup]) -> Demonstrations:
    """What ``nfgrip data record`` records by default: 15 kept trials (the chapter's 15 collections)."""
    return record_demonstrations(cans, 15, OperatorParams(), seq(3), max_attempts=60)


def test_the_data_are_informative(demos15: Demonstrations) -> None:
    # 15 trials, not 6: at the calibrated friction (mu_s 0.91) the knocks (0.5-3 x the can's weight) make the
    # can slip less often than at mu_s 0.6: the encoder sees some slip in 36-79 rows of 15 trials (seeds 0-3)
    demos = demos15
    slip = demos.slip_mm_s > 0.0
    held = (demos.slip_mm_s == 0.0) & (demos.force_mn > np.median(demos.force_mn))
    assert slip.sum() >= 10 and held.sum() >= 100
    # the operator squeezes when it sees slip (above 1 mm/s); most encoder readings here are 0.5-1 mm/s
    assert demos.voltage_v[slip].mean() > demos.voltage_v[held].mean() + 0.1
    # without contact the operator closes the fingers with the approach key
    assert np.allclose(demos.voltage_v[demos.force_mn == 0.0], OperatorParams().approach_v)
    # held at the hold force, whatever the can: the operator does not know the mass
    for i in range(demos.n_kept):
        t, f = demos.t_s[demos.trial == i], demos.force_mn[demos.trial == i]
        assert 1900.0 < np.median(f[t > 2.0]) < 2500.0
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
    with pytest.raises(InputError, match="hold_mn"):
        OperatorParams(hold_mn=0.0)
    with pytest.raises(InputError, match="at least one pulse"):
        DisturbanceParams(pulses=(0, 3))
    with pytest.raises(InputError, match="n_keep"):
        record_demonstrations(cans, 0, OperatorParams(), seq(0), 10)
    with pytest.raises(InputError, match="no setups"):
        record_demonstrations([], 1, OperatorParams(), seq(0), 10)
    with pytest.raises(TypeError, match="SeedSequence"):
        record_demonstrations(cans, 1, OperatorParams(), np.random.default_rng(0), 10)  # type: ignore[arg-type]


def test_demonstration_error_lives_in_the_error_module() -> None:
    assert DemonstrationError is errors.DemonstrationError
    assert issubclass(DemonstrationError, errors.NfgripError)


def test_intention_is_the_table_of_the_docstring() -> None:
    p = OperatorParams()

    def seen(slip: float, force: float, touching: bool = True, gap: float = 0.0) -> float:
        return intended_voltage(p, Perception(slip, force, touching, gap))

    assert seen(0.0, 0.0, touching=False, gap=4.0) == p.approach_v == 2.7  # the gap is not looked at
    assert seen(0.0, 2200.0) == 0.0  # at the hold force: hold
    assert seen(0.0, 2300.0) == 0.0  # within the dead band
    assert seen(0.0, 1200.0) == pytest.approx(1.0)  # 1 V per N below the hold force
    assert seen(0.0, 20.0) == pytest.approx(2.18)
    assert seen(0.0, 2500.0) == pytest.approx(-0.3)  # ease off, gently
    assert seen(0.0, 9000.0) == -p.max_ease_v
    assert seen(0.9, 2200.0) == 0.0  # slip below the noticing threshold
    assert seen(20.0, 2200.0) == pytest.approx(2.0)  # 0.1 V per mm/s of slip
    assert seen(80.0, 1000.0) == 5.0  # clipped at the motor's limit
    assert seen(20.0, 2450.0) == pytest.approx(-0.25)  # looks as high as it may go: no squeeze for slip
    gap_watcher = OperatorParams(far_gap_mm=3.0)
    assert intended_voltage(gap_watcher, Perception(0.0, 0.0, False, 4.0)) == 5.0
    assert intended_voltage(gap_watcher, Perception(0.0, 0.0, False, 2.0)) == 2.7


def test_keys_follow_from_the_readings_alone_whatever_the_mass(cans: list[SimSetup]) -> None:
    """With no delay, noise or pauses, every recorded voltage follows from the recorded readings.

    The replay below is given the readings and the keyboard's state only -- no mass, no setup -- and
    reproduces every key of the 50 g, 125 g and 210 g trials. (The old operator kept a target force
    from the can's guessed weight and from its slip history, so equal readings could give other keys.)
    """
    p = OperatorParams(
        reaction_delay_s=0.0,
        reaction_jitter_s=0.0,
        slip_noise_rel=0.0,
        force_noise_rel=0.0,
        force_noise_mn=0.0,
        gap_noise_mm=0.0,
        pause_prob=0.0,
    )
    d = record_demonstrations(cans, 3, p, seq(11), max_attempts=30)
    assert sorted(d.trial_mass_kg.tolist()) == [0.05, 0.125, 0.21]
    for i in range(d.n_kept):
        rows = d.trial == i
        t, slip, force, volts = d.t_s[rows], d.slip_mm_s[rows], d.force_mn[rows], d.voltage_v[rows]
        v, last_look, since = 0.0, -np.inf, 0
        for k in range(t.shape[0]):
            if t[k] - last_look >= p.key_interval_s - 1e-9:
                last_look = t[k]
                seen = Perception(float(slip[since : k + 1].max()), float(force[k]), bool(force[k] > p.touch_mn), 0.0)
                key = choose_key(v, intended_voltage(p, seen), p)
                v = v if key is None else key
                since = k + 1
            assert volts[k] == pytest.approx(v), (i, t[k])
    # the replay covered both cans at equal readings
    heavy, light = (np.flatnonzero(d.trial_mass_kg == m)[0] for m in (0.21, 0.05))
    calm = d.slip_mm_s == 0
    f = np.intersect1d(d.force_mn[(d.trial == heavy) & calm], d.force_mn[(d.trial == light) & calm])
    assert f.size > 10  # the two cans share many readings, and the replay above gave them the same keys


def test_each_attempt_has_its_own_streams_by_purpose(cans: list[SimSetup]) -> None:
    root = seq(5)
    a = record_demonstrations(cans, 3, OperatorParams(), root, max_attempts=30)
    assert root.n_children_spawned == 0  # the sequence passed in is not advanced
    # another operator (other noise, delay and pauses) meets the same disturbances, attempt by attempt
    other_params = OperatorParams(force_noise_rel=0.1, slip_noise_rel=0.4, reaction_delay_s=0.1, pause_prob=0.2)
    b = record_demonstrations(cans, 3, other_params, seq(5), max_attempts=30)
    assert not np.array_equal(a.voltage_v[: min(a.n_rows, b.n_rows)], b.voltage_v[: min(a.n_rows, b.n_rows)])

    def retries(d: Demonstrations) -> list[int]:
        """(slot, retry) of each kept trial: its slot is its index; retry = attempts at that slot before it."""
        first = [0, *(int(x) + 1 for x in d.trial_attempt[:-1])]
        return [int(k) - f for k, f in zip(d.trial_attempt, first, strict=True)]

    same = 0
    for slot, (ra, rb) in enumerate(zip(retries(a), retries(b), strict=True)):
        # each kept setup's pulses are exactly those of its attempt's disturbance stream
        for d, r in ((a, ra), (b, rb)):
            rng = attempt_streams(seq(5), slot, r)["disturbances"]
            assert d.trial_setups[slot].pulses == random_pulses(cans[slot], rng, DisturbanceParams())
        if ra == rb:  # the same attempt under either operator: the same disturbances
            assert a.trial_setups[slot].pulses == b.trial_setups[slot].pulses
            same += 1
    assert same >= 1
    # the purposes are independent streams, and attempts differ
    s00, s01, s10 = attempt_streams(seq(5), 0, 0), attempt_streams(seq(5), 0, 1), attempt_streams(seq(5), 1, 0)
    assert tuple(s00) == ATTEMPT_STREAMS
    draws = {(k, name): float(g.random()) for k, s in enumerate((s00, s01, s10)) for name, g in s.items()}
    assert len(set(draws.values())) == len(draws)


def test_the_sensor_noise_stream_reaches_the_simulator(cans: list[SimSetup], monkeypatch) -> None:
    seen: list[object] = []
    real_sim = operator.Sim

    def spy(setup: SimSetup, batch: int, rng: object) -> object:
        seen.append(rng)
        return real_sim(setup, batch, rng)  # type: ignore[arg-type]

    monkeypatch.setattr(operator, "Sim", spy)
    record_demonstrations(cans[:1], 1, OperatorParams(), seq(8), max_attempts=5)
    expected = attempt_streams(seq(8), 0, 0)["sensor_noise"]
    assert len(seen) == 1 and isinstance(seen[0], np.random.Generator)
    assert seen[0].random() == expected.random()  # type: ignore[attr-defined]
