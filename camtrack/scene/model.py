"""The scene model: a bounded 2D workspace, its obstacles and a default tour.

Every importer (``camtrack.scene/1`` JSON, GeoJSON, ROS occupancy maps, MovingAI grids,
HouseExpo plans) produces this one model, so the planners see a single geometry model:
polygons with holes, each tagged with what it blocks.

The paper (Li & Yu 1999, section 1) notes that "the obstacles that obstruct a camera's
geometry and its view are not necessarily the same": ``blocks`` is ``"both"`` (walls,
machines), ``"motion"`` (glass walls, rope barriers) or ``"view"`` (curtains, banners).
"""

from __future__ import annotations

import hashlib
import json
import math
import threading
from dataclasses import dataclass, field
from functools import cached_property
from typing import TYPE_CHECKING, Any

import numpy as np
import shapely

from camtrack.errors import ParamsError, SceneError
from camtrack.params import Params
from camtrack.scene.rings import check_ring, obstacles_plainly_valid
from camtrack.scene.waypoints import check_waypoints

if TYPE_CHECKING:
    from camtrack.kernels.edges import EdgeGrid

__all__ = [
    "BLOCKS",
    "MAX_OBSTACLES",
    "MAX_VERTICES",
    "SCENE_SCHEMA",
    "SceneLimits",
    "count_points",
    "finite_points",
    "open_ring",
    "Obstacle",
    "Scene",
    "SceneError",
    "Tour",
]

SCENE_SCHEMA = "camtrack.scene/1"
_KINDS = ("motion", "view", "any")
_CORE_KEYS = frozenset({"schema", "name", "units", "bounds", "obstacles", "tour", "description", "resolution"})
BLOCKS = ("both", "motion", "view")
MAX_VERTICES = 500_000
MAX_OBSTACLES = 50_000


@dataclass(frozen=True)
class SceneLimits:
    """Size limits on a scene, checked before any geometry work.

    Attributes
    ----------
    max_vertices : int
        Most polygon vertices (outer rings and holes, all obstacles) in one scene.
    max_obstacles : int
        Most obstacles (or GeoJSON features) in one scene.
    """

    max_vertices: int = MAX_VERTICES
    max_obstacles: int = MAX_OBSTACLES

    def check(self, *, obstacles: int | None = None, vertices: int | None = None, where: str = "") -> None:
        """Raise :class:`SceneError` when a count passes its limit."""
        if obstacles is not None and obstacles > self.max_obstacles:
            raise SceneError(where or "obstacles",
                             f"{obstacles} obstacles exceed the limit of {self.max_obstacles} per scene")
        if vertices is not None and vertices > self.max_vertices:
            raise SceneError(where or "obstacles", f"too many polygon vertices: at least {vertices}, "
                                                   f"the limit is {self.max_vertices} per scene")


DEFAULT_LIMITS = SceneLimits()


def count_points(obj: Any, limit: int) -> int:
    """Count [x, y, ...] points (lists starting with a number) anywhere in a parsed JSON
    value, without parsing them; stops once the count passes ``limit`` (returns limit + 1)."""
    n = 0
    stack = [obj]
    while stack:
        o = stack.pop()
        if isinstance(o, dict):
            stack.extend(o.values())
        elif isinstance(o, (list, tuple)):
            if o and isinstance(o[0], (int, float)) and not isinstance(o[0], bool):
                n += 1
                if n > limit:
                    return limit + 1
            else:
                stack.extend(o)
    return n


def _raw_vertex_count(raw_obs: list, limit: int) -> int:
    """Vertices of a camtrack.scene/1 ``obstacles`` list, by list lengths only."""
    n = 0
    for o in raw_obs:
        if not isinstance(o, dict):
            continue
        poly = o.get("polygon")
        if isinstance(poly, list):
            n += len(poly)
        holes = o.get("holes")
        if isinstance(holes, list):
            n += sum(len(h) for h in holes if isinstance(h, list))
        if n > limit:
            return n
    return n


def finite_points(raw: Any, where: str, *, min_points: int) -> np.ndarray:
    """Parse a list of [x, y] pairs into a float (n, 2) array, checking every number."""
    if not isinstance(raw, (list, tuple, np.ndarray)):
        raise SceneError(where, f"expected a list of [x, y] points, got {type(raw).__name__}")
    pts = []
    for i, p in enumerate(raw):
        if not isinstance(p, (list, tuple, np.ndarray)) or len(p) < 2:
            raise SceneError(f"{where}[{i}]", "expected an [x, y] pair")
        xy = []
        for j, v in enumerate(p[:2]):
            if isinstance(v, bool) or not isinstance(v, (int, float, np.floating, np.integer)):
                raise SceneError(f"{where}[{i}][{j}]", f"expected a number, got {v!r}")
            if not math.isfinite(float(v)):
                raise SceneError(f"{where}[{i}][{j}]", f"non-finite number {v!r}")
            xy.append(float(v))
        pts.append(xy)
    arr = np.asarray(pts, dtype=float).reshape(-1, 2)
    if len(arr) < min_points:
        raise SceneError(where, f"needs at least {min_points} points, has {len(arr)}")
    return arr


def open_ring(ring: np.ndarray) -> np.ndarray:
    """Drop a closing vertex equal to the first one."""
    if len(ring) > 1 and np.array_equal(ring[0], ring[-1]):
        return ring[:-1]
    return ring


@dataclass(frozen=True, eq=False)
class Obstacle:
    """One obstacle: a polygon (outer ring and optional holes) and what it blocks.

    Attributes
    ----------
    id : str
        Unique within the scene.
    polygon : ndarray, shape (n, 2)
        Outer ring, not closed (the first vertex is not repeated), n >= 3.
    holes : tuple of ndarray, each shape (m, 2)
        Inner rings (free space inside the obstacle).
    blocks : {"both", "motion", "view"}
        What the obstacle obstructs.
    height : float or None
        Height for the 3D view.
    kind : str or None
        A free label ("wall", "machine", "glass", "banner", ...) that viewers may style by.
    """

    id: str
    polygon: np.ndarray
    holes: tuple[np.ndarray, ...] = ()
    blocks: str = "both"
    height: float | None = None
    kind: str | None = None

    @property
    def blocks_motion(self) -> bool:
        return self.blocks in ("both", "motion")

    @property
    def blocks_view(self) -> bool:
        return self.blocks in ("both", "view")

    @cached_property
    def geometry(self) -> shapely.Polygon:
        """The obstacle as a shapely polygon (exact geometry)."""
        return shapely.Polygon(self.polygon, [h for h in self.holes])

    def to_dict(self) -> dict[str, Any]:
        d: dict[str, Any] = {
            "id": self.id,
            "polygon": self.polygon.tolist(),
            "holes": [h.tolist() for h in self.holes],
            "blocks": self.blocks,
        }
        if self.height is not None:
            d["height"] = self.height
        if self.kind is not None:
            d["kind"] = self.kind
        return d


@dataclass(frozen=True, eq=False)
class Tour:
    """A default tour: waypoints in order, and optionally a fixed guide heading.

    Attributes
    ----------
    waypoints : ndarray, shape (k, 2)
        k >= 2.
    heading_deg : float or None
        A fixed world heading for the guide (the paper's figures move the guide
        "sidewise"); None lets the heading follow the path.
    params : dict
        Parameter overrides suited to the scene's scale (a house plan in metres wants
        view distances of a few metres, not the paper's 12 / 20 / 60 units). Requests
        that plan this scene start from these and override them field by field.
    """

    waypoints: np.ndarray
    heading_deg: float | None = None
    params: dict[str, Any] = field(default_factory=dict)

    def to_dict(self) -> dict[str, Any]:
        d: dict[str, Any] = {"waypoints": self.waypoints.tolist()}
        if self.heading_deg is not None:
            d["heading_deg"] = self.heading_deg
        if self.params:
            d["params"] = dict(self.params)
        return d


@dataclass(frozen=True, eq=False)
class Scene:
    """A workspace: bounds, obstacles and an optional default tour.

    Build one with :meth:`from_dict` (which validates) or directly and call
    :meth:`validate`.

    Attributes
    ----------
    name : str
    bounds : (float, float, float, float)
        ``(xmin, ymin, xmax, ymax)`` in scene units.
    obstacles : tuple of Obstacle
    tour : Tour or None
        The default tour.
    units : str
        Name of the scene unit (``"m"``; ``"cell"`` for unit-less grids).
    description : str
    extra : dict
        Unknown top-level members, kept and written back (an importer's summary is
        ``extra["import"]``).
    resolution : float or None
        Cell size in scene units of the raster the scene was imported from (ROS,
        MovingAI); None for vector sources.
    """

    name: str
    bounds: tuple[float, float, float, float]
    obstacles: tuple[Obstacle, ...] = ()
    tour: Tour | None = None
    units: str = "m"
    description: str = ""
    extra: dict[str, Any] = field(default_factory=dict)
    resolution: float | None = None

    # ------------------------------------------------------------------ geometry
    @property
    def width(self) -> float:
        return self.bounds[2] - self.bounds[0]

    @property
    def height(self) -> float:
        return self.bounds[3] - self.bounds[1]

    @cached_property
    def bounds_polygon(self) -> shapely.Polygon:
        return shapely.box(*self.bounds)

    @cached_property
    def motion_obstacles(self) -> tuple[Obstacle, ...]:
        return tuple(o for o in self.obstacles if o.blocks_motion)

    @cached_property
    def view_obstacles(self) -> tuple[Obstacle, ...]:
        return tuple(o for o in self.obstacles if o.blocks_view)

    def obstacles_of(self, kind: str) -> tuple[Obstacle, ...]:
        """The ``kind`` obstacles: ``"motion"``, ``"view"`` or ``"any"`` (all of them)."""
        if kind not in _KINDS:
            raise ValueError(f"unknown obstacle kind {kind!r}; use one of {', '.join(_KINDS)}")
        return self.obstacles if kind == "any" else self.motion_obstacles if kind == "motion" else self.view_obstacles

    def shared_kind(self, kind: str) -> str:
        """``"any"`` when the ``kind`` obstacles are all the obstacles (a kind's are a subset,
        in order), else ``kind``: what is built from one set of obstacles (its union, edge
        grid, triangle index, clearance raster) is kept under this name, so that kinds that
        are the same share it."""
        return "any" if len(self.obstacles_of(kind)) == len(self.obstacles) else kind

    def _prepared(self, kind: str) -> shapely.Geometry:
        """A union of the ``kind`` obstacles, prepared, private to the calling thread.

        GEOS prepared geometries must not be queried from two threads at once (it
        crashes), so each thread gets its own prepared copy of the one shared union.
        """
        which = self.shared_kind(kind)
        local = self.__dict__.setdefault("_local", threading.local())
        cache = getattr(local, "geoms", None)
        if cache is None:
            cache = local.geoms = {}
        g = cache.get(which)
        if g is None:
            base = self._unions.get(which)
            if base is None:
                base = shapely.union_all([o.geometry for o in self.obstacles_of(kind)])
                self._unions[which] = base
            g = shapely.from_wkb(shapely.to_wkb(base))
            shapely.prepare(g)
            cache[which] = g
        return g

    @cached_property
    def _unions(self) -> dict[str, shapely.Geometry]:
        return {}

    @property
    def motion_geometry(self) -> shapely.Geometry:
        """Union of motion-blocking obstacles, prepared (per thread) for repeated queries."""
        return self._prepared("motion")

    @property
    def view_geometry(self) -> shapely.Geometry:
        """Union of view-blocking obstacles, prepared (per thread) for repeated queries."""
        return self._prepared("view")

    @property
    def any_geometry(self) -> shapely.Geometry:
        """Union of all obstacles, prepared (per thread)."""
        return self._prepared("any")

    @cached_property
    def _edge_grids(self) -> dict[str, Any]:
        return {}

    def edge_grid(self, kind: str) -> EdgeGrid:
        """The edges of the ``kind`` obstacles ("motion", "view" or "any"), bucketed for the
        compiled legality kernels; built once per scene (thread-safe: racing threads may
        build it twice, one result is kept)."""
        which = self.shared_kind(kind)
        grid = self._edge_grids.get(which)
        if grid is None:
            from camtrack.kernels.edges import EdgeGrid as Grid  # the kernels load only once something plans

            geometry = self._prepared(kind) if self.obstacles_of(kind) else None
            grid = self._edge_grids.setdefault(which, Grid.build(geometry, self.bounds))
        return grid

    # ------------------------------------------------------------------ documents
    def to_dict(self) -> dict[str, Any]:
        d: dict[str, Any] = {k: v for k, v in self.extra.items() if k not in _CORE_KEYS}
        d |= {
            "schema": SCENE_SCHEMA,
            "name": self.name,
            "units": self.units,
            "bounds": list(self.bounds),
            "obstacles": [o.to_dict() for o in self.obstacles],
        }
        if self.description:
            d["description"] = self.description
        if self.resolution is not None:
            d["resolution"] = self.resolution
        if self.tour is not None:
            d["tour"] = self.tour.to_dict()
        return d

    @cached_property
    def sha256(self) -> str:
        """Hash of the canonical JSON form (sorted keys, compact)."""
        text = json.dumps(self.to_dict(), sort_keys=True, separators=(",", ":"))
        return hashlib.sha256(text.encode()).hexdigest()

    @classmethod
    def from_dict(cls, doc: Any, *, limits: SceneLimits | None = None) -> Scene:
        """Parse and validate a ``camtrack.scene/1`` document.

        ``limits`` (default :data:`DEFAULT_LIMITS`) caps obstacles and vertices; they are
        counted in the raw document before anything is parsed.

        Raises
        ------
        SceneError
            Naming the field, obstacle or vertex at fault.
        """
        if not isinstance(doc, dict):
            raise SceneError("", f"a scene document must be a JSON object, got {type(doc).__name__}")
        schema = doc.get("schema", SCENE_SCHEMA)
        if schema != SCENE_SCHEMA:
            raise SceneError("schema", f"unknown schema {schema!r}, expected {SCENE_SCHEMA!r}")
        name = doc.get("name", "untitled")
        if not isinstance(name, str):
            raise SceneError("name", "must be a string")
        if "bounds" not in doc:
            raise SceneError("bounds", "missing: give [xmin, ymin, xmax, ymax]")
        b = doc["bounds"]
        if not isinstance(b, (list, tuple)) or len(b) != 4:
            raise SceneError("bounds", "must be [xmin, ymin, xmax, ymax]")
        vals = []
        for i, v in enumerate(b):
            if isinstance(v, bool) or not isinstance(v, (int, float)):
                raise SceneError(f"bounds[{i}]", f"expected a number, got {v!r}")
            if not math.isfinite(float(v)):
                raise SceneError(f"bounds[{i}]", f"non-finite number {v!r}")
            vals.append(float(v))
        bounds = (vals[0], vals[1], vals[2], vals[3])
        raw_obs = doc.get("obstacles", [])
        if not isinstance(raw_obs, list):
            raise SceneError("obstacles", "must be a list")
        limits = limits or DEFAULT_LIMITS
        limits.check(obstacles=len(raw_obs))
        limits.check(vertices=_raw_vertex_count(raw_obs, limits.max_vertices))
        obstacles = []
        for i, o in enumerate(raw_obs):
            where = f"obstacles[{i}]"
            if not isinstance(o, dict):
                raise SceneError(where, "must be an object")
            oid = o.get("id", f"obstacle-{i}")
            if not isinstance(oid, (str, int)) or isinstance(oid, bool):
                raise SceneError(f"{where}.id", "must be a string")
            oid = str(oid)
            where = f"obstacles[{i}] (id {oid!r})"
            if "polygon" not in o:
                raise SceneError(f"{where}.polygon", "missing")
            shell = open_ring(finite_points(o["polygon"], f"{where}.polygon", min_points=0))
            holes_raw = o.get("holes", []) or []
            if not isinstance(holes_raw, list):
                raise SceneError(f"{where}.holes", "must be a list of rings")
            holes = tuple(
                open_ring(finite_points(h, f"{where}.holes[{j}]", min_points=0))
                for j, h in enumerate(holes_raw)
            )
            blocks = o.get("blocks", "both")
            height = o.get("height")
            if height is not None:
                if isinstance(height, bool) or not isinstance(height, (int, float)) or not math.isfinite(height) or height < 0:
                    raise SceneError(f"{where}.height", f"must be a finite number >= 0, got {height!r}")
                height = float(height)
            kind = o.get("kind")
            if kind is not None and not isinstance(kind, str):
                raise SceneError(f"{where}.kind", "must be a string")
            obstacles.append(Obstacle(oid, shell, holes, blocks, height, kind))
        tour = _parse_tour(doc["tour"]) if doc.get("tour") is not None else None
        units = doc.get("units", "m")
        description = doc.get("description", "")
        if not isinstance(units, str):
            raise SceneError("units", "must be a string")
        if not isinstance(description, str):
            raise SceneError("description", "must be a string")
        resolution = doc.get("resolution")
        if resolution is not None:
            if (isinstance(resolution, bool) or not isinstance(resolution, (int, float))
                    or not math.isfinite(resolution) or resolution <= 0):
                raise SceneError("resolution", f"must be a finite number > 0 (or null), got {resolution!r}")
            resolution = float(resolution)
        extra = {k: v for k, v in doc.items() if k not in _CORE_KEYS}
        scene = cls(name, bounds, tuple(obstacles), tour, units, description, extra, resolution)
        scene.validate(limits=limits)
        return scene

    # ------------------------------------------------------------------ checks
    @property
    def n_vertices(self) -> int:
        """Polygon vertices over all obstacles (outer rings and holes)."""
        return sum(len(o.polygon) + sum(len(h) for h in o.holes) for o in self.obstacles)

    def validate(self, *, limits: SceneLimits | None = None) -> None:
        """Check the scene; raise :class:`SceneError` naming the first fault.

        First the sizes against ``limits`` (default :data:`DEFAULT_LIMITS`), then the
        geometry.

        Checks: bounds non-empty; each obstacle has a unique id, a known ``blocks``,
        rings of >= 3 distinct vertices with finite coordinates, no self-intersection,
        non-zero area, and lies inside the bounds; tour waypoints inside the bounds and
        outside every obstacle (:func:`camtrack.scene.waypoints.check_waypoints`).
        """
        limits = limits or DEFAULT_LIMITS
        limits.check(obstacles=len(self.obstacles))
        limits.check(vertices=self.n_vertices)
        xmin, ymin, xmax, ymax = self.bounds
        if not all(math.isfinite(v) for v in self.bounds):
            raise SceneError("bounds", "non-finite number")
        if not (xmax > xmin and ymax > ymin):
            raise SceneError("bounds", f"empty workspace {list(self.bounds)}: need xmax > xmin and ymax > ymin")
        bbox = self.bounds_polygon
        if not obstacles_plainly_valid(self.obstacles, bbox, BLOCKS):
            self._check_obstacles(bbox)
        if self.tour is not None:
            check_waypoints(self, self.tour.waypoints, where="tour.waypoints", min_count=2)

    def _check_obstacles(self, bbox: shapely.Polygon) -> None:
        """The obstacle checks of :meth:`validate`, one obstacle at a time, in order: the
        first fault raises :class:`SceneError` naming it."""
        xmin, ymin, xmax, ymax = self.bounds
        seen: dict[str, int] = {}
        for i, o in enumerate(self.obstacles):
            where = f"obstacles[{i}] (id {o.id!r})"
            if o.id in seen:
                raise SceneError(f"{where}.id", f"duplicate id, also used by obstacles[{seen[o.id]}]")
            seen[o.id] = i
            if o.blocks not in BLOCKS:
                raise SceneError(f"{where}.blocks", f"unknown value {o.blocks!r}; use one of {', '.join(BLOCKS)}")
            for ring_name, ring in [("polygon", o.polygon)] + [(f"holes[{j}]", h) for j, h in enumerate(o.holes)]:
                check_ring(ring, f"{where}.{ring_name}")
            g = o.geometry
            if not g.is_valid:
                reason = shapely.is_valid_reason(g)
                raise SceneError(where, f"invalid polygon: {reason}")
            if g.area <= 0:
                raise SceneError(where, "zero area")
            if not bbox.covers(g):
                pts = np.vstack([o.polygon, *o.holes]) if o.holes else o.polygon
                outside = np.nonzero(
                    (pts[:, 0] < xmin) | (pts[:, 0] > xmax) | (pts[:, 1] < ymin) | (pts[:, 1] > ymax)
                )[0]
                k = int(outside[0]) if len(outside) else 0
                raise SceneError(
                    f"{where}.polygon[{k}]",
                    f"vertex {pts[k].tolist()} lies outside the bounds {list(self.bounds)}",
                )


def _parse_tour(t: Any) -> Tour:
    """A scene document's ``tour`` member (waypoints, heading, parameter overrides)."""
    if not isinstance(t, dict):
        raise SceneError("tour", "must be an object with 'waypoints'")
    wps = finite_points(t.get("waypoints", []), "tour.waypoints", min_points=2)
    hd = t.get("heading_deg")
    if hd is not None and (isinstance(hd, bool) or not isinstance(hd, (int, float)) or not math.isfinite(hd)):
        raise SceneError("tour.heading_deg", f"must be a finite number, got {hd!r}")
    tp = t.get("params") or {}
    if not isinstance(tp, dict):
        raise SceneError("tour.params", "must be an object of parameter overrides")
    try:
        Params.from_dict(tp, where="tour.params")
    except ParamsError as e:
        raise SceneError(e.where, e.message) from None
    return Tour(wps, None if hd is None else float(hd), dict(tp))

