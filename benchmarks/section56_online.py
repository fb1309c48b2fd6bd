"""Section 5.6 on-line: GARIC on the standard pattern for the chapter's 30 minutes, 10 seeds per start.

    python benchmarks/section56_online.py        # about 3-4 minutes on one core

Section 5.6's four approaches: (i) Table 5.2 (two inputs, no acceleration feedback), (ii) Table 5.3 (three
inputs: slip, force, acceleration), (iii) the hierarchy of Tables 5.4/5.5, each trained with
training/hierarchy-standard.yaml's constants (one 10.5 s standard pattern per interaction, 171
interactions = 30 simulated minutes, the slip reward), and (iv) each learned hierarchy with the printed
Table 5.6 limiter on top (the limiter's own training is not built). Judged greedy on the standard pattern:
held, slip during the arm's accelerations and in all, the rule counts, the cost of limiting, against the
printed tables.
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

if __package__ in (None, ""):
    sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import numpy as np  # noqa: E402

from nfgrip_cli.build import load_controller, setup_from_scenario, training_config  # noqa: E402
from nfgrip_cli.learn.garic import train_garic  # noqa: E402
from nfgrip_cli.resources import resolve  # noqa: E402
from nfgrip_cli.sim.controllers import LimiterController, NetworkController  # noqa: E402
from nfgrip_cli.sim.experiments import run_grid  # noqa: E402
from nfgrip_cli.specs import load_spec  # noqa: E402
from nfgrip_cli.specs.training import with_overrides  # noqa: E402

INTERACTIONS = 171  # 30 simulated minutes of 10.5 s patterns (the chapter's budget for Tables 5.4/5.5)


def judge(setup, controllers):  # type: ignore[no-untyped-def]
    g = run_grid({"std": setup}, controllers, [0])
    m = [g.metrics[("std", c)] for c in controllers]
    held = np.array([bool(x.held[0]) for x in m])
    acc = np.array([x.phase_slip_mm["acceleration"][0] for x in m])
    total = np.array([x.slip_total_mm[0] for x in m])
    path = np.array([x.path_error_m_s[0] for x in m])
    return held, acc, total, path


def nonzero_rules(model) -> int:  # type: ignore[no-untyped-def]
    blocks = [model.a, model.b] if hasattr(model, "a") else [model]
    return int(sum((net.weights > 1e-4).sum() for net in blocks))


def row(label, wall, printed, held, acc, total, path, rules):  # type: ignore[no-untyped-def]
    print(
        f"{label}: {wall:.0f} s; printed: acceleration slip {printed:.1f} mm; learned, greedy on standard: held "
        f"{int(held.sum())}/{held.size}, acceleration slip {acc.mean():.1f} mm ({acc.min():.1f}-{acc.max():.1f}), "
        f"total slip {total.mean():.1f} mm, path error {path.mean():.1f} m/s, non-zero rules {rules}",
        flush=True,
    )


def main() -> int:
    base = load_spec(Path(__file__).resolve().parents[1] / "training" / "hierarchy-standard.yaml", expect="training")
    seeds = list(range(10))
    std = setup_from_scenario(load_spec(resolve("standard", "scenarios")).spec)
    limiter = load_controller("limiter-5.6").limiter  # Table 5.6 as the limiter file builds it
    for init in ("table-5.2", "table-5.3", "hierarchy-5.4-5.5"):
        cfg, _, _ = training_config(with_overrides(base.spec, None, {"init": init}, {}, {"interactions": INTERACTIONS}))
        setup = cfg.source.setup  # type: ignore[union-attr]
        start = load_controller(init)
        t0 = time.time()
        res = train_garic(cfg.init, lambda i, s=setup: s, INTERACTIONS, cfg.garic, seeds)
        wall = time.time() - t0
        learned = {f"{b}": NetworkController(m, f"{init} {b}") for b, m in enumerate(res.models)}
        printed = judge(std, {"printed": start.controller})[1][0]
        rules = f"{nonzero_rules(res.models[0])} (seed 0) of {start.model.n_possible_rules} possible"
        row(init, wall, printed, *judge(std, learned), rules)
        late = np.array([log.held for log in res.logs[-20:]]).mean()
        print(f"  held during the last 20 interactions (exploring): {late:.2f}", flush=True)
        if init.startswith("hierarchy"):
            limited = {k: LimiterController(c, limiter, "table-5.6") for k, c in learned.items()}
            lim_printed = judge(std, {"printed": load_controller("limiter-5.6").controller})[1][0]
            rules = f"{nonzero_rules(res.models[0])} + {nonzero_rules(limiter)} (printed limiter)"
            row("hierarchy + Table 5.6 limiter", 0.0, lim_printed, *judge(std, limited), rules)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
