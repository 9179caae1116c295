"""Where a sweep's batches run: a Dask LocalCluster (the default), an existing Dask scheduler,
or this process (``workers=0``) — the same batches, the same rows, on every backend.

The LocalCluster has one single-threaded worker process per core, on 127.0.0.1 only, no
dashboard; every worker runs its BLAS on one thread (the points are small dense problems: a
multi-threaded BLAS only spins) and loads optnano's numba kernels once, from numba's on-disk
cache, before its first batch.  The sweep's :class:`~optnano.sweep.evaluate.Evaluator` is sent
to each worker once; a task is one batch of points.  A worker that dies has its batch run again
on another one (the rows are the same); the client writes each finished batch as a chunk.
"""

from __future__ import annotations

import enum
import logging
import os
import threading
import time
import warnings
from dataclasses import dataclass
from typing import Any, Callable, Iterator

from optnano.errors import InputError
from optnano.sweep.evaluate import Evaluator, evaluate_batch
from optnano.sweep.points import Point, iter_batches

__all__ = ["Backend", "Engine", "EngineSettings", "run_batches", "batch_size", "check_scheduler",
           "TASK_TARGET_S"]

#: the work a task should carry: the engine costs about 2 ms a task (0.4 % of this), and the
#: client writes one chunk a task (a few ms each, then read back once at the end)
TASK_TARGET_S = 0.5
#: at least this many tasks per worker (so that the last ones balance)
TASKS_PER_WORKER = 3

#: one BLAS / OpenMP / numba thread in every worker process
WORKER_ENV = {"OMP_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1", "MKL_NUM_THREADS": "1",
              "NUMBA_NUM_THREADS": "1"}


class Backend(str, enum.Enum):
    """Where the batches run."""

    LOCAL = "local"          # a LocalCluster started for the sweep
    SCHEDULER = "scheduler"  # an existing Dask scheduler (tcp://HOST:PORT)
    INPROCESS = "inprocess"  # this process, one batch after the other


@dataclass(frozen=True)
class EngineSettings:
    """How to run: ``scheduler`` (an address, or None), ``workers`` (LocalCluster processes;
    0: in this process; None: one per core)."""

    scheduler: str | None = None
    workers: int | None = None

    @property
    def backend(self) -> Backend:
        """The backend these settings select."""
        if self.scheduler:
            return Backend.SCHEDULER
        return Backend.INPROCESS if self.workers == 0 else Backend.LOCAL

    def n_workers(self) -> int:
        """The LocalCluster's worker processes."""
        return self.workers if self.workers else (os.cpu_count() or 1)


def batch_size(point_s: float, remaining: int, workers: int) -> int:
    """Points per task: enough work that the engine's overhead stays under 1 %, few enough
    that every worker gets :data:`TASKS_PER_WORKER` tasks."""
    by_work = max(1, int(TASK_TARGET_S / max(point_s, 1e-6)) + 1)
    by_balance = max(1, -(-remaining // (TASKS_PER_WORKER * max(workers, 1))))
    return max(1, min(by_work, by_balance))


def _warm_worker() -> bool:
    """Load the compiled kernels (numba's cache) and fix the worker's threads."""
    os.environ.update(WORKER_ENV)
    from optnano.simulate import _warm_up

    _warm_up()
    return True


Rows = list[dict[str, Any]]
#: a finished batch: its rows, its wall time and CPU time where it ran, s
Batch = tuple[Rows, float, float]


def _inprocess(ev: Evaluator, batches: list[list[Point]]) -> Iterator[Batch]:
    for b in batches:
        yield evaluate_batch(ev, b)


def _local_cluster(n: int) -> Any:
    import dask
    from distributed import LocalCluster

    dask.config.set({"distributed.nanny.pre-spawn-environ": dict(WORKER_ENV)})
    with warnings.catch_warnings():  # its status page on 127.0.0.1, another port if 8787 is taken
        warnings.filterwarnings("ignore", message="Port .* is already in use", category=UserWarning)
        return LocalCluster(n_workers=n, threads_per_worker=1, processes=True, host="127.0.0.1",
                            dashboard_address=None, silence_logs=logging.CRITICAL,
                            env=dict(WORKER_ENV))


def check_scheduler(address: str) -> None:
    """Refuse, at once, an address that is not ``tcp://HOST:PORT`` or where nothing listens.

    Raises
    ------
    InputError
        The address is malformed or nothing answers there within 3 s.
    """
    import socket
    from urllib.parse import urlsplit

    parts = urlsplit(address)
    if parts.scheme != "tcp" or not parts.hostname or parts.port is None:
        raise InputError(f"`scheduler` {address!r}: expected an address like tcp://HOST:PORT.")
    try:
        socket.create_connection((parts.hostname, parts.port), timeout=3).close()
    except OSError as exc:
        raise InputError(f"`scheduler` {address}: cannot connect ({exc.strerror or exc}); is a "
                         "Dask scheduler running there (dask scheduler --port PORT)?") from None


def _client(settings: EngineSettings) -> tuple[Any, Any]:
    from distributed import Client

    if settings.backend is Backend.SCHEDULER:
        address = str(settings.scheduler)
        check_scheduler(address)
        try:
            return None, Client(address, timeout=10)
        except (OSError, TimeoutError) as exc:
            raise InputError(f"`scheduler` {address}: cannot connect ({exc}).") from None
    cluster = _local_cluster(settings.n_workers())
    return cluster, Client(cluster)


class Engine:
    """The backend of one sweep command, started once: its cluster starts in a background
    thread as soon as the sweep begins (while this process designs the base controllers and
    times its pilot points) and serves every sweep of the command (the nominal one and the
    robust re-tune's).  Use as a context manager; :meth:`connect` waits for it."""

    def __init__(self, settings: EngineSettings) -> None:
        self.settings = settings
        self.facts: dict[str, Any] = {"backend": settings.backend.value, "start_s": 0.0,
                                      "workers": 0}
        self._thread: threading.Thread | None = None
        self._made: tuple[Any, Any] | None = None
        self._error: BaseException | None = None
        self._t0 = time.perf_counter()

    def __enter__(self) -> "Engine":
        if self.settings.backend is not Backend.INPROCESS:
            self._t0 = time.perf_counter()
            self._thread = threading.Thread(target=self._start, name="optnano-sweep-cluster",
                                            daemon=True)
            self._thread.start()
        return self

    def _start(self) -> None:
        try:
            cluster, client = _client(self.settings)
            self._made = (cluster, client)
            client.run(_warm_worker)
            self.facts.update(start_s=time.perf_counter() - self._t0,
                              workers=len(client.scheduler_info()["workers"]))
        except BaseException as exc:  # noqa: BLE001 - raised where the client is asked for
            self._error = exc

    def connect(self) -> Any:
        """The Dask client, once the cluster is up (the time waited is ``facts["waited_s"]``).

        Raises
        ------
        InputError
            The scheduler cannot be reached.
        """
        if self._thread is None:
            raise RuntimeError("the engine runs in process, or was not entered.")
        t0 = time.perf_counter()
        self._thread.join()
        if self._error is not None:
            raise self._error
        assert self._made is not None
        if "waited_s" in self.facts:  # a later sweep of the command: the same cluster
            self.facts.update(start_s=0.0, waited_s=0.0, reused=True)
        else:
            self.facts["waited_s"] = time.perf_counter() - t0
        return self._made[1]

    def __exit__(self, *exc: Any) -> None:
        if self._thread is not None:
            self._thread.join()
        if self._made is not None:
            cluster, client = self._made
            client.close()
            if cluster is not None:
                cluster.close()
            self._made = None


def _distributed(ev: Evaluator, batches: list[list[Point]], engine: Engine,
                 started: Callable[[dict[str, Any]], None]) -> Iterator[Batch]:
    from distributed import as_completed

    client = engine.connect()
    started(dict(engine.facts))
    shared = client.scatter(ev, broadcast=True, hash=False)
    futures = [client.submit(evaluate_batch, shared, b, pure=False, retries=3) for b in batches]
    try:
        for fut in as_completed(futures):
            yield fut.result()
            fut.release()
    finally:
        client.cancel(futures)


def run_batches(ev: Evaluator, points: list[Point], size: int, engine: Engine,
                started: Callable[[dict[str, Any]], None]) -> Iterator[Batch]:
    """Every batch of ``points`` (``size`` a batch) on the engine, as each finishes: (its rows,
    its wall and CPU time where it ran).  ``started`` is called with the backend's facts once
    it is up."""
    batches = list(iter_batches(points, size))
    if not batches:
        return iter(())
    if engine.settings.backend is Backend.INPROCESS:
        started({"backend": Backend.INPROCESS.value, "start_s": 0.0, "workers": 0})
        return _inprocess(ev, batches)
    return _distributed(ev, batches, engine, started)
