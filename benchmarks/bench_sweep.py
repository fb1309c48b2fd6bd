"""Sweep speed: a 1,000-run grid through ``nfgrip sweep``'s path (plan, run_grid, CSV), end to end.

    python benchmarks/bench_sweep.py            # from the repo root
    python benchmarks/bench_sweep.py --check    # exit 1 when the target is missed
    python benchmarks/bench_sweep.py --ray      # also on a local Ray instance (pip install 'nfgrip[ray]')

The grid: the shipped ``sweeps/friction-mass.yaml`` (Table 5.1 (i) and Table 5.2 on the standard
pattern, 10.5 s each) with 10 kinetic-friction values x 10 masses x 2 controllers x 5 seeds = 1,000
runs, and a force-sensor noise fault (5 mN) added to the scenario so that the seeds matter. Rows: the
plan (validating and building 100 setups), the grid in process, on a local process pool of ``--jobs``
workers (default: all cores), and (``--ray``) on Ray, each with the CSV rendered; target: the pool
under 60 s on 2 cores. The Ray row counts ``ray.init()`` separately. Every executor's CSV is
checked to be byte-identical to the in-process one.
"""

from __future__ import annotations

import argparse
import dataclasses
import os
import platform
import sys
import time
from pathlib import Path

if __package__ in (None, ""):  # run as a script: make the repo's package importable without installing
    sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from machine import machine_line  # noqa: E402

from nfgrip_cli.build import sweep_plan  # noqa: E402
from nfgrip_cli.experiments.grid import local_pool  # noqa: E402
from nfgrip_cli.experiments.sweep import SweepPlan, balanced_chunk, combo_label, run_sweep  # noqa: E402
from nfgrip_cli.plant.sensors import Fault  # noqa: E402
from nfgrip_cli.report.sweep import sweep_csv  # noqa: E402
from nfgrip_cli.resources import resolve  # noqa: E402
from nfgrip_cli.specs import load_spec  # noqa: E402

TARGET_S = 60.0


def grid_plan(n_mu: int = 10, n_mass: int = 10, seeds: int = 5) -> SweepPlan:
    """The shipped friction x mass sweep, widened to ``n_mu x n_mass`` values, with sensor noise."""
    loaded = load_spec(resolve("friction-mass", "sweeps"), expect="sweep")
    spec = loaded.spec.model_copy(
        update={
            "parameters": [
                loaded.spec.parameters[0].model_copy(
                    update={"values": [round(0.40 + 0.2 * i / (n_mu - 1), 6) for i in range(n_mu)]}
                ),
                loaded.spec.parameters[1].model_copy(
                    update={"values": [round(0.05 + 0.1 * i / (n_mass - 1), 6) for i in range(n_mass)]}
                ),
            ],
            "seeds": seeds,
        }
    )
    plan, _ = sweep_plan(dataclasses.replace(loaded, spec=spec))
    noise = Fault("force", "noise", 5.0, 0.0, float("inf"))
    setups = {k: dataclasses.replace(s, faults=(*s.faults, noise)) for k, s in plan.setups.items()}
    assert list(setups) == [combo_label(plan.parameters, c) for c in plan.combos]
    return dataclasses.replace(plan, setups=setups)


def main() -> int:
    print(machine_line(), flush=True)
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--jobs", type=int, default=None, help="pool workers (default: all cores)")
    ap.add_argument("--ray", action="store_true", help="also run on a local Ray instance")
    ap.add_argument("--check", action="store_true", help="exit 1 when the target is missed")
    args = ap.parse_args()
    jobs = args.jobs or os.cpu_count() or 1
    print(f"python {platform.python_version()}, {os.cpu_count()} cores, pool of {jobs}")

    t = time.perf_counter()
    plan = grid_plan()
    print(f"plan: {len(plan.combos)} setups, {plan.n_runs} runs: {time.perf_counter() - t:.2f} s")

    t = time.perf_counter()
    ref = sweep_csv(run_sweep(plan))
    print(f"in process: {time.perf_counter() - t:.1f} s")

    t = time.perf_counter()
    with local_pool(jobs) as pool:
        got = sweep_csv(run_sweep(plan, executor=pool, chunk=balanced_chunk(plan.n_runs, jobs)))
    pool_s = time.perf_counter() - t
    ok = pool_s < TARGET_S
    print(f"local pool ({jobs} workers): {pool_s:.1f} s (target < {TARGET_S:.0f} s: {'ok' if ok else 'MISSED'})")
    assert got == ref, "the pool's CSV differs from the in-process one"

    if args.ray:
        from nfgrip_cli.experiments.executors import RayExecutor

        t = time.perf_counter()
        ex = RayExecutor(jobs=jobs)
        init_s = time.perf_counter() - t
        try:
            t = time.perf_counter()
            got = sweep_csv(run_sweep(plan, executor=ex, chunk=balanced_chunk(plan.n_runs, jobs)))
            print(f"ray ({jobs} CPUs): ray.init {init_s:.1f} s, grid {time.perf_counter() - t:.1f} s")
        finally:
            ex.shutdown()
        assert got == ref, "Ray's CSV differs from the in-process one"
    print(f"CSV: {len(ref.splitlines()) - 1} rows, identical on every executor")
    return 0 if ok or not args.check else 1


if __name__ == "__main__":
    sys.exit(main())
