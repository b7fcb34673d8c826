"""Relaxation: a proved camera trajectory's acceleration lowered inside certified discs.

Where the smoothed path of :mod:`camtrack.tracking.smoothing` fails an exact check (it cuts
a corner, a wall hides the guide), the stage falls back to the search's samples, whose
grid steps accelerate hard: in small rooms the 95th-percentile acceleration stayed at 0.5
to 3 v_max while the fully smoothed path has 0.1 to 0.6. This stage moves the samples
within :data:`REACH_S` of one accelerating more than ``a_max`` (nothing else), without
leaving the legal region, in passes of three steps (each pass from the last one's motion,
whose clearances are new; at most :data:`PASSES`, until no sample accelerates more than
``a_max`` or a pass no longer lowers the excess, :func:`excess`):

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
   allow and than :data:`MAX_MOVE` grid steps, but at least :data:`MIN_MOVE` grid steps
   (a trajectory that touches an obstacle has clearance 0 there: the search's optimum
   often runs along the edge of the legal region, and the disc alone would pin it; step 3
   is the proof either way); the first sample does not move.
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
   :data:`ROUNDS` times; then the motion stays ``q``, as it does when the pass does not
   lower the excess, :func:`relax_motion`). The discs are a heuristic for what passes, the exact checks are the
   proof: nothing this stage ships is unproved.
"""

from __future__ import annotations

import numpy as np

from camtrack.geometry import cone_triangles
from camtrack.kernels.relax import hinge_descent
from camtrack.params import Params
from camtrack.quality import accelerations
from camtrack.scene import Scene
from camtrack.tracking.smoothing import IntervalProver, SmoothMotion, clamped_to_ranges
from camtrack.validate.pieces import clear_distance

__all__ = ["ITERATIONS", "LIMIT", "MAX_MOVE", "MIN_MOVE", "PASSES", "REACH_S", "ROUNDS", "SAFETY", "clearance_radii",
           "excess", "near_hard_turns", "range_radii", "relax_motion", "relax_once", "smoothest_within"]

#: Projected-gradient steps of the minimisation.
ITERATIONS = 300
#: Fraction of the certified clearance a sample may use.
SAFETY = 0.9
#: Farthest a sample moves, in grid steps ``dp`` (the search's grid jitters by one).
MAX_MOVE = 2.0
#: Least radius a sample near a hard turn gets, in grid steps ``dp``, whatever its clearance
#: (0 where the proved motion touches an obstacle; the exact proof decides what passes).
#: Without it, the bookstore under the distance weight kept a 95th-percentile acceleration
#: of 0.45 v_max (its camera runs along shelf corners, clearance 0); with it 0.24.
MIN_MOVE = 0.1
#: Samples within this time (s) of a hard turn (acceleration above ``a_max``) may move.
REACH_S = 1.0
#: Accelerations up to this fraction of ``a_max`` are left as they are.
LIMIT = 0.8
#: Solves at most (each after fixing the ends of the intervals the last one failed on).
ROUNDS = 6
#: Most passes of clearances, minimisation and proof.
PASSES = 5


def clearance_radii(scene: Scene, target: np.ndarray, xy: np.ndarray, p: Params,
                    samples: np.ndarray | None = None, most: float = np.inf) -> np.ndarray:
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
    most : float
        The largest radius of interest: clearances are measured up to what it needs (the
        compiled distances of :func:`camtrack.validate.pieces.clear_distance`), so a radius
        may come out at ``most`` where it is larger.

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
    grow = 1.0 + (p.must_see_width / 2) / p.l_min if p.l_min > 0 else np.inf
    # no clearance beyond what ``most`` needs, nor beyond the workspace, is measured
    reach = float(min(most * grow / SAFETY, 2.0 * np.hypot(scene.width, scene.height) + 1.0))
    if scene.motion_obstacles and len(ks):
        segs = np.stack([xy[ks], xy[ks + 1]], axis=1)
        c = np.minimum(c, clear_distance(scene, "motion", segs, reach + p.camera_radius) - p.camera_radius)
    if scene.view_obstacles and len(ks):
        tri = cone_triangles(xy, target[:, :2], p.must_see_width)
        c = np.minimum(c, clear_distance(scene, "view", np.concatenate([tri[ks], tri[ks + 1]], axis=1), reach))
    clear[ks] = c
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
    out = q.copy()
    if len(q) < 3:
        return out
    # Two consecutive fixed samples (r = 0) split the energy: every term holds samples of one
    # side only. Each run of movable samples is solved apart with the two fixed samples on
    # each side (the same arithmetic as one solve over all samples, on a fraction of them).
    for a, b in _movable_runs(r):
        lo, hi = max(0, a - 2), min(len(q), b + 2)
        out[lo:hi] = hinge_descent(q[lo:hi].copy(), r[lo:hi].copy(), float(limit), int(iterations))
    return out


def _movable_runs(r: np.ndarray) -> list[tuple[int, int]]:
    """The runs ``[a, b)`` of samples with ``r > 0`` (N,) that are not split by two
    consecutive samples with ``r == 0``."""
    idx = np.nonzero(r > 0)[0]
    if len(idx) == 0:
        return []
    cut = np.nonzero(np.diff(idx) > 2)[0]  # a gap of two or more fixed samples
    starts = np.concatenate([idx[:1], idx[cut + 1]])
    ends = np.concatenate([idx[cut], idx[-1:]]) + 1
    return list(zip(starts.tolist(), ends.tolist()))


def relax_motion(scene: Scene, t: np.ndarray, target: np.ndarray, sm: SmoothMotion, p: Params) -> SmoothMotion:
    """:func:`relax_once` repeated (each pass from the last one's motion, whose clearances are
    new) while some sample accelerates more than ``a_max``, at most :data:`PASSES` times; a
    pass that does not lower the :func:`excess` is dropped and ends the stage."""
    cost = excess(sm.xy, p)
    for _ in range(PASSES):
        if cost <= 0.0:
            break
        out = relax_once(scene, t, target, sm, p)
        if out is sm:
            break
        cost_out = excess(out.xy, p)
        if not cost_out < cost:
            break
        sm, cost = out, cost_out
    return sm


def excess(xy: np.ndarray, p: Params) -> float:
    """The accelerations' excess over ``a_max``, squared and summed (units^2/s^4): 0 when
    every sample of ``xy`` (N, 2) keeps within the bound."""
    acc = accelerations(xy, p.time_step)
    return float(np.sum(np.maximum(acc - p.acceleration_bound, 0.0) ** 2))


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
    room = range_radii(sm.phi, sm.l, p)
    clear = clearance_radii(scene, target, q, p, near, most=MAX_MOVE * p.step)
    r = np.minimum(np.maximum(clear, np.where(near, MIN_MOVE * p.step, 0.0)), room)
    r[0] = 0.0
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
