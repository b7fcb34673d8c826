"""The guide's compiled kernels: segment clearance on bucketed obstacle edges, and the lazy
A* over the visibility graph of the grown obstacles' corners (:mod:`camtrack.guide.search`).

**Edges in buckets.** :func:`bucket_edges` puts every obstacle edge into each cell of a
uniform grid it passes through (a column sweep: in every column the edge spans, the rows
between its lowest and highest point there), so a query only reads the edges of the cells
near it. The grid is stored in a :class:`camtrack.kernels.edges.EdgeGrid` (its ``inside``
flags are not used here).

**Clearance of a segment.** :func:`segment_code` answers whether the disc of radius ``r``
swept along a segment stays clear of every edge: the distance between two segments is
:func:`camtrack.kernels.edges.segment_segment` (0 when they cross). It reads the cells
within ``r + delta`` of the segment, column by column from the segment's first end point
(most blocked segments are blocked near where they start, and the scan stops at the first
blocking edge). Distances within ``delta`` of ``r`` are :data:`AMBIGUOUS`; the search treats
them as blocked, so what it accepts the exact shapely test accepts too. A segment that
starts outside every obstacle and keeps a positive distance from every edge never enters
one, so no point-in-polygon test is needed.

**Lazy A*.** :func:`astar_run` is A* over the nodes (two waypoints and the corner nodes of
:mod:`camtrack.guide.search`) with the Euclidean distance to the goal as heuristic
(admissible and consistent). Successors are generated without testing clearance, and an
entry's segment is tested only when it is popped ("lazy" A*, Cohen, Phillips & Likhachev,
*Planning Single-Arm Manipulations with n-Arm Robots*, RSS 2014; the first valid pop of a
node has its optimal cost because every entry of a node carries the same heuristic). From
node ``u`` only *tangent* successors are generated (a shortest path bends only at reflex
vertices of the free space, tangentially: de Berg et al., *Computational Geometry*, Lemma
15.1; Liu & Arimoto, *Path planning using a tangent graph*, IJRR 1992): for a corner at
``u + D`` whose polygon has circumradius ``R``, the tangent points of its circle are
``T = u + cos(b) rot(D, +-b)`` with ``sin(b) = R / |D|`` (``rot`` turns a vector by an
angle; ``|T - u| = |D| cos(b)``), and the polygon vertices next to them are kept when the
line ``u -> n`` leaves both of ``n``'s polygon neighbours on one side. At a bend node the
departure must be tangent too, with the polygon on the same side as on arrival (a taut path
wraps around the obstacle): a wedge of directions ``2 pi / N`` wide, which skips most corners
with two cross products. The search
is resumable: it stops after ``max_pops`` pops (so the caller can poll its
:class:`camtrack.termination.Termination`) or when the heap may overflow, and continues
from the arrays it was given.
"""

from __future__ import annotations

import math

import numpy as np

from camtrack.kernels.backend import kernel
from camtrack.kernels.edges import segment_segment

__all__ = ["AMBIGUOUS", "BLOCKED", "CLEAR", "FOUND", "GROW", "NO_PATH", "RUNNING", "astar_run", "bucket_edges",
           "corner_nodes", "segment_code", "segment_codes"]

#: Segment clearance codes.
CLEAR, BLOCKED, AMBIGUOUS = 0, 1, 2
#: Search status codes.
RUNNING, FOUND, NO_PATH, GROW = 0, 1, 2, 3


@kernel(cache=True, inline="always")
def _column_rows(ax, ay, bx, by, w, cx0, cx1, y0, cell, ny):
    """Rows (first, last) of the cells of the column [cx0, cx1] within ``w`` of segment ab
    (last < first when none)."""
    lo = max(min(ax, bx), cx0 - w)
    hi = min(max(ax, bx), cx1 + w)
    if lo > hi:
        return 0, -1
    if ax == bx:
        ya, yb = ay, by
    else:
        s = (by - ay) / (bx - ax)
        ya = ay + (lo - ax) * s
        yb = ay + (hi - ax) * s
    ylo = min(ya, yb) - w
    yhi = max(ya, yb) + w
    return max(0, int((ylo - y0) // cell)), min(ny - 1, int((yhi - y0) // cell))


@kernel(cache=True, nogil=True)
def bucket_edges(edges, x0, y0, cell, nx, ny):
    """CSR buckets ``(start, items)`` of ``edges`` (E, 4) over the ``nx`` x ``ny`` grid of
    ``cell``-sized cells from ``(x0, y0)``: every cell an edge passes through (padded by a
    millionth of a cell) lists it."""
    pad = 1e-6 * cell
    counts = np.zeros(nx * ny + 1, np.int64)
    for rep in range(2):
        if rep == 1:
            start = np.cumsum(counts)
            fill = start[:-1].copy()
            items = np.empty(start[-1], np.int64)
        for e in range(edges.shape[0]):
            ax, ay, bx, by = edges[e, 0], edges[e, 1], edges[e, 2], edges[e, 3]
            ix0 = max(0, int((min(ax, bx) - pad - x0) // cell))
            ix1 = min(nx - 1, int((max(ax, bx) + pad - x0) // cell))
            for ix in range(ix0, ix1 + 1):
                cx0 = x0 + ix * cell
                r0, r1 = _column_rows(ax, ay, bx, by, pad, cx0, cx0 + cell, y0, cell, ny)
                for iy in range(r0, r1 + 1):
                    c = iy * nx + ix
                    if rep == 0:
                        counts[c + 1] += 1
                    else:
                        items[fill[c]] = e
                        fill[c] += 1
    return start, items


@kernel(cache=True, nogil=True)
def segment_code(ax, ay, bx, by, r, delta, g, stamp, tag):
    """CLEAR when segment ab keeps ``r + delta`` from every edge of grid ``g`` (``> delta``
    for ``r == 0``), BLOCKED when some edge is nearer than ``r - delta`` (or touches it),
    AMBIGUOUS otherwise. ``stamp`` (E,) int64 marks edges already measured with ``tag``
    (a value not used before in ``stamp``)."""
    w = r + delta
    ix0 = max(0, int((min(ax, bx) - w - g.x0) // g.cell))
    ix1 = min(g.nx - 1, int((max(ax, bx) + w - g.x0) // g.cell))
    code = CLEAR
    for k in range(ix1 - ix0 + 1):
        ix = ix0 + k if ax <= bx else ix1 - k
        cx0 = g.x0 + ix * g.cell
        r0, r1 = _column_rows(ax, ay, bx, by, w, cx0, cx0 + g.cell, g.y0, g.cell, g.ny)
        for m in range(r1 - r0 + 1):
            iy = r0 + m if ay <= by else r1 - m
            c = iy * g.nx + ix
            for q in range(g.start[c], g.start[c + 1]):
                e = g.items[q]
                if stamp[e] == tag:
                    continue
                stamp[e] = tag
                d = segment_segment(ax, ay, bx, by, g.edges[e, 0], g.edges[e, 1], g.edges[e, 2], g.edges[e, 3])
                if d <= 0.0 or d < r - delta:
                    return BLOCKED
                if d < w:
                    code = AMBIGUOUS
    return code


@kernel(cache=True, nogil=True)
def segment_codes(a, b, r, delta, g, stamp, tag0):
    """:func:`segment_code` of every segment ``a[i] -> b[i]`` (arrays (n, 2)); tags from ``tag0``."""
    out = np.empty(a.shape[0], np.uint8)
    for i in range(a.shape[0]):
        out[i] = segment_code(a[i, 0], a[i, 1], b[i, 0], b[i, 1], r, delta, g, stamp, tag0 + i)
    return out


@kernel(cache=True, nogil=True)
def corner_nodes(a, b, cx, cy, lo, count, kc, ks, rad, box):
    """Nodes of the search: ``a`` (node 0), ``b`` (node 1), then for every corner ``c`` the
    points ``(cx, cy)[c] + rad * (kc, ks)[j mod N]`` for ``j`` in ``lo[c] .. lo[c] + count[c] - 1``
    (``N = len(kc)``, a power of two: ``j mod N`` is ``j & (N - 1)``, also for negative ``j``).

    Returns ``(x, y, corner, j, valid)``; ``valid`` marks the nodes inside ``box`` =
    ``(xmin, ymin, xmax, ymax)`` (the waypoints always)."""
    n = 2 + int(count.sum())
    x = np.empty(n)
    y = np.empty(n)
    corner = np.full(n, -1, np.int64)
    jj = np.zeros(n, np.int64)
    valid = np.ones(n, np.bool_)
    x[0], y[0], x[1], y[1] = a[0], a[1], b[0], b[1]
    nk = len(kc)
    k = 2
    for c in range(len(cx)):
        for t in range(count[c]):
            j = lo[c] + t
            px = cx[c] + rad * kc[j & (nk - 1)]
            py = cy[c] + rad * ks[j & (nk - 1)]
            x[k], y[k], corner[k], jj[k] = px, py, c, j
            valid[k] = box[0] <= px <= box[2] and box[1] <= py <= box[3]
            k += 1
    return x, y, corner, jj, valid


# ---------------------------------------------------------------------- the heap
@kernel(cache=True, inline="always")
def _before(hf, hg, hn, i, j):
    """Entry i pops before entry j: smaller f, then larger g (deeper), then smaller node."""
    if hf[i] != hf[j]:
        return hf[i] < hf[j]
    if hg[i] != hg[j]:
        return hg[i] > hg[j]
    return hn[i] < hn[j]


@kernel(cache=True, inline="always")
def _swap(heap, i, j):
    hf, hg, hn, hp, hs = heap
    hf[i], hf[j] = hf[j], hf[i]
    hg[i], hg[j] = hg[j], hg[i]
    hn[i], hn[j] = hn[j], hn[i]
    hp[i], hp[j] = hp[j], hp[i]
    hs[i], hs[j] = hs[j], hs[i]


@kernel(cache=True)
def _push(heap, size, f, gval, node, parent, side):
    hf, hg, hn, hp, hs = heap
    i = size
    hf[i], hg[i], hn[i], hp[i], hs[i] = f, gval, node, parent, side
    while i > 0:
        up = (i - 1) >> 1
        if not _before(hf, hg, hn, i, up):
            break
        _swap(heap, i, up)
        i = up
    return size + 1


@kernel(cache=True)
def _pop(heap, size):
    """Move the first entry to index ``size - 1`` and restore the heap on the rest."""
    hf, hg, hn = heap[0], heap[1], heap[2]
    last = size - 1
    _swap(heap, 0, last)
    i = 0
    while True:
        c = 2 * i + 1
        if c >= last:
            break
        if c + 1 < last and _before(hf, hg, hn, c + 1, c):
            c += 1
        if not _before(hf, hg, hn, c, i):
            break
        _swap(heap, i, c)
        i = c
    return last


# ---------------------------------------------------------------------- tangents
@kernel(cache=True, inline="always")
def _side(dx, dy, ax, ay, bx, by, tol):
    """Side (+1 left, -1 right) of direction (dx, dy) on which the vectors a and b (a node's
    polygon neighbours, relative to it) lie, or 0 when they lie on both sides by more than
    ``tol``."""
    s1 = dx * ay - dy * ax
    s2 = dx * by - dy * bx
    if (s1 > tol and s2 < -tol) or (s1 < -tol and s2 > tol):
        return 0
    return 1 if s1 + s2 > 0.0 else -1


@kernel(cache=True, inline="always")
def _neighbours(j, geo):
    """The vectors from K vertex j to vertices j - 1 and j + 1 (circumradius ``rad``)."""
    kc, ks, rad, nk = geo
    m = nk - 1
    j0, jm, jp = j & m, (j - 1) & m, (j + 1) & m
    return (rad * (kc[jm] - kc[j0]), rad * (ks[jm] - ks[j0]), rad * (kc[jp] - kc[j0]), rad * (ks[jp] - ks[j0]))


@kernel(cache=True, inline="always")
def _node_of(c, j, cjlo, cstart, ccount, nk):
    """The node of corner c at K index j, or -1 when j is outside the corner's range."""
    t = (j - cjlo[c]) & (nk - 1)
    return cstart[c] + t if t < ccount[c] else -1


@kernel(cache=True)
def _consider(u, n, gu, su, uvec, nodes, heap, size, state, goal_xy, geo):
    """Push the segment u -> n when it is taut at u (side ``su``, neighbour vectors
    ``uvec``) and tangent at n; returns the new size.

    The direction u -> n is a difference of coordinates of size ``mag``, with an absolute
    error of about ``1e-16 * mag``: the tangency tolerance allows for it."""
    nxs, nys, ncor, nj, valid = nodes
    closed = state[1]
    rad = geo[2]
    if closed[n] or not valid[n]:
        return size
    dx, dy = nxs[n] - nxs[u], nys[n] - nys[u]
    if dx == 0.0 and dy == 0.0:
        return size
    mag = max(max(abs(nxs[n]), abs(nys[n])), max(abs(nxs[u]), abs(nys[u])))
    tol = (1e-12 * (abs(dx) + abs(dy)) + 1e-13 * mag) * rad
    if su != 0 and _side(dx, dy, uvec[0], uvec[1], uvec[2], uvec[3], tol) != su:
        return size  # not taut at u: the path would leave u's polygon on the other side
    sn = 0
    if ncor[n] >= 0:
        ax, ay, bx, by = _neighbours(nj[n], geo)
        sn = _side(dx, dy, ax, ay, bx, by, tol)
        if sn == 0:
            return size  # not tangent at n: a shortest path does not bend there
    gn = gu + math.sqrt(dx * dx + dy * dy)
    h = math.sqrt((nxs[n] - goal_xy[0]) ** 2 + (nys[n] - goal_xy[1]) ** 2)
    return _push(heap, size, gn + h, gn, n, u, sn)


@kernel(cache=True, inline="always")
def _in_wedge(px, py, su, uvec, margin):
    """Whether the point (px, py) (relative to u) may see a departure taut at u: within
    ``margin`` of the side ``su`` of both of u's polygon edges (always when su == 0)."""
    if su == 0:
        return True
    return (su * (px * uvec[1] - py * uvec[0]) >= -margin) and (su * (px * uvec[3] - py * uvec[2]) >= -margin)


@kernel(cache=True)
def _expand(u, nodes, corners, heap, size, state, goal_xy, geo):
    """Push the tangent successors of the closed node u and the goal; returns the new size.

    At a bend (``su != 0``) a departure must leave u's polygon neighbours on side ``su``:
    a wedge of directions ``2 pi / N`` wide. A corner is skipped when its circle lies outside
    the wedge, and a tangent from u to its circle when the nodes near the tangent point do."""
    nxs, nys, ncor, nj, valid = nodes
    cvx, cvy, cjlo, cstart, ccount = corners
    g, side = state[0], state[3]
    kc, ks, rad, nk = geo
    gu, su = g[u], side[u]
    cu = ncor[u]
    ju = nj[u] if cu >= 0 else 0
    step = 2.0 * math.pi / nk
    ux, uy = nxs[u], nys[u]
    uvec = _neighbours(ju, geo)
    edge = 2.0 * rad * math.sin(math.pi / nk)
    slack = 1e-12 * max(abs(ux), abs(uy)) * rad
    reach = rad * edge * (1.0 + 1e-9) + slack  # the circle's margin
    near = 1.5 * rad * step * edge * (1.0 + 1e-9) + slack  # a node's margin around its tangent point
    for c in range(len(cvx)):
        ex, ey = cvx[c] - ux, cvy[c] - uy
        if c == cu:
            for dj in (-1, 1):
                n = _node_of(c, ju + dj, cjlo, cstart, ccount, nk)
                if n >= 0:
                    size = _consider(u, n, gu, su, uvec, nodes, heap, size, state, goal_xy, geo)
            continue
        if not _in_wedge(ex, ey, su, uvec, reach):
            continue
        dist = math.sqrt(ex * ex + ey * ey)
        if dist <= rad * (1.0 + 1e-9):  # u inside the corner's circle: every node may follow
            for t in range(ccount[c]):
                size = _consider(u, cstart[c] + t, gu, su, uvec, nodes, heap, size, state, goal_xy, geo)
            continue
        sb = rad / dist
        cb = math.sqrt(max(0.0, 1.0 - sb * sb))
        for sgn in (-1.0, 1.0):
            # the tangent point: T - u = cb * (D rotated by sgn * asin(sb)), D = corner - u
            tx = cb * (cb * ex - sgn * sb * ey)
            ty = cb * (sgn * sb * ex + cb * ey)
            if not _in_wedge(tx, ty, su, uvec, near):
                continue
            jc = int(math.floor(math.atan2(ty - ey, tx - ex) / step + 0.5))
            for dj in (-1, 0, 1):
                n = _node_of(c, jc + dj, cjlo, cstart, ccount, nk)
                if n >= 0:
                    size = _consider(u, n, gu, su, uvec, nodes, heap, size, state, goal_xy, geo)
    return _consider(u, 1, gu, su, uvec, nodes, heap, size, state, goal_xy, geo)


@kernel(cache=True, nogil=True)
def astar_run(nodes, corners, geo, grid, r, delta, state, heap, size, counters, stamp, max_pops):
    """Run the lazy A* from node 0 to node 1 for at most ``max_pops`` pops.

    Parameters
    ----------
    nodes : tuple
        ``(x, y, corner, k_index, valid)`` per node; node 0 is the start, node 1 the goal
        (corner -1).
    corners : tuple
        ``(vx, vy, k_first, node_start, node_count)`` per corner.
    geo : tuple
        ``(cos, sin, circumradius, N)`` of the corner polygon K.
    grid : EdgeGrid
        The obstacle edges (:func:`bucket_edges`).
    r, delta : float
        Clearance and its ambiguity band (:func:`segment_code`).
    state : tuple
        ``(g, closed, parent, side)`` per node, updated in place.
    heap : tuple
        ``(f, g, node, parent, side)`` entry arrays, updated in place; ``size`` entries used.
    counters : ndarray of int64
        ``[expanded, popped, tag]``, updated in place.
    stamp : ndarray of int64
        Per-edge marks for :func:`segment_code`.
    max_pops : int

    Returns
    -------
    status : int
        FOUND (node 1 closed), NO_PATH (heap empty), RUNNING (``max_pops`` reached) or
        GROW (the heap needs more room before the next expansion).
    size : int
    """
    nxs, nys = nodes[0], nodes[1]
    g, closed, parent, side = state
    goal_xy = (nxs[1], nys[1])
    room = len(nxs) + 2
    if not closed[0]:
        if len(heap[0]) < room:
            return GROW, size
        g[0] = 0.0
        closed[0] = True
        parent[0] = -1
        side[0] = 0
        counters[0] += 1
        size = _expand(0, nodes, corners, heap, size, state, goal_xy, geo)
    pops = 0
    while size > 0:
        if pops >= max_pops:
            return RUNNING, size
        if len(heap[0]) - size < room:
            return GROW, size
        size = _pop(heap, size)
        pops += 1
        counters[1] += 1
        n, p = heap[2][size], heap[3][size]
        if closed[n]:
            continue
        counters[2] += 1
        code = segment_code(nxs[p], nys[p], nxs[n], nys[n], r, delta, grid, stamp, counters[2])
        if code != CLEAR:
            continue
        closed[n] = True
        g[n] = heap[1][size]
        parent[n] = p
        side[n] = heap[4][size]
        if n == 1:
            return FOUND, size
        counters[0] += 1
        size = _expand(n, nodes, corners, heap, size, state, goal_xy, geo)
    return NO_PATH, size
