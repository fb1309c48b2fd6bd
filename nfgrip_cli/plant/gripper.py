r"""Two-finger gripper holding an object: batched, pure-numpy dynamics.

This docstring is the specification of the plant. Every array has a leading batch axis ``B``
(one rollout is ``B == 1``); every parameter may be a float or an array broadcastable to ``(B,)``,
so one batch can mix, say, object masses.

Motor and worm drive (non-back-drivable)
----------------------------------------
The motor voltage ``V`` sets the finger closing *speed* ``v`` through a first-order lag; the worm
drive cannot be back-driven, so nothing pushes the fingers open and ``V = 0`` holds the grip::

    V      = clip(V_cmd, -V_lim, V_lim)
    tau dv/dt = Kv V - v                       (v in mm/s, positive = closing)
    dx/dt  = v                                 (x = finger closing travel, mm; 0 = fully open)

Both are integrated *exactly* over a physics step ``dt`` with ``V`` constant (``e = exp(-dt/tau)``,
``v_ss = Kv V``)::

    v(t+dt) = v_ss + (v - v_ss) e
    x(t+dt) = x + v_ss dt + (v - v_ss) tau (1 - e)

Travel limits: ``x`` is clipped to ``[0, x_max]`` (``x_max = gap + max_squeeze``) and ``v`` is set to 0
in a step that ends beyond a limit.

Contact
-------
The fingers start ``gap`` mm away from the object. Penetration ``d = x - gap`` (mm) and the normal force
of each finger is linear in it::

    F = k_c max(d, 0)          (N; k_c in N/mm)     "contact" means F > 0

``F`` is evaluated at the end of the motor update of the step and used for friction during the step.

Object load and stick/slip
--------------------------
Vertical load along the fingers (positive = downward, i.e. out of the grip)::

    L = m (g + a) + F_ext      (N)

with ``g = 9.81 m/s^2``, ``a`` the end-effector vertical acceleration (m/s^2, positive up: upward
acceleration loads the grip more) and ``F_ext`` an external force on the object (N, positive down;
the caller passes its exact *average* over the step, so short pulses carry the right impulse).
Two fingers hold by friction: static capacity ``2 mu_s F``, kinetic force ``2 mu_k F``.

With ``u`` the object's velocity relative to the fingers (m/s, positive down) and ``s`` its relative
displacement (m):

* stuck (``u == 0``) and ``|L| <= 2 mu_s F``: stays stuck;
* otherwise ``m du/dt = L - sgn 2 mu_k F`` with ``sgn = sign(u)``, or ``sign(L)`` when it starts to slip;
  the step is integrated exactly for constant load (``u`` linear, ``s`` quadratic in time);
* if ``u`` would reverse within the step it reaches 0 at ``t* = -u/(du/dt)``: when ``|L| <= 2 mu_s F`` the
  object sticks there (``u = 0``); otherwise it slips on in the direction of ``L`` for the rest of the
  step (``sgn = sign(L)``);
* ``s`` integrates ``u`` and ``slip_path`` accumulates ``|ds|`` (mm), so reversals are counted in full.

The object rests on a support (a table) until ``liftoff_s``: during any step that starts before
``liftoff_s`` it does not slip (``u = 0``, ``s`` unchanged).

Outcomes (latched: once set they stay)
--------------------------------------
* ``dropped`` when ``|s| > finger_length``, or when ``F == 0`` at the end of a step that started at or
  after lift-off (this covers both "the fingers let go after contact" and "no contact at lift-off");
  after a drop the object is gone: ``F = 0``, ``u = 0``, ``s`` frozen; the fingers may keep moving.
* ``crushed`` when ``F > crush_force``; the simulation carries on (the object is damaged, still held).
* ``dropped_at_s``/``crushed_at_s``: end time of the step where the flag was first set, NaN if never.

Grip state (the chapter's MDP states), see :func:`grip_state`, first match wins:

==== ============== ==============================================
code name           condition
==== ============== ==============================================
0    not_touching   ``F == 0`` or dropped
2    crushing       ``F > crush_warning_fraction * crush_force``
1    slipping       ``|u| > slip_threshold``
3    OK             otherwise
==== ============== ==============================================

Signals (:class:`PlantState`, all shape ``(B,)``)
-------------------------------------------------
============== ======= =================================== ==========================================
field          unit    meaning                             bounds
============== ======= =================================== ==========================================
x_mm           mm      finger closing travel               [0, x_max] (default 25)
v_mm_s         mm/s    finger closing speed                [-Kv V_lim, Kv V_lim] = [-20, 20]
u_m_s          m/s     object speed rel. fingers (+ down)  unbounded (0 while stuck, supported, dropped)
s_m            m       object displacement rel. fingers    dropped once ``|s| > finger_length``
slip_path_mm   mm      accumulated ``sum |ds|``            >= 0, non-decreasing
force_N        N       finger normal force ``F``           [0, k_c max_squeeze] (default 10)
dropped        bool    latched drop flag
dropped_at_s   s       time of drop                        NaN if not dropped
crushed        bool    latched crush flag
crushed_at_s   s       time of crush                       NaN if not crushed
============== ======= =================================== ==========================================

Inputs of :func:`step`: ``voltage`` (V, clipped to ``[-V_lim, V_lim]`` = [-5, 5]), ``accel`` (m/s^2),
``f_ext_avg`` (N), ``t`` (s, start of the step), ``dt`` (s).

Defaults: Kv 4 mm/s/V, tau 30 ms, gap 5 mm, max squeeze 20 mm, k_c 0.5 N/mm, finger length 30 mm;
object 0.1 kg, mu_s 0.6, mu_k 0.5, crush force 4 N. A 0.1 kg object at rest needs
``F >= m g / (2 mu_s) = 0.8175 N`` (817.5 mN) to be held. Note that the force sensor saturates at
2500 mN, below the crush warning (3.6 N) and the crush force (4 N): a controller cannot see crushing
coming through the force reading alone.

API
---
``step(params, obj, state, voltage, accel, f_ext_avg, t, dt, liftoff_s=...)`` is the pure one-step
function. ``advance(prepare(params, obj, dt), state, ...)`` is the same step with the constants
precomputed (what the simulator loops over; there is one copy of the physics). States returned by
``step`` may share arrays with their input; never modify a state's arrays in place.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..errors import InputError

GRAVITY_M_S2 = 9.81

NOT_TOUCHING = 0
SLIPPING = 1
CRUSHING = 2
OK = 3
GRIP_STATE_NAMES: tuple[str, ...] = ("not_touching", "slipping", "crushing", "OK")

FloatArray = NDArray[np.float64]
BoolArray = NDArray[np.bool_]
#: a parameter value: one float for the whole batch, or an array broadcastable to ``(B,)``
Param = float | FloatArray


def _check(ok: object, message: str) -> None:
    if not bool(np.all(np.asarray(ok))):
        raise InputError(message)


@dataclass(frozen=True)
class GripperParams:
    """Gripper (motor, drive, fingers) and grip-state classification parameters."""

    kv_mm_s_per_volt: Param = 4.0
    """steady-state closing speed per volt, mm/s per V"""
    tau_s: Param = 0.030
    """motor time constant, s"""
    voltage_limit_v: float = 5.0
    """motor voltage is clipped to [-voltage_limit_v, voltage_limit_v], V"""
    gap_mm: Param = 5.0
    """initial clearance between open fingers and the object, mm"""
    max_squeeze_mm: Param = 20.0
    """travel beyond first contact before the end stop, mm (x_max = gap + max_squeeze)"""
    stiffness_n_per_mm: Param = 0.5
    """contact stiffness k_c: finger normal force per mm of penetration, N/mm"""
    finger_length_mm: Param = 30.0
    """the object is dropped once it has slid this far relative to the fingers, mm"""
    slip_threshold_mm_s: Param = 1.0
    """grip state 'slipping' when |u| exceeds this, mm/s"""
    crush_warning_fraction: Param = 0.9
    """grip state 'crushing' when F exceeds this fraction of the crush force (dimensionless)"""

    def __post_init__(self) -> None:
        _check(np.asarray(self.kv_mm_s_per_volt) > 0, "gripper: kv_mm_s_per_volt must be > 0")
        _check(np.asarray(self.tau_s) > 0, "gripper: tau_s must be > 0")
        _check(self.voltage_limit_v > 0, "gripper: voltage_limit_v must be > 0")
        _check(np.asarray(self.gap_mm) >= 0, "gripper: gap_mm must be >= 0")
        _check(np.asarray(self.max_squeeze_mm) > 0, "gripper: max_squeeze_mm must be > 0")
        _check(np.asarray(self.stiffness_n_per_mm) > 0, "gripper: stiffness_n_per_mm must be > 0")
        _check(np.asarray(self.finger_length_mm) > 0, "gripper: finger_length_mm must be > 0")
        _check(np.asarray(self.slip_threshold_mm_s) >= 0, "gripper: slip_threshold_mm_s must be >= 0")
        cwf = np.asarray(self.crush_warning_fraction)
        _check((cwf > 0) & (cwf <= 1), "gripper: crush_warning_fraction must be in (0, 1]")

    @property
    def x_max_mm(self) -> Param:
        """End stop of the finger travel, mm."""
        return self.gap_mm + self.max_squeeze_mm


@dataclass(frozen=True)
class ObjectParams:
    """The gripped object and the finger/object friction pair."""

    mass_kg: Param = 0.1
    """object mass, kg"""
    mu_static: Param = 0.6
    """static friction coefficient finger/object (dimensionless)"""
    mu_kinetic: Param = 0.5
    """kinetic friction coefficient finger/object (dimensionless, <= mu_static)"""
    crush_force_n: Param = 4.0
    """the object is crushed when the finger normal force exceeds this, N"""

    def __post_init__(self) -> None:
        _check(np.asarray(self.mass_kg) > 0, "object: mass_kg must be > 0")
        _check(np.asarray(self.mu_kinetic) >= 0, "object: mu_kinetic must be >= 0")
        _check(
            np.asarray(self.mu_static) >= np.asarray(self.mu_kinetic),
            "object: mu_static must be >= mu_kinetic",
        )
        _check(np.asarray(self.crush_force_n) > 0, "object: crush_force_n must be > 0")


@dataclass(eq=False, slots=True)
class PlantState:
    """State of ``B`` gripper/object pairs; every field has shape ``(B,)`` (see the module table).

    Treat it as immutable: :func:`step` never modifies its input and returns a new state (the class is
    not frozen only because a frozen ``__init__`` is several times slower, and it is built every 1 ms).
    """

    x_mm: FloatArray
    v_mm_s: FloatArray
    u_m_s: FloatArray
    s_m: FloatArray
    slip_path_mm: FloatArray
    force_N: FloatArray  # noqa: N815  (unit spelled as in SI)
    dropped: BoolArray
    dropped_at_s: FloatArray
    crushed: BoolArray
    crushed_at_s: FloatArray

    @property
    def batch(self) -> int:
        return int(self.x_mm.shape[0])


def initial_state(batch: int) -> PlantState:
    """Fingers fully open and at rest, object at rest on its support, no outcome yet."""
    if batch < 1:
        raise InputError(f"batch size must be >= 1, got {batch}")
    z = np.zeros(batch)
    f = np.zeros(batch, dtype=bool)
    nan = np.full(batch, np.nan)
    return PlantState(
        x_mm=z,
        v_mm_s=z.copy(),
        u_m_s=z.copy(),
        s_m=z.copy(),
        slip_path_mm=z.copy(),
        force_N=z.copy(),
        dropped=f,
        dropped_at_s=nan,
        crushed=f.copy(),
        crushed_at_s=nan.copy(),
    )


def contact_force_n(params: GripperParams, x_mm: ArrayLike) -> FloatArray:
    """Finger normal force ``k_c max(x - gap, 0)`` in N (ignores the drop flag)."""
    return np.asarray(params.stiffness_n_per_mm * np.maximum(np.asarray(x_mm) - params.gap_mm, 0.0))


@dataclass(frozen=True, eq=False)
class StepCoeffs:
    """Constants of :func:`advance` derived once from the parameters and ``dt`` (see :func:`prepare`).

    Scalars are stored as 0-d arrays: numpy combines those with ``(B,)`` arrays markedly faster than Python
    floats, which matters at one physics step per millisecond.
    """

    dt_s: FloatArray
    voltage_limit_v: FloatArray
    neg_voltage_limit_v: FloatArray
    kv: FloatArray
    decay: FloatArray  # exp(-dt / tau)
    lag_s: FloatArray  # tau (1 - exp(-dt / tau))
    x_max_mm: FloatArray
    gap_mm: FloatArray
    stiffness: FloatArray
    finger_length_m: FloatArray
    mass_kg: Param  # a Python float when scalar (the load is computed in Python floats then)
    mass_arr: FloatArray
    two_mu_s: FloatArray
    two_mu_k: FloatArray
    crush_force_n: FloatArray


def _a(x: ArrayLike) -> FloatArray:
    return np.asarray(x, dtype=float)


def prepare(params: GripperParams, obj: ObjectParams, dt: float) -> StepCoeffs:
    """Precompute the per-step constants for physics step ``dt`` (s)."""
    if not dt > 0:
        raise InputError(f"physics step dt must be > 0, got {dt}")
    decay = np.exp(-dt / _a(params.tau_s))
    mass = _a(obj.mass_kg)
    return StepCoeffs(
        dt_s=_a(dt),
        voltage_limit_v=_a(params.voltage_limit_v),
        neg_voltage_limit_v=_a(-params.voltage_limit_v),
        kv=_a(params.kv_mm_s_per_volt),
        decay=_a(decay),
        lag_s=_a(params.tau_s * (1.0 - decay)),
        x_max_mm=_a(params.x_max_mm),
        gap_mm=_a(params.gap_mm),
        stiffness=_a(params.stiffness_n_per_mm),
        finger_length_m=_a(params.finger_length_mm) / 1000.0,
        mass_kg=float(mass) if mass.ndim == 0 else mass,
        mass_arr=mass,
        two_mu_s=_a(2.0 * _a(obj.mu_static)),
        two_mu_k=_a(2.0 * _a(obj.mu_kinetic)),
        crush_force_n=_a(obj.crush_force_n),
    )


def step(
    params: GripperParams,
    obj: ObjectParams,
    state: PlantState,
    voltage: ArrayLike,
    accel: Param,
    f_ext_avg: Param,
    t: float,
    dt: float,
    *,
    liftoff_s: float = 1.0,
) -> PlantState:
    """Advance ``B`` plants by one physics step ``[t, t + dt)`` with constant inputs; pure.

    ``voltage`` (V), ``accel`` (end-effector vertical acceleration, m/s^2, positive up) and ``f_ext_avg``
    (average external force on the object over the step, N, positive down) are floats or ``(B,)`` arrays;
    ``t`` is the start of the step (s). Same as ``advance(prepare(params, obj, dt), ...)``.
    """
    return advance(prepare(params, obj, dt), state, voltage, accel, f_ext_avg, t, liftoff_s=liftoff_s)


_ZERO = np.asarray(0.0)
_THOUSAND = np.asarray(1000.0)
_count_nonzero = np.count_nonzero


def _n(mask: BoolArray) -> int:
    return int(_count_nonzero(mask))


def advance(
    c: StepCoeffs,
    state: PlantState,
    voltage: ArrayLike,
    accel: Param,
    f_ext_avg: Param,
    t: float,
    *,
    liftoff_s: float = 1.0,
) -> PlantState:
    """The physics step (the only copy): :func:`step` with the constants precomputed by :func:`prepare`."""
    # --- motor + worm drive: exact integration of the first-order lag
    v_ss = c.kv * np.minimum(np.maximum(voltage, c.neg_voltage_limit_v), c.voltage_limit_v)
    dv0 = state.v_mm_s - v_ss
    v = v_ss + dv0 * c.decay
    x = state.x_mm + (v_ss * c.dt_s + dv0 * c.lag_s)
    beyond = (x > c.x_max_mm) | (x < _ZERO)
    if _n(beyond):
        x = np.minimum(np.maximum(x, _ZERO), c.x_max_mm)
        v = np.where(beyond, _ZERO, v)

    # --- contact force (zero once the object is gone)
    gone = state.dropped
    any_gone = _n(gone) > 0
    force = c.stiffness * np.maximum(x - c.gap_mm, _ZERO)
    if any_gone:
        force = np.where(gone, _ZERO, force)

    # --- stick/slip of the object
    u = u0 = state.u_m_s
    s = state.s_m
    path = state.slip_path_mm
    supported = t < liftoff_s
    moved = False
    if not supported:
        load = _a(c.mass_kg * (GRAVITY_M_S2 + accel) + f_ext_avg)  # Python floats when all are scalar
        holds = np.abs(load) <= c.two_mu_s * force
        frozen = (u0 == _ZERO) & holds
        if any_gone:
            frozen = frozen | gone
        n_frozen = _n(frozen)
        if n_frozen < frozen.size:
            moved = True
            u, ds, dpath = _slip(u0, load, holds, c.two_mu_k * force, c.mass_arr, c.dt_s)
            if n_frozen:
                u = np.where(frozen, _ZERO, u)
                ds = np.where(frozen, _ZERO, ds)
                dpath = np.where(frozen, _ZERO, dpath)
            s = s + ds
            path = path + dpath * _THOUSAND

    # --- outcomes (latched); nothing can drop while supported (s does not change then)
    dropped = gone
    dropped_at = state.dropped_at_s
    if not supported:
        hit = force <= _ZERO
        if moved:
            hit = hit | (np.abs(s) > c.finger_length_m)
        if _n(hit):
            dropped = gone | hit
            new_drop = dropped ^ gone
            if _n(new_drop):
                dropped_at = np.where(new_drop, t + float(c.dt_s), dropped_at)
                force = np.where(dropped, _ZERO, force)
                u = np.where(dropped, _ZERO, u)
    crushed = state.crushed
    crushed_at = state.crushed_at_s
    squeeze = force > c.crush_force_n
    if _n(squeeze):
        crushed = crushed | squeeze
        new_crush = crushed ^ state.crushed
        if _n(new_crush):
            crushed_at = np.where(new_crush, t + float(c.dt_s), crushed_at)

    return PlantState(
        x_mm=x,
        v_mm_s=v,
        u_m_s=u,
        s_m=s,
        slip_path_mm=path,
        force_N=force,
        dropped=dropped,
        dropped_at_s=dropped_at,
        crushed=crushed,
        crushed_at_s=crushed_at,
    )


def _slip(
    u0: FloatArray, load: FloatArray, holds: BoolArray, kin: FloatArray, m: FloatArray, dt: FloatArray
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Kinetic-friction step for elements that are not frozen: returns (u, ds in m, |ds| path in m)."""
    sign_load = np.sign(load)
    sgn = np.where(u0 == 0.0, sign_load, np.sign(u0))
    acc = (load - sgn * kin) / m
    u1 = u0 + acc * dt
    reverse = u1 * sgn < 0.0
    if not reverse.any():
        ds = 0.5 * (u0 + u1) * dt
        return u1, ds, np.abs(ds)
    # u reaches zero at t* inside the step; then it sticks or slips on in the direction of the load
    t_star = np.where(reverse, -u0 / np.where(reverse, acc, 1.0), dt)
    ds1 = 0.5 * (u0 + np.where(reverse, 0.0, u1)) * t_star
    rest = dt - t_star
    acc2 = (load - sign_load * kin) / m
    u2 = np.where(holds, 0.0, acc2 * rest)
    ds2 = 0.5 * u2 * rest
    u = np.where(reverse, u2, u1)
    ds = ds1 + np.where(reverse, ds2, 0.0)
    dpath = np.abs(ds1) + np.where(reverse, np.abs(ds2), 0.0)
    return u, ds, dpath


def grip_state(params: GripperParams, obj: ObjectParams, state: PlantState) -> NDArray[np.int8]:
    """MDP grip state per element: 0 not_touching, 1 slipping, 2 crushing, 3 OK (see module docstring)."""
    f = state.force_N
    code = np.full(f.shape, OK, dtype=np.int8)
    code[np.abs(state.u_m_s) * 1000.0 > params.slip_threshold_mm_s] = SLIPPING
    code[f > obj.crush_force_n * params.crush_warning_fraction] = CRUSHING
    code[(f <= 0.0) | state.dropped] = NOT_TOUCHING
    return code


def true_slip_mm_s(state: PlantState) -> FloatArray:
    """What an ideal rolling-contact slip sensor reads: ``|u|`` in mm/s, 0 without contact."""
    return np.where(state.force_N > 0.0, np.abs(state.u_m_s) * 1000.0, 0.0)


def true_force_mn(state: PlantState) -> FloatArray:
    """Finger normal force in mN."""
    return state.force_N * 1000.0
