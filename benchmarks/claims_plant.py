"""Issue 8's claims for Table 5.1 (i) on the calibrated plant, over seeds, as fractions.

    python benchmarks/claims_plant.py [--seeds 20]

Each run adds measurement noise to the force sensor (σ 4 mN, two resolution steps) and the slip sensor
(σ 0.5 mm/s, one step), so the seeds differ; every run draws its own noise stream. Rows:
the three cans at rest (`hold` with the can's mass) and on the Section 5.5 pattern (`section-5.5` with
the can's mass), the Section 5.5 fault (`sensor-failure`, 150 g and each can), and the Section 5.6
standard pattern (held, and slip under acceleration).
"""

from __future__ import annotations

import argparse
import dataclasses
import sys
import time
from pathlib import Path

if __package__ in (None, ""):
    sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import numpy as np  # noqa: E402
from machine import machine_line  # noqa: E402

from nfgrip_cli.build import network_from_spec, setup_from_scenario  # noqa: E402
from nfgrip_cli.experiments.grid import local_pool, run_grid  # noqa: E402
from nfgrip_cli.plant import Fault  # noqa: E402
from nfgrip_cli.resources import resolve  # noqa: E402
from nfgrip_cli.sim.controllers import NetworkController  # noqa: E402
from nfgrip_cli.specs import load_spec  # noqa: E402

NOISE = (Fault("force", "noise", 4.0), Fault("slip", "noise", 0.5))


def scenario(name: str, mass: float | None = None):  # type: ignore[no-untyped-def]
    s = setup_from_scenario(load_spec(resolve(name, "scenarios"), expect="scenario").spec)
    if mass is not None:
        s = dataclasses.replace(s, obj=dataclasses.replace(s.obj, mass_kg=mass))
    return dataclasses.replace(s, faults=(*s.faults, *NOISE))


def main() -> int:
    print(machine_line(), flush=True)
    ap = argparse.ArgumentParser()
    ap.add_argument("--seeds", type=int, default=20)
    ap.add_argument("--rulebase", default="table-5.1-supervised")
    args = ap.parse_args()
    setups = {}
    for g in (50, 125, 210):
        setups[f"hold {g} g"] = scenario("hold", g / 1000)
        setups[f"section-5.5 {g} g"] = scenario("section-5.5", g / 1000)
        setups[f"sensor-failure {g} g"] = scenario("sensor-failure", g / 1000)
    setups["sensor-failure 150 g"] = scenario("sensor-failure")
    setups["standard"] = scenario("standard")
    net = network_from_spec(load_spec(resolve(args.rulebase, "rulebases"), expect="rulebase").spec)
    t0 = time.perf_counter()
    with local_pool(2) as pool:
        g = run_grid(setups, {"c": NetworkController(net, args.rulebase)}, range(args.seeds), executor=pool)
    n = args.seeds
    print(f"{args.rulebase}, {n} seeds (force noise 4 mN, slip noise 0.5 mm/s), {time.perf_counter() - t0:.1f} s")
    for name in setups:
        m = g.metrics[(name, "c")]
        held = int(m.held.sum())
        extra = ""
        if name.startswith("sensor-failure"):
            t = m.dropped_at_s[m.dropped]
            extra = f"; dropped at {t.min():.2f}-{t.max():.2f} s" if t.size else ""
        if name == "standard":
            acc = m.phase_slip_mm["acceleration"]
            slipped = int((acc >= 1).sum())
            extra = f"; slip under acceleration {acc.min():.1f}-{acc.max():.1f} mm (>= 1 mm in {slipped}/{n})"
        print(
            f"  {name:<22} held {held}/{n}, dropped {int(m.dropped.sum())}/{n}, crushed {int(m.crushed.sum())}/{n}"
            f"; total slip {np.mean(m.slip_total_mm):.2f} mm{extra}"
        )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
