"""Reading GeoJSON: features, their polygons, the ``bbox`` and the frame that maps the
document's coordinates to the scene's (used by :mod:`camtrack.scene.geojson`).

CRS84 coordinates are projected to local metres with an equirectangular projection about
the centre ``(lon0, lat0)`` of the polygon vertices' extent::

    x = R * cos(lat0) * radians(lon - lon0),   y = R * radians(lat - lat0),   R = 6371008.8

and shifted so the bounds start at (0, 0). Planar coordinates are used as they are.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from camtrack.scene.model import SceneError, finite_points, open_ring

__all__ = ["EARTH_RADIUS_M", "Feature", "Frame", "check_lonlat", "number_prop", "project_lonlat", "read_bbox",
           "read_features"]

EARTH_RADIUS_M = 6371008.8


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


# ---------------------------------------------------------------------- parsing
class Feature:
    """One Polygon or MultiPolygon feature: its index, location text, properties, id and
    polygons (each ``[shell, hole, ...]``, rings of shape (n, 2), not closed)."""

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


def read_features(doc: dict[str, Any]) -> tuple[list[Feature], int]:
    """The Polygon and MultiPolygon features of a FeatureCollection (or Feature), and how
    many features were skipped (null geometry, points, lines, collections).

    Raises
    ------
    SceneError
        Naming the feature (index and id) for a malformed feature, geometry or position.
    """
    if doc.get("type") == "Feature":
        feats = [doc]
    elif doc.get("type") == "FeatureCollection":
        feats = doc.get("features")
        if not isinstance(feats, list):
            raise SceneError("features", "a FeatureCollection needs a 'features' list")
    else:
        raise SceneError("type", f"expected a GeoJSON FeatureCollection, got type {doc.get('type')!r}")
    out = []
    skipped = 0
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
            skipped += 1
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
            skipped += 1
            continue
        else:
            raise SceneError(f"{where}.geometry.type", f"unknown geometry type {gtype!r}")
        out.append(Feature(i, where, props, fid, polys))
    return out, skipped


def check_lonlat(features: list[Feature]) -> None:
    """Raise :class:`SceneError` at the first position outside [-180, 180] x [-90, 90]."""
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


def read_bbox(doc: dict[str, Any]) -> tuple[float, float, float, float] | None:
    """The top-level ``bbox`` as ``(west, south, east, north)``, or None."""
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


def number_prop(props: dict, key: str, where: str) -> float | None:
    """``props[key]`` as a finite number >= 0, or None when absent."""
    v = props.get(key)
    if v is None:
        return None
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v) or v < 0:
        raise SceneError(f"{where}.properties.{key}", f"must be a finite number >= 0, got {v!r}")
    return float(v)


@dataclass(frozen=True)
class Frame:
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
    def fit(cls, features: list[Feature], bbox: tuple[float, float, float, float] | None, planar: bool,
            margin: float) -> Frame:
        """The frame and the bounds: the ``bbox``, else the features' extent grown by ``margin``."""
        all_pts = [ring for f in features for poly in f.polygons for ring in poly if len(ring)]
        if not planar:
            check_lonlat(features)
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
