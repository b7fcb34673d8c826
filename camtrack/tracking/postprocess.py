"""Post-processing of a found tracking path (paper section 3).

1. :func:`smooth_path` replaces stretches of the path with straight segments in
   (t, phi, l) wherever every sample on the segment stays legal (speed included) and the
   accumulated cost drops. It is a separate step that keeps the path valid.
2. :func:`view_angles` unlocks the view angle, locked during the search: the camera does
   not rotate unless the target is about to leave the view cone, and then by the least
   rotation that keeps it on the cone's edge.
"""

from __future__ import annotations

import math

import numpy as np

from camtrack.geometry import wrap_angle
from camtrack.kernels.smooth import SMOOTH_UNDECIDED, SMOOTH_WORSE, segment_try, smooth_run
from camtrack.tracking.problem import TrackingProblem
from camtrack.tracking.validity import Reason

__all__ = ["smooth_path", "view_angles"]


def smooth_path(problem: TrackingProblem, phi: np.ndarray, l: np.ndarray, *,
                max_window: int = 64) -> tuple[np.ndarray, np.ndarray, int]:
    """Shortcut the path with straight (t, phi, l) segments that lower the cost.

    From each anchor ``a`` the segment to ``b = a + 2, a + 4, a + 8, ...`` (up to
    ``max_window``) is tried while it stays legal and cheaper; the longest success
    replaces samples ``a+1 .. b-1`` and the anchor moves to ``b``. Endpoints never move,
    so the cost outside the segment is unchanged and the total never rises. Each attempt
    runs compiled (:func:`camtrack.kernels.smooth.segment_try`); one that meets a sample
    at a decision boundary is redone exactly with shapely.

    Parameters
    ----------
    problem : TrackingProblem
    phi, l : ndarray, shape (N,)

    Returns
    -------
    phi, l : ndarray, shape (N,)
    replaced : int
        Number of segments replaced.
    """
    phi = np.array(phi, dtype=float)
    l = np.array(l, dtype=float)
    n = len(phi)
    if n < 3:
        return phi, l, 0
    cam = np.ascontiguousarray(problem.space.camera_xy(np.arange(n), phi, l))
    out = np.empty((4, max_window))
    best = np.empty((4, max_window))
    args = (problem.track, problem.limits, problem.costs, problem.motion_grid, problem.view_grid, problem.view_all,
            max_window, out, best)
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
    status = segment_try(a, b, phi, l, cam, problem.track, problem.limits, problem.costs, problem.motion_grid,
                         problem.view_grid, problem.view_all, out)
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
    old = float(np.sum(cost.step_cost(phi[a + 1 : b + 1], l[a + 1 : b + 1], odisp)))
    new = float(np.sum(cost.step_cost(np.append(nphi, phi[b]), np.append(nl, l[b]), ndisp)))
    if not new < old - 1e-12 * max(1.0, abs(old)):
        return None
    return nphi, nl, ncam


def view_angles(cam_xy: np.ndarray, target_xy: np.ndarray, fov_half_angle: float, *,
                initial_heading: float | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Camera headings that rotate only when the target would leave the view cone.

    The heading starts on the target (view angle 0) unless ``initial_heading`` is given.
    At each later sample, if the target's bearing is within ``fov_half_angle`` of the
    current heading the camera keeps it; otherwise it turns by the least rotation that
    puts the target on the cone's edge (a hair inside, so the exact check holds).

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
    edge = fov_half_angle * (1 - 1e-9)
    h = float(bearing[0]) if initial_heading is None else float(initial_heading)
    if abs(wrap_angle(h - bearing[0])) > fov_half_angle:
        h = float(bearing[0])
    two_pi = 2 * math.pi
    for k in range(n):
        b = float(bearing[k])
        va = (h - b + math.pi) % two_pi - math.pi
        if va > fov_half_angle:
            h = b + edge
        elif va < -fov_half_angle:
            h = b - edge
        heading[k] = h
    heading = wrap_angle(heading)
    va = wrap_angle(heading - bearing)
    return heading, va
