"""Floor plans drawn as typed polygons (WRLD indoor maps and the like) to obstacles.

A feature's *role* comes from the first string among its properties ``type``,
``category``, ``class`` and ``indoor`` (lower case, ``-`` and spaces read as ``_``):

=============  ================================================================  =====================
role           values                                                            becomes
=============  ================================================================  =====================
floor          floor, level, storey, story, building, building_outline,          the walkable area: the
               footprint, outline, floor_outline, floorplan, venue               bounds minus it are
                                                                                 walls (kind exterior)
wall           wall, walls, partition, exterior_wall, interior_wall              ``both``, kind wall
glass          window, windows, glass, glazing, glass_wall, curtain_wall         ``motion``, kind glass
door           door, doors, doorway, opening, entrance, entry, exit, gate        free; cut out of walls
                                                                                 and glass
free           room, hallway, corridor, bathroom, unit, garden, pathway,         free space
               walkway, area, space, lobby, office, shop, store, retail,
               restroom, toilet, kitchen, foodservice, hall, section
hole           floor_opening, opentobelow, void, atrium                          ``motion`` (one sees
                                                                                 across)
ignored        highlight, no_geometry, label, annotation, poi, amenity,          nothing
               anchor, occupant, address, detail
obstacle       anything else (stairs, elevator, escalator, column, furniture,    ``both``, kind = the
               InstancedEntity, ...)                                             value
=============  ================================================================  =====================

Without a wall feature, walls ``wall_thickness`` thick are derived along the boundaries
of the rooms (room, hallway, bathroom, unit, office, shop, store, restroom, toilet,
kitchen) minus the doors, clipped to the floor outline (ids ``derived-wall-<k>``).
Polygons are repaired (``make_valid``) and split into valid parts; ids are
``<value>-<feature id or index>`` (``-<k>`` for the parts). ``properties.height`` is
used when it is a number >= 0.
"""

from __future__ import annotations

import math
from typing import Any

import shapely

from camtrack.scene.model import Obstacle
from camtrack.scene.raster import polygon_obstacles

__all__ = ["ROLE_KEYS", "ROLES", "FloorPlanResult", "role_of", "role_value", "typed_obstacles"]

#: Properties read for a feature's role, in order.
ROLE_KEYS = ("type", "category", "class", "indoor")
ROLES: dict[str, frozenset[str]] = {
    "floor": frozenset({"floor", "level", "storey", "story", "building", "building_outline", "footprint", "outline",
                        "floor_outline", "floorplan", "venue"}),
    "wall": frozenset({"wall", "walls", "partition", "exterior_wall", "interior_wall"}),
    "glass": frozenset({"window", "windows", "glass", "glazing", "glass_wall", "curtain_wall"}),
    "door": frozenset({"door", "doors", "doorway", "opening", "entrance", "entry", "exit", "gate"}),
    "free": frozenset({"room", "hallway", "corridor", "bathroom", "unit", "garden", "pathway", "walkway", "area",
                       "space", "lobby", "office", "shop", "store", "retail", "restroom", "toilet", "kitchen",
                       "foodservice", "hall", "section"}),
    "hole": frozenset({"floor_opening", "opentobelow", "void", "atrium"}),
    "ignored": frozenset({"highlight", "no_geometry", "label", "annotation", "poi", "amenity", "anchor", "occupant",
                          "address", "detail"}),
}
_ROOMS = frozenset({"room", "hallway", "bathroom", "unit", "office", "shop", "store", "restroom", "toilet", "kitchen"})
_BLOCKS = {"wall": ("both", "wall"), "glass": ("motion", "glass"), "hole": ("motion", None)}


def role_value(props: dict[str, Any]) -> str | None:
    """The first string among ``props[k]`` for k in :data:`ROLE_KEYS`, as written."""
    for key in ROLE_KEYS:
        v = props.get(key)
        if isinstance(v, str) and v.strip():
            return v
    return None


def _norm(value: str) -> str:
    return value.strip().lower().replace("-", "_").replace(" ", "_")


def role_of(value: str) -> str:
    """The role of a type value: one of the keys of :data:`ROLES`, or ``"obstacle"``."""
    v = _norm(value)
    for role, names in ROLES.items():
        if v in names:
            return role
    return "obstacle"


class FloorPlanResult:
    """Obstacles of a typed floor plan and what the import took each feature as.

    Attributes
    ----------
    obstacles : list of Obstacle
    counts : dict of str to int
        Features per role (``floor``, ``walls``, ``doors``, ``glass``, ``rooms``,
        ``holes``, ``obstacles``, ``ignored``) and obstacles made (``exterior``,
        ``derived_walls``).
    warnings : list of str
    outline : shapely geometry
        The walkable area's outline (empty when there is none).
    """

    def __init__(self) -> None:
        self.obstacles: list[Obstacle] = []
        self.counts: dict[str, int] = {}
        self.warnings: list[str] = []
        self.outline: shapely.Geometry = shapely.GeometryCollection()

    def count(self, key: str, n: int = 1) -> None:
        self.counts[key] = self.counts.get(key, 0) + n


_COUNT_KEY = {"floor": "floor", "wall": "walls", "glass": "glass", "door": "doors", "free": "rooms", "hole": "holes",
              "ignored": "ignored", "obstacle": "obstacles"}


def typed_obstacles(groups: dict[str, list[tuple[Any, shapely.Geometry]]], bounds: tuple[float, float, float, float],
                    *, outside_blocks: str | None, wall_thickness: float,
                    outline_extra: shapely.Geometry | None = None) -> FloorPlanResult:
    """Obstacles of typed features grouped by their type value (in document order).

    Parameters
    ----------
    groups : dict of str to list of (feature, geometry)
        Features by type value; each feature has ``index``, ``fid`` and ``props``.
    bounds : (xmin, ymin, xmax, ymax)
    outside_blocks : {"both", "motion", "view"} or None
        What the space outside the floor outline blocks (None: free).
    wall_thickness : float
        Thickness of walls derived from room boundaries.
    outline_extra : shapely geometry, optional
        A floor outline found otherwise (a polygon holding all the others).

    Returns
    -------
    FloorPlanResult
    """
    res = FloorPlanResult()
    roles = {t: role_of(t) for t in groups}
    for t, items in groups.items():
        res.count(_COUNT_KEY[roles[t]], len(items))

    def union(role: str) -> shapely.Geometry:
        return shapely.union_all([g for t, items in groups.items() if roles[t] == role for _, g in items])

    doors, windows = union("door"), union("glass")
    outline = union("floor")
    if outline_extra is not None:
        outline = shapely.union_all([outline, outline_extra])
    res.outline = outline
    openings = shapely.union_all([doors, windows])
    unknown: dict[str, int] = {}
    for t, items in groups.items():
        role = roles[t]
        if role in ("floor", "door", "free", "ignored"):
            continue
        blocks, kind = _BLOCKS.get(role, ("both", t))
        kind = kind or t
        if role == "obstacle" and t not in _WRLD_KNOWN:
            unknown[t] = unknown.get(t, 0) + len(items)
        for f, g in items:
            if role == "wall":
                g = shapely.difference(g, openings)
            elif role == "glass":
                g = shapely.difference(g, doors)
            base = f"{t}-{f.fid if f.fid is not None else f.index}"
            parts = polygon_obstacles(g, id_prefix=base, blocks=blocks, kind=kind, height=_height(f.props))
            if len(parts) == 1:
                parts = [renamed(parts[0], base)]
            res.obstacles += parts
    if unknown:
        listed = ", ".join(f"{t!r} ({n})" for t, n in unknown.items())
        res.warnings.append(f"feature types not recognised, taken as obstacles: {listed}")
    if not any(roles[t] == "wall" for t in groups) and any(_norm(t) in _ROOMS for t in groups):
        edges = shapely.union_all([shapely.boundary(g) for t, items in groups.items() if _norm(t) in _ROOMS
                                   for _, g in items])
        edges = shapely.difference(edges, doors)
        band = shapely.buffer(edges, wall_thickness / 2.0, cap_style="flat", join_style="mitre")
        band = shapely.difference(band, openings)
        if not outline.is_empty:
            band = shapely.intersection(band, outline)
        derived = polygon_obstacles(band, id_prefix="derived-wall", blocks="both", kind="wall")
        res.obstacles += derived
        res.count("derived_walls", len(derived))
        res.warnings.append(f"no wall features: {len(derived)} walls {wall_thickness:g} thick derived along the room "
                            "boundaries, minus the doors")
    if outside_blocks is not None and not outline.is_empty:
        outside = shapely.difference(shapely.box(*bounds), outline)
        ext = polygon_obstacles(outside, id_prefix="exterior", blocks=outside_blocks, kind="exterior")
        res.obstacles += ext
        res.count("exterior", len(ext))
    return res


#: WRLD types that are obstacles by the format's own definition (no warning for them).
_WRLD_KNOWN = frozenset({"stairs", "elevator", "escalator", "inaccessible_space", "placeholder", "InstancedEntity"})


def _height(props: dict[str, Any]) -> float | None:
    v = props.get("height")
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v) or v < 0:
        return None
    return float(v)


def renamed(o: Obstacle, oid: str) -> Obstacle:
    """The obstacle with another id."""
    return Obstacle(oid, o.polygon, o.holes, o.blocks, o.height, o.kind)
