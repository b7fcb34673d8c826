"""Exact boundaries of the blocked cells of a raster, traced without any polygon overlay.

The boundary of a set of blocked cells is made of unit cell edges between a blocked and a
free cell. Each edge is directed so that the blocked cell lies on its left, so outer
boundaries run counter-clockwise and holes clockwise (the orientation shapely writes).
Collinear unit edges merge into maximal runs; each run ends at a corner where a run of
the other axis starts, so following "the run that starts where this one ends" walks
every ring corner by corner. Where two blocked cells touch only at a corner (a saddle),
the walk turns left, towards its own blocked cell: blocked regions are 4-connected (cells
that meet at a corner are separate obstacles), free regions 8-connected.

Everything is vectorised: the rings are found by pointer jumping over the successor
array (``O(n log n)`` for ``n`` corners), ordered by list ranking, and each hole is given
to the smallest outer ring that contains the blocked cell on its left. No step is an
overlay, so the cost is linear in the boundary's length, not in the number of cells.
"""

from __future__ import annotations

import numpy as np
import shapely

from camtrack.errors import SceneError

__all__ = ["blocked_polygons"]

# direction codes: 0 +x, 1 +y, 2 -x, 3 -y; a left turn adds 1 (mod 4)
_DX = np.array([1, 0, -1, 0], dtype=np.int64)
_DY = np.array([0, 1, 0, -1], dtype=np.int64)


def _runs(diff: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Maximal runs of equal non-zero values along axis 1 of ``diff`` (C-contiguous).

    Returns ``(line, first, last, value)``: the row index, the first and the last column
    of each run (inclusive) and its value (+1 or -1), in row-major order. One dense pass
    finds the non-zero cells; the rest works on those alone.
    """
    n = diff.shape[1]
    flat = diff.reshape(-1)
    idx = np.flatnonzero(flat)
    if len(idx) == 0:
        empty = np.zeros(0, dtype=np.int64)
        return empty, empty, empty, np.zeros(0, dtype=np.int8)
    v = flat[idx]
    cont = (idx[1:] == idx[:-1] + 1) & (v[1:] == v[:-1]) & (idx[1:] % n != 0)
    starts = np.r_[True, ~cont]
    ends = np.r_[~cont, True]
    first, last = idx[starts], idx[ends]
    return first // n, first % n, last % n, v[starts]


def _segments(g: np.ndarray, max_corners: int | None = None
              ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Directed boundary runs of the blocked cells ``g`` (bottom-up rows).

    Returns ``(sx, sy, ex, ey, d)``: start and end corners (integer cell coordinates) and
    the direction code of every run, blocked cells on the left. Every corner ends one
    horizontal run, so a boundary of more than ``max_corners`` corners is refused
    (:class:`SceneError`) once the horizontal runs are known, before the rest is built.
    """
    h, w = g.shape
    p = np.zeros((h + 2, w + 2), dtype=np.int8)
    p[1:-1, 1:-1] = g
    # horizontal edges at y = j: above (row j) minus below (row j - 1); +1 runs go +x
    hdiff = p[1:, 1:-1] - p[:-1, 1:-1]
    if max_corners is not None and np.count_nonzero(hdiff) > 2 * max_corners:
        raise SceneError("raster", f"too detailed: more than {2 * max_corners} horizontal boundary edges of blocked "
                                   "cells (the limit follows from the polygon vertex limit); clean or downsample "
                                   "the map")
    j, i0, i1, v = _runs(hdiff)
    del hdiff
    if max_corners is not None and 2 * len(j) > max_corners:
        raise SceneError("raster", f"too detailed: the blocked cells' boundary has {2 * len(j)} corners, over the "
                                   f"limit of {max_corners} (from the polygon vertex limit); clean or downsample "
                                   "the map")
    pos = v > 0
    hx_s = np.where(pos, i0, i1 + 1)
    hx_e = np.where(pos, i1 + 1, i0)
    hd = np.where(pos, 0, 2)
    # vertical edges at x = i: right (column i) minus left (column i - 1); -1 runs go +y
    i, j0, j1, u = _runs(np.ascontiguousarray((p[1:-1, 1:] - p[1:-1, :-1]).T))
    del p
    up = u < 0
    vy_s = np.where(up, j0, j1 + 1)
    vy_e = np.where(up, j1 + 1, j0)
    vd = np.where(up, 1, 3)
    sx = np.concatenate([hx_s, i]).astype(np.int64)
    sy = np.concatenate([j, vy_s]).astype(np.int64)
    ex = np.concatenate([hx_e, i]).astype(np.int64)
    ey = np.concatenate([j, vy_e]).astype(np.int64)
    d = np.concatenate([hd, vd]).astype(np.int64)
    return sx, sy, ex, ey, d


def _successors(sx, sy, ex, ey, d, width: int) -> np.ndarray:
    """For every run, the run that starts at its end corner (a left turn where there are two)."""
    stride = width + 1
    key = (sy * stride + sx) * 4 + d
    order = np.argsort(key, kind="stable")
    sorted_key = key[order]
    end = ey * stride + ex
    succ = np.full(len(d), -1, dtype=np.int64)
    for turn in (1, 3):  # left turn first, then the only other way on
        want = end * 4 + (d + turn) % 4
        k = np.searchsorted(sorted_key, want)
        k = np.minimum(k, len(sorted_key) - 1)
        hit = (sorted_key[k] == want) & (succ < 0)
        succ[hit] = order[k[hit]]
    if np.any(succ < 0):  # every corner has as many runs in as out: cannot happen
        raise AssertionError("open boundary while tracing the raster")
    return succ


def _rings(succ: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Cycle representative (its smallest run index) and walk order of every run."""
    n = len(succ)
    rep = np.arange(n, dtype=np.int64)
    jump = succ.copy()
    span = 1
    while span < n:
        rep = np.minimum(rep, rep[jump])
        jump = jump[jump]
        span *= 2
        if span >= 64 and np.array_equal(rep, rep[succ]):
            break
    # list ranking: distance from each run to the last run of its cycle
    last = succ == rep
    nxt = np.where(last, np.arange(n), succ)
    dist = np.where(last, 0, 1).astype(np.int64)
    while True:
        nn = nxt[nxt]
        if np.array_equal(nn, nxt):
            break
        dist = dist + dist[nxt]
        nxt = nn
    order = np.lexsort((-dist, rep))  # each ring from its representative on
    return rep, order


def _split_touching(order: np.ndarray, ring: np.ndarray, vertex: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Split rings that pass twice through a corner into simple rings.

    ``order`` lists the runs ring by ring, ``ring`` and ``vertex`` give each position's
    ring (0..R-1, non-decreasing) and start corner. A corner is visited at most twice (it
    has two runs in at most), and the visits of one ring never interleave (the walk does
    not cross itself), so the pairs of visits nest like brackets: each position belongs to
    the innermost pair around it, which becomes a ring of its own. Returns the new order
    and ring of each position (the rings renumbered, positions kept in walk order).
    """
    n = len(order)
    key = ring * (int(vertex.max()) + 1) + vertex
    srt = np.argsort(key, kind="stable")
    dup = np.nonzero(key[srt][1:] == key[srt][:-1])[0]
    if len(dup) == 0:
        return order, ring
    opens, closes = srt[dup], srt[dup + 1]  # stable sort: the first visit comes first
    events = np.zeros(n + 1, dtype=np.int64)
    np.add.at(events, opens, 1)
    np.add.at(events, closes, -1)
    depth = np.cumsum(events[:n])
    # the innermost pair holding position p: the last pair opened at or before p at depth[p]
    open_depth = depth[opens]
    ev = np.lexsort((opens, open_depth))
    ev_key = open_depth[ev] * (n + 1) + opens[ev]
    k = np.searchsorted(ev_key, depth * (n + 1) + np.arange(n), side="right") - 1
    inner = depth > 0
    owner = np.where(inner, ev[np.maximum(k, 0)], -1)
    new_ring = np.where(inner, ring.max() + 1 + owner, ring)
    o = np.argsort(new_ring, kind="stable")
    return order[o], np.unique(new_ring[o], return_inverse=True)[1]


def blocked_polygons(g: np.ndarray, *, max_corners: int | None = None) -> np.ndarray:
    """Polygons (with holes) covering exactly the blocked cells of ``g``.

    Parameters
    ----------
    g : ndarray of bool, shape (H, W)
        Row 0 at cell-y 0 (bottom-up); cell (r, c) covers ``[c, c + 1) x [r, r + 1)``.
    max_corners : int, optional
        Refuse (:class:`SceneError` at ``raster``) a boundary of more corners, before
        the rings are built.

    Returns
    -------
    ndarray of shapely.Polygon
        One polygon per 4-connected region of blocked cells, in integer cell
        coordinates, exterior counter-clockwise and holes clockwise. A boundary that
        touches itself at a corner is split there into simple rings (a shell and a hole
        touching it at that point, or two holes touching), so the polygons are valid.
    """
    if not g.any():
        return np.empty(0, dtype=object)
    sx, sy, ex, ey, d = _segments(g, max_corners)
    succ = _successors(sx, sy, ex, ey, d, g.shape[1])
    rep, order = _rings(succ)
    order, ring_of = _split_touching(order, np.unique(rep, return_inverse=True)[1][order],
                                     sy[order] * (g.shape[1] + 1) + sx[order])
    start = np.r_[0, np.nonzero(np.diff(ring_of))[0] + 1]
    xs, ys = sx[order], sy[order]
    # shoelace per ring (exact, integers): sum of x_k * y_{k+1} - x_{k+1} * y_k
    nx = np.roll(xs, -1)
    ny = np.roll(ys, -1)
    first = start
    lastk = np.r_[start[1:], len(xs)] - 1
    nx[lastk] = xs[first]
    ny[lastk] = ys[first]
    area2 = np.add.reduceat(xs * ny - nx * ys, start)
    ring_index = np.repeat(np.arange(len(start)), np.diff(np.r_[start, len(xs)]))
    rings = shapely.linearrings(np.column_stack([xs, ys]).astype(np.float64), indices=ring_index)
    shell = area2 > 0
    shell_ids = np.nonzero(shell)[0]
    owner = np.full(len(start), -1, dtype=np.int64)
    owner[shell_ids] = np.arange(len(shell_ids))
    holes = np.nonzero(~shell)[0]
    if len(holes):
        owner[holes] = _hole_owners(holes, start, order, sx, sy, d, rings[shell_ids], area2[shell_ids])
    by_owner = np.lexsort((~shell, owner))
    return shapely.polygons(rings[by_owner], indices=owner[by_owner])


def _hole_owners(holes, start, order, sx, sy, d, shells, shell_area2) -> np.ndarray:
    """The index (among ``shells``) of the smallest outer ring holding each hole: the one
    around the blocked cell on the left of the hole's first run."""
    head = order[start[holes]]
    lx = sx[head] + 0.5 * _DX[d[head]] + 0.5 * _DX[(d[head] + 1) % 4]
    ly = sy[head] + 0.5 * _DY[d[head]] + 0.5 * _DY[(d[head] + 1) % 4]
    shell_polys = shapely.polygons(shells)
    tree = shapely.STRtree(shell_polys)
    pt, sh = tree.query(shapely.points(lx, ly), predicate="within")
    best = np.full(len(holes), -1, dtype=np.int64)
    o = np.lexsort((shell_area2[sh], pt))  # per hole, the smallest containing shell first
    pt, sh = pt[o], sh[o]
    firsts = np.r_[True, pt[1:] != pt[:-1]] if len(pt) else np.zeros(0, dtype=bool)
    best[pt[firsts]] = sh[firsts]
    if np.any(best < 0):
        raise AssertionError("a hole with no outer ring while tracing the raster")
    return best
