"""The threads a plan's compiled work is spread over: its slice legality tables, in parts.

The kernels release the GIL, so on the 2 cores of a small machine a plan's legality
tables take about 0.6 of their serial time when two threads fill them. (Running the
optimal planner's DP of one block beside the next block's tables gained nothing more in
A/B runs: the DP is the smaller part.) One process-wide pool serves every plan; work goes
to it only when a core would be idle otherwise (:func:`planning` counts the plans being
made: in a loaded service the planning workers already use the cores), and a task in it
never waits for another task in it, so it cannot deadlock.
"""

from __future__ import annotations

import os
import threading
from collections.abc import Callable, Iterator
from concurrent.futures import Future, ThreadPoolExecutor
from contextlib import contextmanager

import numpy as np

__all__ = ["MIN_COLUMNS", "TABLE_THREADS", "columns_in_parallel", "planning"]

#: Threads a plan uses at once (``CAMTRACK_TABLE_THREADS``; default: the machine's cores,
#: at most 4); 1 does everything in the calling thread.
TABLE_THREADS = max(1, int(os.environ.get("CAMTRACK_TABLE_THREADS", min(4, os.cpu_count() or 1))))
#: Fewest grid columns a thread is given: below this, splitting costs more than it saves.
MIN_COLUMNS = 256
_POOL: ThreadPoolExecutor | None = None
_POOL_LOCK = threading.Lock()
_busy = 0  # tasks in the pool, queued or running (under _POOL_LOCK)
_active = 0  # plans being made in this process, each in its own thread (under _POOL_LOCK)


@contextmanager
def planning() -> Iterator[None]:
    """Mark the calling thread as making a plan while the block runs: the pool is used only
    while plans and pool tasks together leave a core idle (:data:`TABLE_THREADS`), so a
    service whose planning workers already fill the cores plans each in one thread."""
    global _active
    with _POOL_LOCK:
        _active += 1
    try:
        yield
    finally:
        with _POOL_LOCK:
            _active -= 1


def _done(_: Future) -> None:
    global _busy
    with _POOL_LOCK:
        _busy -= 1


def _submit_if_idle(fn: Callable, *args) -> Future | None:
    """``fn(*args)`` in the pool while the plans being made and the pool's tasks leave a core
    of :data:`TABLE_THREADS` idle, else None: a busy machine (other plans of a loaded
    service) never makes a plan wait for a thread; the caller does the work itself."""
    global _POOL, _busy
    with _POOL_LOCK:
        if TABLE_THREADS <= 1 or max(_active, 1) + _busy >= TABLE_THREADS:
            return None
        if _POOL is None:
            _POOL = ThreadPoolExecutor(TABLE_THREADS - 1, thread_name_prefix="camtrack-plan")
        _busy += 1
    f = _POOL.submit(fn, *args)
    f.add_done_callback(_done)
    return f


def columns_in_parallel(fn: Callable[[np.ndarray, np.ndarray], np.ndarray], ks: np.ndarray,
                        iis: np.ndarray) -> np.ndarray:
    """``fn(ks, iis)`` computed in up to :data:`TABLE_THREADS` contiguous parts at once, the
    calling thread taking the first and any part no idle pool thread takes; the same rows,
    in order, as one call.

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
    spans = list(zip(cuts[1:-1], cuts[2:]))
    futures = [_submit_if_idle(fn, ks[a:b], iis[a:b]) for a, b in spans]
    rows = [fn(ks[:cuts[1]], iis[:cuts[1]])]
    for f, (a, b) in zip(futures, spans):
        rows.append(fn(ks[a:b], iis[a:b]) if f is None else f.result())
    return np.concatenate(rows)
