"""The hybrid against the reinforcement learner on the same budget: what its background network costs.

    python benchmarks/bench_hybrid.py                         # from the repo root: this checkout
    python benchmarks/bench_hybrid.py --against ../main       # and another checkout, in the same run
    python benchmarks/bench_hybrid.py --check                 # exit 1 when the hybrid costs more than 2x

The budget is the quick report's training job of Figure 5.12: ``training/reinforcement-eligibility.yaml``
on the sensor-failure protocol, 8 interactions of 6 s, seeds 0-3 as one batch (``--seeds``,
``--interactions`` change it). Each method runs as ``nfgrip reproduce`` runs its job
(:func:`nfgrip_cli.experiments.compare.garic_trainer` / ``hybrid_trainer`` with the trace recorder); the
hybrid's time includes recording its pre-labelled demonstrations (as its job does), shown apart too, and
the background network's own time (``train_supervised``, summed over its trainings). ``--repeat`` runs
alternate the methods; the best run of each is reported, wall and CPU (on a shared machine the CPU time
varies less). ``--against DIR`` measures the checkout ``DIR`` (e.g. today's main) in a subprocess, after
this one, with the same budget, and prints the speed-ups. Target: hybrid <= 2x reinforcement.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import os
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

from machine import machine_line

TARGET_RATIO = 2.0
HERE = Path(__file__).resolve().parents[1]


def measure(root: Path, seeds: int, interactions: int, repeat: int) -> dict[str, Any]:
    """Best wall and CPU seconds of each method (and of the hybrid's parts) with ``root``'s nfgrip_cli."""
    sys.path.insert(0, str(root))
    from nfgrip_cli.build import training_config
    from nfgrip_cli.experiments import compare as cmp
    from nfgrip_cli.learn import hybrid as hybrid_module
    from nfgrip_cli.learn.train import prelabelled_pairs
    from nfgrip_cli.specs import load_spec
    from nfgrip_cli.specs.training import with_overrides

    spent = [0.0, 0.0]  # the background network's wall and CPU seconds in the current run
    inner = hybrid_module.train_supervised

    def timed_sln(*args: Any, **kw: Any) -> Any:
        t0, c0 = time.perf_counter(), time.process_time()
        try:
            return inner(*args, **kw)
        finally:
            spent[0] += time.perf_counter() - t0
            spent[1] += time.process_time() - c0

    hybrid_module.train_supervised = timed_sln  # type: ignore[assignment]
    spec = load_spec(root / "training" / "reinforcement-eligibility.yaml", expect="training").spec

    def run(method: str, n_seeds: int, n: int) -> dict[str, float]:
        cfg, _, _ = training_config(with_overrides(spec, None, {"method": method}, {}, {"interactions": n}))
        src = cfg.source
        spent[:] = [0.0, 0.0]
        t0, c0 = time.perf_counter(), time.process_time()
        pre = [0.0, 0.0]
        if method == "hybrid":
            # as its job does: each learner's own demonstrations (seed k's), where the checkout has them
            pairs: Any = (
                [prelabelled_pairs(dataclasses.replace(cfg, seed=s)) for s in range(n_seeds)]
                if hasattr(hybrid_module, "Prelabelled")
                else prelabelled_pairs(cfg)
            )
            pre = [time.perf_counter() - t0, time.process_time() - c0]
            trainer = cmp.hybrid_trainer(cfg.garic, cfg.hybrid, pairs, src.reward)
        else:
            trainer = cmp.garic_trainer(cfg.garic, src.reward)
        schedule = src.schedule()
        rec = cmp.TraceRecorder(schedule(0).substeps * schedule(0).dt_s)
        trainer(cfg.init, schedule, n, list(range(n_seeds)), rec)
        wall, cpu = time.perf_counter() - t0, time.process_time() - c0
        parts = {"pre_wall": pre[0], "pre_cpu": pre[1], "sln_wall": spent[0], "sln_cpu": spent[1]}
        return {"wall": wall, "cpu": cpu, **parts}

    # numba compiles the kernels once per install and loads them from its cache in every later process:
    # a short run of each first (one learner and a batch), not timed
    for method in ("reinforcement", "hybrid"):
        run(method, 1, 1)
        run(method, 2, 1)
    best: dict[str, dict[str, float]] = {}
    for _ in range(repeat):
        for method in ("reinforcement", "hybrid"):
            got = run(method, seeds, interactions)
            if method not in best or got["cpu"] < best[method]["cpu"]:
                best[method] = got
    return {"root": str(root), **best}


def show(label: str, res: dict[str, Any]) -> None:
    rl, hy = res["reinforcement"], res["hybrid"]
    print(f"{label} ({res['root']}):")
    print(f"  reinforcement: {rl['wall']:6.2f} s wall, {rl['cpu']:6.2f} s CPU")
    print(
        f"  hybrid:        {hy['wall']:6.2f} s wall, {hy['cpu']:6.2f} s CPU "
        f"(pre-labelled demonstrations {hy['pre_cpu']:.2f} s CPU, background network {hy['sln_cpu']:.2f} s CPU)"
    )
    print(f"  hybrid / reinforcement: {hy['wall'] / rl['wall']:.2f}x wall, {hy['cpu'] / rl['cpu']:.2f}x CPU")


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--seeds", type=int, default=4, help="learners as one batch (seeds 0..N-1)")
    ap.add_argument("--interactions", type=int, default=8)
    ap.add_argument("--repeat", type=int, default=3, help="runs of each method; the best is reported")
    ap.add_argument("--against", type=Path, help="another checkout (e.g. main) measured the same way")
    ap.add_argument("--check", action="store_true", help=f"exit 1 when hybrid > {TARGET_RATIO:g}x reinforcement")
    ap.add_argument("--root", type=Path, help=argparse.SUPPRESS)  # the subprocess of --against
    ap.add_argument("--json", action="store_true", help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.json:
        print(json.dumps(measure(args.root or HERE, args.seeds, args.interactions, args.repeat)))
        return 0
    budget = f"{args.seeds} seed(s) as one batch, {args.interactions} interactions of the sensor-failure protocol"
    print(machine_line(), flush=True)
    print(f"{budget}; best of {args.repeat}")
    here = measure(HERE, args.seeds, args.interactions, args.repeat)
    show("this checkout", here)
    if args.against is not None:
        cmd = [sys.executable, str(Path(__file__).resolve()), "--json", "--root", str(args.against.resolve())]
        cmd += ["--seeds", str(args.seeds), "--interactions", str(args.interactions), "--repeat", str(args.repeat)]
        env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
        out = subprocess.run(cmd, capture_output=True, text=True, check=True, env=env, cwd=args.against)
        other = json.loads(out.stdout.strip().splitlines()[-1])
        show("against", other)
        for m in ("reinforcement", "hybrid"):
            a, b = other[m], here[m]
            print(f"  {m}: this checkout is {a['wall'] / b['wall']:.2f}x wall, {a['cpu'] / b['cpu']:.2f}x CPU faster")
        a, b = other["hybrid"]["sln_cpu"], here["hybrid"]["sln_cpu"]
        print(f"  the background network alone: {a / b:.2f}x CPU faster")
    ratio = here["hybrid"]["cpu"] / here["reinforcement"]["cpu"]
    ok = ratio <= TARGET_RATIO
    print(f"target: hybrid <= {TARGET_RATIO:g}x reinforcement (CPU): {ratio:.2f}x, {'PASS' if ok else 'FAIL'}")
    return 0 if ok or not args.check else 1


if __name__ == "__main__":
    raise SystemExit(main())
