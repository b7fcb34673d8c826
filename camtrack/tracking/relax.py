"""Relaxation: a proved camera trajectory's acceleration lowered inside certified discs.

Where the smoothed path of :mod:`camtrack.tracking.smoothing` fails an exact check (it cuts
a corner, a wall hides the guide), the stage falls back to the search's samples, whose
grid steps accelerate hard: in small rooms the 95th-percentile acceleration stayed at 0.5
to 3 v_max while the fully smoothed path has 0.1 to 0.6. This stage moves the samples
within :data:`REACH_S` of one accelerating more than ``a_max`` (nothing else), without
leaving the legal region, in passes of three steps (each pass from the last one's motion,
whose clearances are new; at most :data:`PASSES`, until the 95th percentile is within
``a_max``):

1. **Clearances.** For every interval ``(k, k + 1)`` of the proved trajectory ``q``: the
   distance ``c_k`` from the convex hull of its two visibility cones to the view-blocking
   obstacles, and from its camera segment to the motion-blocking ones less the camera
   radius. A camera moved by at most ``delta`` at both ends of the interval stays within
   ``delta`` of the proved camera at every instant (linear interpolation), so its disc
   keeps clear when ``delta < c_k``; its cone's apex moves by ``delta`` and the ends of the
   base (half-width ``h``, about ``l_min`` away or more) by about ``delta * h / l_min``,
   so the cone stays about inside the hull's ``delta * (1 + h / l_min)``-neighbourhood.
   Sample ``k`` may move within the disc of radius ``r_k = SAFETY * min(c_(k-1), c_k) /
   (1 + h / l_min)`` around ``q_k``, no farther than the distance and direction ranges
   allow and than :data:`MAX_MOVE` grid steps; the first sample does not move.
2. **Minimise.** ``sum_k max(0, |p_(k-1) - 2 p_k + p_(k+1)| - A)^2`` (the accelerations'
   excess over ``A = LIMIT * a_max * dt^2``, squared) over ``|p_k - q_k| <= r_k``, from
   ``q``, by projected gradient descent with Nesterov's momentum (:data:`ITERATIONS` steps
   of ``1 / 16``, the inverse of the largest eigenvalue of the second-difference energy;
   compiled, :func:`camtrack.kernels.relax.hinge_descent`): a convex problem; only the
   excess moves samples, so the view costs change little where the motion was already
   within ``a_max``.
3. **Prove.** The result is put back into the distance and direction ranges and every
   moved interval is checked exactly (the smoothing's own checks, at every instant); the
   ends of the intervals that fail get radius 0 and step 2 runs again (at most
   :data:`ROUNDS` times; then, or if the 95th-percentile acceleration did not drop, the
   motion stays ``q``). The discs are a heuristic for what passes, the exact checks are the
   proof: nothing this stage ships is unproved.
"""

from __future__ import annotations

import numpy as np
import shapely

from camtrack.geometry import cone_triangles
from camtrack.kernels.relax import hinge_descent
from camtrack.params import Params
from camtrack.quality import accelerations
from camtrack.scene import Scene
from camtrack.tracking.smoothing import IntervalProver, SmoothMotion, clamped_to_ranges

__all__ = ["ITERATIONS", "LIMIT", "MAX_MOVE", "PASSES", "REACH_S", "ROUNDS", "SAFETY", "clearance_radii",
           "near_hard_turns", "range_radii", "relax_motion", "relax_once", "smoothest_within"]

#: Projected-gradient steps of the minimisation.
ITERATIONS = 300
#: Fraction of the certified clearance a sample may use.
SAFETY = 0.9
#: Farthest a sample moves, in grid steps ``dp`` (the search's grid jitters by one).
MAX_MOVE = 2.0
#: Samples within this time (s) of a hard turn (acceleration above ``a_max``) may move.
REACH_S = 1.0
#: Accelerations up to this fraction of ``a_max`` are left as they are.
LIMIT = 0.8
#: Solves at most (each after fixing the ends of the intervals the last one failed on).
ROUNDS = 6
#: Most passes of clearances, minimisation and proof.
PASSES = 5


def clearance_radii(scene: Scene, target: np.ndarray, xy: np.ndarray, p: Params,
                    samples: np.ndarray | None = None) -> np.ndarray:
    """How far each sample of a legal trajectory may move, keeping clear (step 1).

    Parameters
    ----------
    scene : Scene
    target : ndarray, shape (N, 3)
        Guide x, y, theta.
    xy : ndarray, shape (N, 2)
        Camera positions, legal at every instant.
    p : Params
    samples : ndarray of bool, shape (N,), optional
        The samples to compute (default all); the others get 0.

    Returns
    -------
    ndarray, shape (N,)
        ``r_k >= 0``; 0 for the first sample.
    """
    n = len(xy)
    if n < 2:
        return np.zeros(n)
    want = np.ones(n, dtype=bool) if samples is None else np.asarray(samples, dtype=bool)
    ks = np.nonzero(want[:-1] | want[1:])[0]  # the intervals those samples end
    clear = np.zeros(n - 1)
    c = np.full(len(ks), np.inf)
    if scene.motion_obstacles and len(ks):
        segs = shapely.linestrings(np.stack([xy[ks], xy[ks + 1]], axis=1))
        c = np.minimum(c, shapely.distance(segs, scene.motion_geometry) - p.camera_radius)
    if scene.view_obstacles and len(ks):
        tri = cone_triangles(xy, target[:, :2], p.must_see_width)
        hulls = shapely.convex_hull(shapely.multipoints(np.concatenate([tri[ks], tri[ks + 1]], axis=1)))
        c = np.minimum(c, shapely.distance(hulls, scene.view_geometry))
    clear[ks] = c
    grow = 1.0 + (p.must_see_width / 2) / p.l_min if p.l_min > 0 else np.inf
    clear = np.clip(clear, 0.0, 1e300)  # finite where nothing blocks, so that r / grow is never inf / inf
    r = np.empty(n)
    r[0] = 0.0
    r[1:-1] = np.minimum(clear[:-1], clear[1:])
    r[-1] = clear[-1]
    return np.where(want, SAFETY * r / grow, 0.0)


def near_hard_turns(xy: np.ndarray, p: Params) -> np.ndarray:
    """Samples (N,) within :data:`REACH_S` of one that accelerates more than ``a_max``:
    the only ones this stage moves (elsewhere the plan keeps its samples and its cost)."""
    n = len(xy)
    hard = np.zeros(n, dtype=bool)
    hard[1:-1] = accelerations(xy, p.time_step) > p.acceleration_bound
    reach = max(1, int(round(REACH_S / p.time_step)))
    return np.convolve(hard.astype(np.int64), np.ones(2 * reach + 1, dtype=np.int64))[reach:reach + n] > 0


def range_radii(phi: np.ndarray, l: np.ndarray, p: Params) -> np.ndarray:
    """How far each camera at (phi, l) (N,) may move and stay inside the distance and
    direction ranges, and within :data:`MAX_MOVE` grid steps of where it is.

    A disc of radius ``r`` around a camera at distance ``l`` holds cameras at distances
    ``l +- r`` and directions within ``asin(r / l)`` of ``phi``.
    """
    room_l = np.minimum(l - p.l_min, p.l_max - l)
    room_phi = np.clip(p.phi_half_range - np.abs(phi - p.phi0), 0.0, np.pi / 2)
    r = np.minimum(room_l, l * np.sin(room_phi))
    return np.clip(np.minimum(r, MAX_MOVE * p.step), 0.0, None)


def smoothest_within(q: np.ndarray, r: np.ndarray, limit: float = 0.0, iterations: int = ITERATIONS) -> np.ndarray:
    """Positions ``p`` (N, 2) with ``|p_k - q_k| <= r_k`` whose second differences exceed
    ``limit`` the least: the minimum of ``sum_k max(0, |p_(k-1) - 2 p_k + p_(k+1)| - limit)^2``
    (step 2; with ``limit = 0`` the least squared second differences), reached from ``q``,
    so samples whose neighbourhood is within the limit stay where they are.

    Parameters
    ----------
    q : ndarray, shape (N, 2)
    r : ndarray, shape (N,)
        Radii, >= 0.
    limit : float
        Second differences up to this length cost nothing (``a_max * dt^2``).
    iterations : int

    Examples
    --------
    >>> q = np.array([[0.0, 0.0], [1.0, 0.3], [2.0, 0.0], [3.0, 0.3], [4.0, 0.0]])
    >>> p = smoothest_within(q, np.array([0.0, 0.2, 0.2, 0.2, 0.2]))
    >>> bool(np.all(np.hypot(*(p - q).T) <= np.array([0.0, 0.2, 0.2, 0.2, 0.2]) + 1e-12))
    True
    >>> bool(np.abs(np.diff(p[:, 1], 2)).max() < np.abs(np.diff(q[:, 1], 2)).max())
    True
    """
    q = np.ascontiguousarray(q, dtype=float)
    r = np.ascontiguousarray(r, dtype=float)
    if len(q) < 3:
        return q.copy()
    return hinge_descent(q, r, float(limit), int(iterations))


def relax_motion(scene: Scene, t: np.ndarray, target: np.ndarray, sm: SmoothMotion, p: Params) -> SmoothMotion:
    """:func:`relax_once` repeated (each pass from the last one's motion, whose clearances are
    new) until the 95th-percentile acceleration is within ``a_max``, a pass changes
    nothing or does not lower it (then that pass is dropped), or :data:`PASSES` passes ran."""
    p95 = _p95(sm.xy, p)
    for _ in range(PASSES):
        if p95 <= p.acceleration_bound:
            break
        out = relax_once(scene, t, target, sm, p)
        if out is sm:
            break
        p95_out = _p95(out.xy, p)
        if p95_out > p95:  # the pass did not lower it: keep what there was
            break
        sm, p95 = out, p95_out
    return sm


def _p95(xy: np.ndarray, p: Params) -> float:
    acc = accelerations(xy, p.time_step)
    return float(np.percentile(acc, 95)) if len(acc) else 0.0


def relax_once(scene: Scene, t: np.ndarray, target: np.ndarray, sm: SmoothMotion, p: Params) -> SmoothMotion:
    """The smoothed motion ``sm`` with its acceleration lowered where a certified move allows
    (steps 1-3), legal at every instant.

    Parameters
    ----------
    scene : Scene
    t : ndarray, shape (N,)
    target : ndarray, shape (N, 3)
    sm : SmoothMotion
        Legal at every instant (what :func:`camtrack.tracking.smoothing.smooth_motion` returns).
    p : Params

    Returns
    -------
    SmoothMotion
        Its ``weight`` is ``sm``'s, and at least a hair above 0 where a sample moved.
    """
    q = sm.xy
    n = len(q)
    if n < 3:
        return sm
    near = near_hard_turns(q, p)
    if not near.any():
        return sm
    r = np.minimum(clearance_radii(scene, target, q, p, near), range_radii(sm.phi, sm.l, p))
    if not np.any(r > 0):
        return sm
    limit = LIMIT * p.acceleration_bound * p.time_step ** 2
    prover = IntervalProver(scene, t, target, p, seen=q)
    everywhere = np.ones(n, dtype=bool)
    for _ in range(ROUNDS):
        cand = smoothest_within(q, r, limit)
        moved = np.hypot(*(cand - q).T) > 1e-12
        if not moved.any():
            return sm
        xy, phi, l = q.copy(), sm.phi.copy(), sm.l.copy()
        xy[moved], phi[moved], l[moved] = clamped_to_ranges(cand[moved], target[moved], sm.phi[moved], p)
        bad = prover.failures(xy, phi, l, everywhere)
        if len(bad) == 0:
            break
        r[bad] = 0.0  # the failing intervals' ends stay where they were, and the rest is solved again
        r[bad + 1] = 0.0
    else:
        return sm
    weight = np.where(moved, np.maximum(sm.weight, 1e-9), sm.weight)
    return SmoothMotion(xy, phi, l, weight, sm.sigma_s, sm.passes)
