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
                                SceneDocument, Waypoint, WeightsOverrides, doc_field)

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

    file: bytes = Field(description="The scene file; its name (at most max_name_chars printable characters) "
                                    "picks the format", json_schema_extra={"format": "binary"})
    files: list[bytes] | None = Field(None, description="Companion files under any other field name (a ROS map "
                                                        "image)",
                                      json_schema_extra={"items": {"type": "string", "format": "binary"}})
    name: str | None = Field(None, description="The scene's name, overriding the file's (printable characters)")


class ScenePublic(BaseModel):
    """A scene's summary."""

    id: str = Field(description="The scene's id: a bundled scene's file stem, or an upload's slug and suffix")
    name: str = Field(description="The scene's name")
    bounds: list[float] = doc_field("[xmin, ymin, xmax, ymax] of the workspace.", unit="scene units")
    obstacle_count: int = doc_field("How many obstacles the scene has.", unit="count")
    has_tour: bool = Field(description="Whether the scene has a default tour")
    bundled: bool = Field(description="A bundled scene (read-only) rather than an upload")
    units: str = Field(description="The name of the scene unit (m, cm, unit, ...)")
    sha256: str = Field(description="Hash of the scene's canonical JSON document")
    source_format: str = Field(description="The format it was imported from (camtrack.scene/1, geojson, ros, ...)")
    created_at: datetime | None = Field(None, description="When it was uploaded (UTC); null for bundled scenes")


class SceneList(BaseModel):
    items: list[ScenePublic] = Field(description="Bundled scenes, then uploads newest first")


# -- plans -------------------------------------------------------------------------
def _described(model: type[BaseModel], name: str) -> str | None:
    return model.model_fields[name].description


class PlanCreate(PlanRequestDocument):
    """The plan request (``camtrack.request/1``): exactly one of ``scene_id`` and ``scene``."""

    weights: WeightsIn | None = Field(None, description=_described(PlanRequestDocument, "weights"))
    params: ParamsIn | None = Field(None, description=_described(PlanRequestDocument, "params"))


class ReplanCreate(_In):
    """Replan from ``from_t`` on; ``weights`` / ``params`` merge over the plan's own."""

    from_t: float = doc_field("Time into the tour; rounded to the nearest sample before the plan's end.", unit="s")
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
    """A stored plan without its samples."""

    id: str = Field(description="The plan's id: 12 url-safe characters")
    scene_id: str | None = Field(description="The stored scene's id; null for a plan of an inline scene")
    created_at: datetime = Field(description="When the plan was stored (UTC)")
    status: str = Field(description="ok or infeasible")
    planner: str = Field(description="beam, bfp or optimal")
    cost: float = doc_field("The plan's cost, eq. (1) over its samples.", unit="cost units")
    planning_ms: float = doc_field("The library's planning time.", unit="ms")
    n_samples: int = doc_field("Samples of the plan.", unit="count")
    parent_id: str | None = Field(description="The plan it was replanned from, if any")


class PlanPage(BaseModel):
    """One page of plan summaries, newest first."""

    items: list[PlanSummary] = Field(description="The summaries of this page")
    total: int = doc_field("Plans matching the filter, on every page.", unit="count")
    limit: int = doc_field("The page size asked for.", unit="count")
    offset: int = doc_field("Summaries skipped before this page.", unit="count")


# -- misc --------------------------------------------------------------------------
class Health(BaseModel):
    """The service is up and its database answers."""

    status: Literal["ok"] = Field(description="Always ok (an unhealthy service does not answer 200)")
    version: str = Field(description="camtrack's version")
    database: str = Field(description="ok: the database answered a query")
    bundled_scenes: int = doc_field("Bundled scenes served.", unit="count")
    planning_workers: int = doc_field("Planning workers (max_concurrent_plans).", unit="count")
    planning_busy: int = doc_field("Planning workers at work now.", unit="count")
    planning_queued: int = doc_field("Plans waiting for a worker now.", unit="count")
    queue_limit: int = doc_field("Plans that may wait for a worker (max_queue).", unit="count")


class ServiceErrorBody(BaseModel):
    """What went wrong, for the client's logic (``error``) and for people (``message``)."""

    error: Literal["timeout", "busy"] = Field(description="timeout: the deadline passed; busy: retry later")
    message: str = Field(description="What happened, in plain words")


class ServiceError(BaseModel):
    """503 / 504: ``{"detail": {"error": "timeout" | "busy", "message": ...}}``."""

    detail: ServiceErrorBody = Field(description="The error")


class Message(BaseModel):
    """An error answer: ``{"detail": message}``."""

    detail: str = Field(description="What is wrong, in plain words")
