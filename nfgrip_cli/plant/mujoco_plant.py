r"""The gripper on MuJoCo: a second, independent plant behind the same step contract.

The one module of nfgrip that imports ``mujoco`` (lazily, in :func:`load_mujoco`: the numeric core imports
without it). The model is ``gripper.xml`` beside this module, its numbers filled in from the scenario's
parameters by :func:`model_xml`; :class:`MujocoPlant` steps a batch of it (one ``MjData`` per element, one
``MjModel`` per distinct parameters) for :class:`nfgrip_cli.sim.rollout.Sim`, which keeps everything else
of a trial: the inputs (the arm's acceleration, limited by the controller's command; the pulses), the
sensors and their faults, the grip states, termination, the trace and the metrics.

What the model is
-----------------
* **Motor and worm drive.** Each finger's drive is a body on a prismatic joint (positive = closing) moved
  by a MuJoCo actuator with the chapter's motor in it: its activation is the voltage ``V`` (clipped to the
  limit) through the first-order lag ``tau`` (``dyntype="filterexact"``: integrated exactly), and a velocity
  servo of gain :data:`SERVO_GAIN_N_S_PER_M` drives the joint at ``Kv`` times it: ``tau dv/dt = Kv V - v``
  as in the other plant, so the controllers see the same units. The servo is so stiff that the grip's
  reaction hardly back-drives it (at 20 N, 0.2 µm/s: the worm drive). The travel ``x`` (mm) is limited to
  ``[0, gap + max_squeeze]``: a drive that reaches an end stops there (``v = 0``, the lag reset, as in
  the other plant).
* **Pads.** Each finger's pad is a sphere of radius :data:`PAD_RADIUS_M` (a rubber fingertip: one contact
  point, at the can's centre height) on a second prismatic joint relative to its drive, with a spring of
  the scenario's contact stiffness ``k_c`` (N/mm) and damping ratio :data:`PAD_DAMPING_RATIO`: the pad's
  compliance.
  Its contact with the can is MuJoCo's soft contact (``solref``/``solimp`` of :data:`SOLREF`,
  :data:`SOLIMP`; elliptic friction cones with one coefficient, the scenario's ``mu_static``: MuJoCo has
  no separate kinetic coefficient, and its friction is regularised, so the slip starts smoothly).
* **The can.** A free body: a cylinder of the scenario's mass and width (diameter), height
  :data:`CAN_HEIGHT_M`, centred between the pads, resting on its support (a weld to the carriage) until
  lift-off. The torsional friction of the contacts (:data:`TORSIONAL_FRICTION_M`) keeps it from turning
  about the line through them.
* **The arm.** The gripper hangs on a vertical slide; the plant applies to it the force that gives it the
  arm's acceleration ``a`` (m/s^2, up), its subtree's mass times ``g + a``. The carriage is heavy
  (:data:`CARRIAGE_MASS_KG`), so the can's reaction (at most about 11 N, under a 10 N pulse) changes that by
  0.011 m/s^2 at most.
* **Pulses** are external forces on the can's centre of mass (``xfrc_applied``; positive = down), the
  exact average over each physics step as for the other plant. **Gravity** 9.81 m/s^2.

What the step contract sees (:class:`~nfgrip_cli.plant.gripper.PlantState`): ``x_mm``/``v_mm_s`` the drive's travel
and speed, ``force_N`` the force the left pad's spring passes to its finger (what the chapter's force sensor, a
strain gauge bridge midway along the finger, measures: the finger's load, not the contact's instantaneous normal
force, which MuJoCo's elliptic cone makes bounce to 0 for a period in a fast slip; MuJoCo's touch sensor on the
pad, the contact normal force, says only whether the pad touches the can), while the pad grips the can: 0 before it
has touched it and once it has been without contact for :data:`DROP_AFTER_S` (the spring's stretch is then the
pad's own inertia as its finger accelerates), ``s_m`` the can's displacement down relative to the fingers since the
trial began, ``u_m_s`` its speed, ``slip_path_mm`` the sum of ``|ds|`` over control periods (what the slip encoder
counts; the slip sensor reads its increment over the period, as for the other plant). Outcomes as for the other
plant: dropped when ``|s| > finger_length`` or when the pad has been found without contact for :data:`DROP_AFTER_S`
after lift-off; crushed when the squeeze of the pad's spring exceeds ``crush_force`` (the contact normal force has
spikes of a few ms when the can is knocked into a fast slip, see :data:`DROP_AFTER_S`, that do not crush a can);
after a drop the can is parked away from the fingers and ``F`` reads 0.

Batches loop over the elements' ``MjData`` (each element its own inputs); MuJoCo is deterministic, so a
trial's numbers depend on its inputs only (the sensor noise is the simulator's, drawn from the seed), and
an element gives the same numbers in any batch and alone (one plant runs the simulator's scalar backend).
A period's physics steps go to MuJoCo in runs of steps with the same inputs (``mj_step(..., nstep=n)``);
the outcomes are checked at the end of each run (so a drop is timed to within a control period). The force
reading is the pad spring's force after the period's last step.
"""

from __future__ import annotations

import functools
import math
import string
from collections.abc import Sequence
from importlib import resources
from typing import Any

import numpy as np

from ..errors import InputError
from .gripper import GRAVITY_M_S2, GripperParams, ObjectParams, PlantState

#: the carriage's mass, kg (the arm's slide): heavy, so that the can's reaction (at most about 11 N, under a 10 N
#: pulse) changes its acceleration by 0.011 m/s^2 at most
CARRIAGE_MASS_KG = 1000.0
#: each finger drive's mass, kg, and its velocity servo's gain, N s/m: the grip's reaction F back-drives it
#: at F / gain (2e-7 m/s at 20 N: the worm drive)
DRIVE_MASS_KG = 0.2
SERVO_GAIN_N_S_PER_M = 1.0e8
#: each pad's mass, kg
PAD_MASS_KG = 0.02
#: the pad spring's damping ratio (dimensionless)
PAD_DAMPING_RATIO = 1.0
#: the pad/can contact: MuJoCo's solref (time constant s, damping ratio) and solimp (the shipped values; a setup
#: may override the contact's free parameters, :data:`CONTACT_DEFAULTS`)
SOLREF = (0.0063, 1.04)
#: the support's weld (the can on its support until lift-off): its solref time constant, s
SUPPORT_SOLREF_S = 0.005
SOLIMP = (0.95, 0.99, 0.001, 0.5, 2.0)
#: the MuJoCo plant's free parameters (its ``mujoco`` block of defaults) and their shipped values; a setup may
#: override them (``SimSetup.contact``; the calibration's search does):
#:
#: * ``friction_scale``: the contact's one friction coefficient over the scenario's ``object.mu_static``;
#: * ``pad_scale``: the pads' spring over the scenario's ``gripper.stiffness_n_per_mm``;
#: * ``solref_time_s``, ``solref_damping``: the contact's solref (time constant, s; damping ratio);
#: * ``solimp_width_m``: the solimp width, m (the penetration over which the impedance rises 0.95 -> 0.99).
#:
#: The scales keep a scenario's own friction and stiffness meaningful on both plants (a sweep over
#: ``mu_static`` sweeps MuJoCo's coefficient too) while the MuJoCo plant has a calibrated point of its own;
#: see :data:`nfgrip_cli.experiments.calibration.MUJOCO_PARAMETERS`.
#:
#:
#: The shipped values are the centre of the region where the calibration's five facts hold (``nfgrip calibrate
#: --plant mujoco``, 9 levels and the pair grids: the one-at-a-time centre, friction scale 0.95, pad scale 0.601,
#: solref 6.32 ms and damping 1.04, solimp width 1 mm, rounded); every fact holds there, constraint margin
#: +0.125, the margins along the sweeps +12 % (friction scale) to +50 %; the model's checks against hand
#: calculations and in the time step hold there too (tests/test_mujoco_plant.py).
CONTACT_DEFAULTS: dict[str, float] = {
    "friction_scale": 0.95,
    "pad_scale": 0.6,
    "solref_time_s": SOLREF[0],
    "solref_damping": SOLREF[1],
    "solimp_width_m": SOLIMP[2],
}
#: the constraint solver's tolerance and MuJoCo's no-slip iterations (they remove the soft friction's creep)
TOLERANCE = 1e-10
NOSLIP_ITERATIONS = 5
#: MuJoCo's impratio (friction against normal constraint stiffness; > 1 makes the friction cone harder)
IMPRATIO = 10.0
#: contact dimensionality (3: normal and two tangential directions; 4 adds torsional friction)
CONDIM = 4
#: torsional friction of the pad/can contact, m
TORSIONAL_FRICTION_M = 0.001
#: the can's height, m (a 330 ml drinks can is about 0.12 m)
CAN_HEIGHT_M = 0.12
#: the pads' radius, m (a rubber fingertip, a sphere: one contact point each, at the can's centre height)
PAD_RADIUS_M = 0.01
#: constraint solver iterations per step
ITERATIONS = 50
#: the pad has lost the can when the checks (at the end of each run of physics steps with the same inputs,
#: at most a control period) have found it without contact for this long, s: MuJoCo's soft contact makes a
#: pad bounce for a few ms when the can is knocked into a fast slip (its elliptic cone turns part of the
#: friction it cannot give into normal force: a sample may find no contact for a period or two)
DROP_AFTER_S = 0.05
#: the longest physics step the model runs at, s (the contact's time constant, 6.3 ms, is several steps)
MAX_DT_S = 0.001

_INSTALL = "the mujoco plant needs the mujoco package: pip install 'nfgrip[mujoco]' (or pip install mujoco)"


def load_mujoco() -> Any:
    """The ``mujoco`` module, or an :class:`InputError` saying how to install it."""
    try:
        import mujoco
    except ImportError:
        raise InputError(_INSTALL) from None
    return mujoco


def model_xml(params: dict[str, float], dt: float) -> str:
    """``gripper.xml`` filled in for one element's parameters (see :func:`element_params` and
    :func:`effective_params`: the friction and stiffness given are the model's; the contact's
    :data:`CONTACT_DEFAULTS` where ``params`` has none) and step ``dt``."""
    params = {k: v for k, v in CONTACT_DEFAULTS.items() if not k.endswith("_scale")} | params
    solref = (params["solref_time_s"], params["solref_damping"])
    solimp = (SOLIMP[0], SOLIMP[1], params["solimp_width_m"], SOLIMP[3], SOLIMP[4])
    template = resources.files(__package__).joinpath("gripper.xml").read_text()
    k_pad = params["stiffness_n_per_mm"] * 1000.0
    can_r = params["width_mm"] / 2000.0
    values: dict[str, float | str] = {
        "dt": dt,
        "gravity": GRAVITY_M_S2,
        "impratio": IMPRATIO,
        "iterations": str(ITERATIONS),
        "tolerance": TOLERANCE,
        "noslip": str(NOSLIP_ITERATIONS),
        "carriage_mass": CARRIAGE_MASS_KG,
        "pad_x": can_r + params["gap_mm"] / 1000.0 + PAD_RADIUS_M,
        "pad_k": k_pad,
        "drive_mass": DRIVE_MASS_KG,
        "x_max": (params["gap_mm"] + params["max_squeeze_mm"]) / 1000.0,
        "tau": params["tau_s"],
        "v_lim": params["voltage_limit_v"],
        "servo_gain": SERVO_GAIN_N_S_PER_M * params["kv_mm_s_per_volt"] / 1000.0,
        "servo_kv": SERVO_GAIN_N_S_PER_M,
        "pad_c": pad_damping(k_pad),
        "pad_t": PAD_RADIUS_M,
        "pad_mass": PAD_MASS_KG,
        "site_r": PAD_RADIUS_M + 0.004,
        "can_r": can_r,
        "can_h": CAN_HEIGHT_M / 2,
        "can_mass": params["mass_kg"],
        "condim": str(CONDIM),
        "mu": params["mu_static"],
        "mu_torsion": TORSIONAL_FRICTION_M,
        "solref": " ".join(map(repr, map(float, solref))),
        "solimp": " ".join(map(repr, map(float, solimp))),
        "solref_weld": f"{max(SUPPORT_SOLREF_S, 2 * dt)!r} 1.0",
    }
    text = {k: v if isinstance(v, str) else repr(float(v)) for k, v in values.items()}
    return string.Template(template).substitute(text)


def pad_damping(k_pad: float) -> float:
    """The pad spring's damping, N s/m, for stiffness ``k_pad`` (N/m): :data:`PAD_DAMPING_RATIO` of critical."""
    return 2.0 * PAD_DAMPING_RATIO * math.sqrt(k_pad * PAD_MASS_KG)


@functools.lru_cache(maxsize=64)
def _compiled(key: tuple[tuple[str, float], ...], dt: float) -> Any:
    mujoco = load_mujoco()
    return mujoco.MjModel.from_xml_string(model_xml(dict(key), dt))


PARAMS = (
    "kv_mm_s_per_volt",
    "tau_s",
    "voltage_limit_v",
    "gap_mm",
    "max_squeeze_mm",
    "stiffness_n_per_mm",
    "mass_kg",
    "mu_static",
    "width_mm",
)
"""the parameters the model is built from (the rest are the simulator's: thresholds, crush, finger length)"""


def element_params(gripper: GripperParams, obj: ObjectParams, b: int) -> dict[str, float]:
    """Element ``b``'s model parameters, :data:`PARAMS` (a parameter may be one number or a ``(B,)`` array)."""
    out = {name: _at(getattr(gripper, name), b) for name in PARAMS[:6]}
    return out | {name: _at(getattr(obj, name), b) for name in PARAMS[6:]}


def max_stiffness_n_per_mm(dt: float) -> float:
    """The stiffest pad spring the model integrates stably at physics step ``dt``, N/mm: the spring's natural
    frequency at most one radian per step (``k <= m_pad / dt^2``; 20 N/mm at 1 ms)."""
    return PAD_MASS_KG / dt**2 / 1000.0


def effective_params(p: dict[str, float], contact: Any = ()) -> dict[str, float]:
    """An element's model parameters with its contact's (``(name, value)`` pairs; the rest
    :data:`CONTACT_DEFAULTS`): the friction and the pads' spring scaled, the solref/solimp values added."""
    c = CONTACT_DEFAULTS | dict(contact)
    scale_mu, scale_k = c.pop("friction_scale"), c.pop("pad_scale")
    return p | c | {"mu_static": p["mu_static"] * scale_mu, "stiffness_n_per_mm": p["stiffness_n_per_mm"] * scale_k}


def check_contact(contact: Any) -> None:
    """``contact`` (name, value) pairs name only :data:`CONTACT_DEFAULTS` and hold usable values."""
    for name, value in contact:
        if name not in CONTACT_DEFAULTS:
            raise InputError(f"mujoco contact: unknown parameter {name!r} (one of {', '.join(CONTACT_DEFAULTS)})")
        if not (math.isfinite(value) and value > 0):
            raise InputError(f"mujoco contact: {name} must be a finite number > 0, got {value!r}")


def check_setup(dt: float, stiffness_n_per_mm: Any = 0.0) -> None:
    """The MuJoCo plant's own bounds on a trial (an :class:`InputError` otherwise): the physics step, and the
    pads' stiffness for it."""
    if dt > MAX_DT_S * (1 + 1e-9):
        raise InputError(
            f"the mujoco plant runs at physics steps of at most {MAX_DT_S:g} s (its contact's time constant is "
            f"{SOLREF[0]:g} s), got {dt:g} s"
        )
    k = float(np.max(stiffness_n_per_mm))
    if k > max_stiffness_n_per_mm(dt) * (1 + 1e-9):
        raise InputError(
            f"the mujoco plant's pads are stable up to a contact stiffness of {max_stiffness_n_per_mm(dt):g} N/mm "
            f"at physics steps of {dt:g} s (m_pad / dt^2), got {k:g} N/mm"
        )


class MujocoPlant:
    """A batch of the MuJoCo gripper (one ``MjData`` per element) behind :class:`~nfgrip_cli.sim.rollout.Sim`.

    ``gripper``/``obj`` are the batch's parameters (floats, or ``(B,)`` arrays), ``dt`` the physics step,
    ``contact`` each element's contact parameters (``(name, value)`` pairs of :data:`CONTACT_DEFAULTS`; none:
    the shipped values).
    :meth:`start` puts every element where a :class:`PlantState` says (fresh: fingers open, can on its
    support); :meth:`period` advances one control period and returns the state after it.
    """

    def __init__(
        self,
        gripper: GripperParams,
        obj: ObjectParams,
        batch: int,
        dt: float,
        contact: Sequence[tuple[tuple[str, float], ...]] | None = None,
    ):
        mujoco = load_mujoco()
        check_setup(dt, gripper.stiffness_n_per_mm)
        self._mj = mujoco
        self.batch, self.dt = batch, float(dt)
        self._models: list[Any] = []
        self._data: list[Any] = []
        self._consts: list[tuple[float, ...]] = []
        self._kv: list[float] = []
        self._views: list[tuple[Any, ...]] = []
        for b in range(batch):
            p = element_params(gripper, obj, b)
            if contact is not None:
                check_contact(contact[b])
            p = effective_params(p, contact[b] if contact is not None else ())
            check_setup(dt, p["stiffness_n_per_mm"])
            model = _compiled(tuple(sorted(p.items())), self.dt)
            self._models.append(model)
            d = mujoco.MjData(model)
            self._data.append(d)
            # the arrays a period reads and writes (views of the MjData's buffers: made once)
            can = int(model.body("can").id)
            views = (d.qpos, d.qvel, d.sensordata, d.xfrc_applied[can], d.eq_active, d.qfrc_applied, d.ctrl, d.act)
            self._views.append(views)
            sub = float(model.body_subtreemass[model.body("carriage").id])
            x_max = (p["gap_mm"] + p["max_squeeze_mm"]) / 1000.0
            length, crush = _at(gripper.finger_length_mm, b) / 1000.0, _at(obj.crush_force_n, b)
            self._consts.append((sub, length, crush, x_max, p["stiffness_n_per_mm"] * 1000.0))
            self._kv.append(p["kv_mm_s_per_volt"])
        self._lost: list[float] = [math.nan] * batch
        """each element's time of the first of the latest checks that found its pad without contact (NaN:
        the latest check found contact)"""
        self._gripped: list[bool] = [False] * batch
        """each element's pad has touched the can since the start (the strain gauge reads only a grip's load)"""
        m0 = self._models[0]
        w = mujoco.mjtWarning
        self._bad = tuple(int(x) for x in (w.mjWARN_BADQPOS, w.mjWARN_BADQVEL, w.mjWARN_BADQACC))
        self._contacts = [dict(contact[b]) if contact is not None else {} for b in range(batch)]
        self._can = int(m0.body("can").id)
        self._can_q = int(m0.joint("can").qposadr[0])
        self._can_v = int(m0.joint("can").dofadr[0])
        self._pad_q = (int(m0.joint("pad_l").qposadr[0]), int(m0.joint("pad_r").qposadr[0]))
        self._pad_j = (int(m0.joint("pad_l").id), int(m0.joint("pad_r").id))
        self._drive_q = (int(m0.joint("drive_l").qposadr[0]), int(m0.joint("drive_r").qposadr[0]))
        self._drive_v = (int(m0.joint("drive_l").dofadr[0]), int(m0.joint("drive_r").dofadr[0]))

    def start(self, state: PlantState, mask: Any = None) -> None:
        """Put the elements in ``mask`` (default all) where ``state`` says: the drives at ``x``, ``v``; the pads
        where their springs hold the force ``F`` against the can; the can ``s`` below its place between the
        fingers, moving down at ``u`` relative to them (fresh: all zero, the can on its support)."""
        mujoco = self._mj
        for b in range(self.batch) if mask is None else np.flatnonzero(mask).tolist():
            m, d = self._models[b], self._data[b]
            mujoco.mj_resetData(m, d)
            self._lost[b] = math.nan
            self._gripped[b] = bool(state.force_N[b] > 0.0)  # a grip to go on with, or fingers still to close
            x, v = float(state.x_mm[b]) / 1000.0, float(state.v_mm_s[b]) / 1000.0
            k = float(m.jnt_stiffness[self._pad_j[0]])
            for dq, dv, pq in zip(self._drive_q, self._drive_v, self._pad_q, strict=True):
                d.qpos[dq], d.qvel[dv], d.qpos[pq] = x, v, -float(state.force_N[b]) / k
            d.act[:] = v / (self._kv[b] / 1000.0)  # the motor's lag state: the speed it is at, in volts
            d.qpos[self._can_q + 2] = -float(state.s_m[b])
            d.qvel[self._can_v + 2] = -float(state.u_m_s[b])
            if state.dropped[b]:
                self._park(d)
            mujoco.mj_forward(m, d)

    def penetration_mm(self) -> list[float]:
        """Each element's deepest pad/can interpenetration now, mm (0 without contact)."""
        return [max([0.0] + [-1000.0 * float(d.contact[i].dist) for i in range(d.ncon)]) for d in self._data]

    def _diverged(self, b: int, t: float) -> InputError:
        """The error for element ``b`` whose motion MuJoCo found diverged by ``t``: a position, speed or
        acceleration NaN or beyond 1e10 (``mjWARN_BADQPOS``, ``BADQVEL``, ``BADQACC``). MuJoCo then resets the
        state to the model's start, so the trial cannot go on."""
        contact = {**CONTACT_DEFAULTS, **self._contacts[b]}
        at = ", ".join(f"{k} {v:g}" for k, v in sorted(contact.items()))
        return InputError(
            f"the mujoco plant's simulation diverged by t = {t:.3f} s (a position, speed or acceleration beyond "
            f"MuJoCo's bound; it resets the state, so the trial cannot go on), with the contact {at}: choose a "
            "longer solref time constant (a softer contact, >= 2 physics steps), a smaller pad stiffness or a "
            "shorter physics step"
        )

    def _park(self, d: Any) -> None:
        """The dropped can, out of the way: a metre below the fingers, at rest relative to them."""
        d.qpos[self._can_q : self._can_q + 7] = (0.0, 0.0, d.qpos[0] - 1.0, 1.0, 0.0, 0.0, 0.0)
        d.qvel[self._can_v : self._can_v + 6] = (0.0, 0.0, d.qvel[0], 0.0, 0.0, 0.0)

    def period(
        self,
        prev: PlantState,
        voltage: Any,
        acc: Sequence[Any],
        offset: int,
        fext: Sequence[Any],
        t: Sequence[float],
        j0: int,
        n_sub: int,
        liftoff: Any,
    ) -> PlantState:
        """The ``n_sub`` physics steps ``j0 ..`` of a control period from ``prev`` with ``voltage`` (V, ``(B,)``)
        held; ``acc[j - offset]``/``fext[j]`` are the steps' arm accelerations and pulse forces (floats shared by
        the batch, or ``(B,)`` arrays), ``t[j]`` their start times, ``liftoff`` the lift-off time(s)."""
        ts = list(t[j0 : j0 + n_sub])
        a_rows = acc[j0 - offset : j0 - offset + n_sub]
        f_rows = fext[j0 : j0 + n_sub]
        if type(prev.x_mm) is not np.ndarray:  # the scalar backend: one plant, its state in Python numbers
            acc_f = [float(x) for x in a_rows]
            f_f = [float(x) for x in f_rows]
            lift = float(liftoff)
            one = self._one(0, _fields(prev), float(voltage), acc_f, f_f, ts, lift, _runs(acc_f, f_f, ts, lift))
            x, v, u, s, path, force, drop_at, crush_at, dropped, crushed = one
            return PlantState(x, v, u, s, path, force, dropped, drop_at, crushed, crush_at)
        B = self.batch
        volts = np.broadcast_to(np.asarray(voltage, dtype=float), (B,)).tolist()
        lifts = np.broadcast_to(np.asarray(liftoff, dtype=float), (B,)).tolist()
        # the period's inputs as Python floats: one list shared by the batch, or one per element
        a_arr, f_arr = np.asarray(a_rows, dtype=float), np.asarray(f_rows, dtype=float)
        a_shared: list[float] | None = a_arr.tolist() if a_arr.ndim == 1 else None
        f_shared: list[float] | None = f_arr.tolist() if f_arr.ndim == 1 else None
        a_each = a_arr.reshape(n_sub, B).T.tolist() if a_shared is None else None
        f_each = f_arr.reshape(n_sub, B).T.tolist() if f_shared is None else None
        steady: list[bool] = []
        if a_shared is None or f_shared is None:  # the elements whose inputs hold over the period: one run each
            a2 = np.broadcast_to(a_arr.reshape(n_sub, -1), (n_sub, B))
            f2 = np.broadcast_to(f_arr.reshape(n_sub, -1), (n_sub, B))
            steady = (~((a2[1:] != a2[:-1]).any(axis=0) | (f2[1:] != f2[:-1]).any(axis=0))).tolist()
        fields = list(zip(*(getattr(prev, f).tolist() for f in _FIELDS), strict=True))
        shared_runs: dict[float, list[tuple[int, int, float, float, bool]]] = {}
        t_first, t_last = ts[0], ts[-1]
        rows = []
        for b in range(B):
            a_b = a_shared if a_shared is not None else a_each[b]  # type: ignore[index]
            f_b = f_shared if f_shared is not None else f_each[b]  # type: ignore[index]
            lift = lifts[b]
            if a_shared is not None and f_shared is not None:  # the runs depend on the element's lift-off only
                runs = shared_runs.get(lift)
                if runs is None:
                    runs = shared_runs[lift] = _runs(a_b, f_b, ts, lift)
            elif steady[b] and (t_first < lift) == (t_last < lift):  # what _runs finds for it, found faster
                runs = [(0, n_sub, a_b[0], f_b[0], t_first < lift)]
            else:
                runs = _runs(a_b, f_b, ts, lift)
            rows.append(self._one(b, fields[b], volts[b], a_b, f_b, ts, lift, runs))
        x, v, u, s, path, force, drop_at, crush_at, dropped, crushed = (list(c) for c in zip(*rows, strict=True))
        floats = np.array([x, v, u, s, path, force, drop_at, crush_at], dtype=float)
        flags = np.array([dropped, crushed], dtype=bool)
        f = floats
        return PlantState(f[0], f[1], f[2], f[3], f[4], f[5], flags[0], f[6], flags[1], f[7])

    def _one(
        self,
        b: int,
        prev: tuple[Any, ...],
        volts: float,
        acc: list[float],
        fext: list[float],
        ts: list[float],
        lift: float,
        runs: list[tuple[int, int, float, float, bool]],
    ) -> tuple[Any, ...]:
        """One element's period: ``(x, v, u, s, path, F, dropped_at, crushed_at, dropped, crushed)``.

        The period's physics steps go to MuJoCo in ``runs`` of steps with the same inputs (``mj_step(nstep=n)``;
        :func:`_runs`); the outcomes are checked at the end of each run (at most a control period). A period in
        which the drive could reach a travel limit is stepped one physics step at a time, the drives stopped at it.
        """
        mj_step = self._mj.mj_step
        m, d = self._models[b], self._data[b]
        qpos, qvel, sens, xfrc, eq, qfrc, ctrl, act = self._views[b]
        sub, length, crush, x_max, k_pad = self._consts[b]
        s0, path0, drop_at, crush_at, dropped, crushed = prev
        zq, dq, pq = self._can_q + 2, self._drive_q[0], self._pad_q[0]
        ctrl[:] = volts
        # the travel over the period lies between x0 + T min(v0, v_ss, 0) and x0 + T max(v0, v_ss, 0)
        x0, v0, v_ss, span = float(qpos[dq]), float(qvel[dq]), self._kv[b] / 1000.0 * volts, self.dt * len(acc)
        limits = x0 + span * min(v0, v_ss, 0.0) < 0.0 or x0 + span * max(v0, v_ss, 0.0) > x_max
        if limits:  # one physics step a run
            runs = [(i, i + 1, acc[i], fext[i], ts[i] < lift) for i in range(len(acc))]
        lost = self._lost[b]
        gone_after, dt = DROP_AFTER_S - 1e-9, self.dt
        for i, j, a, f, supported in runs:
            qfrc[0] = sub * (GRAVITY_M_S2 + a)
            xfrc[2] = -f
            eq[0] = supported
            if limits:
                mj_step(m, d)
                if not 0.0 <= qpos[dq] <= x_max:  # the end stop: the drive stops there (v = 0, the lag reset)
                    for q in self._drive_q:
                        qpos[q] = min(max(qpos[q], 0.0), x_max)
                    for dv in self._drive_v:
                        qvel[dv] = 0.0
                    act[:] = 0.0
            else:
                mj_step(m, d, nstep=j - i)
            t_end = ts[j - 1] + dt
            touching = not dropped and float(sens[0]) > 0.0
            if touching:
                lost = math.nan
            elif lost != lost:  # NaN: the first check without contact
                lost = t_end
            if not dropped and not supported and (t_end - lost >= gone_after or abs(qpos[0] - qpos[zq]) > length):
                dropped, drop_at = True, t_end
                self._park(d)
            if not crushed and not dropped and -k_pad * qpos[pq] > crush:
                crushed, crush_at = True, t_end
        self._lost[b] = lost
        gripped = self._gripped[b] = self._gripped[b] or lost != lost
        warn, (bq, bv, ba) = d.warning, self._bad
        if warn[bq].number or warn[bv].number or warn[ba].number:  # MuJoCo found the motion diverged and reset it
            raise self._diverged(b, ts[0] + dt * len(acc))
        # the strain gauge: the force the pad's spring passes to the finger after the period's last step, while the
        # pad grips the can (touches it, or lost it less than DROP_AFTER_S ago: the bounces of a fast slip). A pad
        # that has not touched the can, or has left it, carries no grip load: its spring's stretch is then the
        # pad's own inertia as the finger accelerates (6 mN as the fingers start to close), which a fingertip
        # lighter than the model's (its mass is set by the integration's stability) would not show
        in_grip = gripped and (lost != lost or ts[-1] + dt - lost < gone_after)
        force = max(-k_pad * float(qpos[pq]), 0.0) if in_grip and not dropped else 0.0
        if dropped:
            self._park(d)
            s, u = s0, 0.0
        else:
            s, u = float(qpos[0] - qpos[zq]), float(qvel[0] - qvel[self._can_v + 2])
        path = path0 + abs(s - s0) * 1000.0
        x, v = float(qpos[dq]) * 1000.0, float(qvel[dq]) * 1000.0
        return x, v, u, s, path, force, drop_at, crush_at, dropped, crushed


_FIELDS = ("s_m", "slip_path_mm", "dropped_at_s", "crushed_at_s", "dropped", "crushed")
"""what a period needs of an element's state (the rest is in its ``MjData``)"""


def _fields(st: PlantState) -> tuple[Any, ...]:
    """What a period needs of a scalar state, :data:`_FIELDS`, as Python numbers."""
    return tuple(getattr(st, f) for f in _FIELDS)


def _runs(
    acc: list[float], fext: list[float], ts: list[float], lift: float
) -> list[tuple[int, int, float, float, bool]]:
    """A period's physics steps in runs with the same inputs: ``(i, j, a, f, supported)`` for steps ``i .. j-1``
    (the arm's acceleration ``a``, the pulse force ``f``, the can on its support before lift-off)."""
    n = len(acc)
    if n and acc.count(acc[0]) == n and fext.count(fext[0]) == n and (ts[0] < lift) == (ts[-1] < lift):
        return [(0, n, acc[0], fext[0], ts[0] < lift)]  # the common case: the inputs hold over the period
    out = []
    i = 0
    while i < n:
        a, f, supported = acc[i], fext[i], ts[i] < lift
        j = i + 1
        while j < n and acc[j] == a and fext[j] == f and (ts[j] < lift) == supported:
            j += 1
        out.append((i, j, a, f, supported))
        i = j
    return out


def _at(x: Any, b: int) -> float:
    a = np.asarray(x, dtype=float)
    return float(a.item()) if a.size == 1 else float(a[b])


def _one(gripper: GripperParams, obj: ObjectParams, b: int) -> tuple[GripperParams, ObjectParams]:
    """Element ``b``'s parameters as one plant's."""
    import dataclasses

    g = dataclasses.replace(gripper, **{f.name: _at(getattr(gripper, f.name), b) for f in dataclasses.fields(gripper)})
    o = dataclasses.replace(obj, **{f.name: _at(getattr(obj, f.name), b) for f in dataclasses.fields(obj)})
    return g, o
