"""The exact plan validator: every check the spec lists for an ``ok`` plan.

It works on the polygon geometry of each obstacle (shapely, no raster), independently of
the planner's own legality code, and names the sample, time, check and obstacle of every
violation. The tests and ``camtrack validate`` both use it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import shapely

from camtrack.geometry import camera_positions, cone_triangles, wrap_angle
from camtrack.plan import Plan
from camtrack.scene import Scene

__all__ = ["ValidationReport", "Violation", "validate_plan"]

_TOL = 1e-9


@dataclass(frozen=True)
class Violation:
    """One failed check: which ``check``, at which ``sample`` (None for whole-plan checks)."""

    check: str
    message: str
    sample: int | None = None
    t: float | None = None

    def __str__(self) -> str:
        where = f"sample {self.sample} (t = {self.t:.3f} s): " if self.sample is not None else ""
        return f"{where}{self.check}: {self.message}"


@dataclass(frozen=True)
class ValidationReport:
    """The validator's verdict. ``ok`` iff there are no violations."""

    violations: tuple[Violation, ...]
    checked_samples: int
    checks: tuple[str, ...]

    @property
    def ok(self) -> bool:
        return not self.violations

    def summary(self) -> str:
        if self.ok:
            return f"valid: {self.checked_samples} samples pass {len(self.checks)} checks ({', '.join(self.checks)})"
        lines = [f"INVALID: {len(self.violations)} violation(s)"]
        lines += [f"  {v}" for v in self.violations[:20]]
        if len(self.violations) > 20:
            lines.append(f"  ... and {len(self.violations) - 20} more")
        return "\n".join(lines)


def _disc_violations(scene: Scene, xy: np.ndarray, radius: float, obstacles, what: str, t, out: list) -> None:
    xmin, ymin, xmax, ymax = scene.bounds
    inside = ((xy[:, 0] - radius >= xmin - _TOL) & (xy[:, 0] + radius <= xmax + _TOL)
              & (xy[:, 1] - radius >= ymin - _TOL) & (xy[:, 1] + radius <= ymax + _TOL))
    for k in np.nonzero(~inside)[0]:
        out.append(Violation("bounds", f"{what} disc at {xy[k].round(4).tolist()} (radius {radius}) leaves the bounds "
                                       f"{list(scene.bounds)}", int(k), float(t[k])))
    if not obstacles or len(xy) == 0:
        return
    geoms = [o.geometry for o in obstacles]
    tree = shapely.STRtree(geoms)
    pts = shapely.points(xy)
    pi, oi = tree.query(pts, predicate="dwithin", distance=max(radius, 0.0))
    if len(pi):
        d = shapely.distance(pts[pi], np.asarray(geoms, dtype=object)[oi])
        inside_poly = shapely.intersects(pts[pi], np.asarray(geoms, dtype=object)[oi])
        bad = (d < radius) | inside_poly if radius > 0 else inside_poly
        for p, o, dist in zip(pi[bad], oi[bad], d[bad]):
            out.append(Violation("collision", f"{what} disc hits obstacle {obstacles[o].id!r} (distance "
                                              f"{dist:.6g} < radius {radius})", int(p), float(t[p])))


def validate_plan(scene: Scene, plan: Plan) -> ValidationReport:
    """Check a plan against its scene exactly.

    Checks, at every sample: evenly spaced times; guide and camera discs inside the bounds
    and clear of every motion-blocking obstacle; the visibility cone clear of every
    view-blocking obstacle; ``l_min <= l <= l_max``; ``|phi - phi0| <= phi_range / 2``;
    ``|view_angle| <= fov_half_angle``; camera position, heading and view angle consistent
    with (phi, l); camera displacement between samples ``<= v_max * dt``. For an ``ok``
    plan also: the guide passes within ``waypoint_tolerance`` of every waypoint, in order.
    For other statuses the samples (the feasible prefix) are checked the same way.

    Parameters
    ----------
    scene : Scene
    plan : Plan

    Returns
    -------
    ValidationReport
    """
    p = plan.params
    out: list[Violation] = []
    checks = ["times", "bounds", "collision", "occlusion", "distance", "direction", "view_angle",
              "consistency", "speed"]
    n = plan.n
    t = plan.t
    if plan.scene_sha256 and plan.scene_sha256 != scene.sha256:
        out.append(Violation("scene", f"plan was made for scene {plan.scene_name!r} with sha256 "
                                      f"{plan.scene_sha256[:12]}..., not this scene ({scene.sha256[:12]}...)"))
    if n == 0:
        if plan.status == "ok":
            out.append(Violation("samples", "an ok plan has no samples"))
        return ValidationReport(tuple(out), 0, tuple(checks))
    dt = p.time_step
    if n > 1:
        dev = np.abs(np.diff(t) - dt)
        for k in np.nonzero(dev > _TOL * max(1.0, abs(float(t[-1]))))[0]:
            out.append(Violation("times", f"samples not evenly spaced: step {t[k + 1] - t[k]:.9g} != dt {dt}",
                                 int(k + 1), float(t[k + 1])))
    g_xy = plan.target[:, :2]
    c_xy = plan.camera[:, :2]
    if not (np.all(np.isfinite(plan.camera)) and np.all(np.isfinite(plan.target))):
        out.append(Violation("finite", "non-finite numbers in the samples"))
        return ValidationReport(tuple(out), n, tuple(checks))

    _disc_violations(scene, g_xy, p.guide_radius, scene.motion_obstacles, "guide", t, out)
    _disc_violations(scene, c_xy, p.camera_radius, scene.motion_obstacles, "camera", t, out)

    _occlusion_violations(scene, c_xy, g_xy, p.must_see_width, t, out)
    _range_violations(plan, out)
    _consistency_violations(plan, out)
    if n > 1:
        step = np.hypot(*np.diff(c_xy, axis=0).T)
        lim = p.v_max * dt
        for k in np.nonzero(step > lim * (1 + 1e-9) + _TOL)[0]:
            out.append(Violation("speed", f"camera moves {step[k]:.6g} in one step, more than v_max * dt = {lim:.6g}",
                                 int(k + 1), float(t[k + 1])))
    if plan.status == "ok":
        checks.append("waypoints")
        _waypoint_violations(plan, out)
    out.sort(key=lambda v: (-1 if v.sample is None else v.sample))
    return ValidationReport(tuple(out), n, tuple(checks))


def _occlusion_violations(scene: Scene, c_xy: np.ndarray, g_xy: np.ndarray, width: float, t: np.ndarray,
                          out: list) -> None:
    view = scene.view_obstacles
    if not view:
        return
    tri = cone_triangles(c_xy, g_xy, width)
    polys = shapely.polygons(np.concatenate([tri, tri[:, :1]], axis=1))
    tree = shapely.STRtree([o.geometry for o in view])
    si, oi = tree.query(polys, predicate="intersects")
    for s, o in zip(si, oi):
        out.append(Violation("occlusion", f"view-blocking obstacle {view[o].id!r} cuts the visibility cone",
                             int(s), float(t[s])))


def _range_violations(plan: Plan, out: list) -> None:
    """View distance, tracking direction and view angle within their ranges."""
    p, t = plan.params, plan.t
    phi, l, va = plan.camera[:, 3], plan.camera[:, 4], plan.camera[:, 5]
    for k in np.nonzero((l < p.l_min - _TOL) | (l > p.l_max + _TOL))[0]:
        out.append(Violation("distance", f"view distance l = {l[k]:.6g} outside [{p.l_min}, {p.l_max}]", int(k),
                             float(t[k])))
    for k in np.nonzero(np.abs(phi - p.phi0) > p.phi_half_range + _TOL)[0]:
        out.append(Violation("direction", f"tracking direction {math.degrees(phi[k]):.4f} deg is more than "
                                          f"{p.phi_range_deg / 2} deg from phi0", int(k), float(t[k])))
    for k in np.nonzero(np.abs(va) > p.fov_half_angle + _TOL)[0]:
        out.append(Violation("view_angle", f"|view_angle| = {math.degrees(abs(va[k])):.4f} deg exceeds "
                                           f"{p.fov_half_angle_deg} deg: the guide is out of view", int(k), float(t[k])))


def _consistency_violations(plan: Plan, out: list) -> None:
    """Camera position and view angle agree with (phi, l) and the heading."""
    p, t = plan.params, plan.t
    g_xy, theta, c_xy = plan.target[:, :2], plan.target[:, 2], plan.camera[:, :2]
    heading, phi, l, va = plan.camera[:, 2], plan.camera[:, 3], plan.camera[:, 4], plan.camera[:, 5]
    err = np.hypot(*(camera_positions(g_xy, theta, phi, l) - c_xy).T)
    for k in np.nonzero(err > 1e-6 * max(1.0, p.l_max))[0]:
        out.append(Violation("consistency", f"camera position is {err[k]:.3g} away from target + (phi, l)", int(k),
                             float(t[k])))
    d = g_xy - c_xy
    va_err = np.abs(wrap_angle(wrap_angle(heading - np.arctan2(d[:, 1], d[:, 0])) - va))
    for k in np.nonzero(va_err > 1e-6)[0]:
        out.append(Violation("consistency", "view_angle does not equal heading minus the bearing to the guide",
                             int(k), float(t[k])))


def _waypoint_violations(plan: Plan, out: list) -> None:
    """The guide passes within ``waypoint_tolerance`` of every waypoint, in order."""
    p, g_xy = plan.params, plan.target[:, :2]
    k0 = 0
    for i, w in enumerate(plan.waypoints):
        dist = np.hypot(g_xy[k0:, 0] - w[0], g_xy[k0:, 1] - w[1])
        hit = np.nonzero(dist <= p.waypoint_tolerance + _TOL)[0]
        if len(hit) == 0:
            out.append(Violation("waypoints", f"the guide never passes within {p.waypoint_tolerance} of waypoint "
                                              f"{i} at {w.tolist()} after sample {k0}"))
            return
        k0 += int(hit[0])
