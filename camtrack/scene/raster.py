"""Occupancy rasters to obstacle polygons.

Shared by the grid importers (MovingAI ``.map``, ROS occupancy maps). The raster is
merged in integer cell coordinates, where every operation is exact: each row's runs of
blocked cells become boxes, vertically identical runs are merged into taller boxes, and
``shapely.union_all`` fuses them. The union is then simplified within half a cell (the
staircase of a diagonal wall becomes a straight edge), repaired, split into polygons
(holes kept) and only then mapped to world coordinates.
"""

from __future__ import annotations

import math

import numpy as np
import shapely

from camtrack.scene.model import BLOCKS, Obstacle, SceneError, SceneLimits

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


def _runs_to_boxes(blocked: np.ndarray, max_runs: int | None = None) -> np.ndarray:
    """Merge blocked cells into axis-aligned boxes in cell coordinates.

    Parameters
    ----------
    blocked : ndarray of bool, shape (H, W)
        Row 0 at cell-y 0 (bottom-up).

    Returns
    -------
    ndarray of int, shape (n, 4)
        Boxes ``(c0, r0, c1, r1)``, half-open cell ranges ``[c0, c1) x [r0, r1)``.
    """
    h, w = blocked.shape
    padded = np.zeros((h, w + 2), dtype=np.int8)
    padded[:, 1:-1] = blocked
    d = np.diff(padded, axis=1)  # (H, W + 1): +1 at a run start, -1 one past its end
    if max_runs is not None:
        runs = int(np.count_nonzero(d == 1))
        if runs > max_runs:
            raise SceneError("raster", f"too detailed: {runs} runs of blocked cells exceed the limit of {max_runs} "
                                       "(from the polygon vertex limit); clean or downsample the map")
    rs, cs = np.nonzero(d == 1)
    re, ce = np.nonzero(d == -1)
    # np.nonzero is row-major, so starts and ends pair up run by run
    assert np.array_equal(rs, re)
    if len(rs) == 0:
        return np.zeros((0, 4), dtype=np.int64)
    # Merge runs with the same span in consecutive rows into one taller box.
    order = np.lexsort((rs, ce, cs))  # group by span, then by row
    rs, cs, ce = rs[order], cs[order], ce[order]
    new = np.ones(len(rs), dtype=bool)
    new[1:] = (cs[1:] != cs[:-1]) | (ce[1:] != ce[:-1]) | (rs[1:] != rs[:-1] + 1)
    first = np.nonzero(new)[0]
    last = np.r_[first[1:], len(rs)] - 1
    boxes = np.stack([cs[first], rs[first], ce[first], rs[last] + 1], axis=1)
    return boxes.astype(np.int64)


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
        When given, a raster needing more than ``max_vertices / 4`` boxes (each box has
        four corners; a noisy map gives one per run of blocked cells) is refused before
        the union, which is the expensive step.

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
    boxes = _runs_to_boxes(grid, None if limits is None else 4 * limits.max_vertices)
    if limits is not None and 4 * len(boxes) > limits.max_vertices:
        raise SceneError(
            "raster",
            f"too detailed: {len(boxes)} runs of blocked cells ({4 * len(boxes)} box corners) exceed the limit of "
            f"{limits.max_vertices} polygon vertices per scene; clean or downsample the map",
        )
    merged = shapely.union_all(shapely.box(boxes[:, 0], boxes[:, 1], boxes[:, 2], boxes[:, 3]))
    simple = shapely.simplify(merged, 0.5, preserve_topology=True)
    simple = shapely.make_valid(simple)
    frame = shapely.box(0, 0, w, h)
    if not frame.covers(simple):  # simplification only drops vertices; belt and braces
        simple = shapely.intersection(simple, frame)

    x0, y0 = float(origin[0]), float(origin[1])
    res = float(resolution)
    out: list[Obstacle] = []
    for poly in polygon_parts(simple):
        if poly.area <= 0:
            continue
        poly = shapely.orient_polygons(poly)
        shell = _to_world(np.asarray(poly.exterior.coords)[:-1], x0, y0, res)
        holes = tuple(
            _to_world(np.asarray(r.coords)[:-1], x0, y0, res)
            for r in poly.interiors
            if shapely.Polygon(r).area > 0
        )
        ob = Obstacle(f"{id_prefix}-{len(out)}", shell, holes, blocks, None, kind)
        if not ob.geometry.is_valid:  # float mapping broke a ring: repair, keep pieces
            out += polygon_obstacles(ob.geometry, id_prefix=id_prefix, blocks=blocks, kind=kind, start=len(out))
            continue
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


def _to_world(ring: np.ndarray, x0: float, y0: float, res: float) -> np.ndarray:
    """Map cell coordinates, shape (n, 2), to world coordinates, shape (n, 2)."""
    return np.column_stack([x0 + ring[:, 0] * res, y0 + ring[:, 1] * res])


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
