"""Modifying a plan during the tour (the paper's future work, section 6).

:func:`replan` keeps every sample before ``from_t`` (and the one at it) exactly, then
plans the rest from the guide's and the camera's state there, under new weights,
parameters or waypoints: the guide walks on from where it stands through the waypoints it
has not reached yet (or the new ones), and the camera search starts from its (phi, l) at
``from_t`` with its heading carried over, so the joined plan is continuous.
"""

from __future__ import annotations

import math
import time
from dataclasses import replace

import numpy as np

from camtrack.errors import ReplanError
from camtrack.guide import SearchTimeout, plan_guide
from camtrack.params import Params, Weights
from camtrack.plan import Plan, PlanStats
from camtrack.planner import guide_stopped, track
from camtrack.scene import Scene, SceneError
from camtrack.scene.waypoints import check_waypoints
from camtrack.termination import Termination
from camtrack.tracking import CostModel, TargetTrajectory
from camtrack.validate import validate_plan

__all__ = ["ReplanError", "replan"]


def _visited(plan: Plan, upto: int) -> int:
    """How many of the plan's waypoints the guide has reached by sample ``upto``."""
    tol = plan.params.waypoint_tolerance
    xy = plan.target[: upto + 1, :2]
    k0, count = 0, 0
    for w in plan.waypoints:
        d = np.hypot(xy[k0:, 0] - w[0], xy[k0:, 1] - w[1])
        hit = np.nonzero(d <= tol + 1e-9)[0]
        if len(hit) == 0:
            break
        k0 += int(hit[0])
        count += 1
    return count


def replan(
    scene: Scene,
    plan: Plan,
    from_t: float,
    *,
    weights: Weights | None = None,
    params: Params | None = None,
    waypoints: np.ndarray | None = None,
    deadline: float | Termination | None = None,
) -> Plan:
    """A new plan equal to ``plan`` before ``from_t`` and replanned after it.

    Parameters
    ----------
    scene : Scene
        The plan's scene.
    plan : Plan
        The plan being toured.
    from_t : float
        Seconds; rounded to the nearest sample, which must lie before the plan's end.
    weights, params : optional
        New settings (default: the plan's own). ``dt`` cannot change mid-tour.
    waypoints : ndarray, shape (k, 2), optional
        The waypoints still to visit, in order; default: those the guide has not reached.
    deadline : float or Termination, optional
        As for :func:`camtrack.plan_tour`.

    Returns
    -------
    Plan

    Raises
    ------
    ReplanError
        ``from_t`` outside the plan, a changed ``dt``, or a travelled part that breaks the
        new parameters.
    """
    stop = Termination.of(deadline)
    t0 = time.perf_counter()
    if plan.n < 2:
        raise ReplanError("from_t", "the plan has fewer than 2 samples")
    if not math.isfinite(from_t):
        raise ReplanError("from_t", "must be finite")
    dt = plan.params.time_step
    k0 = int(round((from_t - plan.t[0]) / dt))
    if not (0 <= k0 < plan.n - 1):
        raise ReplanError("from_t", f"{from_t} is outside the plan's samples [{plan.t[0]}, {plan.t[-2]}] "
                                    "(the last sample cannot be replanned from)")
    weights = weights or plan.weights
    params = params or plan.params
    params.check()
    if abs(params.time_step - dt) > 1e-12:
        raise ReplanError("params.dt", f"dt cannot change mid-tour ({dt} -> {params.time_step})")
    params = params.resolved()
    g0 = plan.target[k0]
    done = _visited(plan, k0)
    if waypoints is None:
        rest = plan.waypoints[done:]
        if len(rest) == 0:
            rest = plan.waypoints[-1:]
    else:
        try:
            rest = check_waypoints(scene, waypoints, radius=params.guide_radius)
        except SceneError as e:
            raise ReplanError(e.where, e.message) from None
    tour_wps = np.vstack([plan.waypoints[:done], rest])  # what the joined plan must visit
    wps = np.vstack([g0[None, :2], rest])
    # Drop a first remaining waypoint that is where the guide stands.
    if len(wps) > 2 and np.hypot(*(wps[1] - wps[0])) < 1e-9:
        wps = np.vstack([wps[:1], wps[2:]])
    if len(wps) == 2 and np.hypot(*(wps[1] - wps[0])) < 1e-9:
        raise ReplanError("waypoints", "the guide is already at the last waypoint: nothing left to plan")
    try:
        moving = (plan.target[k0, :2] - plan.target[k0 - 1, :2]) / dt if k0 > 0 else None
        guide = plan_guide(scene, wps, params, deadline=stop, initial_heading=float(g0[2]), initial_velocity=moving)
    except SearchTimeout:
        status = stop.reason() or "timeout"
        return _join(plan, k0, status, weights, params, np.zeros((0, 3)), np.zeros((0, 6)), PlanStats(),
                     guide_stopped(status, k0, float(plan.t[k0])),
                     scene, tour_wps)
    t1 = time.perf_counter()
    traj = TargetTrajectory(guide.t, guide.xy, guide.theta)
    c0 = plan.camera[k0]
    res, camera, stats = track(scene, traj, weights=weights, params=params, planner=plan.planner,
                               start=(float(c0[3]), float(c0[4])), initial_heading=float(c0[2]),
                               deadline=stop)
    target = np.column_stack([guide.xy[: len(camera)], guide.theta[: len(camera)]])
    fail = res.failure
    if fail is not None:
        fail = replace(fail, time_index=fail.time_index + k0, t=fail.t + float(plan.t[k0]))
    stats = replace(stats, guide_ms=(t1 - t0) * 1e3)
    out = _join(plan, k0, res.status, weights, params, target, camera, stats, fail, scene, tour_wps)
    out = replace(out, stats=replace(out.stats, planning_ms=(time.perf_counter() - t0) * 1e3))
    if out.status == "ok":
        prefix = validate_plan(scene, replace(out, status="infeasible", t=out.t[: k0 + 1],
                                              target=out.target[: k0 + 1], camera=out.camera[: k0 + 1]))
        if not prefix.ok:
            v = prefix.violations[0]
            raise ReplanError("params", f"the tour already travelled breaks the new parameters: {v}")
    return out


def _join(plan: Plan, k0: int, status: str, weights: Weights, params: Params, target: np.ndarray,
          camera: np.ndarray, stats: PlanStats, failure, scene: Scene, waypoints: np.ndarray) -> Plan:
    """Old samples 0..k0, then the new ones from their second sample on (the first is k0)."""
    new_t = plan.t[k0] + np.arange(len(target)) * params.time_step
    t = np.concatenate([plan.t[: k0 + 1], new_t[1:]])
    tg = np.vstack([plan.target[: k0 + 1], target[1:]]) if len(target) else plan.target[: k0 + 1].copy()
    cm = np.vstack([plan.camera[: k0 + 1], camera[1:]]) if len(camera) else plan.camera[: k0 + 1].copy()
    cost = CostModel(weights, params, len(t)).path_cost(cm[:, 3], cm[:, 4], cm[:, :2])
    disp = np.hypot(*np.diff(cm[:, :2], axis=0).T) if len(cm) > 1 else np.zeros(0)
    stats = replace(stats, cost=cost, camera_path_length=float(disp.sum()),
                    max_camera_speed=float(disp.max() / params.time_step) if len(disp) else 0.0)
    return Plan(status, plan.planner, scene.name, scene.sha256, waypoints, weights, params, t, tg, cm,
                stats, failure)



