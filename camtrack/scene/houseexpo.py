"""HouseExpo floor plans (Li et al. 2019, as shipped by erl_geometry).

A plan is JSON: ``verts`` is one outer ring of *free* space in metres (interior walls
appear as thin slits cut into it), ``bbox`` ``{"min": [x, y], "max": [x, y]}`` its
extent, plus ``id``, ``room_num`` and ``room_category`` (labelled room boxes, which are
not geometry and are not imported). The obstacles are the bounding box, grown by a
margin where the free ring touches it (it always does when ``bbox`` is the ring's own
extent), minus the free polygon: one wall mass around the house with the slits as thin
walls, split into valid polygons with ``blocks="both"``, kind ``"wall"``.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import shapely

from camtrack.scene.model import DEFAULT_LIMITS, Scene, SceneError, SceneLimits, finite_points, open_ring
from camtrack.scene.raster import polygon_obstacles

__all__ = ["houseexpo_to_scene"]


def _xy(raw: Any, where: str) -> tuple[float, float]:
    if not isinstance(raw, (list, tuple)) or len(raw) != 2:
        raise SceneError(where, f"expected [x, y], got {raw!r}")
    out = []
    for i, v in enumerate(raw):
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
            raise SceneError(f"{where}[{i}]", f"expected a finite number, got {v!r}")
        out.append(float(v))
    return out[0], out[1]


def houseexpo_to_scene(doc: dict, *, name: str | None = None, margin: float = 0.2,
                       limits: SceneLimits | None = None) -> Scene:
    """Import a HouseExpo plan.

    Parameters
    ----------
    doc : dict
        The parsed JSON (``verts``, ``bbox``, optional ``id``).
    name : str, optional
        Scene name; defaults to the plan's ``id`` (else ``"houseexpo"``).
    margin : float
        How far the bounds reach beyond ``bbox`` on each side where the free ring
        touches that side (metres, > 0).

    Returns
    -------
    Scene
        Bounds: ``bbox`` grown by ``margin`` on the sides the ring touches; units
        ``"m"``; the summary in ``extra["import"]``.

    Raises
    ------
    SceneError
        For a missing or malformed ``verts`` / ``bbox``, a free ring outside its ``bbox``
        or a ring with no area.
    """
    if not isinstance(doc, dict):
        raise SceneError("", f"a HouseExpo plan must be a JSON object, got {type(doc).__name__}")
    if not (isinstance(margin, (int, float)) and not isinstance(margin, bool) and math.isfinite(margin) and margin > 0):
        raise SceneError("margin", f"must be a finite number > 0, got {margin!r}")
    if "verts" not in doc:
        raise SceneError("verts", "missing: not a HouseExpo plan")
    limits = limits or DEFAULT_LIMITS
    if isinstance(doc["verts"], list):
        limits.check(vertices=len(doc["verts"]), where="verts")
    ring = open_ring(finite_points(doc["verts"], "verts", min_points=3))
    n_distinct = len(np.unique(ring, axis=0))
    if n_distinct < 3:
        raise SceneError("verts", f"the free-space ring needs at least 3 distinct vertices, has {n_distinct}")
    if name is None:
        name = str(doc["id"]) if isinstance(doc.get("id"), (str, int)) else "houseexpo"
    if not isinstance(name, str):
        raise SceneError("name", "must be a string")
    lo_ring, hi_ring = ring.min(axis=0), ring.max(axis=0)
    bbox = doc.get("bbox")
    if bbox is None:
        lo, hi = lo_ring, hi_ring
    else:
        if not isinstance(bbox, dict) or "min" not in bbox or "max" not in bbox:
            raise SceneError("bbox", "expected {'min': [x, y], 'max': [x, y]}")
        lo = np.array(_xy(bbox["min"], "bbox.min"))
        hi = np.array(_xy(bbox["max"], "bbox.max"))
        if not np.all(hi > lo):
            raise SceneError("bbox", f"empty box: min {lo.tolist()}, max {hi.tolist()}")
        tol = 1e-9 * max(1.0, float(np.abs(np.r_[lo, hi]).max()))
        bad = np.nonzero(np.any((ring < lo - tol) | (ring > hi + tol), axis=1))[0]
        if len(bad):
            k = int(bad[0])
            raise SceneError(f"verts[{k}]", f"vertex {ring[k].tolist()} lies outside the bbox {lo.tolist()}..{hi.tolist()}")
    # grow the box on each side the free ring touches (or crosses within tolerance)
    tol = 1e-9 * max(1.0, float(np.abs(np.r_[lo, hi]).max()))
    lo = np.where(lo_ring <= lo + tol, np.minimum(lo, lo_ring) - margin, lo)
    hi = np.where(hi_ring >= hi - tol, np.maximum(hi, hi_ring) + margin, hi)
    bounds = (float(lo[0]), float(lo[1]), float(hi[0]), float(hi[1]))

    free = shapely.Polygon(ring)
    if not free.is_valid:
        free = shapely.make_valid(free)
    if free.area <= 0:
        raise SceneError("verts", "the free-space ring encloses no area")
    solid = shapely.difference(shapely.box(*bounds), free)
    obstacles = polygon_obstacles(solid, id_prefix="wall", blocks="both", kind="wall")
    rooms = doc.get("room_num")
    desc = f"HouseExpo plan {name}" + (f", {rooms} rooms" if isinstance(rooms, int) else "")
    summary = {"format": "houseexpo", "units": "m", "walls": len(obstacles),
               "rooms": rooms if isinstance(rooms, int) and not isinstance(rooms, bool) else None,
               "warnings": []}
    scene = Scene(name=name, bounds=bounds, obstacles=tuple(obstacles), units="m", description=desc,
                  extra={"import": summary})
    scene.validate(limits=limits)
    return scene

