"""Checks of obstacle rings, one at a time (to name the fault) or all at once (to be fast)."""

from __future__ import annotations

import time
from collections.abc import Sequence
from typing import Any

import numpy as np
import shapely

from camtrack.errors import SceneError

__all__ = ["check_ring", "obstacles_plainly_valid", "shoelace"]


def check_ring(ring: np.ndarray, where: str) -> None:
    """Check one obstacle ring (not closed): finite, at least 3 distinct vertices, not all
    collinear, not self-intersecting; raise :class:`SceneError` at ``where`` (naming the
    vertex or the crossing edges where it can)."""
    if ring.ndim != 2 or ring.shape[1] != 2:
        raise SceneError(where, "expected a list of [x, y] points")
    if not np.all(np.isfinite(ring)):
        k = int(np.nonzero(~np.isfinite(ring).all(axis=1))[0][0])
        raise SceneError(f"{where}[{k}]", "non-finite number")
    distinct = np.unique(ring, axis=0)
    if len(ring) < 3 or len(distinct) < 3:
        raise SceneError(where, f"a polygon ring needs at least 3 distinct vertices, has {len(distinct)}")
    centred = distinct - distinct.mean(axis=0)
    if np.linalg.matrix_rank(centred, tol=1e-12 * max(1.0, float(np.abs(distinct).max()))) < 2:
        raise SceneError(where, "zero area: the vertices are collinear")
    ls = shapely.LinearRing(ring)
    if not ls.is_simple:
        # find the first pair of non-adjacent edges that cross, to name the vertex: one
        # spatial-index query per edge (not all pairs), and no more than about a second
        n = len(ring)
        segs = shapely.linestrings(np.stack([ring, np.roll(ring, -1, axis=0)], axis=1))
        tree = shapely.STRtree(segs)
        give_up = time.monotonic() + 1.0
        for i in range(n):
            hits = tree.query(segs[i], predicate="intersects")
            hits = np.sort(hits[hits >= i + 2])
            if i == 0:
                hits = hits[hits != n - 1]
            if len(hits):
                j = int(hits[0])
                raise SceneError(
                    f"{where}[{i}]",
                    f"self-intersecting ring: edge {i}-{(i + 1) % n} crosses edge {j}-{(j + 1) % n}",
                )
            if i % 256 == 255 and time.monotonic() > give_up:
                break
        raise SceneError(where, "self-intersecting ring")


def obstacles_plainly_valid(obstacles: Sequence[Any], bbox: shapely.Polygon, blocks: Sequence[str]) -> bool:
    """True when every obstacle passes :meth:`camtrack.scene.Scene.validate`'s checks, decided in
    vectorised passes (a scene imported from a large raster has tens of thousands of
    obstacles). A valid polygon of positive area has simple rings of at least 3 distinct,
    non-collinear vertices, so only what validity does not imply is checked besides.
    False means "look one by one" (to name the first fault), not necessarily a fault."""
    if not obstacles:
        return True
    ids = [o.id for o in obstacles]
    if len(set(ids)) != len(ids) or any(o.blocks not in blocks for o in obstacles):
        return False
    rings = [r for o in obstacles for r in (o.polygon, *o.holes)]
    if any(r.ndim != 2 or r.shape[1] != 2 or len(r) < 3 for r in rings):
        return False
    if not np.isfinite(np.concatenate(rings)).all():
        return False
    if any(shoelace(h) == 0 for o in obstacles for h in o.holes):
        return False
    try:
        geoms = np.array([o.geometry for o in obstacles], dtype=object)
    except (ValueError, TypeError, shapely.errors.GEOSException):
        return False
    return bool(shapely.is_valid(geoms).all() and (shapely.area(geoms) > 0).all()
                and shapely.covers(bbox, geoms).all())


def shoelace(ring: np.ndarray) -> float:
    """Twice the signed area of a ring (not closed), shape (n, 2)."""
    x, y = ring[:, 0], ring[:, 1]
    return float(np.dot(x, np.roll(y, -1)) - np.dot(y, np.roll(x, -1)))
