"""What each viewer channel shows: its plan (:class:`Shown`) and its playback clock.

A channel is what a group of viewer clients sees:

- one per page session (a browser tab: its ``X-Camtrack-Session`` id), which may *watch*
  another channel (the page's "follow" choice): plans shown there are shown here too;
- ``"api"``: the newest plan made through the API (no session);
- ``"latest"``: the newest plan shown anywhere (the viewer opened on its own, and the
  ``/api/viewer`` state of clients that name no session).

Channels without clients and untouched for :data:`IDLE_S` are dropped.
"""

from __future__ import annotations

import threading
import time
from dataclasses import dataclass, field

from app.viewer.clock import PlaybackClock
from camtrack.plan import Plan
from camtrack.scene import Scene

__all__ = ["API", "IDLE_S", "LATEST", "Channel", "Channels", "Shown"]

API = "api"
LATEST = "latest"
IDLE_S = 6 * 3600.0
MAX_CHANNELS = 2000


@dataclass(frozen=True)
class Shown:
    """What a channel shows: a stored plan (or, before the first, just a scene)."""

    plan_id: str | None = None
    scene_id: str | None = None
    scene_key: str | None = None  # the drawn scene: a new plan on the same key keeps it
    plan: Plan | None = None
    scene: Scene | None = None
    replanned_from: dict | None = None
    reason: str = ""


@dataclass
class Channel:
    key: str
    shown: Shown = field(default_factory=Shown)
    clock: PlaybackClock = field(default_factory=PlaybackClock)
    watch: str | None = None
    touched: float = field(default_factory=time.monotonic)
    last_sync: float = 0.0


class Channels:
    """The channels by key (thread-safe)."""

    def __init__(self) -> None:
        self.lock = threading.RLock()
        self._by_key: dict[str, Channel] = {API: Channel(API), LATEST: Channel(LATEST)}

    def get(self, key: str, *, create: bool = True) -> Channel | None:
        with self.lock:
            ch = self._by_key.get(key)
            if ch is None and create:
                self._evict()
                ch = self._by_key[key] = Channel(key)
            if ch is not None:
                ch.touched = time.monotonic()
            return ch

    def all(self) -> list[Channel]:
        with self.lock:
            return list(self._by_key.values())

    def watchers(self, key: str) -> list[Channel]:
        with self.lock:
            return [c for c in self._by_key.values() if c.watch == key and c.key != key]

    def _evict(self, busy: set[str] | None = None) -> None:
        now = time.monotonic()
        stale = [k for k, c in self._by_key.items() if k not in (API, LATEST) and now - c.touched > IDLE_S]
        for k in stale:
            del self._by_key[k]
        while len(self._by_key) > MAX_CHANNELS:
            oldest = min((c for c in self._by_key.values() if c.key not in (API, LATEST)), key=lambda c: c.touched)
            del self._by_key[oldest.key]

    def touch(self, key: str) -> None:
        with self.lock:
            ch = self._by_key.get(key)
            if ch is not None:
                ch.touched = time.monotonic()
