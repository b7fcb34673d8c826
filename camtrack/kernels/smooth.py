"""Section 3's smoothing step, compiled: try a straight (t, phi, l) segment over a stretch
of the path. :func:`camtrack.tracking.postprocess.smooth_path` drives it."""

from __future__ import annotations

import math

import numpy as np

from camtrack.kernels.backend import kernel
from camtrack.kernels.edges import AMBIGUOUS, LEGAL, classify_one, edges_in_box
from camtrack.kernels.packs import camera_xy, in_range, step_cost

__all__ = ["SMOOTH_BETTER", "SMOOTH_UNDECIDED", "SMOOTH_WORSE", "segment_try", "smooth_run"]

#: Outcomes of :func:`segment_try`.
SMOOTH_BETTER, SMOOTH_WORSE, SMOOTH_UNDECIDED = 0, 1, 2


@kernel(cache=True, nogil=True)
def segment_try(a, b, phi, l, cam, tr, lim, c, m, v, v_all, out):
    """Samples a+1 .. b-1 of the path replaced by the straight (t, phi, l) segment from a to b.

    Parameters
    ----------
    a, b : int
        The segment's ends (kept).
    phi, l : ndarray, shape (N,)
        The path.
    cam : ndarray, shape (N, 2)
        Its camera positions.
    tr, lim, c : Track, Limits, Costs
    m, v : EdgeGrid
        Motion- and view-blocking edges; ``v_all`` every view edge index.
    out : ndarray, shape (4, >= b - a - 1)
        Receives phi, l, x, y of the new samples.

    Returns
    -------
    int
        SMOOTH_BETTER when every new sample is legal, every step within the speed bound and
        the accumulated cost of samples a+1 .. b drops; SMOOTH_WORSE when not;
        SMOOTH_UNDECIDED when a sample is too close to a boundary to decide here.
    """
    tri_x = np.empty(3)
    tri_y = np.empty(3)
    local = np.empty(len(v_all), np.int64)
    reach = lim.l_max + lim.width + lim.radius + 1.0
    old = 0.0
    new = 0.0
    px, py = cam[a, 0], cam[a, 1]
    for s in range(a + 1, b + 1):
        if s < b:
            frac = (s - a) / (b - a)
            ph = phi[a] + frac * (phi[b] - phi[a])
            ll = l[a] + frac * (l[b] - l[a])
            tx, ty = tr.txy[s, 0], tr.txy[s, 1]
            cx, cy = camera_xy(tx, ty, tr.theta[s], ph, ll)
            n_local = edges_in_box(v, v_all, tx - reach, ty - reach, tx + reach, ty + reach, local)
            code = classify_one(cx, cy, tx, ty, in_range(lim, ph, ll), lim, m, v, local, n_local, tri_x, tri_y)
            if code == AMBIGUOUS:
                return SMOOTH_UNDECIDED
            if code != LEGAL:
                return SMOOTH_WORSE
            out[0, s - a - 1] = ph
            out[1, s - a - 1] = ll
            out[2, s - a - 1] = cx
            out[3, s - a - 1] = cy
        else:
            ph, ll, cx, cy = phi[b], l[b], cam[b, 0], cam[b, 1]
        disp = math.sqrt((cx - px) ** 2 + (cy - py) ** 2)
        if disp > lim.max_step:
            return SMOOTH_WORSE
        new += step_cost(c, ph, ll, disp)
        odisp = math.sqrt((cam[s, 0] - cam[s - 1, 0]) ** 2 + (cam[s, 1] - cam[s - 1, 1]) ** 2)
        old += step_cost(c, phi[s], l[s], odisp)
        px, py = cx, cy
    if new < old - 1e-12 * max(1.0, abs(old)):
        return SMOOTH_BETTER
    return SMOOTH_WORSE


@kernel(cache=True, nogil=True)
def smooth_run(a, phi, l, cam, tr, lim, c, m, v, v_all, max_window, out, best):
    """Section 3's smoothing from anchor ``a`` on, in place (see
    :func:`camtrack.tracking.postprocess.smooth_path` for the rule).

    ``out`` and ``best`` are scratch arrays, shape (4, max_window).

    Returns
    -------
    (done, a, replaced, tried)
        ``done`` when the last anchor is passed; otherwise the anchor ``a`` at which an
        attempt was too close to a decision boundary to decide here (nothing of it applied).
        ``replaced`` counts the segments replaced, ``tried`` the samples attempted.
    """
    n = len(phi)
    replaced = 0
    tried = 0
    while a < n - 2:
        b_best = -1
        span = 2
        while span <= max_window and a + span < n:
            b = a + span
            status = segment_try(a, b, phi, l, cam, tr, lim, c, m, v, v_all, out)
            tried += b - a - 1
            if status == SMOOTH_UNDECIDED:
                return False, a, replaced, tried
            if status == SMOOTH_WORSE:
                break
            best[:, : b - a - 1] = out[:, : b - a - 1]
            b_best = b
            span *= 2
        if b_best < 0:
            a += 1
            continue
        for s in range(a + 1, b_best):
            phi[s], l[s], cam[s, 0], cam[s, 1] = best[0, s - a - 1], best[1, s - a - 1], best[2, s - a - 1], \
                best[3, s - a - 1]
        replaced += 1
        a = b_best
    return True, a, replaced, tried
