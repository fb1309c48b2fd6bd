"""Section 5.6 on-line: GARIC on the standard pattern for the chapter's 30 minutes, 10 seeds per start.

    python benchmarks/section56_online.py        # about 3-4 minutes on one core

Starts: the hierarchy of Tables 5.4/5.5, Table 5.2 (two inputs) and Table 5.3 (three inputs: slip, force,
acceleration), each trained with training/hierarchy-standard.yaml's constants (one 10.5 s standard
pattern per interaction, 171 interactions = 30 simulated minutes, the slip reward), then judged greedy on
the standard pattern: held, and slip during the arm's accelerations, against the printed table.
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
from nfgrip_cli.sim.controllers import NetworkController  # noqa: E402
from nfgrip_cli.sim.experiments import run_grid  # noqa: E402
from nfgrip_cli.specs import load_spec  # noqa: E402
from nfgrip_cli.specs.training import with_overrides  # noqa: E402

INTERACTIONS = 171  # 30 simulated minutes of 10.5 s patterns (the chapter's budget for Tables 5.4/5.5)


def acceleration_slip(setup, controllers):  # type: ignore[no-untyped-def]
    g = run_grid({"std": setup}, controllers, [0])
    held = np.array([bool(g.metrics[("std", c)].held[0]) for c in controllers])
    slip = np.array([g.metrics[("std", c)].phase_slip_mm["acceleration"][0] for c in controllers])
    return held, slip


def main() -> int:
    base = load_spec(Path(__file__).resolve().parents[1] / "training" / "hierarchy-standard.yaml", expect="training")
    seeds = list(range(10))
    std = setup_from_scenario(load_spec(resolve("standard", "scenarios")).spec)
    for init in ("hierarchy-5.4-5.5", "table-5.2", "table-5.3"):
        cfg, _ = training_config(with_overrides(base.spec, None, {"init": init}, {}, {"interactions": INTERACTIONS}))
        setup = cfg.source.setup  # type: ignore[union-attr]
        t0 = time.time()
        res = train_garic(cfg.init, lambda i, s=setup: s, INTERACTIONS, cfg.garic, seeds)
        wall = time.time() - t0
        learned = {f"{b}": NetworkController(m, f"{init} {b}") for b, m in enumerate(res.models)}
        held, slip = acceleration_slip(std, learned)
        _, printed = acceleration_slip(std, {"printed": load_controller(init).controller})
        late = np.array([log.held for log in res.logs[-20:]]).mean()
        print(
            f"{init}: {wall:.0f} s; printed table: acceleration slip {printed[0]:.1f} mm; learned, greedy on "
            f"standard: held {int(held.sum())}/{len(seeds)}, acceleration slip {slip.mean():.1f} mm "
            f"({slip.min():.1f}-{slip.max():.1f}); held during the last 20 interactions {late:.2f}",
            flush=True,
        )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
