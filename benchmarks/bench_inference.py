"""Inference speed of nfgrip's engine, and of pyfuzzylite on the same rule base exported as FLL.

    python benchmarks/bench_inference.py            # main venv: nfgrip rows only
    .peer-venv/bin/python benchmarks/bench_inference.py   # with pyfuzzylite (see .ci/peer)

Rows, for Table 5.1 (i) (``table-5.1-supervised``) unless ``--rulebase`` says otherwise:

* single point, ``net.evaluate(slip, force)``: the plain-Python fast path the controller calls
  every control period (median over blocks of calls, microseconds per call);
* single point, ``net.forward`` on a (1, 2) array (numpy);
* batch, ``net.forward`` on 100,000 points (points per second, median of repeats);
* on-line update, ``net.with_weights(w).evaluate(slip, force)``: what an on-line learner does every
  control period (new confidences, then one output), microseconds per update + call;
* the hierarchy of Section 5.6.3 (Tables 5.4 x 5.5, V = V_A (1 + y_B / 100)): ``h.evaluate(slip,
  force, acceleration)`` and the on-line update ``h.with_weight_blocks(blocks).evaluate(...)``;
* pyfuzzylite: single point (set the inputs, ``engine.process()``, read the output) and batch
  (pyfuzzylite 8 is vectorised: input values set to numpy arrays, one ``process()``);
* the ratios, against the targets: single point <= 10 us and >= 300x faster than pyfuzzylite,
  batch >= 5x pyfuzzylite.  ``--check`` exits 1 when a target is missed.

All inputs are seeded uniform draws over the inputs' ranges; the pyfuzzylite outputs are compared
with the engine's on the batch (max abs difference) so the two are timed doing the same work.
"""

from __future__ import annotations

import argparse
import platform
import statistics
import sys
import time
from collections.abc import Callable
from typing import Any

import numpy as np
from machine import machine_line

from nfgrip_cli.build import network_from_spec
from nfgrip_cli.fuzzy import FuzzyNetwork, Hierarchy
from nfgrip_cli.report.fll import to_fll
from nfgrip_cli.resources import resolve
from nfgrip_cli.specs import load_spec

SINGLE_MAX_US = 10.0
SINGLE_MIN_RATIO = 300.0
BATCH_MIN_RATIO = 5.0


def per_call_us(call: Callable[[int], object], calls: int, blocks: int) -> float:
    """Median over ``blocks`` of the mean time of ``calls`` calls (call(i) for i in range(calls)), in us."""
    for i in range(min(calls, 50)):  # warm up caches and lazy set-up
        call(i)
    times = []
    for _ in range(blocks):
        t0 = time.perf_counter()
        for i in range(calls):
            call(i)
        times.append((time.perf_counter() - t0) / calls)
    return statistics.median(times) * 1e6


def batch_rate(run: Callable[[], object], n: int, repeats: int) -> float:
    """Points per second: ``n`` over the median time of ``repeats`` runs (after one warm-up run)."""
    run()
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        run()
        times.append(time.perf_counter() - t0)
    return n / statistics.median(times)


def online_update_us(net: FuzzyNetwork, pts: list[tuple[float, ...]], calls: int, blocks: int) -> float:
    """``net.with_weights(w_i).evaluate(*x_i)`` per call (us): a new confidence matrix every call.

    The matrices are prepared beforehand (small seeded perturbations of the network's own), so only
    the update and the evaluation are timed.
    """
    rng = np.random.default_rng(0)
    ws = [net.weights + 0.01 * rng.random(net.weights.shape) for _ in range(min(calls, 64))]
    with_weights = net.with_weights

    def call(i: int) -> object:
        return with_weights(ws[i % len(ws)]).evaluate(*pts[i % len(pts)])

    return per_call_us(call, calls, blocks)


def load_network(name: str) -> FuzzyNetwork:
    return network_from_spec(load_spec(resolve(name, "rulebases"), expect="rulebase").spec)


def hierarchy_us(calls: int, blocks: int, seed: int) -> tuple[float, float]:
    """(``h.evaluate`` us, ``h.with_weight_blocks(b).evaluate`` us) for the shipped Tables 5.4 x 5.5."""
    a, b = (load_network(n) for n in ("table-5.4", "table-5.5"))
    h = Hierarchy(a, b, (-5.0, 5.0))
    pts = np.concatenate([sample(a, calls, seed), sample(b, calls, seed + 1)], axis=1)
    pts_list = [tuple(float(v) for v in r) for r in pts]
    rng = np.random.default_rng(0)
    bs = [[w + 0.01 * rng.random(w.shape) for w in h.weight_blocks] for _ in range(64)]
    evaluate, update = h.evaluate, h.with_weight_blocks
    t_eval = per_call_us(lambda i: evaluate(*pts_list[i]), calls, blocks)
    t_online = per_call_us(lambda i: update(bs[i % 64]).evaluate(*pts_list[i]), calls // 4, blocks)
    return t_eval, t_online


def sample(net: FuzzyNetwork, n: int, seed: int) -> np.ndarray:
    rng = np.random.default_rng(seed)
    return np.stack([rng.uniform(p.lo, p.hi, n) for p in net.inputs], axis=1)


def row(label: str, value: str, note: str = "") -> None:
    print(f"  {label:<44} {value:>16}  {note}")


def verdict(ok: bool) -> str:
    return "ok" if ok else "MISSED"


def main(argv: list[str] | None = None) -> int:
    print(machine_line(), flush=True)
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--rulebase", default="table-5.1-supervised", help="rule-base file or shipped name")
    ap.add_argument("--batch", type=int, default=100_000, help="points in the batch rows")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--quick", action="store_true", help="fewer repeats (a smoke run)")
    ap.add_argument("--check", action="store_true", help="exit 1 if a target is missed")
    args = ap.parse_args(argv)

    loaded = load_spec(resolve(args.rulebase, "rulebases"), expect="rulebase")
    net = network_from_spec(loaded.spec)
    n_single = 1000
    pts = sample(net, n_single, args.seed)
    pts_list = [tuple(float(v) for v in r) for r in pts]
    pts_1 = [pts[i : i + 1].copy() for i in range(n_single)]
    X = sample(net, args.batch, args.seed + 1)
    blocks, repeats = (5, 3) if args.quick else (40, 9)

    try:
        import fuzzylite as fl
    except ImportError:
        fl = None

    versions = f"python {platform.python_version()}, numpy {np.__version__}"
    if fl is not None:
        versions += f", pyfuzzylite {fl.__version__}"
    print(
        f"inference benchmark: {loaded.spec.name} ({net.n_inputs} inputs, {net.n_cells} cells, "
        f"{int(net.mask.sum())} listed consequents); {versions}"
    )

    evaluate = net.evaluate
    t_eval = per_call_us(lambda i: evaluate(*pts_list[i]), n_single, blocks)
    t_fwd1 = per_call_us(lambda i: net.forward(pts_1[i]), n_single // 4, blocks)
    r_batch = batch_rate(lambda: net.forward(X), len(X), repeats)
    t_online = online_update_us(net, pts_list, n_single // 4, blocks)
    print("nfgrip")
    row(
        "single point, net.evaluate (plain Python)",
        f"{t_eval:.2f} us",
        f"target <= {SINGLE_MAX_US:g} us: {verdict(t_eval <= SINGLE_MAX_US)}",
    )
    row("single point, net.forward on (1, n)", f"{t_fwd1:.1f} us")
    row(
        f"batch, net.forward on {len(X):,} points",
        f"{r_batch:,.0f} pts/s",
        f"({len(X) / r_batch * 1e3:.1f} ms)",
    )
    row("on-line update, net.with_weights(w).evaluate", f"{t_online:.2f} us")
    t_h, t_h_online = hierarchy_us(n_single, blocks, args.seed)
    row("hierarchy 5.4 x 5.5: h.evaluate", f"{t_h:.2f} us")
    row("hierarchy: with_weight_blocks(b).evaluate", f"{t_h_online:.2f} us")

    ok = t_eval <= SINGLE_MAX_US
    if fl is None:
        print("pyfuzzylite not installed: run this script with the peer venv (.ci/peer creates it)")
        return 1 if args.check and not ok else 0

    engine: Any = fl.FllImporter().from_string(to_fll(net, name=loaded.spec.name, description=loaded.spec.source))
    inputs = [engine.input_variable(name) for name in net.input_names]
    output = engine.output_variable(net.output_name)

    def fl_point(i: int) -> object:
        for var, v in zip(inputs, pts_list[i], strict=True):
            var.value = v
        engine.process()
        return output.value

    def fl_batch() -> object:
        for var, col in zip(inputs, X.T, strict=True):
            var.value = col
        engine.process()
        return output.value

    t_fl = per_call_us(fl_point, 50, max(3, blocks // 4))
    r_fl = batch_rate(fl_batch, len(X), max(3, repeats // 3))
    y_fl = np.asarray(fl_batch(), dtype=float).reshape(-1)
    diff = float(np.max(np.abs(y_fl - net.forward(X))))
    print("pyfuzzylite (the exported FLL)")
    row("single point, set inputs + process()", f"{t_fl:.1f} us")
    row(
        f"batch, vectorised process() on {len(X):,} points",
        f"{r_fl:,.0f} pts/s",
        f"({len(X) / r_fl * 1e3:.1f} ms)",
    )
    row("max |pyfuzzylite - nfgrip| on the batch", f"{diff:.2e}")

    single_ratio = t_fl / t_eval
    batch_ratio = r_batch / r_fl
    print("ratios (nfgrip faster by)")
    row(
        "single point: evaluate vs pyfuzzylite",
        f"{single_ratio:,.0f}x",
        f"target >= {SINGLE_MIN_RATIO:g}x: {verdict(single_ratio >= SINGLE_MIN_RATIO)}",
    )
    row("single point: forward (1, n) vs pyfuzzylite", f"{t_fl / t_fwd1:,.0f}x")
    row(
        "batch: forward vs pyfuzzylite",
        f"{batch_ratio:,.1f}x",
        f"target >= {BATCH_MIN_RATIO:g}x: {verdict(batch_ratio >= BATCH_MIN_RATIO)}",
    )
    ok = ok and single_ratio >= SINGLE_MIN_RATIO and batch_ratio >= BATCH_MIN_RATIO and diff <= 1e-9
    return 1 if args.check and not ok else 0


if __name__ == "__main__":
    sys.exit(main())
