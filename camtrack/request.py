"""The plan request document (body of ``POST /api/plans``, file of ``camtrack plan --request``)."""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass
from dataclasses import replace as dc_replace
from typing import Any

import numpy as np

from camtrack.defaults import effective_params, no_tour_message
from camtrack.errors import RequestError, prefixed
from camtrack.estimate import SizeLimits
from camtrack.params import Params, ParamsError, Weights
from camtrack.plan import Plan
from camtrack.planner import DEFAULT_PLANNER, PLANNERS, plan_tour
from camtrack.scene import Scene, SceneError
from camtrack.scene.waypoints import check_waypoints, parse_waypoints
from camtrack.suggest import BUDGET_S, SUGGESTED, suggest_fix, tried
from camtrack.termination import Termination

__all__ = ["FITTED", "PlanRequest", "RequestError"]

#: The parameters a request leaves to the defaults that are fitted to its tour when the
#: defaults cannot follow it: the view's preferences (how near the camera may come, how far
#: round the guide it may go), never the camera's own size, speed, lens or must-see width.
FITTED = ("l_min", "phi_range_deg")


@dataclass(frozen=True, eq=False)
class PlanRequest:
    """A parsed, validated plan request.

    Attributes
    ----------
    scene : Scene
    scene_id : str or None
    waypoints : ndarray, shape (k, 2) or None
        None plans the scene's default tour.
    weights : Weights
    params : Params
        The request's ``params`` over the scene's defaults
        (:func:`camtrack.defaults.effective_params`).
    planner : {"beam", "bfp", "optimal"}
    start : (phi, l) or None
        Radians and units.
    given : frozenset of str
        The ``params`` fields the request states; the others are the scene's defaults, and
        those of :data:`FITTED` may be fitted to the tour (:meth:`run`).
    """

    scene: Scene
    scene_id: str | None
    waypoints: np.ndarray | None
    weights: Weights
    params: Params
    planner: str
    start: tuple[float, float] | None
    given: frozenset[str] = frozenset()

    @classmethod
    def from_dict(cls, doc: Any, *, scene_lookup: Callable[[str], Scene | None]) -> PlanRequest:
        """Parse a request; ``scene_lookup(id)`` returns a stored scene or None.

        Raises
        ------
        RequestError
            Naming the field; scene, parameter and waypoint errors are re-raised as
            RequestError with their path prefixed.
        """
        if not isinstance(doc, dict):
            raise RequestError("", "a plan request must be a JSON object")
        known = {"scene_id", "scene", "waypoints", "weights", "params", "planner", "start"}
        for key in doc:
            if key not in known:
                raise RequestError(key, f"unknown field; known: {', '.join(sorted(known))}")
        sid, inline = doc.get("scene_id"), doc.get("scene")
        if (sid is None) == (inline is None):
            raise RequestError("scene_id", "give exactly one of 'scene_id' and 'scene'")
        if sid is not None:
            if not isinstance(sid, str):
                raise RequestError("scene_id", "must be a string")
            scene = scene_lookup(sid)
            if scene is None:
                raise RequestError("scene_id", f"no scene with id {sid!r}")
        else:
            try:
                scene = Scene.from_dict(inline)
            except SceneError as e:
                raise RequestError(prefixed("scene", e.where), e.message) from None
        try:
            weights = Weights.from_dict(doc.get("weights"))
            params = effective_params(scene, doc.get("params"))
        except ParamsError as e:
            raise RequestError(e.where, e.message) from None
        planner = doc.get("planner", DEFAULT_PLANNER)
        if planner not in PLANNERS:
            raise RequestError("planner", f"unknown planner {planner!r}; use one of {', '.join(PLANNERS)}")
        wps = None
        if doc.get("waypoints") is not None:
            try:
                wps = check_waypoints(scene, parse_waypoints(doc["waypoints"]), radius=params.guide_radius)
            except SceneError as e:
                raise RequestError(e.where, e.message) from None
        elif scene.tour is None:
            raise RequestError("waypoints", no_tour_message(scene))
        start = None
        if doc.get("start") is not None:
            s = doc["start"]
            if not isinstance(s, dict):
                raise RequestError("start", "must be an object {phi_deg, l}")
            for key in s:
                if key not in ("phi_deg", "l"):
                    raise RequestError(f"start.{key}", "unknown field; known: phi_deg, l")
            phi_deg = s.get("phi_deg", params.phi0_deg)
            lval = s.get("l", params.l0)
            for key, v in (("phi_deg", phi_deg), ("l", lval)):
                if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
                    raise RequestError(f"start.{key}", f"must be a finite number, got {v!r}")
            if abs(phi_deg - params.phi0_deg) > params.phi_range_deg / 2:
                raise RequestError("start.phi_deg", f"{phi_deg} is outside phi0 +- {params.phi_range_deg / 2} deg")
            if not (params.l_min <= lval <= params.l_max):
                raise RequestError("start.l", f"{lval} is outside [{params.l_min}, {params.l_max}]")
            start = (math.radians(phi_deg), float(lval))
        return cls(scene, sid, wps, weights, params, planner, start, frozenset(doc.get("params") or ()))

    def run(self, *, deadline: float | Termination | None = None, progress: Callable[[float], None] | None = None,
            limits: SizeLimits | None = None, suggest: bool = True) -> Plan:
        """Plan this request (see :func:`camtrack.plan_tour`; ``limits`` caps the search).

        When the tour is infeasible, and ``suggest``:

        - a parameter of :data:`FITTED` the request left to the defaults is **fitted**: the
          nearest value with which the tour plans (:func:`camtrack.suggest.suggest_fix` over
          those parameters) is planned, and that plan is the answer, its ``fitted`` saying
          what changed from the default and why;
        - otherwise the failure carries a verified suggestion when one is found within its
          budget (over every parameter of :data:`camtrack.suggest.SUGGESTED`).

        Both searches share the suggestion's budget (:data:`camtrack.suggest.BUDGET_S`) and keep
        to ``deadline``.
        """
        plan = self._plan(self.params, deadline, progress, limits)
        if not suggest or plan.status != "infeasible" or plan.failure is None:
            return plan
        stop = Termination.of(deadline)
        budget_end = time.monotonic() + BUDGET_S  # both searches share the suggestion's budget
        report: dict = {}
        names = SUGGESTED
        fittable = tuple(n for n in FITTED if n not in self.given)
        if fittable:
            fix = self._fix(stop, report, fittable, budget_end)
            if fix is not None:
                fitted = self._fitted(plan, fix, stop, progress, limits)
                if fitted is not None:
                    return fitted
            elif report.get("exhausted"):  # no fitted value plans: only the others may help
                names = tuple(n for n in SUGGESTED if n not in fittable)
            report = {}
        fix = self._fix(stop, report, names, budget_end)
        if fix is None:
            if report.get("exhausted"):  # every candidate planned and failed
                note = f"{plan.failure.message}; {tried(self.params, self.scene.units)}"
            else:
                note = (f"{plan.failure.message}; no change of one parameter that makes it plan was found within "
                        f"the suggestion's {BUDGET_S:g} s")
            return dc_replace(plan, failure=dc_replace(plan.failure, message=note))
        return dc_replace(plan, failure=dc_replace(plan.failure, suggestion=fix))

    def _plan(self, params: Params, deadline: float | Termination | None, progress: Callable[[float], None] | None,
              limits: SizeLimits | None) -> Plan:
        return plan_tour(self.scene, waypoints=self.waypoints, weights=self.weights, params=params,
                         planner=self.planner, start=self.start, deadline=deadline, progress=progress, limits=limits)

    def _fix(self, stop: Termination, report: dict, names: tuple[str, ...], budget_end: float) -> dict | None:
        return suggest_fix(self.scene, waypoints=self.waypoints, weights=self.weights, params=self.params,
                           planner=self.planner, start=self.start, termination=stop, report=report, names=names,
                           budget_s=max(0.0, budget_end - time.monotonic()))

    def _fitted(self, failed: Plan, fix: dict, stop: Termination, progress: Callable[[float], None] | None,
                limits: SizeLimits | None) -> Plan | None:
        """The plan with ``fix`` applied to a defaulted parameter, recorded in its ``fitted``;
        None when it does not plan ok (the deadline)."""
        name, value = fix["param"], float(fix["value"])
        default = float(getattr(self.params, name))
        plan = self._plan(dc_replace(self.params, **{name: value}), stop, progress, limits)
        if not plan.ok:
            return None
        unit = f" {fix['unit']}" if fix.get("unit") else ""
        why = failed.failure.message if failed.failure is not None else "the tour is infeasible"
        note = {"param": name, "default": default, "value": value, "unit": fix.get("unit"),
                "message": f"{name} fitted to {value:g}{unit}: with the default {default:g}{unit}, {why}; give {name} "
                           f"to keep a value of your own"}
        return dc_replace(plan, fitted=(note,))
