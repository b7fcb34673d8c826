"""Smooth camera position: the search's grid path made into a trajectory worth watching.

The search moves the camera on a grid of (phi, l) around the guide: stair steps along
walls, small loops near waypoints, velocity reversals. :func:`smooth_motion` replaces it
with a smooth trajectory of bounded acceleration that is legal at every instant:

1. **Filter.** The camera's world positions are filtered with a Gaussian of width
   ``sigma`` (s), the smallest of :data:`SIGMAS_S` whose fully smoothed path keeps the
   95th-percentile acceleration within ``a_max / 2`` (the one with the lowest when none
   does). Each filtered position is
   put back into the allowed ranges: ``l`` clamped into ``[l_min, l_max]`` and ``phi``
   into ``phi0 +- phi_range / 2`` (each a hair inside, :data:`RANGE_MARGIN`), and the
   kinks this leaves are filtered and clamped again (:func:`smoothed`).
2. **Blend.** Each level of :data:`LEVELS` stands for a path: level 0 the search's, level
   1 the Gaussian of width ``sigma``, the levels between Gaussians of ``0.75 sigma``,
   ``0.5 sigma``, ``0.25 sigma`` (near obstacles a narrower filter still removes the stair
   steps where a wide one would cut a corner). Sample ``k`` at weight ``w_k`` lies between
   the two paths of the levels ``w_k`` falls between, linearly. Every sample has a cap,
   one of the levels, and ``w`` is the caps eroded and then filtered with a Gaussian of the
   same reach (so ``w <= cap`` everywhere and the blend changes gently). The first sample
   keeps cap 0: the search's start stays where it is.
3. **Prove.** The candidate is checked exactly, at every instant of every interval with a
   moved end (:func:`camera_interval_failures`: the checks of
   :func:`camtrack.validate.interval_violations` that concern the camera, with the
   heading on the guide; an interval is re-checked only when one of its ends moved). An
   interval that fails and has a moved end lowers the caps of its samples and of their
   neighbours within half the width of its level's filter by one level; this repeats (at
   most :data:`PASSES` times). Whatever still fails after that falls back to the search's own
   samples there (``w = 0`` at both ends), checked again until no moved interval fails.

So nothing this stage changes is ever illegal: an interval it ships is either proved or
exactly the search's. The headings are the framing's (:mod:`camtrack.tracking.framing`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields

import numpy as np

from camtrack.geometry import camera_positions, wrap_angle
from camtrack.params import Params
from camtrack.quality import accelerations
from camtrack.scene import Scene
from camtrack.tracking.memo import SharedLRU
from camtrack.validate.cone import cone_interval_violations
from camtrack.validate.motion import Motion, capsule_violations, range_interval_violations, speed_interval_violations

__all__ = ["INTERVALS", "LEVELS", "MAX_INTERVALS", "PASSES", "RANGE_MARGIN", "SIGMAS_S", "IntervalProver", "SmoothMotion",
           "camera_interval_failures", "clamped_to_ranges", "forget_interval_verdicts", "gaussian", "relative",
           "smooth_motion"]

#: Widths (s) of the Gaussian tried, smallest first.
SIGMAS_S = (1.0, 1.5, 2.0, 3.0, 4.0)
#: Blend levels a sample's cap takes (0: the search's sample, 1: fully smoothed).
LEVELS = (0.0, 0.25, 0.5, 0.75, 1.0)
#: Rounds of lowering caps around failing intervals before the fallback.
PASSES = 6
#: Clamped distances and directions stay this fraction of their range inside it.
RANGE_MARGIN = 1e-3
#: Rounds of filtering again (half the width) and clamping again after the first clamp.
RECLAMP = 2
#: Reach (s) of the blend weights' erosion and filter.
BLEND_S = 1.0


@dataclass(frozen=True)
class SmoothMotion:
    """The smoothed camera positions and what the stage did.

    Attributes
    ----------
    xy : ndarray, shape (N, 2)
        Camera positions.
    phi, l : ndarray, shape (N,)
        Their tracking directions (on the branch of the search's) and view distances.
    weight : ndarray, shape (N,)
        The blend weight per sample (0: the search's sample, unchanged).
    sigma_s : float
        The Gaussian's width used (s); 0 when nothing was smoothed.
    passes : int
        Rounds of the prove step, fallback rounds included.
    """

    xy: np.ndarray
    phi: np.ndarray
    l: np.ndarray
    weight: np.ndarray
    sigma_s: float
    passes: int

    @property
    def smoothed_samples(self) -> int:
        """Samples moved from the search's."""
        return int(np.count_nonzero(self.weight > 0))


def gaussian(x: np.ndarray, sigma: float, radius: int | None = None) -> np.ndarray:
    """``x`` (N, ...) filtered along axis 0 by a Gaussian of ``sigma`` samples, truncated at
    ``radius`` samples (default ``ceil(3 sigma)``), the ends extended by their values."""
    x = np.asarray(x, dtype=float)
    if sigma <= 0 or len(x) < 2:
        return x.copy()
    r = int(math.ceil(3 * sigma)) if radius is None else int(radius)
    g = np.exp(-0.5 * (np.arange(-r, r + 1) / sigma) ** 2)
    g /= g.sum()
    pad = np.concatenate([np.repeat(x[:1], r, axis=0), x, np.repeat(x[-1:], r, axis=0)])
    if x.ndim == 1:
        return np.convolve(pad, g, mode="valid")
    return np.column_stack([np.convolve(pad[:, j], g, mode="valid") for j in range(x.shape[1])])


def relative(xy: np.ndarray, target: np.ndarray, phi_branch: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(phi, l) of camera positions ``xy`` around the guide ``target`` (x, y, theta), phi on
    the branch of ``phi_branch`` (the inverse of :func:`camtrack.geometry.camera_positions`)."""
    d = xy - target[:, :2]
    geom = wrap_angle(np.arctan2(d[:, 1], d[:, 0]) - target[:, 2] - np.pi)
    return phi_branch + wrap_angle(geom - phi_branch), np.hypot(d[:, 0], d[:, 1])


def clamped_to_ranges(xy: np.ndarray, target: np.ndarray, phi_branch: np.ndarray, p: Params
                      ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``xy`` put back into the distance and direction ranges: (xy, phi, l)."""
    phi, l = relative(xy, target, phi_branch)
    dl = RANGE_MARGIN * (p.l_max - p.l_min)
    dphi = RANGE_MARGIN * p.phi_half_range
    phi = np.clip(phi, p.phi0 - p.phi_half_range + dphi, p.phi0 + p.phi_half_range - dphi)
    l = np.clip(l, p.l_min + dl, p.l_max - dl)
    return camera_positions(target[:, :2], target[:, 2], phi, l), phi, l


def smoothed(raw: np.ndarray, target: np.ndarray, phi_raw: np.ndarray, p: Params, sigma_s: float) -> np.ndarray:
    """``raw`` (N, 2) filtered by a Gaussian of ``sigma_s`` seconds and put back into the
    ranges; then :data:`RECLAMP` times filtered by half that width and put back again, so the
    kinks the clamp leaves (where the guide turns sharply) are smoothed too."""
    xy = clamped_to_ranges(gaussian(raw, sigma_s / p.time_step), target, phi_raw, p)[0]
    for _ in range(RECLAMP):
        xy = clamped_to_ranges(gaussian(xy, 0.5 * sigma_s / p.time_step), target, phi_raw, p)[0]
    return xy


def _weights(cap: np.ndarray, reach: int) -> np.ndarray:
    """Blend weights at most ``cap`` everywhere: the caps eroded over ``reach`` samples, then
    filtered with a Gaussian truncated at the same reach."""
    if reach <= 0:
        return cap.copy()
    n = len(cap)
    pad = np.concatenate([np.full(reach, cap[0]), cap, np.full(reach, cap[-1])])
    win = np.lib.stride_tricks.sliding_window_view(pad, 2 * reach + 1)
    eroded = win.min(axis=1)[:n]
    w = gaussian(eroded, reach / 2.0, radius=reach)
    return np.minimum(np.clip(w, 0.0, 1.0), cap)


def _candidate(paths: np.ndarray, w: np.ndarray, target: np.ndarray, phi_raw: np.ndarray, l_raw: np.ndarray,
               p: Params) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(xy, phi, l) at blend weights ``w``: between the two paths of ``paths`` (L, N, 2) the
    weight falls between, clamped where it moved; the search's samples where ``w == 0``."""
    raw = paths[0]
    xy, phi, l = raw.copy(), phi_raw.copy(), l_raw.copy()
    moved = w > 0
    if moved.any():
        pos = w[moved] * (len(paths) - 1)
        j = np.minimum(np.floor(pos).astype(np.int64), len(paths) - 2)
        frac = (pos - j)[:, None]
        idx = np.nonzero(moved)[0]
        blend = paths[j, idx] + frac * (paths[j + 1, idx] - paths[j, idx])
        xy[moved], phi[moved], l[moved] = clamped_to_ranges(blend, target[moved], phi_raw[moved], p)
    return xy, phi, l


#: Interval verdicts of :func:`camera_interval_failures` kept for later plans, for at most 4
#: scenes and limits: the page's live tuning replans one tour with new weights, and most
#: of the motion's intervals come out the same to the bit (77 % of the checks of 60 slider
#: plans of paper-fig4 were repeats). A verdict is a fact of the interval's end data.
INTERVALS: SharedLRU[dict[bytes, bool]] = SharedLRU(4)
#: Most verdicts kept per scene and limits, about 13 MB (then they are dropped and gathered
#: again): some 50 slider plans of paper-fig4.
MAX_INTERVALS = 50_000


def forget_interval_verdicts() -> None:
    """Drop every kept interval verdict (benchmarks measure a plan's whole work with it)."""
    INTERVALS.clear()


def _interval_store(scene: Scene, p: Params) -> dict[bytes, bool]:
    """The kept verdicts of the checks :func:`camera_interval_failures` makes, by scene and
    the limits they read."""
    key = (scene.sha256, p.l_min, p.l_max, p.phi0, p.phi_half_range, p.fov_half_angle, p.v_max, p.camera_radius,
           p.must_see_width)
    store = INTERVALS.get(key, dict)
    if len(store) > MAX_INTERVALS:
        store.clear()
    return store


def camera_interval_failures(scene: Scene, t: np.ndarray, target: np.ndarray, camera: np.ndarray, p: Params,
                             intervals: np.ndarray | None = None) -> np.ndarray:
    """Intervals (sorted indices) where the camera's motion fails an exact check at some
    instant: what :func:`camtrack.validate.interval_violations` checks but the guide's own
    swept disc (the guide's path is not the camera's to change).

    Only ``intervals`` (indices, default all) are checked; the cheap checks (ranges, speed,
    the swept disc) run first and the visibility cone only on the intervals they pass. An
    interval whose end data (times, guide poses, camera rows) were checked before, in this
    plan or an earlier one of the scene with the same limits, gets that verdict again
    (:data:`INTERVALS`)."""
    if len(t) < 2:
        return np.zeros(0, dtype=np.int64)
    k = np.arange(len(t) - 1) if intervals is None else np.asarray(intervals, dtype=np.int64)
    if len(k) == 0:
        return k
    store = _interval_store(scene, p)
    rows = np.ascontiguousarray(np.column_stack([t[k], t[k + 1], target[k], target[k + 1], camera[k], camera[k + 1]]),
                                dtype=float)
    keys = [r.tobytes() for r in rows]
    known = [store.get(q) for q in keys]
    ask = np.array([i for i, v in enumerate(known) if v is None], dtype=np.int64)
    failed = np.array([bool(v) for v in known])
    if len(ask):
        bad = _failures(scene, Motion.from_arrays(t, target, camera), k[ask], p)
        failed[ask] = bad
        store.update(zip([keys[i] for i in ask.tolist()], bad.tolist()))
    return k[failed]


def _failures(scene: Scene, full: Motion, k: np.ndarray, p: Params) -> np.ndarray:
    """Which of the intervals ``k`` of ``full`` fail a check of :func:`camera_interval_failures`
    (bool, one per interval)."""
    mo = _subset(full, k)
    out: list = []
    range_interval_violations(mo, p, out)
    speed_interval_violations(mo, p, out)
    capsule_violations(scene, mo, "camera", p.camera_radius, out, quick=True)
    failed = np.zeros(mo.m, dtype=bool)
    failed[[v.interval for v in out if v.interval is not None]] = True
    rest = np.nonzero(~failed)[0]
    if len(rest):
        cone: list = []
        cone_interval_violations(scene, _subset(mo, rest), p.must_see_width, cone, quick=True)
        failed[rest[[v.interval for v in cone if v.interval is not None]]] = True
    return failed


def _subset(mo: Motion, k: np.ndarray) -> Motion:
    """The intervals ``k`` of ``mo`` as a motion of their own (interval i is ``k[i]``)."""
    return Motion(*(getattr(mo, f.name)[k] for f in fields(Motion)))


class IntervalProver:
    """The prove step's checks, remembering each interval's answer for the end positions it
    was checked at, so a round re-checks only the intervals whose ends moved since."""

    def __init__(self, scene: Scene, t: np.ndarray, target: np.ndarray, p: Params, *,
                 seen: np.ndarray | None = None) -> None:
        self.scene, self.t, self.target, self.p = scene, t, target, p
        n = len(t)
        # positions whose intervals are known to pass (none: every interval is checked once)
        self.seen = np.full((n, 2), np.nan) if seen is None else np.array(seen, dtype=float)
        self.bad = np.zeros(max(n - 1, 0), dtype=bool)
        self.checked = 0

    def failures(self, xy: np.ndarray, phi: np.ndarray, l: np.ndarray, moved: np.ndarray) -> np.ndarray:
        """Intervals with a moved end that fail (the heading on the guide)."""
        changed = np.any(xy != self.seen, axis=1)
        k = np.nonzero((moved[:-1] | moved[1:]) & (changed[:-1] | changed[1:]))[0]
        if len(k):
            d = self.target[:, :2] - xy
            heading = np.arctan2(d[:, 1], d[:, 0])
            camera = np.column_stack([xy, heading, phi, l, np.zeros(len(xy))])
            self.bad[k] = False
            self.bad[camera_interval_failures(self.scene, self.t, self.target, camera, self.p, k)] = True
            self.checked += len(k)
            self.seen = xy.copy()
        return np.nonzero(self.bad & (moved[:-1] | moved[1:]))[0]


def _pick_sigma(raw: np.ndarray, target: np.ndarray, phi_raw: np.ndarray, p: Params, a_max: float) -> float:
    """The smallest width of :data:`SIGMAS_S` whose fully smoothed path (:func:`smoothed`)
    keeps the 95th-percentile acceleration within half of ``a_max`` (room for the partly
    blended samples); when none does, the one with the lowest (a wider filter is not always
    smoother: the clamps into the ranges bend it where the guide turns)."""
    dt = p.time_step
    best, best_p95 = SIGMAS_S[-1], math.inf
    for s in SIGMAS_S:
        acc = accelerations(smoothed(raw, target, phi_raw, p, s), dt)
        p95 = float(np.percentile(acc, 95)) if len(acc) else 0.0
        if p95 <= 0.5 * a_max:
            return s
        if p95 < best_p95:
            best, best_p95 = s, p95
    return best


def _paths(raw: np.ndarray, target: np.ndarray, phi_raw: np.ndarray, p: Params, sigma_s: float) -> np.ndarray:
    """The paths (L, N, 2) the levels stand for: the search's at level 0, then Gaussians of
    widths ``sigma_s * j / (L - 1)`` at level ``j`` (clamped): the full width at level 1."""
    out = [raw]
    top = len(LEVELS) - 1
    for j in range(1, top + 1):
        s = sigma_s * j / top
        out.append(smoothed(raw, target, phi_raw, p, s))
    return np.stack(out)


def smooth_motion(scene: Scene, t: np.ndarray, target: np.ndarray, phi: np.ndarray, l: np.ndarray,
                  params: Params) -> SmoothMotion:
    """Smooth the camera's motion around the guide, legal at every instant it changes.

    Parameters
    ----------
    scene : Scene
    t : ndarray, shape (N,)
        Sample times (s), ``params.time_step`` apart.
    target : ndarray, shape (N, 3)
        Guide x, y, theta.
    phi, l : ndarray, shape (N,)
        The search's path (radians, units).
    params : Params
        Limits and ``a_max`` (None: ``v_max / 4``).

    Returns
    -------
    SmoothMotion
    """
    phi = np.asarray(phi, dtype=float)
    l = np.asarray(l, dtype=float)
    n = len(phi)
    raw = camera_positions(target[:, :2], target[:, 2], phi, l)
    if n < 3:
        return SmoothMotion(raw, phi.copy(), l.copy(), np.zeros(n), 0.0, 0)
    dt = params.time_step
    sigma_s = _pick_sigma(raw, target, phi, params, params.acceleration_bound)
    paths = _paths(raw, target, phi, params, sigma_s)
    reach = max(1, int(round(BLEND_S / dt)))
    step = LEVELS[1] - LEVELS[0]
    prover = IntervalProver(scene, t, target, params)
    cap = np.ones(n)
    cap[0] = 0.0
    passes = 0
    for passes in range(1, PASSES + 1):
        w = _weights(cap, reach)
        xy, nphi, nl = _candidate(paths, w, target, phi, l, params)
        bad = prover.failures(xy, nphi, nl, w > 0)
        if len(bad) == 0:
            return SmoothMotion(xy, nphi, nl, w, sigma_s, passes)
        hit = np.zeros(n, dtype=bool)
        for k in bad.tolist():
            # the neighbours within half the width of the filter at this level: a narrower
            # filter moved fewer samples, so fewer are lowered with it
            spread = max(1, int(round(0.5 * sigma_s * max(cap[k], cap[k + 1]) / dt)))
            hit[max(0, k - spread): min(n, k + 2 + spread)] = True
        cap[hit] = np.maximum(cap[hit] - step, 0.0)
    # fallback: the search's samples at both ends of every interval still failing
    w = _weights(cap, reach)
    while True:
        passes += 1
        xy, nphi, nl = _candidate(paths, w, target, phi, l, params)
        bad = prover.failures(xy, nphi, nl, w > 0)
        if len(bad) == 0:
            return SmoothMotion(xy, nphi, nl, w, sigma_s if np.any(w > 0) else 0.0, passes)
        w[bad] = 0.0
        w[bad + 1] = 0.0
