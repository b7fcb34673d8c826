"""The checks made at the samples themselves (``validate_plan(..., continuous=False)`` makes
only these): times, discs, cone, ranges, consistency, step length, waypoints.

Each function appends :class:`~camtrack.validate.report.Violation` objects naming the
sample; the limits come from a :class:`~camtrack.params.Params` the caller chose (the
caller's own, or the plan's).
"""

from __future__ import annotations

import math

import numpy as np
import shapely

from camtrack.geometry import camera_positions, cone_triangles, wrap_angle
from camtrack.params import Params
from camtrack.scene import Scene
from camtrack.validate.pieces import pieces
from camtrack.validate.report import Violation

__all__ = ["TOL", "consistency_violations", "disc_violations", "occlusion_violations", "range_violations",
           "step_violations", "times_violations", "waypoint_violations"]

#: Absolute tolerance of the sample checks (scene units, radians, seconds).
TOL = 1e-9


def times_violations(t: np.ndarray, dt: float, out: list[Violation]) -> None:
    """Samples start at 0 and are ``dt`` apart (the plan's stated ``dt``), within
    ``1e-9 * max(1, |t_last|)``."""
    if len(t) == 0:
        return
    tol = TOL * max(1.0, abs(float(t[-1])))
    if abs(float(t[0])) > tol:
        out.append(Violation("times", f"the first sample is at t = {t[0]:.9g}, not 0", 0, float(t[0])))
    dev = np.abs(np.diff(t) - dt)
    for k in np.nonzero(dev > tol)[0]:
        out.append(Violation("times", f"samples not evenly spaced by the plan's dt: step {t[k + 1] - t[k]:.9g} "
                                      f"!= dt {dt}", int(k + 1), float(t[k + 1])))


def disc_violations(scene: Scene, xy: np.ndarray, radius: float, what: str, t: np.ndarray,
                    out: list[Violation]) -> None:
    """Discs of ``radius`` at ``xy`` (n, 2) inside the bounds and clear of every motion-blocking
    obstacle: distance from the centre >= radius and the centre not inside (touching is
    allowed; with radius 0 the centre must not lie in or on the obstacle)."""
    xmin, ymin, xmax, ymax = scene.bounds
    inside = ((xy[:, 0] - radius >= xmin - TOL) & (xy[:, 0] + radius <= xmax + TOL)
              & (xy[:, 1] - radius >= ymin - TOL) & (xy[:, 1] + radius <= ymax + TOL))
    for k in np.nonzero(~inside)[0]:
        out.append(Violation("bounds", f"{what} disc at {xy[k].round(4).tolist()} (radius {radius}) leaves the bounds "
                                       f"{list(scene.bounds)}", int(k), float(t[k])))
    index = pieces(scene, "motion")
    obstacles, geoms = index.obstacles, index.geoms
    if not obstacles or len(xy) == 0:
        return
    pts = shapely.points(xy)
    pi, oi = index.query(pts, "dwithin", max(radius, 0.0))
    if len(pi):
        d = shapely.distance(pts[pi], geoms[oi])
        inside_poly = shapely.intersects(pts[pi], geoms[oi])
        bad = (d < radius) | inside_poly if radius > 0 else inside_poly
        for p, o, dist in zip(pi[bad], oi[bad], d[bad]):
            out.append(Violation("collision", f"{what} disc hits obstacle {obstacles[o].id!r} (distance "
                                              f"{dist:.6g} < radius {radius})", int(p), float(t[p]),
                                 obstacle=obstacles[o].id))


def occlusion_violations(scene: Scene, c_xy: np.ndarray, g_xy: np.ndarray, width: float, t: np.ndarray,
                         out: list[Violation]) -> None:
    """The visibility cone at each sample meets no view-blocking obstacle (touching counts)."""
    view = scene.view_obstacles
    if not view or len(c_xy) == 0:
        return
    tri = cone_triangles(c_xy, g_xy, width)
    polys = shapely.polygons(np.concatenate([tri, tri[:, :1]], axis=1))
    si, oi = pieces(scene, "view").query(polys, "intersects")
    for s, o in zip(si, oi):
        out.append(Violation("occlusion", f"view-blocking obstacle {view[o].id!r} cuts the visibility cone",
                             int(s), float(t[s]), obstacle=view[o].id))


def range_violations(t: np.ndarray, camera: np.ndarray, p: Params, out: list[Violation]) -> None:
    """View distance, tracking direction and view angle of each sample within their ranges."""
    phi, l, va = camera[:, 3], camera[:, 4], camera[:, 5]
    for k in np.nonzero((l < p.l_min - TOL) | (l > p.l_max + TOL))[0]:
        out.append(Violation("distance", f"view distance l = {l[k]:.6g} outside [{p.l_min}, {p.l_max}]", int(k),
                             float(t[k])))
    for k in np.nonzero(np.abs(phi - p.phi0) > p.phi_half_range + TOL)[0]:
        out.append(Violation("direction", f"tracking direction {math.degrees(phi[k]):.4f} deg is more than "
                                          f"{p.phi_range_deg / 2} deg from phi0", int(k), float(t[k])))
    for k in np.nonzero(np.abs(va) > p.fov_half_angle + TOL)[0]:
        out.append(Violation("view_angle", f"|view_angle| = {math.degrees(abs(va[k])):.4f} deg exceeds "
                                           f"{p.fov_half_angle_deg} deg: the guide is out of view", int(k), float(t[k])))


def consistency_violations(t: np.ndarray, target: np.ndarray, camera: np.ndarray, p: Params,
                           out: list[Violation]) -> None:
    """Camera position and view angle agree with (phi, l) and the heading: the position
    within ``1e-6 * max(1, l_max)``, the view angle within 1e-6 rad."""
    g_xy, theta, c_xy = target[:, :2], target[:, 2], camera[:, :2]
    heading, phi, l, va = camera[:, 2], camera[:, 3], camera[:, 4], camera[:, 5]
    err = np.hypot(*(camera_positions(g_xy, theta, phi, l) - c_xy).T)
    for k in np.nonzero(err > 1e-6 * max(1.0, p.l_max))[0]:
        out.append(Violation("consistency", f"camera position is {err[k]:.3g} away from target + (phi, l)", int(k),
                             float(t[k])))
    d = g_xy - c_xy
    va_err = np.abs(wrap_angle(wrap_angle(heading - np.arctan2(d[:, 1], d[:, 0])) - va))
    for k in np.nonzero(va_err > 1e-6)[0]:
        out.append(Violation("consistency", "view_angle does not equal heading minus the bearing to the guide",
                             int(k), float(t[k])))


def step_violations(t: np.ndarray, c_xy: np.ndarray, p: Params, out: list[Violation]) -> None:
    """The camera moves at most ``v_max * dt`` between consecutive samples (relative 1e-9
    plus 1e-9), ``dt`` the samples' actual spacing; reported at the later sample."""
    if len(t) < 2:
        return
    step = np.hypot(*np.diff(c_xy, axis=0).T)
    lim = p.v_max * np.maximum(np.diff(t), 0.0)
    for k in np.nonzero(step > lim * (1 + 1e-9) + TOL)[0]:
        out.append(Violation("speed", f"camera moves {step[k]:.6g} in one step, more than v_max * dt = {lim[k]:.6g}",
                             int(k + 1), float(t[k + 1])))


def waypoint_violations(g_xy: np.ndarray, waypoints: np.ndarray, tolerance: float, out: list[Violation]) -> None:
    """The guide passes within ``tolerance`` (plus 1e-9) of every waypoint, in order: each
    waypoint at the sample where the previous one was reached, or later."""
    k0 = 0
    for i, w in enumerate(np.asarray(waypoints, dtype=float).reshape(-1, 2)):
        dist = np.hypot(g_xy[k0:, 0] - w[0], g_xy[k0:, 1] - w[1])
        hit = np.nonzero(dist <= tolerance + TOL)[0]
        if len(hit) == 0:
            out.append(Violation("waypoints", f"the guide never passes within {tolerance} of waypoint "
                                              f"{i} at {w.tolist()} after sample {k0}"))
            return
        k0 += int(hit[0])
