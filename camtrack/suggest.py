"""Help when a tour is infeasible: the nearest change to one parameter with which the same
tour plans ok, found by a bounded search and verified by planning it.

The parameters tried, each in the direction that relaxes the camera's constraints:
``l_min`` (down), ``camera_radius`` (down), ``phi_range_deg`` (up), ``v_max`` (up),
``must_see_width`` (down) and ``fov_half_angle_deg`` (up). The search steps toward each
parameter's extreme in geometric steps, all parameters at the same step before the next
(so the first value that plans ok is among the nearest), then bisects between the last
value that failed and the first that planned ok. Every candidate is planned in full, by the
optimal planner (:data:`TRIAL_PLANNER`: complete over the same grid as the others, so the
same verdict, and the fastest to prove a tour infeasible); the fix found is then planned
with the request's own planner. The whole search keeps to a time budget (:data:`BUDGET_S`).

Examples
--------
>>> from camtrack.suggest import SUGGESTED
>>> SUGGESTED[0]
'l_min'
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from camtrack.errors import FieldError
from camtrack.params import Params, Weights
from camtrack.planner import plan_tour
from camtrack.scene import Scene
from camtrack.termination import Termination

__all__ = ["BUDGET_S", "LEVELS", "SUGGESTED", "TRIAL_PLANNER", "Fix", "suggest_fix", "tried"]

#: The parameters a suggestion may change, in the order they are tried at each step.
SUGGESTED = ("l_min", "camera_radius", "phi_range_deg", "v_max", "must_see_width", "fov_half_angle_deg")
#: The fractions of the way from the value to its extreme tried, in order.
LEVELS = (0.125, 0.25, 0.5, 1.0)
#: The whole search's time budget (s).
BUDGET_S = 3.0
#: The planner that decides the candidates. Its DP stops at the first time step no path
#: reaches: the museum with a 3 m camera radius is infeasible in 90 ms for it, 1.1 s for
#: BFP (which expands every reachable configuration first), 0.2-0.45 s for beam.
TRIAL_PLANNER = "optimal"
#: Bisection steps between the last failing and the first feasible value.
BISECTIONS = 4


@dataclass(frozen=True)
class Fix:
    """A change to one parameter.

    Attributes
    ----------
    param : str
    value : float
    unit : str or None
    relation : {"<=", ">="}
        The direction that keeps it feasible (smaller or larger values, as far as tried).
    """

    param: str
    value: float
    unit: str | None
    relation: str

    def to_dict(self) -> dict[str, Any]:
        """``{"param", "value", "unit", "message"}``, as a plan's ``failure.suggestion``."""
        unit = f" {self.unit}" if self.unit else ""
        return {"param": self.param, "value": self.value, "unit": self.unit,
                "message": f"feasible with {self.param} {self.relation} {self.value:g}{unit}"}


def _extreme(params: Params, name: str) -> float:
    """How far ``name`` may be relaxed: the far end of its range (``v_max``: four times;
    ``l_min``: the camera's disc touching the guide's, nearer is inside the guide)."""
    return {"l_min": params.guide_radius + params.camera_radius, "camera_radius": 0.0, "phi_range_deg": 360.0, "v_max": 4.0 * params.v_max,
            "must_see_width": 0.05 * params.must_see_width, "fov_half_angle_deg": 89.0}[name]


def _unit(name: str, units: str) -> str:
    if name.endswith("_deg"):
        return "deg"
    return f"{units}/s" if name == "v_max" else units


def _rounded(value: float, toward: float) -> float:
    """``value`` to 2 significant digits, rounded toward ``toward`` (the relaxed side)."""
    if value == 0 or not math.isfinite(value):
        return value
    q = 10 ** (math.floor(math.log10(abs(value))) - 1)
    return round((math.floor if toward < value else math.ceil)(value / q) * q, 12)


class _Trial:
    """Plans candidates of one tour within a shared deadline."""

    def __init__(self, scene: Scene, waypoints: np.ndarray | None, weights: Weights, params: Params,
                 planner: str, start: tuple[float, float] | None, stop: Termination) -> None:
        self.scene, self.waypoints, self.weights, self.params = scene, waypoints, weights, params
        self.planner, self.start, self.stop, self.tried = planner, start, stop, 0

    def expired(self) -> bool:
        return self.stop.reason() is not None

    def ok(self, name: str, value: float, planner: str = TRIAL_PLANNER) -> bool | None:
        """Whether the tour plans ok with ``name = value``; None when the budget ran out."""
        if self.expired():
            return None
        # only the status matters: the motion smoothing after the search never changes it
        cand = replace(self.params, smooth_motion=False, **{name: float(value)})
        if name == "l_min" and cand.l0 < cand.l_min:
            cand = replace(cand, l0=cand.l_min)
        try:
            cand.check()
            plan = plan_tour(self.scene, waypoints=self.waypoints, weights=self.weights, params=cand,
                             planner=planner, start=self.start, deadline=self.stop)
        except FieldError:
            return False
        self.tried += 1
        if plan.status in ("timeout", "cancelled"):
            return None
        return plan.status == "ok"


def _refine(trial: _Trial, name: str, bad: float, good: float, far: float) -> float:
    """Bisect between a failing and a feasible value; the feasible end, rounded to two
    digits on the relaxed side (toward ``far``) when that still plans ok."""
    for _ in range(BISECTIONS):
        mid = (bad + good) / 2
        verdict = trial.ok(name, mid)
        if verdict is None:
            break
        bad, good = (bad, mid) if verdict else (mid, good)
    nice = _rounded(good, toward=far)
    nice = max(nice, far) if far < good else min(nice, far)
    if nice != good and trial.ok(name, nice):
        return nice
    return good


def suggest_fix(scene: Scene, *, waypoints: np.ndarray | None = None, weights: Weights | None = None,
                params: Params, planner: str = "bfp", start: tuple[float, float] | None = None,
                budget_s: float = BUDGET_S, termination: Termination | None = None,
                report: dict[str, Any] | None = None, names: tuple[str, ...] = SUGGESTED) -> dict[str, Any] | None:
    """The nearest change to one parameter with which the tour plans ok.

    Parameters
    ----------
    scene : Scene
    waypoints : ndarray, optional
        The tour's waypoints (None: the scene's tour).
    weights : Weights, optional
    params : Params
        The parameters the tour was infeasible with.
    planner : str
    start : (phi, l), optional
        The camera's first configuration, as planned.
    budget_s : float
        The time budget of the whole search (s).
    termination : Termination, optional
        The caller's deadline or cancellation, which also ends the search.
    report : dict, optional
        Set to ``{"exhausted": True}`` when every candidate was planned and none fixed the
        tour (``False`` when the budget or the caller stopped the search first).
    names : tuple of str
        The parameters that may change (a part of :data:`SUGGESTED`, tried in its order).

    Returns
    -------
    dict or None
        ``{"param", "value", "unit", "message"}`` (a verified fix), or None when none was
        found within the budget.
    """
    unknown = set(names) - set(SUGGESTED)
    if unknown:
        raise ValueError(f"cannot suggest {', '.join(sorted(unknown))}; only {', '.join(SUGGESTED)}")
    weights = weights or Weights()
    deadline = time.monotonic() + budget_s
    if termination is not None and termination.deadline is not None:
        deadline = min(deadline, termination.deadline)
    stop = Termination(deadline, termination.cancel if termination is not None else None)
    trial = _Trial(scene, waypoints, weights, params, planner, start, stop)
    last_bad = {name: float(getattr(params, name)) for name in SUGGESTED}
    done: set[str] = set()
    for level in LEVELS:
        for name in (n for n in SUGGESTED if n in names):
            start, far = float(getattr(params, name)), _extreme(params, name)
            if name in done or math.isclose(start, far):
                continue
            value = start + level * (far - start)
            verdict = trial.ok(name, value)
            if verdict is None:
                if report is not None:
                    report["exhausted"] = False
                return None
            if not verdict:
                last_bad[name] = value
                if level == LEVELS[-1]:
                    done.add(name)
                continue
            best = _refine(trial, name, last_bad[name], value, far)
            if planner != TRIAL_PLANNER and not trial.ok(name, best, planner):
                if report is not None:  # the request's planner ran out of time (or rounds)
                    report["exhausted"] = False
                return None
            return Fix(name, best, _unit(name, scene.units or "units"), "<=" if far < start else ">=").to_dict()
    if report is not None:
        report["exhausted"] = True
    return None


def tried(params: Params, units: str | None) -> str:
    """What :func:`suggest_fix` tries, for the message of a tour no single change fixes."""
    parts = []
    for name in SUGGESTED:
        start, far = float(getattr(params, name)), _extreme(params, name)
        if not math.isclose(start, far):
            parts.append(f"{name} {'down' if far < start else 'up'} to {far:g} {_unit(name, units or 'units')}")
    return "no change of one parameter alone makes this tour plan (tried " + ", ".join(parts) + ")"
