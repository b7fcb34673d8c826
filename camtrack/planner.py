"""Plan a whole tour: the guide's path, then the camera's tracking motion, then post-processing.

This is the paper's pipeline (sections 3-4): a path planning module for the target, a
motion tracking module for the camera (the optimal dynamic-programming planner by default,
the paper's BFP, or the beam planner, the programme in a band), section 3's smoothing, then the motion's smoothing
(:mod:`camtrack.tracking.smoothing`) and the framing (:mod:`camtrack.tracking.framing`).
The paper's configuration is ``planner="bfp", smooth_motion=False, framing="lazy"``.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import replace

import numpy as np

from camtrack.defaults import no_tour_message, scene_defaults
from camtrack.errors import ParamsError, SceneError
from camtrack.estimate import SizeLimits, check_size, check_speed, estimate
from camtrack.guide import SearchTimeout, plan_guide
from camtrack.kernels.steps import Forbidden
from camtrack.params import Params, Weights
from camtrack.plan import Plan, PlanStats
from camtrack.quality import motion_quality
from camtrack.scene import Scene
from camtrack.termination import Termination
from camtrack.tracking import (
    Resume,
    SearchFailure,
    SearchResult,
    TargetTrajectory,
    TrackingProblem,
    beam_search,
    best_first_search,
    optimal_search,
    smooth_path,
)
from camtrack.tracking.framing import frame
from camtrack.tracking.proof import forget_shared_verdicts, proved_search
from camtrack.tracking.relax import relax_motion, smoothest_within
from camtrack.tracking.smoothing import forget_interval_verdicts, smooth_motion
from camtrack.tracking.table import forget_shared_tables
from camtrack.tracking.workers import planning

__all__ = ["DEFAULT_PLANNER", "PLANNERS", "forget_shared_work", "guide_stopped", "legality_mode", "plan_tour", "track",
           "warm_up"]

#: The tracking planners.
PLANNERS = ("beam", "bfp", "optimal")
#: The planner of a request that names none: exact, and the fastest on the bundled tours.
DEFAULT_PLANNER = "optimal"


def guide_stopped(status: str, time_index: int, t: float) -> SearchFailure:
    """The failure of a plan stopped (``timeout`` or ``cancelled``) while planning the guide's path."""
    what = "the planning deadline passed" if status == "timeout" else "planning was cancelled"
    return SearchFailure(time_index, t, {"collision": 0, "occlusion": 0, "speed": 0, "bounds": 0},
                         f"{what} while planning the guide's path")


def legality_mode(params: Params, planner: str) -> str:
    """How legality is evaluated for ``planner``: ``params.legality``, with ``"auto"`` resolved.

    The optimal planner visits every reachable node, so it always works from slice
    tables, and so does the beam planner (tabulating only its band). BFP touches a thin
    tube of the space: on the fly (the compiled kernels) is
    faster there (measured: ~10 ms against ~150 ms tabulating fig. 4's 515 slices).
    """
    if planner in ("optimal", "beam"):
        return "table"
    return "on_the_fly" if params.legality == "auto" else params.legality


def _search(problem: TrackingProblem, planner: str, start: tuple[float, float] | None, deadline: Termination,
            progress: Callable[[float], None] | None, forbidden: Forbidden | None, memo: dict) -> SearchResult:
    """One search of ``problem`` by ``planner``, skipping ``forbidden`` moves. ``memo`` carries
    what later searches of the same problem reuse (the beam planner's BFP reference, the
    optimal planner's cost-to-come before the blocks a newly forbidden move leaves alone)
    and ``beam_widenings``, the most the beam planner widened its band."""
    if planner == "bfp":
        return best_first_search(problem, start=start, queue=problem.params.queue, deadline=deadline,
                                 progress=progress, forbidden=forbidden)
    if planner == "beam":
        out = beam_search(problem, start=start, deadline=deadline, progress=progress, forbidden=forbidden,
                          references=memo.get("references"))
        memo["references"] = out.references
        memo["beam_widenings"] = max(memo.get("beam_widenings", 0), out.widened)
        return out.result
    return optimal_search(problem, start=start, deadline=deadline, progress=progress, forbidden=forbidden,
                          resume=memo.setdefault("resume", Resume()))


def _postprocess(scene: Scene, trajectory: TargetTrajectory, problem: TrackingProblem, phi: np.ndarray,
                 l: np.ndarray, params: Params, ok: bool, initial_heading: float | None
                 ) -> tuple[np.ndarray, dict]:
    """The camera array (M, 6) after the motion smoothing (an ``ok`` path, if
    ``params.smooth_motion``) and the framing, and the motion's figures for the stats."""
    m = len(phi)
    if m == 0:
        return np.zeros((0, 6)), {}
    t = trajectory.t[:m]
    target = np.column_stack([trajectory.xy[:m], trajectory.theta[:m]])
    smoothed = 0
    if ok and params.smooth_motion and m > 2:
        sm = relax_motion(scene, t, target, smooth_motion(scene, t, target, phi, l, params), params)
        cam_xy, phi, l, smoothed = sm.xy, sm.phi, sm.l, sm.smoothed_samples
    else:
        cam_xy = problem.space.camera_xy(np.arange(m), phi, l)
    fr = frame(t, target, cam_xy, params, initial_heading=initial_heading)
    camera = np.column_stack([cam_xy, fr.heading, phi, l, fr.view_angle])
    q = motion_quality(camera, problem.space.dt, params.v_max, params.fov_half_angle, params.acceleration_bound)
    return camera, {**q.to_dict(), "smoothed_samples": smoothed, "framing_limited_steps": fr.limited_steps}


def track(
    scene: Scene,
    trajectory: TargetTrajectory,
    *,
    weights: Weights,
    params: Params,
    planner: str = DEFAULT_PLANNER,
    start: tuple[float, float] | None = None,
    initial_heading: float | None = None,
    deadline: float | Termination | None = None,
    progress: Callable[[float], None] | None = None,
) -> tuple[SearchResult, np.ndarray, PlanStats]:
    """Plan the camera along a given target trajectory: search, smoothing, framing.

    Returns
    -------
    result : SearchResult
        The (possibly smoothed) path in (phi, l).
    camera : ndarray, shape (M, 6)
        x, y, heading, phi, l, view_angle per sample of the path.
    stats : PlanStats
        Tracking figures (guide_ms left 0).
    """
    if planner not in PLANNERS:
        raise ParamsError("planner", f"unknown planner {planner!r}; use one of {', '.join(PLANNERS)}")
    t0 = time.perf_counter()
    mode = legality_mode(params, planner)
    problem = TrackingProblem.build(scene, trajectory, params, weights, legality=mode)
    stop = Termination.of(deadline)
    memo: dict = {}
    with planning():  # the search may use an idle core (camtrack.tracking.workers)
        res, proof = proved_search(problem, lambda fb: _search(problem, planner, start, stop, progress, fb, memo),
                                   start=start, deadline=stop, seed=planner == "optimal")
    t1 = time.perf_counter()
    phi, l = res.phi, res.l
    replaced = 0
    if res.status == "ok" and params.smoothing and len(phi) > 2:
        phi, l, replaced = smooth_path(problem, phi, l)
        res = replace(res, phi=phi, l=l)
    camera, motion = _postprocess(scene, trajectory, problem, phi, l, params, res.status == "ok", initial_heading)
    t2 = time.perf_counter()
    m = len(camera)
    if motion.get("smoothed_samples"):
        res = replace(res, phi=camera[:, 3].copy(), l=camera[:, 4].copy())
    cam_xy = camera[:, :2]
    disp = np.hypot(*np.diff(cam_xy, axis=0).T) if m > 1 else np.zeros(0)
    stats = PlanStats(
        tracking_ms=(t1 - t0) * 1e3,
        postprocess_ms=(t2 - t1) * 1e3,
        expanded=res.expanded,
        generated=res.generated,
        cost=problem.cost.path_cost(camera[:, 3], camera[:, 4], cam_xy) if m else 0.0,
        camera_path_length=float(disp.sum()),
        max_camera_speed=float(disp.max() / problem.space.dt) if len(disp) else 0.0,
        legality=mode,
        legality_evaluated=problem.validity.counts.evaluated,
        smoothed_segments=replaced,
        beam_widenings=memo.get("beam_widenings", 0),
        **motion,
        proof_rounds=proof.rounds,
        forbidden_moves=proof.forbidden,
    )
    return res, camera, stats


def plan_tour(
    scene: Scene,
    *,
    waypoints: np.ndarray | None = None,
    weights: Weights | None = None,
    params: Params | None = None,
    planner: str = DEFAULT_PLANNER,
    start: tuple[float, float] | None = None,
    deadline: float | Termination | None = None,
    progress: Callable[[float], None] | None = None,
    limits: SizeLimits | None = None,
) -> Plan:
    """Plan the guide's path and the camera's tracking motion for a tour.

    Parameters
    ----------
    scene : Scene
    waypoints : ndarray, shape (k, 2), optional
        Defaults to the scene's tour.
    weights : Weights, optional
        Defaults to :class:`Weights`' (the paper's case (b)).
    params : Params, optional
        Defaults to the scene's (:func:`camtrack.defaults.scene_defaults`: its tour's stated
        parameters over the defaults of its units and scale; the paper scenes state the
        paper's). To change a few fields, use :func:`camtrack.defaults.effective_params`.
    planner : {"beam", "bfp", "optimal"}
        ``optimal`` (default): the exact optimum over the grid; ``beam``: the same
        programme in a band of directions (at or above the optimum's cost, and no
        faster in this version); ``bfp``: the paper's best-first planner (the fastest,
        far from the optimum under some weightings).
    start : (phi, l), optional
        The camera's initial relative configuration (radians, units).
    deadline : float or Termination, optional
        A ``time.monotonic()`` value or a :class:`camtrack.Termination` (a deadline and a
        cancellation event); the plan then ends with status ``timeout`` or ``cancelled``.
    progress : callable, optional
        Called with a fraction in [0, 1] during the tracking search.
    limits : SizeLimits, optional
        Caps on the search, checked before any search (default :class:`SizeLimits`).

    Returns
    -------
    Plan
        ``ok``, ``infeasible`` (with the longest feasible prefix and a failure report) or
        ``timeout`` / ``cancelled``.

    Raises
    ------
    SceneError
        An invalid or unreachable waypoint (``GuideError``), naming it.
    ParamsError
        Inconsistent parameters, a search past ``limits``, or a grid and time step that
        cap the camera below the guide's speed, naming the field (before any search).
    """
    t0 = time.perf_counter()
    if params is None:
        params = scene_defaults(scene)
    params.check()
    weights = weights or Weights()
    if planner not in PLANNERS:
        raise ParamsError("planner", f"unknown planner {planner!r}; use one of {', '.join(PLANNERS)}")
    if waypoints is None:
        if scene.tour is None:
            raise SceneError("waypoints", no_tour_message(scene))
        waypoints = scene.tour.waypoints
        if params.guide_heading_deg is None and scene.tour.heading_deg is not None:
            params = replace(params, guide_heading_deg=scene.tour.heading_deg)
    stop = Termination.of(deadline)
    wps = np.asarray(waypoints, dtype=float).reshape(-1, 2)
    check_size(estimate(scene, wps, params), params, limits or SizeLimits())
    check_speed(params, scene.units or "units")
    resolved = params.resolved()
    try:
        guide = plan_guide(scene, wps, params, deadline=stop)
    except SearchTimeout:
        ms = (time.perf_counter() - t0) * 1e3
        status = stop.reason() or "timeout"
        fail = guide_stopped(status, 0, 0.0)
        return Plan(status, planner, scene.name, scene.sha256, wps, weights, resolved, np.zeros(0),
                    np.zeros((0, 3)), np.zeros((0, 6)), PlanStats(planning_ms=ms, guide_ms=ms), fail)
    t1 = time.perf_counter()
    traj = TargetTrajectory(guide.t, guide.xy, guide.theta)
    res, camera, stats = track(scene, traj, weights=weights, params=params, planner=planner, start=start,
                               deadline=stop, progress=progress)
    m = len(camera)
    target = np.column_stack([guide.xy[:m], guide.theta[:m]])
    t_end = time.perf_counter()
    stats = replace(stats, guide_ms=(t1 - t0) * 1e3, planning_ms=(t_end - t0) * 1e3)
    return Plan(res.status, planner, scene.name, scene.sha256, wps, weights, resolved, guide.t[:m].copy(),
                target, camera, stats, res.failure)


def forget_shared_work() -> None:
    """Drop the slice tables, move verdicts and interval verdicts plans of one tour share
    (:func:`camtrack.tracking.table.shared_tables`, :func:`camtrack.tracking.proof.shared_verdicts`,
    :data:`camtrack.tracking.smoothing.INTERVALS`), so that the next plan does all its work:
    what the benchmarks time."""
    forget_shared_tables()
    forget_shared_verdicts()
    forget_interval_verdicts()


def warm_up() -> float:
    """Load every planning kernel (the ahead-of-time build, else numba's JIT and its cache)
    by planning tiny tours with every planner.

    The first plan in a fresh process otherwise pays for it (seconds under the JIT when
    nothing is cached). Returns the milliseconds it took.
    """
    t0 = time.perf_counter()
    scene = Scene.from_dict({
        "name": "warm-up", "bounds": [0, 0, 80, 60],
        "obstacles": [{"id": "wall", "polygon": [[30, 24], [34, 24], [34, 44], [30, 44]]},
                      {"id": "pillar", "polygon": [[44, 33], [46, 33], [46, 35], [44, 35]]},
                      {"id": "curtain", "polygon": [[50, 10], [52, 10], [52, 14], [50, 14]], "blocks": "view"}],
        "tour": {"waypoints": [[20, 30], [40, 30]]}})  # the guide goes round the wall: its search runs too
    for planner in PLANNERS:
        plan_tour(scene, planner=planner)
        plan_tour(scene, planner=planner, waypoints=np.array([[40.0, 30.0], [20.0, 30.0], [20.0, 50.0]]))
    smoothest_within(np.zeros((3, 2)), np.zeros(3), 0.0, 1)  # the relaxation's kernel, if no tour above needed it
    return (time.perf_counter() - t0) * 1e3
