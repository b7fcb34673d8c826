"""Outcomes of a tracking search, as values: a result with its path, or a failure report."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from camtrack.tracking.space import TrackingSpace

__all__ = ["STATUSES", "SearchFailure", "SearchResult", "failure_message", "search_failure"]

#: A search ends ``ok`` (a path to the last slice), ``infeasible`` (none exists on the grid),
#: ``timeout`` (the deadline passed first) or ``cancelled`` (its caller stopped it).
STATUSES = ("ok", "infeasible", "timeout", "cancelled")

_WHY = {
    "collision": "the camera would hit an obstacle",
    "occlusion": "an obstacle would hide the guide",
    "speed": "the camera would have to move faster than v_max",
    "bounds": "the camera would leave the workspace or its distance/direction range",
}


@dataclass(frozen=True)
class SearchFailure:
    """Where and why a search ran out.

    Attributes
    ----------
    time_index : int
        The first time slice that no legal configuration reached.
    t : float
    reasons : dict
        Rejected candidates at that slice per reason (bounds, collision, occlusion, speed),
        each candidate counted once under the first check it failed.
    message : str
    suggestion : dict or None
        The nearest change to one parameter with which the same tour plans ok, verified by
        planning it (:func:`camtrack.suggest.suggest_fix`): ``{"param", "value", "unit",
        "message"}``; None when none was searched for or found.
    """

    time_index: int
    t: float
    reasons: dict[str, int]
    message: str
    suggestion: dict | None = None

    def to_dict(self) -> dict:
        d = {"time_index": self.time_index, "t": self.t, "reasons": dict(self.reasons), "message": self.message}
        if self.suggestion is not None:
            d["suggestion"] = dict(self.suggestion)
        return d


@dataclass(frozen=True)
class SearchResult:
    """Outcome of a tracking search.

    Attributes
    ----------
    status : {"ok", "infeasible", "timeout"}
    phi, l : ndarray, shape (M,)
        The path (M = N when ok) or the longest feasible prefix found.
    expanded, generated : int
    failure : SearchFailure or None
    """

    status: str
    phi: np.ndarray
    l: np.ndarray
    expanded: int
    generated: int
    failure: SearchFailure | None = None


def failure_message(time_index: int, t: float, reasons: dict[str, int]) -> str:
    """Why no legal configuration reached slice ``time_index``, in words."""
    total = sum(reasons.values())
    if total == 0:
        return f"the search ran out at time step {time_index} (t = {t:.2f} s): no candidate configuration was left"
    parts = [f"{n} {name}" for name, n in sorted(reasons.items(), key=lambda kv: -kv[1]) if n]
    main = max(reasons, key=reasons.get)
    return (f"no legal camera configuration at time step {time_index} (t = {t:.2f} s): mostly because {_WHY[main]} "
            f"({', '.join(parts)} of {total} candidates rejected)")


def search_failure(space: TrackingSpace, status: str, k: int, reasons: dict[str, int],
                   reached: int | None = None) -> SearchFailure:
    """The failure report of a search that stopped before slice ``k``.

    Parameters
    ----------
    space : TrackingSpace
    status : {"infeasible", "timeout", "cancelled"}
    k : int
        The first slice not reached.
    reasons : dict
        Rejections counted at ``k``.
    reached : int, optional
        The deepest slice reached (for a timeout's message; default ``k - 1``).
    """
    t = float(space.trajectory.t[k])
    if status in ("timeout", "cancelled"):
        r = k - 1 if reached is None else reached
        what = "the planning deadline passed" if status == "timeout" else "planning was cancelled"
        msg = f"{what} with the search at time step {r} (t = {space.trajectory.t[r]:.2f} s)"
    else:
        msg = failure_message(k, t, reasons)
    return SearchFailure(k, t, reasons, msg)
