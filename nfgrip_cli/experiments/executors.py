"""Executors for :func:`nfgrip_cli.experiments.grid.run_grid`: a local process pool, or Ray.

An executor is anything with ``map(fn, iterable)`` returning results in input order. Ray is an
optional extra (``pip install 'nfgrip[ray]'``) and is imported only here, only when asked for; the
numeric core never imports it. Every run draws from its own random streams, so a grid gives the same
numbers on every executor.
"""

from __future__ import annotations

import contextlib
import os
from collections.abc import Callable, Iterable, Iterator
from typing import Any

from ..errors import InputError

EXECUTORS = ("local", "ray")


class RayExecutor:
    """``map(fn, iterable)`` over ``ray.remote`` tasks, results in input order.

    Connects to ``address`` (else the ``RAY_ADDRESS`` environment variable) or, with neither, starts a
    local Ray instance on ``jobs`` CPUs (default: all) and shuts it down on :meth:`shutdown`. A Ray
    instance that is already running in this process is used as it is. The workers must be able to
    import nfgrip (on a cluster: nfgrip installed on the nodes, or a ``runtime_env``).
    """

    def __init__(self, address: str | None = None, jobs: int | None = None):
        try:
            import ray
        except ImportError:
            raise InputError("--executor ray needs Ray: pip install 'nfgrip[ray]' (or pip install ray)") from None
        self._ray = ray
        self._started = False
        if ray.is_initialized():
            return
        address = address or os.environ.get("RAY_ADDRESS") or None
        try:
            if address is not None:
                ray.init(address=address, log_to_driver=False)
            else:
                ray.init(num_cpus=jobs or os.cpu_count() or 1, include_dashboard=False, log_to_driver=False)
        except (ConnectionError, RuntimeError, ValueError) as e:
            where = f"at {address}" if address else "locally"
            raise InputError(f"cannot start or reach Ray {where}: {e}") from None
        self._started = True

    def map(self, fn: Callable[[Any], Any], iterable: Iterable[Any]) -> Iterator[Any]:
        remote = self._ray.remote(fn)
        refs = [remote.remote(x) for x in iterable]  # submit everything first: the cluster runs them in parallel
        for ref in refs:
            yield self._ray.get(ref)

    def submit(self, fn: Callable[..., Any], *args: Any) -> Any:
        """``fn(*args)`` as a Ray task: a :class:`concurrent.futures.Future` of its result (as a process
        pool's ``submit``), so the same scheduling code runs on both."""
        return self._ray.remote(fn).remote(*args).future()

    def shutdown(self) -> None:
        if self._started:
            self._ray.shutdown()
            self._started = False


@contextlib.contextmanager
def executor(name: str, jobs: int | None = None, ray_address: str | None = None) -> Iterator[Any]:
    """The executor called ``name`` (``local``: a process pool on ``jobs`` cores; ``ray``), closed afterwards.

    ``local`` with one job runs in this process (None).
    """
    if name == "local":
        if jobs == 1:
            yield None
            return
        from .grid import local_pool

        with local_pool(jobs) as pool:
            yield pool
    elif name == "ray":
        ex = RayExecutor(ray_address, jobs)
        try:
            yield ex
        finally:
            ex.shutdown()
    else:
        raise InputError(f"--executor {name!r}: one of {', '.join(EXECUTORS)}")


@contextlib.contextmanager
def job_pool(name: str, jobs: int, ray_address: str | None = None) -> Iterator[Any]:
    """A pool with ``submit(fn, *args) -> Future``: a process pool of ``jobs`` workers (``local``), or Ray."""
    if name == "local":
        import concurrent.futures

        with concurrent.futures.ProcessPoolExecutor(max_workers=jobs) as pool:
            yield pool
    elif name == "ray":
        ex = RayExecutor(ray_address, jobs)
        try:
            yield ex
        finally:
            ex.shutdown()
    else:
        raise InputError(f"--executor {name!r}: one of {', '.join(EXECUTORS)}")


def workers(name: str, jobs: int | None) -> int:
    """How many workers an executor will have (for balancing the chunks)."""
    if jobs:
        return jobs
    if name == "ray":
        with contextlib.suppress(Exception):
            import ray

            if ray.is_initialized():
                return int(ray.cluster_resources().get("CPU", 1))
    return os.cpu_count() or 1
