"""The executors a campaign's runs go through: the local process pool (:class:`WorkerPool`, whose
workers die with their parent and run one BLAS thread each), a Dask cluster's executor, and
:func:`local_dask_cluster`, a Dask ``LocalCluster`` that does not pay for the nanny's allocator
settings (docs/design.md, "Campaigns")."""

from __future__ import annotations

import contextlib
import os
import signal
import sys
from collections.abc import Callable
from concurrent.futures import Executor, InvalidStateError, ProcessPoolExecutor
from concurrent.futures.process import BrokenProcessPool

from psoba.errors import InputError, is_whole


def _whole(v: object, least: int) -> bool:
    """A whole number ≥ least (booleans are not numbers)."""
    return is_whole(v) and v >= least


_LIMITS = None


def _worker_start(parent: int) -> None:
    """Worker initializer. Signals: the parent handles them and stops its workers, so a worker
    ignores Ctrl-C (which the terminal sends to every process of the group) and dies at once of
    SIGTERM or SIGHUP; on Linux it is also sent SIGTERM when the parent dies, however it dies.
    Threads: one BLAS thread per process (K processes × K threads oversubscribe the cores: on 2
    cores a planning run took 2.3 times as long). Dask's nanny sets the same through
    OPENBLAS_NUM_THREADS/OMP_NUM_THREADS for its workers."""
    global _LIMITS
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    for name in ("SIGTERM", "SIGHUP"):
        if hasattr(signal, name):
            signal.signal(getattr(signal, name), signal.SIG_DFL)
    if sys.platform.startswith("linux"):
        with contextlib.suppress(OSError, AttributeError):
            import ctypes

            pr_set_pdeathsig = 1
            ctypes.CDLL(None, use_errno=True).prctl(pr_set_pdeathsig, int(signal.SIGTERM))
    if os.getppid() != parent:  # the parent died before the line above
        os._exit(1)
    from threadpoolctl import threadpool_limits

    _LIMITS = threadpool_limits(limits=1)


def core_count() -> int:
    """The cores this process may run on."""
    if hasattr(os, "sched_getaffinity"):
        with contextlib.suppress(OSError):
            return max(1, len(os.sched_getaffinity(0)))
    return os.cpu_count() or 1


def worker_count(workers: int | None, tasks: int | None = None) -> int:
    """The number of local worker processes: ``workers``, or one per core when None; never more
    than ``tasks`` (a process with nothing to do costs its memory and its start)."""
    n = core_count() if workers is None else workers
    if not _whole(n, 1):
        raise InputError(f"--workers {workers!r}: give at least 1")
    return n if tasks is None else max(1, min(n, tasks))


class WorkerPool(ProcessPoolExecutor):
    """A process pool that goes down with its parent: :meth:`abort` cancels what has not
    started and stops the workers at once; each worker dies with the parent (see
    ``_worker_start``)."""

    def __init__(self, workers: int) -> None:
        super().__init__(max_workers=workers, initializer=_worker_start, initargs=(os.getpid(),))
        self._submitted: list = []

    def submit(self, fn, /, *args, **kwargs):
        f = super().submit(fn, *args, **kwargs)
        self._submitted.append(f)
        return f

    def busy(self) -> bool:
        return any(not f.done() for f in self._submitted)

    def abort(self) -> None:
        """Cancel the runs not started and stop every worker now (idempotent)."""
        processes = list((getattr(self, "_processes", None) or {}).values())
        manager = getattr(self, "_executor_manager_thread", None)  # shutdown forgets it
        self.shutdown(wait=False, cancel_futures=True)
        for p in processes:
            with contextlib.suppress(OSError, ValueError, AttributeError):
                p.terminate()
        for p in processes:
            with contextlib.suppress(OSError, ValueError, AttributeError, AssertionError):
                p.join(timeout=10)
                if p.is_alive():
                    p.kill()
                    p.join()
        # The pool's manager thread may have gone with the shutdown before it saw its workers die:
        # no future of a stopped pool is left waiting for ever.
        # The manager thread sees its workers die and fails their futures; once it has ended, a
        # future cancelled by the shutdown but never notified (invisible to wait() and
        # as_completed()) is notified here, and any other left open is failed.
        if manager is not None:
            manager.join(timeout=10)
            if manager.is_alive():
                return
        for f in self._submitted:
            if f.cancelled():  # once only: a second notice is logged as an "unexpected state"
                if getattr(f, "_state", "CANCELLED") == "CANCELLED":
                    with contextlib.suppress(RuntimeError):
                        f.set_running_or_notify_cancel()
            elif not f.done():
                with contextlib.suppress(InvalidStateError):
                    f.set_exception(BrokenProcessPool("the campaign's worker pool was stopped"))

    def close(self) -> None:
        """Shut down: wait for the workers when all runs are done, stop them otherwise."""
        if self.busy():
            self.abort()
        else:
            self.shutdown(wait=True)


def local_dask_cluster(workers: int = 2, **kwargs):
    """A Dask ``LocalCluster`` of ``workers`` single-threaded processes whose nanny does not set
    ``MALLOC_TRIM_THRESHOLD_`` (its default, 65536, hands every freed block over 128 kB back to
    the system and so turns each of the planner's large arrays into fresh pages; docs/design.md,
    "Campaigns"). The nanny's other settings (one BLAS thread) stay."""
    import dask
    from distributed import LocalCluster

    unset = {"distributed.nanny.pre-spawn-environ.MALLOC_TRIM_THRESHOLD_": None}
    with dask.config.set(unset):  # the nannies read it when the cluster starts them
        return LocalCluster(n_workers=workers, threads_per_worker=1, processes=True, **kwargs)


def make_executor(
    workers: int | None = None, scheduler: str | None = None, tasks: int | None = None
) -> tuple[Executor, Callable[[], None]]:
    """A process pool (``workers`` processes, one per core by default, at most ``tasks``), or a
    Dask cluster's executor; with the function that shuts it down."""
    if scheduler:
        try:
            from distributed import Client
        except ImportError:
            raise InputError("--scheduler needs dask.distributed: pip install '.[dask]'") from None
        try:
            client = Client(scheduler, timeout="7s")
        except (OSError, TimeoutError) as exc:
            raise InputError(
                f"the Dask scheduler at {scheduler} did not answer within 7 s ({type(exc).__name__}); start it or check the address"
            ) from None
        except ValueError as exc:
            raise InputError(
                f"--scheduler {scheduler!r}: {exc}; give an address like tcp://host:8786"
            ) from None
        ex = client.get_executor()
        return ex, client.close
    ex = WorkerPool(worker_count(workers, tasks))
    return ex, ex.close
