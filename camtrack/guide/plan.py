"""The tour guide's path: a collision-free walk through the tour's waypoints, sampled in time.

The seed paper (Li & Yu 1999, section 4) splits the planner into "a path planning
module that computes sequences of holonomic motions for the target, and a motion
tracking module that computes tracking motions for the viewpoint". This module is the
first part. The guide is a disc of radius ``guide_radius`` moving holonomically.

**Path.** *Every* obstacle blocks the guide, including view-only ones (a guide standing
inside a curtain could never be seen), and the disc stays inside the bounds. Consecutive
waypoints are joined by a straight segment when it is clear, otherwise by a shortest path
around the obstacles grown by the radius (:mod:`camtrack.guide.route`,
:mod:`camtrack.guide.search`): a visibility graph of the grown obstacles' corners, on exact
polygon geometry, with no grid (``params.grid`` plays no part). A segment is *clear* when
its distance to every obstacle is ``>= guide_radius`` (``> 0`` for a zero radius) and both
of its end points lie ``guide_radius`` inside the bounds; the final polyline is checked so
with shapely. A leg with no path raises a :class:`GuideError` that names the narrowest
passage in the way, its width, and a radius that passes (:mod:`camtrack.guide.passage`).
Whether a leg has a path is decided on the exact geometry, up to passages within a relative
``5e-6`` (and ``1e-7`` scene units) of the guide's diameter (see :mod:`camtrack.guide.search`
and :mod:`camtrack.guide.route`): a leg whose narrowest passage is wider gets a path, one
whose narrowest passage is narrower an error. So the answer does not depend on any grid, and
a radius smaller by more than that fraction never fails where a larger one passes.

Why not a grid: a grid's answer depends on where its cell centres fall (a one-cell aisle
passes or not with the phase), on its resolution in both directions (finer can fail where
coarser passes, a smaller radius where a larger one passes) and grows with the map.

**Time.** Samples are evenly spaced in time, ``t_k = k * dt``. With ``params.guide_accel``
set (the default on metric maps), the guide walks as a person does
(:mod:`camtrack.guide.walk`): from rest, rounding the corners within its clearance, slowing
so its acceleration stays within ``guide_accel``, at rest at every waypoint (a sample), each
segment between samples proved clear on the exact polygons (the route's own test,
:meth:`~camtrack.guide.route.RoutePlanner.clear`). Without it (``null``, the paper's
constant speed) every vertex of the polyline is a sample, and segment ``j`` of length
``L_j`` gets ``n_j = ceil(L_j / (guide_speed * dt))`` steps of equal length
(:func:`camtrack.guide.timing.sample_polyline`): the guide
walks at most ``guide_speed``, every waypoint is a sample exactly (``xy[waypoint_index] ==
waypoints``), the last sample is the last waypoint, and the guide moving linearly between
consecutive samples (the plan's ``interpolation: "linear"``) stays on the polyline, whose
segments are clear.

**Heading.** With ``params.guide_heading_deg`` set, the heading is that constant (the
paper's figures move the guide "sidewise"). Otherwise it follows the direction of the
polyline segment being walked, rate limited to ``max_turn_rate_deg * dt`` per step; the
first sample takes the first segment's direction. A walking guide (``guide_accel``) turns
in proportion to its speed, ``max_turn_rate_deg`` at ``guide_speed``: it turns as it goes,
never on the spot, so a camera behind it is not swung round while it stands at a waypoint
(measured: the small house's default tour is infeasible when the guide turns on the spot).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from camtrack.errors import GuideError, SceneError
from camtrack.guide.route import RoutePlanner
from camtrack.guide.timing import headings, sample_polyline
from camtrack.guide.walk import Gait, walk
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
        The route: the collision-free path through all waypoints. Its waypoints are
        samples; so is every other vertex at constant speed (``guide_accel`` null), while
        the walk rounds them.
    waypoint_index : ndarray of int, shape (k,)
        The sample at each waypoint (``xy[waypoint_index[i]] == waypoints[i]``),
        non-decreasing.
    grid_expanded : int
        The search work done: nodes the shortest-path searches expanded over all legs
        (0 when every leg is a straight segment).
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
    initial_velocity: np.ndarray | None = None,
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
        Uses ``time_step``, ``guide_speed``, ``guide_accel``, ``guide_radius``,
        ``max_turn_rate_deg``, ``guide_heading_deg`` and ``max_steps`` (not ``grid``).
    deadline : float or Termination, optional
        A :func:`time.monotonic` value, or a :class:`camtrack.Termination`, after which
        planning stops.
    initial_heading : float, optional
        Heading (radians) of the first sample, e.g. the guide's current heading when a
        tour is replanned mid-way; the heading then turns toward the path direction at
        the rate limit. Ignored when ``params.guide_heading_deg`` fixes the heading.
        Default: the first segment's direction.
    initial_velocity : ndarray, shape (2,), optional
        The guide's velocity (units/s) at the first sample, e.g. when a tour is replanned
        mid-way: a walking guide (``guide_accel``) goes on at its component along the new
        route (at most ``guide_speed``) instead of starting from rest. Default: at rest.

    Returns
    -------
    GuidePath

    Raises
    ------
    GuideError
        ``where = "waypoints[i]"`` for a waypoint outside the bounds, inside or too close
        to an obstacle, or unreachable from the previous one (the message names the
        passage that blocks it); ``"waypoints"`` for fewer than 2; ``"params.max_steps"``
        for a tour needing more samples than allowed.
    SearchTimeout
        When ``deadline`` passes.
    """
    if initial_heading is not None and not math.isfinite(initial_heading):
        raise GuideError("initial_heading", f"must be finite, got {initial_heading!r}")
    if initial_velocity is not None and not np.all(np.isfinite(np.asarray(initial_velocity, dtype=float))):
        raise GuideError("initial_velocity", f"must be finite, got {initial_velocity!r}")
    radius = float(params.guide_radius)
    try:
        wps = check_waypoints(scene, waypoints, radius=radius, min_count=2)
    except SceneError as e:
        raise GuideError(e.where, e.message) from None
    dt = float(params.time_step)
    step = float(params.guide_speed) * dt
    planner = RoutePlanner(scene, wps, params, deadline)
    poly, vidx = planner.polyline()
    max_steps = int(params.max_steps)
    if params.guide_accel is None:
        s, xy, widx = sample_polyline(poly, vidx, step, max_steps)
        theta = headings(poly, s, params, dt, initial_heading)
    else:
        gait = Gait(float(params.guide_speed), float(params.guide_accel), dt, max_steps,
                    _start_speed(poly, initial_velocity))
        xy, widx = walk(poly, vidx, gait, (planner.clear, planner.room),
                        lambda leg: sample_polyline(leg, np.array([0, len(leg) - 1]), step, max_steps)[1])
        s = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(xy, axis=0).T))])
        theta = headings(xy, s, params, dt, initial_heading, by_speed=True)
    t = np.arange(len(xy)) * dt
    return GuidePath(t, xy, theta, poly, widx, planner.expanded)


def _start_speed(poly: np.ndarray, velocity: np.ndarray | None) -> float:
    """The component of ``velocity`` (2,) along the route's first segment, at least 0."""
    if velocity is None or len(poly) < 2:
        return 0.0
    d = poly[1] - poly[0]
    n = float(np.hypot(*d))
    return max(0.0, float(np.dot(np.asarray(velocity, dtype=float).reshape(2), d)) / n) if n > 0 else 0.0
