"""Executors for :func:`nfgrip_cli.experiments.grid.run_grid`: a local process pool, or Ray.

An executor is anything with ``map(fn, iterable)`` returning results in input order. Ray is an
optional extra (``pip install 'nfgrip[ray]'``) and is imported only here, only when asked for; the
numeric core never imports it. Every run draws from its own random streams, so a grid gives the same
numbers on every executor, and a job that is run again gives the same bytes.

Lost workers. A worker killed from outside (the out-of-memory killer, a signal) loses the jobs it was
running. :class:`LocalPool` then starts a new pool and runs each lost job again, alone, up to
:data:`RETRIES` times; :class:`RayExecutor` lets Ray retry a task whose worker died
(``max_retries=RETRIES``) and reconnects (or restarts its local instance) when the raylet itself died.
What finished is kept; a job lost on every attempt ends the map with :class:`JobsLost`, naming it,
after the others are done. The pools' workers die with the process that made them (Linux:
``PR_SET_PDEATHSIG``; elsewhere a thread in each worker watches its parent), so a ``kill -9`` of nfgrip
leaves no worker behind.

Test hook: ``NFGRIP_TEST_KILL=TARGET:TIMES:PATH`` in the environment of a pool (or of a local Ray
instance) makes the first ``TIMES`` jobs that start in a worker kill it with ``SIGKILL`` (``TARGET``
``worker``), or kill its parent and then itself (``parent``: Ray's raylet); each kill claims the file
``PATH.<k>`` (created exclusively), so the count holds across workers and pools. Jobs run in this
process (one job) never read it. The tests use it to lose workers as the out-of-memory killer would.
"""

from __future__ import annotations

import collections
import concurrent.futures
import contextlib
import os
import signal
import socket
import sys
import tempfile
import threading
import time
from collections.abc import Callable, Hashable, Iterable, Iterator, Sequence
from concurrent.futures.process import BrokenProcessPool
from dataclasses import dataclass, field
from typing import Any

from ..errors import InputError, NfgripError

EXECUTORS = ("local", "ray")

RETRIES = 2
"""times a job lost with its worker is run again (each time alone, in a new pool) before it is given up"""

CONNECT_TIMEOUT_S = 5.0
"""how long a Ray address may take to accept a TCP connection (then to answer as Ray: about 10 s more)"""

TEST_KILL_ENV = "NFGRIP_TEST_KILL"


class JobsLost(NfgripError):
    """Jobs whose worker died on every attempt. ``lost`` are their tags (a map: their items), in order."""

    def __init__(self, lost: Sequence[Any], message: str | None = None):
        self.lost = list(lost)
        super().__init__(message or f"{len(self.lost)} job(s) {LOST_WHY}; the other jobs finished")


LOST_WHY = (
    f"killed with their worker process on all {RETRIES + 1} attempts (from outside, as the out-of-memory killer does)"
)
"""what happened to a job given up (messages that name the job say it after the name)"""


# ----------------------------------------------------------------------------- workers die with us
def die_with_parent(owner: int) -> None:
    """Pool initializer: end this worker when the process that started it ends (``owner``: the pid of
    the process that made the pool: the parent, or the fork server's client, which the fork server
    itself outlives by no more than a moment).

    Linux: ``prctl(PR_SET_PDEATHSIG, SIGKILL)``, which fires when the *thread* that started the worker
    ends, so a pool belongs to one long-lived thread (nfgrip's: the main thread). Elsewhere, or if
    ``prctl`` fails: a daemon thread that polls the parent pid twice a second. An owner that died
    before either was armed is noticed here.
    """
    parent = os.getppid()
    if not (sys.platform.startswith("linux") and _pdeathsig()):
        threading.Thread(target=_watch_parent, args=(parent,), name="nfgrip-watch-parent", daemon=True).start()
    if os.getppid() != parent or not _alive(owner):
        os._exit(1)


def _pdeathsig() -> bool:
    try:
        import ctypes

        libc = ctypes.CDLL(None, use_errno=True)
        return bool(libc.prctl(1, int(signal.SIGKILL), 0, 0, 0) == 0)  # 1: PR_SET_PDEATHSIG
    except (OSError, AttributeError):
        return False


def _watch_parent(parent: int) -> None:
    while True:
        time.sleep(0.5)
        if os.getppid() != parent:
            os._exit(1)


def _alive(pid: int) -> bool:
    """``pid`` runs (a zombie, killed but not yet reaped, does not)."""
    try:
        with open(f"/proc/{pid}/stat", "rb") as f:
            return f.read().rsplit(b")", 1)[1].split()[0] not in (b"Z", b"X")
    except FileNotFoundError:
        return False
    except (OSError, IndexError):  # no /proc: ask the kernel
        pass
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


def _test_kill() -> None:
    """The ``NFGRIP_TEST_KILL`` hook (see the module docstring)."""
    spec = os.environ.get(TEST_KILL_ENV)
    if not spec:
        return
    target, times, path = spec.split(":", 2)
    for k in range(1, int(times) + 1):
        try:
            os.close(os.open(f"{path}.{k}", os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o644))
        except FileExistsError:
            continue
        if target == "parent":
            os.kill(os.getppid(), signal.SIGKILL)
        os.kill(os.getpid(), signal.SIGKILL)


def _call(fn: Callable[..., Any], *args: Any) -> Any:
    """A job as a worker runs it."""
    _test_kill()
    return fn(*args)


# ----------------------------------------------------------------------------- the local pool
@dataclass
class _Job:
    seq: int
    tag: Hashable
    fn: Callable[..., Any]
    args: tuple[Any, ...]
    attempts: int = 0
    """attempts lost with a worker so far"""


@dataclass
class LocalPool:
    """A process pool on ``jobs`` workers (default: one per core) that survives lost workers.

    :meth:`submit` queues a job under a tag; :meth:`completed` runs the queue and yields ``(tag,
    result)`` as jobs finish (jobs may be submitted meanwhile). At most ``jobs`` jobs are in the pool at
    once, so the jobs lost when a worker dies are those that were running: they go back to the front
    of the queue and run again one at a time (nothing beside them, so the one that kills its worker is
    found), in a new pool, up to ``retries`` times each. :meth:`map` is ``map(fn, iterable)`` in input
    order. The workers die with this process (:func:`die_with_parent`). A job that raises raises here.
    """

    jobs: int | None = None
    retries: int = RETRIES
    _pool: concurrent.futures.ProcessPoolExecutor | None = field(default=None, init=False, repr=False)
    _queue: collections.deque[_Job] = field(default_factory=collections.deque, init=False, repr=False)
    _running: dict[concurrent.futures.Future[Any], _Job] = field(default_factory=dict, init=False, repr=False)
    _seq: int = field(default=0, init=False, repr=False)

    def __post_init__(self) -> None:
        self.jobs = self.jobs or os.cpu_count() or 1

    def __enter__(self) -> LocalPool:
        return self

    def __exit__(self, *exc: object) -> None:
        self.shutdown()

    def submit(self, tag: Hashable, fn: Callable[..., Any], *args: Any) -> None:
        """Queue ``fn(*args)``; its result comes out of :meth:`completed` under ``tag``."""
        self._queue.append(_Job(self._seq, tag, fn, args))
        self._seq += 1

    def completed(self) -> Iterator[tuple[Hashable, Any]]:
        """``(tag, result)`` of every queued job as it finishes, until none is left; then, if some were
        lost on every attempt, :class:`JobsLost` with their tags (in submission order)."""
        lost: list[_Job] = []
        while self._queue or self._running:
            self._fill()
            finished, _ = concurrent.futures.wait(self._running, return_when=concurrent.futures.FIRST_COMPLETED)
            broken = any(_broke(f) for f in finished)
            if broken:  # the pool is gone: every job in it ends now, with its result or broken
                concurrent.futures.wait(self._running)
                finished = set(self._running)
            ok: list[tuple[_Job, concurrent.futures.Future[Any]]] = []
            again: list[_Job] = []
            for fut in sorted(finished, key=lambda f: self._running[f].seq):
                job = self._running.pop(fut)
                if _broke(fut):
                    job.attempts += 1
                    (lost if job.attempts > self.retries else again).append(job)
                else:
                    ok.append((job, fut))
            self._queue.extendleft(reversed(again))  # the lost jobs next, in their order
            if broken:
                self._close_pool()
            self._fill()  # the free workers busy again before the results are handled
            for job, fut in ok:
                yield job.tag, fut.result()
        if lost:
            raise JobsLost([j.tag for j in lost])

    def map(self, fn: Callable[[Any], Any], iterable: Iterable[Any]) -> Iterator[Any]:
        """``fn(x)`` for every ``x``, in input order (a job lost for good: :class:`JobsLost` with the items)."""
        items = list(iterable)
        for i, x in enumerate(items):
            self.submit(i, fn, x)
        results: dict[Hashable, Any] = {}
        nxt = 0
        try:
            for tag, r in self.completed():
                results[tag] = r
                while nxt in results:
                    yield results.pop(nxt)
                    nxt += 1
        except JobsLost as e:
            raise JobsLost([items[int(i)] for i in e.lost]) from None

    def shutdown(self) -> None:
        """Drop what is queued, wait for what runs, stop the workers."""
        self._queue.clear()
        self._close_pool()
        self._running.clear()

    def _fill(self) -> None:
        """Put queued jobs in the pool while a worker is free; a job that lost its worker runs alone."""
        assert self.jobs is not None
        while self._queue and len(self._running) < self.jobs:
            job = self._queue[0]
            if self._running and (job.attempts or any(j.attempts for j in self._running.values())):
                return
            if self._pool is None:
                self._pool = concurrent.futures.ProcessPoolExecutor(
                    max_workers=self.jobs, initializer=die_with_parent, initargs=(os.getpid(),)
                )
            try:
                fut = self._pool.submit(_call, job.fn, *job.args)
            except BrokenProcessPool:
                if self._running:  # it broke since the last wait: the running jobs will say so
                    return
                self._close_pool()  # a worker died idle: a new pool
                continue
            self._queue.popleft()
            self._running[fut] = job

    def _close_pool(self) -> None:
        if self._pool is not None:
            self._pool.shutdown(wait=True, cancel_futures=True)
            self._pool = None


def _broke(fut: concurrent.futures.Future[Any]) -> bool:
    return isinstance(fut.exception(), BrokenProcessPool)


# ----------------------------------------------------------------------------- Ray
_CONNECT_BOUNDS = {
    # Ray's own waits when it connects to an address (each about 3 s, one attempt): without them an
    # address that accepts TCP but never answers as Ray is retried for minutes
    "RAY_gcs_rpc_server_connect_timeout_s": "3",
    "RAY_py_gcs_connect_timeout_s": "3",
    "RAY_gcs_server_port_wait_time_s": "1",
}


class RayExecutor:
    """``map(fn, iterable)`` over ``ray.remote`` tasks, results in input order.

    Connects to ``address`` (else the ``RAY_ADDRESS`` environment variable) or, with neither, starts a
    local Ray instance on ``jobs`` CPUs (default: all) and shuts it down on :meth:`shutdown`. A Ray
    instance that is already running in this process is used as it is. The workers must be able to
    import nfgrip (on a cluster: nfgrip installed on the nodes, or a ``runtime_env``).

    An address must accept a TCP connection within :data:`CONNECT_TIMEOUT_S` and then answer as Ray
    within about 10 s, else :class:`~nfgrip_cli.errors.InputError` (Ray's own log lines while it
    connects are kept off the terminal unless it succeeds). A task whose worker died is retried by Ray
    (``max_retries=RETRIES``); when the raylet died, the tasks not yet fetched are submitted again on a
    new connection (or a new local instance), up to ``RETRIES`` times per map.
    """

    def __init__(self, address: str | None = None, jobs: int | None = None, retries: int = RETRIES):
        try:
            import ray
        except ImportError:
            raise InputError("--executor ray needs Ray: pip install 'nfgrip[ray]' (or pip install ray)") from None
        self._ray = ray
        self._started = False
        self.retries = retries
        self._jobs = jobs
        self._address = address or os.environ.get("RAY_ADDRESS") or None
        self._queue: collections.deque[tuple[Hashable, Callable[..., Any], tuple[Any, ...]]] = collections.deque()
        if not ray.is_initialized():
            self._connect()

    def _connect(self) -> None:
        ray, address = self._ray, self._address
        where = f"at {address}" if address else "locally"
        if address is not None:
            _check_reachable(address)
        try:
            with _bounded_env(_CONNECT_BOUNDS if address is not None else {}), _quiet_stderr():
                if address is not None:
                    ray.init(address=address, log_to_driver=False)
                else:
                    ray.init(num_cpus=self._jobs or os.cpu_count() or 1, include_dashboard=False, log_to_driver=False)
        except (ConnectionError, RuntimeError, ValueError) as e:
            first = (str(e).strip().splitlines() or [type(e).__name__])[0][:300]
            raise InputError(f"cannot start or reach Ray {where}: {first}") from None
        self._started = True

    def map(self, fn: Callable[[Any], Any], iterable: Iterable[Any]) -> Iterator[Any]:
        from ray.exceptions import OutOfMemoryError, RayError, RayTaskError, WorkerCrashedError

        ray = self._ray
        items = list(iterable)
        results: dict[int, Any] = {}
        lost: list[int] = []
        todo = list(range(len(items)))
        restarts = nxt = 0
        while todo:
            remote = ray.remote(max_retries=self.retries)(_call)
            # submit everything first: the cluster runs them in parallel
            refs = [(i, remote.remote(fn, items[i])) for i in todo]
            todo = []
            for k, (i, ref) in enumerate(refs):
                try:
                    results[i] = ray.get(ref)
                except RayTaskError:
                    raise  # the job itself raised: as it would in this process
                except (WorkerCrashedError, OutOfMemoryError):
                    lost.append(i)  # its worker died on every attempt Ray made
                except RayError:  # the raylet or its node died: nothing submitted on it comes back
                    rest = [j for j, _ in refs[k:]]
                    if restarts >= self.retries or not self._started:
                        lost.extend(rest)
                        break
                    restarts += 1
                    self.shutdown()
                    self._connect()
                    todo = rest
                    break
                while not lost and nxt in results:
                    yield results.pop(nxt)
                    nxt += 1
        if lost:
            raise JobsLost([items[i] for i in sorted(lost)])

    def submit(self, tag: Hashable, fn: Callable[..., Any], *args: Any) -> None:
        """Queue ``fn(*args)`` as a Ray task; its result comes out of :meth:`completed` under ``tag`` (as
        :class:`LocalPool`'s, so the same scheduling code runs on both)."""
        self._queue.append((tag, fn, args))

    def completed(self) -> Iterator[tuple[Hashable, Any]]:
        """``(tag, result)`` of every queued task as it finishes (tasks may be queued meanwhile); a task
        whose worker died is retried by Ray; when the raylet died, the tasks not yet fetched are submitted
        again on a new connection, up to ``retries`` times; then :class:`JobsLost` with the tags of the
        tasks lost (in submission order)."""
        from ray.exceptions import OutOfMemoryError, RayError, RayTaskError, WorkerCrashedError

        ray = self._ray
        remote = ray.remote(max_retries=self.retries)(_call)
        running: dict[Any, tuple[int, Hashable, Callable[..., Any], tuple[Any, ...]]] = {}
        lost: list[tuple[int, Hashable]] = []
        restarts = seq = 0
        while self._queue or running:
            while self._queue:
                tag, fn, args = self._queue.popleft()
                running[remote.remote(fn, *args)] = (seq, tag, fn, args)
                seq += 1
            ready, _ = ray.wait(list(running), num_returns=1)
            job = running.pop(ready[0])
            try:
                result = ray.get(ready[0])
            except RayTaskError:
                raise  # the job itself raised: as it would in this process
            except (WorkerCrashedError, OutOfMemoryError):
                lost.append(job[:2])  # its worker died on every attempt Ray made
                continue
            except RayError:  # the raylet or its node died: nothing submitted on it comes back
                rest = sorted([job, *running.values()], key=lambda j: j[0])
                running.clear()
                if restarts >= self.retries or not self._started:
                    lost += [j[:2] for j in rest]
                    break
                restarts += 1
                self.shutdown()
                self._connect()
                remote = ray.remote(max_retries=self.retries)(_call)
                self._queue.extendleft(reversed([j[1:] for j in rest]))
                continue
            yield job[1], result
        if lost:
            raise JobsLost([tag for _, tag in sorted(lost, key=lambda j: j[0])])

    def shutdown(self) -> None:
        if self._started:
            self._ray.shutdown()
            self._started = False


def _check_reachable(address: str) -> None:
    """``host:port`` (or ``ray://host:port``) accepts a TCP connection within CONNECT_TIMEOUT_S, else
    InputError. Other forms (``auto``) are left to Ray."""
    rest = address.strip().removeprefix("ray://")
    host, sep, port = rest.rpartition(":")
    if not sep or "://" in rest or not port.isdigit():
        return
    host = host.strip("[]") or "127.0.0.1"
    try:
        with socket.create_connection((host, int(port)), timeout=CONNECT_TIMEOUT_S):
            pass
    except TimeoutError:
        raise InputError(f"cannot reach Ray at {address}: no answer within {CONNECT_TIMEOUT_S:g} s") from None
    except (OSError, OverflowError, ValueError) as e:
        why = e.strerror if isinstance(e, OSError) and e.strerror else str(e)
        raise InputError(f"cannot reach Ray at {address}: {why}") from None


@contextlib.contextmanager
def _bounded_env(values: dict[str, str]) -> Iterator[None]:
    """``values`` in the environment (where the user has not set them) while connecting; taken back
    if the connection fails. Ray's core reads its settings once, at import, so they are read again."""
    added = [k for k in values if k not in os.environ]
    for k in added:
        os.environ[k] = values[k]
    _reread_ray_config()
    try:
        yield
    except BaseException:
        for k in added:
            os.environ.pop(k, None)
        _reread_ray_config()
        raise
    for k in added:  # connected: the settings in force stay as they are
        os.environ.pop(k, None)


def _reread_ray_config() -> None:
    with contextlib.suppress(Exception):  # an internal of Ray's, where there is one
        import importlib

        importlib.import_module("ray._raylet").Config.initialize("")


@contextlib.contextmanager
def _quiet_stderr() -> Iterator[None]:
    """File descriptor 2 to a temporary file (Ray's C++ core logs there); replayed if the block succeeds."""
    try:
        sys.stderr.flush()
        saved = os.dup(2)
    except (OSError, ValueError):  # no usable descriptor 2: nothing to keep quiet
        yield
        return
    with tempfile.TemporaryFile() as tmp:
        os.dup2(tmp.fileno(), 2)
        ok = False
        try:
            yield
            ok = True
        finally:
            with contextlib.suppress(OSError, ValueError):
                sys.stderr.flush()
            os.dup2(saved, 2)
            os.close(saved)
            if ok:
                tmp.seek(0)
                with contextlib.suppress(OSError, ValueError):
                    os.write(2, tmp.read(1 << 20))


@contextlib.contextmanager
def executor(name: str, jobs: int | None = None, ray_address: str | None = None) -> Iterator[Any]:
    """The executor called ``name`` (``local``: a :class:`LocalPool` on ``jobs`` cores; ``ray``), closed
    afterwards: :func:`job_pool`, but ``local`` with one job runs in this process (None)."""
    if name == "local" and jobs == 1:
        yield None
        return
    with job_pool(name, jobs, ray_address) as pool:
        yield pool


@contextlib.contextmanager
def job_pool(name: str, jobs: int | None, ray_address: str | None = None) -> Iterator[LocalPool | RayExecutor]:
    """A pool with ``map``, ``submit(tag, fn, *args)`` and ``completed()``: a :class:`LocalPool` of ``jobs``
    workers (``local``, default: one per core), or Ray. While ``ray`` is open, standard output goes to
    standard error."""
    if name == "local":
        with LocalPool(jobs) as pool:
            yield pool
    elif name == "ray":
        # Ray prints its error messages (a worker or raylet died) on standard output: keep them off
        # it, where the results may go
        with contextlib.redirect_stdout(sys.stderr):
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
