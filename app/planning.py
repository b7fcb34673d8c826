"""The bounded planning pool: a short queue in front of a few workers, deadlines, cancellation.

At most ``max_workers`` plans run at once, each in its own worker thread. A plan beyond
that waits its turn (first come, first served) in a queue of at most ``max_queue`` plans
for at most ``queue_wait_s`` seconds. It is refused (:class:`ServiceBusy`, 503 with
``Retry-After``) only

- at once, when the queue is full (``reason="queue_full"``) or when the wait, estimated
  from the recent plans' durations (their median, times the plans ahead per worker), would
  pass ``queue_wait_s`` (``reason="queue_wait"``);
- at the end of its wait, when no worker came free in time (``reason="queue_wait"``).

A worker's search gets a :class:`camtrack.Termination`: its deadline (``deadline_s``
from the moment the worker starts it) and the caller's cancellation event. The library
polls both between chunks of work and returns a plan with status ``"timeout"`` or
``"cancelled"``, so a worker stops on its own. A slot is released only when its thread
has really finished, so not even a search that overran its deadline can push the pool
past its bound. A caller that stops waiting (its task cancelled: the client went away)
leaves the queue at once; one already running sets its event and the worker ends soon.

Thread safety: GEOS prepared geometries must not be queried from two threads at once (it
segfaults), so :class:`camtrack.Scene` hands each thread its own prepared copy; workers
can share scenes.
"""

from __future__ import annotations

import asyncio
import contextvars
import math
import threading
import time
from collections import deque
from collections.abc import Callable
from concurrent.futures import Future, ThreadPoolExecutor
from typing import TypeVar

from app.errors import PlanTimeout, ServiceBusy
from camtrack.termination import Termination

__all__ = ["PlanningPool"]

T = TypeVar("T")


class PlanningPool:
    """``await pool.run(fn, cancel=event)`` calls ``fn(termination)`` in a worker thread.

    Parameters
    ----------
    max_workers : int
        Plans running at once.
    deadline_s : float
        Each plan's deadline, from the moment its worker starts it (s).
    grace_s : float
        How long past the deadline the caller still waits for a worker (s).
    retry_after_s : int
        The smallest ``Retry-After`` a refusal names (s).
    max_queue : int
        Plans that may wait for a worker.
    queue_wait_s : float
        The longest wait for a worker (s).
    """

    def __init__(self, max_workers: int, deadline_s: float, *, grace_s: float = 2.0, retry_after_s: int = 1,
                 max_queue: int = 0, queue_wait_s: float = 0.0) -> None:
        self.max_workers = max_workers
        self.deadline_s = deadline_s
        self.grace_s = grace_s
        self.retry_after_s = retry_after_s
        self.max_queue = max_queue
        self.queue_wait_s = queue_wait_s
        self._executor = ThreadPoolExecutor(max_workers=max_workers, thread_name_prefix="camtrack-plan")
        self._lock = threading.Lock()
        self._running = 0
        self._waiters: deque[tuple[asyncio.AbstractEventLoop, asyncio.Future]] = deque()
        self._recent: deque[float] = deque(maxlen=16)  # the last run times, for the wait estimate

    @property
    def busy(self) -> int:
        """Workers at work."""
        return self._running

    @property
    def queued(self) -> int:
        """Plans waiting for a worker."""
        return len(self._waiters)

    def expected_wait_s(self, position: int | None = None) -> float:
        """The estimated wait of a plan at ``position`` in the queue (default: a new one):
        the median of the recent run times, times the plans ahead of it per worker."""
        ahead = len(self._waiters) if position is None else position
        recent = sorted(self._recent)
        typical = recent[len(recent) // 2] if recent else 0.0
        return typical * (ahead + 1) / self.max_workers

    def _retry_after(self) -> int:
        return max(self.retry_after_s, math.ceil(self.expected_wait_s()))

    # -- slots ------------------------------------------------------------------------------
    def _release(self) -> None:
        """A worker finished: hand its slot to the first waiter, or free it."""
        with self._lock:
            while self._waiters:
                loop, fut = self._waiters.popleft()
                try:
                    loop.call_soon_threadsafe(self._grant, fut)
                    return
                except RuntimeError:  # that waiter's loop is closed: skip it
                    continue
            self._running -= 1

    def _grant(self, fut: asyncio.Future) -> None:
        if fut.done():  # cannot happen (a waiter never cancels its future); free the slot rather than lose it
            self._release()
        else:
            fut.set_result(True)

    async def _admit(self) -> None:
        """Take a slot, waiting for one if need be; :class:`ServiceBusy` when refused."""
        loop = asyncio.get_running_loop()
        with self._lock:
            if self._running < self.max_workers and not self._waiters:
                self._running += 1
                return
            if len(self._waiters) >= self.max_queue:
                raise ServiceBusy(f"all {self.max_workers} planning workers are busy and {len(self._waiters)} plans "
                                  "wait already; retry shortly", self._retry_after(), reason="queue_full")
            wait = self.expected_wait_s()
            if wait > self.queue_wait_s:
                raise ServiceBusy(f"the wait for a planning worker (about {wait:.1f} s) would pass the limit of "
                                  f"{self.queue_wait_s:g} s; retry shortly", self._retry_after(), reason="queue_wait")
            fut: asyncio.Future = loop.create_future()
            entry = (loop, fut)
            self._waiters.append(entry)
        try:
            await asyncio.wait({fut}, timeout=self.queue_wait_s)  # asyncio.wait never cancels fut
            if not fut.done():
                with self._lock:
                    if entry in self._waiters:
                        self._waiters.remove(entry)
                        raise ServiceBusy(f"no planning worker came free within {self.queue_wait_s:g} s; retry "
                                          "shortly", self._retry_after(), reason="queue_wait")
            await asyncio.shield(fut)  # granted (possibly just now, by a worker's thread); never cancel fut
        except asyncio.CancelledError:
            self._abandon(entry)
            raise

    def _abandon(self, entry: tuple[asyncio.AbstractEventLoop, asyncio.Future]) -> None:
        """A waiter gone (its request cancelled): leave the queue, or free the slot it was
        granted meanwhile as soon as the grant lands."""
        with self._lock:
            if entry in self._waiters:
                self._waiters.remove(entry)
                return
        fut = entry[1]
        if fut.done():
            self._release()
        else:
            fut.add_done_callback(lambda _f: self._release())

    # -- running ----------------------------------------------------------------------------
    async def run(self, fn: Callable[[Termination], T], *, cancel: threading.Event | None = None,
                  on_start: Callable[[], None] | None = None, finished: threading.Event | None = None) -> T:
        """Run ``fn(termination)`` in a worker once one is free.

        ``cancel`` (optional) is the event the search polls; ``on_start`` is called when
        the plan leaves the queue; ``finished`` is set when its worker is free again (even
        when nobody awaits the result any more). Raises :class:`ServiceBusy` when refused
        and :class:`PlanTimeout` when the worker overruns its deadline by ``grace_s``.
        """
        await self._admit()
        started = time.monotonic()
        if on_start is not None:
            on_start()
        stop = Termination(deadline=started + self.deadline_s, cancel=cancel)
        ctx = contextvars.copy_context()  # the request id and plan id follow into the worker's log lines
        try:
            fut = self._executor.submit(ctx.run, fn, stop)
        except BaseException:
            self._release()
            raise

        def done(_f: Future) -> None:
            self._recent.append(time.monotonic() - started)
            self._release()
            if finished is not None:
                finished.set()

        fut.add_done_callback(done)
        result = asyncio.wrap_future(fut)
        result.add_done_callback(_retrieved)  # nobody may be waiting any more (cancelled, timed out)
        try:
            # shield: a cancelled request (client gone) must not orphan the slot's bookkeeping
            return await asyncio.wait_for(asyncio.shield(result), timeout=self.deadline_s + self.grace_s)
        except TimeoutError:
            raise PlanTimeout(f"planning did not finish within the {self.deadline_s:g} s deadline") from None

    def shutdown(self) -> None:
        self._executor.shutdown(wait=True, cancel_futures=True)


def _retrieved(fut: asyncio.Future) -> None:
    """Mark a worker's outcome as seen, so an error nobody awaits is not logged as lost."""
    if not fut.cancelled():
        fut.exception()
