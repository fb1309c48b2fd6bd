"""Start-up time of the command line (shell scripts in CI call nfgrip many times).

    python benchmarks/bench_startup.py

Median of 7 whole-process runs of each command, beside `python -c pass`; targets (issue 12):
`--version` and `--help` <= 0.15 s, `validate` of one file <= 0.25 s.
"""

from __future__ import annotations

import shutil
import statistics
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
TARGETS = {"--version": 0.15, "--help": 0.15, "validate": 0.25}


def timed(cmd: list[str], runs: int = 7) -> float:
    times = []
    for _ in range(runs):
        t0 = time.perf_counter()
        subprocess.run(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, check=False)
        times.append(time.perf_counter() - t0)
    return statistics.median(times)


def main() -> int:
    exe = shutil.which("nfgrip")
    base = [exe] if exe else [sys.executable, "-m", "nfgrip_cli"]
    rows = [
        ("python -c pass", [sys.executable, "-c", "pass"], None),
        ("nfgrip --version", [*base, "--version"], TARGETS["--version"]),
        ("nfgrip --help", [*base, "--help"], TARGETS["--help"]),
        (
            "nfgrip validate (one rule base)",
            [*base, "validate", str(ROOT / "rulebases" / "table-5.1-supervised.yaml")],
            TARGETS["validate"],
        ),
    ]
    for label, cmd, target in rows:
        t = timed(cmd)
        verdict = "" if target is None else f"target <= {target:g} s: {'ok' if t <= target else 'MISSED'}"
        print(f"  {label:<34} {t:6.3f} s  {verdict}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
