"""Console rendering of results (rich)."""

from __future__ import annotations

from typing import Any

import numpy as np
from rich.console import Console
from rich.markup import escape
from rich.table import Table

from ..errors import printable
from ..fuzzy import FuzzyNetwork


def safe(text: object) -> str:
    """``text`` for rich: its markup escaped (``[bold red]`` is shown, not applied; ``[/red]`` cannot
    fail) and any control or formatting character written as an escape (:func:`~nfgrip_cli.errors.printable`).
    Every name or label a user gave goes through this before it reaches a console."""
    return escape(printable(str(text)))


def explain_point(net: FuzzyNetwork, values: dict[str, float]) -> dict[str, Any]:
    """The output at one point and the rules that fired, strongest first (plain data)."""
    X = net.as_matrix({k: np.array([v]) for k, v in values.items()})
    y, F, den = net.forward_with_firing(X)
    f = F[0]
    _, den_c = net.cell_tables  # per cell: sum_k w a, its share of the denominator D
    labels = net.cell_labels()
    fired = []
    total = float(den[0])
    for c in np.argsort(-f, kind="stable"):
        if f[c] <= 0.0:
            break
        cons = {net.output_names[k]: float(net.weights[c, k]) for k in np.nonzero(net.mask[c])[0]}
        fired.append(
            {
                "if": dict(zip(net.input_names, labels[c], strict=True)),
                "firing": float(f[c]),
                "then": cons,
                "share": float(f[c] * den_c[c] / total) if total > 0 else 0.0,
                "covered": bool(net.mask[c].any()),
            }
        )
    return {
        "inputs": values,
        "output": {"name": net.output_name, "unit": net.output_unit, "value": float(y[0])},
        "no_rule_fired": bool(total <= 0.0),
        "fired": fired,
    }


def print_explanation(console: Console, result: dict[str, Any], top: int) -> None:
    o = result["output"]
    console.print(f"[bold]{safe(o['name'])} = {o['value']:.6g} {safe(o['unit'])}[/bold]")
    if result["no_rule_fired"]:
        console.print("[yellow]no rule fired: the output is the fallback value[/yellow]")
    t = Table("rule (if)", "firing", "share", "then (confidences)")
    for r in result["fired"][:top]:
        ante = safe(", ".join(f"{k} is {v}" for k, v in r["if"].items()))
        then = safe(" ".join(f"{k} ({v:g})" for k, v in r["then"].items())) or "[yellow]no rule for this cell[/yellow]"
        t.add_row(ante, f"{r['firing']:.4f}", f"{r['share']:.3f}", then)
    console.print(t)
    if len(result["fired"]) > top:
        console.print(f"... and {len(result['fired']) - top} more (use --top)")
