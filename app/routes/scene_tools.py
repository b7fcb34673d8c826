"""What the page needs to edit a tour on a scene, computed server-side.

- ``GET /api/scenes/{id}/defaults``: ``{"params": ..., "weights": ..., "specs": [...],
  "scale": ...}``: the scene's scale-aware default parameters
  (:func:`camtrack.defaults.scene_defaults`) and every parameter's unit, range, step and
  group (:func:`camtrack.specs.param_specs`); the page builds its controls from them.
- ``GET /api/scenes/{id}/standable?guide_radius=r``: where a guide of radius ``r`` cannot
  stand: the obstacles grown by ``r`` and the bounds' margin of ``r`` (shapely), as
  polygons ``[[exterior, *holes], ...]`` simplified for drawing.
- ``POST /api/scenes/{id}/snap`` ``{"points": [[x, y], ...], "guide_radius": r}``: each
  point moved to the nearest spot where the guide can stand (unchanged when it can).
"""

from __future__ import annotations

import functools
import math
from dataclasses import asdict
from typing import Annotated

import shapely
from shapely.ops import nearest_points
from fastapi import APIRouter, Depends, Path, Query
from pydantic import BaseModel, ConfigDict, Field

from app.catalog import SCENE_ID_PATTERN, SceneCatalog
from app.deps import get_catalog
from app.errors import NotFound, ServiceFieldError
from app.schemas import Message
from camtrack.defaults import scene_defaults, scene_scale
from camtrack.specs import param_specs
from camtrack.params import Weights
from camtrack.scene import Scene

__all__ = ["forbidden_area", "router", "snap_points"]

#: Segments per quarter circle of the grown obstacles' polygonal arcs.
QUAD_SEGS = 8

router = APIRouter(prefix="/api/scenes", tags=["scenes"])

SceneId = Annotated[str, Path(pattern=SCENE_ID_PATTERN)]


class SceneNotFound(NotFound):
    def __init__(self, scene_id: str) -> None:
        super().__init__(f"no scene with id {scene_id!r}")


class SnapIn(BaseModel):
    model_config = ConfigDict(extra="forbid", allow_inf_nan=False)

    points: list[Annotated[list[float], Field(min_length=2, max_length=2)]] = Field(max_length=1000)
    guide_radius: float = Field(ge=0)


def _scene(catalog: SceneCatalog, scene_id: str) -> Scene:
    scene = catalog.get(scene_id)
    if scene is None:
        raise SceneNotFound(scene_id)
    return scene


@functools.lru_cache(maxsize=64)
def _areas(scene: Scene, radius: float) -> tuple[shapely.Geometry, shapely.Geometry]:
    """(forbidden, allowed) for a guide of ``radius``: what check_waypoints refuses, and the rest."""
    box = scene.bounds_polygon
    if 2.0 * radius >= min(scene.width, scene.height):  # no room inside the bounds (and no huge buffers)
        return box, shapely.Polygon()
    inner = box.buffer(-radius, join_style="mitre") if radius > 0 else box
    grown = shapely.union_all([o.geometry for o in scene.obstacles]) if scene.obstacles else shapely.Polygon()
    if radius > 0 and not grown.is_empty:
        # the buffer's arcs are chords, up to r (1 - cos(pi / 32)) inside the true grown region
        # at 8 segments a quarter: grown by r / cos(pi / 32), every chord lies outside it, so
        # every point it allows is at least r from the obstacles (what check_waypoints asks)
        grown = grown.buffer(radius / math.cos(math.pi / (4 * QUAD_SEGS)), quad_segs=QUAD_SEGS)
    forbidden = shapely.difference(box, inner).union(grown).intersection(box)
    allowed = shapely.difference(inner, grown)
    return forbidden, allowed


def forbidden_area(scene: Scene, radius: float) -> list[list[list[list[float]]]]:
    """Polygons ``[exterior, *holes]`` where a guide of ``radius`` cannot stand (simplified)."""
    forbidden, _ = _areas(scene, float(radius))
    tol = max(scene.width, scene.height) / 2000
    simple = shapely.simplify(forbidden, tol, preserve_topology=True)
    polys = getattr(simple, "geoms", [simple])
    out = []
    for p in polys:
        if isinstance(p, shapely.Polygon) and not p.is_empty:
            out.append([[[round(x, 4), round(y, 4)] for x, y in ring.coords[:-1]]
                        for ring in (p.exterior, *p.interiors)])
    return out


def snap_points(scene: Scene, radius: float, points: list[list[float]]) -> list[list[float] | None]:
    """Each point, or the nearest spot where the guide can stand (None: nowhere)."""
    forbidden, allowed = _areas(scene, float(radius))
    margin = max(scene.width, scene.height) * 1e-5
    target = allowed.buffer(-margin) if not allowed.is_empty else allowed
    if target.is_empty:
        target = allowed
    out: list[list[float] | None] = []
    for x, y in points:
        p = shapely.Point(x, y)
        if allowed.is_empty:
            out.append(None)
        elif shapely.contains(allowed, p) and shapely.distance(forbidden, p) >= margin:
            out.append([x, y])
        else:
            q = nearest_points(target, p)[0]
            out.append([round(q.x, 6), round(q.y, 6)])
    return out


@router.get("/{scene_id}/defaults", summary="The scene's default parameters and every parameter's unit, range "
                                            "and step", responses={404: {"model": Message}})
def scene_defaults_route(scene_id: SceneId, catalog: SceneCatalog = Depends(get_catalog)) -> dict:
    scene = _scene(catalog, scene_id)
    return {"params": scene_defaults(scene).to_dict(), "weights": Weights().to_dict(),
            "specs": [s.to_dict() for s in param_specs(scene)], "scale": asdict(scene_scale(scene)),
            "units": scene.units}


@router.get("/{scene_id}/standable", summary="Where a guide of this radius cannot stand (polygons)",
            responses={404: {"model": Message}})
def standable(scene_id: SceneId, catalog: SceneCatalog = Depends(get_catalog),
              guide_radius: Annotated[float, Query(ge=0, le=1e6)] = 0.0) -> dict:
    scene = _scene(catalog, scene_id)
    _check_radius(scene, guide_radius, "guide_radius")
    return {"guide_radius": guide_radius, "forbidden": forbidden_area(scene, guide_radius)}


@router.post("/{scene_id}/snap", summary="Move points to the nearest spot where the guide can stand",
             responses={404: {"model": Message}})
def snap(scene_id: SceneId, body: SnapIn, catalog: SceneCatalog = Depends(get_catalog)) -> dict:
    scene = _scene(catalog, scene_id)
    _check_radius(scene, body.guide_radius, "body.guide_radius")
    return {"points": snap_points(scene, body.guide_radius, body.points)}


def _check_radius(scene: Scene, radius: float, where: str) -> None:
    """A radius beyond the scene's size is an error (422), the same for every door."""
    if radius > max(scene.width, scene.height):
        raise ServiceFieldError(where, f"{radius:g} is larger than the scene ({max(scene.width, scene.height):g})")
