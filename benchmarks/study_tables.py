"""The README's "Learning studies" tables, from the folders ``nfgrip study`` wrote.

    nfgrip study eta-sigma --out s/eta-sigma        # ... and fault-onset, hybrid-transfer, accel-threshold
    python benchmarks/study_tables.py s/eta-sigma s/fault-onset s/hybrid-transfer s/accel-threshold

Prints, per study, one Markdown table of its summary.csv: the grid's fields, then the columns asked for
below (the mean over the seeds and its percentile-bootstrap 95 % interval), then its selection, if any.
Nothing is typed into the README by hand.
"""

from __future__ import annotations

import csv
import math
import sys
from pathlib import Path

COLUMNS = {
    "eta-sigma": ["held_5", "held_fraction", "diverged"],
    "fault-onset": ["healthy_held", "held_1", "held_2", "held_5", "held_8"],
    "hybrid-transfer": ["held_2", "held_5", "held_fraction"],
    "accel-threshold": ["standard: held", "standard: accel_slip_mm"],
}
"""study -> the columns its table shows"""


def _num(text: str) -> float:
    return float(text) if text else math.nan


def _cell(r: dict[str, str], col: str) -> str:
    m, lo, hi = (_num(r[f"{col}.{k}"]) for k in ("mean", "mean_lo", "mean_hi"))
    if not math.isfinite(m):
        return "–"
    return f"{m:.3g}" if lo == hi == m else f"{m:.3g} [{lo:.3g}, {hi:.3g}]"


def table(folder: Path) -> str:
    head = (folder / "README.md").read_text(encoding="utf-8").splitlines()[0]  # "# Study `name`"
    name = head.split("`")[1] if head.count("`") >= 2 else folder.name
    rows = list(csv.DictReader((folder / "summary.csv").open()))
    cols = COLUMNS.get(name) or [k[: -len(".mean")] for k in rows[0] if k.endswith(".mean")][:4]
    first = list(rows[0]).index("seeds")
    fields = list(rows[0])[:first]
    out = [f"`{name}` (`nfgrip study {name}`):", ""]
    if name == "accel-threshold":
        return "\n".join(out + _band(rows, fields)) + "\n"
    out.append("| " + " | ".join([*fields, "seeds", *cols]) + " |")
    out.append("|" + "---|" * (len(fields) + 1 + len(cols)))
    for r in rows:
        out.append("| " + " | ".join([*(r[f] for f in fields), r["seeds"], *(_cell(r, c) for c in cols)]) + " |")
    return "\n".join(out) + "\n"


def _band(rows: list[dict[str, str]], fields: list[str]) -> list[str]:
    """accel-threshold as one row per (block height, mass) where some controller holds and slips in the
    acceleration phases (the slip band), a column per controller: its slip in mm ("drop": not held)."""
    inits = list(dict.fromkeys(r[fields[2]] for r in rows))
    cells: dict[tuple[str, str], dict[str, dict[str, str]]] = {}
    for r in rows:
        cells.setdefault((r[fields[0]], r[fields[1]]), {})[r[fields[2]]] = r
    out = ["| " + " | ".join([fields[0], fields[1], *inits]) + " |", "|" + "---|" * (2 + len(inits))]
    for (a, m), by in cells.items():
        held = [_num(x["standard: held.mean"]) == 1 for x in by.values()]
        slip = [_num(x["standard: accel_slip_mm.mean"]) for x in by.values()]
        if not any(h and s > 0 for h, s in zip(held, slip, strict=True)):
            continue
        shown = [
            _cell(by[i], "standard: accel_slip_mm") if _num(by[i]["standard: held.mean"]) == 1 else "drop"
            for i in inits
        ]
        out.append("| " + " | ".join([a, m, *shown]) + " |")
    return out


def main(folders: list[str]) -> None:
    for f in folders:
        print(table(Path(f)))


if __name__ == "__main__":
    main(sys.argv[1:])
