"""Two (or more) ``reproduce`` reports side by side, claim by claim and condition by condition: where the
plants agree and where they differ. Rendering is :mod:`nfgrip_cli.report.two_plants`.

:func:`side_by_side` takes ``{plant: report.json's content}`` (in column order) and returns the content of
``two-plants.json`` (JSON-ready)::

    {
      "plants": ["nfgrip", "mujoco"],               # the columns, in order
      "runs": {"nfgrip": {"quick": true, "seeds": [0, 1], "nfgrip_version": "...", "code_sha256": "..."}, ...},
      "agree": ["1", "3"],                          # claims with the same verdict on every plant
      "differ": ["2"],                              # claims whose verdicts differ
      "one_plant": {"7": ["nfgrip"]},               # claims run on some plants only: where
      "claims": [
        {"claim": "2", "text": "reinforcement learning drops ...", "agree": false,
         "verdicts": {"nfgrip": {"verdict": "reproduced", "hold": 4, "of": 4}, "mujoco": ... or null},
         "conditions": [
           {"condition": "held through interaction 6 ...",  # the text without its measured part
            "core": true, "agree": false,                  # agree: present on every plant, holds alike
            "on": {"nfgrip": {"text": ..., "holds": true, "value": ..., "interval": ...}, "mujoco": ... or null}}
        ]}
      ]
    }

``value`` and ``interval`` are the condition's, as ``report.json`` gives them (a number, a list, or a
``{name: [value, lo, hi]}`` object; the 95 % intervals as ``{name: [lo, hi]}``, per mass where the
condition is judged at several masses). A claim's conditions are paired by their place in the claim (each
plant's report lists the same conditions of a claim in the same order: the claim's rules and its
experiments decide them); ``hold`` of ``of`` is the report's "k of n conditions hold". ``nfgrip reproduce
--plant A --plant B`` adds ``"provenance"`` (the command, the seeds option, the jobs, the wall time): the
one part that the seeds, files and code do not determine.
"""

from __future__ import annotations

import re
from collections.abc import Mapping, Sequence
from typing import Any

_MEASURED = re.compile(r"\s*\([^()]*\)\s*$")
"""the measured part at the end of a condition's text, ``(lowest: 100 %)``"""


def plant_of(report: Mapping[str, Any]) -> str:
    """The plant a report ran on (reports of the default plant do not say it)."""
    return str(report.get("plant", "nfgrip"))


def column_names(reports: Sequence[Mapping[str, Any]]) -> list[str]:
    """Each report's plant; reports of one plant told apart by a letter (``nfgrip (A)``, ``nfgrip (B)``)."""
    names = [plant_of(r) for r in reports]
    if len(set(names)) == len(names):
        return names
    return [f"{n} ({chr(ord('A') + i)})" for i, n in enumerate(names)]


def _cuts(text: str, upto: int) -> list[int]:
    """The places of `` (`` and ``: `` outside brackets in ``text[:upto]``."""
    depth, out = 0, []
    for i, ch in enumerate(text[:upto]):
        if depth == 0 and (text.startswith(" (", i) or text.startswith(": ", i)):
            out.append(i)
        if ch in "([":
            depth += 1
        elif ch in ")]":
            depth -= 1
    return out


def condition_label(texts: Sequence[str]) -> str:
    """What the plants' texts of one condition share, without the measured part: the text up to where they
    first differ, cut back to the last `` (`` or ``: `` outside brackets before it. One text (or the same on
    every plant): cut at the first `` (`` or ``: `` followed by a number, else without its trailing
    parenthesis."""
    if not texts:
        return ""
    first = texts[0]
    if all(t == first for t in texts):
        at = next((i for i in _cuts(first, len(first)) if first[i + 2 : i + 3].isdigit()), None)
        return first[:at] if at is not None else _MEASURED.sub("", first)
    n = 0
    while all(len(t) > n and t[n] == first[n] for t in texts):
        n += 1
    cuts = _cuts(first, n)
    return (first[: cuts[-1]] if cuts else first[:n]).rstrip(" ,;:")


def _run(report: Mapping[str, Any]) -> dict[str, Any]:
    claims = report.get("claims", {})
    return {
        "quick": bool(report.get("quick")),
        "seeds": sorted({s for c in claims.values() for s in c.get("seeds", [])}),
        "nfgrip_version": report.get("nfgrip_version"),
        "code_sha256": report.get("code_sha256"),
    }


def _order(key: str) -> tuple[int, str]:
    return (len(key), key)


def side_by_side(reports: Mapping[str, Mapping[str, Any]]) -> dict[str, Any]:
    """The reports' claims side by side (``{column: report}``, two or more): see the module's schema."""
    plants = list(reports)
    keys = sorted({k for r in reports.values() for k in r["claims"]}, key=_order)
    claims, agree, differ, one = [], [], [], {}
    for k in keys:
        on = {p: reports[p]["claims"].get(k) for p in plants}
        there = [p for p in plants if on[p] is not None]
        verdicts: dict[str, Any] = {
            p: None
            if c is None
            else {
                "verdict": c["verdict"],
                "hold": sum(1 for x in c["conditions"] if x.get("holds")),
                "of": len(c["conditions"]),
            }
            for p, c in on.items()
        }
        same = len(there) == len(plants) and len({verdicts[p]["verdict"] for p in plants}) == 1
        if len(there) < len(plants):
            one[k] = there
        elif same:
            agree.append(k)
        else:
            differ.append(k)
        n = max(len(c["conditions"]) for c in on.values() if c is not None)
        conds = []
        for i in range(n):
            each = {
                p: (c["conditions"][i] if c is not None and i < len(c["conditions"]) else None) for p, c in on.items()
            }
            present = [x for x in each.values() if x is not None]
            conds.append(
                {
                    "condition": condition_label([str(x.get("text", "")) for x in present]),
                    "core": bool(present[0].get("core")),
                    "agree": len(present) == len(plants) and len({bool(x.get("holds")) for x in present}) == 1,
                    "on": {
                        p: None
                        if x is None
                        else {
                            "text": x.get("text", ""),
                            "holds": bool(x.get("holds")),
                            "value": x.get("value"),
                            "interval": x.get("interval"),
                        }
                        for p, x in each.items()
                    },
                }
            )
        text = next(c for c in on.values() if c is not None).get("claim", "")
        claims.append({"claim": k, "text": text, "agree": same, "verdicts": verdicts, "conditions": conds})
    return {
        "plants": plants,
        "runs": {p: _run(r) for p, r in reports.items()},
        "agree": agree,
        "differ": differ,
        "one_plant": one,
        "claims": claims,
    }
