"""``validate_plan`` and ``interval_violations``: the exact validator's two entry points.

``interval_violations`` checks the motion between samples from plain arrays (for the
planners' repair step); ``validate_plan`` checks a whole :class:`~camtrack.plan.Plan`: the
sample checks of :mod:`camtrack.validate.samples` and, unless told otherwise, every
instant between the samples. The limits are the caller's, not the plan's, when given.
"""

from __future__ import annotations

from typing import Protocol

import numpy as np

from camtrack.params import Params
from camtrack.scene import Scene
from camtrack.validate import samples as sc
from camtrack.validate.cone import CONE_DEPTH, cone_interval_violations
from camtrack.validate.motion import Motion, capsule_violations, range_interval_violations, speed_interval_violations
from camtrack.validate.report import ValidationReport, Violation

__all__ = ["PlanSamples", "interval_violations", "limits_violations", "validate_plan"]


class PlanSamples(Protocol):
    """What :func:`validate_plan` reads of a plan; :class:`camtrack.plan.Plan` is one. (This
    package sits below the plan: the planners' proofs use it.)"""

    status: str
    scene_name: str
    scene_sha256: str
    waypoints: np.ndarray
    params: Params
    t: np.ndarray
    target: np.ndarray
    camera: np.ndarray
    interpolation: str

    @property
    def n(self) -> int: ...

_ORDER = ("bounds", "collision", "occlusion", "distance", "direction", "view_angle", "speed")


def interval_violations(scene: Scene, t: np.ndarray, target: np.ndarray, camera: np.ndarray, params: Params, *,
                        depth: int = CONE_DEPTH) -> list[Violation]:
    """Violations of the motion between samples, at every instant, under linear interpolation.

    Interval ``k`` is the closed time interval ``[t_k, t_(k+1)]``; on it the guide and the
    camera move linearly in (x, y) and the headings turn along the shorter arc, linearly in
    time (:mod:`camtrack.validate.motion`). Checked exactly, for every instant:

    - the swept guide and camera discs (``guide_radius``, ``camera_radius``): inside the
      bounds and clear of every motion-blocking obstacle (a segment's distance >= radius);
    - the visibility cone clear of every view-blocking obstacle (the enclosure and
      bisection of :mod:`camtrack.validate.cone`, down to ``depth`` halvings; an interval
      not proved by then is reported with ``unproved=True``);
    - ``l_min <= l <= l_max``, ``|phi - phi0| <= phi_range / 2`` and ``|view_angle| <=
      fov_half_angle`` (exact extremes), within 1e-9;
    - the speed, constant within an interval: chord ``<= v_max * (t_(k+1) - t_k)``.

    The samples' own consistency (phi / l / view_angle against x / y / heading), their
    spacing and the waypoints are :func:`validate_plan`'s.

    Parameters
    ----------
    scene : Scene
    t : ndarray, shape (N,)
        Sample times (s).
    target : ndarray, shape (N, 3)
        Guide x, y, theta.
    camera : ndarray, shape (N, 6)
        Camera x, y, heading, phi, l, view_angle (only phi is read of the last three: as
        the branch of the unwrapped tracking direction).
    params : Params
        The limits.
    depth : int, optional
        Halvings of the cone's bisection (default :data:`~camtrack.validate.cone.CONE_DEPTH`).

    Returns
    -------
    list of Violation
        Each with ``interval`` (k), ``t`` and ``tau`` (the instant found; none for speed,
        which holds over the whole interval) and ``obstacle`` where one is involved; at
        most one per interval, check and obstacle. Sorted by interval. Empty when every
        interval is valid (also when N < 2).

    Raises
    ------
    ValueError
        For arrays of the wrong shape or with non-finite numbers.
    """
    t = np.asarray(t, dtype=float)
    target = np.asarray(target, dtype=float)
    camera = np.asarray(camera, dtype=float)
    n = len(t)
    if t.ndim != 1 or target.shape != (n, 3) or camera.shape != (n, 6):
        raise ValueError(f"expected t (N,), target (N, 3), camera (N, 6); got {t.shape}, {target.shape}, "
                         f"{camera.shape}")
    if not (np.isfinite(t).all() and np.isfinite(target).all() and np.isfinite(camera).all()):
        raise ValueError("non-finite numbers in the samples")
    out: list[Violation] = []
    if n < 2:
        return out
    mo = Motion.from_arrays(t, target, camera)
    capsule_violations(scene, mo, "guide", params.guide_radius, out)
    capsule_violations(scene, mo, "camera", params.camera_radius, out)
    cone_interval_violations(scene, mo, params.must_see_width, out, depth=depth)
    range_interval_violations(mo, params, out)
    speed_interval_violations(mo, params, out)
    out.sort(key=lambda v: (v.interval, _ORDER.index(v.check), v.tau if v.tau is not None else 0.0))
    return out


#: For each limit, whether a larger value is looser (True) or stricter (False).
_LOOSER_IF_LARGER = {"guide_radius": False, "camera_radius": False, "v_max": True, "must_see_width": False,
                     "fov_half_angle_deg": True, "l_min": False, "l_max": True, "waypoint_tolerance": True}


def limits_violations(stated: Params, limits: Params) -> list[Violation]:
    """The limits a plan states that are looser than the caller's: a plan made under other,
    looser limits is not a plan for these (each limit compared within a relative 1e-12)."""
    out = []
    for name, larger_looser in _LOOSER_IF_LARGER.items():
        mine, theirs = getattr(stated, name), getattr(limits, name)
        slack = 1e-12 * max(1.0, abs(theirs))
        if (mine > theirs + slack) if larger_looser else (mine < theirs - slack):
            out.append(Violation("limits", f"the plan states {name} = {mine:g}, looser than the limit {theirs:g}"))
    lo, hi = stated.phi0 - stated.phi_half_range, stated.phi0 + stated.phi_half_range
    lim_lo, lim_hi = limits.phi0 - limits.phi_half_range, limits.phi0 + limits.phi_half_range
    if lo < lim_lo - 1e-12 * max(1.0, abs(lim_lo)) or hi > lim_hi + 1e-12 * max(1.0, abs(lim_hi)):
        out.append(Violation("limits", f"the plan's tracking directions phi0_deg {stated.phi0_deg:g} +- "
                                       f"{stated.phi_range_deg / 2:g} deg are not within the limit's "
                                       f"{limits.phi0_deg:g} +- {limits.phi_range_deg / 2:g} deg"))
    return out


def _fold(sample_vs: list[Violation], interval_vs: list[Violation]) -> list[Violation]:
    """Drop an interval's violation that repeats, at one of its ends, a sample's violation of
    the same check and obstacle (the sample already names it)."""
    seen = {(v.sample, v.check, v.obstacle) for v in sample_vs if v.sample is not None}
    return [v for v in interval_vs
            if (v.interval, v.check, v.obstacle) not in seen and (v.interval + 1, v.check, v.obstacle) not in seen]


def _position(v: Violation) -> tuple[int, float]:
    if v.sample is not None:
        return (1, float(v.sample))
    if v.interval is not None:
        return (1, v.interval + 0.5)
    return (0, 0.0)


def validate_plan(scene: Scene, plan: PlanSamples, params: Params | None = None, *, waypoints: np.ndarray | None = None,
                  continuous: bool = True) -> ValidationReport:
    """Check a plan exactly, at its samples and at every instant between them.

    At every sample: the plan's stated ``dt`` is its samples' spacing (and they start at
    0); the guide and camera discs inside the bounds and clear of every motion-blocking
    obstacle; the visibility cone clear of every view-blocking obstacle; ``l_min <= l <=
    l_max``; ``|phi - phi0| <= phi_range / 2``; ``|view_angle| <= fov_half_angle``; camera
    position, heading and view angle consistent with (phi, l); each step ``<= v_max *
    dt``. Between samples (``continuous``), under the plan's linear interpolation:
    everything :func:`interval_violations` checks. For an ``ok`` plan also: the guide
    passes within ``waypoint_tolerance`` of every waypoint, in order. For other statuses
    the samples (the feasible prefix) and the intervals between them are checked the same
    way.

    Parameters
    ----------
    scene : Scene
    plan : PlanSamples
        A :class:`camtrack.plan.Plan`, or anything with its samples and params.
    params : Params, optional
        The limits to check against (radii, ``v_max``, view cone, distance and direction
        ranges, must-see width, waypoint tolerance): the caller's, e.g. a request's. Then
        the limits the plan states must not be looser (check ``limits``). None uses the
        plan's own ``params``: the plan is then checked against what it says of itself,
        and the report says so (``limits_from == "plan"``).
    waypoints : ndarray, shape (k, 2), optional
        The tour's waypoints; None uses the plan's.
    continuous : bool, optional
        Check every instant between samples (True, the default) or the samples only
        (False; the report then says so).

    Returns
    -------
    ValidationReport
    """
    limits = params if params is not None else plan.params
    wps = plan.waypoints if waypoints is None else np.asarray(waypoints, dtype=float).reshape(-1, 2)
    out: list[Violation] = []
    checks = ["times", "bounds", "collision", "occlusion", "distance", "direction", "view_angle",
              "consistency", "speed"]
    if params is not None:
        checks.insert(0, "limits")
        out += limits_violations(plan.params, params)
    sources = {"continuous": continuous, "limits_from": "plan" if params is None else "caller",
               "waypoints_from": "plan" if waypoints is None else "caller"}
    n, t = plan.n, plan.t
    if plan.scene_sha256 and plan.scene_sha256 != scene.sha256:
        out.append(Violation("scene", f"plan was made for scene {plan.scene_name!r} with sha256 "
                                      f"{plan.scene_sha256[:12]}..., not this scene ({scene.sha256[:12]}...)"))
    if continuous and plan.interpolation != "linear":
        out.append(Violation("interpolation", f"unknown interpolation {plan.interpolation!r}: only 'linear' is "
                                              f"checked between samples"))
    if n == 0:
        if plan.status == "ok":
            out.append(Violation("samples", "an ok plan has no samples"))
        return ValidationReport(tuple(out), 0, tuple(checks), **sources)
    if not (np.all(np.isfinite(plan.camera)) and np.all(np.isfinite(plan.target)) and np.all(np.isfinite(t))):
        out.append(Violation("finite", "non-finite numbers in the samples"))
        return ValidationReport(tuple(out), n, tuple(checks), **sources)
    sample_vs: list[Violation] = []
    sc.times_violations(t, plan.params.time_step, sample_vs)
    g_xy, c_xy = plan.target[:, :2], plan.camera[:, :2]
    sc.disc_violations(scene, g_xy, limits.guide_radius, "guide", t, sample_vs)
    sc.disc_violations(scene, c_xy, limits.camera_radius, "camera", t, sample_vs)
    sc.occlusion_violations(scene, c_xy, g_xy, limits.must_see_width, t, sample_vs)
    sc.range_violations(t, plan.camera, limits, sample_vs)
    sc.consistency_violations(t, plan.target, plan.camera, limits, sample_vs)
    sc.step_violations(t, c_xy, limits, sample_vs)
    out += sample_vs
    if continuous:
        out += _fold(sample_vs, interval_violations(scene, t, plan.target, plan.camera, limits))
    if plan.status == "ok":
        checks.append("waypoints")
        sc.waypoint_violations(g_xy, wps, limits.waypoint_tolerance, out)
    out.sort(key=_position)
    return ValidationReport(tuple(out), n, tuple(checks), checked_intervals=n - 1 if continuous else 0, **sources)
