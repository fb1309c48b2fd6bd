"""On-line learning speed: GARIC over 30 simulated minutes (the chapter's budget for Tables 5.4/5.5).

    python benchmarks/bench_online.py                        # from the repo root
    python benchmarks/bench_online.py --check                # exit 1 when a target is missed
    python benchmarks/bench_online.py --rows flat --learners 1 --minutes 5   # one part, shorter

Rows: ``flat``, Table 5.1 (i) learning on the sensor-failure protocol (6 s interactions) with the chapter's
constants; ``hierarchy``, the hierarchy of Tables 5.4/5.5 on the standard pattern with
training/hierarchy-standard.yaml (10.5 s interactions, the eligibility actor; Section 5.6's runs). Each with
one learner (target: 30 simulated minutes in <= 10 s wall on one core, goal 3 s) and 20 learners as one
batch (the per-learner cost when `nfgrip compare` or a report runs 20 seeds). The CPU time is printed too:
on a shared machine it varies less than the wall time. One learner runs its actor on the compiled kernels
of nfgrip_cli/learn/kernels.py (NFGRIP_NO_JIT=1: on numpy, the same numbers, about 2-4x slower).
"""

from __future__ import annotations

import argparse
import dataclasses
import math
import sys
import time
from pathlib import Path

if __package__ in (None, ""):
    sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from machine import machine_line  # noqa: E402

from nfgrip_cli.build import network_from_spec, setup_from_scenario, training_config  # noqa: E402
from nfgrip_cli.learn.garic import train_garic  # noqa: E402
from nfgrip_cli.learn.online.params import GaricParams  # noqa: E402
from nfgrip_cli.learn.online.schedule import sensor_failure_schedule  # noqa: E402
from nfgrip_cli.resources import resolve  # noqa: E402
from nfgrip_cli.specs import load_spec  # noqa: E402
from nfgrip_cli.specs.training import with_overrides  # noqa: E402

TARGET_S = 10.0
ROOT = Path(__file__).resolve().parents[1]


def flat(minutes: float):  # type: ignore[no-untyped-def]
    """(model, schedule, interactions, params) of the flat row."""
    net = network_from_spec(load_spec(resolve("table-5.1-supervised", "rulebases")).spec)
    setup = setup_from_scenario(load_spec(resolve("sensor-failure", "scenarios")).spec)
    setup = dataclasses.replace(setup, duration_s=6.0)
    return net, sensor_failure_schedule(setup), round(minutes * 60 / 6.0), GaricParams()


def hierarchy(minutes: float):  # type: ignore[no-untyped-def]
    """(model, schedule, interactions, params) of the hierarchy row (hierarchy-standard.yaml)."""
    spec = load_spec(ROOT / "training" / "hierarchy-standard.yaml", expect="training").spec
    n = max(1, math.ceil(minutes * 60 / spec.reinforcement.interaction_s - 1e-9))
    cfg, _, _ = training_config(with_overrides(spec, None, {}, {}, {"interactions": n}))
    setup = cfg.source.setup
    return cfg.init, (lambda i: setup), n, cfg.garic


ROWS = {"flat": flat, "hierarchy": hierarchy}


def main() -> int:
    print(machine_line(), flush=True)
    ap = argparse.ArgumentParser()
    ap.add_argument("--minutes", type=float, default=30.0)
    ap.add_argument("--rows", nargs="+", choices=list(ROWS), default=list(ROWS))
    ap.add_argument("--learners", nargs="+", type=int, default=[1, 20])
    ap.add_argument("--check", action="store_true")
    args = ap.parse_args()
    ok = True
    for row in args.rows:
        model, schedule, n, params = ROWS[row](args.minutes)
        # one interaction first: numba compiles the one-learner kernels once per install (about 4 s) and
        # loads them from its cache in every later process (about 0.3 s, with numba's import): not timed
        t0 = time.perf_counter()
        train_garic(model, schedule, 1, params, [0])
        print(f"  {row:>9}: warm-up (one interaction, kernels compiled or loaded): {time.perf_counter() - t0:.2f} s")
        for learners in args.learners:
            t0, c0 = time.perf_counter(), time.process_time()
            train_garic(model, schedule, n, params, list(range(learners)))
            wall, cpu = time.perf_counter() - t0, time.process_time() - c0
            print(
                f"  {row:>9}: {learners:>2} learner(s), {args.minutes:g} simulated minutes each ({n} interactions): "
                f"{wall:6.2f} s wall ({cpu:6.2f} s CPU), {wall / learners:6.2f} s per learner",
                flush=True,
            )
            if learners == 1:
                ok = ok and wall <= TARGET_S * args.minutes / 30.0
    print(f"target: one learner, 30 simulated minutes <= {TARGET_S:g} s: {'PASS' if ok else 'FAIL'}")
    return 0 if ok or not args.check else 1


if __name__ == "__main__":
    raise SystemExit(main())
