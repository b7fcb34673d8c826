"""Post-processing of a found tracking path (paper section 3).

1. :func:`smooth_path` replaces stretches of the path with straight segments in
   (t, phi, l) wherever every sample on the segment stays legal (speed included) and the
   accumulated cost drops (the searches' cost, tie-break included:
   :meth:`camtrack.tracking.cost.CostModel.search_step_cost`). It is a separate step that
   keeps the path valid: the changed steps are proved between samples
   (:func:`camtrack.tracking.proof.revert_unproved`) and a stretch whose steps are not goes
   back to the proved path.
2. :func:`view_angles` unlocks the view angle, locked during the search: the camera does
   not rotate unless the target is about to leave the view cone, and then by the least
   rotation that keeps it on the cone's edge -- an edge drawn in by how far the guide's
   bearing strays from linear between samples, so that the heading, turning linearly in
   time between samples, keeps the guide in the cone at every instant.
"""

from __future__ import annotations

import math

import numpy as np

from camtrack.geometry import wrap_angle
from camtrack.kernels.smooth import SMOOTH_UNDECIDED, SMOOTH_WORSE, segment_try, smooth_run
from camtrack.tracking.problem import TrackingProblem
from camtrack.tracking.proof import revert_unproved
from camtrack.validate.motion import bearing_chord_error
from camtrack.tracking.validity import Reason

__all__ = ["smooth_path", "view_angles"]


def smooth_path(problem: TrackingProblem, phi: np.ndarray, l: np.ndarray, *,
                max_window: int = 64) -> tuple[np.ndarray, np.ndarray, int]:
    """Shortcut the path with straight (t, phi, l) segments that lower the cost.

    From each anchor ``a`` the segment to ``b = a + 2, a + 4, a + 8, ...`` (up to
    ``max_window``) is tried while it stays legal and cheaper; the longest success
    replaces samples ``a+1 .. b-1`` and the anchor moves to ``b``. Endpoints never move,
    so the cost outside the segment is unchanged and the total never rises (the plan cost
    by at most :meth:`~camtrack.tracking.cost.CostModel.tie_break_bound`). Each attempt
    runs compiled (:func:`camtrack.kernels.smooth.segment_try`); one that meets a sample
    at a decision boundary is redone exactly with shapely. At the end every changed step
    is proved between samples; a replaced stretch with a step that is not goes back to
    the given path (proved by the search).

    Parameters
    ----------
    problem : TrackingProblem
    phi, l : ndarray, shape (N,)

    Returns
    -------
    phi, l : ndarray, shape (N,)
    replaced : int
        Number of segments replaced (and kept).
    """
    raw_phi = np.array(phi, dtype=float)
    raw_l = np.array(l, dtype=float)
    phi, l, replaced = _smooth(problem, raw_phi.copy(), raw_l.copy(), max_window)
    phi, l, reverted = revert_unproved(problem, raw_phi, raw_l, phi, l)
    return phi, l, max(0, replaced - reverted)


def _smooth(problem: TrackingProblem, phi: np.ndarray, l: np.ndarray, max_window: int
            ) -> tuple[np.ndarray, np.ndarray, int]:
    """:func:`smooth_path` at the samples, in place."""
    n = len(phi)
    if n < 3:
        return phi, l, 0
    cam = np.ascontiguousarray(problem.space.camera_xy(np.arange(n), phi, l))
    out = np.empty((4, max_window))
    best = np.empty((4, max_window))
    args = (problem.track, problem.limits, problem.search_costs, problem.motion_grid, problem.view_grid,
            problem.view_all, max_window, out, best)
    replaced = 0
    a = 0
    while True:
        done, a, count, tried = smooth_run(a, phi, l, cam, *args)
        replaced += count
        problem.validity.counts.evaluated += tried
        if done:
            return phi, l, replaced
        # an attempt from anchor a met a sample at a decision boundary: this anchor exactly
        a, count = _anchor(problem, a, phi, l, cam, out, max_window)
        replaced += count


def _anchor(problem: TrackingProblem, a: int, phi: np.ndarray, l: np.ndarray, cam: np.ndarray, out: np.ndarray,
            max_window: int) -> tuple[int, int]:
    """One anchor of :func:`smooth_path`, with attempts the kernel cannot decide redone by
    shapely; applies the longest success in place. Returns (next anchor, segments replaced)."""
    n = len(phi)
    best = None
    span = 2
    while span <= max_window and a + span < n:
        b = a + span
        got = _attempt(problem, a, b, phi, l, cam, out)
        if got is None:
            break
        best = (b, *got)
        span *= 2
    if best is None:
        return a + 1, 0
    b, nphi, nl, ncam = best
    phi[a + 1 : b] = nphi
    l[a + 1 : b] = nl
    cam[a + 1 : b] = ncam
    return b, 1


def _attempt(problem: TrackingProblem, a: int, b: int, phi: np.ndarray, l: np.ndarray, cam: np.ndarray,
             out: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray] | None:
    """(phi, l, cam) of the new samples a+1 .. b-1 when the segment a..b is legal and cheaper, else None."""
    status = segment_try(a, b, phi, l, cam, problem.track, problem.limits, problem.search_costs,
                         problem.motion_grid, problem.view_grid, problem.view_all, out)
    problem.validity.counts.evaluated += b - a - 1
    if status == SMOOTH_UNDECIDED:  # a sample too close to a boundary for the kernels
        return _attempt_exact(problem, a, b, phi, l, cam)
    if status == SMOOTH_WORSE:
        return None
    m = b - a - 1
    return out[0, :m].copy(), out[1, :m].copy(), np.column_stack([out[2, :m], out[3, :m]])


def _attempt_exact(problem: TrackingProblem, a: int, b: int, phi: np.ndarray, l: np.ndarray,
                   cam: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray] | None:
    """The same attempt as :func:`camtrack.kernels.smooth.segment_try`, through shapely."""
    space, motion, cost = problem.space, problem.motion, problem.cost
    inner = np.arange(a + 1, b)
    frac = (inner - a) / (b - a)
    nphi = phi[a] + frac * (phi[b] - phi[a])
    nl = l[a] + frac * (l[b] - l[a])
    if np.any(problem.validity.compute(inner, nphi, nl) != Reason.LEGAL):
        return None
    ncam = space.camera_xy(inner, nphi, nl)
    chain = np.vstack([cam[a : a + 1], ncam, cam[b : b + 1]])
    ndisp = motion.displacement(chain[:-1], chain[1:])
    if not np.all(motion.ok(ndisp)):
        return None
    odisp = motion.displacement(cam[a:b], cam[a + 1 : b + 1])
    old = float(np.sum(cost.search_step_cost(phi[a + 1 : b + 1], l[a + 1 : b + 1], odisp)))
    new = float(np.sum(cost.search_step_cost(np.append(nphi, phi[b]), np.append(nl, l[b]), ndisp)))
    if not new < old - 1e-12 * max(1.0, abs(old)):
        return None
    return nphi, nl, ncam


def view_angles(cam_xy: np.ndarray, target_xy: np.ndarray, fov_half_angle: float, *,
                initial_heading: float | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Camera headings that rotate only when the target would leave the view cone.

    The heading starts on the target (view angle 0) unless ``initial_heading`` is given
    (kept when the target is within ``fov_half_angle`` of it). At each later sample ``k``,
    if the target's bearing is within ``e_k`` of the current heading the camera keeps it;
    otherwise it turns by the least rotation that puts the target on that edge (a hair
    inside). ``e_k = fov_half_angle - max(err_(k-1), err_k)``, where ``err`` is how far the
    bearing strays from linear in time over an interval
    (:func:`camtrack.validate.motion.bearing_chord_error`): the heading turns linearly in
    time between samples (the shorter arc), so the view angle between samples ``k`` and
    ``k + 1`` stays within ``max(|view_angle_k|, |view_angle_(k+1)|) + err_k <=
    fov_half_angle`` at every instant.

    Parameters
    ----------
    cam_xy, target_xy : ndarray, shape (N, 2)
    fov_half_angle : float
        Radians.

    Returns
    -------
    heading : ndarray, shape (N,)
        World headings, wrapped to (-pi, pi].
    view_angle : ndarray, shape (N,)
        ``heading - bearing(camera -> target)``, wrapped; ``|view_angle| <= fov_half_angle``.
    """
    d = target_xy - cam_xy
    bearing = np.arctan2(d[:, 1], d[:, 0])
    n = len(bearing)
    heading = np.empty(n)
    err = np.nan_to_num(bearing_chord_error(cam_xy - target_xy), nan=0.0)
    stray = np.maximum(np.concatenate([[0.0], err]), np.concatenate([err, [0.0]])) if n > 1 else np.zeros(n)
    edges = np.maximum(fov_half_angle - stray, 0.0) * (1 - 1e-9)
    edges[:1] = fov_half_angle * (1 - 1e-9)  # a given initial heading is kept if the target is in view
    h = float(bearing[0]) if initial_heading is None else float(initial_heading)
    if abs(wrap_angle(h - bearing[0])) > fov_half_angle:
        h = float(bearing[0])
    two_pi = 2 * math.pi
    for k in range(n):
        b = float(bearing[k])
        va = (h - b + math.pi) % two_pi - math.pi
        edge = float(edges[k])
        if va > edge:
            h = b + edge
        elif va < -edge:
            h = b - edge
        heading[k] = h
    heading = wrap_angle(heading)
    va = wrap_angle(heading - bearing)
    return heading, va
