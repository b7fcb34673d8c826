"""Pydantic models of camtrack's public documents (``docs/formats.md``).

The models describe the *shape* of each document: members, types, enumerations and
per-field ranges. The library still parses the raw document and checks its *meaning*
(cross-field consistency such as ``l_min <= l0 <= l_max``, polygon validity, waypoints in
free space, exactly one of ``scene_id`` and ``scene``): a document these models accept may
still be refused by :meth:`camtrack.Scene.from_dict` or
:meth:`camtrack.PlanRequest.from_dict`. They never refuse a document camtrack writes, and
they refuse what the library refuses for its shape (a wrong ``schema``, a number given as
a string or a boolean, an unknown parameter, a value outside a parameter's range).

Documents camtrack reads strictly (the plan request, ``params``, ``weights``, ``start``)
refuse unknown members, as the library does. Scene documents keep unknown top-level
members; plan documents and their parts allow members added later in version 1.

The params and weights models are derived from the :class:`camtrack.params.Params` and
:class:`camtrack.params.Weights` dataclasses (field names, types and defaults), with the
description, unit and range of each field from :data:`PARAM_FIELDS` and
:data:`WEIGHT_FIELDS`; the plan's ``stats`` model from :class:`camtrack.plan.PlanStats`
and :data:`STATS_FIELDS`. :func:`json_schemas` gives the checked-in JSON Schemas
(``docs/schemas/``, written by ``scripts/make_schemas.py``).
"""

from __future__ import annotations

import typing
from dataclasses import fields as dc_fields
from typing import Annotated, Any, Literal

from pydantic import BaseModel, ConfigDict, Field, StrictBool, StrictInt, StrictStr, create_model

from camtrack.fields import PARAM_FIELDS, WEIGHT_FIELDS
from camtrack.params import Params, Weights
from camtrack.plan import INTERPOLATIONS, PLAN_SCHEMA, STATUSES, PlanStats
from camtrack.planner import DEFAULT_PLANNER, PLANNERS
from camtrack.scene.model import BLOCKS, SCENE_SCHEMA
from camtrack.tracking import LEGALITY_MODES

__all__ = [
    "CameraState", "FailureDocument", "FailureReasons", "GeoJSONDocument", "GeoJSONFeature", "ObstacleDocument",
    "OPTIONAL_STATS", "PARAM_FIELDS", "ParamsOverrides", "PlanDocument", "PlanParams", "PlanRequestDocument", "PlanStatsDocument",
    "PlanWeights", "REQUEST_SCHEMA", "ReplannedFrom", "STATS_FIELDS", "Sample", "SceneDocument", "SceneRef",
    "StartDocument", "SuggestionDocument", "TargetState", "TourDocument", "WEIGHT_FIELDS", "WeightsOverrides",
    "json_schemas",
]

#: Name of the request document's schema (the request carries no ``schema`` member).
REQUEST_SCHEMA = "camtrack.request/1"
LEGALITY_USED = LEGALITY_MODES

# -- scalar types -------------------------------------------------------------------
#: A finite JSON number (an integer or a float; not a boolean, not a numeric string).
Number = Annotated[float, Field(strict=True, allow_inf_nan=False)]
NonNegative = Annotated[float, Field(strict=True, allow_inf_nan=False, ge=0)]
Count = Annotated[int, Field(strict=True, ge=0)]
#: ``[x, y]`` in scene units; a scene's polygons and tour waypoints also accept further
#: numbers after x and y (a z), which camtrack ignores.
Point = Annotated[list[Number], Field(min_length=2, description="[x, y] in scene units (further numbers ignored)")]
#: ``[x, y]`` exactly (request and plan waypoints).
Waypoint = Annotated[list[Number], Field(min_length=2, max_length=2, description="[x, y] in scene units")]
Ring = Annotated[list[Point], Field(min_length=3, description="a ring of at least 3 [x, y] points; a closing "
                                                               "point equal to the first is dropped")]
GridSide = Annotated[int, Field(strict=True, ge=2, le=4096)]


def _extra(unit: str | None, omit_default: bool) -> Any:
    """A ``json_schema_extra`` callable adding ``x-unit`` and dropping a placeholder default."""

    def update(schema: dict[str, Any]) -> None:
        if unit is not None:
            schema["x-unit"] = unit
        if omit_default:
            schema.pop("default", None)

    return update


def doc_field(description: str, default: Any = ..., *, unit: str | None = None, omit_default: bool = False,
              **kw: Any) -> Any:
    """A documented pydantic field.

    Parameters
    ----------
    description : str
        What the field means; the unit, when there is one, is appended.
    default : object, optional
        The default (``...``: required).
    unit : str, optional
        The unit, also recorded as ``x-unit`` in the JSON Schema.
    omit_default : bool
        The field may be omitted but not null: the library fills in a value that depends
        on the document (``None`` here only marks the absence; it is not in the schema).
    **kw
        Further :func:`pydantic.Field` arguments (constraints).

    Returns
    -------
    pydantic.fields.FieldInfo
    """
    text = description if unit is None else f"{description} Unit: {unit}."
    return Field(default, description=text, json_schema_extra=_extra(unit, omit_default), **kw)


class _Strict(BaseModel):
    """Unknown members are refused (as camtrack refuses them)."""

    model_config = ConfigDict(extra="forbid", allow_inf_nan=False)


class _Open(BaseModel):
    """Unknown members are allowed."""

    model_config = ConfigDict(extra="allow", allow_inf_nan=False)


# -- params and weights, derived from the library dataclasses ---------------------------
#: Stats newer than the first plan documents: optional in a document, 0 when absent.
OPTIONAL_STATS = frozenset({"beam_widenings", "proof_rounds", "forbidden_moves", "accel_max", "accel_p95",
                            "accel_over_limit", "omega_max_deg", "reversals_per_100", "outer_share",
                            "smoothed_samples", "framing_limited_steps"})
#: Per :class:`~camtrack.plan.PlanStats` field: (unit or None, description).
STATS_FIELDS: dict[str, tuple[str | None, str]] = {
    "planning_ms": ("ms", "Wall-clock time of the whole planning run (a replan: of the whole replan)."),
    "guide_ms": ("ms", "Planning the guide's path."),
    "tracking_ms": ("ms", "The camera's tracking search."),
    "postprocess_ms": ("ms", "Post-processing: section 3's smoothing, the motion smoothing and the framing."),
    "expanded": (None, "Search nodes expanded (BFP) or reached (optimal planner; beam: both, every run summed)."),
    "generated": (None, "Search nodes generated (BFP) or transitions evaluated (optimal planner; beam: both, "
                        "every run summed)."),
    "cost": (None, "The plan's cost: the sum over samples 1..N-1 of w_direction*f2 + w_distance*f3 + "
                   "w_movement*f4, on the samples as written."),
    "camera_path_length": ("scene units", "Sum of the camera's displacements between consecutive samples."),
    "max_camera_speed": ("scene units/s", "Largest camera displacement between consecutive samples, divided by dt."),
    "legality": (None, "The legality evaluation the search used: on_the_fly or table."),
    "legality_evaluated": (None, "Configurations whose legality was evaluated."),
    "smoothed_segments": (None, "Stretches of the path the smoothing pass replaced by straight segments."),
    "beam_widenings": (None, "How often the beam planner widened its band for want of a path (0: the first band "
                             "had one; 2: the full optimal DP ran). 0 for the other planners."),
    "accel_max": ("scene units/s^2", "Largest camera acceleration, |C(k+1) - 2 C(k) + C(k-1)| / dt^2 over the inner "
                                     "samples. Optional (0 when absent)."),
    "accel_p95": ("scene units/s^2", "95th percentile of the same accelerations. Optional."),
    "accel_over_limit": (None, "Inner samples whose acceleration exceeds a_max (a tight passage forced more). "
                               "Optional."),
    "omega_max_deg": ("deg/s", "Largest angular rate of the camera's heading between samples, |wrap(h(k+1) - "
                               "h(k))| / dt. Optional."),
    "reversals_per_100": (None, "Velocity reversals per 100 samples: consecutive camera displacements with a "
                                "negative dot product, both longer than 0.05 v_max dt. Optional."),
    "outer_share": (None, "Share (0..1) of samples with the guide in the outer fifth of the view cone, "
                          "|view_angle| > 0.8 fov_half_angle. Optional."),
    "smoothed_samples": (None, "Samples the motion smoothing moved from the search's path (smooth_motion). "
                               "Optional."),
    "framing_limited_steps": (None, "Samples where centred framing let the view cone override the angular "
                                    "limits (or, between samples, put the heading straight on the guide). "
                                    "Optional."),
    "proof_rounds": (None, "Searches run until the path was proved valid between samples (1: the first path "
                           "was; 0: no search ran). Optional (older plans lack it)."),
    "forbidden_moves": (None, "Moves the last search was forbidden: those the proof between samples found "
                              "invalid in this plan's rounds and, for the optimal planner, in earlier plans of "
                              "the same tour and legality (the plan is the same either way). Optional (older "
                              "plans lack it)."),
}
#: The params added after the first plan documents: optional in a plan (the default when absent).
OPTIONAL_PARAMS = ("smooth_motion", "a_max", "framing", "frame_offset_deg", "dead_zone_deg", "omega_max_deg",
                   "alpha_max_deg", "guide_accel")
#: The stats added after the first plan documents: optional when reading (0 when absent).
_CHOICES = {"queue": ("two_level", "single"), "legality": ("auto", "on_the_fly", "table"),
            "framing": ("centred", "lazy")}


def _value_type(name: str, hint: Any) -> Any:
    """The JSON type of a dataclass field: strict numbers, booleans and integers."""
    if name in _CHOICES:
        return Literal[_CHOICES[name]]  # type: ignore[valid-type]
    if name == "grid":
        return Annotated[list[GridSide], Field(min_length=2, max_length=2)]
    nullable = type(None) in typing.get_args(hint)
    base = next((a for a in typing.get_args(hint) if a is not type(None)), hint)
    scalar = {float: Number, bool: StrictBool, int: StrictInt, str: StrictStr}[base]
    return scalar | None if nullable else scalar


def _constraints(cls: type, name: str) -> tuple[str | None, str, dict[str, Any]]:
    if cls is Params:
        return PARAM_FIELDS.get(name, (None, "(undocumented)", {}))
    return None, WEIGHT_FIELDS.get(name, "(undocumented)"), {"ge": 0}


def _model_from_dataclass(name: str, cls: type, doc: str, *, resolved: bool) -> type[BaseModel]:
    """A model with every field of ``cls`` (:class:`Params` or :class:`Weights`).

    ``resolved=False``: the overrides object of a request or a scene tour (every field
    optional, the library's default shown, unknown fields refused). ``resolved=True``: the
    object as a plan reports it (every field present; ``dt`` and ``dp`` filled in).
    """
    hints = typing.get_type_hints(cls)
    spec: dict[str, Any] = {}
    for f in dc_fields(cls):
        unit, text, bounds = _constraints(cls, f.name)
        typ = _value_type(f.name, hints[f.name])
        if resolved and f.name in ("dt", "dp"):
            typ = Number
        default = list(f.default) if isinstance(f.default, tuple) else f.default
        if resolved and f.name not in OPTIONAL_PARAMS:
            spec[f.name] = (typ, doc_field(text, unit=unit, **bounds))
        else:
            spec[f.name] = (typ, doc_field(text, default, unit=unit, **bounds))
    return create_model(name, __base__=_Strict, __doc__=doc, **spec)


ParamsOverrides = _model_from_dataclass(
    "ParamsOverrides", Params, "Planning parameters: every field optional; an omitted field keeps the scene "
    "tour's override, else the default shown. Unknown fields are refused.", resolved=False)
WeightsOverrides = _model_from_dataclass(
    "WeightsOverrides", Weights, "Cost weights (each >= 0): every field optional; an omitted field keeps its "
    "default. Unknown fields are refused.", resolved=False)
PlanParams = _model_from_dataclass(
    "PlanParams", Params, "Every planning parameter as the plan used it (dt and dp resolved).", resolved=True)
PlanWeights = _model_from_dataclass("PlanWeights", Weights, "The cost weights the plan used.", resolved=True)


# -- scene ---------------------------------------------------------------------------
_BLOCKS_TEXT = ("What the obstacle obstructs: both (walls, machines), motion (glass, rope barriers: the camera "
                "cannot pass, it sees through) or view (curtains, banners: the camera passes, it cannot see "
                "through).")


class ObstacleDocument(_Open):
    """An obstacle: a polygon with optional holes and what it blocks. Other members are ignored and not kept."""

    id: StrictStr | StrictInt = doc_field(
        "Unique within the scene; a number is read as its decimal string. Default: obstacle-<index>.", None,
        omit_default=True)
    polygon: Ring = doc_field(
        "The outer ring, [x, y] points in scene units (at least 3 distinct, no self-intersection, inside the "
        "bounds).")
    holes: list[Ring] | None = doc_field("Inner rings: free space inside the obstacle. null reads as [].", [])
    blocks: Literal[BLOCKS] = doc_field(_BLOCKS_TEXT, "both")  # type: ignore[valid-type]
    height: NonNegative | None = doc_field(
        "The obstacle's height, for the 3D view; no planner uses it.", None, unit="scene units")
    kind: StrictStr | None = doc_field(
        "A free label viewers may style by (wall, machine, glass, banner, ...).", None)


class TourDocument(_Open):
    """A scene's default tour. Other members are ignored and not kept."""

    waypoints: list[Point] = doc_field(
        "The waypoints in order, [x, y] in scene units: at least 2, inside the bounds and outside every "
        "obstacle.", min_length=2)
    heading_deg: Number | None = doc_field(
        "A fixed world heading for the guide, used when a request plans this tour (gives no waypoints) and no "
        "guide_heading_deg is set.", None, unit="deg")
    params: ParamsOverrides | None = doc_field(  # type: ignore[valid-type]
        "Parameter overrides suited to the scene's scale; a request's params override them field by field.", None)


class SceneDocument(_Open):
    """A camtrack.scene/1 document. Unknown top-level members are kept with the scene."""

    schema_: Literal[SCENE_SCHEMA] = doc_field(  # type: ignore[valid-type]
        "The document's schema.", SCENE_SCHEMA, alias="schema")
    name: StrictStr = doc_field("The scene's name.", "untitled")
    units: StrictStr = doc_field("Name of the scene unit that every length is in (m for real maps).", "m")
    description: StrictStr = doc_field("Free text.", "")
    bounds: list[Number] = doc_field(
        "[xmin, ymin, xmax, ymax]: the workspace (xmax > xmin, ymax > ymin); nothing may leave it.",
        min_length=4, max_length=4, unit="scene units")
    obstacles: list[ObstacleDocument] = doc_field("The obstacles; ids unique.", [])
    tour: TourDocument | None = doc_field("The default tour, if any.", None)
    resolution: Annotated[float, Field(strict=True, allow_inf_nan=False, gt=0)] | None = doc_field(
        "Cell size of the raster the scene was imported from (ROS, MovingAI), in scene units; omitted or null "
        "for vector sources.", None, unit="scene units")


class GeoJSONFeature(_Open):
    """A GeoJSON Feature: Polygon and MultiPolygon geometries become obstacles, other geometries are ignored."""

    type: Literal["Feature"] = doc_field("GeoJSON object type.")
    id: StrictStr | Number | None = doc_field("The obstacle's id when properties.id is absent.", None)
    properties: dict[str, Any] | None = doc_field(
        "camtrack dialect: blocks, height, id, kind; WRLD dialect: type.", None)
    geometry: dict[str, Any] | None = doc_field("A GeoJSON geometry; null features are ignored.", None)


class GeoJSONDocument(_Open):
    """A scene as a GeoJSON FeatureCollection (or one Feature), camtrack or WRLD indoor dialect."""

    type: Literal["FeatureCollection", "Feature"] = doc_field("GeoJSON object type.")
    features: list[GeoJSONFeature] = doc_field("The features (a FeatureCollection needs this list).", [])
    bbox: list[Number] | None = doc_field(
        "[west, south, east, north] (or the 6-number 3D form): the bounds.", None, min_length=4, max_length=6)
    coordinates: StrictStr | None = doc_field(
        "planar: coordinates are scene units, used as they are. Omitted (or crs84, lonlat, wgs84): CRS84 "
        "longitude/latitude, projected to metres.", None)
    crs: dict[str, Any] | None = doc_field(
        "Legacy named CRS; a name other than CRS84 / EPSG:4326 makes the document planar.", None)
    name: Any = doc_field("The scene's name, when a string.", None)
    units: StrictStr = doc_field("The scene unit of a planar document (CRS84 documents are in m).", "m")
    description: StrictStr = doc_field("Free text.", "")
    tour: TourDocument | None = doc_field("The default tour, waypoints in the document's coordinates.", None)
    extra: dict[str, Any] = doc_field("Members kept with the scene.", {})


# -- plan request --------------------------------------------------------------------
class StartDocument(_Strict):
    """The camera's initial configuration relative to the guide."""

    phi_deg: Number = doc_field(
        "Tracking direction, within phi0 +- phi_range / 2. Default: phi0_deg.", None, unit="deg", omit_default=True)
    l: Number = doc_field(  # noqa: E741
        "View distance, within [l_min, l_max]. Default: l0.", None, unit="scene units", omit_default=True)


class PlanRequestDocument(_Strict):
    """A plan request (camtrack.request/1): exactly one of scene_id and scene; unknown members are refused."""

    scene_id: StrictStr | None = doc_field("A stored or bundled scene's id.", None)
    scene: SceneDocument | None = doc_field("An inline camtrack.scene/1 document.", None)
    waypoints: Annotated[list[Waypoint], Field(min_length=2)] | None = doc_field(
        "The tour, at least 2 [x, y] points, each at least guide_radius inside the bounds and from every "
        "obstacle. Omitted: the scene's tour.", None)
    weights: WeightsOverrides | None = doc_field("Cost weights.", None)  # type: ignore[valid-type]
    params: ParamsOverrides | None = doc_field(  # type: ignore[valid-type]
        "Planning parameters, over the scene tour's overrides.", None)
    planner: Literal[PLANNERS] = doc_field(  # type: ignore[valid-type]
        "beam (the default: the optimal planner's dynamic programme in a band around BFP's path and phi0, "
        "near-optimal and faster), bfp (best-first, the paper's) or optimal (dynamic programming over the "
        "whole grid).", DEFAULT_PLANNER)
    start: StartDocument | None = doc_field(
        "The camera's first configuration. Omitted: any legal one (BFP tries the cheapest first).", None)


# -- plan ----------------------------------------------------------------------------
class TargetState(_Open):
    """The guide (the camera's target) at one sample."""

    x: Number = doc_field("World x.", unit="scene units")
    y: Number = doc_field("World y.", unit="scene units")
    theta: Number = doc_field("The guide's heading, counter-clockwise from +x.", unit="rad")


class CameraState(_Open):
    """The camera at one sample."""

    x: Number = doc_field("World x.", unit="scene units")
    y: Number = doc_field("World y.", unit="scene units")
    heading: Number = doc_field("The world direction the camera looks in, wrapped to (-pi, pi].", unit="rad")
    phi: Number = doc_field("Tracking direction relative to the guide: 0 is right behind it.", unit="rad")
    l: Number = doc_field("View distance from the guide's centre.", unit="scene units")  # noqa: E741
    view_angle: Number = doc_field(
        "heading minus the bearing from camera to guide, wrapped to (-pi, pi].", unit="rad")


class Sample(_Open):
    """One sample of a plan."""

    t: Number = doc_field("Time of the sample, t_k = t_0 + k * dt.", unit="s")
    target: TargetState = doc_field("The guide.")
    camera: CameraState = doc_field("The camera.")


class SceneRef(_Open):
    """The scene a plan was made for."""

    name: StrictStr = doc_field("The scene's name.")
    sha256: StrictStr = doc_field("SHA-256 (hex) of the scene's normalised document, canonical JSON.")


#: :class:`~camtrack.plan.PlanStats` fields added after plans were first written: optional,
#: their default when absent (older documents lack them).

def _stats_model() -> type[BaseModel]:
    """The plan's ``stats``: every :class:`~camtrack.plan.PlanStats` field, required but
    those of :data:`OPTIONAL_STATS` (0 when absent)."""
    hints = typing.get_type_hints(PlanStats)
    spec: dict[str, Any] = {}
    for f in dc_fields(PlanStats):
        unit, text = STATS_FIELDS.get(f.name, (None, "(undocumented)"))
        if f.name == "legality":
            typ: Any = Literal[LEGALITY_USED]  # type: ignore[valid-type]
        else:
            typ = {float: NonNegative, int: Count, str: StrictStr}[hints[f.name]]
        if f.name in OPTIONAL_STATS:  # newer than the first plan documents: absent reads as the default
            spec[f.name] = (typ, doc_field(text, f.default, unit=unit))
        else:
            spec[f.name] = (typ, doc_field(text, unit=unit))
    return create_model("PlanStatsDocument", __base__=_Open, __doc__="Figures of the planning run.", **spec)


PlanStatsDocument = _stats_model()


class FailureReasons(_Open):
    """Rejected candidate configurations at the failing time step, each counted under its first failed check."""

    bounds: Count = doc_field("Outside the bounds or the (phi, l) ranges.")
    collision: Count = doc_field("Camera disc meets a motion-blocking obstacle.")
    occlusion: Count = doc_field("Visibility cone meets a view-blocking obstacle.")
    speed: Count = doc_field("Beyond the camera's speed bound.")


class SuggestionDocument(_Open):
    """A change to one parameter with which an infeasible tour plans ok."""

    param: StrictStr = doc_field("The parameter to change (a params field).")
    value: Number = doc_field("The value to give it.", unit="the parameter's unit, named by `unit`")
    unit: StrictStr | None = doc_field("The value's unit (scene units, scene units/s or deg).", None)
    message: StrictStr = doc_field("A sentence for people, with the unit.")


class FailureDocument(_Open):
    """Where and why a plan is not ok."""

    time_index: Count = doc_field("The time step (sample index) at which the search ran out.")
    t: NonNegative = doc_field("Its time.", unit="s")
    reasons: FailureReasons = doc_field("Why candidates were rejected there.")
    message: StrictStr = doc_field("A sentence for people.")
    suggestion: SuggestionDocument | None = doc_field(
        "Optional: the nearest change to one parameter with which the same tour plans ok (verified by planning "
        "it); omitted when none was searched for or found.", None)


class FittedDocument(_Open):
    """A parameter the request left to the defaults, fitted to its tour because the default
    could not follow it (only ``l_min`` and ``phi_range_deg``)."""

    param: StrictStr = doc_field("The parameter fitted (a params field).")
    default: Number = doc_field("The scene's default, with which the tour is infeasible.",
                                unit="the parameter's unit, named by `unit`")
    value: Number = doc_field("The value planned with (also in `params`).", unit="the parameter's unit, named by `unit`")
    unit: StrictStr | None = doc_field("The values' unit (scene units or deg).", None)
    message: StrictStr = doc_field("A sentence for people: what changed and why.")


class ReplannedFrom(_Open):
    """Written by the service on a plan made by replanning another."""

    plan_id: StrictStr = doc_field("The original plan's id.")
    from_t: Number = doc_field("The time replanning started from.", unit="s")


class PlanDocument(_Open):
    """A camtrack.plan/1 document."""

    schema_: Literal[PLAN_SCHEMA] = doc_field("The document's schema.", alias="schema")  # type: ignore[valid-type]
    status: Literal[STATUSES] = doc_field("ok, infeasible or timeout.")  # type: ignore[valid-type]
    planner: Literal[PLANNERS] = doc_field("The planner used.")  # type: ignore[valid-type]
    interpolation: Literal[INTERPOLATIONS] = doc_field(  # type: ignore[valid-type]
        "How the tour moves between samples: linear (guide and camera positions linear in time, headings "
        "along the shorter arc). Absent in older documents, where it means linear.", "linear")
    scene: SceneRef = doc_field("The scene planned in.")
    waypoints: list[Waypoint] = doc_field("The tour's waypoints, in order.")
    weights: PlanWeights = doc_field("The weights used.")  # type: ignore[valid-type]
    params: PlanParams = doc_field("The parameters used, resolved.")  # type: ignore[valid-type]
    samples: list[Sample] = doc_field("Evenly spaced samples; for a plan not ok, the prefix found.")
    stats: PlanStatsDocument = doc_field("Figures of the planning run.")  # type: ignore[valid-type]
    failure: FailureDocument | None = doc_field("null for an ok plan; otherwise where and why.")
    replanned_from: ReplannedFrom | None = doc_field("Only on plans the service made by replanning.", None)
    fitted: list[FittedDocument] | None = doc_field(
        "Only on plans whose request left a parameter to the defaults that could not follow the tour: what was "
        "fitted (the nearest value that plans, verified), from what, and why.", None)


# -- JSON Schemas --------------------------------------------------------------------
_SCHEMAS: dict[str, tuple[type[BaseModel], str]] = {
    "camtrack.scene-1.schema.json": (SceneDocument, SCENE_SCHEMA),
    "camtrack.request-1.schema.json": (PlanRequestDocument, REQUEST_SCHEMA),
    "camtrack.plan-1.schema.json": (PlanDocument, PLAN_SCHEMA),
}


def json_schemas() -> dict[str, dict[str, Any]]:
    """The JSON Schemas (draft 2020-12) of the three documents, by file name.

    Returns
    -------
    dict of str to dict
        ``camtrack.scene-1.schema.json``, ``camtrack.request-1.schema.json`` and
        ``camtrack.plan-1.schema.json``, each with ``$schema``, ``$id`` and a ``title``
        naming the document's schema.
    """
    out = {}
    for filename, (model, name) in _SCHEMAS.items():
        schema = model.model_json_schema(mode="validation")
        out[filename] = {"$schema": "https://json-schema.org/draft/2020-12/schema", "$id": filename,
                         **schema, "title": name}
    return out
