"""A tight spatial index of obstacles: each polygon split into triangles.

A floor plan's walls are few large polygons (an exterior ring around the whole map, a
wall with many doors), so their bounding boxes cover most of the scene and an R-tree over
whole polygons prefilters almost nothing. Split into triangles by a constrained Delaunay
triangulation, whose vertices are the polygon's own (no new, rounded vertices), each
obstacle is exactly the union of its triangles: a geometry meets (or comes within ``d`` of)
the obstacle iff it meets (comes within ``d`` of) one of its triangles. So the triangles'
R-tree answers the same (geometry, obstacle) pairs as the polygons', faster. A polygon whose
triangles are not proved to add up to it (:func:`tiles_exactly`) is kept whole instead.

Indexes are built once per scene and obstacle kind and shared (queries are read-only).
"""

from __future__ import annotations

import threading
import weakref

import numpy as np
import shapely

from camtrack.scene import Obstacle, Scene

__all__ = ["Pieces", "clear_distance", "pieces", "surely_clear", "tiles_exactly"]


class Pieces:
    """Obstacles (a tuple, e.g. ``scene.motion_obstacles``) as triangles in one R-tree.

    Attributes
    ----------
    obstacles : tuple of Obstacle
    geoms : ndarray of shapely.Polygon
        The whole obstacles, in order.
    n_pieces : int
        How many triangles and whole polygons the R-tree holds.
    """

    def __init__(self, obstacles: tuple[Obstacle, ...]) -> None:
        self.obstacles = obstacles
        self.geoms = np.asarray([o.geometry for o in obstacles], dtype=object)
        tris, owner = shapely.get_parts(shapely.constrained_delaunay_triangles(self.geoms), return_index=True)
        exact = tiles_exactly(self.geoms, tris, owner)
        keep = exact[owner]
        whole = np.nonzero(~exact)[0]
        parts = np.concatenate([tris[keep], self.geoms[whole]])
        self._owner = np.concatenate([owner[keep], whole]).astype(np.int64)
        self.n_pieces = len(parts)
        self._tree = shapely.STRtree(parts)

    def query(self, geoms: np.ndarray, predicate: str, distance: float | np.ndarray | None = None
              ) -> tuple[np.ndarray, np.ndarray]:
        """Unique (geometry index, obstacle index) pairs for which ``predicate`` ("intersects"
        or "dwithin" with ``distance``) holds between the geometry and the obstacle."""
        if len(geoms) == 0 or len(self.obstacles) == 0:
            return np.zeros(0, dtype=np.int64), np.zeros(0, dtype=np.int64)
        if predicate == "dwithin":
            qi, pi = self._tree.query(geoms, predicate="dwithin", distance=distance)
        else:
            qi, pi = self._tree.query(geoms, predicate=predicate)
        if len(qi) == 0:
            return qi.astype(np.int64), pi.astype(np.int64)
        key = np.unique(qi.astype(np.int64) * len(self.obstacles) + self._owner[pi])
        return key // len(self.obstacles), key % len(self.obstacles)


def tiles_exactly(polygons: np.ndarray, triangles: np.ndarray, owner: np.ndarray) -> np.ndarray:
    """Which ``polygons`` (N,) are exactly the union of their ``triangles`` (T,) (``owner``
    (T,) gives each triangle's polygon), the triangles' interiors disjoint: a combinatorial
    proof, exact where it says yes, on the coordinates as given (no tolerance on areas).

    Oriented counter-clockwise, the triangles form a 2-chain; if its boundary is the
    polygon's oriented boundary (exterior counter-clockwise, holes clockwise), edge by edge
    with multiplicities, then the number of triangles covering a point equals the winding
    number of the polygon's boundary around it, almost everywhere: 1 inside, 0 outside. With
    every triangle's orientation certain (its determinant far from zero against its
    rounding error bound) each covers with +1, so each lies in the polygon, none overlaps
    another, and together they cover it. A triangle whose vertices are not exactly the
    polygon's, a degenerate triangle, a missing or extra one: the chains differ, and the
    answer is no.

    Parameters
    ----------
    polygons : ndarray of shapely.Polygon, shape (N,)
    triangles : ndarray of shapely.Polygon, shape (T,)
    owner : ndarray of int, shape (T,)

    Returns
    -------
    ndarray of bool, shape (N,)

    Examples
    --------
    >>> sq = shapely.box(0, 0, 2, 2)
    >>> tris = shapely.get_parts(shapely.constrained_delaunay_triangles(sq))
    >>> tiles_exactly(np.array([sq]), tris, np.zeros(len(tris), int)).tolist()
    [True]
    >>> tiles_exactly(np.array([sq]), tris[:1], np.zeros(1, int)).tolist()
    [False]
    """
    n = len(polygons)
    owner = np.asarray(owner, dtype=np.int64)
    ok = np.bincount(owner, minlength=n) > 0
    if len(triangles) == 0:
        return ok
    simple = (shapely.get_num_interior_rings(triangles) == 0) & (shapely.get_num_coordinates(triangles) == 4)
    ok &= np.bincount(owner, weights=~simple, minlength=n) == 0
    tri = triangles[simple]
    towner = owner[simple]
    c = shapely.get_coordinates(tri).reshape(-1, 4, 2)[:, :3]  # closed rings of 4 points
    l = (c[:, 1, 0] - c[:, 0, 0]) * (c[:, 2, 1] - c[:, 0, 1])
    r = (c[:, 1, 1] - c[:, 0, 1]) * (c[:, 2, 0] - c[:, 0, 0])
    det = l - r
    certain = np.abs(det) > 1e-12 * (np.abs(l) + np.abs(r))  # far above orient2d's rounding bound (~3.3e-16)
    ok &= np.bincount(towner, weights=~certain, minlength=n) == 0
    c = np.where((det < 0)[:, None, None], c[:, [0, 2, 1]], c)  # each counter-clockwise
    tri_from = c.reshape(-1, 2)
    tri_to = c[:, [1, 2, 0]].reshape(-1, 2)
    tri_owner = np.repeat(towner, 3)
    rings, ring_owner = shapely.get_rings(shapely.orient_polygons(polygons), return_index=True)
    rc, ring_of = shapely.get_coordinates(rings, return_index=True)
    step = ring_of[1:] == ring_of[:-1]  # consecutive points of one ring: an edge
    edge_owner = ring_owner[ring_of[:-1][step]]
    # the triangles' edges, and the rings' edges reversed: together they must cancel
    frm = np.concatenate([tri_from, rc[1:][step]])
    to = np.concatenate([tri_to, rc[:-1][step]])
    who = np.concatenate([tri_owner, edge_owner])
    ids = _row_ids(np.concatenate([frm, to]) + 0.0)  # + 0.0: -0.0 is 0.0
    u, v = ids[:len(frm)], ids[len(frm):]
    sign = np.sign(v - u)
    lo, hi = np.minimum(u, v), np.maximum(u, v)
    edge = _row_ids(np.column_stack([who, lo, hi]))
    residue = np.bincount(edge, weights=sign)
    ok[who[residue[edge] != 0]] = False
    return ok


def _row_ids(a: np.ndarray) -> np.ndarray:
    """Ids (K,) of the rows of ``a`` (K, m): equal rows, equal ids (0, 1, ... in sorted order)."""
    order = np.lexsort(a.T[::-1])
    s = a[order]
    first = np.ones(len(a), dtype=bool)
    first[1:] = (s[1:] != s[:-1]).any(axis=1)
    ids = np.empty(len(a), dtype=np.int64)
    ids[order] = np.cumsum(first) - 1
    return ids


_CACHE: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()
_LOCK = threading.Lock()


def pieces(scene: Scene, kind: str) -> Pieces:
    """The index of the scene's ``kind`` obstacles ("motion" or "view"), built once (one
    index for both kinds when every obstacle blocks both)."""
    key = scene.shared_kind(kind)
    with _LOCK:
        per_scene = _CACHE.setdefault(scene, {})
        found = per_scene.get(key)
    if found is None:
        found = Pieces(scene.obstacles_of(kind))
        with _LOCK:
            found = per_scene.setdefault(key, found)
    return found


def surely_clear(scene: Scene, kind: str, pts: np.ndarray, reach: np.ndarray | float) -> np.ndarray:
    """Which convex hulls of the point sets ``pts`` (H, P, 2) the compiled test
    (:func:`camtrack.kernels.hulls.point_hulls_clear`) proves farther than ``reach`` (H,) from
    every ``kind`` obstacle ("motion" or "view"), with a margin: those the exact queries
    would find nothing for. The planners' quick proofs only; the validator keeps to shapely."""
    from camtrack.kernels.hulls import point_hulls_clear  # numba: only the planners' proofs ask

    pts = np.ascontiguousarray(pts, dtype=float)
    reach = np.broadcast_to(np.asarray(reach, dtype=float), (len(pts),)).copy()
    if len(pts) == 0:
        return np.zeros(0, dtype=bool)
    return point_hulls_clear(pts, reach, scene.edge_grid(kind))


def clear_distance(scene: Scene, kind: str, pts: np.ndarray, cap: float) -> np.ndarray:
    """The distances (H,) from the convex hulls of the point sets ``pts`` (H, P, 2) to the
    scene's ``kind`` obstacles ("motion" or "view"), at most ``cap``; 0 where a hull reaches
    into them (compiled: :func:`camtrack.kernels.hulls.point_hulls_distance`). For the
    planners' heuristics (the relaxation's discs), which their exact proofs check."""
    from camtrack.kernels.hulls import point_hulls_distance  # numba: only the planners ask

    pts = np.ascontiguousarray(pts, dtype=float)
    if len(pts) == 0:
        return np.zeros(0)
    return point_hulls_distance(pts, float(cap), scene.edge_grid(kind))
