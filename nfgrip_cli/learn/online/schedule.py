"""Which setup each interaction of an on-line trial runs (the experimenter's protocol)."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import replace

from ...sim.setup import SimSetup

Schedule = Callable[[int], SimSetup]
"""interaction index -> the setup it runs"""


def with_fault_from_start(setup: SimSetup) -> SimSetup:
    """The setup with every fault active from t = 0 (a sensor that failed in an earlier interaction)."""
    return replace(setup, faults=tuple(replace(f, start_s=0.0) for f in setup.faults))


def sensor_failure_schedule(setup: SimSetup) -> Schedule:
    """Section 5.5's protocol: interaction 0 is ``setup`` (its faults from their start times); every later
    interaction starts with the sensor already failed (the faults from t = 0)."""
    failed = with_fault_from_start(setup)
    return lambda i: setup if i == 0 else failed


def with_healthy_phase(schedule: Schedule, setup: SimSetup, healthy: int) -> Schedule:
    """``healthy`` interactions of ``setup`` without its faults, then ``schedule`` from its interaction 0."""
    if healthy <= 0:
        return schedule
    well = replace(setup, faults=())
    return lambda i: well if i < healthy else schedule(i - healthy)
