"""The verdicts of two ``reproduce`` reports side by side, claim by claim (the two plants' answers), as Markdown.

:func:`load_report` reads a report folder's (or file's) ``report.json``; :func:`markdown` renders the
side-by-side of :func:`nfgrip_cli.repro.two_plants.side_by_side` (``two-plants.json``'s content): a summary
line (the claims that agree, those that differ), then per claim the verdict on each plant with its "k of n
conditions hold", and every condition (core and region, as the report lists them) with its value and 95 %
intervals on each plant, ✓ where it holds, ≠ where the plants differ. :func:`readme` is the README.md of a
``reproduce --plant A --plant B`` folder; :func:`side_by_side` the table of two reports.
"""

from __future__ import annotations

import json
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from ..errors import InputError
from ..io import NotRegularFile, read_regular
from ..repro import two_plants as tp
from .markdown import MISSING, md_row

plant_of = tp.plant_of

DIFFER = "≠"
"""the mark of a row where the plants differ"""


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
        if not all(isinstance(x, dict) for x in c["conditions"]):
            raise InputError(f"{f}: claims.{key}.conditions: each condition is an object")
    return data


def _num(x: Any) -> str:
    if x is None:
        return MISSING
    if isinstance(x, bool):
        return str(x).lower()
    if isinstance(x, int):
        return str(x)
    if isinstance(x, float):
        return f"{x:.3g}"
    return str(x)


def _pair(v: Any) -> bool:
    return isinstance(v, list) and len(v) == 2 and not any(isinstance(x, (list, dict)) for x in v)


def _iv(v: Sequence[Any]) -> str:
    return f"[{_num(v[0])}, {_num(v[1])}]"


_UNITS = (("_m_s2", "m/s²"), ("_mm", "mm"), ("_kg", "kg"))
_NAMES = {"a_star": "a*", "band_slip": "band slip", "band": "band"}


def _named(key: str) -> tuple[str, str]:
    """A number's name in report.json (``a_star_m_s2 feedback``) as words and its unit (``a* feedback``, ``m/s²``)."""
    head, _, rest = key.partition(" ")
    for suffix, unit in _UNITS:
        if head.endswith(suffix):
            base = head[: -len(suffix)]
            return " ".join([_NAMES.get(base, base.replace("_", " ")), *([rest] if rest else [])]), " " + unit
    return key, ""


def value_text(value: Any, interval: Any) -> str:
    """A condition's value with its 95 % intervals, in a few words: ``0.75 [0.5, 1]``; a pair ``188 vs 800``;
    named numbers ``a_star_m_s2 feedback 20.5 [20, 21]; ...``; intervals at several masses are named, their
    numbers are in ``two-plants.json``. Named numbers read ``a* feedback 20.5 [20, 21] m/s²``."""
    iv = interval if isinstance(interval, dict) else {}
    flat = {k: v for k, v in iv.items() if _pair(v)}
    if isinstance(value, dict):
        parts = []
        for k, v in value.items():
            name, unit = _named(k)
            if k == "band_m_s2" and isinstance(v, list) and v:  # the band's grid
                parts.append(f"{name} {_num(min(v))}–{_num(max(v))}{unit}")
            elif isinstance(v, list) and len(v) == 3:
                parts.append(f"{name} {_num(v[0])} [{_num(v[1])}, {_num(v[2])}]{unit}")
            else:
                parts.append(f"{name} {_num(v)}" + (f" {_iv(flat[k])}" if k in flat else "") + unit)
        return "; ".join(parts) or MISSING
    head = " vs ".join(_num(v) for v in value) if isinstance(value, list) else _num(value)
    if len(flat) == 1 and len(iv) == 1:
        return f"{head} {_iv(next(iter(flat.values())))}"
    if flat:
        return head + " (" + "; ".join(f"{k} {_iv(v)}" for k, v in flat.items()) + ")"
    if iv:
        return head + f" (95 % intervals at {', '.join(iv)}: in two-plants.json)"
    return head


def _cell(x: dict[str, Any] | None) -> str:
    if x is None:
        return "not run"
    return f"{value_text(x.get('value'), x.get('interval'))} {'✓' if x.get('holds') else '✗'}"


def _verdict(v: dict[str, Any] | None) -> str:
    return "not run" if v is None else f"**{v['verdict']}**, {v['hold']} of {v['of']} conditions hold"


def _claims(keys: Sequence[str]) -> str:
    return ", ".join(keys) if keys else "none"


def summary_line(side: Mapping[str, Any]) -> str:
    """Which claims agree (the same verdict on every plant; and where a condition differs nonetheless),
    which differ (their verdicts), and which ran on some plants only."""
    plants = side["plants"]
    by = {c["claim"]: c for c in side["claims"]}
    agree = []
    for k in side["agree"]:
        n = sum(1 for x in by[k]["conditions"] if not x["agree"])
        what = "conditions differ" if n > 1 else "condition differs"
        agree.append(k + (f" (the same verdict; {n} {what})" if n else ""))
    differ = []
    for k in side["differ"]:
        each = [f"{by[k]['verdicts'][p]['verdict']} on {p}" for p in plants]
        differ.append(f"{k} ({', '.join(each)})")
    text = f"Claims that agree on {' and '.join(plants)}: {_claims(agree)}. Claims that differ: {_claims(differ)}."
    if side["one_plant"]:
        only = [f"{k} (on {', '.join(ps)} only)" for k, ps in side["one_plant"].items()]
        text += f" Run on one plant only: {', '.join(only)}."
    return text


def runs_line(side: Mapping[str, Any]) -> str:
    """Each plant's run: quick or full, the seeds."""
    parts = []
    for p in side["plants"]:
        r = side["runs"][p]
        parts.append(f"{p}: {'quick' if r['quick'] else 'full'}, seeds {r['seeds']}")
    return "Runs: " + "; ".join(parts) + "."


def table(side: Mapping[str, Any]) -> list[str]:
    """The side-by-side table's lines: a row per claim (its verdicts), then a row per condition."""
    plants = side["plants"]
    L = [
        md_row(["claim / condition", *plants, "plants differ"]),
        "|" + "---|" * (len(plants) + 2),
    ]
    for c in side["claims"]:
        mark = "" if c["agree"] else DIFFER
        L.append(md_row([f"**{c['claim']}**. {c['text']}", *(_verdict(c["verdicts"][p]) for p in plants), mark]))
        for x in c["conditions"]:
            kind = "core" if x["core"] else "region"
            cells = [_cell(x["on"][p]) for p in plants]
            L.append(md_row([f"[{kind}] {x['condition']}", *cells, "" if x["agree"] else DIFFER]))
    return L


def markdown(side: Mapping[str, Any]) -> str:
    """The summary line, the table, the runs."""
    return "\n".join([summary_line(side), "", *table(side), "", runs_line(side)]) + "\n"


def readme(side: Mapping[str, Any], provenance: Mapping[str, Any]) -> str:
    """``DIR/README.md`` of ``nfgrip reproduce --plant A --plant B --out DIR``: the side-by-side, each plant's
    report, how it was made."""
    plants = side["plants"]
    quick = any(side["runs"][p]["quick"] for p in plants)
    mode = "quick (fewer seeds, shorter budgets: the same code paths)" if quick else "full"
    links = ", ".join(f"[{p}/README.md]({p}/README.md)" for p in plants)
    L = [
        f"# nfgrip reproduce on {len(plants)} plants: the chapter's claims side by side",
        "",
        f"Mode: {mode}. Every trial of each plant's report ran on that plant (the calibration region is the "
        f"nfgrip plant's, shared). Each plant's full report: {links}; this table's data: `two-plants.json`.",
        "",
        markdown(side).rstrip("\n"),
        "",
        "## Provenance",
        "",
        f"`{provenance['command']}`: {provenance['computed']} job(s) computed, {provenance['cached']} from the "
        f"cache ({provenance['cache']}); {provenance['wall_s']:.1f} s wall on {provenance['jobs']} process(es).",
    ]
    return "\n".join(L) + "\n"


def side_by_side(a: dict[str, Any], b: dict[str, Any], names: tuple[str, str] | None = None) -> str:
    """The Markdown side-by-side (:func:`markdown`) of two reports (``names``: the columns; default: the
    plants, told apart by a letter when they are the same)."""
    na, nb = names or tuple(tp.column_names([a, b]))
    if na == nb:
        na, nb = f"{na} (A)", f"{nb} (B)"
    return markdown(tp.side_by_side({na: a, nb: b}))
