"""Closed-loop simulation speed: one rollout (B=1) and a batch of seeded rollouts, against real time.

    python benchmarks/bench_sim.py            # from the repo root
    python benchmarks/bench_sim.py --check    # exit 1 when a target is missed

Scenario ``standard`` (10.5 s) under ``table-5.1-supervised`` unless ``--scenario``/``--rulebase`` say
otherwise; the controller is ``network_controller(net)`` (``net.evaluate`` for B=1, ``net.forward``
for a batch). Rows:

* B=1 rollout: median wall time of several runs, times faster than real time (simulated seconds per
  wall second), cost per control step; target >= 500x real time (<= 20 ms per 10 s simulated);
* the same rollout with the exact macro step off, and on the array backend, for reference (these show
  where the speed comes from; the results are the same, see tests/test_rollout.py);
* batch: ``--batch`` (default 1,000) seeded rollouts in one ``rollout`` call, with a force-sensor
  noise fault so that the seeds matter: aggregate times faster than real time
  (``batch * simulated seconds / wall``) and cost per control step; target >= 20,000x.

Kernels against numpy, side by side: a batch (and the array backend) runs the exact batched inference and
the plant on the compiled kernels of ``nfgrip_cli/sim/kernels.py`` unless ``NFGRIP_NO_JIT=1``, which runs
the numpy code (the reference, the code before the kernels). Each side-by-side row is timed on both,
interleaved (kernels, numpy, kernels, ...; the machine may be shared: the best and the median of the
repeats), the ratio numpy / kernels printed (target >= 2x for the batch) and the traces checked equal,
array for array. B = 1 runs the plain-Python scalar path either way (no kernels: a ratio near 1).

Wall times include building the simulator (precomputing the per-step inputs) and recording the trace.
"""

from __future__ import annotations

import argparse
import contextlib
import dataclasses
import os
import platform
import statistics
import sys
import time
from collections.abc import Callable, Iterator
from pathlib import Path

if __package__ in (None, ""):  # run as a script: make the repo's package importable without installing
    sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import numpy as np  # noqa: E402
from machine import cpu, machine_line  # noqa: E402

from nfgrip_cli.build import network_from_spec, setup_from_scenario  # noqa: E402
from nfgrip_cli.plant.sensors import Fault  # noqa: E402
from nfgrip_cli.resources import resolve  # noqa: E402
from nfgrip_cli.sim import Controller, Sim, SimSetup, Trace, rollout  # noqa: E402
from nfgrip_cli.sim.controllers import network_controller  # noqa: E402
from nfgrip_cli.specs import load_spec  # noqa: E402

SINGLE_MIN_X = 500.0
BATCH_MIN_X = 20_000.0
KERNEL_MIN_RATIO = 2.0  # the batch on the kernels against numpy


@contextlib.contextmanager
def backend(jit: bool) -> Iterator[None]:
    """Run on the kernels (``jit``) or on numpy (``NFGRIP_NO_JIT=1``), the environment restored after."""
    old = os.environ.get("NFGRIP_NO_JIT")
    os.environ["NFGRIP_NO_JIT"] = "0" if jit else "1"
    try:
        yield
    finally:
        if old is None:
            del os.environ["NFGRIP_NO_JIT"]
        else:
            os.environ["NFGRIP_NO_JIT"] = old


def side_by_side(run: Callable[[], Trace], repeats: int) -> tuple[dict[bool, list[float]], dict[bool, Trace]]:
    """Wall times (s) of ``repeats`` runs on the kernels and on numpy, interleaved, after one warm-up run of
    each (which compiles or loads the kernels), and each backend's last trace."""
    times: dict[bool, list[float]] = {True: [], False: []}
    traces: dict[bool, Trace] = {}
    for jit in (True, False):
        with backend(jit):
            traces[jit] = run()
    for _ in range(repeats):
        for jit in (True, False):
            with backend(jit):
                t0 = time.perf_counter()
                traces[jit] = run()
                times[jit].append(time.perf_counter() - t0)
    return times, traces


def same_trace(a: Trace, b: Trace) -> bool:
    """Every array of two traces equal (``array_equal``, NaN equal to NaN)."""
    return all(
        np.array_equal(np.asarray(getattr(a, f.name)), np.asarray(getattr(b, f.name)), equal_nan=True)
        for f in dataclasses.fields(a)
    )


def ratio_rows(times: dict[bool, list[float]], scale: float, same: bool) -> float:
    """Print the kernels' and numpy's rows (times real time for ``scale`` simulated seconds); return the
    ratio of the medians, numpy / kernels."""
    best = {j: min(t) for j, t in times.items()}
    med = {j: statistics.median(t) for j, t in times.items()}
    for jit, name in ((True, "kernels"), (False, "numpy (NFGRIP_NO_JIT=1)")):
        row(
            f"{name}: wall median / best",
            f"{med[jit] * 1e3:.1f} ms",
            f"/ {best[jit] * 1e3:.1f} ms: {scale / med[jit]:,.0f}x real time ({scale / best[jit]:,.0f}x best)",
        )
    ratio = med[False] / med[True]
    row(
        "numpy / kernels (median; best)",
        f"{ratio:.2f}x",
        f"({best[False] / best[True]:.2f}x); traces identical: {'yes' if same else 'NO'}",
    )
    return ratio


def timed(run: Callable[[], Trace], repeats: int) -> tuple[float, Trace]:
    """Median wall time (s) of ``repeats`` runs after one warm-up run, and the last trace."""
    tr = run()
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        tr = run()
        times.append(time.perf_counter() - t0)
    return statistics.median(times), tr


def row(label: str, value: str, note: str = "") -> None:
    print(f"  {label:<46} {value:>14}  {note}")


def verdict(ok: bool) -> str:
    return "PASS" if ok else "FAIL"


def macro_share(setup: SimSetup, control: Controller, batch: int, rng: np.random.Generator) -> float:
    """Share of the control periods the simulator advanced by the exact macro step."""
    sim = Sim(setup, batch, rng)
    res = sim.reset()
    while not res.done:
        res = sim.step(control(res.readings))
    return sim.macro_periods / sim.n_steps


def main(argv: list[str] | None = None) -> int:
    print(machine_line(), flush=True)
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--scenario", default="standard", help="scenario file or shipped name")
    ap.add_argument("--rulebase", default="table-5.1-supervised", help="rule-base file or shipped name")
    ap.add_argument("--batch", type=int, default=1000, help="rollouts in the batch row")
    ap.add_argument("--noise-mn", type=float, default=20.0, help="force-sensor noise of the batch row, mN")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--quick", action="store_true", help="fewer repeats (a smoke run)")
    ap.add_argument("--check", action="store_true", help="exit 1 if a target is missed")
    args = ap.parse_args(argv)

    scenario = load_spec(resolve(args.scenario, "scenarios"), expect="scenario").spec
    rulebase = load_spec(resolve(args.rulebase, "rulebases"), expect="rulebase").spec
    setup = setup_from_scenario(scenario)
    net = network_from_spec(rulebase)
    control = network_controller(net)
    single_reps, batch_reps = (3, 1) if args.quick else (15, 5)

    print(
        f"simulation benchmark: scenario {scenario.name}, rule base {rulebase.name}; "
        f"python {platform.python_version()}, numpy {np.__version__}; {cpu()}"
    )
    t1, tr1 = timed(lambda: rollout(setup, control), single_reps)
    sim_s, steps = tr1.end_s, tr1.t_s.size
    x1 = sim_s / t1
    share = macro_share(setup, control, 1, np.random.default_rng(args.seed))
    print(f"B=1 ({sim_s:g} s simulated, {steps} control steps of {setup.control_period_s * 1e3:g} ms)")
    row(
        "rollout wall time (median)",
        f"{t1 * 1e3:.2f} ms",
        f"{t1 / sim_s * 10e3:.2f} ms per 10 s simulated",
    )
    row(
        "times faster than real time",
        f"{x1:,.0f}x",
        f"target >= {SINGLE_MIN_X:g}x: {verdict(x1 >= SINGLE_MIN_X)}",
    )
    row("per control step", f"{t1 / steps * 1e6:.1f} us", f"({share:.0%} of periods by the exact macro step)")
    t_sub, _ = timed(lambda: rollout(setup, control, macro_steps=False), max(1, single_reps // 3))
    with backend(False):
        t_arr, _ = timed(lambda: rollout(setup, control, scalar=False), max(1, single_reps // 3))
    row("reference: without the macro step", f"{sim_s / t_sub:,.0f}x", f"({t_sub * 1e3:.1f} ms)")
    row("reference: array backend (numpy, B=1)", f"{sim_s / t_arr:,.0f}x", f"({t_arr * 1e3:.1f} ms)")
    times1, traces1 = side_by_side(lambda: rollout(setup, control), single_reps)
    print("B=1, side by side (the plain-Python scalar path either way: the kernels are the array backend's)")
    ratio_1 = ratio_rows(times1, sim_s, same_trace(traces1[True], traces1[False]))
    times_a, traces_a = side_by_side(lambda: rollout(setup, control, scalar=False), max(1, single_reps // 3))
    print("B=1 on the array backend, side by side")
    ratio_rows(times_a, sim_s, same_trace(traces_a[True], traces_a[False]))

    B = args.batch
    noisy = dataclasses.replace(setup, faults=(*setup.faults, Fault("force", "noise", args.noise_mn)))
    seed = args.seed
    timesb, tracesb = side_by_side(
        lambda: rollout(noisy, control, batch=B, rng=np.random.default_rng(seed)), batch_reps
    )
    trb = tracesb[True]
    tb = statistics.median(timesb[True])
    xb = B * trb.end_s / tb
    share_b = macro_share(noisy, control, B, np.random.default_rng(args.seed))
    distinct = len({trb.voltage_v[i].tobytes() for i in range(B)})
    print(f"batch B={B:,} (force noise {args.noise_mn:g} mN: {distinct:,} distinct voltage traces), side by side")
    same_b = same_trace(tracesb[True], tracesb[False])
    ratio_b = ratio_rows(timesb, B * trb.end_s, same_b)
    row(
        "aggregate times faster than real time (kernels)",
        f"{xb:,.0f}x",
        f"target >= {BATCH_MIN_X:,.0f}x: {verdict(xb >= BATCH_MIN_X)}",
    )
    row(
        "kernels against numpy, batch (median)",
        f"{ratio_b:.2f}x",
        f"target >= {KERNEL_MIN_RATIO:g}x: {verdict(ratio_b >= KERNEL_MIN_RATIO)}",
    )
    row(
        "per control step (whole batch, kernels)",
        f"{tb / steps * 1e6:.0f} us",
        f"({tb / steps / B * 1e9:.0f} ns per element; {share_b:.0%} by the macro step)",
    )
    print(f"summary: numpy / kernels (median wall) = {ratio_1:.2f}x at B=1, {ratio_b:.2f}x at B={B:,}; {cpu()}")
    ok = x1 >= SINGLE_MIN_X and xb >= BATCH_MIN_X and ratio_b >= KERNEL_MIN_RATIO and same_b
    print(f"overall: {verdict(ok)}")
    return 1 if args.check and not ok else 0


if __name__ == "__main__":
    sys.exit(main())
