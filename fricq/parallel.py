"""The one worker pool of fricq: ``--jobs N`` for every parallel command.

Policy (one place, so every parallel path behaves alike):

* **Processes** for work that holds the GIL (the simulator and identification kernels);
  **threads** (``threads=True``) only for kernels that release it (``nogil``).
* **Start method: ``fork`` on Linux, ``spawn`` elsewhere** (:data:`START_METHOD`). A forked
  worker inherits the imported modules and numba's compiled kernels and starts in
  milliseconds; it needs no ``if __name__ == "__main__"`` guard in the caller's script.
  ``spawn`` re-imports everything (about a second per worker here) and is what macOS and
  Windows need (forking a process that has started Apple's frameworks is unsafe).
* **One thread of everything inside a worker.** Parallelism comes from the processes, so
  each worker limits OpenBLAS/MKL to one thread (threadpoolctl) and numba to
  ``max(1, cores // jobs)`` threads: more would oversubscribe the cores (measured by
  ``fricq batch``, 2 cores, 100 logs: ``--jobs 2`` took 165 s against 156 s for
  ``--jobs 1`` with free BLAS threads, and ran 1.97x faster than ``--jobs 1`` with one
  BLAS thread per worker).
* **No pool inside a pool, and no numba ``parallel=True`` kernel inside a worker.** With the
  GNU OpenMP threading layer (numba's choice here), a child forked after its parent has
  run a ``prange`` kernel is *terminated* the moment it runs one itself ("fork() called
  from a process already using GNU OpenMP"). Code that can run in a worker asks
  :func:`in_worker` and takes its serial path (as :mod:`fricq.identify.ramp` does);
  :func:`map_jobs` itself runs serially inside a worker.
* Pools start from the calling thread while no other thread of fricq's runs (a
  ``threads=True`` pool ends before a process pool starts): a forked child gets only the
  forking thread, and a lock another thread held at the fork would stay locked in it.

Every command reads ``--jobs N`` (default :func:`default_jobs`: the CPUs this process may
use) and passes it as ``jobs=`` to the library, which calls :func:`map_jobs`,
:func:`imap_jobs` or :func:`worker_pool`.
"""

from __future__ import annotations

import multiprocessing
import os
import sys
from collections.abc import Callable, Iterator, Sequence
from concurrent.futures import Executor, ProcessPoolExecutor, ThreadPoolExecutor, as_completed
from contextlib import contextmanager
from typing import Any, TypeVar

from fricq.errors import UsageError

__all__ = ["START_METHOD", "check_jobs", "default_jobs", "imap_jobs", "in_worker",
           "limit_threads", "map_jobs", "worker_pool"]

T = TypeVar("T")
R = TypeVar("R")

#: Start method of every worker process (see the module docstring for why).
START_METHOD = "fork" if sys.platform.startswith("linux") else "spawn"

_IN_WORKER = False


def default_jobs() -> int:
    """The CPUs this process may run on (its affinity mask, not the machine's count)."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # macOS, Windows
        return max(1, os.cpu_count() or 1)


def check_jobs(jobs: int, *, key: str = "--jobs") -> int:
    """Return `jobs` if it is a whole number >= 1, else raise :class:`UsageError`."""
    if isinstance(jobs, bool) or not isinstance(jobs, int) or jobs < 1:
        msg = f"must be a whole number >= 1, got {jobs!r}"
        raise UsageError(msg, key=key)
    return jobs


def in_worker() -> bool:
    """True inside a worker of :func:`map_jobs` or of any other process pool.

    A child of a caller's own pool counts too: it may have been forked from a process with
    numba's OpenMP threads running, so it must keep to serial kernels.
    """
    return _IN_WORKER or multiprocessing.parent_process() is not None


@contextmanager
def limit_threads(*, blas: int | None = 1, numba_threads: int | None = None) -> Iterator[None]:
    """Limit BLAS (threadpoolctl) and numba threads inside the block.

    Parameters
    ----------
    blas : int or None
        OpenBLAS/MKL threads; None leaves them.
    numba_threads : int or None
        numba's thread count, clipped to ``1 .. NUMBA_NUM_THREADS``; None leaves it.
    """
    previous = None
    if numba_threads is not None:
        import numba

        previous = numba.get_num_threads()
        numba.set_num_threads(max(1, min(numba_threads, numba.config.NUMBA_NUM_THREADS)))  # type: ignore[attr-defined]
    try:
        if blas is None:
            yield
        else:
            from threadpoolctl import threadpool_limits

            with threadpool_limits(limits=blas, user_api="blas"):
                yield
    finally:
        if previous is not None:
            import numba

            numba.set_num_threads(previous)


def _init_worker(numba_threads: int) -> None:
    """Process-pool initializer: mark the worker and give it its share of threads."""
    global _IN_WORKER
    _IN_WORKER = True
    from threadpoolctl import threadpool_limits

    # kept for the worker's life: the object restores the limits only if asked to
    threadpool_limits(limits=1, user_api="blas")
    if "numba" in sys.modules:  # a forked worker only; spawn sets it on first import
        import numba

        numba.set_num_threads(max(1, min(numba_threads, numba.config.NUMBA_NUM_THREADS)))  # type: ignore[attr-defined]


@contextmanager
def worker_pool(jobs: int, *, threads: bool = False) -> Iterator[Executor]:
    """An executor of `jobs` workers under the policy of this module.

    For callers that need the executor itself (``scipy.optimize.differential_evolution``
    takes ``workers=pool.map``). Prefer :func:`map_jobs`.
    """
    check_jobs(jobs, key="jobs")
    pool: Executor
    if threads:
        pool = ThreadPoolExecutor(max_workers=jobs)
    else:
        share = max(1, default_jobs() // jobs)
        pool = ProcessPoolExecutor(max_workers=jobs,
                                   mp_context=multiprocessing.get_context(START_METHOD),
                                   initializer=_init_worker, initargs=(share,))
    with pool:
        yield pool


def _serial(jobs: int, n_items: int, threads: bool) -> bool:
    return jobs <= 1 or n_items < 2 or (not threads and in_worker())


def imap_jobs(fn: Callable[[T], R], items: Sequence[T], *, jobs: int,
              threads: bool = False) -> Iterator[tuple[int, R]]:
    """Yield ``(index, fn(items[index]))`` as each finishes, over up to `jobs` workers.

    Serial (in this process, in order) when ``jobs == 1``, for fewer than two items, and
    inside a worker. `fn` and the items must pickle unless ``threads`` (module-level
    functions, plain data). An exception in `fn` is raised here, unchanged.
    """
    check_jobs(jobs, key="jobs")
    if _serial(jobs, len(items), threads):
        for k, item in enumerate(items):
            yield k, fn(item)
        return
    with worker_pool(min(jobs, len(items)), threads=threads) as pool:
        futures = {pool.submit(fn, item): k for k, item in enumerate(items)}
        try:
            for fut in as_completed(futures):
                yield futures[fut], fut.result()
        finally:
            for fut in futures:
                fut.cancel()


def map_jobs(fn: Callable[[T], R], items: Sequence[T], *, jobs: int, threads: bool = False,
             progress: Callable[[int, int], Any] | None = None) -> list[R]:
    """``[fn(x) for x in items]`` over up to `jobs` workers, results in input order.

    Parameters
    ----------
    fn : callable
        A module-level function (it is pickled to the workers) unless `threads`.
    items : sequence
        Its arguments, one per call.
    jobs : int
        Workers (>= 1; ``--jobs``). 1 runs in this process.
    threads : bool
        Threads instead of processes: only for `fn` that releases the GIL.
    progress : callable, optional
        ``progress(done, total)`` after each finished item (in this process).

    Raises
    ------
    UsageError
        If `jobs` < 1.
    """
    out: list[Any] = [None] * len(items)
    done = 0
    for k, value in imap_jobs(fn, items, jobs=jobs, threads=threads):
        out[k] = value
        done += 1
        if progress is not None:
            progress(done, len(items))
    return out
