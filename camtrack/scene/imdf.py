"""IMDF (Indoor Mapping Data Format, OGC Community Standard 20-094) archives to scenes.

An archive is a ``.zip`` (or a folder) of GeoJSON files in WGS 84 longitude / latitude:
``manifest.json``, ``venue.geojson``, ``level.geojson``, ``unit.geojson``,
``opening.geojson``, ``fixture.geojson``, ``kiosk.geojson`` and others that camtrack does
not need (address, amenity, anchor, building, detail, footprint, geofence, occupant,
relationship, section). Files are found by their base name anywhere in the archive.

One level becomes one scene: ``level`` is an ordinal (an int, or a string of one) or a
level feature's id; by default the ground level (ordinal 0), or the only ordinal there is.
All level features with the chosen ordinal (one per building) make the floor: the
bounds (the floor's extent grown by ``margin``) minus the floor are walls of kind
``exterior``. Coordinates are projected to local metres like CRS84 GeoJSON
(:func:`camtrack.scene.geojson.project_lonlat` about the centre of the floor's extent,
shifted so the bounds start at (0, 0)).

Units of the level, by category, as a visitor would expect:

================================================================  ========================
unit category                                                     becomes
================================================================  ========================
nonpublic, elevator, escalator, movingwalkway, stairs, steps,     obstacle ``both``, kind =
structure, column, brick, concrete, drywall, wood, serverroom,    the category (one cannot
storage, vegetation                                               walk in or through)
opentobelow                                                       ``motion`` (a hole in the
                                                                  floor: one sees across)
glass                                                             ``motion``, kind glass
anything else (room, walkway, lobby, restroom.*, office, ...)     free space
================================================================  ========================

Walls: the boundaries of the *enclosed* units (every category but the open areas
walkway, walkway.island, lobby, unenclosedarea, opentobelow, platform, footbridge, ramp,
road, parking, terrace, fieldofplay, smokingarea), minus the openings, become walls
``wall_thickness`` thick centred on the boundary (``blocks="both"``, kind wall, ids
``wall-<k>``). An opening (a LineString on a unit boundary) cuts a gap as long as itself
through the walls: the doors. Fixtures are obstacles, ``both`` (``motion`` for water and
stage), kind = their category, with ``properties.height`` when it is a number >= 0 (not
part of IMDF, but some archives carry it); kiosks are obstacles of kind kiosk.

The import summary (``extra["import"]``) counts the units (free / blocked), walls,
doors, fixtures, kiosks and ignored features, and names the level chosen.
"""

from __future__ import annotations

import io
import json
import math
import zipfile
from pathlib import Path, PurePosixPath
from typing import Any

import numpy as np
import shapely

from camtrack.scene.geojson_read import Feature, number_prop, project_lonlat, read_features
from camtrack.scene.model import DEFAULT_LIMITS, Obstacle, Scene, SceneError, SceneLimits, finite_points
from camtrack.scene.raster import polygon_obstacles

__all__ = ["BLOCKED_UNITS", "OPEN_UNITS", "imdf_to_scene", "read_imdf_archive"]

BLOCKED_UNITS = frozenset({"nonpublic", "elevator", "escalator", "movingwalkway", "stairs", "steps", "structure",
                           "column", "brick", "concrete", "drywall", "wood", "serverroom", "storage", "vegetation"})
_MOTION_UNITS = {"opentobelow": "opentobelow", "glass": "glass"}
OPEN_UNITS = frozenset({"walkway", "walkway.island", "lobby", "unenclosedarea", "opentobelow", "platform",
                        "footbridge", "ramp", "road", "parking", "terrace", "fieldofplay", "smokingarea"})
_MOTION_FIXTURES = frozenset({"water", "stage"})
_FILES = ("manifest.json", "venue.geojson", "level.geojson", "unit.geojson", "opening.geojson", "fixture.geojson",
          "kiosk.geojson")
MAX_ARCHIVE_BYTES = 256 * 1024 * 1024


def read_imdf_archive(source: bytes | str | Path, *, where: str = "archive") -> dict[str, Any]:
    """The parsed files of an IMDF archive, by base name (``"unit.geojson"``, ...).

    Parameters
    ----------
    source : bytes or path
        The ``.zip`` file's bytes, or the path of a ``.zip`` file or of a folder.
    where : str
        Prefix of error locations.

    Returns
    -------
    dict of str to object
        The JSON of each file camtrack reads that the archive has (``level.geojson`` at
        least).

    Raises
    ------
    SceneError
        For a broken or oversized zip, a file that is not UTF-8 JSON, or an archive
        without ``level.geojson``.
    """
    raw: dict[str, bytes] = {}
    if isinstance(source, (str, Path)) and Path(source).is_dir():
        for name in _FILES:
            hits = sorted(Path(source).rglob(name))
            if hits:
                try:
                    raw[name] = hits[0].read_bytes()
                except OSError as e:
                    raise SceneError(f"{where}/{name}", f"cannot read: {e.strerror or e}") from None
    else:
        data = Path(source).read_bytes() if isinstance(source, (str, Path)) else bytes(source)
        raw = _zip_members(data, where)
    if "level.geojson" not in raw:
        raise SceneError(where, "not an IMDF archive: no level.geojson (an archive holds manifest.json, "
                                "level.geojson, unit.geojson, opening.geojson, ...)")
    out: dict[str, Any] = {}
    for name, data in raw.items():
        try:
            text = data.decode("utf-8-sig")
            out[name] = json.loads(text)
        except UnicodeDecodeError:
            raise SceneError(f"{where}/{name}", "not UTF-8 text") from None
        except json.JSONDecodeError as e:
            raise SceneError(f"{where}/{name}", f"invalid JSON at line {e.lineno} column {e.colno}: {e.msg}") from None
        except RecursionError:
            raise SceneError(f"{where}/{name}", "invalid JSON: nested too deeply") from None
    return out


def _zip_members(data: bytes, where: str) -> dict[str, bytes]:
    """The members of a zip that camtrack reads, by base name; sizes checked before reading."""
    try:
        zf = zipfile.ZipFile(io.BytesIO(data))
    except Exception:  # noqa: BLE001 - BadZipFile, ValueError, struct errors on broken headers
        raise SceneError(where, "not a zip archive (an IMDF archive is a .zip of GeoJSON files)") from None
    out: dict[str, bytes] = {}
    with zf:
        infos = [i for i in zf.infolist() if not i.is_dir() and PurePosixPath(i.filename).name in _FILES]
        total = sum(i.file_size for i in infos)
        if total > MAX_ARCHIVE_BYTES:
            raise SceneError(where, f"the archive's files unpack to {total} bytes, over the limit of "
                                    f"{MAX_ARCHIVE_BYTES} bytes")
        for info in sorted(infos, key=lambda i: (len(PurePosixPath(i.filename).parts), i.filename)):
            name = PurePosixPath(info.filename).name
            if name in out:
                continue
            try:
                with zf.open(info) as fh:
                    out[name] = fh.read(MAX_ARCHIVE_BYTES + 1)
            except Exception as e:  # noqa: BLE001 - zipfile and zlib raise many types on broken data
                raise SceneError(f"{where}/{info.filename}", f"cannot unpack: {e}") from None
            if len(out[name]) > info.file_size:
                raise SceneError(f"{where}/{info.filename}", "member larger than its declared size")
    return out


def _label(props: dict[str, Any], key: str) -> str | None:
    """An IMDF LABELS value (``{"en": "Lobby"}``) or plain string, as one string."""
    v = props.get(key)
    if isinstance(v, str):
        return v
    if isinstance(v, dict):
        for text in v.values():
            if isinstance(text, str):
                return text
    return None


def _features(files: dict[str, Any], name: str, where: str) -> tuple[list[Feature], list[dict[str, Any]]]:
    """Polygon features of one file (parsed with the GeoJSON reader) and its raw features."""
    doc = files.get(name)
    if doc is None:
        return [], []
    if not isinstance(doc, dict) or doc.get("type") != "FeatureCollection" or not isinstance(doc.get("features"), list):
        raise SceneError(f"{where}/{name}", "expected a GeoJSON FeatureCollection")
    try:
        feats, _ = read_features(doc)
    except SceneError as e:
        raise SceneError(f"{where}/{name}: {e.where}", e.message) from None
    return feats, doc["features"]


def _choose_levels(levels: list[Feature], level: int | str | None, where: str) -> tuple[list[Feature], str]:
    """The level features of the chosen level and a description of the choice."""
    ordinals: dict[int, list[Feature]] = {}
    for f in levels:
        o = f.props.get("ordinal")
        if isinstance(o, bool) or not isinstance(o, (int, float)) or not math.isfinite(o) or o != int(o):
            raise SceneError(f"{where}/level.geojson: {f.where}.properties.ordinal", f"must be an integer, got {o!r}")
        ordinals.setdefault(int(o), []).append(f)
    have = ", ".join(f"{o} ({', '.join(str(_label(f.props, 'short_name') or f.fid) for f in fs)})"
                     for o, fs in sorted(ordinals.items()))
    if not ordinals:
        raise SceneError(f"{where}/level.geojson", "no level with a Polygon geometry")
    if isinstance(level, str) and level.strip().lstrip("-").isdigit():
        level = int(level)
    if level is None:
        if 0 in ordinals:
            level = 0
        elif len(ordinals) == 1:
            level = next(iter(ordinals))
        else:
            raise SceneError("level", f"no ground level (ordinal 0) and several levels: choose one of {have}")
    if isinstance(level, int) and not isinstance(level, bool):
        if level not in ordinals:
            raise SceneError("level", f"no level with ordinal {level}; the archive has {have}")
        return ordinals[level], f"ordinal {level}"
    if isinstance(level, str):
        chosen = [f for f in levels if f.fid == level]
        if not chosen:
            raise SceneError("level", f"no level with id {level!r}; the archive has ordinals {have}")
        return chosen, f"id {level}"
    raise SceneError("level", f"must be an ordinal (integer) or a level id (string), got {level!r}")


def imdf_to_scene(files: dict[str, Any], *, level: int | str | None = None, name: str | None = None,
                  margin: float = 1.0, wall_thickness: float = 0.15, where: str = "archive",
                  limits: SceneLimits | None = None) -> Scene:
    """Import one level of an IMDF archive (see the module docstring).

    Parameters
    ----------
    files : dict
        The archive's parsed files, as :func:`read_imdf_archive` returns them.
    level : int or str, optional
        The level: an ordinal, or a level feature's id. Default: ordinal 0, or the only
        ordinal.
    name : str, optional
        The scene's name; default the venue's name and the level's short name.
    margin : float
        Space around the floor's extent, metres, >= 0.
    wall_thickness : float
        Thickness of the walls along enclosed units' boundaries, metres, > 0.
    where : str
        Prefix of error locations.
    limits : SceneLimits, optional

    Returns
    -------
    Scene
        Units ``"m"``; the summary in ``extra["import"]``.

    Raises
    ------
    SceneError
        For a missing or unknown level, malformed features or coordinates outside
        longitude / latitude ranges, naming the file and the feature.
    """
    limits = limits or DEFAULT_LIMITS
    for key, v, lo in (("margin", margin, 0.0), ("wall_thickness", wall_thickness, 1e-12)):
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v) or v < lo:
            raise SceneError(key, f"must be a finite number >= {lo:g}, got {v!r}")
    n_raw = sum(len(d.get("features", [])) for d in files.values() if isinstance(d, dict)
                and isinstance(d.get("features"), list))
    limits.check(obstacles=n_raw, where=where)
    levels, _ = _features(files, "level.geojson", where)
    chosen, how = _choose_levels(levels, level, where)
    ids = {f.fid for f in chosen}
    on = _on_level(ids)
    units = [f for f in _features(files, "unit.geojson", where)[0] if on(f.props)]
    fixtures = [f for f in _features(files, "fixture.geojson", where)[0] if on(f.props)]
    kiosks = [f for f in _features(files, "kiosk.geojson", where)[0] if on(f.props)]
    openings = _openings(files, on, where)
    pts = np.vstack([r for f in chosen for poly in f.polygons for r in poly if len(r)])
    _check_range(pts, f"{where}/level.geojson")
    lon0, lat0 = (pts.min(axis=0) + pts.max(axis=0)) / 2.0
    lo, hi = project_lonlat(pts, lon0, lat0).min(axis=0), project_lonlat(pts, lon0, lat0).max(axis=0)
    shift = margin - lo

    def proj(p: np.ndarray) -> np.ndarray:
        _check_range(p, where)
        return project_lonlat(p, lon0, lat0) + shift

    bounds = (0.0, 0.0, float(hi[0] - lo[0] + 2 * margin), float(hi[1] - lo[1] + 2 * margin))
    floor = shapely.union_all([_geom(f, proj) for f in chosen])
    placed = [[(f, _geom(f, proj)) for f in feats] for feats in (units, fixtures, kiosks)]
    obstacles, counts, warnings = _level_obstacles(floor, bounds, *placed,
                                                   [shapely.LineString(proj(c)) for c in openings], wall_thickness)
    venue = _features(files, "venue.geojson", where)[1]
    venue_name = next((_label(v.get("properties") or {}, "name") for v in venue if isinstance(v, dict)
                       and _label(v.get("properties") or {}, "name")), None)
    short = _label(chosen[0].props, "short_name") or _label(chosen[0].props, "name") or how
    if name is None:
        name = f"{venue_name or 'IMDF venue'}, level {short}"
    if "manifest.json" not in files:
        warnings.insert(0, "no manifest.json: not a complete IMDF archive")
    summary = {"format": "imdf", "level": how, "level_name": short, "units": "m", **counts,
               "ignored": n_raw - len(chosen) - len(units) - len(fixtures) - len(kiosks) - len(openings),
               "warnings": warnings}
    scene = Scene(name, bounds, tuple(obstacles), None, "m",
                  f"IMDF archive, {venue_name or 'venue'}, level {short} ({how})", {"import": summary})
    scene.validate(limits=limits)
    return scene


def _on_level(ids: set[str | None]):
    def on(props: dict[str, Any]) -> bool:
        v = props.get("level_id")
        return isinstance(v, str) and v in ids
    return on


def _check_range(p: np.ndarray, where: str) -> None:
    bad = np.nonzero((np.abs(p[:, 0]) > 180) | (np.abs(p[:, 1]) > 90))[0]
    if len(bad):
        raise SceneError(where, f"lon/lat {p[int(bad[0])].tolist()} outside [-180, 180] x [-90, 90]: IMDF is WGS 84")


def _geom(f: Feature, proj) -> shapely.Geometry:
    geoms = []
    for poly in f.polygons:
        if len(poly[0]) < 3:
            continue
        g = shapely.Polygon(proj(poly[0]), [proj(h) for h in poly[1:] if len(h) >= 3])
        geoms.append(g if g.is_valid else shapely.make_valid(g))
    return shapely.union_all(geoms) if geoms else shapely.GeometryCollection()


def _openings(files: dict[str, Any], on, where: str) -> list[np.ndarray]:
    """The opening LineStrings of the level, lon/lat arrays."""
    out = []
    for i, f in enumerate(_features(files, "opening.geojson", where)[1]):
        at = f"{where}/opening.geojson: features[{i}]"
        if not isinstance(f, dict) or not isinstance(f.get("properties") or {}, dict):
            raise SceneError(at, "expected a GeoJSON Feature object")
        if not on(f.get("properties") or {}):
            continue
        geom = f.get("geometry")
        if not isinstance(geom, dict) or geom.get("type") != "LineString":
            raise SceneError(f"{at}.geometry", "an opening must be a LineString")
        raw = geom.get("coordinates")
        if isinstance(raw, list):
            raw = [p[:2] if isinstance(p, list) else p for p in raw]
        out.append(finite_points(raw, f"{at}.geometry.coordinates", min_points=2))
    return out


def _level_obstacles(floor, bounds, units, fixtures, kiosks, openings, wall_thickness):
    """Obstacles of one level (units, fixtures and kiosks as (feature, projected geometry)
    pairs, openings as projected LineStrings): blocked units, walls minus openings,
    fixtures, kiosks and the exterior; with the summary's counts and warnings."""
    obstacles: list[Obstacle] = []
    counts = {"floor": 1, "units_free": 0, "units_blocked": 0}
    warnings: list[str] = []
    edges = []
    for k, (f, g) in enumerate(units):
        cat = str(f.props.get("category") or "unspecified").lower()
        if cat in BLOCKED_UNITS or cat in _MOTION_UNITS:
            blocks = "both" if cat in BLOCKED_UNITS else "motion"
            obstacles += polygon_obstacles(g, id_prefix=f"unit-{cat}-{k}", blocks=blocks,
                                           kind=_MOTION_UNITS.get(cat, cat))
            counts["units_blocked"] += 1
        else:
            counts["units_free"] += 1
        if cat not in OPEN_UNITS:
            edges.append(shapely.boundary(g))
    cuts = shapely.union_all([shapely.buffer(o, wall_thickness, cap_style="flat") for o in openings]) \
        if openings else shapely.GeometryCollection()
    walls = shapely.GeometryCollection()
    if edges:
        band = shapely.buffer(shapely.union_all(edges), wall_thickness / 2.0, cap_style="flat", join_style="mitre")
        walls = shapely.intersection(shapely.difference(band, cuts), floor)
    wall_obs = polygon_obstacles(walls, id_prefix="wall", blocks="both", kind="wall")
    obstacles += wall_obs
    counts["walls"] = len(wall_obs)
    counts["doors"] = len(openings)
    for kind, feats in (("fixture", fixtures), ("kiosk", kiosks)):
        for k, (f, g) in enumerate(feats):
            cat = str(f.props.get("category") or kind).lower() if kind == "fixture" else "kiosk"
            h = number_prop(f.props, "height", f.where) if isinstance(f.props.get("height"), (int, float)) else None
            obstacles += polygon_obstacles(g, id_prefix=f"{kind}-{cat}-{k}",
                                           blocks="motion" if cat in _MOTION_FIXTURES else "both", kind=cat, height=h)
        counts[f"{kind}s"] = len(feats)
    exterior = polygon_obstacles(shapely.difference(shapely.box(*bounds), floor), id_prefix="exterior",
                                 blocks="both", kind="exterior")
    obstacles += exterior
    counts["exterior"] = len(exterior)
    if not units:
        warnings.append("no units on this level: only its outline and fixtures are obstacles")
    return obstacles, counts, warnings
