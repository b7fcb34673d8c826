"""The threads a plan's compiled work is spread over (slice tables, the DP beside them).

The kernels release the GIL, so on the 2 cores of a small machine a plan's legality
tables take about 0.6 of their serial time when two threads fill them, and the optimal
planner's DP of one block of slices runs while the next block is tabulated
(:func:`camtrack.tracking.optimal.optimal_search`). One process-wide pool serves every
plan; a task in it never waits for another task in it, so it cannot deadlock.
"""

from __future__ import annotations

import os
import threading
from collections.abc import Callable
from concurrent.futures import Future, ThreadPoolExecutor

import numpy as np

__all__ = ["MIN_COLUMNS", "TABLE_THREADS", "beside", "columns_in_parallel"]

#: Threads a plan uses at once (``CAMTRACK_TABLE_THREADS``; default: the machine's cores,
#: at most 4); 1 does everything in the calling thread.
TABLE_THREADS = max(1, int(os.environ.get("CAMTRACK_TABLE_THREADS", min(4, os.cpu_count() or 1))))
#: Fewest grid columns a thread is given: below this, splitting costs more than it saves.
MIN_COLUMNS = 256
_POOL: ThreadPoolExecutor | None = None
_POOL_LOCK = threading.Lock()


def _pool() -> ThreadPoolExecutor:
    global _POOL
    with _POOL_LOCK:
        if _POOL is None:
            _POOL = ThreadPoolExecutor(max(1, TABLE_THREADS - 1), thread_name_prefix="camtrack-plan")
        return _POOL


def beside(fn: Callable, *args) -> Future:
    """Run ``fn(*args)`` in the pool (in this thread, done, with one thread), so that the
    caller can work meanwhile; ``fn`` must not wait for the pool itself."""
    if TABLE_THREADS <= 1:
        f: Future = Future()
        try:
            f.set_result(fn(*args))
        except BaseException as e:  # noqa: BLE001 - handed back through the future
            f.set_exception(e)
        return f
    return _pool().submit(fn, *args)


def columns_in_parallel(fn: Callable[[np.ndarray, np.ndarray], np.ndarray], ks: np.ndarray,
                        iis: np.ndarray) -> np.ndarray:
    """``fn(ks, iis)`` computed in up to :data:`TABLE_THREADS` contiguous parts at once, the
    calling thread taking the first; the same rows, in order, as one call.

    Parameters
    ----------
    fn : callable
        Maps columns ``(ks, iis)`` (P,) to one row per column (P, ...); safe to call from
        several threads at once.
    ks, iis : ndarray, shape (P,)
    """
    parts = min(TABLE_THREADS, len(ks) // MIN_COLUMNS)
    if parts <= 1:
        return fn(ks, iis)
    cuts = np.linspace(0, len(ks), parts + 1).astype(np.int64)
    pool = _pool()
    futures = [pool.submit(fn, ks[a:b], iis[a:b]) for a, b in zip(cuts[1:-1], cuts[2:])]
    first = fn(ks[:cuts[1]], iis[:cuts[1]])
    return np.concatenate([first] + [f.result() for f in futures])
