"""Live events across instances: PostgreSQL ``LISTEN`` / ``NOTIFY``.

Every instance on one PostgreSQL database runs a :class:`PgRelay`. The event bus hands it
each event it publishes (:meth:`PgRelay.send`, which only queues it); a sender thread
``NOTIFY``s it on :data:`CHANNEL` as ``{"o": <instance id>, "e": <event>}``, and a listener
thread ``LISTEN``s and gives the events of the *other* instances to
:meth:`app.events.EventBus.deliver_remote`. Both threads have their own autocommit
connection and reconnect with a back-off when the database goes away; events published
while it is away reach only this instance (they are live notices, not records: every plan
is in the database whatever happens to its notice). A payload over PostgreSQL's limit
(8000 bytes) is not relayed, and logged.

Ordering: PostgreSQL delivers notifications in commit order, and a plan's notice is sent
after its row is committed, so an instance that hears ``plan_created`` can read the plan.
"""

from __future__ import annotations

import logging
import queue
import secrets
import threading
from collections.abc import Callable
from typing import Any

import orjson
import psycopg
from sqlalchemy.engine import make_url

__all__ = ["CHANNEL", "MAX_PAYLOAD", "PgRelay", "conninfo"]

log = logging.getLogger(__name__)

CHANNEL = "camtrack_events"
MAX_PAYLOAD = 7900
_STOP = object()


def conninfo(database_url: str) -> str:
    """A libpq connection string from an SQLAlchemy URL (``postgresql+psycopg://...``)."""
    return make_url(database_url).set(drivername="postgresql").render_as_string(hide_password=False)


class PgRelay:
    """Relay events between instances through ``LISTEN`` / ``NOTIFY`` (module docstring).

    Parameters
    ----------
    database_url : str
        The SQLAlchemy URL of the shared PostgreSQL database.
    deliver : callable
        Called with each event another instance published.
    on_relay : callable, optional
        Called with ``"sent"``, ``"received"`` or ``"dropped"`` (the metrics' counter).
    """

    def __init__(self, database_url: str, deliver: Callable[[dict], None], *,
                 on_relay: Callable[[str], None] | None = None) -> None:
        self.dsn = conninfo(database_url)
        self.instance = secrets.token_hex(8)
        self._deliver = deliver
        self._on_relay = on_relay or (lambda _what: None)
        self._out: queue.Queue = queue.Queue(maxsize=10_000)
        self._stop = threading.Event()
        self.listening = threading.Event()
        self._threads = [threading.Thread(target=self._send_loop, name="camtrack-relay-send", daemon=True),
                         threading.Thread(target=self._listen_loop, name="camtrack-relay-listen", daemon=True)]

    def start(self, wait_s: float = 5.0) -> None:
        """Start both threads; wait up to ``wait_s`` for the listener to be in place."""
        for t in self._threads:
            t.start()
        if not self.listening.wait(wait_s):
            log.warning("event relay: not listening yet after %.1f s (will keep trying)", wait_s)

    def stop(self) -> None:
        self._stop.set()
        try:
            self._out.put_nowait(_STOP)
        except queue.Full:
            pass
        for t in self._threads:
            t.join(timeout=3)

    def send(self, event: dict) -> None:
        """Queue ``event`` for the other instances (never blocks; drops when flooded)."""
        payload = orjson.dumps({"o": self.instance, "e": event}).decode()
        if len(payload.encode()) > MAX_PAYLOAD:
            log.warning("event relay: %s event of %d bytes is over the NOTIFY limit; not relayed",
                        event.get("type"), len(payload))
            self._on_relay("dropped")
            return
        try:
            self._out.put_nowait(payload)
        except queue.Full:
            self._on_relay("dropped")

    # -- threads ------------------------------------------------------------------------
    def _connect(self) -> psycopg.Connection:
        return psycopg.connect(self.dsn, autocommit=True, connect_timeout=5)

    def _send_loop(self) -> None:
        conn: psycopg.Connection | None = None
        backoff = 0.1
        while not self._stop.is_set():
            item = self._out.get()
            if item is _STOP:
                break
            while not self._stop.is_set():
                try:
                    if conn is None or conn.closed:
                        conn = self._connect()
                    conn.execute("SELECT pg_notify(%s, %s)", (CHANNEL, item))
                    self._on_relay("sent")
                    backoff = 0.1
                    break
                except psycopg.Error as e:
                    log.warning("event relay: cannot notify (%s); retrying in %.1f s", e, backoff)
                    conn = _close(conn)
                    self._stop.wait(backoff)
                    backoff = min(backoff * 2, 5.0)
        _close(conn)

    def _listen_loop(self) -> None:
        backoff = 0.1
        while not self._stop.is_set():
            try:
                with self._connect() as conn:
                    conn.execute(f"LISTEN {CHANNEL}")
                    self.listening.set()
                    backoff = 0.1
                    while not self._stop.is_set():
                        for note in conn.notifies(timeout=0.5):
                            self._received(note.payload)
            except psycopg.Error as e:
                self.listening.clear()
                if self._stop.is_set():
                    break
                log.warning("event relay: listener lost its connection (%s); reconnecting in %.1f s", e, backoff)
                self._stop.wait(backoff)
                backoff = min(backoff * 2, 5.0)

    def _received(self, payload: str) -> None:
        try:
            msg = orjson.loads(payload)
            origin, event = msg["o"], msg["e"]
        except (orjson.JSONDecodeError, KeyError, TypeError):
            log.warning("event relay: a notification that is not ours: %.80s", payload)
            return
        if origin == self.instance or not isinstance(event, dict):
            return
        self._on_relay("received")
        try:
            self._deliver(event)
        except Exception:  # noqa: BLE001 - a subscriber's bug must not end the relay
            log.exception("event relay: delivering a %s event failed", event.get("type"))


def _close(conn: Any) -> None:
    if conn is not None:
        try:
            conn.close()
        except Exception:  # noqa: BLE001
            pass
    return None

