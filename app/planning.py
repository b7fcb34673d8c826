"""The bounded planning pool: planning runs off the event loop, under a deadline.

At most ``max_concurrent_plans`` plans run at once, each in its own worker thread; a
request beyond that is refused at once (:class:`ServiceBusy`, 503 + Retry-After) instead
of queueing. The library's search checks the deadline (a ``time.monotonic()`` value)
cooperatively and returns a plan with status ``"timeout"``, so a worker stops on its own
once the deadline passes. A worker's slot is released only when its thread has really
finished, so even a search that overran its deadline cannot push the pool past its bound.

Thread safety: GEOS prepared geometries must not be queried from two threads at once (it
segfaults), so :class:`camtrack.Scene` hands each thread its own prepared copy; workers
can share scenes.
"""

from __future__ import annotations

import asyncio
import threading
import time
from collections.abc import Callable
from concurrent.futures import ThreadPoolExecutor
from typing import TypeVar

from app.errors import PlanTimeout, ServiceBusy

__all__ = ["PlanningPool"]

T = TypeVar("T")


class PlanningPool:
    """``await pool.run(fn)`` calls ``fn(deadline)`` in a worker thread."""

    def __init__(self, max_workers: int, deadline_s: float, *, grace_s: float = 2.0, retry_after_s: int = 1) -> None:
        self.max_workers = max_workers
        self.deadline_s = deadline_s
        self.grace_s = grace_s
        self.retry_after_s = retry_after_s
        self._executor = ThreadPoolExecutor(max_workers=max_workers, thread_name_prefix="camtrack-plan")
        self._lock = threading.Lock()
        self._busy = 0

    @property
    def busy(self) -> int:
        return self._busy

    def _release(self, _fut: object) -> None:
        with self._lock:
            self._busy -= 1

    async def run(self, fn: Callable[[float], T]) -> T:
        """Run ``fn(deadline)``; raise ServiceBusy when full, PlanTimeout when it overruns."""
        with self._lock:
            if self._busy >= self.max_workers:
                raise ServiceBusy(f"all {self.max_workers} planning workers are busy; retry shortly",
                                  self.retry_after_s)
            self._busy += 1
        deadline = time.monotonic() + self.deadline_s
        try:
            fut = self._executor.submit(fn, deadline)
        except BaseException:
            self._release(None)
            raise
        fut.add_done_callback(self._release)
        try:
            # shield: a cancelled request (client gone) must not orphan the slot's bookkeeping
            return await asyncio.wait_for(asyncio.shield(asyncio.wrap_future(fut)),
                                          timeout=self.deadline_s + self.grace_s)
        except TimeoutError:
            raise PlanTimeout(f"planning did not finish within the {self.deadline_s:g} s deadline") from None

    def shutdown(self) -> None:
        self._executor.shutdown(wait=True, cancel_futures=True)
