"""The world: dynamics (:mod:`.gripper`), sensors (:mod:`.sensors`), disturbances (:mod:`.disturbances`).

Pure numpy, batched over a leading axis; see the docstring of :mod:`nfgrip_cli.plant.gripper` for the
equations and the table of signals. The simulated keyboard operator who records the demonstrations
(:mod:`.operator`) is part of the world too, not a learner; it drives the closed loop of
:mod:`nfgrip_cli.sim.rollout`, so it is imported from its module, not from here.
"""

from .disturbances import Pulse, accel_at, accel_blocks, pulse_force_avg, pulse_force_interval
from .gripper import (
    CRUSHING,
    GRAVITY_M_S2,
    GRIP_STATE_NAMES,
    NOT_TOUCHING,
    OK,
    SLIPPING,
    GripperParams,
    ObjectParams,
    PlantState,
    grip_state,
    initial_state,
    step,
    true_force_mn,
    true_slip_mm_s,
)
from .sensors import FAULT_KINDS, SENSOR_NAMES, Fault, SensorParams, measure, quantise

__all__ = [
    "CRUSHING",
    "FAULT_KINDS",
    "GRAVITY_M_S2",
    "GRIP_STATE_NAMES",
    "NOT_TOUCHING",
    "OK",
    "SENSOR_NAMES",
    "SLIPPING",
    "Fault",
    "GripperParams",
    "ObjectParams",
    "PlantState",
    "Pulse",
    "SensorParams",
    "accel_at",
    "accel_blocks",
    "grip_state",
    "initial_state",
    "measure",
    "pulse_force_avg",
    "pulse_force_interval",
    "quantise",
    "step",
    "true_force_mn",
    "true_slip_mm_s",
]
