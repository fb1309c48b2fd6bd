r"""The gripper's finite MDP (Section 5.4.2): states, actions, transition tensor, rewards; value iteration;
classification of sensor readings; and a reward for the simulator built on them.

Numpy only (no pydantic, yaml, rich or typer): :func:`nfgrip_cli.build.mdp_from_spec` builds an
:class:`MDP` from a ``kind: mdp`` file.

States and actions
------------------
States are indexed as the plant's grip-state codes (:mod:`nfgrip_cli.plant.gripper`): 0 not_touching,
1 slipping, 2 crushing, 3 OK. Actions: 0 grip, 1 release.

Classification of a measured reading (:class:`Classifier`, first match wins):

==== ============ ==========================================================================
code state        condition (measured values)
==== ============ ==========================================================================
0    not_touching force <= ``not_touching_max_mn``
2    crushing     ``crushing_by == "operator"``: the operator's flag (in simulation, the true crush
                  outcome stands in for it); ``"force"``: force > ``crushing_above_mn``
1    slipping     slip > ``slipping_above_mm_s``
3    OK           otherwise
==== ============ ==========================================================================

Action of an applied voltage: grip when ``V > grip_above_v``, else release (with the worm drive, 0 V holds
the grip, so holding counts as release under the default threshold of 0 V).

Rewards
-------
Arc ``(s, a, s')`` has one of three forms; ``t`` is the time spent in the origin state ``s`` (s) and ``F``
the measured force after the transition (mN):

* ``FIXED``:  ``r = value``
* ``TIMED``:  ``r = value * (1 + t)``
* ``OK_FORM``: ``r = value * (F_max - F) / F_max * (1 + t)`` (``value`` is the chapter's ``c``)

A transition with no arc gets ``never_expected`` (the chapter's -16).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..errors import InputError
from ..plant.gripper import CRUSHING, GRIP_STATE_NAMES, NOT_TOUCHING, OK, SLIPPING, FloatArray, PlantState

STATE_NAMES: tuple[str, ...] = GRIP_STATE_NAMES
ACTION_NAMES: tuple[str, ...] = ("grip", "release")
GRIP, RELEASE = 0, 1
FIXED, TIMED, OK_FORM = 0, 1, 2
FORM_NAMES: tuple[str, ...] = ("fixed", "timed", "ok")

IntArray = NDArray[np.int64]


@dataclass(frozen=True)
class Classifier:
    """Sensor readings -> MDP state, applied voltage -> action (see the module table)."""

    not_touching_max_mn: float = 0.0
    """measured force at or below this (mN): not_touching"""
    slipping_above_mm_s: float = 0.0
    """measured slip above this (mm/s): slipping"""
    crushing_by: str = "operator"
    """``operator`` (a flag given with the readings) or ``force``"""
    crushing_above_mn: float = float("inf")
    """with ``crushing_by == "force"``: measured force above this (mN) is crushing"""
    grip_above_v: float = 0.0
    """applied voltage above this (V) is grip, else release"""

    def __post_init__(self) -> None:
        if self.crushing_by not in ("operator", "force"):
            raise InputError(f"mdp: crushing_by must be 'operator' or 'force', got {self.crushing_by!r}")

    def state(self, force_mn: ArrayLike, slip_mm_s: ArrayLike, crushed: ArrayLike | None = None) -> IntArray:
        """State codes of a batch of measured readings; ``crushed`` is the operator's flag (``by: operator``)."""
        f = np.asarray(force_mn, dtype=float)
        s = np.asarray(slip_mm_s, dtype=float)
        if self.crushing_by == "operator":
            crush = np.zeros(np.broadcast(f, s).shape, dtype=bool) if crushed is None else np.asarray(crushed, bool)
        else:
            crush = f > self.crushing_above_mn
        code = np.where(s > self.slipping_above_mm_s, SLIPPING, OK)
        code = np.where(crush, CRUSHING, code)
        return np.asarray(np.where(f <= self.not_touching_max_mn, NOT_TOUCHING, code), dtype=np.int64)

    def action(self, voltage_v: ArrayLike) -> IntArray:
        """Action codes (0 grip, 1 release) of applied voltages."""
        return np.asarray(np.where(np.asarray(voltage_v, dtype=float) > self.grip_above_v, GRIP, RELEASE), np.int64)


@dataclass(frozen=True, eq=False)
class MDP:
    """A finite MDP over the four grip states and two actions.

    ``P[s, a, s']``: transition probabilities (each available ``(s, a)`` row sums to 1, unavailable rows
    are 0); ``arc[s, a, s']``: whether the arc exists; ``form``/``value``: the arc's reward form and
    value (see the module docstring; meaningless where there is no arc).
    """

    P: FloatArray
    arc: NDArray[np.bool_]
    form: NDArray[np.int8]
    value: FloatArray
    f_max_mn: float = 2500.0
    never_expected: float = -16.0
    classifier: Classifier = field(default_factory=Classifier)
    start: int = NOT_TOUCHING
    states: tuple[str, ...] = STATE_NAMES
    actions: tuple[str, ...] = ACTION_NAMES

    def __post_init__(self) -> None:
        S, A = len(self.states), len(self.actions)
        for name in ("P", "arc", "form", "value"):
            if np.shape(getattr(self, name)) != (S, A, S):
                raise InputError(f"mdp: {name} must have shape {(S, A, S)}, got {np.shape(getattr(self, name))}")
        if not (np.isfinite(self.P).all() and np.isfinite(self.value).all()):
            raise InputError("mdp: probabilities and reward values must be finite")
        if (self.P[~self.arc] != 0).any() or (self.P < 0).any():
            raise InputError("mdp: probabilities must be >= 0 and 0 where there is no arc")
        sums = self.P.sum(axis=2)
        bad = self.available & (np.abs(sums - 1.0) > 1e-9)
        if bad.any():
            s, a = np.argwhere(bad)[0]
            raise InputError(f"mdp: probabilities of {self.states[s]} --{self.actions[a]}--> sum to {sums[s, a]:g}")

    @property
    def available(self) -> NDArray[np.bool_]:
        """``(S, A)``: the state has arcs for the action."""
        return np.asarray(self.arc.any(axis=2))

    def reward(
        self, s: ArrayLike, a: ArrayLike, s2: ArrayLike, time_in_state_s: ArrayLike, force_mn: ArrayLike
    ) -> tuple[FloatArray, NDArray[np.bool_]]:
        """Rewards of a batch of transitions ``s --a--> s2`` and whether each had an arc.

        ``time_in_state_s``: time spent in ``s`` (s); ``force_mn``: measured force after the transition (mN).
        A transition with no arc gets :attr:`never_expected`.
        """
        s_, a_, d_ = (np.asarray(x, dtype=np.int64) for x in (s, a, s2))
        t = np.asarray(time_in_state_s, dtype=float)
        f = np.asarray(force_mn, dtype=float)
        has = self.arc[s_, a_, d_]
        form = self.form[s_, a_, d_]
        val = self.value[s_, a_, d_]
        scale = np.where(form == FIXED, 1.0, 1.0 + t)
        scale = np.where(form == OK_FORM, scale * (self.f_max_mn - f) / self.f_max_mn, scale)
        return np.where(has, val * scale, self.never_expected), np.asarray(has)

    def reward_matrix(self, time_in_state_s: float = 0.0, force_mn: float = 1000.0) -> FloatArray:
        """``R[s, a, s']`` at a nominal time in the origin state and force (0 where there is no arc)."""
        S, A = len(self.states), len(self.actions)
        idx = np.indices((S, A, S)).reshape(3, -1)
        r, has = self.reward(idx[0], idx[1], idx[2], time_in_state_s, force_mn)
        return np.where(has, r, 0.0).reshape(S, A, S)

    def expected_reward(self, time_in_state_s: float = 0.0, force_mn: float = 1000.0) -> FloatArray:
        """``r[s, a] = sum_s' P[s, a, s'] R[s, a, s']`` (NaN where the action is not available)."""
        r = (self.P * self.reward_matrix(time_in_state_s, force_mn)).sum(axis=2)
        return np.where(self.available, r, np.nan)


@dataclass(frozen=True)
class ValueIteration:
    """The result of :func:`value_iteration`."""

    values: FloatArray
    """``V[s]``, the optimal discounted return from each state"""
    best_action: IntArray
    """``argmax_a Q[s, a]`` (ties: the first action)"""
    q: FloatArray
    """``Q[s, a]`` (-inf where the action is not available)"""
    expected_reward: FloatArray
    """``r[s, a]``, the one-step expected reward (NaN where not available)"""
    iterations: int
    converged: bool
    gamma: float
    time_in_state_s: float
    force_mn: float


def value_iteration(
    mdp: MDP,
    gamma: float,
    tol: float = 1e-10,
    *,
    time_in_state_s: float = 0.0,
    force_mn: float = 1000.0,
    max_iterations: int = 100_000,
) -> ValueIteration:
    """Bellman optimality iteration ``V <- max_a sum_s' P (R + gamma V)`` from ``V = 0``.

    Rewards are the arcs' expected rewards at a nominal ``time_in_state_s`` (s) in the origin state and
    measured force ``force_mn`` (mN, for the OK form). Stops when the largest change is <= ``tol``
    (the values are then within ``tol * gamma / (1 - gamma)`` of the fixed point).

    Raises :class:`~nfgrip_cli.errors.InputError` for a time, force or discount that is not a finite
    number in range, and when a reward or a value is not finite (rewards too large for floating point).
    """
    if not (0.0 <= gamma < 1.0):
        raise InputError(f"gamma {gamma} must be in [0, 1) (a continuing MDP diverges at 1)")
    if not tol > 0:
        raise InputError(f"tol {tol} must be > 0")
    if not (np.isfinite(time_in_state_s) and time_in_state_s >= 0):
        raise InputError(f"time_in_state_s {time_in_state_s} must be a finite time >= 0 s")
    if not (np.isfinite(force_mn) and force_mn >= 0):
        raise InputError(f"force_mn {force_mn} must be a finite force >= 0 mN")
    avail = mdp.available
    with np.errstate(over="ignore", invalid="ignore"):
        r = np.where(avail, mdp.expected_reward(time_in_state_s, force_mn), 0.0)
    if not np.isfinite(r).all():
        s, a = np.argwhere(~np.isfinite(r))[0]
        raise InputError(
            f"mdp: the expected reward of {mdp.states[s]} --{mdp.actions[a]}--> is not finite at "
            f"{time_in_state_s:g} s in the state and F = {force_mn:g} mN (the rewards are too large)"
        )
    V = np.zeros(len(mdp.states))
    q = np.where(avail, r, -np.inf)
    converged = False
    it = 0
    with np.errstate(over="ignore", invalid="ignore"):  # an overflow is reported below
        while it < max_iterations:
            it += 1
            q = np.where(avail, r + gamma * (mdp.P @ V), -np.inf)
            V_new = q.max(axis=1)
            delta = float(np.abs(V_new - V).max())
            V = V_new
            if not np.isfinite(delta):
                break
            if delta <= tol:
                converged = True
                break
    if not (np.isfinite(V).all() and np.isfinite(q[avail]).all()):
        raise InputError(
            f"mdp: the values are not finite at gamma {gamma:g}, {time_in_state_s:g} s in the state and "
            f"F = {force_mn:g} mN (the rewards are too large for their discounted sum)"
        )
    return ValueIteration(
        values=V,
        best_action=np.asarray(q.argmax(axis=1), dtype=np.int64),
        q=q,
        expected_reward=np.where(avail, r, np.nan),
        iterations=it,
        converged=converged,
        gamma=gamma,
        time_in_state_s=time_in_state_s,
        force_mn=force_mn,
    )


class MdpReward:
    """The MDP's reward as the simulator's :class:`~nfgrip_cli.sim.setup.Reward` (one value per element).

    What the chapter's system could know: the state is classified from the *measured* readings (the force
    sensor's drop to zero means not touching); crushing, which the chapter has the operator flag, is taken
    from the true crush outcome ``next_state.crushed`` (it stands in for the operator's indication) unless the
    classifier uses a force threshold. The action is the applied voltage's (grip above the threshold).

    Per element it tracks the current state (the start state after :meth:`reset`, the state on power-up:
    the fingers open) and the time spent in it. Each step it looks up the arc
    ``(current state, action, classified next state)`` and returns its reward at the time spent in the
    origin state and the measured force after the step; a transition with no arc gets the never-expected
    reward and is counted in :attr:`unexpected`. Time in a state grows by ``control_period_s`` each step it
    stays there and restarts at 0 when the state changes.

    Failure (the chapter's 'failure state': the object must be gripped anew): the object is dropped (the
    measured force falls to the not-touching level after having been above it) or the operator flags a
    crush. The failing transition earns its arc's reward; afterwards the element earns 0 and nothing more
    is counted (it awaits a restart, :meth:`reset`).

    Attributes after each call (``(B,)``): ``state`` (current state code), ``time_in_state_s``,
    ``unexpected`` (transitions without an arc), ``failed``, ``touched`` (the force has read above the
    not-touching level since the reset), ``last_action``, ``last_had_arc``;
    ``counts[b, s, a, s']``: observed transitions (before failure).
    """

    def __init__(self, mdp: MDP, control_period_s: float):
        if not control_period_s > 0:
            raise InputError(f"control_period_s must be > 0, got {control_period_s}")
        self.mdp = mdp
        self.control_period_s = float(control_period_s)
        self.reset(1)

    def reset(self, batch: int) -> None:
        S, A = len(self.mdp.states), len(self.mdp.actions)
        self.state = np.full(batch, self.mdp.start, dtype=np.int64)
        self.time_in_state_s = np.zeros(batch)
        self.unexpected = np.zeros(batch, dtype=np.int64)
        self.failed = np.zeros(batch, dtype=bool)
        self.touched = np.zeros(batch, dtype=bool)
        self.last_action = np.full(batch, -1, dtype=np.int64)
        self.last_had_arc = np.ones(batch, dtype=bool)
        self.counts = np.zeros((batch, S, A, S), dtype=np.int64)

    def restart(self, mask: NDArray[np.bool_]) -> None:
        """The elements in ``mask`` start again (the object gripped anew after a failure): the start
        state, no time in it, not failed, no contact seen yet; their counts are kept."""
        m = np.asarray(mask, dtype=bool)
        self.state = np.where(m, self.mdp.start, self.state)
        self.time_in_state_s = np.where(m, 0.0, self.time_in_state_s)
        self.failed = self.failed & ~m
        self.touched = self.touched & ~m

    def __call__(
        self,
        state: PlantState,
        voltage: FloatArray,
        next_state: PlantState,
        readings: Mapping[str, FloatArray],
        grip: NDArray[np.int8],
    ) -> FloatArray:
        force = np.asarray(readings["force"], dtype=float)
        slip = np.asarray(readings["slip"], dtype=float)
        cls = self.mdp.classifier
        dest = cls.state(force, slip, next_state.crushed)
        act = cls.action(voltage)
        origin = self.state
        r, has = self.mdp.reward(origin, act, dest, self.time_in_state_s, force)
        active = ~self.failed
        reward = np.where(active, r, 0.0)
        self.unexpected = self.unexpected + (active & ~has)
        b = np.nonzero(active)[0]
        np.add.at(self.counts, (b, origin[b], act[b], dest[b]), 1)
        dropped = self.touched & (dest == NOT_TOUCHING)
        crushed = (dest == CRUSHING) & (cls.crushing_by == "operator")
        self.failed = self.failed | dropped | crushed
        self.touched = self.touched | (force > cls.not_touching_max_mn)
        self.time_in_state_s = np.where(dest == origin, self.time_in_state_s + self.control_period_s, 0.0)
        self.state = dest
        self.last_action = act
        self.last_had_arc = has
        return np.asarray(reward, dtype=float)
