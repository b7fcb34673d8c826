"""The guide's timing at constant speed (the paper's): evenly spaced samples along the route,
every vertex one of them; and the headings of any samples (see :mod:`camtrack.guide.plan`,
"Time" and "Heading"; the walk within ``guide_accel`` is :mod:`camtrack.guide.walk`)."""

from __future__ import annotations

import math

import numpy as np

from camtrack.errors import GuideError
from camtrack.params import Params

__all__ = ["headings", "sample_polyline", "wrap_heading"]


def sample_polyline(poly: np.ndarray, vidx: np.ndarray, step: float,
                    max_steps: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Samples along the polyline, every vertex one of them.

    Segment ``j`` of length ``L_j`` gets ``n_j = ceil(L_j / step)`` steps of equal length
    ``L_j / n_j <= step`` (none when ``L_j = 0``), so the guide never walks faster than
    ``step`` per sample and, moving linearly between consecutive samples, stays on the
    polyline.

    Parameters
    ----------
    poly : ndarray, shape (m, 2)
    vidx : ndarray of int, shape (k,)
        The vertex of each waypoint.
    step : float
        ``guide_speed * dt``.
    max_steps : int
        Most samples allowed.

    Returns
    -------
    s : ndarray, shape (N,)
        Arc length of every sample (exactly the cumulative length at a vertex).
    xy : ndarray, shape (N, 2)
        The samples; a vertex's sample is the vertex itself.
    widx : ndarray of int, shape (k,)
        The sample of each waypoint.

    Raises
    ------
    GuideError
        ``params.max_steps`` when more than ``max_steps`` samples are needed.
    """
    raw = np.hypot(*np.diff(poly, axis=0).T)
    cum = np.concatenate([[0.0], np.cumsum(raw)])
    seg = np.diff(cum)
    # n_j = ceil(L_j / step) without adding a step for round-off when L_j is a multiple
    n = np.ceil(seg / step * (1.0 - 1e-12)).astype(np.int64)
    n[seg <= 0] = 0
    n[(seg <= 0) & (raw > 0)] = 1  # shorter than the round-off of cum: one step, both vertices kept
    total = 1 + int(n.sum())
    if total > max_steps:
        raise GuideError(
            "params.max_steps",
            f"the tour is {cum[-1]:.6g} long and needs {total} samples at guide_speed * dt = {step:g} "
            f"per step, more than max_steps = {max_steps}",
        )
    seg_of = np.repeat(np.arange(len(seg)), n)
    first = np.concatenate([[0], np.cumsum(n)])  # sample index of every vertex
    frac = (np.arange(total - 1) - first[seg_of]) / np.maximum(n[seg_of], 1)
    s = np.concatenate([cum[seg_of] + frac * seg[seg_of], [cum[-1]]])
    xy = np.stack([np.interp(s, cum, poly[:, 0]), np.interp(s, cum, poly[:, 1])], axis=1)
    # a vertex's sample is the vertex itself: interp returns it too, except after a segment
    # shorter than the round-off of the cumulative length (two vertices with one s)
    xy[first] = poly
    return s, xy, first[np.asarray(vidx)]


def headings(
    poly: np.ndarray, s: np.ndarray, params: Params, dt: float, initial: float | None = None,
    *, by_speed: bool = False,
) -> np.ndarray:
    """Heading per sample (N,): fixed, or the walked segment's direction, rate limited.

    ``initial`` (radians), when given, is the heading of sample 0; the rate limit then
    applies from sample 1 on. With ``by_speed`` the limit scales with the step's speed
    (``max_turn_rate_deg * dt * (s[i] - s[i-1]) / (guide_speed * dt)``): a walking guide turns
    as it goes, never on the spot.
    """
    n = len(s)
    if params.guide_heading_deg is not None:
        return np.full(n, wrap_heading(math.radians(params.guide_heading_deg)))
    d = np.diff(poly, axis=0)
    seg = np.hypot(d[:, 0], d[:, 1])
    good = np.nonzero(seg > 0)[0]
    if len(good) == 0:
        return np.full(n, wrap_heading(0.0 if initial is None else initial))
    ang = np.arctan2(d[good, 1], d[good, 0])
    cum_good = np.concatenate([[0.0], np.cumsum(seg)])[good]  # start arc of each real segment
    # the segment being walked at s: the last real segment starting at or before s
    k = np.clip(np.searchsorted(cum_good, s, side="right") - 1, 0, len(good) - 1)
    want = ang[k].tolist()
    lim = math.radians(params.max_turn_rate_deg) * dt
    limits = [lim] * n
    if by_speed:
        walked = np.minimum(np.diff(s, prepend=s[0]) / (float(params.guide_speed) * dt), 1.0)
        limits = (lim * walked).tolist()
    out = [0.0] * n
    th = want[0] if initial is None else float(initial)
    out[0] = th
    two_pi = 2.0 * math.pi
    for i in range(0 if initial is None else 1, n):
        lim = limits[i]
        diff = (want[i] - th + math.pi) % two_pi - math.pi
        if diff > lim:
            diff = lim
        elif diff < -lim:
            diff = -lim
        th += diff
        out[i] = th
    return wrap_heading(np.asarray(out))


def wrap_heading(a: float | np.ndarray) -> np.ndarray:
    """Angles (any shape) wrapped to ``[-pi, pi)``."""
    return (np.asarray(a) + math.pi) % (2.0 * math.pi) - math.pi
