"""Issue 9, GARIC drift: today's constant-rate learner against the stop rule and decaying rates, many seeds.

    python benchmarks/drift.py                                  # 20 seeds, every setting, both studies (~22 CPU min)
    python benchmarks/drift.py --seeds 5 --interactions 60      # a quick look
    python benchmarks/drift.py --only a --settings today,stop-10 --json out.json

Two studies, each one trial per setting with all seeds as one batch (one process):

(a) ``training/reinforcement-eligibility.yaml`` on the sensor-failure protocol for the chapter's 30 minutes
    (300 interactions of 6 s);
(b) ``training/hierarchy-standard.yaml`` (the hierarchy of Tables 5.4/5.5 on the standard pattern, one
    10.5 s pattern per interaction, 171 interactions = 30 minutes).

Reported per setting: the held fraction per 25 interactions during the trial (as it runs: exploring, or
greedy where the stop rule has deployed a learner) and the fraction of learners deployed; then the final
controllers, greedy (``run_grid``, sensor-noise seed 0): (a) the failed-sensor trial (gripping anew with the
fault from t = 0, ``compare``'s "as trained"), ``section-5.5`` and ``standard`` without a fault, and the
conditions not trained on of ``nfgrip compare`` (fault gain 2 and 4, the 125 g and 210 g cans, the pushes
1 s later); (b) ``standard`` (held, slip during the arm's accelerations, total slip) and the four unseen
mass / block-height conditions of ``benchmarks/section56_online.py``. Held as a fraction of the seeds;
slip in mm, the mean over the seeds that held (``-`` where none held).

Settings (``--settings``, names below), each from constant rates and ``pairing: previous`` (the shipped files
before they set ``decay-25`` and ``pairing: current``) unless it names ``shipped`` (the file as it is):
``today`` or ``constant`` (nothing else), ``stop-K`` (``stop_after_held: K``), ``decay-N``
(``decay_interactions: N`` and ``exploration_decay_interactions: N``), ``rates-N`` (only the rates decay,
``decay_interactions: N``), ``current`` (``pairing: current``), ``from-failure`` / ``from-start``
(``decay_from``: the decay's count restarted at each failure, or from the trial's start), joined by ``+``
(``stop-10+decay-100``, ``shipped+current``).
"""

from __future__ import annotations

import argparse
import json
import re
import sys
import time
from pathlib import Path
from typing import Any

if __package__ in (None, ""):
    sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import numpy as np  # noqa: E402
from machine import machine_line  # noqa: E402

from nfgrip_cli.build import setup_from_scenario, training_config  # noqa: E402
from nfgrip_cli.experiments.compare import held_out_conditions  # noqa: E402
from nfgrip_cli.experiments.grid import run_grid  # noqa: E402
from nfgrip_cli.learn.garic import loop_constants, train_garic  # noqa: E402
from nfgrip_cli.learn.online.loop import deployed  # noqa: E402
from nfgrip_cli.resources import resolve  # noqa: E402
from nfgrip_cli.sim.controllers import NetworkController  # noqa: E402
from nfgrip_cli.specs import load_spec  # noqa: E402
from nfgrip_cli.specs.training import with_overrides  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
DEFAULT_SETTINGS = "today,stop-3,stop-10,stop-25,rates-100,decay-100,decay-50,decay-25,decay-10,stop-10+decay-100"
STUDIES = {"a": ("reinforcement-eligibility.yaml", 300), "b": ("hierarchy-standard.yaml", 171)}
UNSEEN_B = ((0.09, 24.0), (0.11, 18.0), (0.08, 22.0), (0.12, 18.0))  # benchmarks/section56_online.py's


def options(setting: str) -> dict[str, Any]:
    """A setting's name -> the ``reinforcement:`` options it sets (None: the option removed)."""
    parts = setting.split("+")
    out: dict[str, Any] = {}
    if "shipped" not in parts:  # from the shipped files as they were before: constant rates, previous pairing
        out |= {"decay_interactions": None, "exploration_decay_interactions": None, "pairing": "previous"}
    for part in parts:
        if part in ("shipped", "constant", "today"):
            continue
        if part == "current":
            out["pairing"] = "current"
            continue
        if part in ("from-failure", "from-start"):
            out["decay_from"] = part.removeprefix("from-")
            continue
        m = re.fullmatch(r"(stop|decay|rates)-(\d+(?:\.\d+)?)", part)
        if m is None:
            raise SystemExit(
                f"unknown setting {part!r} (shipped, constant, current, from-failure, from-start, stop-K, decay-N, "
                "rates-N, joined by +)"
            )
        kind, v = m.group(1), float(m.group(2))
        if kind == "stop":
            out["stop_after_held"] = int(v)
        else:
            out["decay_interactions"] = v
            if kind == "decay":
                out["exploration_decay_interactions"] = v
    return out


def unseen_standard(spec: Any, mass_kg: float, accel: float) -> Any:
    d = spec.model_dump()
    d["object"]["mass_kg"] = mass_kg
    for blk in d["disturbances"]["acceleration"]["blocks"]:
        blk["value_m_s2"] = accel if blk["value_m_s2"] > 0 else -accel
    return setup_from_scenario(type(spec).model_validate(d))


def judge(setups: dict[str, Any], models: list[Any]) -> dict[str, dict[str, Any]]:
    """Greedy runs of every learned controller on every setup: held fraction, mean slips over the held."""
    ctrls = {f"{b}": NetworkController(m, f"seed {b}") for b, m in enumerate(models)}
    grid = run_grid(setups, ctrls, [0])
    out = {}
    for name in setups:
        ms = [grid.metrics[(name, c)] for c in ctrls]
        held = np.array([bool(m.held[0]) for m in ms])
        total = np.array([float(m.slip_total_mm[0]) for m in ms])
        acc = np.array([float(m.phase_slip_mm.get("acceleration", [np.nan])[0]) for m in ms])
        out[name] = {
            "held": float(held.mean()),
            "slip_mm": float(total[held].mean()) if held.any() else None,
            "accel_slip_mm": float(acc[held].mean()) if held.any() and np.isfinite(acc).any() else None,
        }
    return out


def study(which: str, setting: str, seeds: list[int], interactions: int | None) -> dict[str, Any]:
    file, n_default = STUDIES[which]
    n = interactions or n_default
    spec = load_spec(ROOT / "training" / file, expect="training").spec
    opts = options(setting)
    removed = {k: None for k, v in opts.items() if v is None}
    if removed:  # with_overrides ignores None: clear these on the spec itself
        spec = spec.model_copy(update={"reinforcement": spec.reinforcement.model_copy(update=removed)})
    opts = {k: v for k, v in opts.items() if v is not None}
    cfg, _, _ = training_config(with_overrides(spec, None, {}, {}, {"interactions": n, **opts}))
    src = cfg.source
    schedule = src.schedule()  # type: ignore[union-attr]
    flags: list[np.ndarray] = [np.zeros(len(seeds), dtype=bool)]
    t0 = time.process_time()
    res = train_garic(
        cfg.init,
        schedule,
        n,
        cfg.garic,
        seeds,
        callback=lambda log, st: flags.append(deployed(st, loop_constants(cfg.garic))),
    )
    cpu = time.process_time() - t0
    held = np.array([log.held for log in res.logs], dtype=float)  # (n, seeds)
    dep = np.array(flags[:-1], dtype=float)
    blocks = range(0, n, 25)
    if which == "a":
        failed = schedule(1)
        named = {
            h: setup_from_scenario(load_spec(resolve(h, "scenarios"), expect="scenario").spec)
            for h in ("section-5.5", "standard")
        }
        setups = {"failed sensor": failed, **named}
        unseen = {k: v for k, v in held_out_conditions(failed).items() if not k.startswith("as trained")}
    else:
        std_spec = load_spec(resolve("standard", "scenarios")).spec
        setups = {"standard": setup_from_scenario(std_spec)}
        unseen = {f"{m * 1000:.0f} g, +-{a:.0f} m/s^2": unseen_standard(std_spec, m, a) for m, a in UNSEEN_B}
    return {
        "study": which,
        "setting": setting,
        "options": options(setting),
        "interactions": n,
        "seeds": len(seeds),
        "train_cpu_s": round(cpu, 1),
        "held_per_25": [round(float(held[i : i + 25].mean()), 2) for i in blocks],
        "deployed_per_25": [round(float(dep[i : i + 25].mean()), 2) for i in blocks],
        "held_last_25": round(float(held[-25:].mean()), 2),
        "diverged": int(res.state.diverged.sum()),
        "greedy": judge(setups, list(res.models)),
        "unseen": judge(unseen, list(res.models)),
    }


def fmt(v: float | None) -> str:
    return "-" if v is None else f"{v:.1f}"


def print_tables(results: list[dict[str, Any]]) -> None:
    for which in ("a", "b"):
        rs = [r for r in results if r["study"] == which]
        if not rs:
            continue
        print(f"\n## ({which}) {STUDIES[which][0]}, {rs[0]['interactions']} interactions, {rs[0]['seeds']} seeds\n")
        print("| setting | held per 25 interactions (deployed) | last 25 | diverged | train CPU s |")
        print("|---|---|---|---|---|")
        for r in rs:
            per = " ".join(
                f"{h:.2f}" + (f"({d:.2f})" if d else "")
                for h, d in zip(r["held_per_25"], r["deployed_per_25"], strict=True)
            )
            print(f"| {r['setting']} | {per} | {r['held_last_25']:.2f} | {r['diverged']} | {r['train_cpu_s']:.0f} |")
        for part in ("greedy", "unseen"):
            names = list(rs[0][part])
            print(
                f"\n{part} (held fraction; slip mm over the held"
                + (", acceleration slip mm" if which == "b" else "")
                + ")\n"
            )
            print("| setting | " + " | ".join(names) + " |")
            print("|---|" + "---|" * len(names))
            for r in rs:
                cells = []
                for nm in names:
                    c = r[part][nm]
                    extra = f", acc {fmt(c['accel_slip_mm'])}" if which == "b" else ""
                    cells.append(f"{c['held']:.2f}; {fmt(c['slip_mm'])}{extra}")
                print(f"| {r['setting']} | " + " | ".join(cells) + " |")


def main() -> int:
    print(machine_line(), flush=True)
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=20, help="seeds 0..N-1, one batch (default 20)")
    ap.add_argument("--interactions", type=int, default=None, help="instead of the 300 / 171 of the chapter")
    ap.add_argument("--settings", default=DEFAULT_SETTINGS, help=f"comma-separated (default {DEFAULT_SETTINGS})")
    ap.add_argument("--only", choices=("a", "b"), default=None, help="one study")
    ap.add_argument("--json", type=Path, default=None, help="also write the results (and print nothing new)")
    args = ap.parse_args()
    seeds = list(range(args.seeds))
    results = []
    for which in ("a", "b") if args.only is None else (args.only,):
        for setting in args.settings.split(","):
            r = study(which, setting, seeds, args.interactions)
            print(
                f"({which}) {setting}: trained in {r['train_cpu_s']:.0f} CPU s; held per 25: {r['held_per_25']}",
                file=sys.stderr,
                flush=True,
            )
            results.append(r)
            if args.json is not None:
                args.json.write_text(json.dumps(results, indent=1))
    print_tables(results)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
