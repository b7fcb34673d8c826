"""Compiled legality kernels: the exact checks of :mod:`camtrack.validity`, decided fast.

Profiling BFP showed that the time went to Python and small-array overhead around the
shapely calls, not to geometry: a configuration costs ~100 us through numpy + shapely and
~0.2 us here. The kernels work on the obstacle polygons' edges (exact geometry, no raster)
and answer, for each configuration, one of the reason codes of
:class:`camtrack.validity.Reason` or :data:`AMBIGUOUS` when the configuration lies within
``DELTA`` of a decision boundary (a disc touching an obstacle at exactly ``radius``, a cone
grazing a corner). Ambiguous configurations are re-decided by the shapely code path, so the
answers are identical to :meth:`ValidityChecker.compute` in every case, including
boundaries; in practice almost none are ambiguous.

Point-in-obstacle uses a uniform grid of cells: a cell no edge crosses is wholly inside or
outside (known from its centre), and in a crossed cell the parity of crossings on the
segment from the point to the cell's centre flips the centre's answer.
"""

from __future__ import annotations

import heapq
import math
from dataclasses import dataclass

import numba as nb
import numpy as np
import shapely

__all__ = ["AMBIGUOUS", "DELTA", "EdgeGrid", "classify"]

#: Reason code for "too close to a boundary to decide here": resolved by shapely.
AMBIGUOUS = 255
#: Width of the band around decision boundaries that is left to shapely (scene units).
DELTA = 1e-9

_LEGAL, _BOUNDS, _COLLISION, _OCCLUSION = 0, 1, 2, 3


@dataclass(frozen=True, eq=False)
class EdgeGrid:
    """The edges of a polygonal region, bucketed in a uniform grid of cells.

    Attributes
    ----------
    edges : ndarray, shape (E, 4)
        ``x1, y1, x2, y2`` of every ring edge of the region.
    start, items : ndarray of int64
        CSR buckets: the edges crossing cell ``c`` are ``items[start[c]:start[c + 1]]``.
    inside : ndarray of int8, shape (nx * ny,)
        Whether each cell's centre is inside the region (1), outside (0), or too close to
        its boundary to say (-1).
    origin, cell, shape
        Grid geometry: cell ``(ix, iy)`` covers ``origin + cell * [ix, ix + 1) x [iy, iy + 1)``.
    """

    edges: np.ndarray
    start: np.ndarray
    items: np.ndarray
    inside: np.ndarray
    origin: tuple[float, float]
    cell: float
    shape: tuple[int, int]
    bbox: np.ndarray  # (E, 4) xmin, ymin, xmax, ymax of every edge

    @classmethod
    def empty(cls) -> EdgeGrid:
        z = np.zeros((0, 4))
        return cls(z, np.zeros(2, np.int64), np.zeros(0, np.int64), np.zeros(1, np.int8), (0.0, 0.0), 1.0, (1, 1), z)

    @classmethod
    def build(cls, geometry: shapely.Geometry | None, bounds: tuple[float, float, float, float], *,
              cells: int = 128) -> EdgeGrid:
        """Bucket the ring edges of ``geometry`` (polygons) over ``bounds``."""
        if geometry is None or geometry.is_empty:
            return cls.empty()
        polys = shapely.get_parts(geometry)
        rings = shapely.get_rings(polys)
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
        cx = x0 + (np.arange(nx) + 0.5) * cell
        cy = y0 + (np.arange(ny) + 0.5) * cell
        px = np.tile(cx, ny)
        py = np.repeat(cy, nx)
        shapely.prepare(geometry)
        inside = shapely.contains_xy(geometry, px, py).astype(np.int8)
        crossed = np.nonzero(np.diff(start) > 0)[0]
        if len(crossed):
            d = shapely.distance(shapely.boundary(geometry), shapely.points(px[crossed], py[crossed]))
            inside[crossed[d < 1e3 * DELTA]] = -1
        return cls(edges, start, items, inside, (x0, y0), cell, (nx, ny), bb)

    def near(self, x: float, y: float, radius: float) -> np.ndarray:
        """Indices (m,) of edges whose bounding box is within ``radius`` of (x, y)."""
        b = self.bbox
        return np.nonzero((b[:, 0] <= x + radius) & (b[:, 2] >= x - radius)
                          & (b[:, 1] <= y + radius) & (b[:, 3] >= y - radius))[0].astype(np.int64)


@nb.njit(cache=True, nogil=True)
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


@nb.njit(cache=True, inline="always")
def _pseg(px, py, ax, ay, bx, by):
    dx, dy = bx - ax, by - ay
    L = dx * dx + dy * dy
    if L > 0.0:
        t = ((px - ax) * dx + (py - ay) * dy) / L
        t = min(1.0, max(0.0, t))
    else:
        t = 0.0
    qx, qy = ax + t * dx - px, ay + t * dy - py
    return math.sqrt(qx * qx + qy * qy)


@nb.njit(cache=True, inline="always")
def _orient(ax, ay, bx, by, cx, cy):
    return (bx - ax) * (cy - ay) - (by - ay) * (cx - ax)


@nb.njit(cache=True)
def _segseg(ax, ay, bx, by, cx, cy, dx, dy):
    """(distance, robust): distance between segments ab and cd; 0 if they cross."""
    o1 = _orient(ax, ay, bx, by, cx, cy)
    o2 = _orient(ax, ay, bx, by, dx, dy)
    o3 = _orient(cx, cy, dx, dy, ax, ay)
    o4 = _orient(cx, cy, dx, dy, bx, by)
    if ((o1 > 0 and o2 < 0) or (o1 < 0 and o2 > 0)) and ((o3 > 0 and o4 < 0) or (o3 < 0 and o4 > 0)):
        return 0.0
    return min(min(_pseg(ax, ay, cx, cy, dx, dy), _pseg(bx, by, cx, cy, dx, dy)),
               min(_pseg(cx, cy, ax, ay, bx, by), _pseg(dx, dy, ax, ay, bx, by)))


@nb.njit(cache=True)
def _inside(px, py, edges, start, items, inside, x0, y0, cell, nx, ny):
    """1 inside the region, 0 outside, -1 too close to its boundary to say."""
    ix = int((px - x0) // cell)
    iy = int((py - y0) // cell)
    if ix < 0 or iy < 0 or ix >= nx or iy >= ny:
        return 0
    c = iy * nx + ix
    if start[c] == start[c + 1]:
        return inside[c]
    flag = inside[c]
    if flag < 0:
        return -1
    qx = x0 + (ix + 0.5) * cell
    qy = y0 + (iy + 0.5) * cell
    odd = 0
    for k in range(start[c], start[c + 1]):
        e = items[k]
        ax, ay, bx, by = edges[e, 0], edges[e, 1], edges[e, 2], edges[e, 3]
        d = _segseg(px, py, qx, qy, ax, ay, bx, by)
        if d > DELTA:
            continue
        o1 = _orient(px, py, qx, qy, ax, ay)
        o2 = _orient(px, py, qx, qy, bx, by)
        o3 = _orient(ax, ay, bx, by, px, py)
        o4 = _orient(ax, ay, bx, by, qx, qy)
        lpq = math.sqrt((qx - px) ** 2 + (qy - py) ** 2)
        lab = math.sqrt((bx - ax) ** 2 + (by - ay) ** 2)
        tol1 = DELTA * lpq
        tol2 = DELTA * lab
        if abs(o1) <= tol1 or abs(o2) <= tol1 or abs(o3) <= tol2 or abs(o4) <= tol2:
            return -1
        odd ^= 1
    return flag ^ odd


@nb.njit(cache=True)
def _min_dist(px, py, radius, edges, start, items, x0, y0, cell, nx, ny):
    """Distance to the nearest edge within ``radius`` (or ``inf`` when none is)."""
    best = np.inf
    ixa = max(0, int((px - radius - x0) // cell))
    ixb = min(nx - 1, int((px + radius - x0) // cell))
    iya = max(0, int((py - radius - y0) // cell))
    iyb = min(ny - 1, int((py + radius - y0) // cell))
    for iy in range(iya, iyb + 1):
        for ix in range(ixa, ixb + 1):
            c = iy * nx + ix
            for k in range(start[c], start[c + 1]):
                e = items[k]
                d = _pseg(px, py, edges[e, 0], edges[e, 1], edges[e, 2], edges[e, 3])
                if d < best:
                    best = d
    return best


@nb.njit(cache=True)
def _clip_hits(ax, ay, bx, by, tx, ty, delta):
    """Whether segment ab meets the triangle t (3, 2) shrunk inward by ``delta``."""
    area = _orient(tx[0], ty[0], tx[1], ty[1], tx[2], ty[2])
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


@nb.njit(cache=True, inline="always")
def _in_range(phi, l, phi0, half, l_min, l_max):
    """The parameter bounds, exactly as :meth:`TrackingSpace.in_range` computes them."""
    return (abs(phi - phi0) <= half + 1e-12) and (l >= l_min - 1e-12) and (l <= l_max + 1e-12)


@nb.njit(cache=True, inline="always")
def _edges_in_box(v_bbox, v_all, x0, y0, x1, y1, out):
    """Write to ``out`` the edges of ``v_all`` whose bounding box meets [x0, x1] x [y0, y1]; return how many."""
    n = 0
    for q in range(len(v_all)):
        e = v_all[q]
        if v_bbox[e, 0] <= x1 and v_bbox[e, 2] >= x0 and v_bbox[e, 1] <= y1 and v_bbox[e, 3] >= y0:
            out[n] = e
            n += 1
    return n


@nb.njit(cache=True)
def _classify_one(cx, cy, tx, ty, in_range, bounds, radius, width,
                  m_edges, m_start, m_items, m_inside, m_x0, m_y0, m_cell, m_nx, m_ny,
                  v_edges, v_bbox, v_local, n_local, v_start, v_items, v_inside, v_x0, v_y0, v_cell, v_nx, v_ny,
                  tri_x, tri_y):
    """Reason code of one camera at (cx, cy) looking at the target (tx, ty)."""
    if not in_range:
        return _BOUNDS
    slack = min(min(cx - radius - bounds[0], bounds[2] - cx - radius),
                min(cy - radius - bounds[1], bounds[3] - cy - radius))
    if slack < -DELTA:
        return _BOUNDS
    if slack <= DELTA:
        return AMBIGUOUS
    # collision: distance to motion-blocking edges against the radius, and containment
    if len(m_edges):
        d = _min_dist(cx, cy, radius + 2 * DELTA, m_edges, m_start, m_items, m_x0, m_y0, m_cell, m_nx, m_ny)
        if d < radius - DELTA:
            return _COLLISION
        if d <= radius + DELTA:
            return AMBIGUOUS
        ins = _inside(cx, cy, m_edges, m_start, m_items, m_inside, m_x0, m_y0, m_cell, m_nx, m_ny)
        if ins < 0:
            return AMBIGUOUS
        if ins == 1:
            return _COLLISION
    # occlusion: the visibility cone against view-blocking edges
    if len(v_edges):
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
        unsure = False
        for k in range(n_local):
            e = v_local[k]
            if v_bbox[e, 0] > bx1 or v_bbox[e, 2] < bx0 or v_bbox[e, 1] > by1 or v_bbox[e, 3] < by0:
                continue
            ax, ay, ex, ey = v_edges[e, 0], v_edges[e, 1], v_edges[e, 2], v_edges[e, 3]
            if _clip_hits(ax, ay, ex, ey, tri_x, tri_y, DELTA):
                return _OCCLUSION
            if not unsure:
                dmin = min(_segseg(ax, ay, ex, ey, tri_x[0], tri_y[0], tri_x[1], tri_y[1]),
                           min(_segseg(ax, ay, ex, ey, tri_x[1], tri_y[1], tri_x[2], tri_y[2]),
                               _segseg(ax, ay, ex, ey, tri_x[2], tri_y[2], tri_x[0], tri_y[0])))
                if dmin <= 4 * DELTA or _clip_hits(ax, ay, ex, ey, tri_x, tri_y, -4 * DELTA):
                    unsure = True
        if unsure:
            return AMBIGUOUS
        # no edge meets the cone: it is wholly inside or outside the view region
        ins = _inside(cx, cy, v_edges, v_start, v_items, v_inside, v_x0, v_y0, v_cell, v_nx, v_ny)
        if ins < 0:
            return AMBIGUOUS
        if ins == 1:
            return _OCCLUSION
    return _LEGAL


@nb.njit(cache=True, nogil=True)
def classify(tx, ty, theta, phi, l, in_range, bounds, radius, width,
             m_edges, m_start, m_items, m_inside, m_x0, m_y0, m_cell, m_nx, m_ny,
             v_edges, v_bbox, v_local, v_start, v_items, v_inside, v_x0, v_y0, v_cell, v_nx, v_ny):
    """Reason codes (n,) uint8 for camera configurations, or AMBIGUOUS.

    Parameters
    ----------
    tx, ty, theta : ndarray, shape (n,)
        The target's pose at each configuration's time slice.
    phi, l : ndarray, shape (n,)
    in_range : ndarray of bool, shape (n,)
        The parameter-bounds test, computed by the caller exactly as the shapely path does.
    bounds : ndarray, shape (4,)
    radius : float
        Camera radius plus the planner's margin ``EPS``.
    width : float
        The must-see width.
    m_* : the motion-blocking :class:`EdgeGrid`; ``v_*`` the view-blocking one, with
        ``v_local`` the indices of the view edges that may meet these cones.
    """
    n = len(phi)
    out = np.zeros(n, np.uint8)
    tri_x = np.empty(3)
    tri_y = np.empty(3)
    for a in range(n):
        b = theta[a] + math.pi + phi[a]
        cx = tx[a] + l[a] * math.cos(b)
        cy = ty[a] + l[a] * math.sin(b)
        out[a] = _classify_one(cx, cy, tx[a], ty[a], in_range[a], bounds, radius, width,
                               m_edges, m_start, m_items, m_inside, m_x0, m_y0, m_cell, m_nx, m_ny,
                               v_edges, v_bbox, v_local, len(v_local), v_start, v_items, v_inside, v_x0, v_y0,
                               v_cell, v_nx, v_ny, tri_x, tri_y)
    return out


@nb.njit(cache=True, nogil=True)
def segment_try(a, b, phi, l, camx, camy, txy, theta, phi0, half, l_min, l_max, bounds, radius, width,
                m_edges, m_start, m_items, m_inside, m_x0, m_y0, m_cell, m_nx, m_ny,
                v_edges, v_bbox, v_all, v_start, v_items, v_inside, v_x0, v_y0, v_cell, v_nx, v_ny,
                limit, w_dir, w_dist, w_mov, f2s, f3s, f4s, l0, out_phi, out_l, out_cx, out_cy):
    """Try section 3's smoothing step: samples a+1 .. b-1 on the straight (t, phi, l) segment.

    Returns 0 when every new sample is legal, every step within the speed bound and the
    accumulated cost of samples a+1 .. b drops (the new samples are then in ``out_*``),
    1 when not, and 2 when a sample is too close to a boundary to decide here.
    """
    tri_x = np.empty(3)
    tri_y = np.empty(3)
    local = np.empty(len(v_all), np.int64)
    reach = l_max + width + radius + 1.0
    old = 0.0
    new = 0.0
    px, py = camx[a], camy[a]
    for s in range(a + 1, b + 1):
        if s < b:
            frac = (s - a) / (b - a)
            ph = phi[a] + frac * (phi[b] - phi[a])
            ll = l[a] + frac * (l[b] - l[a])
            tx, ty = txy[s, 0], txy[s, 1]
            ang = theta[s] + math.pi + ph
            cx = tx + ll * math.cos(ang)
            cy = ty + ll * math.sin(ang)
            n_local = _edges_in_box(v_bbox, v_all, tx - reach, ty - reach, tx + reach, ty + reach, local)
            inr = _in_range(ph, ll, phi0, half, l_min, l_max)
            code = _classify_one(cx, cy, tx, ty, inr, bounds, radius, width,
                                 m_edges, m_start, m_items, m_inside, m_x0, m_y0, m_cell, m_nx, m_ny,
                                 v_edges, v_bbox, local, n_local, v_start, v_items, v_inside, v_x0, v_y0,
                                 v_cell, v_nx, v_ny, tri_x, tri_y)
            if code == AMBIGUOUS:
                return 2
            if code != _LEGAL:
                return 1
            out_phi[s - a - 1] = ph
            out_l[s - a - 1] = ll
            out_cx[s - a - 1] = cx
            out_cy[s - a - 1] = cy
        else:
            ph, ll, cx, cy = phi[b], l[b], camx[b], camy[b]
        disp = math.sqrt((cx - px) ** 2 + (cy - py) ** 2)
        if disp > limit:
            return 1
        new += w_dir * (abs(ph - phi0) * f2s) + w_dist * (abs(ll - l0) * f3s) + w_mov * (disp * f4s)
        odisp = math.sqrt((camx[s] - camx[s - 1]) ** 2 + (camy[s] - camy[s - 1]) ** 2)
        old += w_dir * (abs(phi[s] - phi0) * f2s) + w_dist * (abs(l[s] - l0) * f3s) + w_mov * (odisp * f4s)
        px, py = cx, cy
    if new < old - 1e-12 * max(1.0, abs(old)):
        return 0
    return 1


@nb.njit(cache=True, nogil=True)
def dp_slice(k, c_prev, legal_codes, n_phi, n_l, phi_grid, l_grid, txy, theta, from_start, sx, sy, limit,
             w_dir, w_dist, w_mov, f2s, f3s, f4s, phi0, l0, c_new, back_row):
    """One forward step of the optimal planner's dynamic programme, into slice ``k``.

    ``c_new[t] = min over the 9 moves m of c_prev[source(t, m)] + step_cost(t, m)`` over
    legal targets, in-grid sources and moves within the speed bound (``inf`` if none);
    ``back_row[t]`` is the first minimising move (numpy's argmin order). With
    ``from_start`` every move leaves from the (possibly off-grid) start at (sx, sy).

    Returns
    -------
    (n_reachable, n_transitions)
        Reachable nodes of slice k - 1 and the in-grid moves they generate.
    """
    kp = k - 1
    n = n_phi * n_l
    px = np.empty(n)
    py = np.empty(n)
    n_reach = 0
    n_trans = 0
    for i in range(n_phi):
        for j in range(n_l):
            s = i * n_l + j
            b = theta[kp] + math.pi + phi_grid[i]
            px[s] = txy[kp, 0] + l_grid[j] * math.cos(b)
            py[s] = txy[kp, 1] + l_grid[j] * math.sin(b)
            if c_prev[s] < np.inf:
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
            if legal_codes[t] != 0:
                continue
            b = theta[k] + math.pi + phi_grid[i]
            cx = txy[k, 0] + l_grid[j] * math.cos(b)
            cy = txy[k, 1] + l_grid[j] * math.sin(b)
            base = w_dir * (abs(phi_grid[i] - phi0) * f2s) + w_dist * (abs(l_grid[j] - l0) * f3s)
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
                            if disp <= limit:
                                c = cp + (base + w_mov * (disp * f4s))
                                if c < best:
                                    best = c
                                    bm = m
                    m += 1
            c_new[t] = best
            back_row[t] = bm
    return n_reach, n_trans


def near_cells(grid: EdgeGrid, radius: float) -> np.ndarray:
    """Cells (nx * ny,) uint8 within ``radius`` (in whole cells) of a cell some edge crosses."""
    nx, ny = grid.shape
    crossed = (np.diff(grid.start) > 0).reshape(ny, nx)
    kc = int(math.ceil((radius + 2 * DELTA) / grid.cell))
    out = np.zeros((ny + 2 * kc, nx + 2 * kc), dtype=bool)
    for dy in range(-kc, kc + 1):
        for dx in range(-kc, kc + 1):
            out[kc + dy: kc + dy + ny, kc + dx: kc + dx + nx] |= crossed
    return out[kc: kc + ny, kc: kc + nx].reshape(-1).astype(np.uint8)


@nb.njit(cache=True, inline="always")
def _clear_one(x, y, clearance, near, edges, start, items, inside, x0, y0, cell, nx, ny):
    ix = int((x - x0) // cell)
    iy = int((y - y0) // cell)
    if ix < 0 or iy < 0 or ix >= nx or iy >= ny:
        return 0
    c = iy * nx + ix
    if not near[c]:
        f = inside[c]
        return 1 if f == 1 else (AMBIGUOUS if f < 0 else 0)
    if clearance > 0:
        d = _min_dist(x, y, clearance + 2 * DELTA, edges, start, items, x0, y0, cell, nx, ny)
        if d < clearance - DELTA:
            return 1
        if d <= clearance + DELTA:
            return AMBIGUOUS
    ins = _inside(x, y, edges, start, items, inside, x0, y0, cell, nx, ny)
    return AMBIGUOUS if ins < 0 else ins


@nb.njit(cache=True, nogil=True)
def clear_grid(xs, ys, clearance, near, edges, start, items, inside, x0, y0, cell, nx, ny):
    """For the grid of centres ``xs`` x ``ys``, shape (len(ys), len(xs)): 0 where a centre is at
    least ``clearance`` from the region and outside it, 1 where closer or inside, AMBIGUOUS
    within ``DELTA`` of the decision."""
    out = np.zeros((len(ys), len(xs)), np.uint8)
    for r in range(len(ys)):
        for c in range(len(xs)):
            out[r, c] = _clear_one(xs[c], ys[r], clearance, near, edges, start, items, inside, x0, y0, cell, nx, ny)
    return out


@nb.njit(cache=True)
def queue_key(two_level, k, f):
    """OPEN's ordering key of a configuration at slice ``k`` with cost ``f``: ``(-k, f)``
    for section 4's two-level list (deepest bucket first, cheapest within it), ``(f, 0)``
    for the single heap on eq. (1). A counter after the key breaks ties."""
    if two_level:
        return (float(-k), float(f))
    return (float(f), 0.0)


#: Status codes of :func:`bfp_kernel`.
BFP_GOAL, BFP_EMPTY, BFP_PAUSED, BFP_NEEDS = 0, 1, 2, 3


@nb.njit(cache=True, nogil=True)
def bfp_kernel(heap, two_level, budget, n_t, n_phi, n_l, phi_grid, l_grid, txy, theta,
               visited, parent, forced, tables, use_table, cam0x, cam0y, i_s, j_s, sx, sy,
               phi0, half, l_min, l_max, bounds, radius, width,
               m_edges, m_start, m_items, m_inside, m_x0, m_y0, m_cell, m_nx, m_ny,
               v_edges, v_bbox, v_all, v_start, v_items, v_inside, v_x0, v_y0, v_cell, v_nx, v_ny,
               limit, w_time, w_dir, w_dist, w_mov, f2s, f3s, f4s, l0,
               reasons, counters, deepest, need):
    """BFP's main loop (figure 2) over a persistent OPEN heap, for up to ``budget`` expansions.

    Heap entries are ``(key1, key2, counter, node)``: ``(-k, f)`` for section 4's two-level
    list (the deepest bucket first, the cheapest within it) or ``(f, 0)`` for the single
    heap; the counter breaks ties in insertion order. Node -1 is a given (possibly
    off-grid) start at grid index (i_s, j_s) and world position (sx, sy); slice-0 grid
    nodes take their positions from ``cam0x / cam0y``. ``parent`` holds each generated
    node's parent (-1 the given start, -2 none). ``forced[node]`` (255 = unset) holds codes
    decided outside for configurations the kernels found ambiguous.

    ``counters`` = [counter, expanded, generated]; ``deepest`` = [k, node, cost] of the
    cheapest legal configuration of the deepest slice reached.

    Returns
    -------
    (status, goal)
        BFP_GOAL with the goal node; BFP_EMPTY when OPEN ran out; BFP_PAUSED after
        ``budget`` expansions; BFP_NEEDS when candidates of the next expansion need exact
        codes: their nodes are in ``need[1:need[0] + 1]`` and the popped entry is back in
        OPEN unchanged.
    """
    ss = n_phi * n_l
    n1 = n_t - 1
    tri_x = np.empty(3)
    tri_y = np.empty(3)
    local = np.empty(len(v_all), np.int64)
    c_node = np.empty(9, np.int64)
    c_ci = np.empty(9, np.int64)
    c_cj = np.empty(9, np.int64)
    c_code = np.empty(9, np.int64)
    c_cx = np.empty(9)
    c_cy = np.empty(9)
    c_f = np.empty(9)
    c_disp = np.empty(9)
    done = 0
    while len(heap) > 0:
        if done >= budget:
            return BFP_PAUSED, -1
        entry = heapq.heappop(heap)
        q = entry[3]
        if q == -1:
            k, i, j, qx, qy = 0, i_s, j_s, sx, sy
        else:
            k = q // ss
            rem = q - k * ss
            i, j = rem // n_l, rem % n_l
            if k == 0:
                qx, qy = cam0x[rem], cam0y[rem]
            else:
                b = theta[k] + math.pi + phi_grid[i]
                qx = txy[k, 0] + l_grid[j] * math.cos(b)
                qy = txy[k, 1] + l_grid[j] * math.sin(b)
        kn = k + 1
        tx, ty, th = txy[kn, 0], txy[kn, 1], theta[kn]
        # the fresh in-grid candidates and their world positions
        nc = 0
        n_oob = 0
        bx0, by0, bx1, by1 = tx, ty, tx, ty
        for di in range(-1, 2):
            ci = i + di
            for dj in range(-1, 2):
                cj = j + dj
                if ci < 0 or ci >= n_phi or cj < 0 or cj >= n_l:
                    n_oob += 1
                    continue
                node = kn * ss + ci * n_l + cj
                if visited[node]:
                    continue
                b = th + math.pi + phi_grid[ci]
                cx = tx + l_grid[cj] * math.cos(b)
                cy = ty + l_grid[cj] * math.sin(b)
                c_node[nc] = node
                c_ci[nc] = ci
                c_cj[nc] = cj
                c_cx[nc] = cx
                c_cy[nc] = cy
                bx0, bx1 = min(bx0, cx), max(bx1, cx)
                by0, by1 = min(by0, cy), max(by1, cy)
                nc += 1
        # the view edges any of their cones can meet (the cones lie in this box)
        n_local = 0
        if not use_table and nc:
            pad = width + 4 * DELTA
            n_local = _edges_in_box(v_bbox, v_all, bx0 - pad, by0 - pad, bx1 + pad, by1 + pad, local)
        # classify them; stop if one needs an exact code
        n_need = 0
        for a in range(nc):
            node, ci, cj, cx, cy = c_node[a], c_ci[a], c_cj[a], c_cx[a], c_cy[a]
            phi = phi_grid[ci]
            l = l_grid[cj]
            if forced[node] != 255:
                code = forced[node]
            elif use_table:
                code = tables[kn, ci * n_l + cj]
            else:
                inr = _in_range(phi, l, phi0, half, l_min, l_max)
                code = _classify_one(cx, cy, tx, ty, inr, bounds, radius, width,
                                     m_edges, m_start, m_items, m_inside, m_x0, m_y0, m_cell, m_nx, m_ny,
                                     v_edges, v_bbox, local, n_local, v_start, v_items, v_inside, v_x0, v_y0,
                                     v_cell, v_nx, v_ny, tri_x, tri_y)
            if code == AMBIGUOUS:
                n_need += 1
                need[n_need] = node
            disp = math.sqrt((cx - qx) ** 2 + (cy - qy) ** 2)
            c_code[a] = code
            c_disp[a] = disp
            c_f[a] = w_time * ((n1 - kn) / n1) + (w_dir * (abs(phi - phi0) * f2s) + w_dist * (abs(l - l0) * f3s)
                                                  + w_mov * (disp * f4s))
        if n_need:
            need[0] = n_need
            heapq.heappush(heap, entry)
            return BFP_NEEDS, -1
        done += 1
        counters[1] += 1
        reasons[kn, 1] += n_oob
        counters[2] += nc
        best = -1
        best_f = np.inf
        n_legal = 0
        for a in range(nc):
            code = c_code[a]
            node = c_node[a]
            if code == 0 and c_disp[a] > limit:
                reasons[kn, 4] += 1  # speed: not marked visited, another parent may reach it
                continue
            visited[node] = True
            reasons[kn, code] += 1
            if code != 0:
                continue
            parent[node] = q
            counters[0] += 1
            key1, key2 = queue_key(two_level, kn, c_f[a])
            heapq.heappush(heap, (key1, key2, counters[0], node))
            n_legal += 1
            if c_f[a] < best_f:
                best_f = c_f[a]
                best = node
        if n_legal == 0:
            continue
        if kn > deepest[0] or (kn == deepest[0] and best_f < deepest[2]):
            deepest[0] = kn
            deepest[1] = best
            deepest[2] = best_f
        if kn == n_t - 1:
            return BFP_GOAL, best
    return BFP_EMPTY, -1


@nb.njit(cache=True, nogil=True)
def heap_fill(heap, two_level, k, costs, nodes):
    """Push configurations of slice ``k`` (costs, nodes) into an OPEN heap, in order."""
    for a in range(len(nodes)):
        key1, key2 = queue_key(two_level, k, costs[a])
        heapq.heappush(heap, (key1, key2, a, nodes[a]))
