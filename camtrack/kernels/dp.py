"""One forward step of the optimal planner's dynamic programme, compiled.

See :mod:`camtrack.tracking.optimal` for the recursion and its proof of exactness.

Layout
------
A slice's cells ``(i, j)`` (tracking direction, view distance) are kept in rows of a
*padded layout* (:func:`layout`): ``n_phi + 2`` rows of ``n_l + 2`` cells, the outer ones a
border that no move can use. A move ``(di, dj)`` then joins every target cell ``q`` to
its source ``q - (di * (n_l + 2) + dj)``: one constant offset over the whole slice, so
each move is one loop over aligned rows without branches, which the compiler vectorises
(:func:`relax_rows`). On paper-fig4 under the direction weight this runs 2.1 to 2.5 times
as fast as a loop over the targets and their 9 moves with the checks on the winning ones
(its former form), with the same plans; the rows are filled and read back without
branches too. Each slice's cameras are computed once and are the next slice's sources.
"""

from __future__ import annotations

import math

import numpy as np

from camtrack.kernels.backend import kernel
from camtrack.kernels.edges import LEGAL
from camtrack.kernels.packs import bearing, move_cost, view_cost
from camtrack.kernels.steps import distance_dips, forbidden_code, slice_span, step_key

__all__ = ["cameras", "dp_block", "dp_slice", "layout", "relax_rows"]

#: Rows of the padded layout: the cost-to-come of slice k - 1 (inf on the border), the
#: cameras' x and y at k - 1 and at k, each target's view cost, its best cost so far
#: (-inf where it is not legal and on the border: no move is cheaper).
COST, PREV_X, PREV_Y, CAM_X, CAM_Y, VIEW, BEST = range(7)


@kernel(cache=True, nogil=True)
def layout(tr, c):
    """The padded layout's rows, shape (7, (n_phi + 2) * (n_l + 2)), with the view costs
    (:func:`camtrack.kernels.packs.view_cost`) filled in and the border set."""
    n_phi, n_l = len(tr.phi), len(tr.l)
    w = n_l + 2
    pad = np.zeros((7, (n_phi + 2) * w))
    pad[COST, :] = np.inf
    pad[BEST, :] = -np.inf
    for i in range(n_phi):
        for j in range(n_l):
            pad[VIEW, (i + 1) * w + j + 1] = view_cost(c, tr.phi[i], tr.l[j])
    return pad


@kernel(cache=True, nogil=True)
def cameras(k, tr, x, y):
    """The camera positions of slice ``k`` into the layout rows ``x`` and ``y``
    (:func:`camtrack.kernels.packs.camera_xy`'s arithmetic, the same doubles)."""
    n_phi, n_l = len(tr.phi), len(tr.l)
    w = n_l + 2
    gx, gy = tr.txy[k, 0], tr.txy[k, 1]
    for i in range(n_phi):
        b = bearing(tr.theta[k], tr.phi[i])
        cb, sb = math.cos(b), math.sin(b)
        for j in range(n_l):
            q = (i + 1) * w + j + 1
            x[q], y[q] = gx + tr.l[j] * cb, gy + tr.l[j] * sb


@kernel(cache=True, nogil=True, error_model="numpy")
def relax_rows(cp, px, py, cx, cy, view, g, lim, c, best, bm, m):
    """The move ``m`` over aligned rows of sources (cost-to-come ``cp``, camera at
    (px, py)) and targets (camera at (cx, cy), view cost ``view``), the guide moving from
    (g[0], g[1]) to (g[2], g[3]): it replaces a target's ``best`` and ``bm`` where it is
    within the speed bound, keeps the view distance
    (:func:`camtrack.kernels.steps.distance_dips`) and is strictly cheaper. No branches
    (the compiler vectorises it)."""
    max_step, l_min = lim.max_step, lim.l_min
    gx0, gy0, gx1, gy1 = g
    for q in range(len(cp)):
        d = math.sqrt((cx[q] - px[q]) ** 2 + (cy[q] - py[q]) ** 2)
        cost = cp[q] + (view[q] + move_cost(c, d))
        ok = (d <= max_step) & (not distance_dips(l_min, gx0, gy0, px[q], py[q], gx1, gy1, cx[q], cy[q]))
        better = ok & (cost < best[q])
        best[q] = cost if better else best[q]
        bm[q] = m if better else bm[q]


@kernel(cache=True, nogil=True, inline="always")
def _fill_row(c_prev, codes, rows, cp, best):
    """One row of the layout from slice ``k - 1``'s cost-to-come and slice ``k``'s codes
    (branch-free); returns (its reachable nodes, the in-grid moves they generate: ``rows``
    directions times the view distances next to each)."""
    n_l = len(c_prev)
    n_reach = 0
    n_trans = 0
    for j in range(n_l):
        cp[j] = c_prev[j]
        best[j] = np.inf if codes[j] == LEGAL else -np.inf
        reach = c_prev[j] < np.inf
        n_reach += reach
        n_trans += reach * rows * (min(j + 1, n_l - 1) - max(j - 1, 0) + 1)
    return n_reach, n_trans


@kernel(cache=True, nogil=True)
def dp_slice(k, c_prev, codes, tr, lim, c, from_start, c_new, back_row, fb, pad):
    """The cost-to-come of slice ``k`` from that of slice ``k - 1``.

    ``c_new[t] = min over the 9 moves m of c_prev[source(t, m)] + step_cost(t, m)`` over
    legal targets (``codes[t] == LEGAL``), in-grid sources and moves within the speed bound
    ``lim.max_step`` (``inf`` if none), whose view distance stays at least ``l_min``
    between the samples (:func:`camtrack.kernels.steps.distance_dips`) and that are not
    forbidden (``fb``, :class:`camtrack.kernels.steps.Forbidden`); ``back_row[t]`` is the
    first minimising move (moves ordered di, dj in -1, 0, 1): a move replaces a target's
    best only when strictly cheaper. With ``from_start`` every move leaves from the
    (possibly off-grid) start, as cell ``n_phi * n_l`` of the move's key.

    Parameters
    ----------
    k : int
    c_prev, c_new : ndarray, shape (n_phi * n_l,)
    codes : ndarray of uint8, shape (n_phi * n_l,)
        Reason codes of slice ``k``.
    tr, lim, c : Track, Limits, Costs
    from_start : bool
    back_row : ndarray of int8, shape (n_phi * n_l,)
    fb : Forbidden
    pad : ndarray, shape (7, (n_phi + 2) * (n_l + 2))
        The padded layout (:func:`layout`) with the cameras of slices ``k - 1`` and ``k``
        in its rows ``PREV_X``, ``PREV_Y``, ``CAM_X``, ``CAM_Y`` (the start's position in
        the first two with ``from_start``); the other rows are written here.

    Returns
    -------
    (n_reachable, n_transitions)
        Reachable nodes of slice k - 1 and the in-grid moves they generate.
    """
    n_phi, n_l = len(tr.phi), len(tr.l)
    kp = k - 1
    n = n_phi * n_l
    w = n_l + 2
    cp, best = pad[COST], pad[BEST]
    bm = np.zeros(len(cp), np.int8)
    n_reach = 0
    n_trans = 0
    for i in range(n_phi):
        q, s = (i + 1) * w + 1, i * n_l
        rows = min(i + 1, n_phi - 1) - max(i - 1, 0) + 1
        nr, nt = _fill_row(c_prev[s:s + n_l], codes[s:s + n_l], rows, cp[q:q + n_l], best[q:q + n_l])
        n_reach += nr
        n_trans += nt
    lo, hi = slice_span(fb, kp, n)
    g = (tr.txy[kp, 0], tr.txy[kp, 1], tr.txy[k, 0], tr.txy[k, 1])
    q0, q1 = w + 1, len(cp) - w - 1  # every target with its 9 sources inside the layout
    has_fb = lo < hi  # forbidden moves leave this slice: the winners are looked up
    m = 0
    for di in range(-1, 2):
        for dj in range(-1, 2):
            r0 = q0 - (di * w + dj)
            r1 = r0 + (q1 - q0)
            if has_fb:
                kept, kept_m = best[q0:q1].copy(), bm[q0:q1].copy()
            relax_rows(cp[r0:r1], pad[PREV_X, r0:r1], pad[PREV_Y, r0:r1], pad[CAM_X, q0:q1], pad[CAM_Y, q0:q1],
                       pad[VIEW, q0:q1], g, lim, c, best[q0:q1], bm[q0:q1], m)
            if has_fb:
                for q in range(q0, q1):
                    if best[q] < kept[q - q0]:
                        r = r0 + (q - q0)
                        s = (r // w - 1) * n_l + r % w - 1
                        if forbidden_code(fb, lo, hi, step_key(kp, n if from_start else s, m, n)) != 0:
                            best[q], bm[q] = kept[q - q0], kept_m[q - q0]
            m += 1
    for i in range(n_phi):
        q, s = (i + 1) * w + 1, i * n_l
        for j in range(n_l):
            b = best[q + j]
            c_new[s + j] = b if b > -np.inf else np.inf
            back_row[s + j] = bm[q + j]
    return n_reach, n_trans


@kernel(cache=True, nogil=True)
def dp_block(k0, k1, c_prev, tables, tr, lim, c, from_start, sx, sy, back, counts, fb):
    """:func:`dp_slice` for slices ``k0 .. k1 - 1`` in one call.

    ``tables[b]`` holds the reason codes of slice ``k0 + b``; ``c_prev`` (the cost-to-come
    of slice ``k0 - 1``) is updated in place; ``back[k]`` receives each slice's move codes;
    ``counts`` = [reachable nodes, transitions] accumulates. ``from_start`` applies to slice 1,
    whose moves leave from the start at (sx, sy); ``fb`` are the forbidden moves.

    Returns
    -------
    int
        ``k1`` when every slice was reached, else the first slice no legal node reaches
        (``c_prev`` then still holds the slice before it).
    """
    n = len(c_prev)
    c_new = np.empty(n)
    pad = layout(tr, c)
    if from_start and k0 == 1:
        pad[PREV_X, :] = sx
        pad[PREV_Y, :] = sy
    else:
        cameras(k0 - 1, tr, pad[PREV_X], pad[PREV_Y])
    for k in range(k0, k1):
        cameras(k, tr, pad[CAM_X], pad[CAM_Y])
        n_reach, n_trans = dp_slice(k, c_prev, tables[k - k0], tr, lim, c, from_start and k == 1, c_new, back[k],
                                    fb, pad)
        counts[0] += n_reach
        counts[1] += n_trans
        reached = False
        for t in range(n):
            if c_new[t] < np.inf:
                reached = True
                break
        if not reached:
            for t in range(n):
                back[k, t] = 0
            return k
        c_prev[:] = c_new
        pad[PREV_X, :] = pad[CAM_X]  # slice k's cameras are the next slice's sources
        pad[PREV_Y, :] = pad[CAM_Y]
    return k1
