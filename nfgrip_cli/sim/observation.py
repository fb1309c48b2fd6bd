"""What the closed loop sees after a step: :class:`StepResult`, and the pure functions of (state, action,
next state) that compute it — :func:`observe` (the sensor readings), :func:`true_slip`, :func:`terminated`
(see the step contract in :mod:`nfgrip_cli.sim.rollout`) — the sensors' channels of a batch
(:func:`sensor_groups`), and the scalar backend's state conversions (:func:`array_state`, :func:`scalar_state`).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ..plant.gripper import BoolArray, FloatArray, PlantState, slip_reading
from ..plant.ops import ARRAY, Ops
from ..plant.sensors import SENSOR_NAMES, Channel, Fault, SensorParams, channel, read_channel

SIGNAL_ROW = ("slip", "force", "acceleration", "voltage", "desired_acceleration")
"""the order of :attr:`nfgrip_cli.sim.rollout.Sim.signal_row` (and of a one-plant sample's values)"""


class StepResult:
    """What the loop sees at the start of a control period (after ``reset`` or a ``step``).

    ``state``, ``grip_state`` and ``terminated`` are built on first access when the simulator runs on
    Python floats (one plant): most loops never look at them.
    """

    __slots__ = (
        "t_s",
        "_readings",
        "_signals",
        "_values",
        "accel_m_s2",
        "accel_desired_m_s2",
        "truncated",
        "reward",
        "_state",
        "_grip",
        "_raw",
        "_raw_grip",
    )

    t_s: float
    """time of this sample, s"""
    accel_m_s2: float | FloatArray
    """true end-effector acceleration at ``t_s`` (a float when every element shares it, else ``(B,)``)"""
    accel_desired_m_s2: float | FloatArray
    """the desired acceleration a_d at ``t_s`` (float or ``(B,)``)"""
    truncated: bool
    """the trial's last control period has been simulated (time is up; no further ``step``)"""
    reward: FloatArray | None
    """the reward of the step that led here (``(B,)``), or None (after ``reset``, or without a reward)"""

    def __init__(
        self,
        t_s: float,
        readings: dict[str, FloatArray] | None,
        signals: dict[str, FloatArray] | None,
        grip_state: NDArray[np.int8] | None,
        accel_m_s2: float | FloatArray,
        accel_desired_m_s2: float | FloatArray,
        state: PlantState | None,
        truncated: bool,
        reward: FloatArray | None = None,
        *,
        raw_state: PlantState | None = None,
        raw_grip: int = 0,
        values: tuple[Any, ...] | None = None,
    ):
        self.t_s = t_s
        self._readings = readings
        self._signals = signals
        self._values = values
        self.accel_m_s2 = accel_m_s2
        self.accel_desired_m_s2 = accel_desired_m_s2
        self.truncated = truncated
        self.reward = reward
        self._state = state
        self._grip = grip_state
        self._raw = raw_state
        self._raw_grip = raw_grip

    @property
    def readings(self) -> dict[str, FloatArray]:
        """measured ``slip`` (mm/s), ``force`` (mN), ``acceleration`` (m/s^2), each ``(B,)``"""
        if self._readings is None:
            self._build_signals()
        assert self._readings is not None
        return self._readings

    @property
    def signals(self) -> dict[str, FloatArray]:
        """what a controller may read: the readings plus ``voltage`` and ``desired_acceleration`` (``(B,)``)"""
        if self._signals is None:
            self._build_signals()
        assert self._signals is not None
        return self._signals

    def _build_signals(self) -> None:
        """The dictionaries of a one-plant sample from its :data:`SIGNAL_ROW` values (on first access)."""
        assert self._values is not None
        arr = np.array(self._values)
        self._readings = {"slip": arr[0:1], "force": arr[1:2], "acceleration": arr[2:3]}
        self._signals = {**self._readings, "voltage": arr[3:4], "desired_acceleration": arr[4:5]}

    @property
    def done(self) -> bool:
        """Same as :attr:`truncated`: time is up (kept for loops written against the first contract)."""
        return self.truncated

    @property
    def state(self) -> PlantState:
        """True plant state at ``t_s`` (fields ``(B,)``)."""
        if self._state is None:
            assert self._raw is not None
            self._state = array_state(self._raw)
        return self._state

    @property
    def grip_state(self) -> NDArray[np.int8]:
        """True MDP grip state per element (0 not_touching, 1 slipping, 2 crushing, 3 OK)."""
        if self._grip is None:
            self._grip = np.array([self._raw_grip], dtype=np.int8)
        return self._grip

    @property
    def terminated(self) -> BoolArray:
        """Per element: the object has been dropped or crushed (see :func:`terminated`)."""
        return terminated(self.state)


def terminated(state: PlantState) -> Any:
    """The episode is over for an element: its object was dropped or crushed (latched outcomes)."""
    return state.dropped | state.crushed


SensorGroups = tuple[tuple[NDArray[np.intp] | None, Channel], ...]
"""one sensor's channels: ``(element indices or None for all, channel with those elements' faults)``"""


def sensor_groups(
    sensors: SensorParams, fault_sets: Sequence[tuple[Fault, ...]], fault_idx: NDArray[np.intp]
) -> tuple[SensorGroups, SensorGroups, SensorGroups]:
    """The slip, force and acceleration sensors' channels: one per distinct fault list.

    ``fault_sets`` are the distinct fault lists of a batch, ``fault_idx`` each element's index into them;
    elements that share faults share a channel (a single list serves every element: indices None).
    """
    groups: list[list[tuple[NDArray[np.intp] | None, Channel]]] = [[], [], []]
    for u, faults in enumerate(fault_sets):
        idx = None if len(fault_sets) == 1 else np.nonzero(fault_idx == u)[0]
        for i, name in enumerate(SENSOR_NAMES):
            groups[i].append((idx, channel(sensors, faults, name)))
    return (tuple(groups[0]), tuple(groups[1]), tuple(groups[2]))


def observe_sensor(o: Ops, groups: SensorGroups, x: Any, t: float, noise: Sequence[Any], last: Any) -> Any:
    """One sensor's reading of the true values ``x`` at ``t`` for every element (its own faults each).

    ``noise[g]`` is group ``g``'s pre-drawn noise for this reading (rows: the channel's noise faults), or
    None when the group has none; ``last`` is the previous reading (for ``stuck`` faults).
    """
    if len(groups) == 1 and groups[0][0] is None:
        return read_channel(o, groups[0][1], x, t, noise[0], last)
    out = np.empty(np.shape(x))
    for (idx, ch), z in zip(groups, noise, strict=True):
        out[idx] = read_channel(ARRAY, ch, x[idx], t, z, None if last is None else last[idx])
    return out


def true_slip(o: Ops, mode: str, state: PlantState | None, next_state: PlantState, period_s: float) -> Any:
    """What the slip sensor measures before faults, range and resolution (mm/s).

    ``encoder``: the slip distance over the period, ``(path' - path) / period`` (0 for the first sample);
    ``instant``: ``|u|`` of the state after the step (0 without contact).
    """
    if mode == "instant":
        return slip_reading(o, next_state.force_N, next_state.u_m_s)
    if state is None:
        return o.full_like(next_state.slip_path_mm, 0.0)
    return (next_state.slip_path_mm - state.slip_path_mm) / period_s


def observe(
    o: Ops,
    sensors: tuple[SensorGroups, SensorGroups, SensorGroups],
    slip_mm_s: Any,
    next_state: PlantState,
    accel_m_s2: Any,
    t: float,
    noise: tuple[Sequence[Any], Sequence[Any], Sequence[Any]],
    last: tuple[Any, Any, Any] | None,
) -> tuple[Any, Any, Any]:
    """Sensor readings (slip mm/s, force mN, acceleration m/s^2) after a step, at ``t``.

    ``slip_mm_s`` is what the slip sensor measures (:func:`true_slip`), the force sensor reads the finger
    normal force of ``next_state``, the accelerometer the arm's acceleration ``accel_m_s2``.
    """
    prev = (None, None, None) if last is None else last
    return (
        observe_sensor(o, sensors[0], slip_mm_s, t, noise[0], prev[0]),
        observe_sensor(o, sensors[1], next_state.force_N * 1000.0, t, noise[1], prev[1]),
        observe_sensor(o, sensors[2], accel_m_s2, t, noise[2], prev[2]),
    )


def array_state(st: PlantState) -> PlantState:
    """A scalar-backend state (Python numbers) as a batch-of-one state of arrays.

    The fields are one-element views of two arrays (one of floats, one of flags): two numpy calls instead
    of ten, for a state built every step for the reward. Like every state, treat it as immutable.
    """
    f = np.array((st.x_mm, st.v_mm_s, st.u_m_s, st.s_m, st.slip_path_mm, st.force_N, st.dropped_at_s, st.crushed_at_s))
    b = np.array((st.dropped, st.crushed), dtype=bool)
    return PlantState(f[0:1], f[1:2], f[2:3], f[3:4], f[4:5], f[5:6], b[0:1], f[6:7], b[1:2], f[7:8])


def scalar_state(st: PlantState) -> PlantState:
    """A batch-of-one state of arrays as Python numbers (the scalar backend's state)."""
    return PlantState(*(getattr(st, f).item() for f in PlantState.__slots__))
