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
``liftoff_s`` it does not slip (``u = 0``, ``s`` unchanged) and cannot be dropped. ``liftoff_s`` may be a
``(B,)`` array (each element lifted at its own time: a gripper that re-grips after a drop).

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
v_mm_s         mm/s    finger closing speed                [-Kv V_lim, Kv V_lim] = [-17.5, 17.5]
u_m_s          m/s     object speed rel. fingers (+ down)  unbounded (0 while stuck, supported, dropped)
s_m            m       object displacement rel. fingers    dropped once ``|s| > finger_length``
slip_path_mm   mm      accumulated ``sum |ds|``            >= 0, non-decreasing
force_N        N       finger normal force ``F``           [0, k_c max_squeeze] (default 20)
dropped        bool    latched drop flag
dropped_at_s   s       time of drop                        NaN if not dropped
crushed        bool    latched crush flag
crushed_at_s   s       time of crush                       NaN if not crushed
============== ======= =================================== ==========================================

Inputs of :func:`step`: ``voltage`` (V, clipped to ``[-V_lim, V_lim]`` = [-5, 5]), ``accel`` (m/s^2),
``f_ext_avg`` (N), ``t`` (s, start of the step), ``dt`` (s).

Defaults: Kv 3.5 mm/s/V, tau 35 ms, gap 5 mm, max squeeze 20 mm, k_c 1 N/mm, finger length 30 mm;
object 0.1 kg, mu_s 0.91, mu_k 0.87, crush force 4 N (friction, drive gain and lag and stiffness are
the centre of the region where the chapter's qualitative facts hold: ``nfgrip calibrate``,
:mod:`nfgrip_cli.experiments.calibration`). A 0.1 kg object at rest needs
``F >= m g / (2 mu_s) = 0.539 N`` (539 mN) to be held. Note that the force sensor saturates at
2500 mN, below the crush warning (3.6 N) and the crush force (4 N): a controller cannot see crushing
coming through the force reading alone.

API
---
``step(params, obj, state, voltage, accel, f_ext_avg, t, dt, liftoff_s=...)`` is the pure one-step
function. ``advance(prepare(params, obj, dt), state, ...)`` is the same step with the constants
precomputed (what the simulator loops over; there is one copy of the physics). States returned by
``step`` may share arrays with their input; never modify a state's arrays in place.

The equations are written once against the element-wise operations of :mod:`.ops` and run on either
backend: ``(B,)`` numpy arrays, or Python floats for one plant (``prepare(..., scalar=True)``; the
state's fields are then Python numbers). Both give the same numbers.

:func:`advance_period` is the exact macro step the simulator takes when nothing but the motor can change
during a control period (object stuck or supported, no pulse large enough to break it loose, no contact
change, travel limit or crush): the motor's exact solution over the whole period, which is what the
period's physics steps compose to. It returns ``None`` (take the physics steps) otherwise.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..errors import InputError
from .ops import ARRAY, SCALAR, Ops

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

    kv_mm_s_per_volt: Param = 3.5
    """steady-state closing speed per volt, mm/s per V"""
    tau_s: Param = 0.035
    """motor time constant, s"""
    voltage_limit_v: float = 5.0
    """motor voltage is clipped to [-voltage_limit_v, voltage_limit_v], V"""
    gap_mm: Param = 5.0
    """initial clearance between open fingers and the object, mm"""
    max_squeeze_mm: Param = 20.0
    """travel beyond first contact before the end stop, mm (x_max = gap + max_squeeze)"""
    stiffness_n_per_mm: Param = 1.0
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
    mu_static: Param = 0.91
    """static friction coefficient finger/object (dimensionless)"""
    mu_kinetic: Param = 0.87
    """kinetic friction coefficient finger/object (dimensionless, <= mu_static; default 0.87)"""
    crush_force_n: Param = 4.0
    """the object is crushed when the finger normal force exceeds this, N"""
    width_mm: Param = 70.0
    """the object's width between the fingers, mm (the MuJoCo plant's can diameter; this plant needs only the gap)"""

    def __post_init__(self) -> None:
        _check(np.asarray(self.mass_kg) > 0, "object: mass_kg must be > 0")
        _check(np.asarray(self.mu_kinetic) >= 0, "object: mu_kinetic must be >= 0")
        _check(
            np.asarray(self.mu_static) >= np.asarray(self.mu_kinetic),
            "object: mu_static must be >= mu_kinetic",
        )
        _check(np.asarray(self.crush_force_n) > 0, "object: crush_force_n must be > 0")
        _check(np.asarray(self.width_mm) > 0, "object: width_mm must be > 0")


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

    On the array backend the values are numpy arrays (0-d when a parameter is one number for the whole
    batch); on the scalar backend (one plant) they are Python floats.
    """

    ops: Ops
    """the backend the step runs on (:data:`.ops.ARRAY` or :data:`.ops.SCALAR`)"""
    dt: float
    """the step, s, as a Python float"""
    dt_s: Param
    tau_s: Param
    voltage_limit_v: Param
    neg_voltage_limit_v: Param
    kv: Param
    decay: Param  # exp(-dt / tau)
    lag_s: Param  # tau (1 - exp(-dt / tau))
    x_max_mm: Param
    gap_mm: Param
    stiffness: Param
    finger_length_m: Param
    mass_kg: Param  # a Python float when scalar (the load is computed in Python floats then)
    mass_arr: Param
    two_mu_s: Param
    two_mu_k: Param
    crush_force_n: Param


def _a(x: ArrayLike) -> FloatArray:
    return np.asarray(x, dtype=float)


def param_float(x: ArrayLike, name: str = "parameter") -> float:
    """A parameter of one plant as a Python float (a float, or an array with one element)."""
    a = np.asarray(x, dtype=float)
    if a.size != 1:
        raise InputError(f"{name} has shape {a.shape}; one plant needs one number")
    return float(a.item())


def prepare(params: GripperParams, obj: ObjectParams, dt: float, *, scalar: bool = False) -> StepCoeffs:
    """Precompute the per-step constants for physics step ``dt`` (s).

    ``scalar=True`` selects the Python-float backend (one plant; every parameter must be one number);
    the constants are computed with numpy either way, so both backends step identically.
    """
    if not dt > 0:
        raise InputError(f"physics step dt must be > 0, got {dt}")
    tau = _a(params.tau_s)
    decay = np.exp(-dt / tau)
    mass = _a(obj.mass_kg)
    values: dict[str, FloatArray] = {
        "dt_s": _a(dt),
        "tau_s": tau,
        "voltage_limit_v": _a(params.voltage_limit_v),
        "neg_voltage_limit_v": _a(-params.voltage_limit_v),
        "kv": _a(params.kv_mm_s_per_volt),
        "decay": _a(decay),
        "lag_s": _a(tau * (1.0 - decay)),
        "x_max_mm": _a(params.x_max_mm),
        "gap_mm": _a(params.gap_mm),
        "stiffness": _a(params.stiffness_n_per_mm),
        "finger_length_m": _a(params.finger_length_mm) / 1000.0,
        "mass_arr": mass,
        "two_mu_s": _a(2.0 * _a(obj.mu_static)),
        "two_mu_k": _a(2.0 * _a(obj.mu_kinetic)),
        "crush_force_n": _a(obj.crush_force_n),
    }
    if scalar:
        floats = {k: param_float(v, k) for k, v in values.items()}
        return StepCoeffs(ops=SCALAR, dt=float(dt), mass_kg=floats["mass_arr"], **floats)
    return StepCoeffs(
        ops=ARRAY,
        dt=float(dt),
        mass_kg=float(mass) if mass.ndim == 0 else mass,
        **values,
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


def _motor(c: StepCoeffs, x0: Any, v0: Any, voltage: Any) -> tuple[Any, Any, Any]:
    """The exact first-order lag over ``c.dt`` with ``V`` held: ``(v_ss, v, x)`` before the travel limits."""
    o = c.ops
    v_ss = c.kv * o.minimum(o.maximum(voltage, c.neg_voltage_limit_v), c.voltage_limit_v)
    dv0 = v0 - v_ss
    return v_ss, v_ss + dv0 * c.decay, x0 + (v_ss * c.dt_s + dv0 * c.lag_s)


def advance(
    c: StepCoeffs,
    state: PlantState,
    voltage: ArrayLike,
    accel: Param,
    f_ext_avg: Param,
    t: float,
    *,
    liftoff_s: Param = 1.0,
) -> PlantState:
    """The physics step (the only copy): :func:`step` with the constants precomputed by :func:`prepare`.

    On the scalar backend the state's fields, ``voltage``, ``accel`` and ``f_ext_avg`` are Python numbers.
    """
    # Long on purpose (issue 18 allows it with a reason): this is the simulator's innermost loop, run once
    # per physics step on Python floats, and a function call costs about as much as a block of it. Split
    # into stick/slip, drop and crush helpers (the natural seams) it took 15-25 % longer per step on the
    # scalar backend (measured interleaved, 2026-12-21). The blocks are marked ``# ---`` below.
    o = c.ops
    # --- motor + worm drive: exact integration of the first-order lag
    _, v, x = _motor(c, state.x_mm, state.v_mm_s, voltage)
    beyond = (x > c.x_max_mm) | (x < 0.0)
    if o.any(beyond):
        x = o.minimum(o.maximum(x, 0.0), c.x_max_mm)
        v = o.where(beyond, 0.0, v)

    # --- contact force (zero once the object is gone)
    gone = state.dropped
    any_gone = o.any(gone)
    force = c.stiffness * o.maximum(x - c.gap_mm, 0.0)
    if any_gone:
        force = o.where(gone, 0.0, force)

    # --- stick/slip of the object
    u = u0 = state.u_m_s
    s = state.s_m
    path = state.slip_path_mm
    supported = t < liftoff_s  # a bool, or a (B,) mask when elements have their own lift-off times
    all_supported = o.all(supported)
    some_supported = not all_supported and o.any(supported)
    moved = False
    if not all_supported:
        load = c.mass_kg * (GRAVITY_M_S2 + accel) + f_ext_avg  # Python floats when all are scalar
        holds = o.abs(load) <= c.two_mu_s * force
        frozen = (u0 == 0.0) & holds
        if any_gone:
            frozen = frozen | gone
        if some_supported:
            frozen = frozen | supported
        if not o.all(frozen):
            moved = True
            u, ds, dpath = _slip(o, u0, load, holds, c.two_mu_k * force, c.mass_arr, c.dt_s)
            if o.any(frozen):
                u = o.where(frozen, 0.0, u)
                ds = o.where(frozen, 0.0, ds)
                dpath = o.where(frozen, 0.0, dpath)
            s = s + ds
            path = path + dpath * 1000.0

    # --- outcomes (latched); nothing can drop while supported (s does not change then)
    dropped = gone
    dropped_at = state.dropped_at_s
    if not all_supported:
        hit = force <= 0.0
        if moved:
            hit = hit | (o.abs(s) > c.finger_length_m)
        if some_supported:
            hit = hit & ~supported
        if o.any(hit):
            dropped = gone | hit
            new_drop = dropped ^ gone
            if o.any(new_drop):
                dropped_at = o.where(new_drop, t + c.dt, dropped_at)
                force = o.where(dropped, 0.0, force)
                u = o.where(dropped, 0.0, u)
    crushed = state.crushed
    crushed_at = state.crushed_at_s
    squeeze = force > c.crush_force_n
    if o.any(squeeze):
        crushed = crushed | squeeze
        new_crush = crushed ^ state.crushed
        if o.any(new_crush):
            crushed_at = o.where(new_crush, t + c.dt, crushed_at)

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


def _slip(o: Ops, u0: Any, load: Any, holds: Any, kin: Any, m: Any, dt: Any) -> tuple[Any, Any, Any]:
    """Kinetic-friction step for elements that are not frozen: returns (u, ds in m, |ds| path in m)."""
    sign_load = o.sign(load)
    sgn = o.where(u0 == 0.0, sign_load, o.sign(u0))
    acc = (load - sgn * kin) / m
    u1 = u0 + acc * dt
    reverse = u1 * sgn < 0.0
    if not o.any(reverse):
        ds = 0.5 * (u0 + u1) * dt
        return u1, ds, o.abs(ds)
    # u reaches zero at t* inside the step; then it sticks or slips on in the direction of the load
    t_star = o.where(reverse, -u0 / o.where(reverse, acc, 1.0), dt)
    ds1 = 0.5 * (u0 + o.where(reverse, 0.0, u1)) * t_star
    rest = dt - t_star
    acc2 = (load - sign_load * kin) / m
    u2 = o.where(holds, 0.0, acc2 * rest)
    ds2 = 0.5 * u2 * rest
    u = o.where(reverse, u2, u1)
    ds = ds1 + o.where(reverse, ds2, 0.0)
    dpath = o.abs(ds1) + o.where(reverse, o.abs(ds2), 0.0)
    return u, ds, dpath


#: safety margin of the macro step's tests (mm, N): closer than this to a threshold, take the substeps
MACRO_MARGIN = 1e-9


def advance_period(
    c: StepCoeffs,
    state: PlantState,
    voltage: ArrayLike,
    g_abs_max: Param,
    f_abs_max: Param,
    supported: Any,
) -> PlantState | None:
    """The exact macro step for the whole batch, or ``None`` unless every element qualifies.

    See :func:`advance_period_where` (this is it with an all-or-nothing answer).
    """
    nxt, ok = advance_period_where(c, state, voltage, g_abs_max, f_abs_max, supported)
    return nxt if c.ops.all(ok) else None


def advance_period_where(
    c: StepCoeffs,
    state: PlantState,
    voltage: ArrayLike,
    g_abs_max: Param,
    f_abs_max: Param,
    supported: Any,
) -> tuple[PlantState, Any]:
    """The exact macro step: a whole control period in one update, and where that is exact.

    Returns ``(next, ok)``: ``ok`` (a ``(B,)`` mask, or a bool on the scalar backend) marks the elements
    for which ``next`` is what the period's physics steps give, up to rounding; for the others ``next`` is
    meaningless and the caller takes the physics steps. Each element's answer depends on its own state
    and inputs only, so an element is advanced the same way in any batch.

    ``c`` is :func:`prepare` for the *period* (``n`` physics steps of ``dt``); ``g_abs_max`` is the largest
    ``|g + a|`` and ``f_abs_max`` the largest ``|F_ext|`` among the period's physics-step inputs (floats, or
    ``(B,)`` arrays when elements have their own profiles), and ``supported`` says that every physics step
    of the period starts before lift-off (a bool, or a ``(B,)`` mask when lift-off times differ).

    When nothing but the motor can change during the period, the ``n`` physics steps reduce to the
    motor's exact solution over ``n dt`` (the exponential lag composes exactly). That holds for an element
    when, over the whole period (bounds on the exact motor trajectory, with :data:`MACRO_MARGIN` to spare):

    * no travel limit is reached (``x`` is monotone unless ``v`` changes sign, and then its extreme
      ``x0 + tau v0 + v_ss t*``, ``0 < t* < n dt``, lies between ``x0`` and ``x0 + tau v0``), or the
      fingers are at rest with ``V = 0``;
    * no crush begins (already crushed, or the largest ``F`` stays below the crush force);
    * unless supported or already dropped, the object is stuck (``u = 0``) and stays stuck: the load
      bound ``m max|g + a| + max|F_ext|`` is below the static capacity ``2 mu_s F_min`` (so ``F > 0``
      throughout: no drop).
    """
    o = c.ops
    x0, v0 = state.x_mm, state.v_mm_s
    v_ss, v, x = _motor(c, x0, v0, voltage)
    lo = o.minimum(x0, x)
    hi = o.maximum(x0, x)
    turn = v0 * v < 0.0
    if o.any(turn):
        # v passes 0 at t* in (0, n dt), where x has its extreme x0 + tau v0 + v_ss t*; v_ss has the
        # sign opposite to v0, so x0 + tau v0 bounds it (from above when closing, below when opening)
        ext = x0 + c.tau_s * v0
        lo = o.where(turn, o.minimum(lo, ext), lo)
        hi = o.where(turn, o.maximum(hi, ext), hi)
    at_rest = (v0 == 0.0) & (v_ss == 0.0)  # then x does not change at all, on either path
    ok = at_rest | ((lo > MACRO_MARGIN) & (hi < c.x_max_mm - MACRO_MARGIN))
    gone = state.dropped
    ok = ok & (gone | state.crushed | (c.stiffness * (hi - c.gap_mm) < c.crush_force_n - MACRO_MARGIN))
    if not o.all(supported):
        f_min = c.stiffness * (lo - c.gap_mm)
        load = c.mass_kg * g_abs_max + f_abs_max
        ok = ok & (gone | supported | ((state.u_m_s == 0.0) & (load < c.two_mu_s * f_min - MACRO_MARGIN)))
    force = c.stiffness * o.maximum(x - c.gap_mm, 0.0)
    if o.any(gone):
        force = o.where(gone, 0.0, force)
    nxt = PlantState(
        x_mm=x,
        v_mm_s=v,
        u_m_s=state.u_m_s,
        s_m=state.s_m,
        slip_path_mm=state.slip_path_mm,
        force_N=force,
        dropped=state.dropped,
        dropped_at_s=state.dropped_at_s,
        crushed=state.crushed,
        crushed_at_s=state.crushed_at_s,
    )
    return nxt, ok


def merge_states(ok: BoolArray, a: PlantState, b: PlantState) -> PlantState:
    """Element-wise choice between two batched states: ``a`` where ``ok``, else ``b``."""
    return PlantState(*(np.where(ok, getattr(a, f), getattr(b, f)) for f in PlantState.__slots__))


def grip_code(o: Ops, force: Any, u: Any, dropped: Any, slip_threshold_mm_s: Any, crush_warning_n: Any) -> Any:
    """The grip-state code (see the module table) on either backend.

    ``crush_warning_n`` is ``crush_warning_fraction * crush_force_n`` (N).
    """
    slipping = o.where(o.abs(u) * 1000.0 > slip_threshold_mm_s, SLIPPING, OK)
    touching = o.where(force > crush_warning_n, CRUSHING, slipping)
    return o.where((force <= 0.0) | dropped, NOT_TOUCHING, touching)


def slip_reading(o: Ops, force: Any, u: Any) -> Any:
    """An ideal slip sensor's reading on either backend: ``|u|`` in mm/s, 0 without contact."""
    return o.where(force > 0.0, o.abs(u) * 1000.0, 0.0)


def grip_state(params: GripperParams, obj: ObjectParams, state: PlantState) -> NDArray[np.int8]:
    """MDP grip state per element: 0 not_touching, 1 slipping, 2 crushing, 3 OK (see module docstring)."""
    warn = obj.crush_force_n * params.crush_warning_fraction
    code = grip_code(ARRAY, state.force_N, state.u_m_s, state.dropped, params.slip_threshold_mm_s, warn)
    return np.asarray(code, dtype=np.int8)


def true_slip_mm_s(state: PlantState) -> FloatArray:
    """What an ideal rolling-contact slip sensor reads: ``|u|`` in mm/s, 0 without contact."""
    return np.asarray(slip_reading(ARRAY, state.force_N, state.u_m_s))


def true_force_mn(state: PlantState) -> FloatArray:
    """Finger normal force in mN."""
    return state.force_N * 1000.0
