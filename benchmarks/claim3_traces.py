"""Claim 3's differing condition on both plants, from a two-plant run's cache: the hybrid's held fraction
per interaction (its healthy phases too) and, in the interaction with the fault and the one after, the
force reading before the fault, the share of seeds that fail and the median time of the first failure.

    nfgrip reproduce --plant nfgrip --plant mujoco --out DIR
    python benchmarks/claim3_traces.py DIR [--healthy 0 30]

The numbers of docs/mujoco.md's "The one condition that differs". Every entry is read through the cache's
checks (its key, arrays, shapes and bounds); a training not in the cache is an error.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

if __package__ in (None, ""):
    sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import numpy as np  # noqa: E402
from machine import machine_line  # noqa: E402

from nfgrip_cli.repro.cache import load_cached  # noqa: E402
from nfgrip_cli.repro.plan import build_plan, experiment_files  # noqa: E402
from nfgrip_cli.specs import load_spec  # noqa: E402


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("dir", type=Path)
    ap.add_argument("--healthy", type=int, nargs="+", default=[0, 30])
    a = ap.parse_args()
    print(machine_line(), flush=True)
    lo = [load_spec(f, expect="experiment") for f in experiment_files(["figure-5.12"])]
    for plant in ("nfgrip", "mujoco"):
        plan = build_plan(lo, quick=False, plant=plant)
        run = plan.experiments[0].runs["hybrid"]
        for n in a.healthy:
            key = run.variants[n]
            got = load_cached(a.dir / "cache", key, plan.train[key])
            if got is None:
                print(f"error: {a.dir / 'cache'}: the {plant} hybrid after {n} healthy interactions is not there")
                return 2
            arr = got[0]
            held = np.round(arr["held"].mean(axis=1), 2).tolist()
            print(f"{plant} hybrid, {n} healthy: held per interaction {held}")
            for i in (0, 1):
                t, f, fl = arr[f"trace{i}_t_s"], arr[f"trace{i}_force_mn"], arr[f"trace{i}_failed"]
                before = (t > 5.0) & (t < 5.5)
                first = [float(t[np.argmax(r > 0)]) for r in fl if r.any()]
                print(
                    f"  interaction {n + i + 1} (fault's + {i}): force reading 5.0-5.5 s, median "
                    f"{np.median(f[:, before].mean(axis=1)):.0f} mN; failed {fl.any(axis=1).mean():.2f}; "
                    f"median first failure {np.median(first) if first else float('nan'):.2f} s"
                )
    return 0


if __name__ == "__main__":
    sys.exit(main())
