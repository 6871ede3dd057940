"""Where the tasks of a sweep run: in this process, in a process pool, or on a Dask cluster.

An executor runs one module-level function over a list of picklable tasks and yields
``(index, result)`` pairs as the tasks finish, in any order (the sweep sorts the rows). The
interface is :class:`Executor`: :meth:`~Executor.map_unordered`, :meth:`~Executor.describe`
(what the manifest records) and :meth:`~Executor.close`; executors are context managers.

* :class:`LocalExecutor` (``local``): one after the other in this process.
* :class:`ProcessExecutor` (``process``, the default): a ``ProcessPoolExecutor`` started with
  ``spawn`` (matplotlib and threads make ``fork`` risky); a single task, or one worker, runs in
  this process instead.
* :class:`DaskExecutor` (``dask``): a ``distributed.Client`` on a scheduler address, or on a
  ``LocalCluster`` of worker processes that it starts and stops. Needs the optional extra
  ``ffntsm_cli[distributed]``, imported only here and only when used. The workers of a remote
  cluster need the same ffntsm_cli (and numpy) installed for identical results.

The executors run one task per worker process (or Dask worker thread) at a time, so each
worker runs the compiled kernel on one thread (:func:`one_kernel_thread`); in this process
(``local``, or a pool of one) the kernel keeps a thread per core.
"""

from __future__ import annotations

import multiprocessing
import os
import signal
import threading
import warnings
from collections.abc import Callable, Iterator, Sequence
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from contextlib import contextmanager
from typing import Any

from ffntsm_cli.errors import FfntsmError
from ffntsm_cli.kernels import THREADS_ENV

#: The executor names accepted by :func:`make_executor` (``--executor``).
EXECUTORS = ("process", "local", "dask")
#: Seconds an interrupted process pool is given to close its queues after its workers are
#: terminated.
TERMINATE_TIMEOUT = 10.0
#: How a missing dask installation is reported.
DASK_MISSING = ("the dask executor needs dask.distributed, which is not installed: "
                "pip install 'ffntsm_cli[distributed]'")


def one_kernel_thread() -> None:
    """Make this worker process run the kernel on one thread (``$FFNTSM_THREADS = 1``): its
    executor already runs a task per core, more threads would only compete for them."""
    os.environ[THREADS_ENV] = "1"


class Executor:
    """Runs ``fn`` over tasks; base class of the executors (itself: in this process).

    Attributes
    ----------
    kind : str
        The name used by ``--executor``.
    workers : int
        How many tasks can run at once.
    """

    kind = "local"

    def __init__(self):
        self.workers = 1

    def __enter__(self):
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def map_unordered(self, fn: Callable, tasks: Sequence) -> Iterator[tuple[int, Any]]:
        """Run ``fn(task)`` for every task; yield ``(index, result)`` as each one finishes.

        Parameters
        ----------
        fn : callable
            A module-level function (it is pickled by reference).
        tasks : sequence
            Picklable arguments, one call each.

        Yields
        ------
        (int, object)
            The task's index in ``tasks`` and ``fn``'s result.

        Raises
        ------
        Exception
            The first exception raised by a task; the remaining tasks are cancelled.
        """
        for i, task in enumerate(tasks):
            yield i, fn(task)

    def describe(self) -> dict:
        """What the manifest records: ``executor``, ``workers`` (and ``scheduler``)."""
        return {"executor": self.kind, "workers": self.workers}

    def close(self) -> None:
        """Release the workers (idempotent)."""


class LocalExecutor(Executor):
    """Every task in this process, one after the other."""


class ProcessExecutor(Executor):
    """A pool of worker processes started with ``spawn`` (or another start method).

    Parameters
    ----------
    workers : int, optional
        Pool size (default ``os.cpu_count()``). With one worker, or a single task, the tasks
        run in this process (the results are the same; no start-up cost).
    start_method : str
        ``spawn`` (default) or ``forkserver``.
    """

    kind = "process"

    def __init__(self, workers: int | None = None, start_method: str = "spawn"):
        super().__init__()
        self.workers = int(workers or os.cpu_count() or 1)
        if self.workers < 1:
            raise FfntsmError(f"--workers {workers}: must be at least 1")
        self.start_method = start_method
        self._pool: ProcessPoolExecutor | None = None

    def _ensure_pool(self) -> ProcessPoolExecutor:
        if self._pool is None:
            ctx = multiprocessing.get_context(self.start_method)
            self._pool = ProcessPoolExecutor(max_workers=self.workers, mp_context=ctx,
                                             initializer=one_kernel_thread)
        return self._pool

    def map_unordered(self, fn, tasks):
        if self.workers == 1 or len(tasks) <= 1:
            yield from super().map_unordered(fn, tasks)
            return
        pool = self._ensure_pool()
        futures = {pool.submit(fn, task): i for i, task in enumerate(tasks)}
        pending = set(futures)
        finished = False
        try:
            while pending:
                done, pending = wait(pending, return_when=FIRST_COMPLETED)
                for f in sorted(done, key=futures.__getitem__):
                    yield futures[f], f.result()
            finished = True
        finally:
            if not finished:  # an error or an interruption: stop the workers now
                for f in pending:
                    f.cancel()
                self._terminate()

    def _terminate(self) -> None:
        pool, self._pool = self._pool, None
        if pool is None:
            return
        # the running tasks would otherwise hold the interpreter's exit until they end
        for proc in list((getattr(pool, "_processes", None) or {}).values()):
            proc.terminate()
        # Then wait for the pool's manager thread to see the dead workers and close its queues:
        # shutdown(wait=False) leaves it racing the interpreter's exit, where its queue feeder
        # can print an OSError traceback (concurrent.futures, Python < 3.13). A thread with a
        # timeout makes sure an interrupted sweep never hangs on it.
        closer = threading.Thread(target=pool.shutdown, kwargs={"wait": True,
                                                                "cancel_futures": True},
                                  daemon=True)
        closer.start()
        closer.join(timeout=TERMINATE_TIMEOUT)

    def close(self) -> None:
        pool, self._pool = self._pool, None
        if pool is not None:
            pool.shutdown(wait=True, cancel_futures=True)


class DaskExecutor(Executor):
    """Tasks on a Dask distributed cluster.

    Parameters
    ----------
    scheduler : str, optional
        Scheduler address (``tcp://host:8786``). Without one, a ``LocalCluster`` of
        ``workers`` single-threaded worker processes is started, and stopped by :meth:`close`.
    workers : int, optional
        LocalCluster size (default ``os.cpu_count()``); ignored with a scheduler address.
    processes : bool
        LocalCluster workers as processes (default) or threads of this process. Worker
        processes, local or remote, run the kernel on one thread each (a worker plugin calls
        :func:`one_kernel_thread`); threads of this process share its environment and are
        left as they are.

    Raises
    ------
    FfntsmError
        When dask.distributed is not installed or the scheduler cannot be reached.
    """

    kind = "dask"

    def __init__(self, scheduler: str | None = None, workers: int | None = None,
                 processes: bool = True):
        super().__init__()
        try:
            import distributed
        except ImportError:
            raise FfntsmError(DASK_MISSING) from None
        import logging

        self._distributed = distributed
        self.scheduler = scheduler
        self._cluster = None
        if scheduler:
            try:
                self.client = distributed.Client(scheduler, timeout="10s")
            except (OSError, TimeoutError) as exc:
                raise FfntsmError(f"--scheduler {scheduler}: cannot reach the Dask scheduler "
                                  f"({exc})") from None
            info = self.client.scheduler_info()
            self.workers = sum(w.get("nthreads", 1) for w in info["workers"].values()) or 1
        else:
            self.workers = int(workers or os.cpu_count() or 1)
            with _workers_ignore_sigint(processes), warnings.catch_warnings():
                # the scheduler's HTTP server falls back to a free port when another cluster
                # holds 8787 (no dashboard is served): not worth a multi-line warning
                warnings.filterwarnings("ignore", message=r"Port \d+ is already in use")
                self._cluster = distributed.LocalCluster(
                    n_workers=self.workers, threads_per_worker=1, processes=processes,
                    dashboard_address=None, silence_logs=logging.ERROR)
            self.client = distributed.Client(self._cluster)
        if scheduler or processes:
            self.client.register_plugin(_one_thread_plugin(distributed)(),
                                        name="ffntsm-one-kernel-thread")

    def map_unordered(self, fn, tasks):
        if not tasks:
            return
        futures = self.client.map(fn, list(tasks), pure=False)
        index = {f.key: i for i, f in enumerate(futures)}
        finished = False
        try:
            for f in self._distributed.as_completed(futures):
                yield index[f.key], f.result()
            finished = True
        finally:
            if not finished:
                self.client.cancel(futures)

    def describe(self) -> dict:
        return {**super().describe(), "scheduler": self.scheduler or "LocalCluster"}

    def close(self) -> None:
        client, self.client = getattr(self, "client", None), None
        if client is not None:
            client.close()
        cluster, self._cluster = self._cluster, None
        if cluster is not None:
            cluster.close()


@contextmanager
def _workers_ignore_sigint(processes: bool):
    """Start worker processes with SIGINT ignored, so that Ctrl-C, which a terminal sends to
    the whole process group, reaches only this process: it stops the cluster, and the workers
    print no tracebacks.

    The workers inherit the disposition when they are spawned (a Python handler would be reset
    to the default in them), so SIGINT is ignored in this process too while the block runs,
    i.e. while the cluster starts; the previous handler is restored afterwards.

    Parameters
    ----------
    processes : bool
        Whether the workers are processes (threads share this process's handler: nothing to
        do), as for :class:`DaskExecutor`.
    """
    if not processes or threading.current_thread() is not threading.main_thread():
        yield
        return
    previous = signal.signal(signal.SIGINT, signal.SIG_IGN)
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, previous)


def _one_thread_plugin(distributed):
    """A Dask worker plugin class calling :func:`one_kernel_thread` on every worker, present and
    future (a class made here: dask is optional, and sends it to the workers by value)."""

    class OneKernelThread(distributed.WorkerPlugin):
        def setup(self, worker):
            one_kernel_thread()

    return OneKernelThread


def make_executor(kind: str = "process", workers: int | None = None,
                  scheduler: str | None = None) -> Executor:
    """The executor named by ``--executor``.

    Parameters
    ----------
    kind : {"process", "local", "dask"}
        See the module docstring.
    workers : int, optional
        Worker processes (process pool or LocalCluster; default every core).
    scheduler : str, optional
        Dask scheduler address (``dask`` only).

    Returns
    -------
    Executor

    Raises
    ------
    FfntsmError
        For an unknown name, options that do not apply, or a missing dask.
    """
    if kind not in EXECUTORS:
        raise FfntsmError(f"--executor {kind}: unknown executor (one of {', '.join(EXECUTORS)})")
    if workers is not None and workers < 1:
        raise FfntsmError(f"--workers {workers}: must be at least 1")
    if scheduler and kind != "dask":
        raise FfntsmError(f"--scheduler {scheduler}: applies to --executor dask only")
    if kind == "local":
        if workers not in (None, 1):
            raise FfntsmError(f"--workers {workers}: --executor local runs one task at a time")
        return LocalExecutor()
    if kind == "process":
        return ProcessExecutor(workers)
    return DaskExecutor(scheduler, workers)
