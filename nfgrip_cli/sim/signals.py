"""The one registry of signals: what a trace records and what the loop offers a controller.

Every recorded signal is named once here, with its unit and meaning; the simulator records them in
this order, the trace CSV takes its columns from here, plots and tables take their labels from here.

Trace signals (:class:`~nfgrip_cli.sim.trace.Trace` attributes, each ``(B, T)``; column ``k`` is the
sample at ``t_s[k]``, the voltage and arm command are those held over ``[t_s[k], t_s[k] + period)``):

====================== ======================= ====== =====================================================
attribute              CSV column              unit   meaning
====================== ======================= ====== =====================================================
slip_true_mm_s         slip_true               mm/s   true slip speed ``|u|`` of the object (0 without contact)
slip_measured_mm_s     slip_measured           mm/s   slip sensor reading
force_true_mn          force_true              mN     true finger normal force
force_measured_mn      force_measured          mN     force sensor reading
voltage_v              voltage                 V      motor voltage applied over the period (after clipping)
accel_m_s2             acceleration            m/s^2  true end-effector vertical acceleration (positive up)
accel_measured_m_s2    acceleration_measured   m/s^2  accelerometer reading
accel_desired_m_s2     acceleration_desired    m/s^2  the path planner's desired acceleration a_d
slip_position_mm       slip_position           mm     object displacement relative to the fingers (+ down)
slip_path_mm           slip_path               mm     accumulated slip distance ``sum |ds|``
finger_travel_mm       finger_travel           mm     finger closing travel (0 = fully open)
====================== ======================= ====== =====================================================

Loop signals (:data:`LOOP_SIGNALS`): what a controller may read at each sample, keyed by name, each
``(B,)``: the three sensor readings (``slip``, ``force``, ``acceleration``), the ``voltage`` applied over
the period that just ended (0 V at the start) and the ``desired_acceleration`` a_d of the arm at the
sample (what the limiter of Section 5.6.4 limits).
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class Signal:
    attr: str
    """attribute of :class:`~nfgrip_cli.sim.trace.Trace`"""
    column: str
    """name in the trace CSV (the unit follows in brackets)"""
    unit: str
    label: str
    """a short human label for plots and tables"""
    description: str


TRACE_SIGNALS: tuple[Signal, ...] = (
    Signal(
        "slip_true_mm_s", "slip_true", "mm/s", "true slip speed", "true slip speed |u| of the object (0: no contact)"
    ),
    Signal("slip_measured_mm_s", "slip_measured", "mm/s", "measured slip speed", "slip sensor reading"),
    Signal("force_true_mn", "force_true", "mN", "true grip force", "true finger normal force"),
    Signal("force_measured_mn", "force_measured", "mN", "measured force", "force sensor reading"),
    Signal("voltage_v", "voltage", "V", "applied voltage", "motor voltage applied over the period (after clipping)"),
    Signal("accel_m_s2", "acceleration", "m/s^2", "true arm acceleration", "true end-effector vertical acceleration"),
    Signal("accel_measured_m_s2", "acceleration_measured", "m/s^2", "measured acceleration", "accelerometer"),
    Signal("accel_desired_m_s2", "acceleration_desired", "m/s^2", "desired arm acceleration", "path planner's a_d"),
    Signal(
        "slip_position_mm", "slip_position", "mm", "true slip position", "object displacement rel. fingers (+ down)"
    ),
    Signal("slip_path_mm", "slip_path", "mm", "true slip distance", "accumulated slip distance sum |ds|"),
    Signal("finger_travel_mm", "finger_travel", "mm", "finger travel", "finger closing travel (0 = fully open)"),
)
SIGNALS: dict[str, Signal] = {s.attr: s for s in TRACE_SIGNALS}

LOOP_SIGNALS: dict[str, str] = {
    "slip": "mm/s",
    "force": "mN",
    "acceleration": "m/s^2",
    "voltage": "V",
    "desired_acceleration": "m/s^2",
}
"""name -> unit of every signal a controller may read"""

_UNIT_ALIASES = {"m/s²": "m/s^2", "m s^-2": "m/s^2", "m/s/s": "m/s^2", "mm s^-1": "mm/s", "volt": "V", "v": "V"}


def canonical_unit(unit: str) -> str:
    """A unit as the loop spells it (``m/s²`` -> ``m/s^2``); unknown spellings come back stripped."""
    u = unit.strip()
    return _UNIT_ALIASES.get(u, _UNIT_ALIASES.get(u.lower(), u))
