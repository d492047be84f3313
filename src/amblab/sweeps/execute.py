"""Where a sweep's runs are executed: in this process, on a process pool, or on Dask.

* ``jobs = 1``: one after another here (the designs of this process's cache are reused).
* ``jobs = N``: a :class:`concurrent.futures.ProcessPoolExecutor` of ``N`` workers started by
  a fork server that has imported amblab once (``forkserver`` start method; each worker loads
  the compiled kernel from numba's on-disk cache, ``cache=True``). The designs this process
  made while checking the runs are sent with the base scenario, so a worker designs only
  what was not designed here (a design key that varies). Runs are streamed: at most ``2 N``
  are in flight, the next one is submitted as one finishes, and rows come back in the order
  they finish.
* Dask: ``scheduler = "tcp://HOST:PORT"`` (a running ``distributed`` cluster whose workers
  have amblab installed and see the scenario's relative files), or ``dask = True`` for a
  :class:`distributed.LocalCluster` of ``jobs`` single-threaded worker processes started here
  and closed at the end (forked, as the pool's, from a fork server that imported Dask and
  amblab once; one BLAS thread; no statistical profiler). The base
  scenario is scattered once to every worker; the runs go in tasks of up to
  :data:`DASK_BATCH` runs (about 16 tasks per worker), each task's rows coming back
  together.

Worker processes run with one BLAS thread (``OPENBLAS_NUM_THREADS=1`` and the like): the
matrices are small and several BLAS threads per worker only fight over the cores.
"""

from __future__ import annotations

import multiprocessing
import os
import shutil
import tempfile
from collections.abc import Iterator, Sequence
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from contextlib import contextmanager
from typing import Any

from ..errors import ConfigError, ResourceError
from .point import SweepBase, run_point

__all__ = ["execute", "default_jobs", "check_scheduler", "SCHEDULER_TIMEOUT_S", "DASK_BATCH"]

#: how long a Dask scheduler may take to answer the first connection [s]
SCHEDULER_TIMEOUT_S = 5.0

_THREAD_VARS = ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS")

Task = tuple[int, dict[str, Any]]

_WORKER_BASE: SweepBase | None = None


def default_jobs() -> int:
    """The number of cores this process may use."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # pragma: no cover - not Linux
        return max(1, os.cpu_count() or 1)


@contextmanager
def _worker_env(values: dict[str, str]):
    """``os.environ`` with ``values`` set (processes started inside inherit them)."""
    old = {k: os.environ.get(k) for k in values}
    os.environ.update(values)
    try:
        yield
    finally:
        for k, v in old.items():
            if v is None:
                os.environ.pop(k, None)
            else:
                os.environ[k] = v


def _one_blas_thread():
    return _worker_env(dict.fromkeys(_THREAD_VARS, "1"))


#: a local Dask cluster's workers: no statistical profiler (a stack sample every 10 ms in
#: every worker: CPU taken from the runs), started by a fork server (below). Set as Dask
#: configuration around the cluster's start: each nanny sends its configuration to its
#: worker, which takes it over its own environment (an environment variable was not seen)
_LOCAL_CONFIG = {"distributed.worker.profile.enabled": False,
                 "distributed.worker.multiprocessing-method": "forkserver",
                 # the periodic work of every process (scheduler, nannies and client here,
                 # each worker): an event-loop watchdog every 20 ms, system and memory
                 # monitors every 0.5 / 0.1 s. Idle, a 2-worker cluster took 4.4 % of a core
                 # here and 2.5 % per worker (CPU that grows with the wall time, not the
                 # runs); with these 0.8 % and 0.3 % (notes/i24-mc.md)
                 "distributed.admin.tick.interval": "1s",
                 "distributed.admin.system-monitor.interval": "5s",
                 "distributed.worker.memory.monitor-interval": "1s",
                 "distributed.deploy.cluster-repr-interval": "5s"}
#: what the fork server imports once before it forks each worker (Dask's and amblab's
#: modules: a spawned worker imported them itself, each one)
_FORKSERVER_PRELOAD = ["distributed", "amblab.sweeps.point", "amblab.runner"]


def _local_cluster(jobs: int, scratch: str):
    """A :class:`distributed.LocalCluster` of ``jobs`` single-threaded worker processes
    forked from a fork server that imported Dask and amblab once (as the pool's workers;
    where the platform has no fork server, spawned), without the profiler, with slower
    watchdogs and monitors (:data:`_LOCAL_CONFIG`), one BLAS thread."""
    import dask
    from distributed import LocalCluster

    config = dict(_LOCAL_CONFIG)
    if "forkserver" not in multiprocessing.get_all_start_methods():  # pragma: no cover
        config.pop("distributed.worker.multiprocessing-method")
    with _one_blas_thread(), dask.config.set(config):
        if "distributed.worker.multiprocessing-method" in config:
            import distributed.utils as du

            # a fork server already running (a pool sweep before) keeps what it imported;
            # Dask's own list (its packages, pandas among them, each imported here first to
            # see if it is installed) is not set: the flag it checks says a list is set
            multiprocessing.get_context("forkserver").set_forkserver_preload(
                _FORKSERVER_PRELOAD)
            du._forkserver_preload_set = True
        return LocalCluster(n_workers=jobs, threads_per_worker=1, processes=True,
                            dashboard_address=None, local_directory=scratch)


def check_scheduler(address: str, timeout_s: float = SCHEDULER_TIMEOUT_S) -> None:
    """Refuse a Dask scheduler address that is malformed (:class:`ConfigError`) or that
    accepts no connection within ``timeout_s`` (:class:`ResourceError`), before a sweep makes
    its output directory (a plain TCP connection: no Dask import, no 30 s client timeout)."""
    import socket
    from urllib.parse import urlsplit

    if not isinstance(address, str):
        raise ConfigError("scheduler", address, "an address tcp://HOST:PORT")
    try:
        parts = urlsplit(address if "://" in address else f"tcp://{address}")
        host, port = parts.hostname, parts.port
    except ValueError:
        host = port = None
    if parts.scheme not in ("tcp", "tls") or not host or not port:
        raise ConfigError("scheduler", address, "an address tcp://HOST:PORT")
    try:
        with socket.create_connection((host, port), timeout=timeout_s):
            pass
    except OSError as exc:
        raise ResourceError(f"scheduler = {address!r} cannot be reached within {timeout_s:g} s "
                            f"({exc.strerror or exc}): start the Dask scheduler there, or run "
                            "without --scheduler (--jobs N or --dask)") from None


def _init_worker(base: SweepBase) -> None:
    global _WORKER_BASE
    _WORKER_BASE = base
    _load_designs(base)


_LOADED: set[str] = set()


def _load_designs(base: SweepBase) -> None:
    """The parent's designs into this worker's cache (once per sweep base)."""
    from ..design.cache import DESIGN_CACHE

    tag = f"{base.key}:{len(base.designs)}"
    if tag not in _LOADED:
        DESIGN_CACHE.load(base.designs)
        _LOADED.add(tag)


def _pool_task(index: int, values: dict, keep: bool):
    if _WORKER_BASE is None:  # _init_worker sets it in every pool worker
        raise ConfigError("sweep worker", None, "a worker started by the sweep's pool")
    return run_point(_WORKER_BASE, index, values, keep=keep)


def _dask_task(base: SweepBase, batch: list[Task], keep: bool) -> list:
    _load_designs(base)
    return [run_point(base, index, values, keep=keep) for index, values in batch]


#: runs per Dask task at most (a task of a few runs: the scheduler's per-task cost, a few
#: ms, spread over them; small enough that the last tasks do not leave workers idle)
DASK_BATCH = 16


def _batches(tasks: Sequence[Task], jobs: int) -> list[list[Task]]:
    """The runs in tasks of ``ceil(n / (16 jobs))`` runs, at most :data:`DASK_BATCH`: about
    16 tasks per worker (the load stays balanced), in the order given."""
    size = max(1, min(DASK_BATCH, -(-len(tasks) // (16 * max(1, jobs)))))
    return [list(tasks[i:i + size]) for i in range(0, len(tasks), size)]


def _serial(base: SweepBase, tasks: Sequence[Task], keep: bool) -> Iterator:
    for index, values in tasks:
        yield run_point(base, index, values, keep=keep)


def _pool(base: SweepBase, tasks: Sequence[Task], keep: bool, jobs: int) -> Iterator:
    ctx = multiprocessing.get_context("forkserver")
    ctx.set_forkserver_preload(["amblab.sweeps.point", "amblab.runner"])
    with _one_blas_thread():
        pool = ProcessPoolExecutor(max_workers=jobs, mp_context=ctx, initializer=_init_worker,
                                   initargs=(base,))
        todo = iter(tasks)
        running: set = set()
        try:
            for index, values in todo:
                running.add(pool.submit(_pool_task, index, values, keep))
                if len(running) >= 2 * jobs:
                    break
            while running:
                done, running = wait(running, return_when=FIRST_COMPLETED)
                for fut in done:
                    for index, values in todo:   # one new run per finished one
                        running.add(pool.submit(_pool_task, index, values, keep))
                        break
                    yield fut.result()
        finally:
            pool.shutdown(wait=True, cancel_futures=True)


def _dask(base: SweepBase, tasks: Sequence[Task], keep: bool, jobs: int,
          scheduler: str | None) -> Iterator:
    try:
        from distributed import Client, as_completed
    except ImportError:
        raise ConfigError("sweep.dask", True, 'the "distributed" package: '
                          'pip install "amblab[dask]"') from None
    cluster = None
    scratch = None
    if scheduler is None:  # the workers' spill space in a directory removed at the end
        scratch = tempfile.mkdtemp(prefix="amblab-dask-")
        try:
            cluster = _local_cluster(jobs, scratch)
            client = Client(cluster)
        except BaseException:
            if cluster is not None:
                cluster.close()
            shutil.rmtree(scratch, ignore_errors=True)
            raise
    else:
        client = Client(scheduler, timeout=f"{SCHEDULER_TIMEOUT_S:g}s")
    futures = []
    try:
        remote = client.scatter(base, broadcast=True)
        futures = [client.submit(_dask_task, remote, batch, keep, pure=False)
                   for batch in _batches(tasks, jobs if scheduler is None else
                                         max(1, len(client.nthreads())))]
        for fut in as_completed(futures):
            yield from fut.result()
    finally:
        if futures:
            client.cancel(futures)
        client.close()
        if cluster is not None:
            cluster.close()
        if scratch is not None:
            shutil.rmtree(scratch, ignore_errors=True)


def execute(base: SweepBase, tasks: Sequence[Task], *, jobs: int = 1, dask: bool = False,
            scheduler: str | None = None, keep: bool = False) -> Iterator:
    """Run the tasks ``(index, values)``; yield ``(row, results)`` as runs finish.

    Closing the iterator (an interrupt in the loop that consumes it) cancels the runs not
    started and shuts the workers down; the rows already yielded are the caller's.

    Parameters
    ----------
    base : SweepBase
    tasks : sequence of (int, dict)
    jobs : int
        Workers (1: in this process, unless Dask).
    dask : bool
        A local Dask cluster of ``jobs`` workers.
    scheduler : str, optional
        Address of a running Dask scheduler (``tcp://HOST:PORT``).
    keep : bool
        Return every run's :class:`~amblab.results.Results` too.
    """
    if isinstance(jobs, bool) or not isinstance(jobs, int) or jobs < 1:
        raise ConfigError("jobs", jobs, "a number of workers >= 1")
    if dask or scheduler is not None:
        return _dask(base.with_designs(), tasks, keep, jobs, scheduler)
    if jobs == 1 or len(tasks) <= 1:
        return _serial(base, tasks, keep)
    return _pool(base.with_designs(), tasks, keep, min(jobs, len(tasks)))
