"""What the guide's planner needs of a scene, built once per scene: every obstacle (all of
them block the guide), a spatial index of them, their edges in buckets, and their corners.

* ``tree`` (a shapely STRtree over the obstacle polygons) finds the obstacles near a
  segment, so that the exact test (:func:`clear_exact`, :func:`segments_clear`) only reads
  what is near.
* ``grid`` holds every ring edge in the cells of a uniform grid it passes through
  (:func:`camtrack.kernels.guide.bucket_edges`), for the compiled clearance test of the search.
* ``corner_*`` are the *convex* corners of the obstacles (the interior angle is below pi;
  with exterior rings counter-clockwise and holes clockwise the obstacle lies on the left of
  every edge, so a corner is convex where the boundary turns left). Only there can a shortest
  path bend (Lee & Preparata 1984); each corner keeps the angle of the outward normal of its
  incoming edge and the angle through which the normal turns to the outgoing edge's.

Nothing here depends on a radius or a tour; :func:`guide_index` caches the index on the
scene (a frozen, identity-hashed object) for as long as the scene lives. Reading the index
from several threads is safe: the STRtree is built before it is shared, and nothing is
prepared in place.
"""

from __future__ import annotations

import math
import threading
import weakref
from dataclasses import dataclass

import numpy as np
import shapely

from camtrack.kernels.edges import DELTA, EdgeGrid
from camtrack.kernels.guide import bucket_edges
from camtrack.scene.model import Scene

__all__ = ["GuideIndex", "clear_exact", "ends_inside", "guide_index", "segments_clear"]


def ends_inside(bounds: tuple[float, float, float, float], radius: float, a: np.ndarray, b: np.ndarray
                ) -> np.ndarray:
    """Whether both ends of each segment ``a[i] -> b[i]`` (arrays (n, 2)) lie ``radius``
    inside ``bounds`` (n,): the bounds are convex, so a disc swept along it stays inside."""
    xmin, ymin, xmax, ymax = bounds
    ends = np.concatenate([a, b], axis=1)  # (n, 4)
    return ((ends[:, 0::2] >= xmin + radius).all(axis=1) & (ends[:, 0::2] <= xmax - radius).all(axis=1)
            & (ends[:, 1::2] >= ymin + radius).all(axis=1) & (ends[:, 1::2] <= ymax - radius).all(axis=1))


def segments_clear(
    geom: shapely.Geometry | np.ndarray | None,
    bounds: tuple[float, float, float, float],
    radius: float,
    a: np.ndarray,
    b: np.ndarray,
) -> np.ndarray:
    """Exact clearance test of segments for a disc of ``radius`` swept along them.

    Parameters
    ----------
    geom : shapely geometry, ndarray of geometries, or None
        The obstacles: one geometry for every segment, or an array (n,) with the
        obstacles to test each segment against (None or empty: none); None: no obstacles.
    bounds : (xmin, ymin, xmax, ymax)
    radius : float
    a, b : ndarray, shape (n, 2)
        Segment end points (``a[i] == b[i]`` tests a point).

    Returns
    -------
    ndarray of bool, shape (n,)
        True where the segment's distance to its obstacles is ``>= radius`` (``> 0`` for a
        zero radius) and both end points lie ``radius`` inside ``bounds`` (the bounds are
        convex, so the swept disc then stays inside them).
    """
    a = np.asarray(a, dtype=float).reshape(-1, 2)
    b = np.asarray(b, dtype=float).reshape(-1, 2)
    ok = ends_inside(bounds, radius, a, b)
    if geom is None or not ok.any():
        return ok
    idx = np.nonzero(ok)[0]
    if isinstance(geom, np.ndarray):
        geom = geom[idx]
        some = ~(shapely.is_missing(geom) | shapely.is_empty(geom))
        idx, geom = idx[some], geom[some]
    same = np.all(a[idx] == b[idx], axis=1)
    shapes = np.empty(len(idx), dtype=object)
    if same.any():
        shapes[same] = shapely.points(a[idx[same]])
    if (~same).any():
        shapes[~same] = shapely.linestrings(np.stack([a[idx[~same]], b[idx[~same]]], axis=1))
    d = shapely.distance(geom, shapes)
    ok[idx] = d >= radius if radius > 0 else d > 0
    return ok


@dataclass(frozen=True, eq=False)
class GuideIndex:
    """The guide's view of a scene (see the module docstring).

    Attributes
    ----------
    bounds : (xmin, ymin, xmax, ymax)
    scale : float
        ``max(1, |coordinate|)`` over the bounds: the size floating-point errors scale with.
    geoms : ndarray of shapely.Polygon, shape (n,)
        Every obstacle.
    tree : shapely.STRtree
        Over ``geoms``.
    grid : EdgeGrid
        Every ring edge, bucketed.
    corner_xy : ndarray, shape (m, 2)
    corner_normal : ndarray, shape (m,)
        Angle (radians) of the incoming edge's outward normal.
    corner_turn : ndarray, shape (m,)
        The turn (0, pi) from the incoming to the outgoing edge's normal, counter-clockwise.
    """

    bounds: tuple[float, float, float, float]
    scale: float
    geoms: np.ndarray
    tree: shapely.STRtree
    grid: EdgeGrid
    corner_xy: np.ndarray
    corner_normal: np.ndarray
    corner_turn: np.ndarray

    @property
    def n_edges(self) -> int:
        return len(self.grid.edges)


def _ring_edges(geoms: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Edges (E, 4) of every ring, obstacle on the left, zero-length edges dropped, and the
    ring of each edge (E,)."""
    if len(geoms) == 0:
        return np.zeros((0, 4)), np.zeros(0, np.int64)
    rings = shapely.get_rings(shapely.orient_polygons(geoms, exterior_cw=False))
    xy, ring = shapely.get_coordinates(rings, return_index=True)
    same = ring[:-1] == ring[1:]
    edges = np.hstack([xy[:-1], xy[1:]])[same]
    ring = ring[:-1][same]
    keep = (edges[:, 0] != edges[:, 2]) | (edges[:, 1] != edges[:, 3])
    return edges[keep], ring[keep]


def _corners(edges: np.ndarray, ring: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Convex corners between consecutive edges of each ring: positions, incoming normal
    angles and turns."""
    if len(edges) == 0:
        return np.zeros((0, 2)), np.zeros(0), np.zeros(0)
    first = np.concatenate([[True], ring[1:] != ring[:-1]])
    starts = np.nonzero(first)[0]
    ends = np.concatenate([starts[1:], [len(edges)]])
    prev = np.arange(len(edges)) - 1  # incoming edge of each edge's first vertex
    prev[starts] = ends - 1
    e_in = edges[prev, 2:] - edges[prev, :2]
    e_out = edges[:, 2:] - edges[:, :2]
    cross = e_in[:, 0] * e_out[:, 1] - e_in[:, 1] * e_out[:, 0]
    dot = (e_in * e_out).sum(axis=1)
    convex = cross > 0
    normal = np.arctan2(-e_in[convex, 0], e_in[convex, 1])  # right-hand normal (ey, -ex)
    turn = np.arctan2(cross[convex], dot[convex])
    return edges[convex, :2].copy(), normal, turn


def _build(scene: Scene) -> GuideIndex:
    bounds = tuple(float(v) for v in scene.bounds)
    scale = max(1.0, max(abs(v) for v in bounds))
    geoms = np.array([o.geometry for o in scene.obstacles], dtype=object)
    tree = shapely.STRtree(geoms)
    if len(geoms):
        tree.query(geoms[0])  # GEOS builds the tree on the first query: do it before sharing
    edges, ring = _ring_edges(geoms)
    xmin, ymin, xmax, ymax = bounds
    pad = 1e3 * DELTA * scale
    x0, y0 = xmin - pad, ymin - pad
    side = max(xmax - xmin, ymax - ymin) + 2 * pad
    cells = int(min(1024, max(4, math.ceil(2.0 * math.sqrt(max(len(edges), 1))))))
    cell = side / cells
    nx = max(1, int(math.ceil((xmax - xmin + 2 * pad) / cell)))
    ny = max(1, int(math.ceil((ymax - ymin + 2 * pad) / cell)))
    start, items = bucket_edges(np.ascontiguousarray(edges), x0, y0, cell, nx, ny)
    bbox = np.column_stack([np.minimum(edges[:, 0], edges[:, 2]), np.minimum(edges[:, 1], edges[:, 3]),
                            np.maximum(edges[:, 0], edges[:, 2]), np.maximum(edges[:, 1], edges[:, 3])])
    grid = EdgeGrid(np.ascontiguousarray(edges), bbox, start, items, np.zeros(nx * ny, np.int8), float(x0),
                    float(y0), float(cell), int(nx), int(ny))
    cxy, normal, turn = _corners(edges, ring)
    return GuideIndex(bounds, scale, geoms, tree, grid, cxy, normal, turn)


_CACHE: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()
_LOCK = threading.Lock()


def guide_index(scene: Scene) -> GuideIndex:
    """The scene's :class:`GuideIndex`, built on first use and kept while the scene lives."""
    with _LOCK:
        got = _CACHE.get(scene)
    if got is None:
        built = _build(scene)
        with _LOCK:
            got = _CACHE.setdefault(scene, built)
    return got


def clear_exact(index: GuideIndex, radius: float, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """:func:`segments_clear` of segments ``a[i] -> b[i]``, each against the obstacles whose
    bounding box comes within ``radius`` of its own (found in ``index.tree``): the same answer
    as against all obstacles, at the cost of the near ones."""
    a = np.asarray(a, dtype=float).reshape(-1, 2)
    b = np.asarray(b, dtype=float).reshape(-1, 2)
    n = len(a)
    near = np.full(n, None, dtype=object)
    if n and len(index.geoms):
        pad = radius + 1e3 * DELTA * index.scale
        boxes = shapely.box(np.minimum(a[:, 0], b[:, 0]) - pad, np.minimum(a[:, 1], b[:, 1]) - pad,
                            np.maximum(a[:, 0], b[:, 0]) + pad, np.maximum(a[:, 1], b[:, 1]) + pad)
        seg, obst = index.tree.query(boxes)
        if len(seg):
            order = np.argsort(seg, kind="stable")
            seg, obst = seg[order], obst[order]
            shapely.geometrycollections(index.geoms[obst], indices=seg, out=near)
    return segments_clear(near, index.bounds, radius, a, b)
