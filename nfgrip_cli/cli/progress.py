"""Progress of a run of jobs on stderr: a bar on a terminal, otherwise one line per finished job (with
the time elapsed and an estimate of the time left), nothing with ``quiet``."""

from __future__ import annotations

import contextlib
import math
import sys
import time
from collections.abc import Callable, Iterator
from typing import Any

from ..errors import printable

OnDone = Callable[[str, str, bool], None]
"""``(key, label, cached)`` after each job"""


def _clock(s: float) -> str:
    s = int(round(s))
    return f"{s // 3600}:{s // 60 % 60:02d}:{s % 60:02d}" if s >= 3600 else f"{s // 60}:{s % 60:02d}"


def _word(key: str, cached: bool) -> str:
    return "cached" if cached else "done"


def cache_word(there: set[str]) -> Callable[[str, bool], str]:
    """What happened to a job, for :func:`job_progress`: cached, done, or recomputed (its key was in
    ``there``, the keys with an entry in the cache before the run: the entry was damaged)."""

    def word(key: str, cached: bool) -> str:
        return "cached" if cached else "recomputed: damaged cache entry" if key in there else "done"

    return word


def done_line(total: int, computed: int, damaged: int, seconds: float, workers: str, wrote: object) -> str:
    """The last line of a run of jobs: how many, computed (and of those, damaged entries recomputed),
    from the cache, the time, on how many ``workers`` (``2 worker(s)``), the file it wrote."""
    again = f" ({damaged} damaged cache entr{'y' if damaged == 1 else 'ies'} recomputed)" if damaged else ""
    return (
        f"{total} job(s): {computed} computed{again}, {total - computed} from the cache, in {seconds:.1f} s on "
        f"{workers}; wrote {wrote}"
    )


@contextlib.contextmanager
def _bar(title: str, total: int) -> Iterator[tuple[Any, Any]]:
    """A transient rich bar on stderr (description, bar, done of total, elapsed, left) and its task."""
    from rich.console import Console
    from rich.progress import (
        BarColumn,
        MofNCompleteColumn,
        Progress,
        TextColumn,
        TimeElapsedColumn,
        TimeRemainingColumn,
    )

    from ..report.console import safe

    err = Console(stderr=True, highlight=False)
    with Progress(
        TextColumn("{task.description}"),
        BarColumn(),
        MofNCompleteColumn(),
        TimeElapsedColumn(),
        TextColumn("left"),
        TimeRemainingColumn(),
        console=err,
        transient=True,
    ) as bar:
        yield bar, bar.add_task(safe(title), total=total)


@contextlib.contextmanager
def job_progress(
    total: int, title: str, quiet: bool = False, word: Callable[[str, bool], str] = _word
) -> Iterator[OnDone]:
    """A callback to call after each of ``total`` jobs, shown as described above; ``word(key, cached)``
    says what happened to a job (default: cached or done)."""
    from ..report.console import safe

    if quiet:
        yield lambda key, label, cached: None
        return
    if not sys.stderr.isatty():
        t0 = time.perf_counter()
        done = [0, 0]  # finished, of which computed

        def line(key: str, label: str, cached: bool) -> None:
            done[0] += 1
            done[1] += not cached
            elapsed = time.perf_counter() - t0
            left = ""
            if not cached and done[0] < total:
                left = f", about {_clock(elapsed / done[0] * (total - done[0]))} left"
            print(
                f"[{done[0]}/{total}] {word(key, cached)}: {label} ({_clock(elapsed)} elapsed{left})",
                file=sys.stderr,
                flush=True,
            )

        print(f"{printable(title)}: {total} job(s)", file=sys.stderr, flush=True)
        yield line
        return
    with _bar(title, total) as (bar, task):

        def advance(key: str, label: str, cached: bool) -> None:
            bar.advance(task)
            bar.update(task, description=safe(f"{word(key, cached)}: {label[:60]}"))

        yield advance


OnCount = Callable[..., None]
"""``(done, total=None)``: ``done`` of ``total`` runs finished so far (a new total if given)"""


@contextlib.contextmanager
def count_progress(
    total: int, title: str, quiet: bool = False, unit: str = "runs", every_s: float = 2.0
) -> Iterator[OnCount]:
    """A callback for work counted in runs (a grid's chunks report how many have finished; ``total`` 0:
    the first report says it): a bar on a terminal; otherwise a line per report (at most one each
    ``every_s`` seconds, and the last) with the time elapsed and an estimate of the time left; nothing
    with ``quiet``."""

    if quiet:
        yield lambda done, new_total=None: None
        return
    if not sys.stderr.isatty():
        t0 = time.perf_counter()
        state = {"total": total, "last": -math.inf, "done": 0}

        def line(done: int, new_total: int | None = None) -> None:
            if new_total is not None:
                state["total"] = new_total
            n = int(state["total"])
            now = time.perf_counter()
            if done <= state["done"] or (now - state["last"] < every_s and done < n):
                return
            state["done"], state["last"] = done, now
            elapsed = now - t0
            left = f", about {_clock(elapsed / done * (n - done))} left" if 0 < done < n else ""
            print(f"[{done}/{n} {unit}] ({_clock(elapsed)} elapsed{left})", file=sys.stderr, flush=True)

        print(f"{printable(title)}" + (f": {total} {unit}" if total > 0 else ""), file=sys.stderr, flush=True)
        yield line
        return
    with _bar(title, total) as (bar, task):

        def advance(done: int, new_total: int | None = None) -> None:
            if new_total is not None:
                bar.update(task, total=new_total)
            bar.update(task, completed=done)

        yield advance
