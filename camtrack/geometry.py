"""Vectorised exact geometry: camera discs, visibility cones, segment clearance.

Everything here works on arrays of configurations at once (shapely 2's vectorised
predicates over prepared polygon geometry), so that a planner pays the Python overhead
once per batch rather than once per configuration. The answers are exact on the polygon
geometry (no raster); the planner adds a tiny safety margin ``EPS`` so that what it accepts
the exact validator accepts too.
"""

from __future__ import annotations

import numpy as np
import shapely

__all__ = [
    "EPS",
    "camera_positions",
    "cone_triangles",
    "discs_clear",
    "discs_inside",
    "triangles_clear",
    "wrap_angle",
]

#: Safety margin (scene units) the planner keeps beyond the exact limits.
EPS = 1e-7


def wrap_angle(a: np.ndarray | float) -> np.ndarray | float:
    """Wrap angles to (-pi, pi]."""
    w = np.mod(np.asarray(a) + np.pi, 2 * np.pi) - np.pi
    w = np.where(w <= -np.pi, w + 2 * np.pi, w)
    return w if np.ndim(w) else float(w)


def camera_positions(target_xy: np.ndarray, theta: np.ndarray, phi: np.ndarray, l: np.ndarray) -> np.ndarray:
    """World positions of cameras given relative (phi, l) configurations.

    The world bearing from target to camera is ``theta + pi + phi`` (spec: phi = 0 is
    right behind the target), so ``p = target + l * (cos b, sin b)``.

    Parameters
    ----------
    target_xy : ndarray, shape (..., 2)
    theta, phi, l : ndarray, broadcastable to shape (...)

    Returns
    -------
    ndarray, shape (..., 2)
    """
    b = theta + np.pi + phi
    out = np.empty(np.broadcast_shapes(np.shape(b), np.shape(l), np.shape(target_xy)[:-1]) + (2,))
    out[..., 0] = target_xy[..., 0] + l * np.cos(b)
    out[..., 1] = target_xy[..., 1] + l * np.sin(b)
    return out


def cone_triangles(cam_xy: np.ndarray, target_xy: np.ndarray, width: float) -> np.ndarray:
    """Vertices of visibility cones (spec "visibility cone").

    The triangle's apex is the camera centre; its base is the segment of length
    ``width`` centred on the target, perpendicular to the camera-target line (the must-see
    width ``s`` of the paper's figure 1).

    Parameters
    ----------
    cam_xy, target_xy : ndarray, shape (n, 2)
    width : float

    Returns
    -------
    ndarray, shape (n, 3, 2)
    """
    d = target_xy - cam_xy
    norm = np.hypot(d[:, 0], d[:, 1])
    norm = np.where(norm > 0, norm, 1.0)
    nx = -d[:, 1] / norm * (width / 2)
    ny = d[:, 0] / norm * (width / 2)
    tri = np.empty((len(cam_xy), 3, 2))
    tri[:, 0] = cam_xy
    tri[:, 1, 0] = target_xy[:, 0] + nx
    tri[:, 1, 1] = target_xy[:, 1] + ny
    tri[:, 2, 0] = target_xy[:, 0] - nx
    tri[:, 2, 1] = target_xy[:, 1] - ny
    return tri


def discs_inside(xy: np.ndarray, radius: float, bounds: tuple[float, float, float, float], *, margin: float = 0.0) -> np.ndarray:
    """Whether discs of ``radius`` centred at ``xy`` (n, 2) lie inside ``bounds``. Returns (n,) bool."""
    r = radius + margin
    xmin, ymin, xmax, ymax = bounds
    x, y = xy[:, 0], xy[:, 1]
    return (x - r >= xmin) & (x + r <= xmax) & (y - r >= ymin) & (y + r <= ymax)


def discs_clear(xy: np.ndarray, radius: float, geometry: shapely.Geometry, *, margin: float = 0.0) -> np.ndarray:
    """Whether discs centred at ``xy`` (n, 2) are clear of ``geometry`` (prepared).

    A disc is clear iff the distance from its centre to the geometry is at least
    ``radius`` (touching is allowed); ``margin`` tightens the test. Returns (n,) bool.
    """
    if geometry is None or geometry.is_empty or len(xy) == 0:
        return np.ones(len(xy), dtype=bool)
    pts = shapely.points(xy)
    r = radius + margin
    if r <= 0:
        return ~shapely.intersects(geometry, pts)
    # dwithin uses the prepared geometry; distance == r exactly counts as within, which
    # only errs on the safe side.
    return ~shapely.dwithin(geometry, pts, r)


def triangles_clear(tri: np.ndarray, geometry: shapely.Geometry) -> np.ndarray:
    """Whether triangles (n, 3, 2) meet no part of ``geometry`` (prepared). Returns (n,) bool."""
    if geometry is None or geometry.is_empty or len(tri) == 0:
        return np.ones(len(tri), dtype=bool)
    polys = shapely.polygons(np.concatenate([tri, tri[:, :1]], axis=1))
    return ~shapely.intersects(geometry, polys)
