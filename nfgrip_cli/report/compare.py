"""Rendering of ``nfgrip compare``: hold rate per interaction and method, the greedy check, the claims."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
from rich.console import Console
from rich.markup import escape
from rich.table import Table

from ..learn.compare import MethodResult


def _count(x: np.ndarray) -> str:
    return f"{int(np.sum(x))}/{x.size}"


def print_comparison(
    console: Console,
    results: Sequence[MethodResult],
    claims: dict[str, dict[str, Any]],
    scenario: str,
    seeds: list[int],
    faulty: bool = True,
) -> None:
    """Held/seeds per interaction and method (mean failures per seed in brackets), then the claims."""
    n = results[0].held.shape[0] if results else 0
    t = Table(title=escape(f"{scenario}: held through each interaction (seeds {seeds[0]}-{seeds[-1]})"),
              title_justify="left")
    t.add_column("interaction")
    for r in results:
        t.add_column(r.name, justify="right")
    for i in range(n):
        label = f"{i + 1}" + ((" (sensor fails)" if i == 0 else " (first after)" if i == 1 else "") if faulty else "")
        t.add_row(label, *[f"{_count(r.held[i])} ({np.mean(r.failures[i]):.1f})" for r in results])
    for name in results[0].greedy_held if results else []:
        t.add_row(escape(f"greedy after: {name}"), *[_count(r.greedy_held[name]) for r in results])
    if any(r.diverged.any() for r in results):
        t.add_row("critic diverged", *[_count(r.diverged) for r in results])
    console.print(t)
    console.print("held/seeds through each interaction; in brackets the mean number of failures (each a re-grip)")
    for key, c in claims.items():
        verdict = "[green]reproduced[/green]" if c["reproduced"] else "[red]not reproduced[/red]"
        nums = ", ".join(f"{k} {v:.2f}" if v == v else f"{k} not measured" for k, v in c["numbers"].items())
        console.print(f"claim {key}: {escape(c['claim'])} — {verdict}")
        console.print(f"  rule: {escape(c['rule'])}; measured: {escape(nums)}")
