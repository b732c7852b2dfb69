"""Where chunks run: in this process, in local worker processes, or on a dask cluster.

Every runner has the same three methods -- ``submit(fn, *args)``, ``as_completed(handles)``
yielding ``(handle, result)``, and ``close(cancel)`` -- and runs the same chunk function on
the same inputs, so the results do not depend on the runner (tests/integration).

- :class:`SerialRunner`: in this process (one compile, no start-up cost).
- :class:`ThreadRunner`: threads of this process, for a few chunks: no start-up cost, and
  the chunks still run side by side, since the compiled programs (XLA) and the fit's
  kernels (numba, ``nogil``) run without Python's global lock.
- :class:`ProcessRunner`: ``concurrent.futures.ProcessPoolExecutor`` with the *spawn* start
  method (JAX is not fork-safe); each worker compiles once and keeps its programs.
- :class:`DaskRunner`: a ``dask.distributed`` client, to a scheduler address or to a
  ``LocalCluster`` of worker processes started here.

``dask.distributed`` is imported by :class:`DaskRunner` only (a stated exception to
importing at the top): the serial and process runners, and every process-pool worker that
imports this module with the chunk function, never need its 0.9 s import or the
configuration and logging it sets up on import.

Worker processes get single-threaded BLAS (one core each): parallelism comes from the
processes, and two processes each spreading over both cores only contend (a threaded BLAS
made the fits five times slower on a loaded machine).  XLA's flags stay the parent's: they
are part of the key of JAX's persistent compilation cache, so a worker with flags of its
own compiled again every program its parent (or a serial run) had compiled, 5-12 s each,
while single-threaded Eigen made no difference to these sequential loop programs (a warm
128-case free-flight sweep on 2 workers: 27.1-28.4 s with it, 26.5-27.8 s without).
"""

from __future__ import annotations

import gc
import multiprocessing
import os
import signal
from concurrent.futures import (
    FIRST_COMPLETED,
    CancelledError,
    ProcessPoolExecutor,
    ThreadPoolExecutor,
    wait,
)

from threadpoolctl import threadpool_limits

from iadsim.errors import InputError


def worker_environment() -> dict[str, str]:
    """Environment variables a worker process needs before it imports numpy or JAX: one
    BLAS thread, the CPU platform unless chosen otherwise, and the parent's XLA flags."""
    environment = {"JAX_PLATFORMS": os.environ.get("JAX_PLATFORMS", "cpu"),
                   "OMP_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1", "MKL_NUM_THREADS": "1"}
    if "XLA_FLAGS" in os.environ:
        environment["XLA_FLAGS"] = os.environ["XLA_FLAGS"]
    return environment


class _EnvironmentProcess(multiprocessing.context.SpawnProcess):
    """A spawned process started with extra environment variables (``_environment``)."""

    _environment: dict = {}

    def start(self):
        with _temporary_environment(self._environment):
            super().start()


class _EnvironmentSpawnContext:
    """The *spawn* multiprocessing context, whose processes start with ``environment``.

    Thread counts of BLAS (used by the fits) and XLA must be set before the child imports
    numpy or JAX, i.e. in the environment it is started with; the parent's own environment
    is restored right after each start.
    """

    def __init__(self, environment: dict[str, str]) -> None:
        self._context = multiprocessing.get_context("spawn")
        self._environment = dict(environment)

    def Process(self, *args, **kwargs):  # noqa: N802 (the multiprocessing API name)
        process = _EnvironmentProcess(*args, **kwargs)
        process._environment = self._environment
        return process

    def __getattr__(self, name):
        return getattr(self._context, name)


class _temporary_environment:  # noqa: N801 (a context manager used like a function)
    def __init__(self, environment: dict[str, str]) -> None:
        self.environment = environment
        self.saved: dict = {}

    def __enter__(self):
        self.saved = {key: os.environ.get(key) for key in self.environment}
        os.environ.update(self.environment)

    def __exit__(self, *exc) -> None:
        for key, value in self.saved.items():
            if value is None:
                os.environ.pop(key, None)
            else:
                os.environ[key] = value


def default_workers() -> int:
    """Local worker processes by default: one per core available to this process."""
    try:
        return max(len(os.sched_getaffinity(0)), 1)
    except AttributeError:  # not on Linux
        return max(os.cpu_count() or 1, 1)


class SerialRunner:
    """Run each chunk in this process when its results are asked for."""

    name = "serial"
    workers = 1
    #: Whether submitted chunks run while the caller goes on (here: when their results are
    #: asked for), and whether they run in this process (see
    #: :func:`iadsim.sweep.run.while_chunks_run`).
    concurrent = False
    in_this_process = True

    def submit(self, fn, *args):
        return (fn, args)

    def as_completed(self, handles):
        for handle in handles:
            fn, args = handle
            yield handle, fn(*args)

    def close(self, cancel: bool = False) -> None:
        pass


def _leave_on_interrupt() -> None:
    """A pool worker's start: Ctrl-C (SIGINT to the foreground process group) ends the
    worker at once and quietly; the parent stops the sweep and reports what is kept.  (By
    default a worker idle between tasks would print a KeyboardInterrupt traceback.)"""
    signal.signal(signal.SIGINT, lambda *_: os._exit(128 + signal.SIGINT))


class _PoolRunner:
    """A ``concurrent.futures`` executor as a runner (``self._pool``).

    After ``close(cancel=True)`` a wait in :meth:`as_completed` that sees no chunk finish
    within :attr:`POLL_S` raises ``CancelledError``: a process pool shut down while its
    workers die of the same Ctrl-C can leave a running chunk's future pending for ever,
    and a map thread of ``iadsim reproduce`` waiting on it kept the process from exiting
    (interrupts 8 s into a warm reproduction hung in 2 of 4 tries before this).
    """

    #: How often a wait for chunks checks whether the runner was closed [s].
    POLL_S = 0.25
    _cancelled = False

    def submit(self, fn, *args):
        return self._pool.submit(fn, *args)

    def as_completed(self, handles):
        pending = set(handles)
        while pending:
            done, pending = wait(pending, timeout=self.POLL_S, return_when=FIRST_COMPLETED)
            if not done and self._cancelled:
                raise CancelledError(f"the runner was closed with {len(pending)} chunk(s) "
                                     "unfinished")
            for future in done:
                yield future, future.result()

    def close(self, cancel: bool = False) -> None:
        self._cancelled = self._cancelled or cancel
        self._pool.shutdown(wait=not cancel, cancel_futures=cancel)


class ProcessRunner(_PoolRunner):
    """Local worker processes (spawned)."""

    name = "processes"
    concurrent = True
    in_this_process = False

    def __init__(self, workers: int) -> None:
        self.workers = workers
        self._pool = ProcessPoolExecutor(
            max_workers=workers, mp_context=_EnvironmentSpawnContext(worker_environment()),
            initializer=_leave_on_interrupt)


class ThreadRunner(_PoolRunner):
    """Threads of this process.

    For as many chunks as cores: a worker process costs 3-6 s to start (imports, program
    loads) before its first chunk, a thread nothing, and two chunks still integrate and fit
    at once.  The results are those of :class:`SerialRunner`, bit for bit (each chunk's
    programs and kernels are the same whichever thread runs them).  On Ctrl-C the chunks
    not started are cancelled; the process exits once the running ones return (threads
    cannot be stopped part-way), and their results are not kept.

    BLAS is held to one thread from start to :meth:`close`, as in a worker process: the
    fits' own limit (:func:`iadsim.analysis.fast_fit.fit_many`) is process-wide, and a
    thread leaving it would restore two BLAS threads under the other thread's fits.
    """

    name = "threads"
    concurrent = True
    in_this_process = True

    def __init__(self, workers: int) -> None:
        self.workers = workers
        self._blas = threadpool_limits(1, user_api="blas")
        self._pool = ThreadPoolExecutor(max_workers=workers, thread_name_prefix="iadsim-chunk")

    def close(self, cancel: bool = False) -> None:
        super().close(cancel)
        self._blas.restore_original_limits()


class DaskRunner:
    """Chunks as tasks on a ``dask.distributed`` cluster.

    Parameters
    ----------
    address
        Scheduler address (``tcp://host:8786``); None starts a ``LocalCluster`` here.
    workers
        Worker processes of that local cluster (one thread each).
    client
        An existing ``distributed.Client`` to use instead (not closed by :meth:`close`).
    """

    name = "dask"
    concurrent = True
    in_this_process = False

    def __init__(self, address: str | None = None, workers: int | None = None,
                 client=None) -> None:
        from distributed import Client, LocalCluster

        self._cluster = None
        self._own_client = client is None
        if client is not None:
            self._client = client
        elif address is not None:
            self._client = _connect(address)
        else:
            import dask

            # Set before the worker processes spawn (dask's pre-spawn-environ); the Nanny
            # writes them into this process's environment, which is restored afterwards.
            environment = worker_environment()
            with _temporary_environment(environment), dask.config.set(
                    {"distributed.nanny.pre-spawn-environ": environment}):
                self._cluster = LocalCluster(n_workers=workers or default_workers(),
                                             threads_per_worker=1, processes=True,
                                             dashboard_address=None)
            self._client = Client(self._cluster)
        self.workers = len(self._client.scheduler_info().get("workers", {})) or (workers or 1)
        self._submitted: list = []

    @property
    def client(self):
        return self._client

    def submit(self, fn, *args):
        future = self._client.submit(fn, *args, pure=False)
        self._submitted.append(future)
        return future

    def as_completed(self, handles):
        from distributed import as_completed

        yield from as_completed(list(handles), with_results=True)

    def close(self, cancel: bool = False) -> None:
        if cancel and self._submitted:
            try:
                self._client.cancel(self._submitted)
            except Exception:  # noqa: BLE001 -- best effort while interrupting
                pass
        if self._own_client:
            self._client.close()
            if self._cluster is not None:
                self._cluster.close()


def _connect(address: str):
    """A client of the scheduler at ``address``; an unreachable or malformed address is an
    input error naming it (dask gives up after its connect timeout, 30 s by default)."""
    from distributed import Client

    # Not the default client: one that fails to connect would leave dask configured for a
    # distributed scheduler with no client (``scheduler = "dask.distributed"``).
    try:
        return Client(address, set_as_default=False)
    except (OSError, ValueError, TypeError) as error:  # TimeoutError is an OSError
        failure = InputError("scheduler", "be the address of a running dask scheduler "
                             f"({type(error).__name__}: {error})", address)
    # Finalise the half-built client now: left to a later garbage collection, its __del__
    # can run inside the next Client's start-up and deadlock on dask's loop runner
    # (seen in the suite: a connect after a failed connect hung).
    gc.collect()
    raise failure from None


def make_runner(workers: int | None = None, scheduler: str | None = None,
                cluster_workers: int | None = None, client=None, chunks: int | None = None):
    """The runner for the options of ``iadsim sweep``.

    ``client`` (a ``distributed.Client``) or ``scheduler`` (an address) or
    ``cluster_workers`` (a local dask cluster of that many processes) select dask;
    otherwise ``workers`` local processes (default: one per core), serial for 1.  Given the
    number of ``chunks`` to compute: this process for one; by default (no ``workers``)
    threads of this process for up to one chunk per core (:class:`ThreadRunner`: a warm
    64-case free-flight sweep, 2 chunks, took 10.0-11.1 s in one thread and 7.6-8.0 s in
    two).
    """
    if client is not None or scheduler is not None or cluster_workers is not None:
        return DaskRunner(address=scheduler, workers=cluster_workers, client=client)
    if workers is not None and workers < 1:
        raise InputError("workers", "be >= 1", workers)
    if chunks is not None and chunks <= 1:
        return SerialRunner()
    if workers is None and chunks is not None and chunks <= default_workers():
        return ThreadRunner(chunks)
    workers = default_workers() if workers is None else workers
    return SerialRunner() if workers == 1 else ProcessRunner(workers)
