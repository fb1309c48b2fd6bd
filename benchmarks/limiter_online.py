"""Section 5.6.4 on-line: controller (2) of Figure 5.21 learned for the chapter's 45 minutes, 5 seeds per start.

    python benchmarks/limiter_online.py        # about 4-5 minutes on one core

Controller (1) is the printed hierarchy of Tables 5.4/5.5 (frozen); controller (2) starts from the printed
Table 5.6 or uniform (every output set allowed, confidences 0.25: |a_max| = 7.5 m/s^2 everywhere) and
learns with training/limiter-standard.yaml's constants on the standard pattern (257 interactions of
10.5 s). Judged greedy (LimiterController, as `nfgrip simulate` runs it) on the standard pattern and on
two conditions never trained on (unseen_setup of benchmarks/section56_online.py): held, the
acceleration-phase slip, the path error and lag, against the printed Table 5.6 and against no limiter.
Then the speed: seconds per simulated minute for B = 1 and B = 20.
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

if __package__ in (None, ""):
    sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
    sys.path.insert(0, str(Path(__file__).resolve().parent))

import numpy as np  # noqa: E402
from machine import machine_line  # noqa: E402
from section56_online import unseen_setup  # noqa: E402

from nfgrip_cli.build import load_controller, setup_from_scenario, training_config  # noqa: E402
from nfgrip_cli.experiments.grid import run_grid  # noqa: E402
from nfgrip_cli.learn.confidences import from_scratch  # noqa: E402
from nfgrip_cli.learn.limiter import train_limiter  # noqa: E402
from nfgrip_cli.resources import resolve  # noqa: E402
from nfgrip_cli.sim.controllers import LimiterController  # noqa: E402
from nfgrip_cli.specs import load_spec  # noqa: E402

SEEDS = list(range(5))
UNSEEN = ((0.09, 24.0), (0.12, 18.0))


def judge(setup, controllers):  # type: ignore[no-untyped-def]
    g = run_grid({"s": setup}, controllers, [0])
    m = [g.metrics[("s", c)] for c in controllers]
    return {
        "held": np.array([bool(x.held[0]) for x in m]),
        "acc": np.array([x.phase_slip_mm["acceleration"][0] for x in m]),
        "path": np.array([x.path_error_m_s[0] for x in m]),
        "lag": np.array([x.path_lag_m[0] for x in m]),
    }


def show(label: str, r) -> None:  # type: ignore[no-untyped-def]
    def span(a):  # type: ignore[no-untyped-def]
        return f"{a.mean():.2f} ({a.min():.2f}-{a.max():.2f})" if a.size > 1 else f"{a[0]:.2f}"

    print(
        f"    {label:<22} held {int(r['held'].sum())}/{r['held'].size}, acceleration slip {span(r['acc'])} mm, "
        f"path error {span(r['path'])} m/s, lag {span(r['lag'])} m",
        flush=True,
    )


def main() -> int:
    print(machine_line(), flush=True)
    spec = load_spec(Path(__file__).resolve().parents[1] / "training" / "limiter-standard.yaml", expect="training")
    cfg, _, _ = training_config(spec.spec)
    setup = cfg.source.setup  # type: ignore[union-attr]
    n = cfg.source.interactions  # type: ignore[union-attr]
    std_spec = load_spec(resolve("standard", "scenarios")).spec
    conditions = {"standard (trained on)": setup_from_scenario(std_spec)}
    conditions |= {f"{m * 1000:.0f} g, +-{a:.0f} m/s^2 (unseen)": unseen_setup(std_spec, m, a) for m, a in UNSEEN}
    lc = load_controller("limiter-5.6")
    h = lc.controller.controller  # controller (1): the printed hierarchy
    refs = {"no limiter": {"x": h}, "printed Table 5.6": {"x": lc.controller}}
    starts = {"printed Table 5.6": lc.limiter, "uniform": from_scratch(lc.limiter, "uniform", consequents="all")}
    learned = {}
    for name, start in starts.items():
        t0 = time.time()
        res = train_limiter([lc.model] * len(SEEDS), start, lambda i: setup, n, cfg.limiter, SEEDS)
        wall = time.time() - t0
        learned[name] = {str(b): LimiterController(h, m, f"learned {b}") for b, m in enumerate(res.models)}
        late = np.array([log.held for log in res.logs[-20:]]).mean()
        print(
            f"start {name}: {n} interactions x {len(SEEDS)} seeds in {wall:.0f} s; held during the last 20 "
            f"(exploring) {late:.2f}; diverged {int(res.state.diverged.sum())}",
            flush=True,
        )
        if name == "uniform":
            lim0 = {"x": LimiterController(h, start, "uniform start")}
            refs["uniform start (untrained)"] = lim0
    for cname, s in conditions.items():
        print(cname, flush=True)
        for label, ctrls in refs.items():
            show(label, judge(s, ctrls))
        for name, ctrls in learned.items():
            show(f"learned from {name.split()[0]}", judge(s, ctrls))
    for B in (1, 20):
        k = 3
        t0 = time.time()
        train_limiter([lc.model] * B, lc.limiter, lambda i: setup, k, cfg.limiter, list(range(B)))
        wall = time.time() - t0
        print(
            f"speed B={B}: {wall / (k * setup.duration_s / 60):.2f} s per simulated minute "
            f"({wall / (k * setup.duration_s / 60) / B:.3f} per learner)",
            flush=True,
        )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
