"""Edge grids and the exact legality of a camera configuration, compiled.

Profiling BFP showed that the time went to Python and small-array overhead around the
shapely calls, not to geometry: a configuration costs ~100 us through numpy + shapely and
~0.2 us here. These kernels work on the obstacle polygons' edges (exact geometry, no
raster) and answer, for each configuration, one of the reason codes below, or
:data:`AMBIGUOUS` when the configuration lies within :data:`DELTA` of a decision boundary
(a disc touching an obstacle at exactly its radius, a cone grazing a corner). The callers
re-decide ambiguous configurations with shapely
(:meth:`camtrack.tracking.ExactChecker.compute`), so the answers are identical to the
shapely path in every case; in practice almost none are ambiguous.

Point-in-obstacle uses a uniform grid of cells (:class:`EdgeGrid`): a cell no edge crosses
is wholly inside or outside (known from its centre), and in a crossed cell the parity of
crossings on the segment from the point to the cell's centre flips the centre's answer.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
import shapely

from camtrack.kernels.backend import kernel
from camtrack.kernels.packs import camera_xy

__all__ = ["AMBIGUOUS", "BOUNDS", "COLLISION", "DELTA", "LEGAL", "N_REASONS", "OCCLUSION", "REASON_NAMES", "SPEED",
           "EdgeGrid", "classify", "classify_one", "clear_grid", "collision_code", "collision_codes", "cone_code",
           "edges_in_box", "min_dist", "near_boundary", "near_cells", "orient", "point_inside", "point_segment",
           "point_segment_distance", "segment_segment"]

#: Reason codes, in the order the checks run: the first failing check names a rejection.
LEGAL, BOUNDS, COLLISION, OCCLUSION, SPEED = 0, 1, 2, 3, 4
N_REASONS = 5
REASON_NAMES = ("legal", "bounds", "collision", "occlusion", "speed")
#: Code for "too close to a boundary to decide here": resolved by shapely.
AMBIGUOUS = 255
#: Width of the band around decision boundaries that is left to shapely (scene units).
DELTA = 1e-9


class EdgeGrid(NamedTuple):
    """The edges of a polygonal region, bucketed in a uniform grid of cells.

    Attributes
    ----------
    edges : ndarray, shape (E, 4)
        ``x1, y1, x2, y2`` of every ring edge of the region.
    bbox : ndarray, shape (E, 4)
        ``xmin, ymin, xmax, ymax`` of every edge.
    start, items : ndarray of int64
        CSR buckets: the edges crossing cell ``c`` are ``items[start[c]:start[c + 1]]``.
    inside : ndarray of int8, shape (nx * ny,)
        Whether each cell's centre is inside the region (1), outside (0), or too close to
        its boundary to say (-1).
    x0, y0, cell, nx, ny
        Grid geometry: cell ``(ix, iy)`` covers ``(x0, y0) + cell * [ix, ix + 1) x [iy, iy + 1)``.
    """

    edges: np.ndarray
    bbox: np.ndarray
    start: np.ndarray
    items: np.ndarray
    inside: np.ndarray
    x0: float
    y0: float
    cell: float
    nx: int
    ny: int

    @classmethod
    def empty(cls) -> EdgeGrid:
        z = np.zeros((0, 4))
        return cls(z, z, np.zeros(2, np.int64), np.zeros(0, np.int64), np.zeros(1, np.int8), 0.0, 0.0, 1.0, 1, 1)

    @classmethod
    def build(cls, geometry: shapely.Geometry | None, bounds: tuple[float, float, float, float], *,
              cells: int = 128) -> EdgeGrid:
        """Bucket the ring edges of ``geometry`` (polygons) over ``bounds`` in ``cells`` cells
        along the longer side."""
        if geometry is None or geometry.is_empty:
            return cls.empty()
        rings = shapely.get_rings(shapely.get_parts(geometry))
        segs = []
        for ring in rings:
            c = shapely.get_coordinates(ring)
            if len(c) >= 2:
                segs.append(np.hstack([c[:-1], c[1:]]))
        edges = np.vstack(segs) if segs else np.zeros((0, 4))
        xmin, ymin, xmax, ymax = bounds
        gx0, gy0, gx1, gy1 = shapely.total_bounds(geometry)
        x0, y0 = min(xmin, gx0) - 1e-6, min(ymin, gy0) - 1e-6
        x1, y1 = max(xmax, gx1) + 1e-6, max(ymax, gy1) + 1e-6
        cell = max(x1 - x0, y1 - y0) / cells
        nx = max(1, int(math.ceil((x1 - x0) / cell)))
        ny = max(1, int(math.ceil((y1 - y0) / cell)))
        bb = np.column_stack([np.minimum(edges[:, 0], edges[:, 2]), np.minimum(edges[:, 1], edges[:, 3]),
                              np.maximum(edges[:, 0], edges[:, 2]), np.maximum(edges[:, 1], edges[:, 3])])
        pad = 1e-7 * cell
        ix0 = np.clip(((bb[:, 0] - pad - x0) // cell).astype(np.int64), 0, nx - 1)
        iy0 = np.clip(((bb[:, 1] - pad - y0) // cell).astype(np.int64), 0, ny - 1)
        ix1 = np.clip(((bb[:, 2] + pad - x0) // cell).astype(np.int64), 0, nx - 1)
        iy1 = np.clip(((bb[:, 3] + pad - y0) // cell).astype(np.int64), 0, ny - 1)
        start, items = _bucket(ix0, iy0, ix1, iy1, nx, ny)
        px = np.tile(x0 + (np.arange(nx) + 0.5) * cell, ny)
        py = np.repeat(y0 + (np.arange(ny) + 0.5) * cell, nx)
        shapely.prepare(geometry)
        inside = shapely.contains_xy(geometry, px, py).astype(np.int8)
        crossed = np.nonzero(np.diff(start) > 0)[0]
        if len(crossed):
            near = near_boundary(px[crossed], py[crossed], crossed, start, items, edges, 1e3 * DELTA)
            inside[crossed[near]] = -1
        return cls(edges, bb, start, items, inside, float(x0), float(y0), float(cell), int(nx), int(ny))

    def near(self, x: float, y: float, radius: float) -> np.ndarray:
        """Indices (m,) of edges whose bounding box is within ``radius`` of (x, y)."""
        b = self.bbox
        return np.nonzero((b[:, 0] <= x + radius) & (b[:, 2] >= x - radius)
                          & (b[:, 1] <= y + radius) & (b[:, 3] >= y - radius))[0].astype(np.int64)

    def near_many(self, x: np.ndarray, y: np.ndarray, radius: float) -> tuple[np.ndarray, np.ndarray]:
        """:meth:`near` of many points at once, as CSR lists.

        Parameters
        ----------
        x, y : ndarray, shape (K,)

        Returns
        -------
        offs : ndarray of int64, shape (K + 1,)
        items : ndarray of int64
            ``items[offs[q]:offs[q + 1]]`` is ``near(x[q], y[q], radius)``, in its order.
        """
        x = np.asarray(x, dtype=float).reshape(-1, 1)
        y = np.asarray(y, dtype=float).reshape(-1, 1)
        b = self.bbox
        rows_per = max(1, 4_000_000 // max(len(b), 1))  # at most a few MB of booleans at once
        offs = [np.zeros(1, np.int64)]
        items = []
        for a in range(0, len(x), rows_per):
            xa, ya = x[a:a + rows_per], y[a:a + rows_per]
            rows, cols = np.nonzero((b[:, 0] <= xa + radius) & (b[:, 2] >= xa - radius)
                                    & (b[:, 1] <= ya + radius) & (b[:, 3] >= ya - radius))
            offs.append(offs[-1][-1] + np.cumsum(np.bincount(rows, minlength=len(xa))))
            items.append(cols.astype(np.int64))
        return np.concatenate(offs), (np.concatenate(items) if items else np.zeros(0, np.int64))


@kernel(cache=True, nogil=True)
def _bucket(ix0, iy0, ix1, iy1, nx, ny):
    counts = np.zeros(nx * ny + 1, np.int64)
    for e in range(len(ix0)):
        for iy in range(iy0[e], iy1[e] + 1):
            for ix in range(ix0[e], ix1[e] + 1):
                counts[iy * nx + ix + 1] += 1
    start = np.cumsum(counts)
    fill = start[:-1].copy()
    items = np.empty(start[-1], np.int64)
    for e in range(len(ix0)):
        for iy in range(iy0[e], iy1[e] + 1):
            for ix in range(ix0[e], ix1[e] + 1):
                c = iy * nx + ix
                items[fill[c]] = e
                fill[c] += 1
    return start, items


# ---------------------------------------------------------------------- primitives
@kernel(cache=True, inline="always")
def point_segment(px, py, ax, ay, bx, by):
    """Distance from point p to segment ab."""
    dx, dy = bx - ax, by - ay
    L = dx * dx + dy * dy
    if L > 0.0:
        t = ((px - ax) * dx + (py - ay) * dy) / L
        t = min(1.0, max(0.0, t))
    else:
        t = 0.0
    qx, qy = ax + t * dx - px, ay + t * dy - py
    return math.sqrt(qx * qx + qy * qy)


@kernel(cache=True, nogil=True, inline="always")
def point_segment_distance(px, py, ax, ay, bx, by):
    """Distance from (px, py) to the segment (ax, ay)-(bx, by): GEOS's
    ``Distance::pointToSegment``, operation for operation, so the same double as
    ``shapely.distance`` gives for a point and a two-point line."""
    if ax == bx and ay == by:
        return math.sqrt((px - ax) * (px - ax) + (py - ay) * (py - ay))
    len2 = (bx - ax) * (bx - ax) + (by - ay) * (by - ay)
    r = ((px - ax) * (bx - ax) + (py - ay) * (by - ay)) / len2
    if r <= 0.0:
        return math.sqrt((px - ax) * (px - ax) + (py - ay) * (py - ay))
    if r >= 1.0:
        return math.sqrt((px - bx) * (px - bx) + (py - by) * (py - by))
    s = ((ay - py) * (bx - ax) - (ax - px) * (by - ay)) / len2
    return abs(s) * math.sqrt(len2)


@kernel(cache=True)
def near_boundary(px, py, cells, start, items, edges, tol):
    """Whether each cell centre (px[a], py[a]) (n,) is nearer than ``tol`` to an edge bucketed
    in its cell ``cells[a]``: to the region's boundary, for ``tol`` far below the cell's size
    (an edge that near the centre crosses the cell). The distance is GEOS's
    (:func:`point_segment_distance`), so the answers are ``shapely.distance``'s."""
    n = len(px)
    out = np.zeros(n, np.bool_)
    for a in range(n):
        c = cells[a]
        for k in range(start[c], start[c + 1]):
            e = items[k]
            if point_segment_distance(px[a], py[a], edges[e, 0], edges[e, 1], edges[e, 2], edges[e, 3]) < tol:
                out[a] = True
                break
    return out


@kernel(cache=True, inline="always")
def orient(ax, ay, bx, by, cx, cy):
    """Twice the signed area of triangle abc (> 0 counter-clockwise)."""
    return (bx - ax) * (cy - ay) - (by - ay) * (cx - ax)


@kernel(cache=True)
def segment_segment(ax, ay, bx, by, cx, cy, dx, dy):
    """Distance between segments ab and cd; 0 if they cross."""
    o1 = orient(ax, ay, bx, by, cx, cy)
    o2 = orient(ax, ay, bx, by, dx, dy)
    o3 = orient(cx, cy, dx, dy, ax, ay)
    o4 = orient(cx, cy, dx, dy, bx, by)
    if ((o1 > 0 and o2 < 0) or (o1 < 0 and o2 > 0)) and ((o3 > 0 and o4 < 0) or (o3 < 0 and o4 > 0)):
        return 0.0
    return min(min(point_segment(ax, ay, cx, cy, dx, dy), point_segment(bx, by, cx, cy, dx, dy)),
               min(point_segment(cx, cy, ax, ay, bx, by), point_segment(dx, dy, ax, ay, bx, by)))


@kernel(cache=True)
def _inside(px, py, g):
    """1 inside the region of grid ``g``, 0 outside, -1 too close to its boundary to say."""
    ix = int((px - g.x0) // g.cell)
    iy = int((py - g.y0) // g.cell)
    if ix < 0 or iy < 0 or ix >= g.nx or iy >= g.ny:
        return 0
    c = iy * g.nx + ix
    if g.start[c] == g.start[c + 1]:
        return g.inside[c]
    flag = g.inside[c]
    if flag < 0:
        return -1
    qx = g.x0 + (ix + 0.5) * g.cell
    qy = g.y0 + (iy + 0.5) * g.cell
    odd = 0
    for k in range(g.start[c], g.start[c + 1]):
        e = g.items[k]
        ax, ay, bx, by = g.edges[e, 0], g.edges[e, 1], g.edges[e, 2], g.edges[e, 3]
        d = segment_segment(px, py, qx, qy, ax, ay, bx, by)
        if d > DELTA:
            continue
        o1 = orient(px, py, qx, qy, ax, ay)
        o2 = orient(px, py, qx, qy, bx, by)
        o3 = orient(ax, ay, bx, by, px, py)
        o4 = orient(ax, ay, bx, by, qx, qy)
        lpq = math.sqrt((qx - px) ** 2 + (qy - py) ** 2)
        lab = math.sqrt((bx - ax) ** 2 + (by - ay) ** 2)
        tol1 = DELTA * lpq
        tol2 = DELTA * lab
        if abs(o1) <= tol1 or abs(o2) <= tol1 or abs(o3) <= tol2 or abs(o4) <= tol2:
            return -1
        odd ^= 1
    return flag ^ odd


@kernel(cache=True, inline="always")
def point_inside(px, py, g):
    """1 when (px, py) is inside the region of grid ``g``, 0 outside, -1 too close to its
    boundary to say."""
    return _inside(px, py, g)


@kernel(cache=True, inline="always")
def _inside_code(px, py, g, inside):
    """``inside`` for a point inside the region of grid ``g``, LEGAL outside, AMBIGUOUS too
    close to its boundary to say (:func:`_inside`)."""
    ins = _inside(px, py, g)
    if ins < 0:
        return AMBIGUOUS
    return inside if ins == 1 else LEGAL


@kernel(cache=True)
def min_dist(px, py, radius, g):
    """Distance from (px, py) to the nearest edge of ``g`` within ``radius`` (``inf`` when none is)."""
    best = np.inf
    ixa = max(0, int((px - radius - g.x0) // g.cell))
    ixb = min(g.nx - 1, int((px + radius - g.x0) // g.cell))
    iya = max(0, int((py - radius - g.y0) // g.cell))
    iyb = min(g.ny - 1, int((py + radius - g.y0) // g.cell))
    for iy in range(iya, iyb + 1):
        for ix in range(ixa, ixb + 1):
            c = iy * g.nx + ix
            for k in range(g.start[c], g.start[c + 1]):
                e = g.items[k]
                d = point_segment(px, py, g.edges[e, 0], g.edges[e, 1], g.edges[e, 2], g.edges[e, 3])
                if d < best:
                    best = d
    return best


@kernel(cache=True)
def _clip_hits(ax, ay, bx, by, tx, ty, delta):
    """Whether segment ab meets the triangle t (3, 2) shrunk inward by ``delta``."""
    area = orient(tx[0], ty[0], tx[1], ty[1], tx[2], ty[2])
    if area == 0.0:
        return False
    s = 1.0 if area > 0 else -1.0
    t0, t1 = 0.0, 1.0
    for i in range(3):
        j = (i + 1) % 3
        ex, ey = tx[j] - tx[i], ty[j] - ty[i]
        nxn, nyn = -ey * s, ex * s  # inward normal
        nl = math.sqrt(nxn * nxn + nyn * nyn)
        # constraint: n . (p - t_i) >= delta * |n|
        fa = nxn * (ax - tx[i]) + nyn * (ay - ty[i]) - delta * nl
        fb = nxn * (bx - tx[i]) + nyn * (by - ty[i]) - delta * nl
        if fa < 0 and fb < 0:
            return False
        if fa < 0:
            t0 = max(t0, fa / (fa - fb))
        elif fb < 0:
            t1 = min(t1, fa / (fa - fb))
        if t0 > t1:
            return False
    return True


@kernel(cache=True, inline="always")
def edges_in_box(g, candidates, x0, y0, x1, y1, out):
    """Write to ``out`` the edges among ``candidates`` whose bounding box meets
    [x0, x1] x [y0, y1]; return how many."""
    n = 0
    for q in range(len(candidates)):
        e = candidates[q]
        if g.bbox[e, 0] <= x1 and g.bbox[e, 2] >= x0 and g.bbox[e, 1] <= y1 and g.bbox[e, 3] >= y0:
            out[n] = e
            n += 1
    return n


# ---------------------------------------------------------------------- classification
@kernel(cache=True)
def _occlusion(cx, cy, tx, ty, width, v, v_local, n_local, tri_x, tri_y):
    """OCCLUSION, LEGAL or AMBIGUOUS: the visibility cone against the view-blocking edges."""
    dx, dy = tx - cx, ty - cy
    norm = math.sqrt(dx * dx + dy * dy)
    if norm <= 0.0:
        return AMBIGUOUS
    ox, oy = -dy / norm * (width / 2), dx / norm * (width / 2)
    tri_x[0], tri_y[0] = cx, cy
    tri_x[1], tri_y[1] = tx + ox, ty + oy
    tri_x[2], tri_y[2] = tx - ox, ty - oy
    bx0 = min(tri_x[0], min(tri_x[1], tri_x[2])) - 2 * DELTA
    bx1 = max(tri_x[0], max(tri_x[1], tri_x[2])) + 2 * DELTA
    by0 = min(tri_y[0], min(tri_y[1], tri_y[2])) - 2 * DELTA
    by1 = max(tri_y[0], max(tri_y[1], tri_y[2])) + 2 * DELTA
    flat = orient(tri_x[0], tri_y[0], tri_x[1], tri_y[1], tri_x[2], tri_y[2]) == 0.0
    unsure = False
    for k in range(n_local):
        e = v_local[k]
        if v.bbox[e, 0] > bx1 or v.bbox[e, 2] < bx0 or v.bbox[e, 1] > by1 or v.bbox[e, 3] < by0:
            continue
        ax, ay, ex, ey = v.edges[e, 0], v.edges[e, 1], v.edges[e, 2], v.edges[e, 3]
        if flat:  # no area: the clips say nothing, the distance decides
            dmin = min(segment_segment(ax, ay, ex, ey, tri_x[0], tri_y[0], tri_x[1], tri_y[1]),
                       min(segment_segment(ax, ay, ex, ey, tri_x[1], tri_y[1], tri_x[2], tri_y[2]),
                           segment_segment(ax, ay, ex, ey, tri_x[2], tri_y[2], tri_x[0], tri_y[0])))
            unsure = unsure or dmin <= 4 * DELTA
            continue
        # the triangle grown by 4 DELTA holds every point within 4 DELTA of it, and the one
        # shrunk by DELTA lies inside it: an edge missing the grown one neither hits nor is
        # near (no distances needed); one meeting it hits or leaves the cone unsure
        if not _clip_hits(ax, ay, ex, ey, tri_x, tri_y, -4 * DELTA):
            continue
        if _clip_hits(ax, ay, ex, ey, tri_x, tri_y, DELTA):
            return OCCLUSION
        unsure = True
    if unsure:
        return AMBIGUOUS
    # no edge meets the cone: it is wholly inside or outside the view region
    return _inside_code(cx, cy, v, OCCLUSION)


@kernel(cache=True)
def cone_code(cx, cy, tx, ty, width, v, v_local, n_local, tri_x, tri_y):
    """OCCLUSION, LEGAL or AMBIGUOUS: one visibility cone (apex (cx, cy), base of ``width``
    centred on (tx, ty)) against the view-blocking edges ``v_local[:n_local]`` of ``v``;
    what :func:`classify_one` decides for a camera in bounds and clear of collision."""
    return _occlusion(cx, cy, tx, ty, width, v, v_local, n_local, tri_x, tri_y)


@kernel(cache=True, inline="always")
def collision_code(cx, cy, radius, m):
    """COLLISION, LEGAL or AMBIGUOUS: the camera disc against the motion-blocking edges
    (distance against the radius, and containment)."""
    if len(m.edges):
        d = min_dist(cx, cy, radius + 2 * DELTA, m)
        if d < radius - DELTA:
            return COLLISION
        if d <= radius + DELTA:
            return AMBIGUOUS
        return _inside_code(cx, cy, m, COLLISION)
    return LEGAL


@kernel(cache=True, nogil=True)
def collision_codes(cx, cy, radius, m):
    """COLLISION, LEGAL or AMBIGUOUS (n,) uint8 of cameras at (cx, cy) (n,) in bounds: the
    collision test of :func:`classify_one` alone, for cameras whose occlusion is decided
    elsewhere."""
    n = len(cx)
    out = np.empty(n, np.uint8)
    for a in range(n):
        out[a] = collision_code(cx[a], cy[a], radius, m)
    return out


@kernel(cache=True)
def classify_one(cx, cy, tx, ty, inr, lim, m, v, v_local, n_local, tri_x, tri_y):
    """Reason code of one camera at (cx, cy) looking at the target (tx, ty).

    ``inr`` is the parameter-bounds test, ``lim`` the :class:`~camtrack.kernels.packs.Limits`,
    ``m`` / ``v`` the motion- and view-blocking edge grids, ``v_local[:n_local]`` the view
    edges that may meet this cone, ``tri_x`` / ``tri_y`` scratch arrays of 3.
    """
    if not inr:
        return BOUNDS
    radius, b = lim.radius, lim.bounds
    slack = min(min(cx - radius - b[0], b[2] - cx - radius), min(cy - radius - b[1], b[3] - cy - radius))
    if slack < -DELTA:
        return BOUNDS
    if slack <= DELTA:
        return AMBIGUOUS
    code = collision_code(cx, cy, radius, m)
    if code != LEGAL:
        return code
    if len(v.edges):
        return _occlusion(cx, cy, tx, ty, lim.width, v, v_local, n_local, tri_x, tri_y)
    return LEGAL


@kernel(cache=True, nogil=True)
def classify(tx, ty, theta, phi, l, inr, lim, m, v, v_local):
    """Reason codes (n,) uint8 of camera configurations, or AMBIGUOUS.

    Parameters
    ----------
    tx, ty, theta : ndarray, shape (n,)
        The target's pose at each configuration's time slice.
    phi, l : ndarray, shape (n,)
    inr : ndarray of bool, shape (n,)
        The parameter-bounds test, computed by the caller exactly as the shapely path does.
    lim : Limits
    m, v : EdgeGrid
        Motion- and view-blocking edges.
    v_local : ndarray of int64
        The view edges that may meet these cones.
    """
    n = len(phi)
    out = np.zeros(n, np.uint8)
    tri_x = np.empty(3)
    tri_y = np.empty(3)
    for a in range(n):
        cx, cy = camera_xy(tx[a], ty[a], theta[a], phi[a], l[a])
        out[a] = classify_one(cx, cy, tx[a], ty[a], inr[a], lim, m, v, v_local, len(v_local), tri_x, tri_y)
    return out


# ---------------------------------------------------------------------- clearance of points
def near_cells(grid: EdgeGrid, radius: float) -> np.ndarray:
    """Cells (nx * ny,) uint8 within ``radius`` (in whole cells) of a cell some edge crosses."""
    nx, ny = grid.nx, grid.ny
    crossed = (np.diff(grid.start) > 0).reshape(ny, nx)
    kc = int(math.ceil((radius + 2 * DELTA) / grid.cell))
    out = np.zeros((ny + 2 * kc, nx + 2 * kc), dtype=bool)
    for dy in range(-kc, kc + 1):
        for dx in range(-kc, kc + 1):
            out[kc + dy: kc + dy + ny, kc + dx: kc + dx + nx] |= crossed
    return out[kc: kc + ny, kc: kc + nx].reshape(-1).astype(np.uint8)


@kernel(cache=True, inline="always")
def _clear_one(x, y, clearance, near, g):
    ix = int((x - g.x0) // g.cell)
    iy = int((y - g.y0) // g.cell)
    if ix < 0 or iy < 0 or ix >= g.nx or iy >= g.ny:
        return 0
    c = iy * g.nx + ix
    if not near[c]:
        f = g.inside[c]
        return 1 if f == 1 else (AMBIGUOUS if f < 0 else 0)
    if clearance > 0:
        d = min_dist(x, y, clearance + 2 * DELTA, g)
        if d < clearance - DELTA:
            return 1
        if d <= clearance + DELTA:
            return AMBIGUOUS
    ins = _inside(x, y, g)
    return AMBIGUOUS if ins < 0 else ins


@kernel(cache=True, nogil=True)
def clear_grid(xs, ys, clearance, near, g):
    """For the grid of centres ``xs`` x ``ys``, shape (len(ys), len(xs)): 0 where a centre is at
    least ``clearance`` from the region of ``g`` and outside it, 1 where closer or inside,
    AMBIGUOUS within ``DELTA`` of the decision. ``near`` is :func:`near_cells` of ``g``."""
    out = np.zeros((len(ys), len(xs)), np.uint8)
    for r in range(len(ys)):
        for c in range(len(xs)):
            out[r, c] = _clear_one(xs[c], ys[r], clearance, near, g)
    return out
