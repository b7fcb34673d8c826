"""A small thread-safe publish / subscribe bus between the API, the 3D viewer and the pages.

Events are plain dicts ``{"type": ..., **data}``. Two kinds of subscriber:

- ``bus.listen(fn)``: ``fn(event)`` is called in the publisher's thread (the viewer uses
  it; it must be quick and must not raise); ``bus.listen(fn, remote=True)`` also gets the
  events other instances published (in the relay's thread);
- ``bus.subscribe(loop)``: an :class:`asyncio.Queue` fed thread-safely on ``loop`` (the
  server-sent-events stream ``GET /api/events`` uses one per browser). Streams get every
  event, this instance's and the others'.

``bus.publish(type, **data)`` is the one door for every event (plans, the viewer's state,
tours). With a relay attached (:meth:`EventBus.attach_relay`; on PostgreSQL,
:class:`app.relay.PgRelay`), each event is also sent to the other instances sharing the
database, which deliver it with :meth:`EventBus.deliver_remote`: a page on instance B
hears of a plan made on instance A.

Event types: ``plan_created`` ``{id, scene_id, source, session, draft, parent_id}``
whenever the plan service stores a plan (``source``: the page's :data:`CLIENT_HEADER`,
else ``"api"``, or ``"viewer"``; ``session``: the request's ``X-Camtrack-Session``, null
for API clients); ``state`` ``{reason, plan_id, scene_id, t, t_end, playing, speed, rev}``
whenever the viewer's shown plan or playback changes. ``bus.close()`` ends every stream
(shutdown).
"""

from __future__ import annotations

import asyncio
import logging
import signal
import threading
from collections.abc import Callable
from typing import Any

__all__ = ["CLIENT_HEADER", "CLOSED", "QUEUE_MAX", "EventBus", "chain_exit_signals"]

log = logging.getLogger(__name__)

#: Header the page sends with its own plan requests (its tab's id), echoed as ``source``.
CLIENT_HEADER = "x-camtrack-client"
CLOSED = {"type": "__closed__"}
#: Events held for one stream; past it a stalled browser loses its oldest events.
QUEUE_MAX = 256


class EventBus:
    """The publish / subscribe bus (see the module docstring).

    Parameters
    ----------
    on_publish : callable, optional
        Called with each event type published here (the metrics' counter).
    """

    def __init__(self, on_publish: Callable[[str], None] | None = None) -> None:
        self._lock = threading.Lock()
        self._listeners: list[tuple[Callable[[dict], None], bool]] = []
        self._queues: list[tuple[asyncio.AbstractEventLoop, asyncio.Queue]] = []
        self._relay: Any = None
        self._on_publish = on_publish
        self.closed = False

    # -- subscribers ----------------------------------------------------------------
    def listen(self, fn: Callable[[dict], None], *, remote: bool = False) -> Callable[[], None]:
        """Call ``fn(event)`` for every event published here (and, with ``remote``, for
        those of the other instances too); returns the function that stops it."""
        entry = (fn, remote)
        with self._lock:
            self._listeners.append(entry)

        def stop() -> None:
            with self._lock:
                if entry in self._listeners:
                    self._listeners.remove(entry)

        return stop

    def subscribe(self, loop: asyncio.AbstractEventLoop | None = None) -> asyncio.Queue:
        loop = loop or asyncio.get_running_loop()
        q: asyncio.Queue = asyncio.Queue(maxsize=QUEUE_MAX)
        with self._lock:
            self._queues.append((loop, q))
            if self.closed:
                q.put_nowait(CLOSED)
        return q

    def unsubscribe(self, q: asyncio.Queue) -> None:
        with self._lock:
            self._queues = [(lp, qq) for lp, qq in self._queues if qq is not q]

    @property
    def subscriber_count(self) -> int:
        with self._lock:
            return len(self._queues)

    # -- publishing -----------------------------------------------------------------
    def attach_relay(self, relay: Any) -> None:
        """Send every event published from now on to ``relay.send(event)`` as well."""
        self._relay = relay

    def publish(self, type_: str, **data: Any) -> dict:
        """Deliver ``{"type": type_, **data}`` here and, through the relay, everywhere."""
        event = {"type": type_, **data}
        self._deliver(event, remote=False)
        if self._on_publish is not None:
            self._on_publish(type_)
        relay = self._relay
        if relay is not None:
            relay.send(event)  # never blocks: the relay has its own thread
        return event

    def deliver_remote(self, event: dict) -> None:
        """An event another instance published: to the streams and the remote listeners."""
        self._deliver(event, remote=True)

    def _deliver(self, event: dict, *, remote: bool) -> None:
        with self._lock:
            listeners = [fn for fn, wants_remote in self._listeners if wants_remote or not remote]
            queues = list(self._queues)
        for fn in listeners:
            try:
                fn(event)
            except Exception:  # a listener's bug must not break the API call that published
                log.exception("event listener failed on %s", event.get("type"))
        for loop, q in queues:
            try:
                loop.call_soon_threadsafe(_offer, q, event)
            except RuntimeError:  # loop closed: that stream is gone
                self.unsubscribe(q)

    def close(self) -> None:
        """End every event stream (they reconnect to a new server, if any)."""
        with self._lock:
            self.closed = True
            queues = list(self._queues)
        for loop, q in queues:
            try:
                loop.call_soon_threadsafe(_offer, q, CLOSED)
            except RuntimeError:
                pass


def _offer(q: asyncio.Queue, event: dict) -> None:
    if q.full():  # a stalled browser: drop its oldest event rather than grow without bound
        try:
            q.get_nowait()
        except asyncio.QueueEmpty:
            pass
    q.put_nowait(event)


def chain_exit_signals(bus: EventBus) -> None:
    """On SIGINT / SIGTERM, end the event streams first, then run the handler already installed.

    uvicorn waits for open responses before it shuts down, and an event stream never ends
    by itself; called from the lifespan (after uvicorn has installed its handlers) this
    lets Ctrl-C stop the server at once. Does nothing off the main thread (TestClient).
    """
    if threading.current_thread() is not threading.main_thread():
        return
    for sig in (signal.SIGINT, signal.SIGTERM):
        try:
            previous = signal.getsignal(sig)
        except (ValueError, OSError):
            continue
        if not callable(previous) or getattr(previous, "_camtrack_chained", False):
            continue

        def handler(signum: int, frame: Any, _previous: Callable = previous) -> None:
            bus.close()
            _previous(signum, frame)

        handler._camtrack_chained = True  # type: ignore[attr-defined]
        try:
            signal.signal(sig, handler)
        except (ValueError, OSError):
            pass
