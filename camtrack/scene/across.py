"""A tour across a scene that has none: two far-apart spots of its largest open area.

For maps imported without a tour (a ROS map, a HouseExpo plan, a floor plan), this picks
a start and a goal where a guide and a camera have room: the free space (the bounds less
the motion-blocking obstacles) shrunk by a clearance, its largest connected part, and in
it, on a lattice of points, the point farthest from the part's centre and the point
farthest from that one. Deterministic; exact geometry (shapely).

Examples
--------
>>> from camtrack.scene import Scene
>>> sc = Scene.from_dict({"name": "hall", "units": "m", "bounds": [0, 0, 20, 10], "obstacles": []})
>>> across_waypoints(sc, clearances=(1.0,)).round(1).tolist()
[[1.0, 1.0], [19.0, 9.0]]
"""

from __future__ import annotations

import numpy as np
import shapely

from camtrack.errors import SceneError
from camtrack.scene.model import Scene

__all__ = ["LATTICE", "across_waypoints"]

#: Lattice points along the longer side of the chosen open area.
LATTICE = 40


def _largest_part(scene: Scene, clearance: float) -> shapely.Geometry | None:
    free = shapely.difference(shapely.buffer(scene.bounds_polygon, -clearance),
                              shapely.buffer(scene.motion_geometry, clearance))
    parts = [g for g in getattr(free, "geoms", [free]) if isinstance(g, shapely.Polygon) and not g.is_empty]
    return max(parts, key=lambda g: g.area) if parts else None


def across_waypoints(scene: Scene, *, clearances: tuple[float, ...], min_span: float = 0.1) -> np.ndarray:
    """Two waypoints across ``scene``'s largest open area.

    Parameters
    ----------
    scene : Scene
    clearances : tuple of float
        Clearances from obstacles and the bounds to try, in order (scene units): the first
        whose two points are at least ``min_span`` apart is used, else the farthest pair.
    min_span : float
        A fraction of the scene's longer side.

    Returns
    -------
    ndarray, shape (2, 2)

    Raises
    ------
    SceneError
        No clearance leaves room for two points.
    """
    best: np.ndarray | None = None
    span = 0.0
    for clearance in clearances:
        part = _largest_part(scene, float(clearance))
        if part is None:
            continue
        x0, y0, x1, y1 = part.bounds
        step = max(x1 - x0, y1 - y0) / LATTICE
        if step <= 0:
            continue
        gx, gy = np.meshgrid(np.arange(x0, x1 + step / 2, step), np.arange(y0, y1 + step / 2, step))
        pts = np.column_stack([gx.ravel(), gy.ravel()])
        inside = pts[shapely.covers(part, shapely.points(pts))]
        if len(inside) < 2:
            continue
        a = inside[np.argmax(np.hypot(*(inside - inside.mean(axis=0)).T))]
        b = inside[np.argmax(np.hypot(*(inside - a).T))]
        if float(np.hypot(*(b - a))) > span:
            best, span = np.array([a, b], dtype=float), float(np.hypot(*(b - a)))
        if span >= min_span * max(scene.width, scene.height):
            break
    if best is None:
        raise SceneError("waypoints", f"scene {scene.name!r} has no open area for a tour with a clearance of "
                                      f"{min(clearances):g} {scene.units}")
    return best
