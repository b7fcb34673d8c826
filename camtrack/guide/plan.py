"""The tour guide's path: a collision-free walk through the tour's waypoints, sampled in time.

The seed paper (Li & Yu 1999, section 4) splits the planner into "a path planning
module that computes sequences of holonomic motions for the target, and a motion
tracking module that computes tracking motions for the viewpoint". This module is the
first part. The guide is a disc of radius ``guide_radius`` moving holonomically; its
path is planned in three stages:

1. **Grid.** The workspace ``scene.bounds`` is divided into ``params.grid = (cols,
   rows)`` cells. A cell is free when its centre lies at least ``guide_radius`` inside
   the bounds and at least ``guide_radius`` from every obstacle. *Every* obstacle blocks
   the guide, including view-only ones (a guide standing inside a curtain could never be
   seen). The free test is exact: a compiled kernel measures each centre's distance to
   the obstacles' edges (:func:`camtrack.kernels.edges.clear_grid`), and the centres
   within ``DELTA`` of the decision are decided by ``shapely.distance``.
2. **Search.** Each waypoint is attached to the nearest free cell that it reaches by an
   exactly clear straight segment, and :func:`camtrack.guide.gridsearch.astar_grid`
   (8-connected, octile costs, no corner cutting) joins consecutive waypoints. A leg whose straight
   segment is already clear skips the search.
3. **Shortening.** Each leg's cell path (collinear runs merged) is shortened greedily: from
   the current vertex, jump to the furthest later vertex of the same leg whose segment is
   exactly clear. Waypoints always stay polyline vertices, so the guide passes through
   them in order. A segment is *clear* when its distance to the union of all obstacles is
   ``>= guide_radius`` (``> 0`` when the radius is 0) and both of its end points lie
   ``guide_radius`` inside the bounds (the bounds are convex, so the swept disc then stays
   inside). These tests run on exact polygons, vectorised over arrays of LineStrings.

   Segments between adjacent cell centres can clip an obstacle corner (the raster only
   checks the centres). When a leg cannot be shortened into clear segments the leg is
   planned again on a *conservative* grid whose centres keep ``guide_radius + half a cell
   diagonal`` of clearance; there every segment between adjacent centres is clear, so
   only a leg that has no path on that grid fails, with a :class:`GuideError`.

**Time.** Samples are evenly spaced in time, ``t_k = k * dt``. Along the polyline the
guide walks at most ``guide_speed``: each leg between consecutive waypoints of length
``L_i`` gets ``n_i = ceil(L_i / (guide_speed * dt))`` steps of equal arc length
``L_i / n_i <= guide_speed * dt`` (the step is shrunk slightly per leg rather than making
the last step of the tour shorter). Every waypoint is therefore a sample exactly
(``xy[waypoint_index] == waypoints``) and the last sample is the last waypoint.

**Heading.** With ``params.guide_heading_deg`` set, the heading is that constant (the
paper's figures move the guide "sidewise"). Otherwise it follows the direction of the
polyline segment being walked, rate limited to ``max_turn_rate_deg * dt`` per step; the
first sample takes the first segment's direction.

The stages live in :mod:`camtrack.guide.route` (1-3) and :mod:`camtrack.guide.timing`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from camtrack.errors import GuideError, SceneError
from camtrack.guide.gridsearch import GridSearchError, SearchTimeout
from camtrack.guide.route import RoutePlanner
from camtrack.guide.timing import headings, sample_polyline
from camtrack.params import Params
from camtrack.scene.model import Scene
from camtrack.scene.waypoints import check_waypoints
from camtrack.termination import Termination

__all__ = ["GuidePath", "plan_guide"]


@dataclass(frozen=True, eq=False)
class GuidePath:
    """The guide's motion, sampled evenly in time.

    Attributes
    ----------
    t : ndarray, shape (N,)
        Sample times, ``t[k] = k * dt``.
    xy : ndarray, shape (N, 2)
        Guide positions; consecutive samples are at most ``guide_speed * dt`` apart.
    theta : ndarray, shape (N,)
        Guide heading (radians, in ``[-pi, pi)``).
    polyline : ndarray, shape (m, 2)
        The shortened collision-free path through all waypoints (waypoints are vertices).
    waypoint_index : ndarray of int, shape (k,)
        The sample at each waypoint (``xy[waypoint_index[i]] == waypoints[i]``),
        non-decreasing.
    grid_expanded : int
        Total A* expansions over all legs.
    """

    t: np.ndarray
    xy: np.ndarray
    theta: np.ndarray
    polyline: np.ndarray
    waypoint_index: np.ndarray
    grid_expanded: int

    @property
    def n(self) -> int:
        """Number of samples ``N``."""
        return len(self.t)


def plan_guide(
    scene: Scene,
    waypoints: np.ndarray,
    params: Params,
    *,
    deadline: float | Termination | None = None,
    initial_heading: float | None = None,
) -> GuidePath:
    """Plan the guide's collision-free, time-sampled path through ``waypoints`` in order.

    See the module docstring for the method (section 4 of Li & Yu 1999: the path
    planning module for the target's holonomic motion).

    Parameters
    ----------
    scene : Scene
        Bounds and obstacles; every obstacle (also view-only ones) blocks the guide.
    waypoints : ndarray, shape (k, 2)
        k >= 2 points, each inside the bounds by ``guide_radius`` and at least
        ``guide_radius`` from every obstacle.
    params : Params
        Uses ``time_step``, ``guide_speed``, ``guide_radius``, ``grid``,
        ``waypoint_tolerance``, ``max_turn_rate_deg``, ``guide_heading_deg`` and
        ``max_steps``.
    deadline : float or Termination, optional
        A :func:`time.monotonic` value, or a :class:`camtrack.Termination`, after which
        planning stops.
    initial_heading : float, optional
        Heading (radians) of the first sample, e.g. the guide's current heading when a
        tour is replanned mid-way; the heading then turns toward the path direction at
        the rate limit. Ignored when ``params.guide_heading_deg`` fixes the heading.
        Default: the first segment's direction.

    Returns
    -------
    GuidePath

    Raises
    ------
    GuideError
        ``where = "waypoints[i]"`` for a waypoint outside the bounds, inside or too close
        to an obstacle, or unreachable from the previous one; ``"waypoints"`` for fewer
        than 2; ``"params.max_steps"`` for a tour needing more samples than allowed.
    SearchTimeout
        When ``deadline`` passes.
    """
    radius = float(params.guide_radius)
    try:
        wps = check_waypoints(scene, waypoints, radius=radius, min_count=2)
    except SceneError as e:
        raise GuideError(e.where, e.message) from None
    dt = float(params.time_step)
    step = float(params.guide_speed) * dt
    planner = RoutePlanner(scene, wps, params, deadline)
    try:
        poly, vidx = planner.polyline()
    except SearchTimeout:
        raise
    except GridSearchError as exc:  # bad grid input: a bug here, report it with context
        raise GuideError("waypoints", f"grid search failed: {exc}") from exc
    s, xy, widx = sample_polyline(poly, vidx, step, int(params.max_steps))
    xy[widx] = wps  # exact (interp already lands on the vertices)
    gaps = np.hypot(*(xy[widx] - wps).T)
    if np.any(gaps > params.waypoint_tolerance) or np.any(np.diff(widx) < 0):
        i = int(np.argmax(gaps))
        raise GuideError(f"waypoints[{i}]", f"the sampled path misses waypoint {i} by {gaps[i]:.3g}")
    t = np.arange(len(s)) * dt
    if initial_heading is not None and not math.isfinite(initial_heading):
        raise GuideError("initial_heading", f"must be finite, got {initial_heading!r}")
    theta = headings(poly, s, params, dt, initial_heading)
    return GuidePath(t, xy, theta, poly, widx, planner.expanded)
