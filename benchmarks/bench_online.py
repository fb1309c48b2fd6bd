"""On-line learning speed: GARIC over 30 simulated minutes (the chapter's budget for Tables 5.4/5.5).

    python benchmarks/bench_online.py            # from the repo root
    python benchmarks/bench_online.py --check    # exit 1 when a target is missed

Table 5.1 (i) learning on the sensor-failure protocol (6 s interactions) with the chapter's constants:
one learner (target: 30 simulated minutes in <= 10 s wall on one core, goal 3 s), and 20 learners as one
batch (the per-learner cost when `nfgrip compare` runs 20 seeds).
"""

from __future__ import annotations

import argparse
import dataclasses
import sys
import time
from pathlib import Path

if __package__ in (None, ""):
    sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from nfgrip_cli.build import network_from_spec, setup_from_scenario  # noqa: E402
from nfgrip_cli.learn.garic import GaricParams, sensor_failure_schedule, train_garic  # noqa: E402
from nfgrip_cli.resources import resolve  # noqa: E402
from nfgrip_cli.specs import load_spec  # noqa: E402

TARGET_S = 10.0


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--minutes", type=float, default=30.0)
    ap.add_argument("--check", action="store_true")
    args = ap.parse_args()
    net = network_from_spec(load_spec(resolve("table-5.1-supervised", "rulebases")).spec)
    setup = setup_from_scenario(load_spec(resolve("sensor-failure", "scenarios")).spec)
    setup = dataclasses.replace(setup, duration_s=6.0)
    n = round(args.minutes * 60 / 6.0)
    rows = []
    for learners in (1, 20):
        t0 = time.perf_counter()
        train_garic(net, sensor_failure_schedule(setup), n, GaricParams(), list(range(learners)))
        wall = time.perf_counter() - t0
        rows.append((learners, wall))
        print(f"  {learners:>2} learner(s), {args.minutes:g} simulated minutes each ({n} interactions): "
              f"{wall:6.2f} s wall, {wall / learners:6.2f} s per learner")
    ok = rows[0][1] <= TARGET_S * args.minutes / 30.0
    print(f"target: one learner, 30 simulated minutes <= {TARGET_S:g} s: {'PASS' if ok else 'FAIL'}")
    return 0 if ok or not args.check else 1


if __name__ == "__main__":
    raise SystemExit(main())
