"""A tight spatial index of obstacles: each polygon split into triangles.

A floor plan's walls are few large polygons (an exterior ring around the whole map, a
wall with many doors), so their bounding boxes cover most of the scene and an R-tree over
whole polygons prefilters almost nothing. Split into triangles by a constrained Delaunay
triangulation, whose vertices are the polygon's own (no new, rounded vertices), each
obstacle is exactly the union of its triangles: a geometry meets (or comes within ``d`` of)
the obstacle iff it meets (comes within ``d`` of) one of its triangles. So the triangles'
R-tree answers the same (geometry, obstacle) pairs as the polygons', faster. A polygon whose
triangles do not add up to it (area within a relative 1e-12, each triangle covered) is kept
whole instead.

Indexes are built once per scene and obstacle kind and shared (queries are read-only).
"""

from __future__ import annotations

import threading
import weakref

import numpy as np
import shapely

from camtrack.scene import Obstacle, Scene

__all__ = ["Pieces", "clear_distance", "pieces", "surely_clear"]


class Pieces:
    """Obstacles (a tuple, e.g. ``scene.motion_obstacles``) as triangles in one R-tree.

    Attributes
    ----------
    obstacles : tuple of Obstacle
    geoms : ndarray of shapely.Polygon
        The whole obstacles, in order.
    """

    def __init__(self, obstacles: tuple[Obstacle, ...]) -> None:
        self.obstacles = obstacles
        self.geoms = np.asarray([o.geometry for o in obstacles], dtype=object)
        parts, owner = [], []
        for i, g in enumerate(self.geoms):
            tris = shapely.get_parts(shapely.constrained_delaunay_triangles(g))
            exact = (len(tris) > 0 and abs(float(shapely.area(tris).sum()) - g.area) <= 1e-12 * g.area
                     and bool(shapely.covers(g, tris).all()))
            parts.extend(tris if exact else [g])
            owner.extend([i] * (len(tris) if exact else 1))
        self._owner = np.asarray(owner, dtype=np.int64)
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


_CACHE: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()
_LOCK = threading.Lock()


def pieces(scene: Scene, kind: str) -> Pieces:
    """The index of the scene's ``kind`` obstacles ("motion" or "view"), built once."""
    with _LOCK:
        per_scene = _CACHE.setdefault(scene, {})
        found = per_scene.get(kind)
    if found is None:
        found = Pieces(scene.motion_obstacles if kind == "motion" else scene.view_obstacles)
        with _LOCK:
            found = per_scene.setdefault(kind, found)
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
