"""The viewer's playback clock and its animation thread.

:class:`PlaybackClock` is the one shared playback of the shown plan (``t``, ``playing``,
``speed`` and ``rev``, bumped on every change a browser should follow); :class:`Ticker`
calls the viewer's frame function :data:`FPS` times a second on its own thread.
"""

from __future__ import annotations

import logging
import math
import threading
import time
from collections.abc import Callable

__all__ = ["FPS", "PlaybackClock", "Ticker"]

log = logging.getLogger(__name__)

FPS = 30.0


class PlaybackClock:
    """Playback time over the shown plan's span ``[t0, t_end]`` (``n`` samples).

    ``lock`` (re-entrant) guards every field. The viewer holds it too while it swaps the
    shown plan and reloads the clock, so a reader sees a plan and its clock together.
    ``dirty`` is set when the drawn pose is behind ``t``.
    """

    def __init__(self, speed: float = 4.0) -> None:
        self.lock = threading.RLock()
        self.t = 0.0
        self.playing = False
        self.speed = speed
        self.rev = 0
        self.t0 = 0.0
        self.t_end = 0.0
        self.n = 0
        self.dirty = True

    def snapshot(self) -> dict:
        """``{t, t_end, playing, speed, rev}``."""
        with self.lock:
            return {"t": round(self.t, 4), "t_end": self.t_end, "playing": self.playing, "speed": self.speed,
                    "rev": self.rev}

    def set(self, *, t: float | None = None, playing: bool | None = None, speed: float | None = None) -> None:
        """Scrub, play / pause or change the speed (0.1 to 32); playing at the end restarts,
        and a plan of fewer than 2 samples never plays."""
        with self.lock:
            if speed is not None and math.isfinite(speed):
                self.speed = float(min(max(speed, 0.1), 32.0))
            if t is not None and math.isfinite(t):
                self.t = float(min(max(t, self.t0), self.t_end))
            if playing is not None:
                if playing and self.t >= self.t_end - 1e-9:
                    self.t = self.t0  # play again from the start
                self.playing = bool(playing) and self.n > 1
            self.rev += 1
            self.dirty = True

    def load(self, t0: float, t_end: float, n: int, *, keep_time: bool) -> float:
        """A new plan spanning ``[t0, t_end]``: keep ``t`` (clamped) and play on if
        ``keep_time``, else rewind and pause. Returns the new ``t``."""
        with self.lock:
            self.t0, self.t_end, self.n = t0, t_end, n
            if not keep_time:
                self.t, self.playing = t0, False
            self.t = min(max(self.t, t0), t_end)
            if self.playing and self.t >= t_end:
                self.playing = False
            self.rev += 1
            self.dirty = True
            return self.t

    def advance(self, elapsed: float) -> tuple[float, bool, bool]:
        """Move on by ``elapsed`` wall seconds when playing; ``(t, dirty, ended)``, and
        ``dirty`` is cleared (the caller draws the pose)."""
        with self.lock:
            ended = False
            if self.playing:
                self.t += elapsed * self.speed
                if self.t >= self.t_end:
                    self.t, self.playing, ended = self.t_end, False, True
                    self.rev += 1
                self.dirty = True
            dirty, self.dirty = self.dirty, False
            return self.t, dirty, ended


class Ticker:
    """A daemon thread calling ``frame(elapsed_s)`` ``fps`` times a second until ``stop``
    is set; a frame that raises is logged and the next one runs."""

    def __init__(self, frame: Callable[[float], None], stop: threading.Event, *, fps: float = FPS,
                 name: str = "camtrack-viewer-anim") -> None:
        self.frame, self.stop, self.fps = frame, stop, fps
        self._thread = threading.Thread(target=self._run, name=name, daemon=True)

    def start(self) -> None:
        self._thread.start()

    def join(self, timeout: float) -> None:
        if self._thread.is_alive():
            self._thread.join(timeout=timeout)

    def _run(self) -> None:
        period = 1.0 / self.fps
        nxt = time.monotonic()
        last = nxt
        while not self.stop.is_set():
            nxt += period
            delay = nxt - time.monotonic()
            if delay > 0:
                self.stop.wait(delay)
            else:
                nxt = time.monotonic()
            now = time.monotonic()
            elapsed, last = now - last, now
            try:
                self.frame(elapsed)
            except Exception:  # noqa: BLE001
                log.exception("viewer animation tick failed")
