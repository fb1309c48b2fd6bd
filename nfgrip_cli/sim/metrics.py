"""Per-element figures of merit of a :class:`~nfgrip_cli.sim.trace.Trace` (every field ``(B,)``).

* ``outcome``: ``"held"``, ``"dropped"``, ``"crushed"``, ``"crushed_and_dropped"`` or ``"unsettled"``.
* ``held``: the object is neither dropped nor crushed **and the grip has settled at the end**
  (:func:`settled`, the one rule of "held" for the judged trials and the learners' interactions alike):
  over the last :data:`SETTLE_S` (0.5 s) of the run the object slides at most :data:`SETTLE_SLIP_MM`
  (0.5 mm: a mean speed of 1 mm/s, the plant's "slipping" threshold), and the true grip force, its fall
  over that window continued for :data:`SETTLE_HORIZON_S` (2 s), stays at or above the holding force
  ``m g / (2 mu_s)``. A run that ends while the object still slides or the grip is still releasing
  towards a drop is not held (``outcome`` ``"unsettled"``): the run ended first.
* ``slip_total_mm``: total slip distance ``sum |ds|`` over the trial, exact (accumulated at the physics step).
* ``phase_slip_mm``: slip distance per phase: ``"pulse_1"``, ``"pulse_2"``, ... for each pulse window
  ``[start, start + pulse_window_s)`` and ``"acceleration"`` for ``[first accel point t, last]``.
  The accumulated slip is known at the control samples, so a phase boundary is rounded *down* to the
  sample at or before it (the boundary at or after the end of the trial counts the whole trial). A window
  therefore starts up to one control period early, which never misses the onset of a pulse.
* ``peak_force_mn``/``mean_force_mn``: true grip force over the samples at or after lift-off where the
  fingers are in contact (F > 0); NaN when there are none.
* ``time_<state>_s``: samples in each grip state times the control period (the trial's periods tile
  ``[0, T * control_period)``).
* ``control_effort_vs``: ``sum |V| * control_period`` (exact for the zero-order hold), V s.
* ``path_error_m_s``: the cost of limiting the arm (Section 5.6.4), ``sum |a_d - a| * control_period``
  over the samples (m/s: the speed the arm did not gain or lose as the path planner asked);
  ``path_lag_m``: how far behind (+) or ahead of the planned path the arm ends, the double integral of
  ``a_d - a`` over the samples (m). Both 0 when nothing limits the arm.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..plant.gripper import CRUSHING, GRAVITY_M_S2, NOT_TOUCHING, OK, SLIPPING, BoolArray, FloatArray
from .setup import SimSetup
from .trace import Trace


@dataclass(frozen=True, eq=False)
class Metrics:
    """Figures of merit of ``B`` runs of one setup: every field is ``(B,)`` (see the module docstring).

    ``phase_slip_mm`` maps a phase name (``pulse_1``, ..., ``acceleration``) to its ``(B,)`` slip, and
    ``phase_windows_s`` gives each phase's ``(start, end)`` in s. Build with :func:`compute_metrics`; take
    runs out with :meth:`select` and put batches together with :func:`concat_metrics`.
    """

    outcome: NDArray[np.str_]
    held: BoolArray
    dropped: BoolArray
    dropped_at_s: FloatArray
    crushed: BoolArray
    crushed_at_s: FloatArray
    slip_total_mm: FloatArray
    phase_slip_mm: dict[str, FloatArray]
    phase_windows_s: dict[str, tuple[float, float]]
    peak_force_mn: FloatArray
    mean_force_mn: FloatArray
    time_not_touching_s: FloatArray
    time_slipping_s: FloatArray
    time_crushing_s: FloatArray
    time_ok_s: FloatArray
    control_effort_vs: FloatArray
    path_error_m_s: FloatArray
    path_lag_m: FloatArray

    def select(self, idx: ArrayLike) -> Metrics:
        """The runs ``idx`` (an index array or slice), in that order."""
        changes: dict[str, Any] = {}
        for f in dataclasses.fields(self):
            v = getattr(self, f.name)
            if f.name == "phase_windows_s":
                continue
            changes[f.name] = {k: a[idx] for k, a in v.items()} if isinstance(v, dict) else v[idx]
        return dataclasses.replace(self, **changes)


def concat_metrics(parts: Sequence[Metrics]) -> Metrics:
    """The runs of several :class:`Metrics` of the same setup, one after the other."""
    first = parts[0]
    changes: dict[str, Any] = {}
    for f in dataclasses.fields(first):
        if f.name == "phase_windows_s":
            continue
        v = getattr(first, f.name)
        if isinstance(v, dict):
            changes[f.name] = {k: np.concatenate([getattr(p, f.name)[k] for p in parts]) for k in v}
        else:
            changes[f.name] = np.concatenate([getattr(p, f.name) for p in parts])
    return dataclasses.replace(first, **changes)


SETTLE_S = 0.5
"""the end window of :func:`settled`, s: 14 motor time constants (35 ms), so a commanded release shows in
the force; shorter than the quiet tail of every shipped scenario (``standard``: 0.6 s after its last
acceleration block), so no disturbance the scenario applies falls in it"""
SETTLE_SLIP_MM = 0.5
"""most true slip in the end window, mm: a mean 1 mm/s (the plant's ``slip_threshold_mm_s``, its grip
state "slipping"); a stuck object (``|L| <= 2 mu_s F``) slips exactly 0"""
SETTLE_HORIZON_S = 2.0
"""how far ahead a falling force is continued, s: the gain-fault releases take 2-3 s from the fault to
the drop (Table 5.1 (i), 150 g: 5.5 -> 7.58 s), so a grip that would pass below the holding force
within 2 s at its present rate is on its way to a drop"""


def holding_force_mn(obj: Any) -> FloatArray:
    """The least true grip force that holds the object at rest, mN: ``m g / (2 mu_s)`` (0.1 kg: 539 mN)."""
    return np.asarray(1000.0 * GRAVITY_M_S2 * np.asarray(obj.mass_kg) / (2.0 * np.asarray(obj.mu_static)))


def settle_index(t_s: FloatArray, end_s: float) -> int:
    """The control sample the end window of :func:`settled` starts at: the last at or before
    ``end_s - SETTLE_S`` (0 for a run shorter than the window)."""
    return max(int(np.searchsorted(t_s, end_s - SETTLE_S + 1e-9, side="right")) - 1, 0)


def settled(slip_mm: ArrayLike, force_end_mn: ArrayLike, force_change_mn: ArrayLike, hold_mn: ArrayLike) -> BoolArray:
    """The grip has settled at the end: over the end window (:data:`SETTLE_S`) the object slid at most
    :data:`SETTLE_SLIP_MM` (``slip_mm``), and the true force at the end (``force_end_mn``) with its fall
    over the window (``force_change_mn``, last sample minus first) continued for :data:`SETTLE_HORIZON_S`
    stays at or above the holding force ``hold_mn`` (:func:`holding_force_mn`). A rising or steady force,
    or a dither well above the holding force (an exploring learner's), has settled; a release heading for
    a drop has not. ``held`` is this and neither dropped nor crushed."""
    fall = np.minimum(np.asarray(force_change_mn, dtype=float), 0.0)
    ahead = np.asarray(force_end_mn, dtype=float) + fall * (SETTLE_HORIZON_S / SETTLE_S)
    return np.asarray((np.asarray(slip_mm) <= SETTLE_SLIP_MM) & (ahead >= np.asarray(hold_mn)))


def _cumulative_at(trace: Trace, tau: float) -> FloatArray:
    """Accumulated slip (mm) at the last control sample at or before ``tau`` (whole trial if past the end)."""
    if tau >= trace.end_s:
        return trace.slip_total_mm
    i = int(np.searchsorted(trace.t_s, tau, side="right")) - 1
    if i < 0:
        return np.zeros(trace.batch)
    return np.asarray(trace.slip_path_mm[:, i])


def phase_slip(trace: Trace, start_s: float, end_s: float) -> FloatArray:
    """Slip distance (mm) accumulated in ``[start_s, end_s)``, boundaries rounded down to samples."""
    return np.asarray(_cumulative_at(trace, end_s) - _cumulative_at(trace, start_s))


def compute_metrics(trace: Trace, setup: SimSetup, pulse_window_s: float = 0.5) -> Metrics:
    """Figures of merit of ``trace``, a trial of ``setup`` (see the module docstring)."""
    period = setup.control_period_s
    windows: dict[str, tuple[float, float]] = {}
    for i, p in enumerate(setup.pulses, start=1):
        windows[f"pulse_{i}"] = (p.start_s, p.start_s + pulse_window_s)
    if setup.accel_points:
        windows["acceleration"] = (setup.accel_points[0][0], setup.accel_points[-1][0])
    phase = {name: phase_slip(trace, a, b) for name, (a, b) in windows.items()}

    force = trace.force_true_mn
    in_contact = (force > 0.0) & (trace.t_s >= setup.liftoff_s)[None, :]
    n = in_contact.sum(axis=1)
    peak = np.where(in_contact, force, -np.inf).max(axis=1)
    mean = np.where(in_contact, force, 0.0).sum(axis=1) / np.maximum(n, 1)
    peak = np.where(n > 0, peak, np.nan)
    mean = np.where(n > 0, mean, np.nan)

    gs = trace.grip_state

    def time_in(code: int) -> FloatArray:
        return np.asarray((gs == code).sum(axis=1) * period, dtype=float)

    gap = trace.accel_desired_m_s2 - trace.accel_m_s2  # m/s^2, 0 unless a limiter commands the arm
    dropped, crushed = trace.dropped, trace.crushed
    i0 = settle_index(trace.t_s, trace.end_s)
    calm = (
        settled(
            trace.slip_total_mm - trace.slip_path_mm[:, i0],
            force[:, -1],
            force[:, -1] - force[:, i0],
            holding_force_mn(setup.obj),
        )
        if force.shape[1]
        else np.ones(trace.batch, dtype=bool)
    )
    outcome = np.where(
        dropped & crushed,
        "crushed_and_dropped",
        np.where(dropped, "dropped", np.where(crushed, "crushed", np.where(calm, "held", "unsettled"))),
    )
    return Metrics(
        outcome=outcome,
        held=~dropped & ~crushed & calm,
        dropped=dropped,
        dropped_at_s=trace.dropped_at_s,
        crushed=crushed,
        crushed_at_s=trace.crushed_at_s,
        slip_total_mm=trace.slip_total_mm,
        phase_slip_mm=phase,
        phase_windows_s=windows,
        peak_force_mn=peak,
        mean_force_mn=mean,
        time_not_touching_s=time_in(NOT_TOUCHING),
        time_slipping_s=time_in(SLIPPING),
        time_crushing_s=time_in(CRUSHING),
        time_ok_s=time_in(OK),
        control_effort_vs=np.abs(trace.voltage_v).sum(axis=1) * period,
        path_error_m_s=np.abs(gap).sum(axis=1) * period,
        path_lag_m=(np.cumsum(gap, axis=1) * period).sum(axis=1) * period,
    )
