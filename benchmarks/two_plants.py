"""The two plants' verdicts side by side, claim by claim, from two existing ``reproduce`` reports.

    nfgrip reproduce figure-5.10 figure-5.11 --quick --seeds 2 --out report-nfgrip
    nfgrip reproduce figure-5.10 figure-5.11 --quick --seeds 2 --plant mujoco --out report-mujoco
    python benchmarks/two_plants.py report-nfgrip report-mujoco [--out two-plants.md]

Prints (or writes, atomically) the Markdown side-by-side that ``nfgrip reproduce --plant nfgrip --plant
mujoco --out DIR`` writes in DIR/README.md (one run for both plants; the same code,
:func:`nfgrip_cli.report.two_plants.side_by_side`): the claims that agree and differ, per claim the verdict
on each plant, every condition's value with its 95 % intervals on each (✓ where it holds, ≠ where the
plants differ). A missing or malformed report is a one-line error, exit 2.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

if __package__ in (None, ""):
    sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from nfgrip_cli.errors import InputError  # noqa: E402
from nfgrip_cli.io import check_destination, write_text  # noqa: E402
from nfgrip_cli.report.two_plants import load_report, side_by_side  # noqa: E402


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("report_a", help="a reproduce report's folder (or its report.json)")
    ap.add_argument("report_b", help="the other report")
    ap.add_argument("--out", help="write the table here (Markdown) instead of printing it")
    args = ap.parse_args(argv)
    try:
        table = side_by_side(load_report(args.report_a), load_report(args.report_b))
        if args.out:
            write_text(check_destination(Path(args.out), "--out"), table)
        else:
            sys.stdout.write(table)
    except InputError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
