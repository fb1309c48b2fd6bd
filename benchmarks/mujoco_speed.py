"""The MuJoCo plant's speed: one GARIC learner's 30 simulated minutes on it (target: within 60 s on 2 cores).

    python benchmarks/mujoco_speed.py                 # from the repo root (needs pip install 'nfgrip[mujoco]')
    python benchmarks/mujoco_speed.py --check         # exit 1 when the target is missed
    python benchmarks/mujoco_speed.py --minutes 2     # shorter

The row of ``bench_online.py``'s ``flat``: Table 5.1 (i) learning on the sensor-failure protocol (6 s
interactions) with the chapter's constants, here with the scenario's ``plant: mujoco``. The plant takes
every physics step (1 ms) through MuJoCo, one ``MjData`` per learner; the wall and CPU times are printed,
and the same row on the nfgrip plant for comparison.
"""

from __future__ import annotations

import argparse
import dataclasses
import os
import sys
import time
from pathlib import Path

import numpy as np

if __package__ in (None, ""):
    sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from machine import machine_line  # noqa: E402

from nfgrip_cli.build import network_from_spec, setup_from_scenario  # noqa: E402
from nfgrip_cli.learn.garic import train_garic  # noqa: E402
from nfgrip_cli.learn.online.params import GaricParams  # noqa: E402
from nfgrip_cli.learn.online.schedule import sensor_failure_schedule  # noqa: E402
from nfgrip_cli.resources import resolve  # noqa: E402
from nfgrip_cli.specs import load_spec  # noqa: E402

TARGET_S = 60.0


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--minutes", type=float, default=30.0)
    ap.add_argument("--check", action="store_true")
    args = ap.parse_args()
    print(machine_line())
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
    print(f"  load average at the start: {load:.2f} on {os.cpu_count()} cores (the CPU time is what the run cost)")
    net = network_from_spec(load_spec(resolve("table-5.1-supervised", "rulebases")).spec)
    base = dataclasses.replace(
        setup_from_scenario(load_spec(resolve("sensor-failure", "scenarios")).spec), duration_s=6.0
    )
    n = round(args.minutes * 60 / 6.0)
    wall_mj = cpu_mj = 0.0
    for plant in ("mujoco", "nfgrip"):
        setup = dataclasses.replace(base, plant=plant)
        schedule = sensor_failure_schedule(setup)
        train_garic(net, schedule, 1, GaricParams(), [0])  # warm-up: kernels compiled or loaded, model built
        t0, c0 = time.perf_counter(), time.process_time()
        result = train_garic(net, schedule, n, GaricParams(), [0])
        wall, cpu = time.perf_counter() - t0, time.process_time() - c0
        held = sum(bool(np.asarray(log.held).reshape(-1)[0]) for log in result.logs)
        print(
            f"  {plant:>6}: 1 learner, {args.minutes:g} simulated minutes ({n} interactions of 6 s): "
            f"{wall:.1f} s wall, {cpu:.1f} s CPU; interactions held: {held} of {n}"
        )
        if plant == "mujoco":
            wall_mj, cpu_mj = wall, cpu
    ok = cpu_mj <= TARGET_S * args.minutes / 30.0
    print(
        f"  target: {TARGET_S:g} s for 30 minutes on the mujoco plant, judged on CPU time ({cpu_mj:.1f} s; "
        f"wall {wall_mj:.1f} s on a shared machine): {'met' if ok else 'MISSED'}"
    )
    return 0 if ok or not args.check else 1


if __name__ == "__main__":
    raise SystemExit(main())
