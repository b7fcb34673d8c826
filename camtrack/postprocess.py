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

from camtrack.cost import CostModel
from camtrack.geometry import wrap_angle
from camtrack.space import TrackingSpace
from camtrack.validity import MotionChecker, Reason, ValidityChecker

__all__ = ["smooth_path", "view_angles"]


def smooth_path(
    space: TrackingSpace,
    checker: ValidityChecker,
    motion: MotionChecker,
    cost: CostModel,
    phi: np.ndarray,
    l: np.ndarray,
    *,
    max_window: int = 64,
) -> tuple[np.ndarray, np.ndarray, int]:
    """Shortcut the path with straight (t, phi, l) segments that lower the cost.

    From each anchor ``a`` the segment to ``b = a + 2, a + 4, a + 8, ...`` (up to
    ``max_window``) is tried while it stays legal and cheaper; the longest success
    replaces samples ``a+1 .. b-1`` and the anchor moves to ``b``. Endpoints never move,
    so the cost outside the segment is unchanged and the total never rises.

    Parameters
    ----------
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
    ks = np.arange(n)
    cam = space.camera_xy(ks, phi, l)
    fast = _FastTry(space, checker, motion, cost, max_window)
    replaced = 0
    a = 0
    while a < n - 2:
        best = None
        span = 2
        while span <= max_window and a + span < n:
            b = a + span
            got = fast.attempt(a, b, phi, l, cam)
            if got is None:  # a sample too close to a boundary for the kernels: exact path
                got = _attempt_exact(space, checker, motion, cost, a, b, phi, l, cam)
            if got is False:
                break
            best = (b, *got)
            span *= 2
        if best is None:
            a += 1
            continue
        b, nphi, nl, ncam = best
        phi[a + 1 : b] = nphi
        l[a + 1 : b] = nl
        cam[a + 1 : b] = ncam
        replaced += 1
        a = b
    return phi, l, replaced


class _FastTry:
    """Smoothing attempts decided by :func:`camtrack.kernels.segment_try`."""

    def __init__(self, space, checker, motion, cost, max_window):
        from camtrack.geometry import EPS
        from camtrack.kernels import segment_try

        self._try = segment_try
        p = space.params
        m, v, bounds = checker.kernel_args()
        w = cost.weights
        self._head = (space.trajectory.xy, space.trajectory.theta, p.phi0, p.phi_half_range, p.l_min, p.l_max,
                      bounds, p.camera_radius + EPS, p.must_see_width,
                      m.edges, m.start, m.items, m.inside, m.origin[0], m.origin[1], m.cell, m.shape[0], m.shape[1],
                      v.edges, v.bbox, np.arange(len(v.edges), dtype=np.int64), v.start, v.items, v.inside,
                      v.origin[0], v.origin[1], v.cell, v.shape[0], v.shape[1],
                      motion.limit, w.direction, w.distance, w.movement, cost.f2_scale, cost.f3_scale,
                      cost.f4_scale, p.l0)
        self._out = tuple(np.empty(max_window) for _ in range(4))
        self.checker = checker

    def attempt(self, a, b, phi, l, cam):
        """(phi, l, cam) of the new samples, False when the step is refused, None when undecided."""
        status = self._try(a, b, phi, l, cam[:, 0], cam[:, 1], *self._head, *self._out)
        self.checker.evaluated += b - a - 1
        if status == 2:
            return None
        if status == 1:
            return False
        m = b - a - 1
        op, ol, ox, oy = (arr[:m].copy() for arr in self._out)
        return op, ol, np.column_stack([ox, oy])


def _attempt_exact(space, checker, motion, cost, a, b, phi, l, cam):
    """The same attempt as :func:`camtrack.kernels.segment_try`, through shapely."""
    inner = np.arange(a + 1, b)
    frac = (inner - a) / (b - a)
    nphi = phi[a] + frac * (phi[b] - phi[a])
    nl = l[a] + frac * (l[b] - l[a])
    if np.any(checker.compute(inner, nphi, nl) != Reason.LEGAL):
        return False
    ncam = space.camera_xy(inner, nphi, nl)
    chain = np.vstack([cam[a : a + 1], ncam, cam[b : b + 1]])
    ndisp = motion.displacement(chain[:-1], chain[1:])
    if not np.all(motion.ok(ndisp)):
        return False
    odisp = motion.displacement(cam[a:b], cam[a + 1 : b + 1])
    old = float(np.sum(cost.step_cost(phi[a + 1 : b + 1], l[a + 1 : b + 1], odisp)))
    new = float(np.sum(cost.step_cost(np.append(nphi, phi[b]), np.append(nl, l[b]), ndisp)))
    if not new < old - 1e-12 * max(1.0, abs(old)):
        return False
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
