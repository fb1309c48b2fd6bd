"""The full ``nfgrip reproduce --plant mujoco``'s time, extrapolated from samples of its own jobs.

    python benchmarks/mujoco_report_time.py                  # from the repo root (about 2 minutes)
    python benchmarks/mujoco_report_time.py --reproduce      # without timing a quick reproduce
    python benchmarks/mujoco_report_time.py --compare OLD    # the same on the code in OLD (another checkout,
                                                             # e.g. git archive <commit> | tar -x -C OLD),
                                                             # interleaved with this one: the ratios

What it does:

1. Counts the full and the quick plans (every experiment, ``--plant mujoco``): the simulated seconds of
   each kind of work, training (learner-seconds: learners x interactions x interaction length) and
   judging (trial-seconds: controllers x conditions x trial length).
2. Times samples of the full plan's own jobs, with the full plan's batches (20 learners, judging chunks of
   256): figure-5.16's feedback training (GARIC on the 10.5 s standard pattern) and figure-5.11's GARIC on
   the 6 s sensor-failure protocol, each cut to a few interactions, and figure-5.16's judging cut to one
   chunk of conditions (spread over its list: the named ones and the threshold grid's masses and
   heights; a dropped can's steps are cheaper, so the conditions judged change the rate). It prints each
   sample's CPU time per simulated second and the share of it spent in ``mj_step`` (the physics; the rest
   is Python: the plant's stepping code, the simulator, the learners or controllers).
3. Times ``reproduce figure-5.11 --quick --seeds 2 --jobs 1 --plant mujoco`` (``--reproduce NAME ...``: other
   experiments) in a fresh folder, a representative quick subset as a user runs it.
4. Extrapolates: the full report's MuJoCo CPU time (the samples' rates times the plan's seconds), its wall
   time on 2 worker processes (``--jobs 2``: at least half the CPU time, and at least its longest chain of
   jobs), and the floor that ``mj_step`` alone sets. The calibration job (the nfgrip plant's, in both
   reports) is not counted; nor are the report's figures (seconds).

CPU time is what a run costs (``time.process_time``); the wall time and the load average are printed too,
since the machine may be shared.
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

HERE = Path(__file__).resolve()


def _code_root(argv: list[str]) -> Path:
    """``--code DIR`` (the checkout whose nfgrip_cli is measured), else this file's repository."""
    if "--code" in argv:
        return Path(argv[argv.index("--code") + 1]).resolve()
    return HERE.parents[1]


sys.path.insert(0, str(_code_root(sys.argv)))
sys.path.insert(1, str(HERE.parent))

from machine import machine_line  # noqa: E402

#: the learner-seconds of training each sample runs (per learner: interactions x length)
SAMPLE_INTERACTIONS = 2
#: the judging sample's elements: one chunk of run_grid
JUDGE_ELEMENTS = 256


def _plan(quick: bool) -> Any:
    from nfgrip_cli.cli.common import load_spec
    from nfgrip_cli.repro.plan import build_plan, experiment_files

    loaded = [load_spec(f, expect="experiment") for f in experiment_files([])]
    return build_plan(loaded, quick=quick, plant="mujoco")


def _train_seconds(job: Any) -> tuple[float, float]:
    """A training job's learner-seconds and its interactions' length (0, 0 for one that simulates nothing)."""
    from nfgrip_cli.learn.train import OnlineSource

    src = job.config.source
    if not isinstance(src, OnlineSource):
        return 0.0, 0.0
    sched = src.schedule()
    n = job.interactions + src.healthy
    return sum(sched(i).duration_s for i in range(n)) * len(job.seeds), sched(0).duration_s


def _judge_seconds(job: Any) -> float:
    """A judging job's trial-seconds: its learned controllers and the printed one on every condition."""
    return sum(s.duration_s for _, s in job.conditions) * (len(job.seeds) + 1)


def count(plan: Any) -> dict[str, Any]:
    """The plan's simulated seconds: training by interaction length, judging, the jobs, the longest chain."""
    by_len: dict[float, float] = {}
    train_s = {}
    for k, j in plan.train.items():
        secs, length = _train_seconds(j)
        train_s[k] = secs
        if secs:
            by_len[length] = by_len.get(length, 0.0) + secs
    judge_s = {k: _judge_seconds(j) for k, j in plan.judge.items()}

    def chain(key: str) -> float:  # a training job's seconds with its upstream's
        up = plan.train[key].upstream
        return train_s[key] + (chain(up) if up is not None else 0.0)

    # the longest chain of jobs that must run one after the other: a training, its upstream's, its judging
    longest = max(((chain(plan.judge[k].train_key), s) for k, s in judge_s.items()), key=sum)
    return {
        "train_by_length": by_len,
        "judge": sum(judge_s.values()),
        "jobs": (len(plan.train), len(plan.judge)),
        "longest_chain": longest,
    }


def _sample_jobs(plan: Any) -> tuple[Any, Any, Any]:
    """The full plan's figure-5.16 feedback training and judging, and figure-5.11's chapter-constants GARIC."""
    runs = {ep.spec.name: ep.runs for ep in plan.experiments}
    fb = runs["figure-5.16"]["feedback"]
    train_std, judge = plan.train[fb.train_key], plan.judge[fb.judge_key]
    sf = next(
        plan.train[r.train_key]
        for r in runs["figure-5.11"].values()
        if plan.train[r.train_key].method == "reinforcement" and plan.train[r.train_key].interactions <= 8
    )
    return train_std, sf, judge


class _StepClock:
    """``mujoco.mj_step`` wrapped: its calls' CPU time and physics steps."""

    def __init__(self) -> None:
        import mujoco

        self.mujoco, self.real = mujoco, mujoco.mj_step
        self.seconds, self.steps = 0.0, 0

    def __enter__(self) -> _StepClock:
        real, clock = self.real, time.process_time  # CPU time, as the samples' (the machine may be shared)

        def timed(m: Any, d: Any, nstep: int = 1) -> None:
            t0 = clock()
            real(m, d, nstep)
            self.seconds += clock() - t0
            self.steps += nstep

        self.mujoco.mj_step = timed
        return self

    def __exit__(self, *exc: Any) -> None:
        self.mujoco.mj_step = self.real


def _timed(fn: Any) -> tuple[Any, dict[str, float]]:
    with _StepClock() as clock:
        c0, w0 = time.process_time(), time.perf_counter()
        out = fn()
        cpu, wall = time.process_time() - c0, time.perf_counter() - w0
    return out, {"cpu": cpu, "wall": wall, "mj_s": clock.seconds, "steps": clock.steps}


def measure(interactions: int = SAMPLE_INTERACTIONS) -> dict[str, Any]:
    """The samples' CPU time per simulated second (and the ``mj_step`` share), on this process's code."""
    from nfgrip_cli.repro.jobs import run_judge, run_train

    plan = _plan(quick=False)
    train_std, train_sf, judge = _sample_jobs(plan)
    out: dict[str, Any] = {}
    # warm-up: the kernels compiled or loaded, the models built
    run_train(dataclasses.replace(train_sf, interactions=1, seeds=train_sf.seeds[:2]))
    for name, job in (("train 10.5 s", train_std), ("train 6 s", train_sf)):
        job = dataclasses.replace(job, interactions=interactions)
        payload, t = _timed(lambda job=job: run_train(job))
        t["sim_s"] = _train_seconds(job)[0]
        out[name] = t
        if name == "train 10.5 s":
            trained = payload
    per = len(judge.seeds) + 1
    n, k = len(judge.conditions), max(1, JUDGE_ELEMENTS // per)
    conds = tuple(judge.conditions[round(i * (n - 1) / max(k - 1, 1))] for i in range(min(k, n)))  # spread out
    cut = dataclasses.replace(judge, conditions=conds)
    _, t = _timed(lambda: run_judge(cut, trained))
    t["sim_s"] = _judge_seconds(cut)
    out["judge"] = t
    return out


def extrapolate(rates: dict[str, Any], full: dict[str, Any]) -> dict[str, float]:
    """The full report's MuJoCo CPU and wall time (2 workers) and the mj_step floor, s."""

    def per_s(name: str, key: str = "cpu") -> float:
        return rates[name][key] / rates[name]["sim_s"]

    train_rate = {10.5: per_s("train 10.5 s"), 6.0: per_s("train 6 s")}
    cpu = full["judge"] * per_s("judge")
    floor_rate = sum(r["mj_s"] for r in rates.values()) / sum(r["sim_s"] for r in rates.values())
    floor = full["judge"] * floor_rate
    for length, secs in full["train_by_length"].items():
        cpu += secs * train_rate.get(length, train_rate[10.5])
        floor += secs * floor_rate
    chain = full["longest_chain"][0] * per_s("train 10.5 s") + full["longest_chain"][1] * per_s("judge")
    return {"cpu": cpu, "wall2": max(cpu / 2, chain), "floor_cpu": floor, "chain": chain}


def _report(rates: dict[str, Any], full: dict[str, Any], quick: dict[str, Any]) -> None:
    for name, r in rates.items():
        kind = "learner" if name.startswith("train") else "trial"
        us = r["mj_s"] / max(r["steps"], 1) * 1e6
        print(
            f"  sample {name:>12}: {r['sim_s']:7.0f} {kind}-s simulated in {r['cpu']:5.1f} s CPU ({r['wall']:5.1f} s "
            f"wall): {r['cpu'] / r['sim_s'] * 1000:5.2f} ms CPU per simulated s, of it mj_step "
            f"{r['mj_s'] / r['sim_s'] * 1000:5.2f} ms ({r['mj_s'] / r['cpu']:.0%}; {us:.2f} us a physics step)"
        )
    for label, plan in (("full", full), ("quick", quick)):
        tr = sum(plan["train_by_length"].values())
        print(
            f"  {label:>5} plan: {plan['jobs'][0]} training and {plan['jobs'][1]} judging jobs; {tr:,.0f} learner-s "
            f"of training, {plan['judge']:,.0f} trial-s of judging ({(tr + plan['judge']) / 3600:.1f} simulated hours)"
        )
    for label, plan in (("full", full), ("quick", quick)):
        e = extrapolate(rates, plan)
        print(
            f"  {label:>5} reproduce --plant mujoco, estimated: {e['cpu'] / 60:5.1f} min CPU; with --jobs 2 at least "
            f"{e['wall2'] / 60:5.1f} min wall (the longest chain of jobs {e['chain'] / 60:.1f} min); mj_step alone "
            f"{e['floor_cpu'] / 60:5.1f} min CPU, {e['floor_cpu'] / 120:5.1f} min on 2 cores"
        )


def _load() -> str:
    load = os.getloadavg() if hasattr(os, "getloadavg") else (float("nan"),) * 3
    return f"load average {load[0]:.2f} {load[1]:.2f} {load[2]:.2f} on {os.cpu_count()} cores"


def time_reproduce(code: Path, experiment: str) -> dict[str, float]:
    """``nfgrip reproduce EXPERIMENT --quick --seeds 2 --jobs 1 --plant mujoco`` on the code in ``code``, into a
    fresh folder (nothing from a cache): its CPU time (the child's user + sys) and wall time, s."""
    import resource
    import tempfile

    with tempfile.TemporaryDirectory(prefix="nfgrip-mjtime-") as tmp:
        cmd = [sys.executable, "-m", "nfgrip_cli", "reproduce", experiment, "--quick", "--seeds", "2"]
        cmd += ["--jobs", "1", "--plant", "mujoco", "--quiet", "--out", str(Path(tmp) / "report")]
        env = dict(os.environ, PYTHONPATH=str(code))
        before = resource.getrusage(resource.RUSAGE_CHILDREN)
        w0 = time.perf_counter()
        subprocess.run(cmd, check=True, capture_output=True, cwd=code, env=env)
        wall = time.perf_counter() - w0
        after = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    return {"cpu": cpu, "wall": wall}


def _subprocess(code: Path, interactions: int) -> dict[str, Any]:
    cmd = [sys.executable, str(HERE), "--code", str(code), "--json", "--interactions", str(interactions)]
    res = subprocess.run(cmd, check=True, capture_output=True, text=True, cwd=code)
    return json.loads(res.stdout.strip().splitlines()[-1])


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--code", help="the checkout whose nfgrip_cli is measured (default: this repository)")
    ap.add_argument("--compare", help="another checkout to measure too, interleaved (ratios old / this)")
    ap.add_argument("--rounds", type=int, default=2, help="--compare: rounds of (old, this)")
    ap.add_argument("--interactions", type=int, default=SAMPLE_INTERACTIONS, help="interactions per training sample")
    ap.add_argument("--json", action="store_true", help="print only the samples' measurements, as JSON")
    ap.add_argument(
        "--reproduce",
        nargs="*",
        default=["figure-5.11"],
        help="experiments to time as `reproduce NAME --quick --seeds 2 --jobs 1 --plant mujoco` (none: skip)",
    )
    args = ap.parse_args()
    if args.json:
        print(json.dumps(measure(args.interactions)))
        return 0
    print(machine_line())
    print(f"  at the start: {_load()}")
    full, quick = count(_plan(quick=False)), count(_plan(quick=True))
    if args.compare is None:
        rates = measure(args.interactions)
        print(f"  code: {_code_root(sys.argv)}")
        _report(rates, full, quick)
    else:
        new_root, old_root = _code_root(sys.argv), Path(args.compare).resolve()
        runs: dict[str, list[dict[str, Any]]] = {"old": [], "new": []}
        for _ in range(args.rounds):
            for label, root in (("old", old_root), ("new", new_root)):
                runs[label].append(_subprocess(root, args.interactions))
        for label, root in (("old", old_root), ("new", new_root)):
            print(f"  code ({label}): {root}")
            best = {k: min((r[k] for r in runs[label]), key=lambda x: x["cpu"]) for k in runs[label][0]}
            _report(best, full, quick)
        print("  old / new, CPU per simulated second (the best of each):")
        for k in runs["new"][0]:
            o = min(r[k]["cpu"] for r in runs["old"])
            n = min(r[k]["cpu"] for r in runs["new"])
            print(f"    {k:>12}: {o / n:.2f}x ({o:.1f} s -> {n:.1f} s)")
    roots = [("this", _code_root(sys.argv))] + ([("old", Path(args.compare).resolve())] if args.compare else [])
    for exp in args.reproduce:
        for _ in range(args.rounds if args.compare else 1):
            for label, root in roots:
                t = time_reproduce(root, exp)
                print(
                    f"  reproduce {exp} --quick --seeds 2 --jobs 1 --plant mujoco ({label} code): {t['cpu']:.1f} s CPU "
                    f"(the child process),"
                    f" {t['wall']:.1f} s wall ({_load()})"
                )
    print(f"  at the end: {_load()}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
