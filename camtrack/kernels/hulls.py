"""Convex hulls proved far from a region, compiled: the planners' quick answer before the
exact queries of the proofs between samples (:func:`camtrack.validate.pieces.surely_clear`).

A hull (found from its points as a closed ring, or a segment, or a point) is *clear* of a
polygonal region at distance ``r`` when no edge of the region's boundary comes within
``r`` of it and the hull is not inside the region. Both are decided on the region's
bucketed edges (:class:`camtrack.kernels.edges.EdgeGrid`): the edges in the cells the
hull's box grown by ``r`` touches, each against every side of the hull (and, for a
polygon, an edge's endpoint inside the hull: a region's part within it), then the
containment of one hull vertex (:func:`camtrack.kernels.edges.point_inside`). A hull is
called clear only with ``CLEAR_MARGIN`` to spare, far above the rounding of these
distances, so that what it calls clear the exact query would too: it only saves work.
"""

from __future__ import annotations

import numpy as np

from camtrack.kernels.backend import kernel
from camtrack.kernels.edges import orient, point_inside, point_segment, segment_segment

__all__ = ["CLEAR_MARGIN", "point_hulls_clear", "point_hulls_distance"]

#: Distance (scene units) a hull must keep beyond ``r`` to be called clear.
CLEAR_MARGIN = 1e-7


@kernel(cache=True, inline="always")
def _inside_convex(px, py, xy, a, b):
    """Whether (px, py) is inside or on the convex ring ``xy[a:b]`` (closed: last = first)."""
    pos = neg = False
    for i in range(a, b - 1):
        o = orient(xy[i, 0], xy[i, 1], xy[i + 1, 0], xy[i + 1, 1], px, py)
        pos |= o > 0
        neg |= o < 0
    return not (pos and neg)


@kernel(cache=True, inline="always")
def _edge_distance(ax, ay, bx, by, xy, a, b):
    """Distance from the segment (ax, ay)-(bx, by) to the hull ``xy[a:b]``."""
    if b - a == 1:
        return point_segment(xy[a, 0], xy[a, 1], ax, ay, bx, by)
    if b - a >= 4 and _inside_convex(ax, ay, xy, a, b):
        return 0.0
    d = np.inf
    for i in range(a, b - 1):
        d = min(d, segment_segment(ax, ay, bx, by, xy[i, 0], xy[i, 1], xy[i + 1, 0], xy[i + 1, 1]))
    return d


@kernel(cache=True, inline="always")
def _nearest_edge(xy, a, b, r, stop, g):
    """The least distance from the hull ``xy[a:b]`` to the edges of ``g`` whose boxes meet the
    hull's box grown by ``r`` (inf if none): every edge within ``r`` of the hull is among
    them. The scan ends at the first distance at most ``stop``. An edge whose box is farther
    from the hull's box than the least distance found so far (by a relative 1e-9, far above
    rounding) is not measured: the boxes' distance is at most the edge's from the hull, so
    the least distance comes out the same."""
    hx0, hy0, hx1, hy1 = xy[a, 0], xy[a, 1], xy[a, 0], xy[a, 1]
    for i in range(a, b):
        hx0, hy0 = min(hx0, xy[i, 0]), min(hy0, xy[i, 1])
        hx1, hy1 = max(hx1, xy[i, 0]), max(hy1, xy[i, 1])
    x0, y0, x1, y1 = hx0 - r, hy0 - r, hx1 + r, hy1 + r
    ixa = max(0, int((x0 - g.x0) // g.cell))
    ixb = min(g.nx - 1, int((x1 - g.x0) // g.cell))
    iya = max(0, int((y0 - g.y0) // g.cell))
    iyb = min(g.ny - 1, int((y1 - g.y0) // g.cell))
    d = np.inf
    for iy in range(iya, iyb + 1):
        for ix in range(ixa, ixb + 1):
            c = iy * g.nx + ix
            for k in range(g.start[c], g.start[c + 1]):
                e = g.items[k]
                if g.bbox[e, 0] > x1 or g.bbox[e, 2] < x0 or g.bbox[e, 1] > y1 or g.bbox[e, 3] < y0:
                    continue
                bx = max(0.0, g.bbox[e, 0] - hx1, hx0 - g.bbox[e, 2])
                by = max(0.0, g.bbox[e, 1] - hy1, hy0 - g.bbox[e, 3])
                if bx * bx + by * by > d * d * (1.0 + 1e-9):  # far beyond rounding: it cannot be nearer
                    continue
                d = min(d, _edge_distance(g.edges[e, 0], g.edges[e, 1], g.edges[e, 2], g.edges[e, 3], xy, a, b))
                if d <= stop:
                    return d
    return d


@kernel(cache=True, inline="always")
def _hull_clear(xy, a, b, r, g):
    """Whether the hull ``xy[a:b]`` is farther than ``r`` from the region of ``g`` (the module
    docstring; ``r`` includes the margin)."""
    if b <= a or not np.isfinite(r) or point_inside(xy[a, 0], xy[a, 1], g) != 0:
        return False  # no hull, no finite distance, or a vertex inside (or too near to say)
    return _nearest_edge(xy, a, b, r, r, g) > r


@kernel(cache=True, inline="always")
def _convex_ring(pts, ring):
    """The convex hull of the points ``pts`` (P, 2) into ``ring`` (2 P + 1 rows), by Andrew's
    monotone chain: a closed counter-clockwise ring, or a segment's two ends, or one point;
    returns its number of rows."""
    m = len(pts)
    p = pts.copy()
    for i in range(1, m):  # insertion sort by x, then y
        j = i
        while j > 0 and (p[j, 0] < p[j - 1, 0] or (p[j, 0] == p[j - 1, 0] and p[j, 1] < p[j - 1, 1])):
            for c in range(2):
                p[j, c], p[j - 1, c] = p[j - 1, c], p[j, c]
            j -= 1
    if p[0, 0] == p[m - 1, 0] and p[0, 1] == p[m - 1, 1]:  # all one point
        ring[0] = p[0]
        return 1
    n = 0
    for i in range(m):  # the lower chain
        while n >= 2 and orient(ring[n - 2, 0], ring[n - 2, 1], ring[n - 1, 0], ring[n - 1, 1], p[i, 0], p[i, 1]) <= 0:
            n -= 1
        ring[n] = p[i]
        n += 1
    low = n + 1
    for i in range(m - 2, -1, -1):  # the upper chain, back to the first point
        while n >= low and orient(ring[n - 2, 0], ring[n - 2, 1], ring[n - 1, 0], ring[n - 1, 1], p[i, 0],
                                  p[i, 1]) <= 0:
            n -= 1
        ring[n] = p[i]
        n += 1
    return 2 if n <= 3 else n  # [a, b, a]: the segment ab


@kernel(cache=True, nogil=True)
def point_hulls_clear(pts, reach, g):
    """Which convex hulls of the point sets ``pts`` are clear of the region of ``g`` at their
    distance (module docstring), each hull found here (:func:`_convex_ring`) rather than
    built by shapely.

    Parameters
    ----------
    pts : ndarray, shape (H, P, 2)
    reach : ndarray, shape (H,)
    g : EdgeGrid

    Returns
    -------
    ndarray of bool, shape (H,)
        False too for a point set with a non-finite coordinate.
    """
    n, m = pts.shape[0], pts.shape[1]
    out = np.zeros(n, dtype=np.bool_)
    ring = np.empty((2 * m + 1, 2))
    for h in range(n):
        if not np.all(np.isfinite(pts[h])):
            continue
        k = _convex_ring(pts[h], ring)
        out[h] = _hull_clear(ring, 0, k, reach[h] + CLEAR_MARGIN, g)
    return out


@kernel(cache=True, inline="always")
def _hull_distance(xy, a, b, cap, g):
    """The distance from the hull ``xy[a:b]`` to the region of ``g``, at most ``cap``; 0 when a
    vertex is inside the region (or too near its boundary to say)."""
    if point_inside(xy[a, 0], xy[a, 1], g) != 0:
        return 0.0
    return min(cap, _nearest_edge(xy, a, b, cap, 0.0, g))


@kernel(cache=True, nogil=True)
def point_hulls_distance(pts, cap, g):
    """The distances from the convex hulls of the point sets ``pts`` to the region of ``g``,
    each at most ``cap`` (the edges farther need not be looked at): what ``shapely.distance``
    gives for the hull and the region, up to rounding, where it is below ``cap``.

    Parameters
    ----------
    pts : ndarray, shape (H, P, 2)
    cap : float
    g : EdgeGrid

    Returns
    -------
    ndarray, shape (H,)
        0 for a hull with a vertex inside the region or too near its boundary to say, and
        for a point set with a non-finite coordinate.
    """
    n, m = pts.shape[0], pts.shape[1]
    out = np.zeros(n)
    ring = np.empty((2 * m + 1, 2))
    for h in range(n):
        if not np.all(np.isfinite(pts[h])):
            continue
        k = _convex_ring(pts[h], ring)
        out[h] = _hull_distance(ring, 0, k, cap, g)
    return out
