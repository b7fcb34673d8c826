"""Who may use the viewer's websocket: short-lived tokens and the connection's query.

viser has no authentication. When the service has an API key, a browser connects to the
viewer with a token from ``POST /api/viewer/token`` (a route behind the API key) in its
websocket URL: ``ws://host:port/?session=<id>&token=<token>``. A token is an HMAC of the
session and an expiry under a secret of this process; it is checked once, when the client
connects (:meth:`ViewerTokens.check`). A client without a valid token gets no scene and no
controls and is disconnected.

viser's client reconnects by itself with the URL it first used (after a network blip, a
laptop's sleep, a restart of the viewer), so its token may have expired by then: a session
that connected with a valid token may reconnect with that token for ``RECONNECT_S`` after
its last connection. A token of a session never seen still has ``TOKEN_TTL_S`` to connect.
"""

from __future__ import annotations

import hashlib
import hmac
import re
import secrets
import threading
import time
from collections import OrderedDict
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any
from urllib.parse import parse_qs, urlsplit

__all__ = ["RECONNECT_S", "TOKEN_TTL_S", "Connection", "ViewerTokens", "connection_of"]

#: Life of a new token (s): the time a page has to connect with it.
TOKEN_TTL_S = 600.0
#: How long after its last connection a session may reconnect with its expired token (s).
RECONNECT_S = 12 * 3600.0
#: Sessions remembered for reconnection, at most (the oldest are forgotten first).
MAX_SESSIONS = 10_000
_SESSION = re.compile(r"^[!-~]{1,128}$")


@dataclass(frozen=True)
class Connection:
    """What a viewer client said in its websocket URL."""

    session: str | None = None
    token: str | None = None
    embedded: bool = False


def connection_of(server: Any, client_id: int) -> Connection:
    """The query of a client's websocket request (viser 1.1.1 keeps the connection there)."""
    try:
        conn = server._websock_server._live_connections.get(client_id)  # noqa: SLF001 - viser has no API for it
        path = conn.request.path if conn is not None and conn.request is not None else "/"
    except AttributeError:
        path = "/"
    q = parse_qs(urlsplit(path).query)

    def one(name: str) -> str | None:
        v = q.get(name)
        return v[0] if v else None

    session = one("session")
    if session is not None and not _SESSION.match(session):
        session = None
    return Connection(session, one("token"), one("embed") in ("1", "true"))


def disconnect(server: Any, client_id: int, reason: str) -> None:
    """Close a client's websocket (from any thread)."""
    import asyncio

    ws = server._websock_server  # noqa: SLF001
    conn = ws._live_connections.get(client_id)  # noqa: SLF001
    loop = getattr(ws, "_background_event_loop", None)
    if conn is not None and loop is not None:
        asyncio.run_coroutine_threadsafe(conn.close(4401, reason[:100]), loop)


class ViewerTokens:
    """Issues and checks the viewer's connection tokens (one secret per process)."""

    def __init__(self, ttl_s: float = TOKEN_TTL_S, *, reconnect_s: float = RECONNECT_S,
                 clock: Callable[[], float] = time.time) -> None:
        self._secret = secrets.token_bytes(32)
        self.ttl_s = ttl_s
        self.reconnect_s = reconnect_s
        self._clock = clock
        self._seen: OrderedDict[str, float] = OrderedDict()  # session -> its last connection
        self._lock = threading.Lock()  # viser calls back on its own threads

    def _mac(self, session: str, expires: int) -> str:
        return hmac.new(self._secret, f"{session}|{expires}".encode(), hashlib.sha256).hexdigest()[:32]

    def issue(self, session: str) -> str:
        expires = int(self._clock() + self.ttl_s)
        return f"{expires}.{self._mac(session, expires)}"

    def check(self, token: str | None, session: str | None) -> bool:
        """Whether a client may connect: the token is this process's for ``session`` and has
        not expired, or it has and the session connected within ``reconnect_s``."""
        if not token or not session or "." not in token:
            return False
        head, mac = token.split(".", 1)
        if not head.isdigit() or not hmac.compare_digest(mac, self._mac(session, int(head))):
            return False
        now = self._clock()
        with self._lock:
            last = self._seen.get(session)
            if int(head) < now and (last is None or now - last > self.reconnect_s):
                return False
            self._seen[session] = now
            self._seen.move_to_end(session)
            while len(self._seen) > MAX_SESSIONS:
                self._seen.popitem(last=False)
        return True

    def watch_id(self, session: str) -> str:
        """A public alias of a session (others follow it by this, never by the session id)."""
        return "w" + hmac.new(self._secret, f"watch|{session}".encode(), hashlib.sha256).hexdigest()[:11]
