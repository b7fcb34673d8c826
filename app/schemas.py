"""Request and response models, per direction (``*Create`` in, ``*Public`` out).

The public documents themselves (the scene, its GeoJSON form, the plan request's parts and
the plan) are the library's models in :mod:`camtrack.documents`; this module adds what only
the service has: the multipart upload, summaries, the replan body, the service's ids and
timestamps, health and error bodies. ``ParamsIn``, ``WeightsIn``, ``PlanCreate`` and
``PlanPublic`` are thin subclasses so that the OpenAPI components keep their names.

Inputs are validated twice: by these models (the shape) and then by the library on the
raw document (the meaning: bounds, ranges, waypoints in free space), and both answer 422
in FastAPI's shape. Big outputs (plans) are declared here for OpenAPI but returned as
pre-serialised orjson bytes, so the 500-sample lists are never re-validated.
"""

from __future__ import annotations

from datetime import datetime
from typing import Annotated, Literal

from pydantic import BaseModel, ConfigDict, Field

from camtrack.documents import (GeoJSONDocument, ParamsOverrides, PlanDocument, PlanRequestDocument, Sample,
                                SceneDocument, Waypoint, WeightsOverrides)

__all__ = [
    "GeoJSONDocument", "Health", "Message", "ParamsIn", "PlanCreate", "PlanPage", "PlanPublic", "PlanSummary",
    "ReplanCreate", "Sample", "SceneDocument", "SceneList", "ScenePublic", "SceneUpload", "ServiceError",
    "ServiceErrorBody", "WeightsIn",
]


class _In(BaseModel):
    model_config = ConfigDict(extra="forbid", allow_inf_nan=False)


class ParamsIn(ParamsOverrides):  # type: ignore[misc, valid-type]
    """Planning parameters; omitted fields keep the scene tour's override, else their defaults."""


class WeightsIn(WeightsOverrides):  # type: ignore[misc, valid-type]
    """Cost weights; omitted fields keep their defaults."""


# -- scenes ------------------------------------------------------------------------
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
def _described(model: type[BaseModel], name: str) -> str | None:
    return model.model_fields[name].description


class PlanCreate(PlanRequestDocument):
    """The plan request (``camtrack.request/1``): exactly one of ``scene_id`` and ``scene``."""

    weights: WeightsIn | None = Field(None, description=_described(PlanRequestDocument, "weights"))
    params: ParamsIn | None = Field(None, description=_described(PlanRequestDocument, "params"))


class ReplanCreate(_In):
    """Replan from ``from_t`` on; ``weights`` / ``params`` merge over the plan's own."""

    from_t: float = Field(description="Seconds into the tour; rounded to the nearest sample before the plan's end")
    weights: WeightsIn | None = Field(None, description="merged over the plan's own weights")
    params: ParamsIn | None = Field(None, description="merged over the plan's own params; dt cannot change")
    waypoints: Annotated[list[Waypoint], Field(min_length=1)] | None = Field(
        None, description="the waypoints still to visit (default: those the guide has not reached)")


class PlanPublic(PlanDocument):
    """A ``camtrack.plan/1`` document plus the service's ``id``, ``scene_id``, ``created_at``."""

    model_config = ConfigDict(populate_by_name=True)

    id: str = Field(description="The plan's id: 12 url-safe characters")
    scene_id: str | None = Field(description="The stored scene's id; null for a plan of an inline scene")
    created_at: datetime = Field(description="When the plan was stored (UTC)")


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
