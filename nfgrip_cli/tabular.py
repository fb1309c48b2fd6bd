"""CSV tables in and out: every problem names the file, the line and the column.

A header cell is a column name, optionally followed by its unit in brackets: ``slip``,
``slip [mm/s]`` or ``slip (mm/s)``.  When a unit is given it must match the expected one.
"""

from __future__ import annotations

import csv
import io
import math
import re
from collections import Counter
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .errors import DataError
from .io import NotRegularFile, read_regular

MAX_CSV_BYTES = 32 * 1024 * 1024  # README, "Limits": what one CSV may hold, read in bounded memory
MAX_CSV_ROWS = 1_000_000
MAX_CSV_COLUMNS = 1000
MAX_CSV_CELLS = 5_000_000

_HEADER = re.compile(r"^\s*([^\[\](]+?)\s*(?:[\[(]\s*([^\])]*?)\s*[\])])?\s*$")


@dataclass
class CsvTable:
    path: Path
    header: list[str]  # raw header cells
    names: list[str]  # column names without units
    units: list[str | None]
    rows: list[list[str]]  # raw cells, for pass-through
    line_numbers: list[int]  # 1-based file line of each row

    def column(self, name: str) -> int:
        return self.names.index(name)

    def floats(self, name: str, lo: float | None = None, hi: float | None = None) -> np.ndarray:
        j = self.column(name)
        out = np.empty(len(self.rows))
        for i, row in enumerate(self.rows):
            cell = row[j].strip()
            try:
                v = float(cell)
            except ValueError:
                raise DataError(
                    f"{self.path}:{self.line_numbers[i]}: column {self.header[j]!r}: {cell!r} is not a number"
                ) from None
            if math.isnan(v) or math.isinf(v):
                raise DataError(
                    f"{self.path}:{self.line_numbers[i]}: column {self.header[j]!r}: {cell!r} is not finite"
                )
            if (lo is not None and v < lo) or (hi is not None and v > hi):
                raise DataError(
                    f"{self.path}:{self.line_numbers[i]}: column {self.header[j]!r}: {v:g} is outside "
                    f"the range [{lo:g}, {hi:g}]"
                )
            out[i] = v
        return out


def read_csv(path: str | Path, required: Sequence[str] = (), units: Mapping[str, str] | None = None) -> CsvTable:
    p = Path(path)
    try:
        if not p.exists():
            raise DataError(f"{p}: no such file")
        if p.is_dir():
            raise DataError(f"{p}: is a directory, not a CSV file")
        raw = read_regular(p, MAX_CSV_BYTES)  # a regular file only (a FIFO would block), read bounded
    except NotRegularFile as e:
        raise DataError(f"{p}: is {e.what}, not a regular CSV file") from None
    except OSError as e:
        raise DataError(f"{p}: cannot read: {e.strerror}") from None
    if len(raw) > MAX_CSV_BYTES:
        raise DataError(f"{p}: larger than {MAX_CSV_BYTES // (1024 * 1024)} MiB, the limit for a CSV file")
    try:
        text = raw.decode("utf-8-sig")
    except UnicodeDecodeError as e:
        raise DataError(f"{p}: not UTF-8 text ({e.reason} at byte {e.start})") from None
    del raw
    if not text.strip():
        raise DataError(f"{p}: file is empty (expected a header line with columns {', '.join(required)})")
    reader = csv.reader(io.StringIO(text))
    records: list[tuple[int, list[str]]] = []
    cells = 0
    try:
        for row in reader:  # reader.line_num is the line where the record *ended*; fine for one-line records
            if not any(c.strip() for c in row) or row[0].lstrip().startswith("#"):
                continue
            if len(row) > MAX_CSV_COLUMNS:
                raise DataError(f"{p}:{reader.line_num}: {len(row):,} cells, above the limit of {MAX_CSV_COLUMNS:,}")
            if len(records) > MAX_CSV_ROWS:
                raise DataError(f"{p}:{reader.line_num}: more than {MAX_CSV_ROWS:,} data rows, the limit")
            cells += len(row)
            if cells > MAX_CSV_CELLS:
                raise DataError(f"{p}:{reader.line_num}: more than {MAX_CSV_CELLS:,} cells, the limit")
            records.append((reader.line_num, row))
    except csv.Error as e:
        raise DataError(f"{p}:{reader.line_num}: malformed CSV: {e}") from None
    del text
    if not records:
        raise DataError(f"{p}: no header line")
    hline, header = records[0]
    names: list[str] = []
    hunits: list[str | None] = []
    for j, cell in enumerate(header):
        m = _HEADER.match(cell)
        if not m:
            raise DataError(f"{p}:{hline}: column {j + 1}: cannot read header cell {cell!r}")
        names.append(m.group(1))
        hunits.append(m.group(2))
    counts = Counter(names)  # linear in the columns (a list's count() per name was quadratic)
    for dup in sorted(n for n, c in counts.items() if c > 1):
        raise DataError(f"{p}:{hline}: column {dup!r} appears more than once")
    missing = [n for n in required if n not in counts]
    if missing:
        raise DataError(f"{p}:{hline}: missing column(s) {', '.join(missing)} (found: {', '.join(names)})")
    for n, u in (units or {}).items():
        if n in names:
            got = hunits[names.index(n)]
            if got is not None and u and got != u:
                raise DataError(f"{p}:{hline}: column {n!r} is in {got!r}, expected {u!r}")
    rows: list[list[str]] = []
    lines: list[int] = []
    for line_no, r in records[1:]:
        if len(r) != len(header):
            raise DataError(f"{p}:{line_no}: {len(r)} cells, but the header has {len(header)} columns")
        rows.append(r)
        lines.append(line_no)
    if not rows:
        raise DataError(f"{p}: header only, no data rows")
    return CsvTable(p, header, names, hunits, rows, lines)


def to_csv(header: Sequence[str], rows: Sequence[Sequence[object]]) -> str:
    return csv_rows([header]) + csv_rows(rows)


def csv_rows(rows: Sequence[Sequence[object]]) -> str:
    """Rows as CSV lines (no header): for writing a long table in chunks."""
    buf = io.StringIO()
    csv.writer(buf, lineterminator="\n").writerows(rows)
    return buf.getvalue()


def fmt_float(x: float) -> str:
    """Shortest round-trip representation: byte-identical output for identical numbers."""
    return repr(float(x))
