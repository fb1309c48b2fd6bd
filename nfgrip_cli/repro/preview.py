"""How far a ``--quick`` verdict can be trusted: the quick and the full verdicts of every claim, measured
at a few first seeds and shipped as data (``experiments/quick-preview.json``, written by
``benchmarks/quick_agreement.py``).

A quick report states, per claim, whether its verdict matched the full one at every measured seed; where it
did not, where the claim was not measured (other experiments), or where the data were measured on other
code, the quick verdict is a **preview**. The file is read back with suspicion: a file of the wrong shape or
with unknown verdicts counts as absent (every claim a preview), never as agreement.
"""

from __future__ import annotations

import json
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from .claims import CLAIMS

FILE = "quick-preview.json"
VERDICTS = ("reproduced", "partly", "not reproduced")
MAX_BYTES = 1 << 20


SHIPPED_INPUTS = ("rulebases", "scenarios", "training", "controllers", "mdp")
"""the shipped folders an experiment's runs may name: their files are part of what the data were measured on"""
VERDICT_CODE = ("claims.py", "results.py")
"""the modules of ``repro`` that turn the jobs' results into verdicts: outside the code digest (editing them keeps
the cache), but a verdict, and so the agreement, depends on them"""


def agreement_path() -> Path:
    from ..resources import shipped_dir

    return shipped_dir("experiments") / FILE


def inputs_digest(experiment_files: Mapping[str, Path]) -> str:
    """SHA-256 over the code that computes results, the claim rules (:data:`VERDICT_CODE`), the experiment files
    (by name) and every shipped rule base, scenario, training, controller and MDP file: what a quick and a full
    run read and how their verdicts are decided."""
    import hashlib

    from ..resources import shipped_dir
    from .plan import code_digest

    h = hashlib.sha256(code_digest().encode() + b"\0")
    for rule in VERDICT_CODE:  # the claim rules and the numbers they read: not in the code digest (the cache's)
        h.update(rule.encode() + b"\0" + Path(__file__).with_name(rule).read_bytes() + b"\0")
    for name in sorted(experiment_files):
        h.update(name.encode() + b"\0" + Path(experiment_files[name]).read_bytes() + b"\0")
    for kind in SHIPPED_INPUTS:
        for p in sorted(shipped_dir(kind).glob("*.yaml")):
            h.update(f"{kind}/{p.name}".encode() + b"\0" + p.read_bytes() + b"\0")
    return h.hexdigest()


def claim_digests(paths: Mapping[str, Path], claims: Mapping[str, Mapping[str, Any]]) -> dict[str, str]:
    """Each claim's :func:`inputs_digest` over its experiments (``paths``: experiment name -> file)."""
    return {k: inputs_digest({e: paths[e] for e in c["experiments"]}) for k, c in claims.items()}


def _problem(doc: Any) -> str | None:
    """What is wrong with the data's shape, or None."""
    if not isinstance(doc, dict) or set(doc) != {"measured", "seeds", "claims"}:
        return "not an object with measured, seeds and claims"
    m, seeds, claims = doc["measured"], doc["seeds"], doc["claims"]
    if not isinstance(m, dict) or not isinstance(m.get("date"), str):
        return "measured.date: a string"
    if not isinstance(m.get("experiments"), dict) or not isinstance(m.get("inputs_sha256"), dict):
        return "measured.experiments and measured.inputs_sha256: objects keyed by claim"
    if not (isinstance(seeds, list) and seeds and all(isinstance(s, int) and 0 <= s < 2**32 for s in seeds)):
        return "seeds: a list of first seeds"
    if not isinstance(claims, dict) or not set(claims) <= set(CLAIMS):
        return "claims: an object keyed by claim"
    for k, per in claims.items():
        if not isinstance(per, dict) or set(per) != {str(s) for s in seeds}:
            return f"claims.{k}: one entry per seed"
        for s, pair in per.items():
            if not isinstance(pair, dict) or set(pair) != {"quick", "full"}:
                return f"claims.{k}.{s}: quick and full"
            if pair["quick"] not in VERDICTS or pair["full"] not in VERDICTS:
                return f"claims.{k}.{s}: unknown verdict"
    return None


def load_agreement(path: Path | None = None) -> tuple[dict[str, Any] | None, str | None]:
    """The shipped agreement data and None, or None and why it cannot be used."""
    p = agreement_path() if path is None else path
    try:
        if p.stat().st_size > MAX_BYTES:
            return None, f"{p.name}: larger than {MAX_BYTES} bytes"
        doc = json.loads(p.read_text(encoding="utf-8"))
    except FileNotFoundError:
        return None, f"{p.name}: not shipped"
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as e:
        return None, f"{p.name}: unreadable ({type(e).__name__})"
    problem = _problem(doc)
    return (None, f"{p.name}: {problem}") if problem else (doc, None)


def preview(
    claims: Mapping[str, Mapping[str, Any]],
    inputs_sha256: Mapping[str, str],
    data: Mapping[str, Any] | None,
    why_absent: str | None = None,
) -> dict[str, Any]:
    """Per claim of a quick report: ``{"status": "matched" | "preview", "why": ..., "seeds": {seed: {quick,
    full}}}``; ``claims`` is the report's ``claims`` (each with its ``experiments``), ``inputs_sha256`` each
    claim's :func:`inputs_digest` over its experiments."""
    out: dict[str, Any] = {}
    for k, c in claims.items():
        if data is None:
            out[k] = {"status": "preview", "why": why_absent or "no agreement data", "seeds": {}}
            continue
        per = data["claims"].get(k)
        measured_on = data["measured"]["experiments"].get(k)
        if per is None or measured_on is None:
            out[k] = {"status": "preview", "why": "quick and full never compared for this claim", "seeds": {}}
        elif sorted(measured_on) != sorted(c.get("experiments", [])):
            out[k] = {
                "status": "preview",
                "why": f"compared on experiments {', '.join(sorted(measured_on))}, not these",
                "seeds": per,
            }
        elif data["measured"]["inputs_sha256"].get(k) != inputs_sha256.get(k):
            out[k] = {
                "status": "preview",
                "why": f"compared on other code or files ({data['measured']['date']})",
                "seeds": per,
            }
        else:
            differ = [s for s, pair in per.items() if pair["quick"] != pair["full"]]
            seeds = ", ".join(per)
            out[k] = (
                {"status": "preview", "why": f"quick differed from full at seed(s) {', '.join(differ)}", "seeds": per}
                if differ
                else {"status": "matched", "why": f"quick matched full at seeds {seeds}", "seeds": per}
            )
    return out


def agreement_doc(
    quick: Mapping[int, Mapping[str, Any]],
    full: Mapping[int, Mapping[str, Any]],
    inputs_sha256: Mapping[str, str],
    date: str,
    extra: Mapping[str, Any] | None = None,
) -> dict[str, Any]:
    """The data file from the quick and full ``report.json`` of each first seed (all from the same code)."""
    seeds: Sequence[int] = sorted(quick)
    if sorted(full) != list(seeds):
        raise ValueError("quick and full reports for different seeds")
    codes = {r["code_sha256"] for r in (*quick.values(), *full.values())}
    if len(codes) != 1:
        raise ValueError("the reports come from different code")
    first = quick[seeds[0]]["claims"]
    doc = {
        "measured": {
            "code_sha256": codes.pop(),
            "inputs_sha256": {k: inputs_sha256[k] for k in first},
            "date": date,
            "experiments": {k: sorted(c["experiments"]) for k, c in first.items()},
            **dict(extra or {}),
        },
        "seeds": list(seeds),
        "claims": {
            k: {
                str(s): {"quick": quick[s]["claims"][k]["verdict"], "full": full[s]["claims"][k]["verdict"]}
                for s in seeds
            }
            for k in first
        },
    }
    problem = _problem(doc)
    if problem:
        raise ValueError(problem)
    return doc
