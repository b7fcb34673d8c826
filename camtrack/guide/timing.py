"""The guide's timing: evenly spaced samples along the route, and headings (see
:mod:`camtrack.guide.plan`, "Time" and "Heading")."""

from __future__ import annotations

import math

import numpy as np

from camtrack.errors import GuideError
from camtrack.params import Params

__all__ = ["headings", "sample_polyline", "wrap_heading"]


def sample_polyline(poly: np.ndarray, vidx: np.ndarray, step: float, max_steps: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Arc-length samples: returns (s (N,), xy (N, 2), waypoint sample index (k,))."""
    seg = np.hypot(*np.diff(poly, axis=0).T)
    cum = np.concatenate([[0.0], np.cumsum(seg)])
    s_wp = cum[vidx]
    legs = np.diff(s_wp)
    # n_i = ceil(L_i / step) without adding a step for round-off when L_i is a multiple
    n = np.ceil(legs / step * (1.0 - 1e-12)).astype(np.int64)
    n[legs <= 0] = 0
    total = 1 + int(n.sum())
    if total > max_steps:
        raise GuideError(
            "params.max_steps",
            f"the tour is {cum[-1]:.6g} long and needs {total} samples at guide_speed * dt = {step:g} "
            f"per step, more than max_steps = {max_steps}",
        )
    leg_of = np.repeat(np.arange(len(legs)), n)
    start = np.concatenate([[0], np.cumsum(n)[:-1]])
    j = np.arange(total - 1) - start[leg_of]
    frac = j / np.maximum(n[leg_of], 1)
    s = np.concatenate([s_wp[leg_of] + frac * legs[leg_of], [cum[-1]]])
    widx = np.concatenate([[0], np.cumsum(n)])
    xy = np.stack([np.interp(s, cum, poly[:, 0]), np.interp(s, cum, poly[:, 1])], axis=1)
    return s, xy, widx


def headings(
    poly: np.ndarray, s: np.ndarray, params: Params, dt: float, initial: float | None = None
) -> np.ndarray:
    """Heading per sample (N,): fixed, or the walked segment's direction, rate limited.

    ``initial`` (radians), when given, is the heading of sample 0; the rate limit then
    applies from sample 1 on.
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
    out = [0.0] * n
    th = want[0] if initial is None else float(initial)
    out[0] = th
    two_pi = 2.0 * math.pi
    for i in range(0 if initial is None else 1, n):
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
