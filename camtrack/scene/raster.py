"""Occupancy rasters to obstacle polygons.

Shared by the grid importers (MovingAI ``.map``, ROS occupancy maps). The boundary of
the blocked cells is traced exactly in integer cell coordinates
(:func:`camtrack.scene.contours.blocked_polygons`: one polygon with holes per
4-connected region, no overlay), each polygon is simplified on its own within half a
cell (the staircase of a diagonal wall becomes a straight edge; topology kept within the
polygon), repaired where needed and only then mapped to world coordinates, all in
vectorised passes. Simplified obstacles may touch or overlap their neighbours, which the
scene model allows; their union differs from the blocked cells by at most half a cell
along the boundary. A 4000 x 4000 map imports in about a second.
"""

from __future__ import annotations

import math

import numpy as np
import shapely

from camtrack.scene.contours import blocked_polygons
from camtrack.scene.model import BLOCKS, Obstacle, SceneError, SceneLimits
from camtrack.scene.rings import shoelace

__all__ = ["occupancy_to_obstacles", "polygon_obstacles", "polygon_parts", "raster_bounds"]


def raster_bounds(
    shape: tuple[int, int], *, origin: tuple[float, float], resolution: float
) -> tuple[float, float, float, float]:
    """World bounds ``(xmin, ymin, xmax, ymax)`` of a raster of ``shape`` (H, W).

    Computed with the same arithmetic as the obstacle vertices, so obstacles that
    touch the raster's edge lie exactly on these bounds.
    """
    h, w = shape
    x0, y0 = float(origin[0]), float(origin[1])
    return (x0, y0, x0 + w * resolution, y0 + h * resolution)


def occupancy_to_obstacles(
    blocked: np.ndarray,
    *,
    origin: tuple[float, float] = (0.0, 0.0),
    resolution: float,
    row0_is_top: bool,
    blocks: str = "both",
    id_prefix: str = "occ",
    kind: str | None = None,
    limits: SceneLimits | None = None,
) -> list[Obstacle]:
    """Turn an occupancy raster into obstacle polygons.

    Parameters
    ----------
    blocked : ndarray of bool, shape (H, W)
        True where a cell is blocked.
    origin : (float, float)
        World coordinates of the raster's lower-left corner (the outer corner of the
        bottom-left cell).
    resolution : float
        Cell size in world units, > 0.
    row0_is_top : bool
        True if ``blocked[0]`` is the top row (image convention: y decreases with the
        row index), False if it is the bottom row.
    blocks : {"both", "motion", "view"}
        What the obstacles block.
    id_prefix : str
        Obstacles are named ``f"{id_prefix}-{k}"``, k = 0, 1, ...
    kind : str or None
        Label put on every obstacle.
    limits : SceneLimits, optional
        When given, a raster whose blocked cells' boundary has more than
        ``4 * max_vertices`` corners (before simplification; a noisy map has four per
        speck) is refused once they are counted, before any ring is built; the scene's
        own vertex limit applies to the simplified polygons.

    Returns
    -------
    list of Obstacle
        Valid polygons (holes kept, exterior counter-clockwise, holes clockwise), each
        inside :func:`raster_bounds` of the raster. Their union differs from the union
        of the blocked cells by at most half a cell along the boundary (the
        simplification tolerance).

    Raises
    ------
    SceneError
        For a raster that is not 2-D, a bad resolution/origin or an unknown ``blocks``.
    """
    arr = _checked_raster(blocked, origin, resolution, blocks)
    h, w = arr.shape
    if h == 0 or w == 0 or not arr.any():
        return []

    # Cell coordinates, bottom-up: cell row j spans y in [j, j + 1).
    grid = arr[::-1] if row0_is_top else arr
    polys = _repaired(blocked_polygons(grid, max_corners=None if limits is None else 4 * limits.max_vertices))
    polys = _repaired(shapely.simplify(polys, 0.5, preserve_topology=True))
    lo, hi = shapely.bounds(polys)[:, :2].min(axis=0), shapely.bounds(polys)[:, 2:].max(axis=0)
    if lo.min() < 0 or hi[0] > w or hi[1] > h:  # simplification only drops vertices; belt and braces
        polys = _repaired(shapely.intersection(polys, shapely.box(0, 0, w, h)))
    x0, y0, res = float(origin[0]), float(origin[1]), float(resolution)
    world = shapely.transform(polys, lambda c: np.column_stack([x0 + c[:, 0] * res, y0 + c[:, 1] * res]))
    ok = shapely.is_valid(world)
    out = _obstacles_from_polygons(world[ok], id_prefix, blocks, kind)
    for g in world[~ok]:  # float mapping broke a ring: repair, keep the pieces
        out += polygon_obstacles(g, id_prefix=id_prefix, blocks=blocks, kind=kind, start=len(out))
    return out


def _repaired(polys: np.ndarray) -> np.ndarray:
    """Valid polygons with area: invalid ones repaired (``make_valid``) and split into their
    polygonal parts, each oriented (exterior counter-clockwise); parts without area dropped."""
    polys = np.asarray(polys, dtype=object)
    bad = ~shapely.is_valid(polys)
    if bad.any():
        fixed = [p for g in shapely.make_valid(polys[bad]) for p in polygon_parts(g)]
        fixed_arr = shapely.orient_polygons(np.array(fixed, dtype=object)) if fixed else np.empty(0, dtype=object)
        polys = np.concatenate([polys[~bad], fixed_arr])
    polys = polys[shapely.get_type_id(polys) == shapely.GeometryType.POLYGON]
    return polys[shapely.area(polys) > 0]


def _obstacles_from_polygons(polys: np.ndarray, id_prefix: str, blocks: str, kind: str | None) -> list[Obstacle]:
    """Obstacles from valid polygons, their rings read in one vectorised pass (zero-area
    holes dropped); each obstacle keeps its polygon as its geometry."""
    if len(polys) == 0:
        return []
    _, coords, (ring_off, poly_off) = shapely.to_ragged_array(polys)
    out: list[Obstacle] = []
    for k, g in enumerate(polys):
        r0, r1 = int(poly_off[k]), int(poly_off[k + 1])
        shell = coords[ring_off[r0] : ring_off[r0 + 1] - 1]
        holes = tuple(coords[ring_off[r] : ring_off[r + 1] - 1] for r in range(r0 + 1, r1))
        kept = tuple(hole for hole in holes if shoelace(hole) != 0)
        ob = Obstacle(f"{id_prefix}-{len(out)}", shell, kept, blocks, None, kind)
        if len(kept) == len(holes):
            ob.__dict__["geometry"] = g  # the same polygon the obstacle would build
        out.append(ob)
    return out


def _checked_raster(blocked: np.ndarray, origin: tuple[float, float], resolution: float, blocks: str) -> np.ndarray:
    """The raster as an array, after checking :func:`occupancy_to_obstacles`' arguments."""
    arr = np.asarray(blocked)
    if arr.ndim != 2:
        raise SceneError("raster", f"expected a 2-D (H, W) array, got shape {arr.shape}")
    if arr.dtype != bool:
        raise SceneError("raster", f"expected a boolean array, got dtype {arr.dtype}")
    if isinstance(resolution, bool) or not isinstance(resolution, (int, float, np.floating, np.integer)):
        raise SceneError("raster.resolution", f"expected a number, got {resolution!r}")
    if not (math.isfinite(resolution) and resolution > 0):
        raise SceneError("raster.resolution", f"must be a finite number > 0, got {resolution!r}")
    if len(origin) != 2 or not all(math.isfinite(float(v)) for v in origin):
        raise SceneError("raster.origin", f"must be two finite numbers, got {origin!r}")
    if blocks not in BLOCKS:
        raise SceneError("raster.blocks", f"unknown value {blocks!r}; use one of {', '.join(BLOCKS)}")
    return arr


def polygon_parts(g: shapely.Geometry) -> list[shapely.Polygon]:
    """The polygonal parts of any geometry (lines and points dropped), in order."""
    if g is None or g.is_empty:
        return []
    if isinstance(g, shapely.Polygon):
        return [g]
    if isinstance(g, (shapely.MultiPolygon, shapely.GeometryCollection)):
        return [p for part in shapely.get_parts(g) for p in polygon_parts(part)]
    return []


def polygon_obstacles(
    geom: shapely.Geometry,
    *,
    id_prefix: str,
    blocks: str = "both",
    kind: str | None = None,
    height: float | None = None,
    start: int = 0,
) -> list[Obstacle]:
    """Split any geometry into valid, oriented polygon obstacles.

    The geometry is repaired (``make_valid``), its polygonal parts kept (lines and
    points from the repair dropped), each oriented (exterior counter-clockwise) and
    named ``f"{id_prefix}-{k}"`` from ``k = start``. Parts with no area are dropped.
    """
    if geom is None or geom.is_empty:
        return []
    if not geom.is_valid:
        geom = shapely.make_valid(geom)
    out: list[Obstacle] = []
    for poly in polygon_parts(geom):
        if poly.area <= 0:
            continue
        poly = shapely.orient_polygons(poly)
        holes = tuple(np.asarray(r.coords)[:-1] for r in poly.interiors if shapely.Polygon(r).area > 0)
        out.append(
            Obstacle(
                f"{id_prefix}-{start + len(out)}",
                np.asarray(poly.exterior.coords)[:-1],
                holes,
                blocks,
                height,
                kind,
            )
        )
    return out
