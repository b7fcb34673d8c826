"""GeoJSON FeatureCollections to and from the :class:`Scene` model.

Coordinates
-----------
RFC 7946 GeoJSON is CRS84 longitude/latitude. Such documents are projected to local
metres with an equirectangular projection about the centre ``(lon0, lat0)`` of the
polygon vertices' extent::

    x = R * cos(lat0) * radians(lon - lon0),   y = R * radians(lat - lat0),   R = 6371008.8

and then shifted so the bounds start at (0, 0): the features' extent, grown by
``margin`` metres on every side, or the projected top-level ``bbox`` if there is one.
A longitude outside [-180, 180] or latitude outside [-90, 90] is a :class:`SceneError`.

A document is *planar* (coordinates used as they are, bounds from ``bbox`` or the
features' extent grown by ``margin``, no shift) when it says so:

- a top-level foreign member ``"coordinates": "planar"`` (what :func:`scene_to_geojson`
  writes), or
- a legacy (2008 GeoJSON) ``crs`` member whose name is not CRS84 / EPSG:4326
  (``urn:ogc:def:crs:OGC:1.3:CRS84``, ``urn:ogc:def:crs:EPSG::4326``, ``EPSG:4326``,
  ...), e.g. ``{"type": "name", "properties": {"name": "EPSG:27700"}}``. No other CRS
  is reprojected: its coordinates are taken as metres.

Only Polygon and MultiPolygon features are read; LineString, Point and features with a
null geometry are ignored.

Dialects
--------
(a) camtrack's own: ``properties.blocks`` (default ``"both"``), ``properties.height``,
``properties.id`` (else the feature's ``id``, else ``feature-<index>``) and
``properties.kind``. Such polygons are taken exactly as given (an invalid one is an
error); the parts of a MultiPolygon get ids ``<id>-<k>``. Top-level foreign members
``name``, ``description``, ``units``, ``tour`` and ``extra`` round-trip through
:func:`scene_to_geojson`.

(b) WRLD indoor maps (``properties.type`` and no ``properties.blocks``; see the WRLD
Indoor Map Format v1.0.0):

- ``wall`` -> ``blocks="both"``, kind ``"wall"``; ``window`` -> ``"motion"``, kind
  ``"glass"``. Door and window polygons are cut out of the walls they overlap (a door
  in a wall is an opening, a window a pane).
- ``door``, ``room``, ``hallway``, ``bathroom``, ``unit``, ``garden``, ``pathway``,
  ``entrance`` and ``building_outline`` are free space: a visitor walks through them.
  Room outlines are not obstacles.
- ``highlight`` and ``no_geometry`` are annotations and are ignored.
- ``floor_opening`` -> ``"motion"`` (one can see across a hole in the floor).
- ``stairs``, ``elevator``, ``escalator``, ``inaccessible_space``, ``placeholder``,
  ``InstancedEntity`` (furniture assets) and any type not listed -> ``"both"``, kind
  = the type.
- Outside the ``building_outline`` (when the document has one) is not part of the floor:
  the rest of the bounds becomes one obstacle, kind ``"exterior"``, blocking what
  ``outside_blocks`` says (default ``"both"``; None leaves it free). The WRLD walls do
  not close the outline by themselves (Westport House's ground floor leaves about 40 %
  of the outline without a wall, door or window).
- Implied walls: when a document has no ``wall`` feature but has rooms (``room``,
  ``hallway``, ``bathroom``, ``unit``), walls are derived along the room boundaries:
  the boundaries minus the door polygons, buffered by ``wall_thickness / 2`` with flat
  ends (so a door leaves a gap as wide as itself), clipped to the building outline, one
  obstacle ``"both"`` kind ``"wall"`` per connected piece (ids ``derived-wall-<k>``).
  Space inside the outline that no room covers stays free (it is often an unmapped
  corridor).

WRLD obstacles are repaired (``make_valid``) and split into valid polygons, ids
``<type>-<feature id>`` (with ``-<k>`` for the pieces of a split feature).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
import shapely

from camtrack.scene.model import (
    BLOCKS,
    DEFAULT_LIMITS,
    Obstacle,
    Scene,
    SceneError,
    SceneLimits,
    Tour,
    count_points,
    finite_points,
    open_ring,
)
from camtrack.scene.raster import polygon_obstacles

__all__ = ["EARTH_RADIUS_M", "geojson_to_scene", "project_lonlat", "scene_to_geojson"]

EARTH_RADIUS_M = 6371008.8
_LONLAT_CRS = frozenset(
    {
        "urn:ogc:def:crs:ogc:1.3:crs84",
        "urn:ogc:def:crs:ogc::crs84",
        "http://www.opengis.net/def/crs/ogc/1.3/crs84",
        "https://www.opengis.net/def/crs/ogc/1.3/crs84",
        "crs84",
        "ogc:crs84",
        "epsg:4326",
        "urn:ogc:def:crs:epsg::4326",
        "urn:ogc:def:crs:epsg:6.6:4326",
        "http://www.opengis.net/def/crs/epsg/0/4326",
        "https://www.opengis.net/def/crs/epsg/0/4326",
        "wgs84",
    }
)
_WRLD_FREE = frozenset(
    {"door", "room", "hallway", "bathroom", "unit", "garden", "pathway", "entrance", "building_outline"}
)
_WRLD_IGNORED = frozenset({"highlight", "no_geometry"})
_WRLD_ROOMS = frozenset({"room", "hallway", "bathroom", "unit"})
_WRLD_BLOCKS = {"wall": ("both", "wall"), "window": ("motion", "glass"), "floor_opening": ("motion", "floor_opening")}


# ---------------------------------------------------------------------- projection
def project_lonlat(lonlat: np.ndarray, lon0: float, lat0: float) -> np.ndarray:
    """Equirectangular projection about ``(lon0, lat0)``.

    Parameters
    ----------
    lonlat : ndarray, shape (n, 2)
        Longitude, latitude in degrees.

    Returns
    -------
    ndarray, shape (n, 2)
        Metres east and north of ``(lon0, lat0)``.
    """
    ll = np.asarray(lonlat, dtype=float).reshape(-1, 2)
    k = math.radians(1.0) * EARTH_RADIUS_M
    return np.column_stack([k * math.cos(math.radians(lat0)) * (ll[:, 0] - lon0), k * (ll[:, 1] - lat0)])


def _is_planar(doc: dict[str, Any]) -> bool:
    mode = doc.get("coordinates")
    if mode is not None:
        if mode == "planar":
            return True
        if isinstance(mode, str) and mode.lower() in ("crs84", "lonlat", "wgs84"):
            return False
        raise SceneError("coordinates", f"unknown value {mode!r}; use 'planar' (or omit for CRS84 lon/lat)")
    crs = doc.get("crs")
    if crs is None:
        return False
    name = None
    if isinstance(crs, dict):
        props = crs.get("properties")
        if isinstance(props, dict):
            name = props.get("name")
    if not isinstance(name, str):
        raise SceneError("crs", f"expected {{'type': 'name', 'properties': {{'name': ...}}}}, got {crs!r}")
    return name.strip().lower() not in _LONLAT_CRS


# ---------------------------------------------------------------------- parsing
class _Feature:
    __slots__ = ("index", "where", "props", "fid", "polygons")

    def __init__(self, index: int, where: str, props: dict, fid: str | None, polygons: list[list[np.ndarray]]):
        self.index = index
        self.where = where
        self.props = props
        self.fid = fid
        self.polygons = polygons  # each: [shell (n, 2), hole (m, 2), ...], raw coordinates


def _rings(raw: Any, where: str) -> list[np.ndarray]:
    if not isinstance(raw, list) or not raw:
        raise SceneError(where, "a Polygon needs a list of rings")
    rings = []
    for r, ring in enumerate(raw):
        if not isinstance(ring, list):
            raise SceneError(f"{where}[{r}]", "a ring must be a list of positions")
        pts = []
        for k, pos in enumerate(ring):
            if not isinstance(pos, (list, tuple)) or len(pos) < 2:
                raise SceneError(f"{where}[{r}][{k}]", f"expected a position [x, y], got {pos!r}")
            pts.append(pos[:2])
        arr = finite_points(pts, f"{where}[{r}]", min_points=0)
        rings.append(open_ring(arr))
    return rings


def _read_features(doc: dict[str, Any]) -> list[_Feature]:
    if doc.get("type") == "Feature":
        feats = [doc]
    elif doc.get("type") == "FeatureCollection":
        feats = doc.get("features")
        if not isinstance(feats, list):
            raise SceneError("features", "a FeatureCollection needs a 'features' list")
    else:
        raise SceneError("type", f"expected a GeoJSON FeatureCollection, got type {doc.get('type')!r}")
    out = []
    for i, f in enumerate(feats):
        where = f"features[{i}]"
        if not isinstance(f, dict) or f.get("type") != "Feature":
            raise SceneError(where, "expected a GeoJSON Feature object")
        props = f.get("properties") or {}
        if not isinstance(props, dict):
            raise SceneError(f"{where}.properties", "must be an object or null")
        fid = props.get("id", f.get("id"))
        if fid is not None:
            if isinstance(fid, bool) or not isinstance(fid, (str, int, float)):
                raise SceneError(f"{where}.properties.id", f"must be a string or number, got {fid!r}")
            fid = str(fid)
            where = f"{where} (id {fid!r})"
        geom = f.get("geometry")
        if geom is None:
            continue
        if not isinstance(geom, dict):
            raise SceneError(f"{where}.geometry", "must be a GeoJSON geometry object or null")
        gtype = geom.get("type")
        coords = geom.get("coordinates")
        if gtype == "Polygon":
            polys = [_rings(coords, f"{where}.geometry.coordinates")]
        elif gtype == "MultiPolygon":
            if not isinstance(coords, list):
                raise SceneError(f"{where}.geometry.coordinates", "a MultiPolygon needs a list of polygons")
            polys = [_rings(p, f"{where}.geometry.coordinates[{j}]") for j, p in enumerate(coords)]
        elif gtype in ("Point", "MultiPoint", "LineString", "MultiLineString", "GeometryCollection"):
            continue
        else:
            raise SceneError(f"{where}.geometry.type", f"unknown geometry type {gtype!r}")
        out.append(_Feature(i, where, props, fid, polys))
    return out


def _check_lonlat(features: list[_Feature]) -> None:
    for f in features:
        for j, poly in enumerate(f.polygons):
            for r, ring in enumerate(poly):
                bad = np.nonzero((np.abs(ring[:, 0]) > 180) | (np.abs(ring[:, 1]) > 90))[0]
                if len(bad):
                    k = int(bad[0])
                    path = f"[{j}][{r}][{k}]" if len(f.polygons) > 1 else f"[{r}][{k}]"
                    raise SceneError(
                        f"{f.where}.geometry.coordinates{path}",
                        f"lon/lat {ring[k].tolist()} outside [-180, 180] x [-90, 90]: "
                        "not CRS84 (say \"coordinates\": \"planar\" for planar data)",
                    )


def _bbox(doc: dict[str, Any]) -> tuple[float, float, float, float] | None:
    b = doc.get("bbox")
    if b is None:
        return None
    if not isinstance(b, list) or len(b) not in (4, 6):
        raise SceneError("bbox", "must be [west, south, east, north] (or the 6-number 3D form)")
    for i, v in enumerate(b):
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
            raise SceneError(f"bbox[{i}]", f"expected a finite number, got {v!r}")
    if len(b) == 6:
        b = [b[0], b[1], b[3], b[4]]
    if not (b[2] > b[0] and b[3] > b[1]):
        raise SceneError("bbox", f"empty box {b}")
    return (float(b[0]), float(b[1]), float(b[2]), float(b[3]))


def _number_prop(props: dict, key: str, where: str) -> float | None:
    v = props.get(key)
    if v is None:
        return None
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v) or v < 0:
        raise SceneError(f"{where}.properties.{key}", f"must be a finite number >= 0, got {v!r}")
    return float(v)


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
    """Import a GeoJSON FeatureCollection (camtrack or WRLD indoor dialect).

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
        WRLD dialect: what the space outside the ``building_outline`` blocks.
    wall_thickness : float
        WRLD dialect: thickness of walls derived from room boundaries, > 0.

    Returns
    -------
    Scene

    Raises
    ------
    SceneError
        Naming the feature (index and id) and vertex at fault: non-finite or
        out-of-range coordinates, bad properties, invalid camtrack polygons, a bad
        ``bbox`` or ``crs``.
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
    planar = _is_planar(doc)
    features = _read_features(doc)
    frame = _Frame.fit(features, _bbox(doc), planar, margin)
    obstacles = _unique_ids(_obstacles(features, frame, outside_blocks, wall_thickness))
    tour = _tour(doc, frame)
    units, description, extra = doc.get("units", "m"), doc.get("description", ""), doc.get("extra", {})
    for key, v, typ, what in (("units", units, str, "a string"), ("description", description, str, "a string"),
                              ("extra", extra, dict, "an object")):
        if not isinstance(v, typ):
            raise SceneError(key, f"must be {what}")
    scene = Scene(name, frame.bounds, tuple(obstacles), tour, units if planar else "m", description, dict(extra))
    scene.validate(limits=limits)
    return scene


@dataclass(frozen=True)
class _Frame:
    """Document coordinates to the scene's: planar as they are, or CRS84 projected about
    (lon0, lat0) and shifted so the bounds start at (0, 0)."""

    planar: bool
    bounds: tuple[float, float, float, float]
    lon0: float = 0.0
    lat0: float = 0.0
    shift: tuple[float, float] = (0.0, 0.0)

    def __call__(self, p: np.ndarray) -> np.ndarray:
        if self.planar:
            return p
        return project_lonlat(p, self.lon0, self.lat0) + np.asarray(self.shift)

    @classmethod
    def fit(cls, features: list[_Feature], bbox: tuple[float, float, float, float] | None, planar: bool,
            margin: float) -> _Frame:
        """The frame and the bounds: the ``bbox``, else the features' extent grown by ``margin``."""
        all_pts = [ring for f in features for poly in f.polygons for ring in poly if len(ring)]
        if not planar:
            _check_lonlat(features)
            if bbox is not None and (abs(bbox[0]) > 180 or abs(bbox[2]) > 180 or abs(bbox[1]) > 90 or abs(bbox[3]) > 90):
                raise SceneError("bbox", f"{list(bbox)} outside [-180, 180] x [-90, 90]")
        if all_pts:
            stacked = np.vstack(all_pts)
            ext_lo, ext_hi = stacked.min(axis=0), stacked.max(axis=0)
        elif bbox is not None:
            ext_lo, ext_hi = np.array(bbox[:2]), np.array(bbox[2:])
        else:
            raise SceneError("features", "no Polygon or MultiPolygon feature and no bbox: the workspace is undefined")
        if planar:
            bounds = bbox if bbox is not None else (ext_lo[0] - margin, ext_lo[1] - margin, ext_hi[0] + margin,
                                                    ext_hi[1] + margin)
            frame = cls(True, tuple(float(v) for v in bounds))
        else:
            lon0, lat0 = (ext_lo + ext_hi) / 2.0
            if bbox is not None:
                corners = project_lonlat(np.array([bbox[:2], bbox[2:]]), lon0, lat0)
                shift, size = -corners[0], corners[1] - corners[0]
            else:
                corners = project_lonlat(np.array([ext_lo, ext_hi]), lon0, lat0)
                shift, size = margin - corners[0], corners[1] - corners[0] + 2 * margin
            frame = cls(False, (0.0, 0.0, float(size[0]), float(size[1])), float(lon0), float(lat0),
                        (float(shift[0]), float(shift[1])))
        b = frame.bounds
        if not (b[2] > b[0] and b[3] > b[1]):
            raise SceneError("bbox", f"empty workspace {list(b)}: give a bbox or a positive margin")
        return frame


def _obstacles(features: list[_Feature], frame: _Frame, outside_blocks: str | None,
               wall_thickness: float) -> list[Obstacle]:
    """Features to obstacles: camtrack's dialect as given, WRLD's by type."""
    explicit: list[Obstacle] = []
    wrld: dict[str, list[tuple[_Feature, shapely.Geometry]]] = {}
    for f in features:
        polys = [[frame(r) for r in poly] for poly in f.polygons]
        if "blocks" in f.props or not isinstance(f.props.get("type"), str):
            explicit += _camtrack_obstacles(f, polys)
            continue
        geoms = []
        for poly in polys:
            if len(poly[0]) < 3:
                continue
            g = shapely.Polygon(poly[0], [h for h in poly[1:] if len(h) >= 3])
            geoms.append(g if g.is_valid else shapely.make_valid(g))
        if geoms:
            wrld.setdefault(f.props["type"], []).append((f, shapely.union_all(geoms)))
    return explicit + _wrld_obstacles(wrld, frame.bounds, outside_blocks, wall_thickness)


def _tour(doc: dict, frame: _Frame) -> Tour | None:
    """The document's ``tour`` member in the scene's frame."""
    if doc.get("tour") is None:
        return None
    t = doc["tour"]
    if not isinstance(t, dict):
        raise SceneError("tour", "must be an object with 'waypoints'")
    raw = t.get("waypoints", [])
    if isinstance(raw, list):
        raw = [p[:2] if isinstance(p, (list, tuple)) else p for p in raw]
    wps = frame(finite_points(raw, "tour.waypoints", min_points=2))
    # the model parses the rest of the tour (heading, parameter overrides)
    return Scene.from_dict({"bounds": list(frame.bounds), "tour": {**t, "waypoints": wps.tolist()}}).tour


def _camtrack_obstacles(f: _Feature, polys: list[list[np.ndarray]]) -> list[Obstacle]:
    blocks = f.props.get("blocks", "both")
    if blocks not in BLOCKS:
        raise SceneError(f"{f.where}.properties.blocks", f"unknown value {blocks!r}; use one of {', '.join(BLOCKS)}")
    height = _number_prop(f.props, "height", f.where)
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


def _wrld_obstacles(
    groups: dict[str, list[tuple[_Feature, shapely.Geometry]]],
    bounds: tuple[float, float, float, float],
    outside_blocks: str | None,
    wall_thickness: float,
) -> list[Obstacle]:
    if not groups:
        return []

    def union(types) -> shapely.Geometry:
        return shapely.union_all([g for t in types for _, g in groups.get(t, [])])

    doors = union(["door"])
    windows = union(["window"])
    outline = union(["building_outline"])
    openings = shapely.union_all([doors, windows])
    out: list[Obstacle] = []
    for t, items in groups.items():
        if t in _WRLD_FREE or t in _WRLD_IGNORED:
            continue
        blocks, kind = _WRLD_BLOCKS.get(t, ("both", t))
        for f, g in items:
            if t == "wall":
                g = shapely.difference(g, openings)
            elif t == "window":
                g = shapely.difference(g, doors)
            base = f"{t}-{f.fid if f.fid is not None else f.index}"
            height = _height(f)
            parts = polygon_obstacles(g, id_prefix=base, blocks=blocks, kind=kind, height=height)
            if len(parts) == 1:
                parts = [_renamed(parts[0], base)]
            out += parts
    if "wall" not in groups and any(t in groups for t in _WRLD_ROOMS):
        edges = shapely.union_all([shapely.boundary(g) for t in _WRLD_ROOMS for _, g in groups.get(t, [])])
        edges = shapely.difference(edges, doors)
        band = shapely.buffer(edges, wall_thickness / 2.0, cap_style="flat", join_style="mitre")
        band = shapely.difference(band, openings)
        if not outline.is_empty:
            band = shapely.intersection(band, outline)
        out += polygon_obstacles(band, id_prefix="derived-wall", blocks="both", kind="wall")
    if outside_blocks is not None and not outline.is_empty:
        outside = shapely.difference(shapely.box(*bounds), outline)
        out += polygon_obstacles(outside, id_prefix="exterior", blocks=outside_blocks, kind="exterior")
    return out


def _height(f: _Feature) -> float | None:
    v = f.props.get("height")
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v) or v < 0:
        return None
    return float(v)


def _renamed(o: Obstacle, oid: str) -> Obstacle:
    return Obstacle(oid, o.polygon, o.holes, o.blocks, o.height, o.kind)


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
        out.append(o if oid == o.id else _renamed(o, oid))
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
