"""GeoJSON FeatureCollections to and from the :class:`Scene` model.

Coordinates
-----------
RFC 7946 GeoJSON is CRS84 longitude/latitude, projected to local metres about the
centre of the data and shifted so the bounds start at (0, 0)
(:mod:`camtrack.scene.geojson_read`): the features' extent grown by ``margin`` metres on
every side, or the projected top-level ``bbox`` if there is one. A longitude outside
[-180, 180] or latitude outside [-90, 90] is a :class:`SceneError`.

A top-level foreign member ``"coordinates": "planar"`` (what :func:`scene_to_geojson`
writes) makes the document *planar*: coordinates used as they are, in its ``units``, no
shift. Otherwise a legacy (2008 GeoJSON) ``crs`` member is read with pyproj
(:mod:`camtrack.scene.crs`): CRS84 / WGS 84 as above; a projected CRS whose scale at the
data is within 1 % of 1 as metres (feet converted), planar, units ``"m"``; any other
projected CRS (Web Mercator) reprojected through WGS 84 like CRS84 data; an unknown
CRS, or a geographic one other than WGS 84, is refused naming ``crs``.

Only Polygon and MultiPolygon features are read; LineString, Point and features with a
null geometry are ignored (and counted in the summary).

Dialects
--------
(a) camtrack's own, when ``properties`` has ``blocks`` or none of ``type``, ``category``,
``class``, ``indoor``: ``properties.blocks`` (default ``"both"``), ``properties.height``,
``properties.id`` (else the feature's ``id``, else ``feature-<index>``) and
``properties.kind``. Such polygons are taken exactly as given (an invalid one is an
error); the parts of a MultiPolygon get ids ``<id>-<k>``. Top-level foreign members
``name``, ``description``, ``units``, ``tour`` and ``extra`` round-trip through
:func:`scene_to_geojson`.

(b) typed floor plans (WRLD indoor maps and the like: a ``type`` / ``category`` /
``class`` / ``indoor`` value and no ``blocks``), read by role
(:mod:`camtrack.scene.floorplan`): the floor outline (``building_outline``, ``floor``,
``level``, ...) is the walkable area and the rest of the bounds becomes walls of kind
``exterior``; walls, glass, doors (cut out of walls), rooms (free), holes in the floor,
annotations and other obstacles.

The floor outline by extent: when no feature has the floor role, a polygon feature
without ``blocks`` and without a recognised role that covers every other feature is
taken as the floor outline (with a warning naming how much of the bounds it covers).

The import summary (``extra["import"]``: format, feature counts per role, warnings) is
recorded unless every feature is in camtrack's explicit dialect (all have ``blocks``)
and nothing was reprojected: such a document is taken exactly as given, and a scene
written by :func:`scene_to_geojson` reads back to the same scene.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import shapely

from camtrack.scene.crs import CrsReading, read_crs
from camtrack.scene.floorplan import renamed, role_of, role_value, typed_obstacles
from camtrack.scene.geojson_read import (EARTH_RADIUS_M, Feature, Frame, number_prop, project_lonlat, read_bbox,
                                         read_features)
from camtrack.scene.model import BLOCKS, DEFAULT_LIMITS, Obstacle, Scene, SceneError, SceneLimits, Tour, count_points, \
    finite_points

__all__ = ["EARTH_RADIUS_M", "geojson_to_scene", "project_lonlat", "scene_to_geojson"]


def _mode(doc: dict[str, Any]) -> str | None:
    """``planar`` or ``lonlat`` from the ``coordinates`` member, None without one."""
    mode = doc.get("coordinates")
    if mode is None:
        return None
    if mode == "planar":
        return "planar"
    if isinstance(mode, str) and mode.lower() in ("crs84", "lonlat", "wgs84"):
        return "lonlat"
    raise SceneError("coordinates", f"unknown value {mode!r}; use 'planar' (or omit for CRS84 lon/lat)")


def _convert(reading: CrsReading, pts: np.ndarray, where: str) -> np.ndarray:
    """Document coordinates to what the frame reads: planar metres or lon/lat."""
    if reading.kind == "reproject":
        out = reading.to_lonlat(pts)
        if not np.isfinite(out).all():
            raise SceneError(where, f"coordinates outside the area of crs {reading.name!r}")
        return out
    if reading.scale != 1.0:
        return pts * reading.scale
    return pts


def _converted_bbox(reading: CrsReading, bbox):
    if bbox is None or (reading.kind != "reproject" and reading.scale == 1.0):
        return bbox
    x0, y0, x1, y1 = bbox
    c = _convert(reading, np.array([[x0, y0], [x1, y0], [x1, y1], [x0, y1]], dtype=float), "bbox")
    return (float(c[:, 0].min()), float(c[:, 1].min()), float(c[:, 0].max()), float(c[:, 1].max()))


# ---------------------------------------------------------------------- conversion
def geojson_to_scene(
    doc: dict,
    *,
    name: str | None = None,
    margin: float = 1.0,
    outside_blocks: str | None = "both",
    wall_thickness: float = 0.15,
    limits: SceneLimits | None = None,
) -> Scene:
    """Import a GeoJSON FeatureCollection (camtrack dialect or a typed floor plan).

    Parameters
    ----------
    doc : dict
        The parsed GeoJSON.
    name : str, optional
        Scene name; defaults to the document's ``name`` member, else ``"geojson"``.
    margin : float
        Space added around the features' extent when there is no ``bbox`` (metres, or
        the planar document's units), >= 0.
    outside_blocks : {"both", "motion", "view"} or None
        Typed floor plans: what the space outside the floor outline blocks.
    wall_thickness : float
        Typed floor plans: thickness of walls derived from room boundaries, > 0.
    limits : SceneLimits, optional
        Caps on features and vertices, checked in the raw document first.

    Returns
    -------
    Scene
        With the import summary in ``extra["import"]`` (see the module docstring).

    Raises
    ------
    SceneError
        Naming the feature (index and id) and vertex at fault: non-finite or
        out-of-range coordinates, bad properties, invalid camtrack polygons, a bad
        ``bbox``, ``coordinates`` or ``crs``.
    """
    if not isinstance(doc, dict):
        raise SceneError("", f"a GeoJSON document must be a JSON object, got {type(doc).__name__}")
    for key, v, lo in (("margin", margin, 0.0), ("wall_thickness", wall_thickness, 1e-12)):
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v) or v < lo:
            raise SceneError(key, f"must be a finite number >= {lo:g}, got {v!r}")
    if outside_blocks is not None and outside_blocks not in BLOCKS:
        raise SceneError("outside_blocks", f"unknown value {outside_blocks!r}; use one of {', '.join(BLOCKS)} or None")
    if name is None:
        name = doc.get("name") if isinstance(doc.get("name"), str) else "geojson"
    if not isinstance(name, str):
        raise SceneError("name", "must be a string")
    limits = limits or DEFAULT_LIMITS
    feats_raw = doc.get("features")
    if isinstance(feats_raw, list):
        limits.check(obstacles=len(feats_raw), where="features")
    limits.check(vertices=count_points(feats_raw if feats_raw is not None else doc.get("geometry"),
                                       limits.max_vertices), where="features")
    mode = _mode(doc)
    features, skipped = read_features(doc)
    reading = _reading(doc, mode, features)
    for f in features:
        f.polygons = [[_convert(reading, r, f.where) if len(r) else r for r in poly] for poly in f.polygons]
    planar = reading.kind == "planar"
    frame = Frame.fit(features, _converted_bbox(reading, read_bbox(doc)), planar, margin)
    obstacles, summary = _obstacles(features, frame, outside_blocks, wall_thickness)
    obstacles = _unique_ids(obstacles)
    tour = _tour(doc, frame, reading)
    units, description, extra = doc.get("units", "m"), doc.get("description", ""), doc.get("extra", {})
    for key, v, typ, what in (("units", units, str, "a string"), ("description", description, str, "a string"),
                              ("extra", extra, dict, "an object")):
        if not isinstance(v, typ):
            raise SceneError(key, f"must be {what}")
    if not planar or reading.units is not None:
        units = "m"
    extra = dict(extra)
    if reading.note:
        summary["warnings"].insert(0, reading.note)
    if "import" not in extra and (summary["dialect"] != "camtrack" or summary["warnings"] or skipped):
        summary["ignored"] = summary.get("ignored", 0) + skipped
        extra["import"] = {"format": "geojson", "crs": reading.name, "units": units, **summary}
    scene = Scene(name, frame.bounds, tuple(obstacles), tour, units, description, extra)
    scene.validate(limits=limits)
    return scene


def _reading(doc: dict[str, Any], mode: str | None, features: list[Feature]) -> CrsReading:
    """How the document's coordinates are read: its ``coordinates`` member, else its ``crs``."""
    if mode == "planar":
        return CrsReading("planar")
    if mode == "lonlat":
        return CrsReading("lonlat")
    rings = [r for f in features for poly in f.polygons for r in poly if len(r)]
    return read_crs(doc.get("crs"), np.vstack(rings) if rings else None)


def _explicit(f: Feature) -> bool:
    """camtrack's own dialect: ``blocks`` given, or no role property."""
    return "blocks" in f.props or role_value(f.props) is None


def _geometry(polys: list[list[np.ndarray]]) -> shapely.Geometry:
    """A feature's polygons as one valid geometry (repaired), for the typed dialect."""
    geoms = []
    for poly in polys:
        if len(poly[0]) < 3:
            continue
        g = shapely.Polygon(poly[0], [h for h in poly[1:] if len(h) >= 3])
        geoms.append(g if g.is_valid else shapely.make_valid(g))
    return shapely.union_all(geoms) if geoms else shapely.GeometryCollection()


def _outline_by_extent(items: list[tuple[Feature, list[list[np.ndarray]]]]) -> int | None:
    """Index (into ``items``) of a polygon feature that covers every other one and may be
    the floor outline (no ``blocks``, no recognised role), the largest such; else None."""
    if len(items) < 2 or any(role_value(f.props) is not None and role_of(role_value(f.props)) == "floor"
                             for f, _ in items):
        return None
    geoms = [_geometry(p) for _, p in items]
    best, best_area = None, 0.0
    for k, (f, _) in enumerate(items):
        value = role_value(f.props)
        if "blocks" in f.props or (value is not None and role_of(value) != "obstacle") or geoms[k].is_empty:
            continue
        others = shapely.union_all([g for j, g in enumerate(geoms) if j != k])
        size = max(1.0, float(np.abs(shapely.bounds(geoms[k])).max()))
        if shapely.covers(shapely.buffer(geoms[k], 1e-9 * size), others) and geoms[k].area > best_area:
            best, best_area = k, geoms[k].area
    return best


def _obstacles(features: list[Feature], frame: Frame, outside_blocks: str | None,
               wall_thickness: float) -> tuple[list[Obstacle], dict[str, Any]]:
    """Features to obstacles (camtrack's dialect as given, typed ones by role) and the
    import summary: ``dialect``, counts per role and ``warnings``."""
    items = [(f, [[frame(r) for r in poly] for poly in f.polygons]) for f in features]
    outline_k = _outline_by_extent(items)
    explicit: list[Obstacle] = []
    typed: dict[str, list[tuple[Feature, shapely.Geometry]]] = {}
    outline_extra = None
    warnings: list[str] = []
    for k, (f, polys) in enumerate(items):
        if k == outline_k:
            outline_extra = _geometry(polys)
            cover = shapely.area(shapely.intersection(outline_extra, shapely.box(*frame.bounds))) / (
                (frame.bounds[2] - frame.bounds[0]) * (frame.bounds[3] - frame.bounds[1]))
            warnings.append(f"a polygon covering {100 * cover:.0f} % of the bounds ({f.where}) holds every other "
                            "feature and was taken as the floor outline: the bounds minus it are walls")
        elif _explicit(f):
            explicit += _camtrack_obstacles(f, polys)
        else:
            g = _geometry(polys)
            if not g.is_empty:
                typed.setdefault(role_value(f.props), []).append((f, g))
    res = typed_obstacles(typed, frame.bounds, outside_blocks=outside_blocks, wall_thickness=wall_thickness,
                          outline_extra=outline_extra)
    counts = dict(res.counts)
    if outline_extra is not None:
        counts["floor"] = counts.get("floor", 0) + 1
    if explicit:
        counts["obstacles"] = counts.get("obstacles", 0) + len({o.id for o in explicit})
    area = (frame.bounds[2] - frame.bounds[0]) * (frame.bounds[3] - frame.bounds[1])
    for o in explicit + res.obstacles:
        if o.kind != "exterior" and o.geometry.area >= 0.9 * area:
            warnings.append(f"obstacle {o.id!r} covers {100 * o.geometry.area / area:.0f} % of the bounds: if it is "
                            "the floor outline, give it properties.type 'floor'")
    dialect = "camtrack" if not typed and outline_extra is None else "typed" if not explicit else "mixed"
    return explicit + res.obstacles, {"dialect": dialect, **counts, "warnings": warnings + res.warnings}


def _tour(doc: dict, frame: Frame, reading: CrsReading) -> Tour | None:
    """The document's ``tour`` member in the scene's frame."""
    if doc.get("tour") is None:
        return None
    t = doc["tour"]
    if not isinstance(t, dict):
        raise SceneError("tour", "must be an object with 'waypoints'")
    raw = t.get("waypoints", [])
    if isinstance(raw, list):
        raw = [p[:2] if isinstance(p, (list, tuple)) else p for p in raw]
    wps = frame(_convert(reading, finite_points(raw, "tour.waypoints", min_points=2), "tour.waypoints"))
    # the model parses the rest of the tour (heading, parameter overrides)
    return Scene.from_dict({"bounds": list(frame.bounds), "tour": {**t, "waypoints": wps.tolist()}}).tour


def _camtrack_obstacles(f: Feature, polys: list[list[np.ndarray]]) -> list[Obstacle]:
    blocks = f.props.get("blocks", "both")
    if blocks not in BLOCKS:
        raise SceneError(f"{f.where}.properties.blocks", f"unknown value {blocks!r}; use one of {', '.join(BLOCKS)}")
    height = number_prop(f.props, "height", f.where)
    kind = f.props.get("kind")
    if kind is not None and not isinstance(kind, str):
        raise SceneError(f"{f.where}.properties.kind", "must be a string")
    base = f.fid if f.fid is not None else f"feature-{f.index}"
    out = []
    for j, poly in enumerate(polys):
        oid = base if len(polys) == 1 else f"{base}-{j}"
        ob = Obstacle(oid, poly[0], tuple(poly[1:]), blocks, height, kind)
        path = f"{f.where}.geometry.coordinates" + (f"[{j}]" if len(polys) > 1 else "")
        if len(poly[0]) < 3 or len(np.unique(poly[0], axis=0)) < 3:
            raise SceneError(f"{path}[0]", "a polygon ring needs at least 3 distinct vertices")
        if not ob.geometry.is_valid:
            raise SceneError(path, f"invalid polygon: {shapely.is_valid_reason(ob.geometry)}")
        out.append(ob)
    return out


def _unique_ids(obstacles: list[Obstacle]) -> list[Obstacle]:
    """Give repeated ids a ``~k`` suffix (WRLD ids are not always unique)."""
    seen: set[str] = set()
    out = []
    for o in obstacles:
        oid, k = o.id, 1
        while oid in seen:
            k += 1
            oid = f"{o.id}~{k}"
        seen.add(oid)
        out.append(o if oid == o.id else renamed(o, oid))
    return out


def scene_to_geojson(scene: Scene) -> dict[str, Any]:
    """Write a scene as a planar camtrack-dialect GeoJSON FeatureCollection.

    The document carries ``"coordinates": "planar"``, ``bbox`` = the scene bounds, one
    Polygon feature per obstacle (rings closed, vertex order kept) with
    ``properties`` ``id``, ``blocks`` and, when set, ``height`` and ``kind``, and
    foreign members ``name``, ``units``, ``description``, ``tour`` and ``extra``.
    :func:`geojson_to_scene` reads it back to an identical scene.
    """
    feats = []
    for o in scene.obstacles:
        props: dict[str, Any] = {"id": o.id, "blocks": o.blocks}
        if o.height is not None:
            props["height"] = o.height
        if o.kind is not None:
            props["kind"] = o.kind
        rings = [_closed(o.polygon)] + [_closed(h) for h in o.holes]
        feats.append(
            {"type": "Feature", "id": o.id, "properties": props, "geometry": {"type": "Polygon", "coordinates": rings}}
        )
    doc: dict[str, Any] = {
        "type": "FeatureCollection",
        "coordinates": "planar",
        "name": scene.name,
        "units": scene.units,
        "bbox": [float(v) for v in scene.bounds],
        "features": feats,
    }
    if scene.description:
        doc["description"] = scene.description
    if scene.tour is not None:
        doc["tour"] = scene.tour.to_dict()
    if scene.extra:
        doc["extra"] = dict(scene.extra)
    return doc


def _closed(ring: np.ndarray) -> list[list[float]]:
    pts = np.asarray(ring, dtype=float).tolist()
    return pts + [pts[0]] if pts else pts
