"""How well supervised learning fits the simulated operator, and whether the learned controllers hold.

    python benchmarks/operator_mse.py                # from the repo root; a few minutes on one core
    python benchmarks/operator_mse.py --grid-seeds 2 --default-seeds 5   # quicker

For every cell of a grid of reaction delay x perception noise (noise: every noise parameter of
:class:`OperatorParams` -- slip, force (relative and additive) and gap -- times a factor; the per-trial
delay jitter is 20 % of the delay, as at the default 0.15 +- 0.03 s), and for ``--grid-seeds`` seeds:
record 15 kept trials over the three can scenarios exactly as ``nfgrip data record --seed S`` does,
train the shipped 5 x 4 structure (``table-5.1-supervised``) from scratch with the chapter's
eta = m = 0.5 (the default :class:`SupervisedParams`, stop at 0.2 V^2 or 5,000 epochs), and report:

* MSE: the final mean squared error (mean and range over the seeds), and the epochs it took;
* reached: the seeds that reached 0.2 V^2;
* floor: the MSE after 2,000 epochs with no stop criterion (the best the 5 x 4 network gets);
* holds all: the seeds whose learned controller holds the object (not dropped, not crushed, OK at the
  end) in all of can-50g, can-125g, can-210g, hold and standard; "at the floor": the same for the
  network trained the 2,000 epochs (is holding an accident of where the 0.2 V^2 stop falls?).

At the default operator, over ``--default-seeds`` seeds (default 20), the same plus the fraction of
seeds whose learned controller holds each of those scenarios and sensor-failure (reported apart: not a
training condition), and how far the slip VS..L cells moved from the uniform start. A last table varies one thing at the
default point: the operator who also looks at the gap before contact (5 V while the fingers look
farther than 3 mm from the can, 2.7 V nearer: what one more dependence costs), a gentler slip
response (0.05 V per mm/s, also with no delay) and a faster approach with a steeper force law.

Closed-loop runs use ``network_controller`` on the learned network and sensor-noise generator
``default_rng(0)`` (the scenarios have no noise faults, so it draws nothing).
"""

from __future__ import annotations

import argparse
import dataclasses
import math
import statistics
import sys
import time
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

if __package__ in (None, ""):  # run as a script: make the repo's package importable without installing
    sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import numpy as np  # noqa: E402
from machine import machine_line  # noqa: E402

from nfgrip_cli.build import network_from_spec, setup_from_scenario  # noqa: E402
from nfgrip_cli.errors import DemonstrationError  # noqa: E402
from nfgrip_cli.fuzzy import FuzzyNetwork  # noqa: E402
from nfgrip_cli.learn import SupervisedParams, from_scratch, train_supervised  # noqa: E402
from nfgrip_cli.plant.operator import OperatorParams, record_demonstrations  # noqa: E402
from nfgrip_cli.resources import resolve  # noqa: E402
from nfgrip_cli.seeding import sequences  # noqa: E402
from nfgrip_cli.sim import SimSetup, compute_metrics, rollout  # noqa: E402
from nfgrip_cli.sim.controllers import network_controller  # noqa: E402
from nfgrip_cli.specs.loader import load_spec  # noqa: E402

RECORD_SCENARIOS = ("can-50g", "can-125g", "can-210g")
HOLD_SCENARIOS = ("can-50g", "can-125g", "can-210g", "hold", "standard")
EXTRA_SCENARIO = "sensor-failure"
DELAYS_S = (0.0, 0.1, 0.15, 0.25)
NOISE_FACTORS = (0.0, 0.5, 1.0, 2.0)
NOISE_FIELDS = ("slip_noise_rel", "force_noise_rel", "force_noise_mn", "gap_noise_mm")
TRIALS = 15
MAX_ATTEMPTS = 200


def _setup(name: str) -> SimSetup:
    return setup_from_scenario(load_spec(resolve(name, "scenarios")).spec)


def operator(delay_s: float, noise: float, base: OperatorParams | None = None) -> OperatorParams:
    """The default operator with ``delay_s`` (jitter 20 % of it) and every noise scaled by ``noise``."""
    b = OperatorParams() if base is None else base
    scaled = {f: getattr(OperatorParams(), f) * noise for f in NOISE_FIELDS}
    return dataclasses.replace(b, reaction_delay_s=delay_s, reaction_jitter_s=0.2 * delay_s, **scaled)


@dataclass(frozen=True)
class Run:
    seed: int
    attempts: int
    rows: int
    mse: float
    epochs: int
    reached: bool
    floor: float
    holds: dict[str, bool]
    holds_floor: dict[str, bool]
    """the same checks for the network trained 2,000 epochs (to the floor)"""
    moved_v: float
    """largest change of a slip VS..L cell's voltage from the uniform start, V (early-stopped network)"""


def one_run(
    params: OperatorParams, seed: int, cans: Sequence[SimSetup], net0: FuzzyNetwork, checks: dict[str, SimSetup]
) -> Run:
    try:
        demos = record_demonstrations(cans, TRIALS, params, sequences(seed)["operator"], MAX_ATTEMPTS)
    except DemonstrationError:  # the operator could not keep 15 trials: nothing to learn from
        none = dict.fromkeys(checks, False)
        return Run(seed, MAX_ATTEMPTS, 0, math.nan, 0, False, math.nan, none, none, math.nan)
    X, y = demos.inputs(net0.input_names), demos.voltage_v
    start = from_scratch(net0)
    res = train_supervised(start, X, y, SupervisedParams())
    best = train_supervised(start, X, y, SupervisedParams(target_mse=0.0, max_epochs=2000))
    cells = _cell_voltages(res.network) - _cell_voltages(start)
    moved = float(np.abs(cells.reshape(5, 4)[1:]).max())
    return Run(
        seed,
        demos.attempts,
        demos.n_rows,
        res.final_mse,
        res.epochs,
        res.converged,
        best.final_mse,
        _holds(res.network, checks),
        _holds(best.network, checks),
        moved,
    )


def _cell_voltages(net: FuzzyNetwork) -> np.ndarray:
    """Each antecedent cell's weighted-average output voltage, V (what the data can identify)."""
    wa = net.weights * net.areas
    out: np.ndarray = (wa @ net.centres) / wa.sum(axis=1)
    return out


def _holds(net: FuzzyNetwork, checks: dict[str, SimSetup]) -> dict[str, bool]:
    ctrl = network_controller(net)
    return {
        name: bool(compute_metrics(rollout(setup, ctrl, rng=np.random.default_rng(0)), setup).held[0])
        for name, setup in checks.items()
    }


def _summary(runs: Sequence[Run]) -> list[str]:
    """Table cells; seeds whose recording failed (no 15 kept trials) count as not reached, not held."""
    n = len(runs)
    ok = [r for r in runs if r.rows > 0]
    failed = f" ({n - len(ok)} recordings failed)" if len(ok) < n else ""
    if not ok:
        return ["–", "–", f"0/{n}{failed}", "–", f"0/{n}", f"0/{n}"]
    mse = [r.mse for r in ok]
    ep = [r.epochs for r in ok]
    return [
        f"{statistics.fmean(mse):.3f} ({min(mse):.3f}–{max(mse):.3f})",
        f"{statistics.median(ep):g} ({min(ep)}–{max(ep)})",
        f"{sum(r.reached for r in runs)}/{n}{failed}",
        f"{statistics.fmean(r.floor for r in ok):.3f}",
        f"{sum(all(r.holds[k] for k in HOLD_SCENARIOS) for r in runs)}/{n}",
        f"{sum(all(r.holds_floor[k] for k in HOLD_SCENARIOS) for r in runs)}/{n}",
    ]


def _table(header: Sequence[str], rows: Sequence[Sequence[str]]) -> str:
    lines = ["| " + " | ".join(header) + " |", "|" + "|".join("---" for _ in header) + "|"]
    lines += ["| " + " | ".join(r) + " |" for r in rows]
    return "\n".join(lines)


def main(argv: Sequence[str] | None = None) -> int:
    print(machine_line(), flush=True)
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--grid-seeds", type=int, default=5, help="seeds per grid cell (default 5: seeds 0-4)")
    ap.add_argument("--default-seeds", type=int, default=20, help="seeds at the default point (default 20)")
    args = ap.parse_args(argv)
    t0 = time.perf_counter()
    cans = [_setup(n) for n in RECORD_SCENARIOS]
    checks = {n: _setup(n) for n in (*HOLD_SCENARIOS, EXTRA_SCENARIO)}
    net0 = network_from_spec(load_spec(resolve("table-5.1-supervised", "rulebases")).spec)
    base = OperatorParams()
    print(
        f"operator: hold {base.hold_mn:g} mN, gain {base.gain_v_per_n:g} V/N, approach {base.approach_v:g} V, "
        f"slip gain {base.slip_gain_v_per_mm_s:g} V per mm/s; {TRIALS} kept trials per seed; "
        "learner: from scratch, eta = m = 0.5, stop at 0.2 V² or 5,000 epochs\n"
    )

    header = [
        "delay (s)",
        "noise",
        "MSE (V²), mean (range)",
        "epochs, median (range)",
        "reached 0.2",
        "floor",
        "holds all 5",
        "holds all 5 at the floor",
    ]
    rows = []
    for delay in DELAYS_S:
        for noise in NOISE_FACTORS:
            runs = [one_run(operator(delay, noise), s, cans, net0, checks) for s in range(args.grid_seeds)]
            rows.append([f"{delay:g}", f"{noise:g}×", *_summary(runs)])
            print(f"  delay {delay:g} s, noise {noise:g}×: {' | '.join(rows[-1][2:])}", file=sys.stderr, flush=True)
    print(f"Grid, {args.grid_seeds} seeds per cell (0–{args.grid_seeds - 1}):\n")
    print(_table(header, rows))

    runs = [one_run(base, s, cans, net0, checks) for s in range(args.default_seeds)]
    n = len(runs)
    print(
        f"\nDefault operator (delay {base.reaction_delay_s:g} ± {base.reaction_jitter_s:g} s, noise 1×), "
        f"seeds 0–{n - 1}:\n"
    )
    print(_table(header[2:], [_summary(runs)]))
    print()
    print(
        _table(
            ["scenario", "learned controller holds"],
            [[name, f"{sum(r.holds[name] for r in runs)}/{n} seeds"] for name in HOLD_SCENARIOS],
        )
    )
    moved = [r.moved_v for r in runs]
    uniform = _cell_voltages(from_scratch(net0))[0]
    print(
        f"\nlargest change of a slip VS..L cell from the uniform start ({uniform:.2f} V): "
        f"{min(moved):.2f}–{max(moved):.2f} V"
    )
    print(
        f"sensor-failure (not a training condition; the chapter's supervised controller drops): held in "
        f"{sum(r.holds[EXTRA_SCENARIO] for r in runs)}/{n} seeds"
    )
    att = [r.attempts for r in runs]
    rws = [r.rows for r in runs]
    print(f"\nattempts for {TRIALS} kept trials: {min(att)}–{max(att)}; rows: {min(rws)}–{max(rws)}")
    failed = [(r.seed, [k for k in HOLD_SCENARIOS if not r.holds[k]]) for r in runs]
    failed = [(seed, f) for seed, f in failed if f]
    if failed:
        listed = "; ".join(f"{s}: {', '.join(f)}" for s, f in failed)
        print(f"seeds whose learned controller fails a scenario: {listed}")

    k = min(args.grid_seeds, n)
    variants = [
        ("default", base, runs[:k]),
        ("also looks at the gap: 5 V while it looks > 3 mm", dataclasses.replace(base, far_gap_mm=3.0), None),
        ("slip gain 0.05 V per mm/s", dataclasses.replace(base, slip_gain_v_per_mm_s=0.05), None),
        (
            "slip gain 0.05 V per mm/s, delay 0",
            operator(0.0, 1.0, dataclasses.replace(base, slip_gain_v_per_mm_s=0.05)),
            None,
        ),
        ("approach 5 V, 2 V/N", dataclasses.replace(base, approach_v=5.0, gain_v_per_n=2.0), None),
    ]
    vrows = []
    for label, params, done in variants:
        vruns = done if done is not None else [one_run(params, s, cans, net0, checks) for s in range(k)]
        vrows.append([label, *_summary(vruns)])
    print(f"\nOne thing varied (default delay and noise unless said), seeds 0–{k - 1}:\n")
    print(_table(["operator", *header[2:]], vrows))
    print(f"\n{time.perf_counter() - t0:.0f} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
