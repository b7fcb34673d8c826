"""When planning must stop: a deadline, a cancellation, or both (OMPL's termination condition).

Every planning entry point (:func:`camtrack.plan_tour`, :func:`camtrack.replan`, the guide's
planner, the tracking searches) takes ``deadline=``: ``None``, a :func:`time.monotonic`
value, or a :class:`Termination`. The searches poll :meth:`Termination.reason` between
chunks of work (every few milliseconds) and end with status ``"timeout"`` or
``"cancelled"``.

Examples
--------
>>> import threading, time
>>> stop = Termination(deadline=time.monotonic() + 10, cancel=threading.Event())
>>> stop.reason() is None
True
>>> stop.cancel.set(); stop.reason()
'cancelled'
>>> Termination.of(None).reason() is None
True
"""

from __future__ import annotations

import threading
import time
from dataclasses import dataclass

__all__ = ["Termination"]


@dataclass(frozen=True)
class Termination:
    """Stop at ``deadline`` (a :func:`time.monotonic` value) or when ``cancel`` is set.

    Attributes
    ----------
    deadline : float or None
    cancel : threading.Event or None
    """

    deadline: float | None = None
    cancel: threading.Event | None = None

    @classmethod
    def of(cls, value: float | Termination | None) -> Termination:
        """``value`` as a Termination (a float is a deadline)."""
        if isinstance(value, Termination):
            return value
        return cls(None if value is None else float(value))

    @classmethod
    def after(cls, seconds: float, cancel: threading.Event | None = None) -> Termination:
        """A deadline ``seconds`` from now."""
        return cls(time.monotonic() + seconds, cancel)

    def reason(self) -> str | None:
        """``"cancelled"``, ``"timeout"`` or None while planning may go on."""
        if self.cancel is not None and self.cancel.is_set():
            return "cancelled"
        if self.deadline is not None and time.monotonic() > self.deadline:
            return "timeout"
        return None

    def done(self) -> bool:
        return self.reason() is not None
