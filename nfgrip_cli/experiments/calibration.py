r"""Calibration: where in the plant's free parameters do the chapter's qualitative facts hold?

The chapter gives the sensors, the sampling and the disturbance pattern, but not the plant's friction,
drive gain and lag, contact stiffness, the width of its "transient" ±10 N forces or the magnitude of the
arm's accelerations. Those are *free parameters*: this module sweeps them and evaluates, at every
parameter point, a set of *constraints* — the chapter's qualitative statements, each turned into a
rule on the simulator's metrics — so that the shipped defaults can be chosen at the centre of the region
where all of them hold, and the margin to each constraint's edge can be stated.

Free parameters (:data:`PARAMETERS`)
------------------------------------
============== ======== =========== ===== ==================================================================
name           unit     range       scale maps onto
============== ======== =========== ===== ==================================================================
mu_s           --       0.45–1.2    lin   ``ObjectParams.mu_static`` (every scenario)
mu_k/mu_s      --       0.70–1.0    lin   ``ObjectParams.mu_kinetic = ratio * mu_static`` (every scenario)
kv             mm/s/V   1.5–12      log   ``GripperParams.kv_mm_s_per_volt``
tau            s        0.01–0.09   log   ``GripperParams.tau_s``
k_c            N/mm     0.2–3       log   ``GripperParams.stiffness_n_per_mm``
pulse width    s        0.001–0.01  log   width of every pulse of the standard pattern (Section 5.6)
accel          m/s^2    5–30        lin   magnitude of every acceleration block of the standard pattern
============== ======== =========== ===== ==================================================================

The last two change only the standard pattern (``standard``; the object of Section 5.6); the
Section 5.5 experiments (the cans, the manual pushes, the sensor failure) keep their own pulses.
Levels are evenly spaced on the parameter's scale (geometric for ``log``).

Constraints (:data:`CONSTRAINTS`; thresholds are choices, stated here once)
---------------------------------------------------------------------------
``cans``
    Table 5.1 (i), (ii) and (iii) each hold the 50, 125 and 210 g cans (``can-*`` scenarios: at rest
    from lift-off, then the +5, −5, +8 N knocks): held (not dropped, not crushed) in all 9 runs.
    Margin: the smallest, over the 9 runs, of the friction reserve ``2 mu_s F_mean / (m g) - 1``
    (``F_mean`` the mean true grip force in contact after lift-off) for a held run, and of
    ``-(fraction of the time after lift-off lost)`` for a dropped one.
``accel-slip``
    On the standard pattern the 2-input controller (Table 5.2) slips under the arm's acceleration
    without dropping: acceleration-phase slip ≥ 1 mm and held. Margin: the smaller of
    ``log10(slip / 1 mm)`` and the finger left, ``1 - slip_total / finger_length`` (held), or
    ``-(fraction of the time after lift-off lost)`` (dropped).
``fault-drop``
    Section 5.5: the supervised controller, Table 5.1 (i), holds the 150 g can under the manual pushes
    (``section-5.5``) and drops it after the force-sensor gain fault (``sensor-failure``, fault from
    5.5 s): held in the first, dropped at or after the fault's start in the second. Margin: the smaller
    of the normal run's friction reserve (``-(time lost)`` if dropped) and, for the faulty run, the
    fraction of the time after the fault during which the object is gone (``-(friction reserve)`` if
    still held, at most −0.001).
``pulse-symmetry``
    Section 5.6.1: on the standard pattern the +10 N and −10 N pulses induce slip "of about the same
    intensity" (Table 5.2): each pulse window slips ≥ 0.1 mm and the ratio of the two slips lies in
    [1/3, 3] ("same order": within a factor of 3). Margin: ``log10(3) - |log10(ratio)|`` (ratio of the
    slips floored at 0.01 mm), minus 1 if a pulse slips less than 0.1 mm.

``operator``
    Section 5.5's demonstrations: the cans could be gripped by an operator at the keyboard, so the
    simulated operator (:mod:`nfgrip_cli.plant.operator`, default :class:`OperatorParams` and random
    knocks) keeps at least 2/3 of its attempts on the three cans: 9 attempts (3 per can, one seeded
    stream shared by every point, so points differ only by the plant). Margin: the kept fraction
    minus 2/3. The operator is a scalar loop, not a :func:`run_grid` batch (about 0.2 s per point); it
    depends only on the plant's parameters, so the pair grids involving the pulse width or the
    acceleration reuse the sweeps' points.

A point satisfies a constraint when its boolean holds (the margin is positive exactly then, by
construction, except where a term is floored; the boolean is the definition).

Design (:func:`design`)
-----------------------
Around a centre (the shipped defaults): a one-at-a-time sweep of every parameter (``levels`` values,
the others at the centre) and a ``levels x levels`` grid for every pair of parameters (the others at
the centre), for the figure. Duplicate points are run once, and so are duplicate simulator setups (a
can does not depend on the pulse width), so the work is three :func:`~.grid.run_grid` calls,
one per scenario family: the cans (Table 5.1 x 3 cans), the standard pattern (Table 5.2), the Section
5.5 pair (Table 5.1 (i)); and the operator's trials, mapped over the same executor.

Reading the result (:func:`parameter_margins`, :func:`suggest_centre`)
----------------------------------------------------------------------
Along each one-at-a-time sweep, a constraint's *interval* is the run of passing levels that contains the
centre (the centre's own value is added to each sweep), its edges put half-way between the last
passing and the first failing level (or at the end of the range when it passes there: the region may
go further). The *parameter margin* is the distance from the
centre to the nearer edge as a fraction of the range, on the parameter's scale. The suggested centre
moves every parameter to the middle of the interval where *all* constraints hold: the largest margin
in every parameter, one parameter at a time (a coordinate-wise centre; the 2-D grids show whether
the pairs agree).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..errors import InputError
from ..plant.disturbances import Pulse
from ..plant.gripper import GRAVITY_M_S2, FloatArray, param_float
from ..sim.metrics import Metrics, concat_metrics
from ..sim.setup import Controller, SimSetup
from .grid import Executor, run_grid


@dataclass(frozen=True)
class Parameter:
    """A free parameter of the plant or of the standard pattern, and the range swept."""

    name: str
    unit: str
    low: float
    high: float
    scale: str
    """``lin`` or ``log``: levels are evenly spaced on this scale"""
    target: str
    """what it sets in a :class:`SimSetup` (see :func:`apply_point`)"""
    description: str

    def __post_init__(self) -> None:
        if self.scale not in ("lin", "log"):
            raise InputError(f"parameter {self.name}: scale must be lin or log")
        if not self.low < self.high or (self.scale == "log" and self.low <= 0):
            raise InputError(f"parameter {self.name}: need 0 < low < high on a log scale, low < high otherwise")

    def to_unit(self, value: FloatArray | float) -> FloatArray:
        """Position on the parameter's scale, 0 at ``low`` and 1 at ``high``."""
        v = np.asarray(value, dtype=float)
        if self.scale == "log":
            return np.asarray((np.log(v) - math.log(self.low)) / (math.log(self.high) - math.log(self.low)))
        return np.asarray((v - self.low) / (self.high - self.low))

    def from_unit(self, u: FloatArray | float) -> FloatArray:
        uu = np.asarray(u, dtype=float)
        if self.scale == "log":
            return np.asarray(np.exp(math.log(self.low) + uu * (math.log(self.high) - math.log(self.low))))
        return np.asarray(self.low + uu * (self.high - self.low))

    def values(self, levels: int) -> FloatArray:
        """``levels`` values from ``low`` to ``high``, evenly spaced on the scale."""
        return self.from_unit(np.linspace(0.0, 1.0, levels))


PARAMETERS: tuple[Parameter, ...] = (
    Parameter("mu_s", "", 0.45, 1.2, "lin", "object.mu_static", "static friction finger/object"),
    Parameter("mu_k/mu_s", "", 0.70, 1.0, "lin", "object.mu_ratio", "kinetic / static friction"),
    Parameter("kv", "mm/s/V", 1.5, 12.0, "log", "gripper.kv_mm_s_per_volt", "drive gain: closing speed per volt"),
    Parameter("tau", "s", 0.01, 0.09, "log", "gripper.tau_s", "motor time constant"),
    Parameter("k_c", "N/mm", 0.2, 3.0, "log", "gripper.stiffness_n_per_mm", "contact stiffness"),
    Parameter("pulse width", "s", 0.001, 0.01, "log", "pattern.pulse_width_s", "width of the ±10 N pulses"),
    Parameter("accel", "m/s^2", 5.0, 30.0, "lin", "pattern.accel_m_s2", "magnitude of the arm's accelerations"),
)


MUJOCO_PARAMETERS: tuple[Parameter, ...] = (
    Parameter("mu_mj/mu_s", "", 0.5, 1.3, "lin", "mujoco.friction_scale", "MuJoCo's friction over the scenario's mu_s"),
    Parameter("k_pad/k_c", "", 0.2, 3.0, "log", "mujoco.pad_scale", "pad compliance: spring over the scenario's k_c"),
    Parameter("solref_t", "s", 0.002, 0.02, "log", "mujoco.solref_time_s", "contact stiffness: solref time constant"),
    Parameter("solref_d", "", 0.5, 2.0, "log", "mujoco.solref_damping", "contact damping: solref damping ratio"),
    Parameter("solimp_w", "m", 0.0002, 0.005, "log", "mujoco.solimp_width_m", "solimp width: impedance's ramp"),
)
"""The MuJoCo plant's own free parameters (``calibrate --plant mujoco``), in one place: its ``mujoco`` block
of defaults, :data:`nfgrip_cli.plant.mujoco_plant.CONTACT_DEFAULTS` (the shipped values), a setup's
``SimSetup.contact`` overrides.

=========== ====== ============ ===== ==============================================================
name        unit   range        scale sets
=========== ====== ============ ===== ==============================================================
mu_mj/mu_s  --     0.5–1.3      lin   ``friction_scale``: the contact's one friction coefficient over
                                      the scenario's ``mu_static`` (0.91: 0.46–1.18)
k_pad/k_c   --     0.2–3        log   ``pad_scale``: the pads' spring over the scenario's
                                      ``stiffness_n_per_mm`` (1 N/mm: 0.2–3 N/mm)
solref_t    s      0.002–0.02   log   ``solref_time_s``: the contact's time constant (>= 2 physics steps)
solref_d    --     0.5–2        log   ``solref_damping``: the contact's damping ratio
solimp_w    m      0.0002–0.005 log   ``solimp_width_m``: the penetration over which the impedance rises
=========== ====== ============ ===== ==============================================================

The ranges are those a rubber fingertip on a can can defend: a friction coefficient from dry rubber on
lacquer to rough rubber (the nfgrip plant's range, 0.45–1.2), a pad from soft foam to hard rubber (the
nfgrip plant's contact stiffness range, and within the model's stability bound, 20 N/mm at 1 ms), a
contact time constant from MuJoCo's floor (two physics steps) to four times the 5 ms the model was built
with, a damping ratio within a factor of two of critical, an impedance ramp from 0.2 to 5 mm of
penetration. The drive (``kv``, ``tau``) and the standard pattern's pulse width and accelerations are the
chapter's gripper and inputs, not the plant's mechanics: they stay at the nfgrip plant's calibrated values.
"""


def apply_point(setup: SimSetup, params: Sequence[Parameter], point: Sequence[float], *, pattern: bool) -> SimSetup:
    """``setup`` with the parameter values ``point`` (``pattern``: it is the standard pattern)."""
    obj, grip = setup.obj, setup.gripper
    vals = dict(zip((p.target for p in params), (float(v) for v in point), strict=True))
    mu_s0 = param_float(obj.mu_static, "mu_static")
    mu_s = vals.get("object.mu_static", mu_s0)
    ratio = vals.get("object.mu_ratio", param_float(obj.mu_kinetic, "mu_kinetic") / mu_s0)
    obj = dataclasses.replace(obj, mu_static=mu_s, mu_kinetic=ratio * mu_s)
    g_changes = {k.split(".", 1)[1]: v for k, v in vals.items() if k.startswith("gripper.")}
    grip = dataclasses.replace(grip, **g_changes)
    contact = dict(setup.contact) | {k.split(".", 1)[1]: v for k, v in vals.items() if k.startswith("mujoco.")}
    pulses, accel = setup.pulses, setup.accel_points
    if pattern:
        if "pattern.pulse_width_s" in vals:
            w = vals["pattern.pulse_width_s"]
            pulses = tuple(Pulse(p.start_s, w, p.force_N) for p in pulses)
        if "pattern.accel_m_s2" in vals:
            a = vals["pattern.accel_m_s2"]
            accel = tuple((t, math.copysign(a, v) if v != 0.0 else 0.0) for t, v in accel)
    return dataclasses.replace(
        setup, obj=obj, gripper=grip, pulses=pulses, accel_points=accel, contact=tuple(contact.items())
    )


def point_of(standard: SimSetup, params: Sequence[Parameter]) -> FloatArray:
    """The parameter values of a setup of the standard pattern (the shipped point, from its files)."""
    out = []
    for p in params:
        t = p.target
        if t == "object.mu_static":
            out.append(param_float(standard.obj.mu_static))
        elif t == "object.mu_ratio":
            out.append(param_float(standard.obj.mu_kinetic) / param_float(standard.obj.mu_static))
        elif t.startswith("gripper."):
            out.append(param_float(getattr(standard.gripper, t.split(".", 1)[1])))
        elif t == "pattern.pulse_width_s":
            out.append(standard.pulses[0].width_s if standard.pulses else math.nan)
        elif t == "pattern.accel_m_s2":
            out.append(max((abs(a) for _, a in standard.accel_points), default=math.nan))
        elif t.startswith("mujoco."):
            from ..plant.mujoco_plant import CONTACT_DEFAULTS

            name = t.split(".", 1)[1]
            out.append(dict(standard.contact).get(name, CONTACT_DEFAULTS[name]))
        else:
            raise InputError(f"parameter {p.name}: unknown target {t}")
    return np.asarray(out, dtype=float)


# ----------------------------------------------------------------------------- constraints
@dataclass(frozen=True)
class Runs:
    """Per-point arrays of one (scenario, controller) family member: every field ``(P,)``."""

    held: np.ndarray
    dropped: np.ndarray
    dropped_at_s: FloatArray
    slip_total_mm: FloatArray
    phase_slip_mm: dict[str, FloatArray]
    mean_force_n: FloatArray
    mass_kg: FloatArray
    mu_s: FloatArray
    liftoff_s: float
    duration_s: float
    values: dict[str, FloatArray] = dataclasses.field(default_factory=dict)
    """other per-point numbers (the operator's kept fraction)"""


def _reserve(r: Runs) -> FloatArray:
    """Friction reserve ``2 mu_s F_mean / (m g) - 1`` (NaN force -> -1)."""
    f = np.nan_to_num(r.mean_force_n, nan=0.0)
    return np.asarray(2.0 * r.mu_s * f / (r.mass_kg * GRAVITY_M_S2) - 1.0)


def _lost(r: Runs, since: float | None = None) -> FloatArray:
    """Fraction of the time after ``since`` (lift-off) during which the object is gone (0 if held)."""
    t0 = r.liftoff_s if since is None else since
    t = np.where(r.dropped, r.dropped_at_s, r.duration_s)
    return np.asarray(np.clip((r.duration_s - t) / (r.duration_s - t0), 0.0, 1.0))


def _held_margin(r: Runs) -> FloatArray:
    return np.where(r.held, _reserve(r), -np.maximum(_lost(r), 1e-3))


@dataclass(frozen=True)
class Constraint:
    """A qualitative statement of the chapter as a rule on the runs it needs."""

    name: str
    rule: str
    """one line: the rule as the tables print it"""
    family: str
    """which runs it reads: ``cans``, ``pattern`` or ``fault``"""
    evaluate: Callable[[Mapping[tuple[str, str], Runs]], tuple[np.ndarray, FloatArray]]
    """runs keyed by (scenario, controller) -> (holds, margin), each ``(P,)``"""


TABLE_51 = ("table-5.1-supervised", "table-5.1-reinforcement", "table-5.1-hybrid")
TABLE_52 = "table-5.2"
CANS = ("can-50g", "can-125g", "can-210g")
SLIP_MIN_MM = 1.0
PULSE_MIN_MM = 0.1
RATIO_MAX = 3.0
FAULT_START_S = 5.5


def _cans(runs: Mapping[tuple[str, str], Runs]) -> tuple[np.ndarray, FloatArray]:
    rs = [runs[(c, k)] for c in CANS for k in TABLE_51]
    ok = np.logical_and.reduce([r.held for r in rs])
    margin = np.min([_held_margin(r) for r in rs], axis=0)
    return ok, margin


def _accel_slip(runs: Mapping[tuple[str, str], Runs]) -> tuple[np.ndarray, FloatArray]:
    r = runs[("standard", TABLE_52)]
    slip = r.phase_slip_mm["acceleration"]
    ok = r.held & (slip >= SLIP_MIN_MM)
    finger = 30.0
    keep = np.where(r.held, 1.0 - r.slip_total_mm / finger, -np.maximum(_lost(r), 1e-3))
    margin = np.minimum(np.log10(np.maximum(slip, 1e-3) / SLIP_MIN_MM), keep)
    return ok, np.asarray(margin)


def _fault_drop(runs: Mapping[tuple[str, str], Runs]) -> tuple[np.ndarray, FloatArray]:
    normal = runs[("section-5.5", TABLE_51[0])]
    fault = runs[("sensor-failure", TABLE_51[0])]
    dropped_after = fault.dropped & (fault.dropped_at_s >= FAULT_START_S)
    ok = normal.held & dropped_after
    m_fault = np.where(
        dropped_after, _lost(fault, FAULT_START_S), -np.maximum(np.where(fault.held, _reserve(fault), 1.0), 1e-3)
    )
    return ok, np.minimum(_held_margin(normal), m_fault)


def _pulse_symmetry(runs: Mapping[tuple[str, str], Runs]) -> tuple[np.ndarray, FloatArray]:
    r = runs[("standard", TABLE_52)]
    up, down = r.phase_slip_mm["pulse_1"], r.phase_slip_mm["pulse_2"]
    ratio = np.maximum(up, 0.01) / np.maximum(down, 0.01)
    both = (up >= PULSE_MIN_MM) & (down >= PULSE_MIN_MM)
    ok = both & (ratio >= 1.0 / RATIO_MAX) & (ratio <= RATIO_MAX)
    margin = math.log10(RATIO_MAX) - np.abs(np.log10(ratio)) - np.where(both, 0.0, 1.0)
    return ok, np.asarray(margin)


OPERATOR_ATTEMPTS = 9
OPERATOR_KEEP_MIN = 2.0 / 3.0
OPERATOR_SEED = 0


def _operator(runs: Mapping[tuple[str, str], Runs]) -> tuple[np.ndarray, FloatArray]:
    kept = runs[("cans", "operator")].values["kept_fraction"]
    return kept >= OPERATOR_KEEP_MIN - 1e-12, np.asarray(kept - OPERATOR_KEEP_MIN)


def operator_kept_fraction(cans: tuple[SimSetup, ...]) -> float:
    """Fraction of :data:`OPERATOR_ATTEMPTS` operator trials (the cans in turn) that are kept."""
    from ..plant.operator import DisturbanceParams, OperatorParams, attempt_streams, randomise_disturbances, run_trial

    seq = np.random.SeedSequence(OPERATOR_SEED)
    op, dist = OperatorParams(), DisturbanceParams()
    kept = 0
    for k in range(OPERATOR_ATTEMPTS):
        rngs = attempt_streams(seq, k, 0)  # the same per-purpose streams as data record's attempts
        setup = randomise_disturbances(cans[k % len(cans)], rngs["disturbances"], dist)
        kept += run_trial(setup, op, rngs["operator"], rngs["sensor_noise"]).outcome == "kept"
    return kept / OPERATOR_ATTEMPTS


def _operator_batch(batch: tuple[tuple[SimSetup, ...], ...]) -> list[float]:
    return [operator_kept_fraction(c) for c in batch]


CONSTRAINTS: tuple[Constraint, ...] = (
    Constraint(
        "cans", "Table 5.1 (i), (ii), (iii) hold the 50/125/210 g cans at rest and under the knocks", "cans", _cans
    ),
    Constraint(
        "accel-slip",
        f"Table 5.2 on the standard pattern: acceleration-phase slip >= {SLIP_MIN_MM:g} mm, not dropped",
        "pattern",
        _accel_slip,
    ),
    Constraint(
        "fault-drop",
        "Table 5.1 (i) holds section-5.5 and drops sensor-failure after the fault (5.5 s)",
        "fault",
        _fault_drop,
    ),
    Constraint(
        "pulse-symmetry",
        f"Table 5.2, standard: slip under +10 N / under -10 N in [1/{RATIO_MAX:g}, {RATIO_MAX:g}], "
        f"each >= {PULSE_MIN_MM:g} mm",
        "pattern",
        _pulse_symmetry,
    ),
    Constraint(
        "operator",
        f"the simulated operator keeps >= {OPERATOR_KEEP_MIN:.2g} of {OPERATOR_ATTEMPTS} attempts on the cans",
        "operator",
        _operator,
    ),
)

FAMILIES: dict[str, tuple[tuple[str, ...], tuple[str, ...]]] = {
    "cans": (CANS, TABLE_51),
    "pattern": (("standard",), (TABLE_52,)),
    "fault": (("section-5.5", "sensor-failure"), (TABLE_51[0],)),
    "operator": (CANS, ()),
}
"""family -> (scenarios, controllers) it runs"""

SCENARIOS: tuple[str, ...] = tuple(dict.fromkeys(s for sc, _ in FAMILIES.values() for s in sc))
CONTROLLERS: tuple[str, ...] = tuple(dict.fromkeys(c for _, cs in FAMILIES.values() for c in cs))
PATTERN_SCENARIOS = ("standard",)


# ----------------------------------------------------------------------------- design
@dataclass(frozen=True)
class Slice:
    """A 1-D sweep (``j is None``) or a 2-D grid through the centre: point indices into the design."""

    i: int
    j: int | None
    index: np.ndarray
    """``(levels,)`` for a sweep; ``(levels_i, levels_j)`` for a grid"""


def design(
    params: Sequence[Parameter], centre: Sequence[float] | FloatArray, levels: int, pairs: bool = True
) -> tuple[FloatArray, list[Slice]]:
    """Unique parameter points ``(P, n)`` of the one-at-a-time sweeps (+ pair grids) and the slices."""
    if levels < 3:
        raise InputError(f"levels must be >= 3, got {levels}")
    c = np.asarray(centre, dtype=float)
    rows: dict[tuple[float, ...], int] = {}
    pts: list[tuple[float, ...]] = []

    def idx(p: FloatArray) -> int:
        key = tuple(float(v) for v in p)
        if key not in rows:
            rows[key] = len(pts)
            pts.append(key)
        return rows[key]

    slices: list[Slice] = []
    vals = [p.values(levels) for p in params]
    idx(c)
    for i in range(len(params)):
        ids = []
        for v in np.unique(np.append(vals[i], c[i])):
            q = c.copy()
            q[i] = v
            ids.append(idx(q))
        slices.append(Slice(i, None, np.asarray(ids)))
    if pairs:
        for i in range(len(params)):
            for j in range(i + 1, len(params)):
                grid = np.empty((levels, levels), dtype=np.intp)
                for a, vi in enumerate(vals[i]):
                    for b, vj in enumerate(vals[j]):
                        q = c.copy()
                        q[i], q[j] = vi, vj
                        grid[a, b] = idx(q)
                slices.append(Slice(i, j, grid))
    return np.asarray(pts, dtype=float), slices


# ----------------------------------------------------------------------------- evaluation
@dataclass(frozen=True)
class Calibration:
    """Every constraint at every design point, and where the points lie."""

    params: tuple[Parameter, ...]
    constraints: tuple[Constraint, ...]
    centre: FloatArray
    levels: int
    points: FloatArray
    """``(P, n)``"""
    ok: np.ndarray
    """``(C, P)`` bool"""
    margin: FloatArray
    """``(C, P)``"""
    slices: tuple[Slice, ...]
    runs: int
    """simulator runs made"""

    def sweep(self, i: int) -> Slice:
        return next(s for s in self.slices if s.i == i and s.j is None)

    def grid(self, i: int, j: int) -> Slice:
        return next(s for s in self.slices if s.j is not None and {s.i, s.j} == {i, j})

    @property
    def centre_index(self) -> int:
        hits = np.nonzero(np.all(self.points == self.centre[None, :], axis=1))[0]
        if hits.size:
            return int(hits[0])
        raise InputError("the centre is not a design point")


def _runs_of(m: Metrics, setups: Sequence[SimSetup]) -> Runs:
    return Runs(
        held=np.asarray(m.held, dtype=bool),
        dropped=np.asarray(m.dropped, dtype=bool),
        dropped_at_s=np.asarray(m.dropped_at_s, dtype=float),
        slip_total_mm=np.asarray(m.slip_total_mm, dtype=float),
        phase_slip_mm={k: np.asarray(v, dtype=float) for k, v in m.phase_slip_mm.items()},
        mean_force_n=np.asarray(m.mean_force_mn, dtype=float) / 1000.0,
        mass_kg=np.array([param_float(s.obj.mass_kg) for s in setups]),
        mu_s=np.array([param_float(s.obj.mu_static) for s in setups]),
        liftoff_s=setups[0].liftoff_s,
        duration_s=setups[0].duration_s,
    )


def evaluate(
    points: FloatArray,
    params: Sequence[Parameter],
    scenarios: Mapping[str, SimSetup],
    controllers: Mapping[str, Controller],
    constraints: Sequence[Constraint] = CONSTRAINTS,
    *,
    executor: Executor | None = None,
    progress: Callable[[int, int], None] | None = None,
) -> tuple[np.ndarray, FloatArray, int]:
    """``(ok, margin)`` of every constraint at every point (``(C, P)`` each), and the runs made.

    One :func:`run_grid` call per family; simulator setups shared by several points run once.
    """
    missing = [s for s in SCENARIOS if s not in scenarios] + [c for c in CONTROLLERS if c not in controllers]
    if missing:
        raise InputError(f"calibration needs {', '.join(missing)}")
    P = points.shape[0]
    needed = {c.family for c in constraints}
    runs: dict[tuple[str, str], Runs] = {}
    total_runs = 0
    plan: list[tuple[str, dict[str, SimSetup], list[list[str]], tuple[str, ...], tuple[str, ...]]] = []
    for fam in FAMILIES:
        if fam not in needed or fam == "operator":
            continue
        scen_names, ctrl_names = FAMILIES[fam]
        unique: dict[SimSetup, str] = {}
        per_scen: list[list[str]] = []
        for s in scen_names:
            names = []
            for p in points:
                st = apply_point(scenarios[s], params, p, pattern=s in PATTERN_SCENARIOS)
                if st not in unique:
                    unique[st] = f"{fam}:{len(unique)}"
                names.append(unique[st])
            per_scen.append(names)
        plan.append((fam, {v: k for k, v in unique.items()}, per_scen, scen_names, ctrl_names))
        total_runs += len(unique) * len(ctrl_names)
    done_before = 0
    for _fam, setups, per_scen, scen_names, ctrl_names in plan:

        def report(n: int, base: int = done_before) -> None:
            if progress is not None:
                progress(base + n, total_runs)

        res = run_grid(setups, {c: controllers[c] for c in ctrl_names}, [0], executor=executor, progress=report)
        done_before += len(setups) * len(ctrl_names)
        for s, names in zip(scen_names, per_scen, strict=True):
            sts = [setups[n] for n in names]
            for c in ctrl_names:
                ms = [res.metrics[(n, c)] for n in dict.fromkeys(names)]
                pos = {n: k for k, n in enumerate(dict.fromkeys(names))}
                m = concat_metrics(ms).select(np.array([pos[n] for n in names], dtype=np.intp))
                runs[(s, c)] = _runs_of(m, sts)
    if "operator" in needed:
        cans = [tuple(apply_point(scenarios[c], params, p, pattern=False) for c in CANS) for p in points]
        unique_cans = list(dict.fromkeys(cans))
        size = max(1, math.ceil(len(unique_cans) / 64))
        batches = [tuple(unique_cans[i : i + size]) for i in range(0, len(unique_cans), size)]
        mapper = map if executor is None else executor.map
        fractions: dict[tuple[SimSetup, ...], float] = {}
        for batch, res_batch in zip(batches, mapper(_operator_batch, batches), strict=True):
            fractions.update(zip(batch, res_batch, strict=True))
            if progress is not None:
                done = done_before + len(fractions) * OPERATOR_ATTEMPTS
                progress(done, total_runs + len(unique_cans) * OPERATOR_ATTEMPTS)
        total_runs += len(unique_cans) * OPERATOR_ATTEMPTS
        kept = np.array([fractions[c] for c in cans])
        z = np.zeros(P)
        runs[("cans", "operator")] = Runs(
            z.astype(bool), z.astype(bool), z, z, {}, z, z, z, 0.0, 1.0, {"kept_fraction": kept}
        )
    ok = np.zeros((len(constraints), P), dtype=bool)
    margin = np.zeros((len(constraints), P))
    for k, con in enumerate(constraints):
        o, mg = con.evaluate(runs)
        ok[k], margin[k] = o, mg
    return ok, margin, total_runs


def calibrate(
    scenarios: Mapping[str, SimSetup],
    controllers: Mapping[str, Controller],
    *,
    params: Sequence[Parameter] = PARAMETERS,
    constraints: Sequence[Constraint] = CONSTRAINTS,
    centre: Sequence[float] | FloatArray | None = None,
    levels: int = 9,
    pairs: bool = True,
    executor: Executor | None = None,
    progress: Callable[[int, int], None] | None = None,
) -> Calibration:
    """Sweep ``params`` around ``centre`` (default: the standard scenario's values) and evaluate."""
    c = point_of(scenarios["standard"], params) if centre is None else np.asarray(centre, dtype=float)
    if c.shape != (len(params),) or not np.all(np.isfinite(c)):
        raise InputError("the centre needs one finite value per parameter")
    points, slices = design(params, c, levels, pairs)
    ok, margin, n = evaluate(points, params, scenarios, controllers, constraints, executor=executor, progress=progress)
    return Calibration(tuple(params), tuple(constraints), c, levels, points, ok, margin, tuple(slices), n)


# ----------------------------------------------------------------------------- reading the result
@dataclass(frozen=True)
class Interval:
    """Where a constraint (or all of them) holds along one parameter's sweep through the centre."""

    low: float
    high: float
    """edges, in the parameter's unit (half a level step past the last passing level, or the range end)"""
    open_low: bool
    open_high: bool
    """the constraint still holds at the end of the range (the region may extend further)"""
    margin: float
    """distance from the centre to the nearer edge, fraction of the range on the parameter's scale;
    negative (minus the distance to the nearest passing level) when it fails at the centre, -inf when it
    fails everywhere along the sweep"""
    levels_ok: tuple[bool, ...]


def _interval(p: Parameter, values: FloatArray, ok: np.ndarray, centre: float) -> Interval:
    u = p.to_unit(values)
    uc = float(p.to_unit(centre))
    flags = tuple(bool(x) for x in ok)
    if not ok.any():
        return Interval(math.nan, math.nan, False, False, -math.inf, flags)
    k = int(np.argmin(np.abs(u - uc)))
    inside = bool(ok[k]) and abs(u[k] - uc) < 1e-12
    if not inside:  # the run of passing levels nearest the centre
        k = int(np.nonzero(ok)[0][np.argmin(np.abs(u[ok] - uc))])
    lo = k
    while lo > 0 and ok[lo - 1]:
        lo -= 1
    hi = k
    while hi < len(ok) - 1 and ok[hi + 1]:
        hi += 1
    ulo = 0.0 if lo == 0 else float(u[lo] + u[lo - 1]) / 2
    uhi = 1.0 if hi == len(ok) - 1 else float(u[hi] + u[hi + 1]) / 2
    ulo, uhi = min(ulo, float(u[lo])), max(uhi, float(u[hi]))
    margin = min(uc - ulo, uhi - uc) if inside else -float(np.min(np.abs(u[ok] - uc)))
    return Interval(float(p.from_unit(ulo)), float(p.from_unit(uhi)), lo == 0, hi == len(ok) - 1, float(margin), flags)


def parameter_margins(cal: Calibration) -> dict[str, list[Interval]]:
    """Per constraint name (and ``all``): the :class:`Interval` along each parameter's sweep."""
    out: dict[str, list[Interval]] = {}
    rows = [(c.name, cal.ok[k]) for k, c in enumerate(cal.constraints)]
    rows.append(("all", np.logical_and.reduce(cal.ok, axis=0)))
    for name, ok in rows:
        ivs = []
        for i, p in enumerate(cal.params):
            s = cal.sweep(i)
            ivs.append(_interval(p, cal.points[s.index, i], ok[s.index], float(cal.centre[i])))
        out[name] = ivs
    return out


def suggest_centre(cal: Calibration) -> FloatArray:
    """Every parameter moved to the middle (on its scale) of the interval where all constraints hold.

    Where no level of a sweep satisfies all constraints, the level satisfying the most (ties: nearest
    the centre) is taken.
    """
    out = cal.centre.copy()
    every = np.logical_and.reduce(cal.ok, axis=0)
    count = cal.ok.sum(axis=0)
    for i, p in enumerate(cal.params):
        s = cal.sweep(i)
        vals = cal.points[s.index, i]
        iv = _interval(p, vals, every[s.index], float(cal.centre[i]))
        if math.isfinite(iv.margin):
            out[i] = float(p.from_unit((p.to_unit(iv.low) + p.to_unit(iv.high)) / 2))
        else:
            u = p.to_unit(vals)
            best = count[s.index] == count[s.index].max()
            cand = np.nonzero(best)[0]
            out[i] = float(vals[cand[np.argmin(np.abs(u[cand] - p.to_unit(cal.centre[i])))]])
    return out


def summary_rows(cal: Calibration) -> list[dict[str, Any]]:
    """One row per (constraint or ``all``, parameter): the interval and margins (for CSV / tables)."""
    margins = parameter_margins(cal)
    ci = cal.centre_index
    rows = []
    names = [c.name for c in cal.constraints] + ["all"]
    for k, name in enumerate(names):
        if name == "all":
            holds = bool(np.all(cal.ok[:, ci]))
            cm = float(np.min(cal.margin[:, ci]))
        else:
            holds = bool(cal.ok[k, ci])
            cm = float(cal.margin[k, ci])
        for i, p in enumerate(cal.params):
            iv = margins[name][i]
            rows.append(
                {
                    "constraint": name,
                    "holds_at_centre": holds,
                    "constraint_margin": cm,
                    "parameter": p.name,
                    "unit": p.unit,
                    "centre": float(cal.centre[i]),
                    "low": iv.low,
                    "high": iv.high,
                    "open_low": iv.open_low,
                    "open_high": iv.open_high,
                    "parameter_margin": iv.margin,
                    "levels_ok": iv.levels_ok,
                }
            )
    return rows
