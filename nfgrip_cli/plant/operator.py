"""A simulated human operator who drives the gripper from the keyboard and records training data.

Section 5.4.1 of the chapter collects the supervised training set by hand: the operator controls the
real gripper with keys for six fixed voltages (-5, 0, 1.5, 2.7, 3.9 and 5 V) and four keys that change
the voltage by +-0.1 V or +-0.25 V, judges the object's state by eye, may press a stop key to pause and
think (data recorded while stopped are not used), grips empty cans of 50, 125 and 210 g while
disturbances of different sizes make them slip, and keeps the 15 collections in which the object ended
up held properly (fast, stable, minimum finger force, not dropped); trials in which the can fell or was
crushed are thrown away. This module imitates that procedure on the simulator.

The operator sees what a person sees and nothing else: the key pressed at a look depends only on what
is perceived at that look (below), never on hidden state such as the can's mass, the true plant state,
the friction coefficient or the history of earlier slips. A person does not know what a can weighs
from looking at it, so the same grip is used on every can: firm enough for the heaviest.

What the operator sees
----------------------
The operator *looks* once every ``key_interval_s`` (default 50 ms, about every third control period;
nobody types 60 keys a second) and may press one key per look; between looks the voltage is unchanged.
What they see is the gripper as it was one *reaction delay* ago (drawn once per trial,
``reaction_delay_s`` +- ``reaction_jitter_s``, default 0.15 +- 0.03 s, rounded to whole control
periods):

* the measured slip (mm/s): the largest reading since the previous look (a slip between two looks is
  not missed), seen with multiplicative judgement noise ``slip_noise_rel``;
* the measured finger force (mN), seen with multiplicative ``force_noise_rel`` and additive
  ``force_noise_mn`` noise;
* whether the fingers touch the can (measured force above ``touch_mn``) and, before contact, how far the
  fingers still are from it (the true gap, seen with ``gap_noise_mm`` noise).

All noise is Gaussian and drawn from the operator's own generator.

How the operator decides
------------------------
At each look the operator forms an *intended voltage* from the seen slip ``s`` (mm/s) and force ``F``
(mN) alone (and, only if ``far_gap_mm`` > 0, from the seen gap before contact), first match wins:

=================================================== ====================================================
situation seen                                      intended voltage
=================================================== ====================================================
no contact, gap seen > ``far_gap_mm`` (if > 0)      ``far_v`` (5 V)
no contact                                          ``approach_v`` (2.7 V: close at a moderate speed)
in contact                                          ``gain_v_per_n`` x (``hold_mn`` - F) / 1000
                                                    (1 V per N below 2200 mN)
                                                    + ``slip_gain_v_per_mm_s`` x s (0.1 V per mm/s,
                                                    only while s > ``slip_seen_mm_s`` (1 mm/s) and
                                                    F < ``max_squeeze_mn`` (2400 mN)),
                                                    then 0 V if within ``band_v`` (0.15 V) of 0,
                                                    clipped to [-``max_ease_v``, 5] = [-1, 5] V
=================================================== ====================================================

So the operator closes the fingers at 2.7 V (a fixed key) and in contact squeezes towards one *hold
force* (``hold_mn``, 2200 mN, the same for every can: about 28 % above the m g / (2 mu_s) = 1.72 N that
friction needs to hold the 210 g can with mu_s = 0.6, and 18 % above the 1.87 N at which kinetic
friction (mu_k = 0.55) still stops a sliding 210 g can; well below the 4 N crush force and below the
2500 mN the force sensor reads), proportionally, squeezes harder the faster the can is seen to slip,
stops adding for slip once the force looks as high as ``max_squeeze_mn`` (nearly what the sensor can
read), holds at 0 V when the force looks right (the worm drive keeps the grip), and eases off gently
(at most -1 V) when the force is above the hold force (the "minimum finger force" of a good grip).

In contact the intention is linear in the seen slip and the seen force, so a 5 x 4 rule table
(piecewise linear between its centres) can represent it except for the dead band, the clipping and
the slip threshold; what it cannot represent is the reaction delay and the noise between what the
operator saw and what the recorded row shows, and the key mechanics (one key per look, the nearest
key). The moderate approach and gain keep that gap small: between a look and its key the force moves
by about (2 N/s per V) x V x delay, so the faster the fingers move the more the recorded voltage lags
the recorded force. Measured (``benchmarks/operator_mse.py``, 0.15 s delay): the best 5 x 4 fit is
about 0.1 V^2 with these values and 0.39 V^2 with a 5 V approach and 2 V/N. Looking at the gap as well
(``far_gap_mm`` > 0: 5 V while far, 2.7 V near) gives rows with the same (slip, force) = (0, 0) and two
voltages, which no function of (slip, force) fits (best fit about 0.12 V^2); it is off by default.

The operator then presses the one key whose result is closest to that intention: any of the
fixed-voltage keys, or a step key (+-0.1 V, +-0.25 V from the present voltage). If no key gets closer
than the present voltage, no key is pressed and the voltage stays. So big changes (start, slip) go
through the fixed keys and fine adjustments through the steps.

Pauses. When there is nothing to do (contact, the intention is 0 V, the motor is at 0 V, no slip seen)
the operator presses the stop key with probability ``pause_prob`` per look and thinks for
``U(pause_min_s, pause_max_s)`` seconds. The motor keeps its voltage during a pause (0 V, so the grip
holds, but a disturbance during the pause gets no reaction); the paused control periods are not
recorded.

Trials and selection
--------------------
:func:`record_demonstrations` runs trials of the given setups, by default each with fresh random
disturbances (:class:`DisturbanceParams`, :func:`randomise_disturbances`: trains of short force pulses
that imitate the chapter's slip "induced by manual displacement of the object", sized relative to the
can's weight). The setups are taken in turn and a setup is repeated until one of its trials is kept
(the operator tries a can again until the collection is good, then moves to the next can), so the kept
trials are spread evenly over the setups: with the three can scenarios, 5 trials per can for 15. A trial
is kept when at its end the object is neither dropped nor crushed and in the OK grip state (touching,
not slipping, below the crush warning).

Random streams. Every attempt is identified by ``(slot, retry)``: the index of the kept trial it tries
to produce (which fixes the setup) and how many attempts at that slot came before it. Its random draws
come from three generators spawned from the :class:`numpy.random.SeedSequence` passed in, by attempt
and by purpose (:data:`ATTEMPT_STREAMS`): the operator (reaction delay, perception noise, pauses), the
disturbances (the pulse trains) and the sensor noise (passed to :class:`~nfgrip_cli.sim.rollout.Sim`).
So the result is deterministic given the seed sequence, and changing how the operator draws (or what
it decides) never changes the disturbances of a given attempt.

Numpy only: this module imports no pydantic, yaml, rich or typer.
"""

from __future__ import annotations

import dataclasses
import math
from collections import Counter
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from ..errors import DemonstrationError, InputError
from ..sim.rollout import Sim
from ..sim.setup import SimSetup
from .disturbances import Pulse
from .gripper import GRAVITY_M_S2, OK, FloatArray, param_float

__all__ = [
    "ATTEMPT_STREAMS",
    "FIXED_KEYS_V",
    "OUTCOMES",
    "STEP_KEYS_V",
    "DemonstrationError",
    "Demonstrations",
    "DisturbanceParams",
    "OperatorParams",
    "Perception",
    "TrialResult",
    "attempt_streams",
    "choose_key",
    "intended_voltage",
    "random_pulses",
    "randomise_disturbances",
    "record_demonstrations",
    "run_trial",
]

FIXED_KEYS_V: tuple[float, ...] = (-5.0, 0.0, 1.5, 2.7, 3.9, 5.0)
"""the chapter's six fixed-voltage keys, V"""
STEP_KEYS_V: tuple[float, ...] = (0.1, 0.25)
"""the chapter's step keys (each as + and -), V"""

OUTCOMES: tuple[str, ...] = ("kept", "dropped", "crushed", "not_ok")
"""trial outcomes: kept, or discarded because the object was dropped, crushed, or not held OK at the end"""

ATTEMPT_STREAMS: tuple[str, ...] = ("operator", "disturbances", "sensor_noise")
"""the purposes of an attempt's random generators, in spawn order"""

MAX_INTENDED_V = 5.0
"""the largest voltage the operator intends in contact, V (the motor's limit)"""


def _finite(name: str, value: float, lo: float = -math.inf, hi: float = math.inf, lo_open: bool = False) -> None:
    ok = math.isfinite(value) and (value > lo if lo_open else value >= lo) and value <= hi
    if not ok:
        bound = f"> {lo}" if lo_open else f">= {lo}"
        extra = f" and <= {hi}" if math.isfinite(hi) else ""
        raise InputError(f"operator: {name} must be finite, {bound}{extra}; got {value}")


@dataclass(frozen=True)
class OperatorParams:
    """The simulated operator (see the module docstring for how each value is used)."""

    # perception
    reaction_delay_s: float = 0.15
    """mean delay between a state of the gripper and the operator's reaction to it, s"""
    reaction_jitter_s: float = 0.03
    """standard deviation of the per-trial reaction delay, s"""
    slip_noise_rel: float = 0.2
    """relative (multiplicative) judgement noise on the seen slip (standard deviation)"""
    force_noise_rel: float = 0.05
    """relative judgement noise on the seen force (standard deviation)"""
    force_noise_mn: float = 10.0
    """additive judgement noise on the seen force, mN (standard deviation)"""
    gap_noise_mm: float = 0.3
    """noise on the seen finger-to-can distance before contact, mm (standard deviation)"""
    touch_mn: float = 10.0
    """the fingers are seen to touch the can when the measured force exceeds this, mN"""
    # decisions
    approach_v: float = 2.7
    """before contact: close at this voltage, V (a fixed key)"""
    far_gap_mm: float = 0.0
    """before contact: close at ``far_v`` while the fingers look farther than this from the can, mm
    (0, the default: the gap is not looked at; see the module docstring)"""
    far_v: float = 5.0
    """before contact, fingers seen farther than ``far_gap_mm``: this voltage, V"""
    hold_mn: float = 2200.0
    """the force the operator squeezes towards in contact, mN (the same for every can)"""
    gain_v_per_n: float = 1.0
    """intended voltage per newton of force below the hold force, V/N"""
    slip_seen_mm_s: float = 1.0
    """slip is noticed above this, mm/s"""
    slip_gain_v_per_mm_s: float = 0.1
    """extra intended voltage per mm/s of seen slip, V s/mm"""
    max_squeeze_mn: float = 2400.0
    """at or above this seen force, slip adds no voltage (the sensor reads up to 2500 mN), mN"""
    band_v: float = 0.15
    """an intention within this of 0 V is 0 V ("the force looks right"), V"""
    max_ease_v: float = 1.0
    """the intended voltage is not below -max_ease_v, V"""
    key_interval_s: float = 0.05
    """the operator looks (and may press one key) once every this many seconds"""
    # pauses
    pause_prob: float = 0.02
    """probability per look, when there is nothing to do (see the module docstring), of pressing stop"""
    pause_min_s: float = 0.2
    """shortest pause, s"""
    pause_max_s: float = 1.0
    """longest pause, s"""
    # keys
    fixed_keys_v: tuple[float, ...] = FIXED_KEYS_V
    """voltages of the fixed keys, V"""
    step_keys_v: tuple[float, ...] = STEP_KEYS_V
    """sizes of the step keys (each available as + and -), V"""

    def __post_init__(self) -> None:
        object.__setattr__(self, "fixed_keys_v", tuple(float(v) for v in self.fixed_keys_v))
        object.__setattr__(self, "step_keys_v", tuple(float(v) for v in self.step_keys_v))
        for name in (
            "reaction_delay_s",
            "reaction_jitter_s",
            "slip_noise_rel",
            "force_noise_rel",
            "force_noise_mn",
            "gap_noise_mm",
            "touch_mn",
            "approach_v",
            "far_gap_mm",
            "far_v",
            "slip_seen_mm_s",
            "slip_gain_v_per_mm_s",
            "band_v",
            "max_ease_v",
            "key_interval_s",
        ):
            _finite(name, getattr(self, name), 0.0)
        for name in ("hold_mn", "gain_v_per_n", "max_squeeze_mn"):
            _finite(name, getattr(self, name), 0.0, lo_open=True)
        _finite("pause_prob", self.pause_prob, 0.0, 1.0)
        _finite("pause_min_s", self.pause_min_s, 0.0)
        _finite("pause_max_s", self.pause_max_s, self.pause_min_s)
        if not self.fixed_keys_v or not all(math.isfinite(v) for v in self.fixed_keys_v):
            raise InputError("operator: fixed_keys_v must be a non-empty list of finite voltages")
        if not all(math.isfinite(v) and v > 0 for v in self.step_keys_v):
            raise InputError("operator: step_keys_v must be positive voltages")


@dataclass(frozen=True)
class DisturbanceParams:
    """Random disturbances for one trial: "disturbances of different magnitude" that make the can slip.

    The chapter's experimenter induced slip by displacing the can by hand. Here a disturbance is a
    *train* of short force pulses (a hand rubbing or jerking the can): ``n`` disturbances per trial
    (uniform in ``n_disturbances``, inclusive), each of ``k`` pulses (uniform in ``pulses``, inclusive;
    ``k = 1`` is a single knock) spaced ``uniform(spacing_s)`` apart, every pulse ``width_s`` long with
    the same force: ``uniform(force_weights)`` times the can's weight ``m g`` (the experimenter pushes a
    light can more gently than a heavy one); a disturbance pushes upward (negative force) with
    probability ``upward_prob``, otherwise downward (out of the grip), and alternates direction pulse by
    pulse with probability ``alternate_prob``. The window ``[liftoff + after_liftoff_s, duration -
    before_end_s]`` is cut into ``n`` equal slots and each disturbance starts uniformly at random in the
    part of its slot where it fits.
    """

    n_disturbances: tuple[int, int] = (2, 4)
    pulses: tuple[int, int] = (1, 10)
    spacing_s: tuple[float, float] = (0.02, 0.06)
    force_weights: tuple[float, float] = (0.5, 3.0)
    upward_prob: float = 0.3
    alternate_prob: float = 0.3
    width_s: float = 0.002
    after_liftoff_s: float = 1.0
    before_end_s: float = 1.0

    def __post_init__(self) -> None:
        for name in ("n_disturbances", "pulses"):
            lo, hi = getattr(self, name)
            if not (int(lo) == lo and int(hi) == hi and 0 <= lo <= hi):
                raise InputError(f"disturbances: {name} must be whole numbers 0 <= lo <= hi, got {(lo, hi)}")
        if self.pulses[0] < 1:
            raise InputError(f"disturbances: a disturbance needs at least one pulse, got {self.pulses}")
        for name in ("spacing_s", "force_weights"):
            lo, hi = getattr(self, name)
            _finite(f"disturbance {name}[0]", lo, 0.0)
            _finite(f"disturbance {name}[1]", hi, lo)
        _finite("disturbance upward_prob", self.upward_prob, 0.0, 1.0)
        _finite("disturbance alternate_prob", self.alternate_prob, 0.0, 1.0)
        _finite("disturbance width_s", self.width_s, 0.0, lo_open=True)
        if self.spacing_s[0] < self.width_s and self.pulses[1] > 1:
            raise InputError("disturbances: spacing_s must not be below width_s (pulses would overlap)")
        _finite("disturbance after_liftoff_s", self.after_liftoff_s, 0.0)
        _finite("disturbance before_end_s", self.before_end_s, 0.0)


def random_pulses(setup: SimSetup, rng: np.random.Generator, params: DisturbanceParams) -> tuple[Pulse, ...]:
    """Draw one trial's force pulses for ``setup`` (see :class:`DisturbanceParams`), sorted by start."""
    n = int(rng.integers(int(params.n_disturbances[0]), int(params.n_disturbances[1]) + 1))
    if n == 0:
        return ()
    t0 = setup.liftoff_s + params.after_liftoff_s
    t1 = setup.duration_s - params.before_end_s
    weight_n = param_float(setup.obj.mass_kg) * GRAVITY_M_S2
    slot = (t1 - t0) / n
    pulses: list[Pulse] = []
    for i in range(n):
        k = int(rng.integers(int(params.pulses[0]), int(params.pulses[1]) + 1))
        spacing = float(rng.uniform(*params.spacing_s))
        size = float(rng.uniform(*params.force_weights)) * weight_n
        sign = -1.0 if float(rng.random()) < params.upward_prob else 1.0
        alternate = float(rng.random()) < params.alternate_prob
        length = (k - 1) * spacing + params.width_s
        room = slot - length
        if not (room >= 0 and slot > 0):
            raise InputError(
                f"disturbances: a train of {k} pulses ({length:g} s) does not fit in a {slot:g} s slot "
                f"of the window {t0:g}..{t1:g} s of a {setup.duration_s:g} s trial"
            )
        start = t0 + i * slot + room * float(rng.random())
        for j in range(k):
            f = -sign * size if alternate and j % 2 else sign * size
            pulses.append(Pulse(start + j * spacing, params.width_s, f))
    return tuple(pulses)


def randomise_disturbances(setup: SimSetup, rng: np.random.Generator, params: DisturbanceParams) -> SimSetup:
    """A copy of ``setup`` with its force pulses replaced by random ones (the setup itself is unchanged)."""
    return dataclasses.replace(setup, pulses=random_pulses(setup, rng, params))


def choose_key(voltage: float, intended: float, params: OperatorParams) -> float | None:
    """The voltage after the key that brings ``voltage`` closest to ``intended``; None: press no key.

    Candidates are the fixed keys and the step keys from ``voltage`` (clipped to the fixed keys' span);
    a key is pressed only if it gets strictly closer than staying (ties prefer the step, then the
    smaller step, then the fixed key listed first).
    """
    lo, hi = min(params.fixed_keys_v), max(params.fixed_keys_v)
    best: float | None = None
    best_d = abs(voltage - intended) - 1e-9
    steps = [s * d for s in params.step_keys_v for d in (1.0, -1.0)]
    candidates = [round(min(max(voltage + s, lo), hi), 6) for s in steps] + list(params.fixed_keys_v)
    for c in candidates:
        dist = abs(c - intended)
        if dist < best_d - 1e-9 and c != voltage:
            best, best_d = c, dist
    return best


@dataclass(frozen=True)
class Perception:
    """What the operator sees at one look (see the module docstring)."""

    slip_mm_s: float
    """seen slip, mm/s (the largest measured reading since the previous look, with noise)"""
    force_mn: float
    """seen finger force, mN (the measured reading, with noise)"""
    touching: bool
    """the fingers are seen to touch the can"""
    gap_mm: float
    """seen distance from the fingers to the can before contact, mm (with noise)"""


def intended_voltage(params: OperatorParams, seen: Perception) -> float:
    """The voltage the operator intends, V: a function of what they see and of nothing else."""
    p = params
    if not seen.touching:
        return p.far_v if p.far_gap_mm > 0.0 and seen.gap_mm > p.far_gap_mm else p.approach_v
    v = p.gain_v_per_n * (p.hold_mn - seen.force_mn) / 1000.0
    if seen.slip_mm_s > p.slip_seen_mm_s and seen.force_mn < p.max_squeeze_mn:
        v += p.slip_gain_v_per_mm_s * seen.slip_mm_s
    if abs(v) <= p.band_v:
        return 0.0
    return min(max(v, -p.max_ease_v), MAX_INTENDED_V)


class _Operator:
    """One trial's operator: the reaction delay drawn for it and the perception noise."""

    def __init__(self, params: OperatorParams, control_period_s: float, rng: np.random.Generator):
        self.p = params
        self.rng = rng
        delay = max(0.0, float(rng.normal(params.reaction_delay_s, params.reaction_jitter_s)))
        self.delay_steps = int(round(delay / control_period_s))
        self.delay_s = self.delay_steps * control_period_s

    def perceive(self, slip: float, force: float, touching: bool, gap_mm: float) -> Perception:
        """The measured slip and force and the true gap as seen, with judgement noise."""
        p = self.p
        n = self.rng.normal(size=4)
        seen_slip = max(0.0, slip * (1.0 + p.slip_noise_rel * float(n[0])))
        seen_force = force * (1.0 + p.force_noise_rel * float(n[1])) + p.force_noise_mn * float(n[2])
        seen_gap = gap_mm + p.gap_noise_mm * float(n[3])
        return Perception(seen_slip, max(0.0, seen_force), touching, seen_gap)


@dataclass(frozen=True, eq=False)
class TrialResult:
    """One operator trial: its recorded rows, the setup it ran and how it ended."""

    setup: SimSetup
    t_s: FloatArray
    slip_mm_s: FloatArray
    force_mn: FloatArray
    accel_m_s2: FloatArray
    voltage_v: FloatArray
    outcome: str
    """one of :data:`OUTCOMES`"""
    delay_s: float
    """the operator's reaction delay in this trial (whole control periods), s"""
    paused_steps: int
    """control periods not recorded because the operator had paused"""
    final_force_mn: float
    """true finger force at the end, mN"""


def run_trial(
    setup: SimSetup,
    params: OperatorParams,
    operator_rng: np.random.Generator,
    sensor_rng: np.random.Generator,
) -> TrialResult:
    """The operator drives one B=1 trial of ``setup``.

    ``operator_rng`` draws the reaction delay, the perception noise and the pauses; ``sensor_rng`` is
    the simulator's sensor-noise generator.
    """
    op = _Operator(params, setup.control_period_s, operator_rng)
    sim = Sim(setup, 1, sensor_rng)
    res = sim.reset()
    gap0 = param_float(setup.gripper.gap_mm)
    lim = setup.gripper.voltage_limit_v
    meas_slip: list[float] = []
    meas_force: list[float] = []
    true_gap: list[float] = []
    rows: list[tuple[float, float, float, float, float]] = []
    voltage = 0.0
    paused_until = -math.inf
    last_look = -math.inf
    paused = 0
    last_seen = -1
    eps = 1e-9
    for k in range(sim.n_steps):
        t = res.t_s
        rd = res.readings
        slip, force, acc = float(rd["slip"][0]), float(rd["force"][0]), float(rd["acceleration"][0])
        meas_slip.append(slip)
        meas_force.append(force)
        true_gap.append(gap0 - float(res.state.x_mm[0]))
        if t < paused_until - eps:
            paused += 1
        elif t - last_look < params.key_interval_s - eps:
            rows.append((t, slip, force, acc, voltage))  # between two looks: no key
        else:
            last_look = t
            j = max(0, k - op.delay_steps)
            # the operator watches all the time: a slip since the last look is noticed
            j0 = min(j, last_seen + 1)
            last_seen = j
            seen = op.perceive(max(meas_slip[j0 : j + 1]), meas_force[j], meas_force[j] > params.touch_mn, true_gap[j])
            intended = intended_voltage(params, seen)
            calm = seen.touching and intended == 0.0 and voltage == 0.0 and seen.slip_mm_s <= params.slip_seen_mm_s
            if calm and params.pause_prob > 0 and float(operator_rng.random()) < params.pause_prob:
                paused_until = t + float(operator_rng.uniform(params.pause_min_s, params.pause_max_s))
                paused += 1
            else:
                key = choose_key(voltage, intended, params)
                if key is not None:
                    voltage = min(max(key, -lim), lim)
                rows.append((t, slip, force, acc, voltage))
        res = sim.step(voltage)
    st = sim.state
    if bool(st.dropped[0]):
        outcome = "dropped"
    elif bool(st.crushed[0]):
        outcome = "crushed"
    elif int(res.grip_state[0]) != OK:
        outcome = "not_ok"
    else:
        outcome = "kept"
    data = np.array(rows, dtype=float).reshape(-1, 5)
    return TrialResult(
        setup=setup,
        t_s=data[:, 0].copy(),
        slip_mm_s=data[:, 1].copy(),
        force_mn=data[:, 2].copy(),
        accel_m_s2=data[:, 3].copy(),
        voltage_v=data[:, 4].copy(),
        outcome=outcome,
        delay_s=op.delay_s,
        paused_steps=paused,
        final_force_mn=float(st.force_N[0]) * 1000.0,
    )


@dataclass(frozen=True, eq=False)
class Demonstrations:
    """The kept trials' rows, concatenated, plus what happened in every attempt.

    Row arrays (shape ``(N,)``): ``trial`` (0-based index of the kept trial), ``t_s`` (time of the
    sample, s), ``slip_mm_s``, ``force_mn``, ``accel_m_s2`` (measured readings at ``t_s``) and
    ``voltage_v`` (the voltage the operator applied during the control period starting at ``t_s``).
    Paused control periods are not rows. Per kept trial (length ``n_kept``): ``trial_setup`` (index into
    the setups given), ``trial_mass_kg``, ``trial_attempt`` (0-based attempt number), ``trial_delay_s``,
    ``trial_setups`` (the setup actually run, with its randomised pulses). Per attempt:
    ``attempt_setup`` and ``attempt_outcomes`` (see :data:`OUTCOMES`).
    """

    trial: NDArray[np.int64]
    t_s: FloatArray
    slip_mm_s: FloatArray
    force_mn: FloatArray
    accel_m_s2: FloatArray
    voltage_v: FloatArray
    trial_setup: NDArray[np.int64]
    trial_mass_kg: FloatArray
    trial_attempt: NDArray[np.int64]
    trial_delay_s: FloatArray
    trial_setups: tuple[SimSetup, ...]
    attempt_setup: tuple[int, ...]
    attempt_outcomes: tuple[str, ...]

    @property
    def n_rows(self) -> int:
        return int(self.t_s.shape[0])

    @property
    def n_kept(self) -> int:
        return int(self.trial_setup.shape[0])

    @property
    def attempts(self) -> int:
        return len(self.attempt_outcomes)

    @property
    def discarded(self) -> dict[str, int]:
        """Number of discarded attempts per reason (``dropped``, ``crushed``, ``not_ok``)."""
        c = Counter(self.attempt_outcomes)
        return {name: c.get(name, 0) for name in OUTCOMES[1:]}

    @property
    def rows_per_trial(self) -> NDArray[np.int64]:
        return np.bincount(self.trial, minlength=self.n_kept).astype(np.int64)

    def inputs(self, names: Sequence[str] = ("slip", "force")) -> FloatArray:
        """The measured signals as an ``(N, len(names))`` matrix (names: slip, force, acceleration)."""
        cols = {"slip": self.slip_mm_s, "force": self.force_mn, "acceleration": self.accel_m_s2}
        bad = [n for n in names if n not in cols]
        if bad:
            raise InputError(f"unknown signal(s) {', '.join(bad)}; expected slip, force, acceleration")
        return np.stack([cols[n] for n in names], axis=1)


def attempt_streams(seed_seq: np.random.SeedSequence, slot: int, retry: int) -> dict[str, np.random.Generator]:
    """The generators of one attempt, by purpose (:data:`ATTEMPT_STREAMS`).

    Attempt ``retry`` (0-based) at kept-trial ``slot`` gets the children ``(slot, retry, i)`` of
    ``seed_seq`` (``i`` the purpose's index): the same whatever happened in other attempts, and
    ``seed_seq`` itself is not advanced.
    """
    key = (*seed_seq.spawn_key, int(slot), int(retry))
    return {
        name: np.random.default_rng(
            np.random.SeedSequence(seed_seq.entropy, spawn_key=(*key, i), pool_size=seed_seq.pool_size)
        )
        for i, name in enumerate(ATTEMPT_STREAMS)
    }


def record_demonstrations(
    setups: Sequence[SimSetup],
    n_keep: int,
    params: OperatorParams,
    seed_seq: np.random.SeedSequence,
    max_attempts: int,
    *,
    disturbances: DisturbanceParams | None = DisturbanceParams(),  # noqa: B008 (frozen, immutable)
) -> Demonstrations:
    """Let the operator grip until ``n_keep`` trials ended with the object held; return their rows.

    The setups are taken in turn: a setup is repeated until one of its trials is kept, then the next
    one is used. Each trial gets random pulses from ``disturbances`` (None: the setup's own pulses).
    Every attempt draws from its own generators (:func:`attempt_streams`). Raises
    :class:`DemonstrationError` if ``max_attempts`` trials did not give ``n_keep`` good ones.
    """
    if not isinstance(seed_seq, np.random.SeedSequence):
        raise TypeError(f"record_demonstrations: seed_seq must be a numpy.random.SeedSequence, not {seed_seq!r}")
    if not setups:
        raise InputError("record_demonstrations: no setups given")
    if n_keep < 1:
        raise InputError(f"record_demonstrations: n_keep must be >= 1, got {n_keep}")
    if max_attempts < n_keep:
        raise InputError(f"record_demonstrations: max_attempts ({max_attempts}) must be >= n_keep ({n_keep})")
    kept: list[TrialResult] = []
    kept_setup: list[int] = []
    kept_attempt: list[int] = []
    attempt_setup: list[int] = []
    outcomes: list[str] = []
    retry = 0
    while len(kept) < n_keep:
        if len(outcomes) >= max_attempts:
            c = Counter(outcomes)
            raise DemonstrationError(
                f"the operator kept only {len(kept)} of {n_keep} trials in {max_attempts} attempts "
                f"(dropped {c['dropped']}, crushed {c['crushed']}, not held OK {c['not_ok']})"
            )
        slot = len(kept)
        i = slot % len(setups)
        rngs = attempt_streams(seed_seq, slot, retry)
        setup = setups[i]
        if disturbances is not None:
            setup = randomise_disturbances(setup, rngs["disturbances"], disturbances)
        result = run_trial(setup, params, rngs["operator"], rngs["sensor_noise"])
        attempt_setup.append(i)
        outcomes.append(result.outcome)
        retry += 1
        if result.outcome == "kept":
            kept_attempt.append(len(outcomes) - 1)
            kept.append(result)
            kept_setup.append(i)
            retry = 0
    sizes = [r.t_s.shape[0] for r in kept]
    return Demonstrations(
        trial=np.repeat(np.arange(len(kept), dtype=np.int64), sizes),
        t_s=np.concatenate([r.t_s for r in kept]),
        slip_mm_s=np.concatenate([r.slip_mm_s for r in kept]),
        force_mn=np.concatenate([r.force_mn for r in kept]),
        accel_m_s2=np.concatenate([r.accel_m_s2 for r in kept]),
        voltage_v=np.concatenate([r.voltage_v for r in kept]),
        trial_setup=np.array(kept_setup, dtype=np.int64),
        trial_mass_kg=np.array([param_float(r.setup.obj.mass_kg) for r in kept]),
        trial_attempt=np.array(kept_attempt, dtype=np.int64),
        trial_delay_s=np.array([r.delay_s for r in kept]),
        trial_setups=tuple(r.setup for r in kept),
        attempt_setup=tuple(attempt_setup),
        attempt_outcomes=tuple(outcomes),
    )
