"""Section 5.6 on-line: GARIC on the standard pattern for the chapter's 30 minutes, 10 seeds per start.

    python benchmarks/section56_online.py        # about 4-5 minutes on one core

Section 5.6's four approaches: (i) Table 5.2 (two inputs, no acceleration feedback), (ii) Table 5.3 (three
inputs: slip, force, acceleration), (iii) the hierarchy of Tables 5.4/5.5, each trained with
training/hierarchy-standard.yaml's constants (one 10.5 s standard pattern per interaction, 171
interactions = 30 simulated minutes, the slip reward), and (iv) each learned hierarchy with the printed
Table 5.6 limiter on top (the limiter's own training is not built). Judged greedy on the standard pattern:
held, slip during the arm's accelerations and in all, the rule counts, the cost of limiting, against the
printed tables; then on four conditions never trained on (``UNSEEN``: other masses and block heights).
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

if __package__ in (None, ""):
    sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import numpy as np  # noqa: E402
from machine import machine_line  # noqa: E402

from nfgrip_cli.build import load_controller, setup_from_scenario, training_config  # noqa: E402
from nfgrip_cli.experiments.grid import run_grid  # noqa: E402
from nfgrip_cli.learn.garic import train_garic  # noqa: E402
from nfgrip_cli.resources import resolve  # noqa: E402
from nfgrip_cli.sim.controllers import LimiterController, NetworkController  # noqa: E402
from nfgrip_cli.specs import load_spec  # noqa: E402
from nfgrip_cli.specs.training import with_overrides  # noqa: E402

INTERACTIONS = 171  # 30 simulated minutes of 10.5 s patterns (the chapter's budget for Tables 5.4/5.5)
#: conditions the learners never saw: the standard pattern with another object mass (kg) and block height
#: (m/s^2). Slip without a drop is a band of acceleration that moves with the mass (about 18.8-22.2 m/s^2 at
#: 0.1 kg): 90 g at 24 and 110 g at 18 m/s^2 lie inside their bands; 80 g at 22 below, 120 g at 18 above.
UNSEEN = ((0.09, 24.0), (0.11, 18.0), (0.08, 22.0), (0.12, 18.0))


def unseen_setup(spec, mass_kg: float, accel: float):  # type: ignore[no-untyped-def]
    """The standard pattern with another mass and with every acceleration block scaled to +-accel."""
    d = spec.model_dump()
    d["object"]["mass_kg"] = mass_kg
    for blk in d["disturbances"]["acceleration"]["blocks"]:
        blk["value_m_s2"] = accel if blk["value_m_s2"] > 0 else -accel
    return setup_from_scenario(type(spec).model_validate(d))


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
    print(machine_line(), flush=True)
    base = load_spec(Path(__file__).resolve().parents[1] / "training" / "hierarchy-standard.yaml", expect="training")
    seeds = list(range(10))
    std_spec = load_spec(resolve("standard", "scenarios")).spec
    std = setup_from_scenario(std_spec)
    unseen = {f"{m * 1000:.0f} g, +-{a:.0f} m/s^2": unseen_setup(std_spec, m, a) for m, a in UNSEEN}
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
        for name, s in unseen.items():
            held, acc, _, _ = judge(s, learned)
            p_held, p_acc, _, _ = judge(s, {"printed": start.controller})
            print(
                f"  unseen ({name}): printed {'held' if p_held[0] else 'dropped'}, acceleration slip "
                f"{p_acc[0]:.1f} mm; learned held {int(held.sum())}/{held.size}, acceleration slip "
                f"{acc.mean():.1f} mm ({acc.min():.1f}-{acc.max():.1f})",
                flush=True,
            )
        late = np.array([log.held for log in res.logs[-20:]]).mean()
        print(f"  held during the last 20 interactions (exploring): {late:.2f}", flush=True)
        if init.startswith("hierarchy"):
            limited = {k: LimiterController(c, limiter, "table-5.6") for k, c in learned.items()}
            lim_printed = judge(std, {"printed": load_controller("limiter-5.6").controller})[1][0]
            rules = f"{nonzero_rules(res.models[0])} + {nonzero_rules(limiter)} (printed limiter)"
            row("hierarchy + Table 5.6 limiter", 0.0, lim_printed, *judge(std, limited), rules)
            for name, s in unseen.items():
                held, acc, _, path = judge(s, limited)
                print(
                    f"  unseen ({name}): learned + limiter held {int(held.sum())}/{held.size}, acceleration "
                    f"slip {acc.mean():.1f} mm, path error {path.mean():.1f} m/s",
                    flush=True,
                )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
