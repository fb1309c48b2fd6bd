"""A recorded closed-loop trial: :class:`Trace` (what :func:`nfgrip_cli.sim.rollout.rollout` returns)."""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..plant.gripper import BoolArray, FloatArray


@dataclass(frozen=True, eq=False)
class Trace:
    """A recorded trial: ``t_s`` has shape ``(T,)`` (control samples), signals ``(B, T)``, outcomes ``(B,)``.

    Column ``k`` holds the plant and sensors at ``t_s[k]`` and the voltage held over
    ``[t_s[k], t_s[k] + control_period_s)``. The signals are those of
    :data:`~nfgrip_cli.sim.signals.TRACE_SIGNALS` (names, units, meanings).
    """

    t_s: FloatArray
    slip_true_mm_s: FloatArray
    slip_measured_mm_s: FloatArray
    force_true_mn: FloatArray
    force_measured_mn: FloatArray
    voltage_v: FloatArray
    accel_m_s2: FloatArray
    accel_measured_m_s2: FloatArray
    accel_desired_m_s2: FloatArray
    grip_state: NDArray[np.int8]
    slip_position_mm: FloatArray
    """object displacement relative to the fingers, mm, positive down"""
    slip_path_mm: FloatArray
    """accumulated slip distance ``sum |ds|`` up to ``t_s[k]``, mm"""
    finger_travel_mm: FloatArray
    # outcomes at the end of the trial (t = T * control period)
    end_s: float
    slip_total_mm: FloatArray
    dropped: BoolArray
    dropped_at_s: FloatArray
    crushed: BoolArray
    crushed_at_s: FloatArray

    @property
    def batch(self) -> int:
        return int(self.voltage_v.shape[0])

    def select(self, idx: ArrayLike) -> Trace:
        """The trace of the elements ``idx`` (an index array or slice), in that order."""
        changes = {
            f.name: getattr(self, f.name)[idx] for f in dataclasses.fields(self) if f.name not in ("t_s", "end_s")
        }
        return dataclasses.replace(self, **changes)
