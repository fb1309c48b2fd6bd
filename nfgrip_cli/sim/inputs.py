"""A trial's time grid and its per-physics-step inputs, precomputed once (:func:`trial_inputs`).

The plant runs at ``dt_s``; physics step ``j`` covers ``[t[j], t[j+1]]`` exactly (the grid tiles the
trial). Its inputs are the exact average pulse force over the step and the desired acceleration at the
step's midpoint; the control samples are every ``n_sub``-th grid time. Elements of a batch that share a
pulse train or an acceleration profile share one precomputed copy (see :mod:`nfgrip_cli.sim.rollout`).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ..plant.disturbances import accel_at, pulse_force_interval
from ..plant.gripper import GRAVITY_M_S2, FloatArray
from .setup import SimSetup


def unique(keys: Sequence[Any]) -> tuple[list[Any], NDArray[np.intp]]:
    """The distinct keys in first-seen order and each element's index into them."""
    index: dict[Any, int] = {}
    inv = np.array([index.setdefault(k, len(index)) for k in keys], dtype=np.intp)
    return list(index), inv


def _per_element(columns: list[FloatArray], inv: NDArray[np.intp]) -> FloatArray:
    """Per-unique columns (each ``(n,)``) as an ``(n, B)`` array of the elements' values."""
    return np.ascontiguousarray(np.stack(columns, axis=1)[:, inv])


@dataclass(frozen=True, eq=False)
class TrialInputs:
    """The time grid and the inputs of every physics step and control period of a trial.

    The per-step and per-period inputs are lists of Python floats when every element shares them
    (``shared_pulses`` / ``shared_profile``), else ``(n, B)`` arrays.
    """

    t: list[float]
    """the physics grid, ``n_steps * n_sub + 1`` times, s"""
    t_sample: list[float]
    """the control sample times (every ``n_sub``-th grid time), s"""
    last_starts: NDArray[np.floating[Any]]
    """the start of each control period's last physics step, s"""
    shared_pulses: bool
    shared_profile: bool
    fext: Any
    """the average pulse force over each physics step, N"""
    f_max: Any
    """each control period's largest ``|pulse force|``, N"""
    accel: Any
    """the desired arm acceleration of each physics step (at its midpoint), m/s^2"""
    g_max: Any
    """each control period's largest ``|g + a|``, m/s^2"""
    a_sample: Any
    """the desired arm acceleration at each control sample, m/s^2"""


def trial_inputs(setups: Sequence[SimSetup], n_steps: int, n_sub: int, dt: float) -> TrialInputs:
    """The :class:`TrialInputs` of ``n_steps`` control periods of ``n_sub`` physics steps of ``dt`` s."""
    n_phys = n_steps * n_sub
    t0 = np.arange(n_phys + 1) * dt
    mid = t0[:-1] + 0.5 * dt
    pulses, inv_p = unique([s.pulses for s in setups])
    profiles, inv_a = unique([s.accel_points for s in setups])
    fext_u = [pulse_force_interval(p, t0[:-1], t0[1:]) for p in pulses]
    acc_u = [accel_at(pts, mid) for pts in profiles]
    samp_u = [accel_at(pts, t0[::n_sub]) for pts in profiles]
    gmax_u = [np.abs(GRAVITY_M_S2 + a).reshape(n_steps, n_sub).max(axis=1) for a in acc_u]
    fmax_u = [np.abs(f).reshape(n_steps, n_sub).max(axis=1) for f in fext_u]
    shared_p, shared_a = len(pulses) == 1, len(profiles) == 1
    return TrialInputs(
        t=t0.tolist(),
        t_sample=t0[::n_sub].tolist(),
        last_starts=t0[n_sub - 1 : n_phys : n_sub],
        shared_pulses=shared_p,
        shared_profile=shared_a,
        fext=fext_u[0].tolist() if shared_p else _per_element(fext_u, inv_p),
        f_max=fmax_u[0].tolist() if shared_p else _per_element(fmax_u, inv_p),
        accel=acc_u[0].tolist() if shared_a else _per_element(acc_u, inv_a),
        g_max=gmax_u[0].tolist() if shared_a else _per_element(gmax_u, inv_a),
        a_sample=samp_u[0].tolist() if shared_a else _per_element(samp_u, inv_a),
    )
