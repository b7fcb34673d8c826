"""One forward step of the optimal planner's dynamic programme, compiled.

See :mod:`camtrack.tracking.optimal` for the recursion and its proof of exactness.
"""

from __future__ import annotations

import math

import numba as nb
import numpy as np

from camtrack.kernels.edges import LEGAL
from camtrack.kernels.packs import bearing, move_cost, view_cost
from camtrack.kernels.steps import distance_dips, forbidden_code, slice_span, step_key

__all__ = ["dp_block", "dp_slice"]


@nb.njit(cache=True, nogil=True)
def dp_slice(k, c_prev, codes, tr, lim, c, from_start, sx, sy, c_new, back_row, fb):
    """The cost-to-come of slice ``k`` from that of slice ``k - 1``.

    ``c_new[t] = min over the 9 moves m of c_prev[source(t, m)] + step_cost(t, m)`` over
    legal targets (``codes[t] == LEGAL``), in-grid sources and moves within the speed bound
    ``lim.max_step`` (``inf`` if none), whose view distance stays at least ``l_min``
    between the samples (:func:`camtrack.kernels.steps.distance_dips`) and that are not
    forbidden (``fb``, :class:`camtrack.kernels.steps.Forbidden`); ``back_row[t]`` is the
    first minimising move (moves ordered di, dj in -1, 0, 1). With ``from_start`` every
    move leaves from the (possibly off-grid) start at (sx, sy), as cell ``n_phi * n_l`` of
    the move's key.

    Parameters
    ----------
    k : int
    c_prev, c_new : ndarray, shape (n_phi * n_l,)
    codes : ndarray of uint8, shape (n_phi * n_l,)
        Reason codes of slice ``k``.
    tr, lim, c : Track, Limits, Costs
    from_start : bool
    sx, sy : float
    back_row : ndarray of int8, shape (n_phi * n_l,)
    fb : Forbidden

    Returns
    -------
    (n_reachable, n_transitions)
        Reachable nodes of slice k - 1 and the in-grid moves they generate.
    """
    n_phi, n_l = len(tr.phi), len(tr.l)
    kp = k - 1
    n = n_phi * n_l
    px = np.empty(n)
    py = np.empty(n)
    n_reach = 0
    n_trans = 0
    lo, hi = slice_span(fb, kp, n)
    gx0, gy0 = tr.txy[kp, 0], tr.txy[kp, 1]
    gx1, gy1 = tr.txy[k, 0], tr.txy[k, 1]
    # the bearings' cosines and sines once per direction (camera_xy's arithmetic, the same doubles)
    cb0, sb0 = np.empty(n_phi), np.empty(n_phi)
    cb1, sb1 = np.empty(n_phi), np.empty(n_phi)
    for i in range(n_phi):
        b0 = bearing(tr.theta[kp], tr.phi[i])
        b1 = bearing(tr.theta[k], tr.phi[i])
        cb0[i], sb0[i] = math.cos(b0), math.sin(b0)
        cb1[i], sb1[i] = math.cos(b1), math.sin(b1)
    for i in range(n_phi):
        for j in range(n_l):
            s = i * n_l + j
            if c_prev[s] < np.inf:  # only reachable sources are read below
                px[s], py[s] = gx0 + tr.l[j] * cb0[i], gy0 + tr.l[j] * sb0[i]
                n_reach += 1
                for di in range(-1, 2):
                    for dj in range(-1, 2):
                        if 0 <= i + di < n_phi and 0 <= j + dj < n_l:
                            n_trans += 1
    for i in range(n_phi):
        for j in range(n_l):
            t = i * n_l + j
            c_new[t] = np.inf
            back_row[t] = 0
            if codes[t] != LEGAL:
                continue
            cx, cy = gx1 + tr.l[j] * cb1[i], gy1 + tr.l[j] * sb1[i]
            base = view_cost(c, tr.phi[i], tr.l[j])
            best = np.inf
            bm = 0
            m = 0
            for di in range(-1, 2):
                for dj in range(-1, 2):
                    si, sj = i - di, j - dj
                    if 0 <= si < n_phi and 0 <= sj < n_l:
                        s = si * n_l + sj
                        cp = c_prev[s]
                        if cp < np.inf:
                            if from_start:
                                ox, oy = sx, sy
                            else:
                                ox, oy = px[s], py[s]
                            disp = math.sqrt((cx - ox) ** 2 + (cy - oy) ** 2)
                            cost = cp + (base + move_cost(c, disp))
                            # the step's checks only for a move that would win: same minimum,
                            # same first minimising move
                            if cost < best and disp <= lim.max_step and not distance_dips(
                                    lim.l_min, gx0, gy0, ox, oy, gx1, gy1, cx, cy):
                                key = step_key(kp, n if from_start else s, m, n)
                                if lo >= hi or forbidden_code(fb, lo, hi, key) == 0:
                                    best = cost
                                    bm = m
                    m += 1
            c_new[t] = best
            back_row[t] = bm
    return n_reach, n_trans


@nb.njit(cache=True, nogil=True)
def dp_block(k0, k1, c_prev, tables, tr, lim, c, from_start, sx, sy, back, counts, fb):
    """:func:`dp_slice` for slices ``k0 .. k1 - 1`` in one call.

    ``tables[b]`` holds the reason codes of slice ``k0 + b``; ``c_prev`` (the cost-to-come
    of slice ``k0 - 1``) is updated in place; ``back[k]`` receives each slice's move codes;
    ``counts`` = [reachable nodes, transitions] accumulates. ``from_start`` applies to slice 1;
    ``fb`` are the forbidden moves.

    Returns
    -------
    int
        ``k1`` when every slice was reached, else the first slice no legal node reaches
        (``c_prev`` then still holds the slice before it).
    """
    n = len(c_prev)
    c_new = np.empty(n)
    for k in range(k0, k1):
        n_reach, n_trans = dp_slice(k, c_prev, tables[k - k0], tr, lim, c, from_start and k == 1, sx, sy, c_new,
                                    back[k], fb)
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
    return k1
