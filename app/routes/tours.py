"""``/api/tours``: saved tours (a name, a scene, waypoints, weights, params, planner).

- ``POST /api/tours`` -> 201 with the tour (its ``id``); ``GET /api/tours`` (newest first);
  ``GET`` / ``PUT`` / ``DELETE /api/tours/{id}``; ``GET /api/tours/{id}/request``: the tour
  as a ``camtrack.request/1`` document.
- Writes need ``X-API-Key`` when the service has one (like plans) and publish
  ``tour_saved`` ``{id, name, scene_id, session}`` / ``tour_deleted`` ``{id, session}``.
- Names: printable text, 1 to 120 characters (``app.tours.clean_name``); the scene must
  exist; waypoints, weights and params are checked as a plan request checks them.
"""

from __future__ import annotations

import threading
from typing import Annotated, Literal

from fastapi import APIRouter, Depends, Path, Query, Request, Response
from pydantic import BaseModel, ConfigDict, Field

from app.catalog import SCENE_ID_PATTERN, SceneCatalog
from app.deps import get_catalog, require_api_key
from app.errors import NotFound, ServiceFieldError
from app.schemas import Message, ParamsIn, WeightsIn
from app.tours import NAME_MAX, TOUR_ID_PATTERN, Tour, TourStore, clean_name
from camtrack.defaults import effective_params
from camtrack.params import Weights
from camtrack.planner import DEFAULT_PLANNER, PLANNERS
from camtrack.request import PlanRequest
from camtrack.scene.waypoints import parse_waypoints

__all__ = ["SESSION_HEADER", "router", "session_of"]

router = APIRouter(prefix="/api/tours", tags=["tours"])

#: The page's per-tab session id (see static/api.js).
SESSION_HEADER = "x-camtrack-session"
TourId = Annotated[str, Path(pattern=TOUR_ID_PATTERN, description="12 url-safe characters")]
_LOCK = threading.Lock()


class TourIn(BaseModel):
    model_config = ConfigDict(extra="forbid", allow_inf_nan=False)

    name: str = Field(min_length=1, max_length=NAME_MAX, description="printable text")
    scene_id: str = Field(pattern=SCENE_ID_PATTERN)
    waypoints: list[list[float]] = Field(default_factory=list, max_length=1000, description="[[x, y], ...]")
    weights: WeightsIn | None = None
    params: ParamsIn | None = None
    planner: Literal[PLANNERS] = DEFAULT_PLANNER  # type: ignore[valid-type]


class TourOut(BaseModel):
    id: str
    name: str
    scene_id: str
    created_at: str
    updated_at: str
    waypoints: list[list[float]]
    weights: dict
    params: dict
    planner: str


class TourNotFound(NotFound):
    def __init__(self, tour_id: str) -> None:
        super().__init__(f"no tour with id {tour_id!r}")


def session_of(request: Request) -> str | None:
    """The page's session id (its header), None for API clients."""
    value = request.headers.get(SESSION_HEADER)
    return value[:64] if value else None


def get_tours(request: Request) -> TourStore:
    """The app's :class:`TourStore`, made on first use."""
    with _LOCK:
        tours = getattr(request.app.state, "tours", None)
        if tours is None:
            tours = request.app.state.tours = TourStore(request.app.state.store)
    return tours


def _checked(body: TourIn, request: Request, catalog: SceneCatalog) -> tuple[str, dict]:
    """The tour's clean name and fields; a field error (422) names what is wrong."""
    try:
        name = clean_name(body.name)
    except ValueError as e:
        raise ServiceFieldError("name", str(e)) from None
    scene = catalog.get(body.scene_id)
    if scene is None:
        raise ServiceFieldError("scene_id", f"no scene with id {body.scene_id!r}")
    raw = _fields(body)
    req = {"scene_id": body.scene_id, "weights": raw["weights"], "params": raw["params"], "planner": raw["planner"]}
    if len(raw["waypoints"]) >= 2 or scene.tour is not None:
        if len(raw["waypoints"]) >= 2:
            req["waypoints"] = raw["waypoints"]
        PlanRequest.from_dict(req, scene_lookup=catalog.get)  # the very checks of a plan request
    else:  # a tour in the making on a scene without a default tour
        if raw["waypoints"]:
            parse_waypoints(raw["waypoints"], min_count=1)
        Weights.from_dict(raw["weights"])
        effective_params(scene, raw["params"])
    return name, raw


def _fields(body: TourIn) -> dict:
    """The body's fields as plain JSON values, unset overrides left out."""
    d = body.model_dump(exclude_unset=False)
    d["weights"] = body.weights.model_dump(exclude_unset=True) if body.weights is not None else {}
    d["params"] = body.params.model_dump(exclude_unset=True) if body.params is not None else {}
    return d


def _publish(request: Request, type_: str, **data) -> None:
    events = getattr(request.app.state, "events", None)
    if events is not None:
        events.publish(type_, session=session_of(request), **data)


def _out(tour: Tour) -> dict:
    d = tour.to_dict()
    d["created_at"], d["updated_at"] = d["created_at"].isoformat(), d["updated_at"].isoformat()
    return d


@router.post("", status_code=201, response_model=TourOut, dependencies=[Depends(require_api_key)],
             summary="Save a tour")
def create_tour(body: TourIn, request: Request, response: Response, tours: TourStore = Depends(get_tours),
                catalog: SceneCatalog = Depends(get_catalog)) -> dict:
    name, raw = _checked(body, request, catalog)
    tour = tours.add(name=name, scene_id=body.scene_id, fields=raw)
    response.headers["Location"] = f"/api/tours/{tour.id}"
    _publish(request, "tour_saved", id=tour.id, name=tour.name, scene_id=tour.scene_id)
    return _out(tour)


@router.get("", summary="Saved tours, newest first")
def list_tours(tours: TourStore = Depends(get_tours),
               scene_id: Annotated[str | None, Query(pattern=SCENE_ID_PATTERN)] = None,
               limit: Annotated[int, Query(ge=1, le=500)] = 100,
               offset: Annotated[int, Query(ge=0)] = 0) -> dict:
    items, total = tours.page(scene_id=scene_id, limit=limit, offset=offset)
    return {"items": [_out(t) for t in items], "total": total, "limit": limit, "offset": offset}


@router.get("/{tour_id}", response_model=TourOut, summary="One tour", responses={404: {"model": Message}})
def get_tour(tour_id: TourId, tours: TourStore = Depends(get_tours)) -> dict:
    tour = tours.get(tour_id)
    if tour is None:
        raise TourNotFound(tour_id)
    return _out(tour)


@router.get("/{tour_id}/request", summary="The tour as a plan request (camtrack.request/1)",
            responses={404: {"model": Message}})
def tour_request(tour_id: TourId, tours: TourStore = Depends(get_tours)) -> dict:
    tour = tours.get(tour_id)
    if tour is None:
        raise TourNotFound(tour_id)
    return tour.request()


@router.put("/{tour_id}", response_model=TourOut, dependencies=[Depends(require_api_key)],
            summary="Replace a tour (rename, new waypoints, ...)", responses={404: {"model": Message}})
def put_tour(tour_id: TourId, body: TourIn, request: Request, tours: TourStore = Depends(get_tours),
             catalog: SceneCatalog = Depends(get_catalog)) -> dict:
    name, raw = _checked(body, request, catalog)
    tour = tours.update(tour_id, name=name, scene_id=body.scene_id, fields=raw)
    if tour is None:
        raise TourNotFound(tour_id)
    _publish(request, "tour_saved", id=tour.id, name=tour.name, scene_id=tour.scene_id)
    return _out(tour)


@router.delete("/{tour_id}", status_code=204, dependencies=[Depends(require_api_key)], summary="Delete a tour",
               responses={404: {"model": Message}})
def delete_tour(tour_id: TourId, request: Request, tours: TourStore = Depends(get_tours)) -> Response:
    if not tours.delete(tour_id):
        raise TourNotFound(tour_id)
    _publish(request, "tour_deleted", id=tour_id)
    return Response(status_code=204)
