"""A simulated human operator who drives the gripper from the keyboard and records training data.

Section 5.4.1 of the chapter collects the supervised training set by hand: the operator controls the
real gripper with keys for six fixed voltages (-5, 0, 1.5, 2.7, 3.9 and 5 V) and four keys that change
the voltage by +-0.1 V or +-0.25 V, judges the object's state by eye, may press a stop key to pause and
think (data recorded while stopped are not used), grips empty cans of 50, 125 and 210 g while
disturbances of different sizes make them slip, and keeps the 15 collections in which the object ended
up held properly (fast, stable, minimum finger force, not dropped); trials in which the can fell or was
crushed are thrown away. This module imitates that procedure on the simulator.

What the operator sees
----------------------
The operator *looks* once every ``key_interval_s`` (default 50 ms, about every third control period;
nobody types 60 keys a second) and may press one key per look; between looks the voltage is unchanged.
What they see is the situation one *reaction delay* ago (drawn once per trial, ``reaction_delay_s`` +-
``reaction_jitter_s``, default 0.15 +- 0.03 s, rounded to whole control periods):

* the measured slip (mm/s): the largest reading since the previous look (a slip between two looks is
  not missed), seen with multiplicative judgement noise ``slip_noise_rel``;
* the measured finger force (mN), seen with multiplicative ``force_noise_rel`` and additive
  ``force_noise_mn`` noise;
* whether the fingers touch the can (measured force above ``touch_mn``) and, before contact, how far the
  fingers still are from it (the true gap, seen with ``gap_noise_mm`` noise).

All noise is Gaussian and drawn from the generator passed in. The operator also knows roughly what the
can weighs (they picked it up): the guessed weight is the true one times ``1 + N(0, weight_guess_rel)``.
They never see the true state, the crush limit or the friction coefficient.

How the operator decides
------------------------
The operator keeps a *target force*. It starts at ``hold_ratio`` times the guessed weight ``m g`` (in
mN; default 1.2, i.e. some 45 % above what the default friction needs). When a slip episode ends (no
slip seen for ``slip_quiet_s``) the target becomes ``max(target * (1 + slip_raise_rel), seen force *
(1 + slip_margin_rel))``: a margin above the force at which the slip stopped, and more after every slip.
After ``relax_after_s`` without slip it is lowered again by ``relax_rel_per_s`` per second, never below
its starting value (the "minimum finger force" part of a good grip). It never exceeds
``max_target_mn`` (2400 mN, just under the 2500 mN the force sensor can read).

At each look the operator forms an *intended voltage*, first match wins:

======================================================= ================================================
situation seen                                          intended voltage
======================================================= ================================================
no contact, fingers farther than ``near_gap_mm``        5 V (close fast)
no contact, fingers near the can                        1.5 V (slow down for a soft contact)
the previous look pressed a burst key (5, 3.9 or -5 V)  0 V, then watch (hold 0 V) for one reaction
                                                        delay to see what the burst did
slip above ``big_slip_mm_s`` (15 mm/s)                  5 V burst (one look long); 0 V if the force
                                                        seen is already at ``max_target_mn``
slip above ``slip_seen_mm_s`` (2 mm/s)                  3.9 V burst (idem)
slip seen within the last ``slip_quiet_s``              0 V (the can may still move: hold and watch)
force within ``band_rel`` (8 %) of the target           0 V (hold: the worm drive keeps the grip)
force above the target by more than ``far_above_rel``   -5 V burst ("briefly", one look long)
(30 %) and ``far_above_mn`` (800 mN)
otherwise                                               ``gain_v_per_n`` (1 V/N) x (target - force),
                                                        at least ``min_creep_v`` (0.25 V) in size,
                                                        clipped to [-``max_ease_v``, 5] = [-1, 5] V
======================================================= ================================================

and then presses the one key whose result is closest to that intention: any of the fixed-voltage keys,
or a step key (+-0.1 V, +-0.25 V from the present voltage). If no key gets closer than the present
voltage, no key is pressed and the voltage stays. So big changes (start, slip, stop, release) go
through the fixed keys and fine adjustments through the steps: far below a high target the operator
presses 2.7 or 1.5 V, close to it steps down by 0.25 V, at it presses 0 V, and eases off with -0.25 V
steps when the force is above the target.

Pauses. When there is nothing to do (contact, at the target, motor at 0 V, no slip, not watching a
burst) the operator presses the stop key with probability ``pause_prob`` per look and thinks for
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
not slipping, below the crush warning). Everything random (operator, disturbances, sensor noise) is
drawn from the one generator passed in, in a fixed order, so the result is deterministic given its
seed.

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

from ..errors import InputError, NfgripError
from ..plant.disturbances import Pulse
from ..plant.gripper import GRAVITY_M_S2, OK, FloatArray, param_float
from ..sim.rollout import Sim, SimSetup

FIXED_KEYS_V: tuple[float, ...] = (-5.0, 0.0, 1.5, 2.7, 3.9, 5.0)
"""the chapter's six fixed-voltage keys, V"""
STEP_KEYS_V: tuple[float, ...] = (0.1, 0.25)
"""the chapter's step keys (each as + and -), V"""

OUTCOMES: tuple[str, ...] = ("kept", "dropped", "crushed", "not_ok")
"""trial outcomes: kept, or discarded because the object was dropped, crushed, or not held OK at the end"""


class DemonstrationError(NfgripError):
    """The operator could not produce the requested number of good trials within the allowed attempts."""


def _finite(
    name: str, value: float, lo: float = -math.inf, hi: float = math.inf, lo_open: bool = False
) -> None:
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
    weight_guess_rel: float = 0.15
    """relative error of the operator's guess of the can's weight (standard deviation)"""
    # target force
    hold_ratio: float = 1.2
    """initial target force per guessed weight (mN per mN of ``m g``; dimensionless)"""
    band_rel: float = 0.08
    """the force is "at target" within this fraction of the target"""
    slip_raise_rel: float = 0.15
    """the target grows by this fraction after each slip episode"""
    slip_margin_rel: float = 0.1
    """after a slip the target is at least this fraction above the force at which the slip stopped"""
    slip_quiet_s: float = 0.15
    """a slip episode ends when no slip has been seen for this long, s"""
    relax_after_s: float = 1.0
    """after this long without slip the operator starts lowering the target again ("minimum force"), s"""
    relax_rel_per_s: float = 0.1
    """... by this fraction of the target per second, down to the initial target, 1/s"""
    max_target_mn: float = 2400.0
    """the target never exceeds this, mN (the force sensor reads up to 2500 mN)"""
    # decisions
    near_gap_mm: float = 3.0
    """before contact: close at 5 V while the fingers look farther than this from the can, else 1.5 V, mm"""
    slip_seen_mm_s: float = 2.0
    """slip is noticed above this, mm/s"""
    big_slip_mm_s: float = 15.0
    """a slip above this gets 5 V, a smaller one 3.9 V, mm/s"""
    far_above_rel: float = 0.3
    """force more than this fraction above the target (and ``far_above_mn``) gets a brief -5 V"""
    far_above_mn: float = 800.0
    """... and more than this above it, mN (a -5 V press takes some 500 mN off)"""
    gain_v_per_n: float = 1.0
    """intended voltage per newton of force error (target - seen force), V/N"""
    min_creep_v: float = 0.25
    """outside the band the intended voltage is at least this in size, V"""
    max_ease_v: float = 1.0
    """the intended voltage is not below -max_ease_v except for the -5 V burst, V"""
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
            "weight_guess_rel",
            "band_rel",
            "slip_raise_rel",
            "slip_margin_rel",
            "slip_quiet_s",
            "relax_after_s",
            "relax_rel_per_s",
            "near_gap_mm",
            "slip_seen_mm_s",
            "min_creep_v",
            "max_ease_v",
            "key_interval_s",
        ):
            _finite(name, getattr(self, name), 0.0)
        for name in ("hold_ratio", "max_target_mn", "far_above_rel", "far_above_mn", "gain_v_per_n"):
            _finite(name, getattr(self, name), 0.0, lo_open=True)
        _finite("big_slip_mm_s", self.big_slip_mm_s, self.slip_seen_mm_s)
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
    weight_n = _scalar(setup.obj.mass_kg) * GRAVITY_M_S2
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


def _scalar(value: object) -> float:
    """A parameter of a B=1 setup as a float (parameters may be floats or one-element arrays)."""
    return param_float(value)  # type: ignore[arg-type]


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


class _Operator:
    """The operator's memory during one trial (target force, slip episode, key timing)."""

    def __init__(self, params: OperatorParams, setup: SimSetup, rng: np.random.Generator):
        self.p = params
        self.rng = rng
        period = setup.control_period_s
        delay = max(0.0, float(rng.normal(params.reaction_delay_s, params.reaction_jitter_s)))
        self.delay_steps = int(round(delay / period))
        self.delay_s = self.delay_steps * period
        mass = _scalar(setup.obj.mass_kg)
        guess = mass * max(0.05, 1.0 + float(rng.normal(0.0, params.weight_guess_rel)))
        self.target_mn = min(params.max_target_mn, params.hold_ratio * guess * GRAVITY_M_S2 * 1000.0)
        self.initial_target_mn = self.target_mn
        self.last_look_s = 0.0
        self.in_slip = False
        self.last_slip_s = -math.inf
        self.last_decision_s = -math.inf
        self.burst = False  # a burst key (5, 3.9 or -5 V) was intended at the last look: next, 0 V
        self.watch_until_s = -math.inf

    def perceive(self, slip: float, force: float, gap_mm: float) -> tuple[float, float, float]:
        p, rng = self.p, self.rng
        n = rng.normal(size=4)
        seen_slip = max(0.0, slip * (1.0 + p.slip_noise_rel * float(n[0])))
        seen_force = force * (1.0 + p.force_noise_rel * float(n[1])) + p.force_noise_mn * float(n[2])
        seen_force = max(0.0, seen_force)
        seen_gap = gap_mm + p.gap_noise_mm * float(n[3])
        return seen_slip, seen_force, seen_gap

    def calm(self, t: float, touching: bool, slip: float, force: float, voltage: float) -> bool:
        """Nothing to do at this look: held at the target, motor stopped, no slip (a moment to pause)."""
        p = self.p
        return (
            touching
            and voltage == 0.0
            and slip <= p.slip_seen_mm_s
            and not (self.in_slip or self.burst)
            and t >= self.watch_until_s
            and abs(self.target_mn - force) <= p.band_rel * self.target_mn
        )

    def intend(self, t: float, touching: bool, slip: float, force: float, gap: float) -> float:
        """The intended voltage at a look at time ``t`` (updates the target and the operator's memory)."""
        p = self.p
        if not touching:
            self.in_slip = self.burst = False
            self.last_look_s = t
            return 5.0 if gap > p.near_gap_mm else 1.5
        slipping = slip > p.slip_seen_mm_s
        if slipping:
            self.in_slip = True
            self.last_slip_s = t
        elif not self.in_slip and t - self.last_slip_s > p.relax_after_s:
            relaxed = self.target_mn * (1.0 - p.relax_rel_per_s * (t - self.last_look_s))
            self.target_mn = max(self.initial_target_mn, relaxed)
        self.last_look_s = t
        if self.burst:  # a burst key was pressed at the last look: stop and watch what it does
            self.burst = False
            self.watch_until_s = t + self.delay_s
            return 0.0
        if t < self.watch_until_s - 1e-9:
            return 0.0
        if slipping:
            if force >= p.max_target_mn:  # squeezing harder would risk crushing the can
                return 0.0
            self.burst = True
            return 5.0 if slip > p.big_slip_mm_s else 3.9
        if self.in_slip:
            if t - self.last_slip_s < p.slip_quiet_s - 1e-9:
                return 0.0  # the can may still be moving: hold and watch
            # the slip episode is over: aim higher from now on
            self.in_slip = False
            self.target_mn = min(
                p.max_target_mn,
                max(self.target_mn * (1.0 + p.slip_raise_rel), force * (1.0 + p.slip_margin_rel)),
            )
        err = self.target_mn - force
        if abs(err) <= p.band_rel * self.target_mn:
            return 0.0
        if -err > max(p.far_above_rel * self.target_mn, p.far_above_mn):
            self.burst = True
            return -5.0
        v = p.gain_v_per_n * err / 1000.0
        v = math.copysign(max(abs(v), p.min_creep_v), v)
        return min(max(v, -p.max_ease_v), 5.0)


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


def run_trial(setup: SimSetup, params: OperatorParams, rng: np.random.Generator) -> TrialResult:
    """The operator drives one B=1 trial of ``setup``; sensor noise comes from ``rng`` too."""
    op = _Operator(params, setup, rng)
    sim = Sim(setup, 1, rng)
    res = sim.reset()
    gap0 = _scalar(setup.gripper.gap_mm)
    lim = setup.gripper.voltage_limit_v
    seen_slip: list[float] = []
    seen_force: list[float] = []
    seen_gap: list[float] = []
    rows: list[tuple[float, float, float, float, float]] = []
    voltage = 0.0
    paused_until = -math.inf
    paused = 0
    last_seen = -1
    eps = 1e-9
    for k in range(sim.n_steps):
        t = res.t_s
        rd = res.readings
        slip, force, acc = float(rd["slip"][0]), float(rd["force"][0]), float(rd["acceleration"][0])
        seen_slip.append(slip)
        seen_force.append(force)
        seen_gap.append(gap0 - float(res.state.x_mm[0]))
        if t < paused_until - eps:
            paused += 1
        elif t - op.last_decision_s < params.key_interval_s - eps:
            rows.append((t, slip, force, acc, voltage))  # between two looks: no key
        else:
            op.last_decision_s = t
            j = max(0, k - op.delay_steps)
            # the operator watches all the time: a slip since the last look is noticed
            j0 = min(j, last_seen + 1)
            last_seen = j
            touching = seen_force[j] > params.touch_mn
            s, f, g = op.perceive(max(seen_slip[j0 : j + 1]), seen_force[j], seen_gap[j])
            calm = op.calm(t, touching, s, f, voltage)
            if calm and params.pause_prob > 0 and float(rng.random()) < params.pause_prob:
                paused_until = t + float(rng.uniform(params.pause_min_s, params.pause_max_s))
                paused += 1
            else:
                key = choose_key(voltage, op.intend(t, touching, s, f, g), params)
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


def record_demonstrations(
    setups: Sequence[SimSetup],
    n_keep: int,
    params: OperatorParams,
    rng: np.random.Generator,
    max_attempts: int,
    *,
    disturbances: DisturbanceParams | None = DisturbanceParams(),  # noqa: B008 (frozen, immutable)
) -> Demonstrations:
    """Let the operator grip until ``n_keep`` trials ended with the object held; return their rows.

    The setups are taken in turn: a setup is repeated until one of its trials is kept, then the next
    one is used. Each trial gets random pulses from ``disturbances`` (None: the setup's own pulses).
    Raises :class:`DemonstrationError` if ``max_attempts`` trials did not give ``n_keep`` good ones.
    """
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
    while len(kept) < n_keep:
        if len(outcomes) >= max_attempts:
            c = Counter(outcomes)
            raise DemonstrationError(
                f"the operator kept only {len(kept)} of {n_keep} trials in {max_attempts} attempts "
                f"(dropped {c['dropped']}, crushed {c['crushed']}, not held OK {c['not_ok']})"
            )
        i = len(kept) % len(setups)
        setup = setups[i] if disturbances is None else randomise_disturbances(setups[i], rng, disturbances)
        result = run_trial(setup, params, rng)
        attempt_setup.append(i)
        outcomes.append(result.outcome)
        if result.outcome == "kept":
            kept_attempt.append(len(outcomes) - 1)
            kept.append(result)
            kept_setup.append(i)
    sizes = [r.t_s.shape[0] for r in kept]
    return Demonstrations(
        trial=np.repeat(np.arange(len(kept), dtype=np.int64), sizes),
        t_s=np.concatenate([r.t_s for r in kept]),
        slip_mm_s=np.concatenate([r.slip_mm_s for r in kept]),
        force_mn=np.concatenate([r.force_mn for r in kept]),
        accel_m_s2=np.concatenate([r.accel_m_s2 for r in kept]),
        voltage_v=np.concatenate([r.voltage_v for r in kept]),
        trial_setup=np.array(kept_setup, dtype=np.int64),
        trial_mass_kg=np.array([_scalar(r.setup.obj.mass_kg) for r in kept]),
        trial_attempt=np.array(kept_attempt, dtype=np.int64),
        trial_delay_s=np.array([r.delay_s for r in kept]),
        trial_setups=tuple(r.setup for r in kept),
        attempt_setup=tuple(attempt_setup),
        attempt_outcomes=tuple(outcomes),
    )
