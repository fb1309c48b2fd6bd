"""Demonstration data on disk: the CSV a simulated operator writes and a real gripper's log uses.

One row per control step::

    trial,t [s],slip [mm/s],force [mN],acceleration [m/s^2],voltage [V]

``trial`` and ``t`` are optional when reading (a real log may not have them); ``acceleration`` is
needed only by a rule base that reads it.  Values outside the sensors' ranges are errors naming the
line and the column; the file is never modified.
"""

from __future__ import annotations

import hashlib
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .fuzzy import FuzzyNetwork
from .plant.operator import Demonstrations
from .tabular import fmt_float, read_csv, to_csv

SIGNALS = {"slip": "mm/s", "force": "mN", "acceleration": "m/s^2", "voltage": "V"}
DEMO_HEADER = ("trial", "t [s]", "slip [mm/s]", "force [mN]", "acceleration [m/s^2]", "voltage [V]")


def demonstrations_csv(demos: Demonstrations, comment: str = "") -> str:
    rows = [
        [int(tr), fmt_float(t), fmt_float(s), fmt_float(f), fmt_float(a), fmt_float(v)]
        for tr, t, s, f, a, v in zip(
            demos.trial, demos.t_s, demos.slip_mm_s, demos.force_mn, demos.accel_m_s2, demos.voltage_v, strict=True
        )
    ]
    head = "".join(f"# {line}\n" for line in comment.splitlines()) if comment else ""
    return head + to_csv(DEMO_HEADER, rows)


@dataclass
class Dataset:
    X: np.ndarray  # (N, n_inputs), in the network's input order
    y: np.ndarray  # (N,) desired output
    sha256: str


def read_dataset(path: str | Path, net: FuzzyNetwork, voltage_limit_v: float = 5.0) -> Dataset:
    """Training pairs for ``net`` from a demonstration CSV; ranges are the network's input ranges."""
    p = Path(path)
    units = {n: SIGNALS.get(n, "") for n in (*net.input_names, net.output_name)}
    table = read_csv(p, required=(*net.input_names, net.output_name), units=units)
    cols = [table.floats(part.name, part.lo, part.hi) for part in net.inputs]
    y = table.floats(net.output_name, -voltage_limit_v, voltage_limit_v)
    digest = hashlib.sha256(p.read_bytes()).hexdigest()
    return Dataset(np.stack(cols, axis=1), y, digest)
