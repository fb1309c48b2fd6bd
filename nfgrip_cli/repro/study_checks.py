"""What a study's cells decide together, checked before any work: the learners' budget, the fields no
cell reads (a grid over a field no cell's method reads gives equal cells), something to measure, the
metrics' columns (the selection's in every cell), the bootstrap's work."""

from __future__ import annotations

from typing import TYPE_CHECKING

from ..errors import Problem

if TYPE_CHECKING:
    from .study import Cell, StudyPlan

METHODS = ("frozen", "supervised", "reinforcement", "hybrid", "limiter")
"""a cell's ``method`` (``frozen``: the start runs through the interactions without learning)"""
_ONLINE = ("frozen", "reinforcement", "hybrid", "limiter")
_PROTOCOL = ("scenario", "protocol", "interactions", "healthy_interactions", "interaction_s")


def readers(field: str) -> tuple[str, ...] | None:
    """The methods whose training reads the training field ``field`` (None: every method): a grid over a
    field no cell's method reads would give equal cells. ``reinforcement``'s protocol fields are read
    by every on-line method, its rewards by the learners, its other constants by GARIC (reinforcement,
    hybrid); a limiter has its own block; the hybrid's background network reads ``supervised`` and
    ``record``."""
    path = field.split(".")
    if path[0] == "reinforcement" and len(path) > 1:
        if path[1] in _PROTOCOL:
            return _ONLINE
        if path[1] in ("reward", "failure_reward"):
            return ("reinforcement", "hybrid", "limiter")
        return ("reinforcement", "hybrid")
    return {
        "hybrid": ("hybrid",),
        "limiter": ("limiter",),
        "supervised": ("supervised", "hybrid"),
        "record": ("supervised", "hybrid"),
        "data": ("supervised",),
        "from_scratch": ("supervised",),
    }.get(path[0])


def plan_problems(sp: StudyPlan, named: list[tuple[str, str]], where_of: dict[int, str]) -> list[Problem]:
    """What the cells decide together: the learner-interactions, the fields no cell reads, something to
    measure, the metrics' columns (the selection's in every cell), the bootstrap's work. ``named``: each
    set and grid field with its place; ``where_of``: each cell's name."""
    from ..specs.study import MAX_BOOTSTRAP_DRAWS, MAX_LEARNER_INTERACTIONS

    spec = sp.spec
    problems: list[Problem] = []
    fresh = 0 if spec.select is None else spec.select.fresh.seeds
    budget = sum(c.interactions for c in sp.cells) * spec.seeds + fresh * max(c.interactions for c in sp.cells)
    if budget > MAX_LEARNER_INTERACTIONS:
        problems.append(
            Problem(
                "seeds",
                f"{budget:,} learner-interactions (cells x seeds x interactions, and the fresh seeds); at most "
                f"{MAX_LEARNER_INTERACTIONS:,}",
            )
        )
    methods = sorted({c.method for c in sp.cells}, key=METHODS.index)
    for where, name in named:
        reads = readers(name)
        if reads is not None and not set(reads) & set(methods):
            problems.append(
                Problem(
                    where,
                    f"{name!r}: no cell reads it (it is read by method {', '.join(reads)}; the cells' method: "
                    f"{', '.join(methods)}): every value would give the same cell",
                )
            )
    cols = sp.columns()
    if not cols:
        problems.append(
            Problem(
                "conditions" if spec.conditions is not None else "base",
                "nothing to measure: the cells are supervised (no interactions) and have no judging conditions; "
                "give conditions",
            )
        )
    for loc, metric in [("select.metric", spec.select and spec.select.metric), ("metric", spec.metric)]:
        if metric and cols and metric not in cols:
            problems.append(Problem(loc, f"unknown column {metric!r} (columns: {', '.join(cols)})"))
    if spec.select is not None and spec.select.metric in cols:
        lacking = [c for c in sp.cells if spec.select.metric not in sp.cell_columns(c)]
        if lacking:
            c = lacking[0]
            why = lacks(c, spec.select.metric)
            problems.append(
                Problem(
                    "select.metric",
                    f"{spec.select.metric!r}: {len(lacking)} of {len(sp.cells)} cell(s) do not measure it, so the "
                    f"rule cannot compare them (cell {where_of[c.index]}: {why})",
                )
            )
    draws = spec.bootstrap * (len(sp.cells) * spec.seeds + fresh) * len(cols)
    if draws > MAX_BOOTSTRAP_DRAWS:
        problems.append(
            Problem(
                "bootstrap",
                f"{spec.bootstrap:,} resamples x {len(sp.cells) * spec.seeds + fresh:,} learners x {len(cols):,} "
                f"columns = {draws:,} draws for summary.csv; at most {MAX_BOOTSTRAP_DRAWS:,}",
            )
        )
    return problems


def lacks(cell: Cell, column: str) -> str:
    """Why ``cell`` has no value in ``column``."""
    if not cell.after:
        return f"method {cell.method}: no interactions"
    if column == "healthy_held":
        return "no healthy interactions"
    if column.startswith("held_"):
        return f"{cell.after} interaction(s) after the healthy phase"
    return "judged without an acceleration limiter"
