"""Waypoints: the one parser (JSON lists to arrays) and the one checker (can the guide stand
there?) that requests, replans, scene tours and the guide's planner all use.

The rule (paper section 2: every obstacle obstructs the target, and a guide standing inside
a curtain could never be seen): a waypoint is usable by a guide of radius ``r`` iff it lies
``r`` inside the bounds and at least ``r`` from **every** obstacle (strictly outside it when
``r == 0``), whatever the obstacle blocks.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any, Protocol

import numpy as np
import shapely

from camtrack.errors import SceneError, fmt_point

__all__ = ["Workspace", "check_waypoints", "parse_waypoints"]


class Workspace(Protocol):
    """What the checker needs of a scene (:class:`camtrack.scene.Scene` is one)."""

    bounds: tuple[float, float, float, float]
    obstacles: Sequence[Any]  # each with ``geometry``, ``id`` and ``blocks``


def parse_waypoints(raw: Any, *, where: str = "waypoints", min_count: int = 2) -> np.ndarray:
    """Read ``[[x, y], ...]`` (JSON numbers) into an array, naming the first bad entry.

    Parameters
    ----------
    raw : list
    where : str
        The field's path, for errors (``"waypoints[2]"``).
    min_count : int
        How many waypoints are needed at least.

    Returns
    -------
    ndarray, shape (k, 2)

    Raises
    ------
    SceneError

    Examples
    --------
    >>> parse_waypoints([[1, 2], [3.5, 4]]).tolist()
    [[1.0, 2.0], [3.5, 4.0]]
    >>> parse_waypoints([[1, 2], [3, True]])
    Traceback (most recent call last):
    ...
    camtrack.errors.SceneError: waypoints[1]: expected [x, y] numbers, got [3, True]
    """
    if not isinstance(raw, list) or len(raw) < min_count:
        plural = "waypoint" if min_count == 1 else "waypoints"
        raise SceneError(where, f"give at least {min_count} {plural} as [[x, y], ...]")
    for i, w in enumerate(raw):
        if (not isinstance(w, (list, tuple)) or len(w) != 2
                or not all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in w)):
            raise SceneError(f"{where}[{i}]", f"expected [x, y] numbers, got {w!r}")
        if not all(math.isfinite(v) for v in w):
            raise SceneError(f"{where}[{i}]", f"waypoint {i} has a non-finite coordinate {list(w)!r}")
    return np.asarray(raw, dtype=float).reshape(-1, 2)


def check_waypoints(scene: Workspace, waypoints: Any, *, radius: float = 0.0, where: str = "waypoints",
                    min_count: int = 1) -> np.ndarray:
    """Check that a guide of ``radius`` can stand at every waypoint; return them as an array.

    Parameters
    ----------
    scene : Workspace
        A :class:`camtrack.scene.Scene`.
    waypoints : array_like, shape (k, 2)
    radius : float
        The guide's radius (0: the point itself must be outside every obstacle).
    where : str
        The field's path, for errors.
    min_count : int

    Returns
    -------
    ndarray, shape (k, 2)

    Raises
    ------
    SceneError
        ``where[i]`` for a waypoint outside the bounds, too near their edge, inside an
        obstacle or closer than ``radius`` to one; ``where`` for a wrong shape or count.
    """
    try:
        wps = np.asarray(waypoints, dtype=float)
    except (TypeError, ValueError):
        raise SceneError(where, "must be an array of [x, y] points") from None
    if wps.ndim != 2 or wps.shape[1] != 2:
        raise SceneError(where, f"must have shape (k, 2), got {wps.shape}")
    if len(wps) < min_count:
        raise SceneError(where, f"a tour needs at least {min_count} waypoints, got {len(wps)}")
    xmin, ymin, xmax, ymax = scene.bounds
    for i, p in enumerate(wps):
        if not np.all(np.isfinite(p)):
            raise SceneError(f"{where}[{i}]", f"waypoint {i} has a non-finite coordinate {p.tolist()}")
        if not (xmin <= p[0] <= xmax and ymin <= p[1] <= ymax):
            raise SceneError(f"{where}[{i}]", f"waypoint {i} at {fmt_point(p)} lies outside the bounds {list(scene.bounds)}")
        if not (xmin + radius <= p[0] <= xmax - radius and ymin + radius <= p[1] <= ymax - radius):
            raise SceneError(f"{where}[{i}]", f"waypoint {i} at {fmt_point(p)} is closer than guide_radius "
                                              f"{radius:g} to the edge of the bounds")
    if not scene.obstacles or len(wps) == 0:
        return wps
    geoms = np.array([o.geometry for o in scene.obstacles], dtype=object)
    d = shapely.distance(geoms[None, :], shapely.points(wps)[:, None])  # (k, n_obstacles)
    for i in range(len(wps)):
        j = int(np.argmin(d[i]))
        o = scene.obstacles[j]
        kind = {"both": "", "motion": "motion-only ", "view": "view-only "}[o.blocks]
        if d[i, j] == 0:
            note = " (view-only obstacles block the guide too: it could never be seen there)" \
                if o.blocks == "view" else ""
            raise SceneError(f"{where}[{i}]", f"waypoint {i} at {fmt_point(wps[i])} lies inside {kind}obstacle {o.id!r}{note}")
        if d[i, j] < radius:
            raise SceneError(f"{where}[{i}]", f"waypoint {i} at {fmt_point(wps[i])} is {d[i, j]:.3g} from {kind}obstacle "
                                              f"{o.id!r}, closer than guide_radius {radius:g}")
    return wps
