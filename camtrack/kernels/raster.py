"""The slice tables' raster pass along cone axes, compiled (see :mod:`camtrack.tracking.table`).

For every column (slice ``k``, direction ``phi``) the visibility cones of all view distances
share one axis ray; the clearance raster sampled along it decides most of them at once
(surely clear, surely blocked), the tapered per-distance bounds some more, and what is left
goes to the exact test. This is the numpy pass of
:meth:`camtrack.tracking.table.SliceLegality.ray_codes` written as one loop per column, so a
column costs one walk along its ray instead of several array passes.
"""

from __future__ import annotations

import math

import numpy as np

from camtrack.kernels.backend import kernel
from camtrack.kernels.edges import (AMBIGUOUS, BOUNDS, COLLISION, DELTA, LEGAL, OCCLUSION, collision_code,
                                    cone_code, point_segment_distance)
from camtrack.kernels.packs import bearing, camera_xy

__all__ = ["bisect_cones", "column_prechecks", "distance_field", "lattice_parity", "ray_pass"]

_CLEAR, _BLOCKED, _OPEN = 0, 1, 2
#: The motion raster's per-cell verdicts (camtrack.tracking.table.ClearanceRaster.verdicts).
_CELL_AMBIGUOUS, _CELL_HIT = 0, 2


@kernel(cache=True, nogil=True)
def distance_field(edges, xs, ys, cap):
    """Each raster cell centre's distance to the nearest edge, at most ``cap``.

    Each edge visits the cells of its bounding box grown by ``cap`` (a cell farther away
    keeps ``cap`` or a nearer edge's distance), so the cost is the edges' area, not the
    raster's times the edges.

    Parameters
    ----------
    edges : ndarray, shape (E, 4)
        Segments (ax, ay, bx, by).
    xs, ys : ndarray, shape (nx,), (ny,)
        Cell centres along x and y, increasing and evenly spaced.

    Returns
    -------
    ndarray, shape (ny, nx)
    """
    nx, ny = len(xs), len(ys)
    out = np.full((ny, nx), cap)
    if nx == 0 or ny == 0:
        return out
    cx = (xs[-1] - xs[0]) / (nx - 1) if nx > 1 else 1.0
    cy = (ys[-1] - ys[0]) / (ny - 1) if ny > 1 else 1.0
    for e in range(edges.shape[0]):
        ax, ay, bx, by = edges[e, 0], edges[e, 1], edges[e, 2], edges[e, 3]
        # one cell of slack on each side: rounding never drops a cell within cap
        i0 = max(0, int(math.floor((min(ax, bx) - cap - xs[0]) / cx)) - 1)
        i1 = min(nx - 1, int(math.ceil((max(ax, bx) + cap - xs[0]) / cx)) + 1)
        j0 = max(0, int(math.floor((min(ay, by) - cap - ys[0]) / cy)) - 1)
        j1 = min(ny - 1, int(math.ceil((max(ay, by) + cap - ys[0]) / cy)) + 1)
        for j in range(j0, j1 + 1):
            py = ys[j]
            for i in range(i0, i1 + 1):
                d = point_segment_distance(xs[i], py, ax, ay, bx, by)
                if d < out[j, i]:
                    out[j, i] = d
    return out


@kernel(cache=True, nogil=True)
def lattice_parity(edges, xs, ys):
    """Whether each lattice point ``(xs[i], ys[j])`` lies inside the region whose boundary is
    ``edges``: the parity of the edges a ray from it towards +x crosses.

    The crossing-number rule: an edge counts on row ``y`` when ``min(ay, by) <= y <
    max(ay, by)`` (compared exactly, so a ray through a vertex counts it once), and crosses
    the ray of every point left of its crossing. Right for every point off the boundary;
    a crossing's abscissa carries rounding of a few ulps of the coordinates, so a point
    nearer an edge than that may come out wrong, and callers decide those otherwise.

    Parameters
    ----------
    edges : ndarray, shape (E, 4)
        The rings' segments (ax, ay, bx, by).
    xs, ys : ndarray, shape (nx,), (ny,)
        Increasing.

    Returns
    -------
    ndarray of bool, shape (ny, nx)
    """
    nx, ny = len(xs), len(ys)
    flips = np.zeros((ny, nx + 1), np.uint8)
    for e in range(edges.shape[0]):
        ax, ay, bx, by = edges[e, 0], edges[e, 1], edges[e, 2], edges[e, 3]
        if ay == by:
            continue
        lo, hi = min(ay, by), max(ay, by)
        j = np.searchsorted(ys, lo)  # the first row at or above lo
        while j < ny and ys[j] < hi:
            x = ax + (ys[j] - ay) * (bx - ax) / (by - ay)
            i = np.searchsorted(xs, x)  # the points strictly left of the crossing: [0, i)
            flips[j, 0] ^= 1
            flips[j, i] ^= 1
            j += 1
    out = np.zeros((ny, nx), np.bool_)
    for j in range(ny):
        odd = 0
        for i in range(nx):
            odd ^= flips[j, i]
            out[j, i] = odd == 1
    return out


@kernel(cache=True, nogil=True)
def column_prechecks(tx, ty, theta, phi, iis, l, in_range, box, grid, mcode, m, out, n_tested):
    """Bounds and collision of every configuration of columns of the grid, in one pass.

    Parameters
    ----------
    tx, ty, theta, phi : ndarray, shape (P,)
        Each column's target pose and tracking direction.
    iis : ndarray of int64, shape (P,)
        Each column's tracking-direction index (its row of ``in_range``).
    l : ndarray, shape (n_l,)
    in_range : ndarray of bool, shape (n_phi, n_l)
        The parameter bounds of a slice's nodes.
    box : tuple (xmin, ymin, xmax, ymax, r)
        The workspace bounds; a camera disc of radius ``r`` (the camera radius plus
        ``EPS``) must lie inside them.
    grid : tuple (x0, y0, inv, nx, ny)
        The motion raster's lower-left corner, ``1 / cell``, columns and rows.
    mcode : ndarray of uint8, shape (ny * nx,) or (0,)
        The motion raster's verdicts at the collision radius; empty: no motion obstacle.
    m : EdgeGrid
        The motion-blocking edges, for the cameras in cells the raster cannot decide.
    out : ndarray of uint8, shape (P, n_l)
        Receives ``BOUNDS`` and ``COLLISION``.
    n_tested : ndarray of int64, shape (1,)
        Accumulates the cameras tested against the edges.

    Returns
    -------
    ok : ndarray of bool, shape (P, n_l)
        In bounds and surely clear of collision.
    unsure : ndarray of bool, shape (P, n_l)
        In bounds, within ``DELTA`` of the collision radius: for shapely.
    """
    xmin, ymin, xmax, ymax, r = box
    x0, y0, inv, nx, ny = grid
    has_motion = len(mcode) > 0
    P, n_l = out.shape
    ok = np.zeros((P, n_l), dtype=np.bool_)
    unsure = np.zeros((P, n_l), dtype=np.bool_)
    for p in range(P):
        b = bearing(theta[p], phi[p])  # camera_xy's arithmetic, the sine and cosine once per column
        c, s = math.cos(b), math.sin(b)
        for j in range(n_l):
            cx, cy = tx[p] + l[j] * c, ty[p] + l[j] * s
            if not (in_range[iis[p], j] and cx - r >= xmin and cx + r <= xmax and cy - r >= ymin and cy + r <= ymax):
                out[p, j] = BOUNDS
                continue
            if has_motion:
                ix = min(max(int((cx - x0) * inv), 0), nx - 1)
                iy = min(max(int((cy - y0) * inv), 0), ny - 1)
                v = mcode[iy * nx + ix]
                if v == _CELL_HIT:
                    out[p, j] = COLLISION
                    continue
                if v == _CELL_AMBIGUOUS:
                    n_tested[0] += 1
                    code = collision_code(cx, cy, r, m)
                    if code == COLLISION:
                        out[p, j] = COLLISION
                        continue
                    if code == AMBIGUOUS:
                        unsure[p, j] = True
                        continue
            ok[p, j] = True
    return ok, unsure


@kernel(cache=True, nogil=True, inline="always")
def _verdict(f, first_nc, first_deep, m_cover, m_axis, need, rin):
    """The raster's verdict on one cone: clear, blocked or open."""
    if first_deep <= m_axis:
        return _BLOCKED
    if first_nc > m_cover:
        return _CLEAR
    # Samples before first_nc are above thr_clear >= need (and > rin): they pass both tests,
    # so the loops start at first_nc.
    clear = True
    for m in range(first_nc, min(m_cover + 1, len(f))):  # need is -inf beyond the covering samples
        if not f[m] > need[m]:
            clear = False
            break
    if clear:
        return _CLEAR
    for m in range(first_nc, min(m_axis + 1, len(f))):  # rin is -inf beyond the axis samples
        if f[m] < rin[m]:
            return _BLOCKED
    return _OPEN


@kernel(cache=True, nogil=True)
def ray_pass(tx, ty, bear, s, field, grid, thr, m_cover, m_axis, need, rin, ok, out):
    """Occlusion verdicts of the raster for columns of cones along their axes.

    Parameters
    ----------
    tx, ty, bear : ndarray, shape (P,)
        Target position and world bearing ``theta + pi + phi`` of each column's axis.
    s : ndarray, shape (M,)
        Sample distances along the axis.
    field : ndarray, shape (ny * nx,)
        The view raster's clipped signed distances, flattened.
    grid : tuple (x0, y0, inv, nx, ny)
        The raster's lower-left corner, ``1 / cell`` and its columns and rows.
    thr : tuple (thr_clear, thr_deep)
        A sample is surely clear at the ray radius above ``thr_clear``, surely inside an
        obstacle below ``thr_deep``.
    m_cover, m_axis : ndarray of int64, shape (n_l,)
        Last sample covering a cone of each view distance, last sample on its axis.
    need, rin : ndarray, shape (n_l, M)
        Tapered bounds: clear iff ``field > need`` at every sample, blocked iff
        ``field < rin`` at some sample.
    ok : ndarray of bool, shape (P, n_l)
        Configurations still to decide (in bounds, no collision).
    out : ndarray of uint8, shape (P, n_l)
        Receives ``OCCLUSION`` where the raster decides "blocked".

    Returns
    -------
    ndarray of bool, shape (P, n_l)
        The configurations left open (for the exact test). Occlusion is monotone in the
        view distance along a column (a cone with a farther apex contains the nearer one:
        both share the base), so an open cone farther than a blocked one is blocked and
        one nearer than a clear one is clear, without a test.
    """
    x0, y0, inv, nx, ny = grid
    thr_clear, thr_deep = thr
    P, n_l = ok.shape
    M = len(s)
    open_ = np.zeros((P, n_l), dtype=np.bool_)
    f = np.empty(M)
    for p in range(P):
        anyok = False
        for j in range(n_l):
            if ok[p, j]:
                anyok = True
                break
        if not anyok:
            continue
        ux, uy = math.cos(bear[p]), math.sin(bear[p])
        first_nc, first_deep = M, M
        for m in range(M):
            ix = int((tx[p] + ux * s[m] - x0) * inv)
            iy = int((ty[p] + uy * s[m] - y0) * inv)
            ix = min(max(ix, 0), nx - 1)
            iy = min(max(iy, 0), ny - 1)
            v = field[iy * nx + ix]
            f[m] = v
            if first_nc == M and v <= thr_clear:
                first_nc = m
            if v < thr_deep:
                # A cone whose axis reaches this sample is blocked without reading f; every
                # other one is covered by samples m_cover <= m_axis + 1 <= m, all read.
                first_deep = m
                break
        # The raster's verdicts are monotone in the view distance: CLEAR on a prefix of the
        # column, BLOCKED on a suffix (a farther cone covers more samples and needs more
        # clearance, its axis is longer and its inscribed discs larger). Two bisections find
        # the last CLEAR and the first BLOCKED distance with a few verdicts each.
        top = n_l - 1  # the whole column first: often clear
        if _verdict(f, first_nc, first_deep, m_cover[top], m_axis[top], need[top], rin[top]) == _CLEAR:
            a, b = top, n_l
        else:
            a, b = -1, top  # verdict(a) is CLEAR (or a = -1), verdict(b) is not
        while b - a > 1:
            mid = (a + b) // 2
            if _verdict(f, first_nc, first_deep, m_cover[mid], m_axis[mid], need[mid], rin[mid]) == _CLEAR:
                a = mid
            else:
                b = mid
        hi_clear = a
        a, b = hi_clear, n_l  # verdict(b) is BLOCKED (or b = n_l), verdict(a) is not (or a = hi_clear)
        while b - a > 1:
            mid = (a + b) // 2
            if _verdict(f, first_nc, first_deep, m_cover[mid], m_axis[mid], need[mid], rin[mid]) == _BLOCKED:
                b = mid
            else:
                a = mid
        lo_block = b
        for j in range(hi_clear + 1, n_l):
            if ok[p, j]:
                if j >= lo_block:
                    out[p, j] = OCCLUSION
                else:
                    open_[p, j] = True
    return open_


@kernel(cache=True, nogil=True)
def bisect_cones(open_, ok, out, tx, ty, theta, phi, l, width, v, kidx, offs, items, n_tested):
    """Decide the cones the raster left open, with few exact tests: a bisection per column.

    Occlusion is monotone in the view distance along a column, so the exact test
    (:func:`camtrack.kernels.edges.cone_code`) of the middle open cone decides every open
    cone farther (if it is occluded) or nearer (if it is clear); cones the raster decided
    bound the search from the start.

    Parameters
    ----------
    open_, ok : ndarray of bool, shape (P, n_l)
        Cones left open by :func:`ray_pass`; configurations in bounds and clear of collision.
    out : ndarray of uint8, shape (P, n_l)
        Codes so far; receives ``OCCLUSION`` for the occluded open cones.
    tx, ty, theta, phi : ndarray, shape (P,)
        Each column's target pose and tracking direction.
    l : ndarray, shape (n_l,)
    width : float
        The must-see width.
    v : EdgeGrid
        The view-blocking edges; column ``p`` tests ``items[offs[q]:offs[q + 1]]`` of them,
        ``q = kidx[p]`` (the edges near its slice's target).
    n_tested : ndarray of int64, shape (1,)
        Accumulates the exact tests made.

    Returns
    -------
    ndarray of bool, shape (P, n_l)
        The cones the exact kernel left ambiguous (within ``DELTA`` of a decision): for shapely.
    """
    P, n_l = ok.shape
    amb = np.zeros((P, n_l), dtype=np.bool_)
    tested = np.zeros(n_l, dtype=np.bool_)
    tri_x = np.empty(3)
    tri_y = np.empty(3)
    sub = np.empty(len(items), dtype=items.dtype)
    for p in range(P):
        has = False
        for j in range(n_l):
            if open_[p, j]:
                has = True
                break
        if not has:
            continue
        lo_block, hi_clear = n_l, -1
        for j in range(n_l):
            tested[j] = False
            if ok[p, j] and not open_[p, j]:
                if out[p, j] == OCCLUSION:
                    lo_block = min(lo_block, j)
                else:
                    hi_clear = j
        loc = items[offs[kidx[p]]:offs[kidx[p] + 1]]
        # every cone tested lies in the farthest one left open (a farther apex contains the
        # nearer cone): only the edges whose box meets that cone's box can meet them
        n_sub = _edges_near_cone(loc, v, tx[p], ty[p], theta[p], phi[p], l[lo_block - 1], width, sub)
        while True:
            n_c = 0
            for j in range(hi_clear + 1, lo_block):
                if open_[p, j] and not tested[j]:
                    n_c += 1
            if n_c == 0:
                break
            mid = n_c // 2
            pick = -1
            for j in range(hi_clear + 1, lo_block):
                if open_[p, j] and not tested[j]:
                    if mid == 0:
                        pick = j
                        break
                    mid -= 1
            tested[pick] = True
            n_tested[0] += 1
            cx, cy = camera_xy(tx[p], ty[p], theta[p], phi[p], l[pick])
            code = cone_code(cx, cy, tx[p], ty[p], width, v, sub, n_sub, tri_x, tri_y)
            if code == OCCLUSION:
                lo_block = pick
            elif code == LEGAL:
                hi_clear = pick
            else:
                amb[p, pick] = True
        for j in range(n_l):
            if open_[p, j] and not amb[p, j] and j >= lo_block:
                out[p, j] = OCCLUSION
    return amb


@kernel(cache=True, nogil=True, inline="always")
def _edges_near_cone(loc, v, tx, ty, theta, phi, l, width, sub):
    """The edges of ``loc`` whose bounding box meets the box of the cone at ``(phi, l)``
    grown by ``8 * DELTA`` (four times the margin of the exact test's own box check) and a
    rounding allowance for the coordinates' magnitude (the nearer cones of the column are
    computed apart), into ``sub``; returns their count."""
    cx, cy = camera_xy(tx, ty, theta, phi, l)
    dx, dy = tx - cx, ty - cy
    norm = math.sqrt(dx * dx + dy * dy)
    if not norm > 0.0:  # no cone: every edge (the exact test answers without them)
        sub[:len(loc)] = loc
        return len(loc)
    ox, oy = abs(dy / norm * (width / 2)), abs(dx / norm * (width / 2))
    g = 8 * DELTA + 1e-12 * (1.0 + abs(cx) + abs(cy) + abs(tx) + abs(ty) + l)
    bx0, bx1 = min(cx, tx - ox) - g, max(cx, tx + ox) + g
    by0, by1 = min(cy, ty - oy) - g, max(cy, ty + oy) + g
    n = 0
    for e in loc:
        if not (v.bbox[e, 0] > bx1 or v.bbox[e, 2] < bx0 or v.bbox[e, 1] > by1 or v.bbox[e, 3] < by0):
            sub[n] = e
            n += 1
    return n
