"""Request and response models, per direction (``*Create`` in, ``*Public`` out).

Inputs are validated twice: by these models (the shape) and then by the library on the
raw document (the meaning: bounds, ranges, waypoints in free space), and both answer 422
in FastAPI's shape. Big outputs (plans) are declared here for OpenAPI but returned as
pre-serialised orjson bytes, so the 500-sample lists are never re-validated.
"""

from __future__ import annotations

import typing
from dataclasses import fields as dc_fields
from datetime import datetime
from typing import Any, Literal

from pydantic import BaseModel, ConfigDict, Field, create_model

from camtrack.params import Params, Weights

Point = list[float]  # [x, y]


class _In(BaseModel):
    model_config = ConfigDict(extra="forbid", allow_inf_nan=False)


class _Open(BaseModel):
    model_config = ConfigDict(extra="allow", allow_inf_nan=False)


def _optional_model(name: str, cls: type, doc: str) -> type[BaseModel]:
    """A model with every field of the library dataclass ``cls``, all optional."""
    hints = typing.get_type_hints(cls)
    spec: dict[str, Any] = {f.name: (hints[f.name] | None, Field(None, description=f"default {f.default!r}"))
                            for f in dc_fields(cls)}
    model = create_model(name, __base__=_In, __doc__=doc, **spec)
    return model


ParamsIn = _optional_model("ParamsIn", Params, "Planning parameters; omitted fields keep their defaults.")
WeightsIn = _optional_model("WeightsIn", Weights, "Cost weights; omitted fields keep their defaults.")


# -- scenes ------------------------------------------------------------------------
class ObstacleDoc(_Open):
    id: str | int | None = None
    polygon: list[Point]
    holes: list[list[Point]] = []
    blocks: Literal["both", "motion", "view"] = "both"
    height: float | None = None
    kind: str | None = None


class TourDoc(_Open):
    waypoints: list[Point] = Field(min_length=2)
    heading_deg: float | None = None
    params: dict[str, Any] | None = None


class SceneDocument(_Open):
    """A ``camtrack.scene/1`` document."""

    schema_: Literal["camtrack.scene/1"] = Field("camtrack.scene/1", alias="schema")
    name: str = "untitled"
    units: str = "m"
    bounds: list[float] = Field(min_length=4, max_length=4, description="[xmin, ymin, xmax, ymax]")
    obstacles: list[ObstacleDoc] = []
    tour: TourDoc | None = None
    description: str = ""


class GeoJSONDocument(_Open):
    """A GeoJSON FeatureCollection (Polygon / MultiPolygon features; see the spec)."""

    type: Literal["FeatureCollection", "Feature"]
    features: list[dict[str, Any]] = []
    bbox: list[float] | None = None


class SceneUpload(BaseModel):
    """Multipart form: ``file`` (the scene: ROS YAML, MovingAI .map, HouseExpo / camtrack
    JSON, GeoJSON), companion files under any other name (e.g. the ROS map image), and an
    optional ``name``."""

    file: bytes = Field(json_schema_extra={"format": "binary"})
    files: list[bytes] | None = Field(None, json_schema_extra={"items": {"type": "string", "format": "binary"}})
    name: str | None = None


class ScenePublic(BaseModel):
    """A scene's summary."""

    id: str
    name: str
    bounds: list[float]
    obstacle_count: int
    has_tour: bool
    bundled: bool
    units: str
    sha256: str
    source_format: str
    created_at: datetime | None = None


class SceneList(BaseModel):
    items: list[ScenePublic]


# -- plans -------------------------------------------------------------------------
class StartIn(_In):
    phi_deg: float | None = None
    l: float | None = None  # noqa: E741


class PlanCreate(_In):
    """The spec's plan request: exactly one of ``scene_id`` and ``scene``."""

    scene_id: str | None = None
    scene: SceneDocument | None = None
    waypoints: list[Point] | None = None
    weights: WeightsIn | None = None  # type: ignore[valid-type]
    params: ParamsIn | None = None  # type: ignore[valid-type]
    planner: Literal["bfp", "optimal"] | None = None
    start: StartIn | None = None


class ReplanCreate(_In):
    """Replan from ``from_t`` on; ``weights`` / ``params`` merge over the plan's own."""

    from_t: float
    weights: WeightsIn | None = None  # type: ignore[valid-type]
    params: ParamsIn | None = None  # type: ignore[valid-type]
    waypoints: list[Point] | None = Field(None, description="the waypoints still to visit")


class TargetState(BaseModel):
    x: float
    y: float
    theta: float


class CameraState(BaseModel):
    x: float
    y: float
    heading: float
    phi: float
    l: float  # noqa: E741
    view_angle: float


class Sample(BaseModel):
    t: float
    target: TargetState
    camera: CameraState


class SceneRef(BaseModel):
    name: str
    sha256: str


class PlanStatsPublic(_Open):
    planning_ms: float
    guide_ms: float
    tracking_ms: float
    expanded: int
    generated: int
    cost: float
    camera_path_length: float
    max_camera_speed: float


class FailurePublic(BaseModel):
    time_index: int
    t: float
    reasons: dict[str, int]
    message: str


class ReplannedFrom(BaseModel):
    plan_id: str
    from_t: float


class PlanPublic(BaseModel):
    """A ``camtrack.plan/1`` document plus the service's ``id``, ``scene_id``, ``created_at``."""

    model_config = ConfigDict(populate_by_name=True)

    id: str
    scene_id: str | None
    created_at: datetime
    replanned_from: ReplannedFrom | None = None
    schema_: Literal["camtrack.plan/1"] = Field(alias="schema")
    status: Literal["ok", "infeasible", "timeout"]
    planner: str
    scene: SceneRef
    waypoints: list[Point]
    weights: dict[str, float]
    params: dict[str, Any]
    samples: list[Sample]
    stats: PlanStatsPublic
    failure: FailurePublic | None


class PlanSummary(BaseModel):
    id: str
    scene_id: str | None
    created_at: datetime
    status: str
    planner: str
    cost: float
    planning_ms: float
    n_samples: int
    parent_id: str | None


class PlanPage(BaseModel):
    items: list[PlanSummary]
    total: int
    limit: int
    offset: int


# -- misc --------------------------------------------------------------------------
class Health(BaseModel):
    status: Literal["ok"]
    version: str
    database: str
    bundled_scenes: int
    planning_workers: int
    planning_busy: int


class ServiceErrorBody(BaseModel):
    error: Literal["timeout", "busy"]
    message: str


class ServiceError(BaseModel):
    """503 / 504: ``{"detail": {"error": "timeout" | "busy", "message": ...}}``."""

    detail: ServiceErrorBody


class Message(BaseModel):
    detail: str
