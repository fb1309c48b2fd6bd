"""Learning or judging: which plant makes a claim's difference. Each plant's learned controllers judged on
the other plant, from a two-plant run's cache.

    nfgrip reproduce --plant nfgrip --plant mujoco --out DIR
    python benchmarks/cross_plant.py DIR [EXPERIMENT...] [--quick] [--seeds N] [--seed S] [--jobs 2] [--out FILE]

A claim that holds on one plant and not the other differs either because the learners learn other
controllers on each plant, or because the plants grade the same controllers differently. This script
separates the two: for each ordered pair of plants (P, Q) it takes the controllers learned on P (the
training jobs of ``reproduce --plant P``, read from ``DIR/cache``, checked as every cached entry is) and
judges them under the conditions of ``reproduce --plant Q`` (its judging jobs, the same seeds and the same
conditions, only the learned confidences are P's), then decides every claim as the report does. Four
columns per claim: learned and judged on nfgrip, learned on nfgrip and judged on mujoco, learned on mujoco
and judged on nfgrip, learned and judged on mujoco. A claim whose verdict follows the judging plant is
decided by the plant's mechanics; one whose verdict follows the learning plant, by what was learned.
Claims that read the training alone (the held fraction per interaction during learning: claims 2 and 3's
learning curves; claim 7's tables) keep the learning plant's values whatever the judging plant.

The options must be the run's (``--quick``, ``--seeds``, ``--seed``; the experiments default to all):
they decide the training jobs' keys, and a training job not in the cache is an error (nothing is
retrained here). The cross judging jobs are stored in ``DIR/cache`` too, under keys of their own (the
judging job's key with the learning plant's training key), so a second call reads them back.
Writes FILE (default ``DIR/cross-plant.md``) and ``FILE``'s ``.json`` beside it, atomically.
"""

from __future__ import annotations

import argparse
import dataclasses
import hashlib
import json
import sys
import time
from pathlib import Path
from typing import Any

if __package__ in (None, ""):
    sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from machine import machine_line  # noqa: E402

from nfgrip_cli.errors import InputError  # noqa: E402
from nfgrip_cli.io import atomic_write_text  # noqa: E402
from nfgrip_cli.report.markdown import md_row  # noqa: E402
from nfgrip_cli.repro.cache import load_cached  # noqa: E402
from nfgrip_cli.repro.plan import Plan, build_plan, execute, experiment_files  # noqa: E402
from nfgrip_cli.repro.results import report_dict  # noqa: E402
from nfgrip_cli.specs import load_spec  # noqa: E402

PLANTS = ("nfgrip", "mujoco")


def cross_key(judge_key: str, train_key: str) -> str:
    """The key of a judging job (``judge_key``: its conditions, limiter, code and judging plant) run on the
    controllers of the training ``train_key`` (its plant among what it hashes)."""
    text = json.dumps({"job": "cross-judge", "judge": judge_key, "train": train_key}, sort_keys=True)
    return hashlib.sha256(text.encode()).hexdigest()


def cross_plan(learned: Plan, judged: Plan, tag: str) -> Plan:
    """``judged``'s experiments and judging jobs with ``learned``'s training: run by run, the training keys
    (the healthy-phase variants too) are ``learned``'s and each judging job judges those controllers."""
    judge = {}
    experiments = []
    for ep_l, ep_j in zip(learned.experiments, judged.experiments, strict=True):
        runs = {}
        for rid, r in ep_j.runs.items():
            src = ep_l.runs[rid]
            key = None
            if r.judge_key is not None:
                key = cross_key(r.judge_key, src.train_key)
                job = judged.judge[r.judge_key]
                judge[key] = dataclasses.replace(job, key=key, label=f"[{tag}] {job.label}", train_key=src.train_key)
            runs[rid] = dataclasses.replace(r, train_key=src.train_key, variants=dict(src.variants), judge_key=key)
        experiments.append(dataclasses.replace(ep_j, runs=runs))
    return Plan(experiments, dict(learned.train), judge, judged.quick, judged.calibration, None)


def _core(claim: dict[str, Any]) -> list[str]:
    return [str(c.get("text", "")) + (" ✓" if c.get("holds") else " ✗") for c in claim["conditions"] if c.get("core")]


def markdown(columns: dict[str, dict[str, Any]], header: list[str]) -> str:
    """Per claim: its verdict in each column, then each core condition's text (value and intervals)."""
    keys = sorted({k for r in columns.values() for k in r["claims"]}, key=lambda k: (len(k), k))
    lines = [md_row(["claim", *columns]), md_row(["---"] * (len(columns) + 1))]
    for k in keys:
        on = [columns[c]["claims"].get(k) for c in columns]
        first = next(c for c in on if c is not None)
        hold = [
            "—"
            if c is None
            else f"**{c['verdict']}**, {sum(bool(x.get('holds')) for x in c['conditions'])} of {len(c['conditions'])}"
            for c in on
        ]
        lines.append(md_row([f"**{k}**. {first.get('claim', '')}", *hold]))
        cores = [_core(c) if c is not None else [] for c in on]
        for i in range(max(len(x) for x in cores)):
            lines.append(md_row(["[core]", *[x[i] if i < len(x) else "—" for x in cores]]))
    return "\n".join([*header, "", *lines, ""])


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("dir", type=Path, help="the folder of `nfgrip reproduce --plant nfgrip --plant mujoco`")
    ap.add_argument("experiments", nargs="*", help="experiment files or shipped names (none: all)")
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--seeds", type=int, default=None)
    ap.add_argument("--seed", type=int, default=None)
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--out", type=Path, default=None, help="the Markdown file (default: DIR/cross-plant.md)")
    a = ap.parse_args()
    print(machine_line(), flush=True)
    cache = a.dir / "cache"
    t0 = time.perf_counter()
    try:
        if not cache.is_dir():
            raise InputError(f"{cache}: no cache folder (run `nfgrip reproduce --plant nfgrip --plant mujoco` first)")
        loaded = [load_spec(f, expect="experiment") for f in experiment_files(a.experiments)]
        plans = {p: build_plan(loaded, quick=a.quick, seeds=a.seeds, seed=a.seed, plant=p) for p in PLANTS}
        for p, plan in plans.items():
            missing = [j.label for k, j in plan.train.items() if load_cached(cache, k, j) is None]
            if missing:
                raise InputError(
                    f"{cache}: {len(missing)} of the {p} plant's training jobs are not in the cache (first: "
                    f"{missing[0]!r}); give the options of the two-plant run (--quick, --seeds, --seed)"
                )
    except InputError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    columns: dict[str, dict[str, Any]] = {}
    computed = 0
    for learned in PLANTS:
        for judged in PLANTS:
            name = f"learned on {learned}, judged on {judged}"
            plan = plans[judged] if learned == judged else cross_plan(plans[learned], plans[judged], name)
            outcome = execute(plan, cache, a.jobs)
            computed += len(outcome.computed)
            columns[name], _ = report_dict(plan, outcome.payloads)
            print(f"{name}: {len(outcome.computed)} judging job(s) computed", file=sys.stderr, flush=True)
    wall = time.perf_counter() - t0
    names = ", ".join(ep.spec.name for ep in plans["nfgrip"].experiments)
    header = [
        "# Learning or judging: each plant's learned controllers judged on the other",
        "",
        f"From `{a.dir}` ({'quick' if a.quick else 'full'} run; experiments: {names}). Made by "
        f"`python benchmarks/cross_plant.py {' '.join(sys.argv[1:])}`: {computed} judging job(s) computed in "
        f"{wall:.0f} s wall ({machine_line()}).",
    ]
    out = a.out or a.dir / "cross-plant.md"
    doc = {
        "from": str(a.dir),
        "quick": a.quick,
        "columns": {c: {"claims": r["claims"]} for c, r in columns.items()},
        "computed": computed,
        "wall_s": round(wall, 1),
    }
    atomic_write_text(out.with_suffix(".json"), json.dumps(doc, indent=1, sort_keys=True, default=str) + "\n")
    atomic_write_text(out, markdown(columns, header))
    print(f"wrote {out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
