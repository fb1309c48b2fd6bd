"""The verdicts of two ``reproduce`` reports side by side, claim by claim (the two plants' answers).

:func:`load_report` reads a report folder's (or file's) ``report.json``; :func:`side_by_side` renders a
Markdown table: per claim, the verdict on each report and the value of each *core* condition on each (the
condition's text without its measured part, which differs between the reports; ✓ where it holds).
"""

from __future__ import annotations

import json
import re
from pathlib import Path
from typing import Any

from ..errors import InputError
from ..io import NotRegularFile, read_regular

_MEASURED = re.compile(r"\s*\([^()]*\)\s*$")
"""the measured part at the end of a condition's text, ``(lowest: 100 %)``"""


def load_report(path: str | Path) -> dict[str, Any]:
    """The ``report.json`` of a report folder (or the file itself), checked for what the table needs."""
    p = Path(path)
    f = p / "report.json" if p.is_dir() else p
    try:
        data = json.loads(read_regular(f, 64 << 20).decode("utf-8"))
    except FileNotFoundError:
        raise InputError(f"{f}: no such file (a reproduce report's folder or its report.json)") from None
    except (UnicodeDecodeError, json.JSONDecodeError) as e:
        raise InputError(f"{f}: not a JSON report ({e})") from None
    except NotRegularFile as e:
        raise InputError(f"{f}: is {e.what}, not a report file") from None
    except OSError as e:
        raise InputError(f"{f}: cannot read it ({e.strerror or e})") from None
    claims = data.get("claims") if isinstance(data, dict) else None
    if not isinstance(claims, dict):
        raise InputError(f"{f}: no 'claims' object (not a reproduce report)")
    for key, c in claims.items():
        if not (isinstance(c, dict) and isinstance(c.get("verdict"), str) and isinstance(c.get("conditions"), list)):
            raise InputError(f"{f}: claims.{key}: needs a verdict and a list of conditions")
    return data


def plant_of(report: dict[str, Any]) -> str:
    """The plant a report ran on (reports of the default plant do not say it)."""
    return str(report.get("plant", "nfgrip"))


def _value(c: dict[str, Any]) -> str:
    v = c.get("value")
    num = f"{v:.3g}" if isinstance(v, (int, float)) and not isinstance(v, bool) else "–"
    return f"{num} {'✓' if c.get('holds') else '✗'}"


def side_by_side(a: dict[str, Any], b: dict[str, Any], names: tuple[str, str] | None = None) -> str:
    """A Markdown table of every claim in either report: the verdicts and the core conditions' values."""
    na, nb = names or (plant_of(a), plant_of(b))
    if na == nb:
        na, nb = f"{na} (A)", f"{nb} (B)"
    ca, cb = a["claims"], b["claims"]
    keys = sorted(set(ca) | set(cb), key=lambda k: (len(k), k))
    lines = [
        f"| claim | verdict on {na} | verdict on {nb} | core condition | {na} | {nb} |",
        "|---|---|---|---|---|---|",
    ]
    differ = []
    for k in keys:
        x, y = ca.get(k), cb.get(k)
        text = (x or y or {}).get("claim", "")
        va, vb = (x or {}).get("verdict", "not run"), (y or {}).get("verdict", "not run")
        if x is not None and y is not None and va != vb:
            differ.append(k)
        conds_a = [c for c in (x or {}).get("conditions", []) if c.get("core")]
        conds_b = [c for c in (y or {}).get("conditions", []) if c.get("core")]
        n = max(len(conds_a), len(conds_b), 1)
        for i in range(n):
            c1 = conds_a[i] if i < len(conds_a) else None
            c2 = conds_b[i] if i < len(conds_b) else None
            ctext = _MEASURED.sub("", str((c1 or c2 or {}).get("text", ""))).replace("|", "\\|")
            head = (f"{k}. {text}".replace("|", "\\|"), f"**{va}**", f"**{vb}**") if i == 0 else ("", "", "")
            row = (*head, ctext, _value(c1) if c1 else "–", _value(c2) if c2 else "–")
            lines.append("| " + " | ".join(row) + " |")
    meta = []
    for name, r in ((na, a), (nb, b)):
        seeds = sorted({s for c in r["claims"].values() for s in c.get("seeds", [])})
        meta.append(f"{name}: {'quick' if r.get('quick') else 'full'}, seeds {seeds}")
    lines.append("")
    lines.append("Runs: " + "; ".join(meta) + ".")
    lines.append("Verdicts that differ: " + (", ".join(f"claim {k}" for k in differ) if differ else "none") + ".")
    return "\n".join(lines) + "\n"
