"""Start-up time of the command line (shell scripts in CI call nfgrip many times).

    python benchmarks/bench_startup.py [--runs N]

Each command is run as a whole process (`python -m nfgrip_cli ...` from the repository root, so the
checkout's package is the one measured), round robin with `python -c pass` so that a change of the
machine's load hits every row alike; the median of N runs (default 9) of each is printed in seconds and
as a ratio to `python -c pass`. Targets (issue 18, item 7), as ratios in one run: `--version` <= 6x,
`validate` of one rule base <= 12x; `--help` is printed beside them (it needs typer, not rich or pydantic).
"""

from __future__ import annotations

import argparse
import statistics
import subprocess
import sys
import time
from pathlib import Path

from machine import machine_line

ROOT = Path(__file__).resolve().parents[1]
TARGETS = {"nfgrip --version": 6.0, "nfgrip validate (one rule base)": 12.0}


def commands() -> dict[str, list[str]]:
    cli = [sys.executable, "-m", "nfgrip_cli"]
    return {
        "python -c pass": [sys.executable, "-c", "pass"],
        "nfgrip --version": [*cli, "--version"],
        "nfgrip --help": [*cli, "--help"],
        "nfgrip validate (one rule base)": [*cli, "validate", str(ROOT / "rulebases" / "table-5.1-supervised.yaml")],
    }


def once(cmd: list[str]) -> float:
    t0 = time.perf_counter()
    subprocess.run(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, check=True, cwd=ROOT)
    return time.perf_counter() - t0


def main() -> int:
    print(machine_line(), flush=True)
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=9, help="runs of each command (median)")
    runs = parser.parse_args().runs
    cmds = commands()
    for cmd in cmds.values():  # warm the file cache and the bytecode
        once(cmd)
    times: dict[str, list[float]] = {label: [] for label in cmds}
    for _ in range(runs):
        for label, cmd in cmds.items():
            times[label].append(once(cmd))
    median = {label: statistics.median(ts) for label, ts in times.items()}
    base = median["python -c pass"]
    missed = 0
    print(f"median of {runs} whole-process runs each, round robin; ratios to `python -c pass`")
    for label, t in median.items():
        target = TARGETS.get(label)
        verdict = ""
        if target is not None:
            ok = t / base <= target
            missed += not ok
            verdict = f"target <= {target:g}x: {'ok' if ok else 'MISSED'}"
        print(f"  {label:<34} {t:6.3f} s  {t / base:5.1f}x  {verdict}")
    return 1 if missed else 0


if __name__ == "__main__":
    raise SystemExit(main())
