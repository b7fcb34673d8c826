"""Replanning from the viewer ("Replan from here" and the weight sliders).

Requests are coalesced per channel: one replan runs at a time on its own thread, and
while it runs only the newest request waits (each slider step asks again; the last
setting wins). The replan itself is the plan service's
(:meth:`app.service.PlanService.replan`), the very one ``POST /api/plans/{id}/replan``
calls, so it passes the same limits, pool and deadline.
"""

from __future__ import annotations

import threading
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from camtrack.plan import Plan

__all__ = ["Replanner", "ReplanJob", "replan_time"]


@dataclass(frozen=True)
class ReplanJob:
    """Replan ``plan`` (stored as ``plan_id``) from about ``t`` with ``weights`` merged over
    its own, for channel ``key``; ``client`` is the browser that asked (it gets a
    notification on failure)."""

    plan_id: str
    plan: Plan
    t: float
    weights: dict[str, float]
    client: Any = None
    key: str = "latest"


def replan_time(plan: Plan, t: float) -> float:
    """The sample time nearest ``t`` that a replan can start from (never the last sample)."""
    if not plan.n:
        return 0.0
    k0 = int(round((t - float(plan.t[0])) / plan.params.time_step))
    return float(plan.t[min(max(k0, 0), max(plan.n - 2, 0))])


class Replanner:
    """Runs ``run(job)`` on a background thread, newest job wins; a job that raises goes
    to ``failed(job, exc)``."""

    def __init__(self, run: Callable[[ReplanJob], Any], failed: Callable[[ReplanJob, Exception], None]) -> None:
        self._run, self._failed = run, failed
        self._lock = threading.Lock()
        self._running = False
        self._pending: ReplanJob | None = None

    def submit(self, job: ReplanJob) -> None:
        with self._lock:
            if self._running:
                self._pending = job
                return
            self._running = True
        threading.Thread(target=self._loop, args=(job,), name="camtrack-viewer-replan", daemon=True).start()

    def _loop(self, job: ReplanJob | None) -> None:
        while job is not None:
            try:
                self._run(job)
            except Exception as e:  # noqa: BLE001
                self._failed(job, e)
            with self._lock:
                job, self._pending = self._pending, None
                if job is None:
                    self._running = False
