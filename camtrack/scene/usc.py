"""USC coverage-benchmark scenes (USC-ACTLab/coverage_benchmark) to scenes.

A scene is JSON whose geometry is WKT text: ``boundary`` (a polygon that holds
everything), ``targets`` and ``obstacles`` (each a ``shape`` polygon placed at the first
point of its ``path``, an optional ``velocity`` in m/s), ``cameraFoV`` (half-angle,
degrees) and ``cameras`` (``pos``, ``angle``, ``maxVelocity``, ``maxAngularVelocity``).
WKT is read by its numbers, not by a strict WKT reader: the benchmark writes degenerate
polygons such as ``POLYGON((0 5, 0 -5))`` for polylines and ``POLYGON((0 0))`` for a point.

- Bounds: the boundary's extent; the part of the bounds outside the boundary polygon
  (none when it is a rectangle) is an obstacle of kind ``exterior``.
- Obstacles, moving ones at their first position (the scene is static): ``blocks="both"``,
  kind ``obstacle``, ids ``obstacle-<k>``. A shape with no area (a polyline) becomes a
  wall 0.1 m thick along it (a warning says so).
- The tour follows the first target: the points of a moving target's path, closed (the
  target goes round its path polygon, so the tour ends where it began), or, when every
  target stands still, the targets' positions in file order (two or more). Waypoints
  inside an obstacle (at its first position) are dropped with a warning.
- Targets, cameras, ``cameraFoV`` and the moving obstacles' paths and speeds are kept in
  ``extra["usc"]``, lengths in metres, angles in degrees as the benchmark writes them.

Units ``"m"``; the summary in ``extra["import"]``.
"""

from __future__ import annotations

import math
import re
from typing import Any

import numpy as np
import shapely

from camtrack.scene.model import DEFAULT_LIMITS, Obstacle, Scene, SceneError, SceneLimits, Tour
from camtrack.scene.raster import polygon_obstacles

__all__ = ["is_usc_scene", "parse_wkt_points", "usc_to_scene"]

_WKT = re.compile(r"^\s*(POLYGON|POINT|LINESTRING)\s*\(+(.*?)\)+\s*$", re.IGNORECASE | re.DOTALL)
_NUM = re.compile(r"[-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?")
_WALL = 0.1


def is_usc_scene(doc: Any) -> bool:
    """Whether a parsed JSON document looks like a USC coverage-benchmark scene."""
    return isinstance(doc, dict) and isinstance(doc.get("boundary"), str) and ("targets" in doc or "cameras" in doc)


def parse_wkt_points(text: Any, where: str) -> np.ndarray:
    """The points of a WKT ``POLYGON``, ``LINESTRING`` or ``POINT`` (one ring), by its numbers.

    Returns
    -------
    ndarray, shape (n, 2)
        The points in order (a closing point equal to the first is dropped).

    Raises
    ------
    SceneError
        For text that is not one of those WKT forms, an odd count of numbers or
        non-finite values.
    """
    if not isinstance(text, str):
        raise SceneError(where, f"expected WKT text such as 'POLYGON((0 0, 1 0, 1 1))', got {text!r}")
    m = _WKT.match(text)
    if m is None:
        raise SceneError(where, f"expected WKT POLYGON, LINESTRING or POINT, got {text[:60]!r}")
    if "),(" in re.sub(r"\s", "", m.group(2)):
        raise SceneError(where, "polygons with holes or several parts are not supported")
    for token in re.split(r"[\s,]+", m.group(2).strip()):
        if token and not _NUM.fullmatch(token):
            raise SceneError(where, f"not a number in WKT: {token[:20]!r}")
    nums = [float(v) for v in _NUM.findall(m.group(2))]
    if not nums or len(nums) % 2:
        raise SceneError(where, f"WKT needs pairs of numbers 'x y', got {len(nums)} numbers")
    pts = np.asarray(nums, dtype=float).reshape(-1, 2)
    if not np.isfinite(pts).all():
        raise SceneError(where, "non-finite number in WKT")
    if len(pts) > 1 and np.array_equal(pts[0], pts[-1]):
        pts = pts[:-1]
    return pts


def _number(d: dict, key: str, where: str, default: float | None = None) -> float | None:
    v = d.get(key, default)
    if v is None:
        return None
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
        raise SceneError(f"{where}.{key}", f"expected a finite number, got {v!r}")
    return float(v)


def _items(doc: dict, key: str) -> list[dict]:
    raw = doc.get(key, [])
    if raw is None:
        return []
    if not isinstance(raw, list) or not all(isinstance(o, dict) for o in raw):
        raise SceneError(key, "must be a list of objects")
    return raw


def _placed(item: dict, where: str) -> tuple[np.ndarray, np.ndarray]:
    """A shape (points) moved to the first point of its path, and the path."""
    shape = parse_wkt_points(item.get("shape"), f"{where}.shape")
    path = parse_wkt_points(item.get("path", "POINT(0 0)"), f"{where}.path")
    return shape + path[0], path


def _shape_geometry(pts: np.ndarray) -> tuple[shapely.Geometry, bool]:
    """A placed shape as a polygon, or a thin wall along it when it has no area."""
    if len(pts) >= 3:
        g = shapely.Polygon(pts)
        if not g.is_valid:
            g = shapely.make_valid(g)
        if g.area > 0:
            return g, False
    line = shapely.LineString(pts) if len(pts) >= 2 else shapely.Point(pts[0])
    return shapely.buffer(line, _WALL / 2.0, cap_style="flat" if len(pts) >= 2 else "round"), True


def usc_to_scene(doc: dict, *, name: str = "usc", limits: SceneLimits | None = None) -> Scene:
    """Import a USC coverage-benchmark scene (see the module docstring).

    Parameters
    ----------
    doc : dict
        The parsed JSON.
    name : str
        The scene's name (the loader gives the file's stem).
    limits : SceneLimits, optional

    Returns
    -------
    Scene

    Raises
    ------
    SceneError
        Naming the member at fault (``boundary``, ``obstacles[2].shape``, ...).
    """
    if not isinstance(doc, dict):
        raise SceneError("", f"a USC scene must be a JSON object, got {type(doc).__name__}")
    limits = limits or DEFAULT_LIMITS
    targets, obstacles_raw, cameras = _items(doc, "targets"), _items(doc, "obstacles"), _items(doc, "cameras")
    limits.check(obstacles=len(obstacles_raw) + 1)
    boundary_pts = parse_wkt_points(doc.get("boundary"), "boundary")
    if len(boundary_pts) < 3:
        raise SceneError("boundary", "the boundary needs at least 3 points")
    boundary = shapely.Polygon(boundary_pts)
    if not boundary.is_valid or boundary.area <= 0:
        raise SceneError("boundary", "the boundary must be a simple polygon with an area")
    lo, hi = boundary_pts.min(axis=0), boundary_pts.max(axis=0)
    bounds = (float(lo[0]), float(lo[1]), float(hi[0]), float(hi[1]))
    warnings: list[str] = []
    obstacles: list[Obstacle] = []
    moving = []
    for k, item in enumerate(obstacles_raw):
        pts, path = _placed(item, f"obstacles[{k}]")
        g, thin = _shape_geometry(pts)
        if thin:
            warnings.append(f"obstacles[{k}] has no area: taken as a wall {_WALL:g} m thick along its points")
        g = shapely.intersection(g, boundary)
        parts = polygon_obstacles(g, id_prefix=f"obstacle-{k}", blocks="both", kind="obstacle")
        if len(parts) == 1:
            parts = [Obstacle(f"obstacle-{k}", parts[0].polygon, parts[0].holes, "both", None, "obstacle")]
        obstacles += parts
        if len(path) > 1:
            moving.append({"id": f"obstacle-{k}", "path": path.tolist(),
                           "velocity": _number(item, "velocity", f"obstacles[{k}]")})
    exterior = polygon_obstacles(shapely.difference(shapely.box(*bounds), boundary), id_prefix="exterior",
                                 blocks="both", kind="exterior")
    obstacles += exterior
    if moving:
        warnings.append(f"{len(moving)} moving obstacles placed at the first point of their path (the scene is static)")
    tour, how = _tour(targets, obstacles, warnings)
    usc = {
        "camera_fov_half_angle_deg": _number(doc, "cameraFoV", "cameraFoV"),
        "targets": [_target(t, f"targets[{k}]") for k, t in enumerate(targets)],
        "cameras": [_camera(c, f"cameras[{k}]") for k, c in enumerate(cameras)],
        "moving_obstacles": moving,
    }
    summary = {"format": "usc", "units": "m", "obstacles": len(obstacles) - len(exterior),
               "exterior": len(exterior), "targets": len(targets), "cameras": len(cameras), "tour": how,
               "warnings": warnings}
    scene = Scene(name, bounds, tuple(obstacles), tour, "m",
                  f"USC coverage benchmark scene: {len(targets)} targets, {len(obstacles_raw)} obstacles, "
                  f"{len(cameras)} cameras", {"import": summary, "usc": usc})
    scene.validate(limits=limits)
    return scene


def _target(t: dict, where: str) -> dict[str, Any]:
    shape, path = _placed(t, where)
    return {"shape": shape.tolist(), "path": path.tolist(), "velocity": _number(t, "velocity", where)}


def _camera(c: dict, where: str) -> dict[str, Any]:
    pos = parse_wkt_points(c.get("pos"), f"{where}.pos")
    return {"pos": pos[0].tolist(), "angle_deg": _number(c, "angle", where),
            "max_velocity": _number(c, "maxVelocity", where),
            "max_angular_velocity": _number(c, "maxAngularVelocity", where)}


def _tour(targets: list[dict], obstacles: list[Obstacle], warnings: list[str]) -> tuple[Tour | None, str | None]:
    """The default tour from the targets (see the module docstring) and how it was made."""
    if not targets:
        return None, None
    _, path = _placed(targets[0], "targets[0]")
    if len(path) >= 2:
        pts, how = np.vstack([path, path[:1]]), "the first target's path, closed"
    else:
        pts = np.array([_placed(t, f"targets[{k}]")[1][0] for k, t in enumerate(targets)])
        how = "the targets' positions in file order"
    geoms = [o.geometry for o in obstacles]
    keep = [p for p in pts if not any(g.intersects(shapely.Point(p)) for g in geoms)]
    if len(keep) < len(pts):
        warnings.append(f"{len(pts) - len(keep)} tour waypoints inside obstacles dropped")
    keep = [p for i, p in enumerate(keep) if i == 0 or not np.array_equal(p, keep[i - 1])]
    if len(keep) < 2:
        return None, None
    return Tour(np.asarray(keep, dtype=float)), how
