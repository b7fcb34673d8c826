"""``/api/plans``: plan, get, list, delete, replan mid-tour and export plans."""

from __future__ import annotations

from datetime import datetime
from typing import Annotated, Any, Literal

import orjson
from fastapi import APIRouter, Depends, Path, Query, Request, Response

from app.catalog import SCENE_ID_PATTERN
from app.deps import get_service, get_store, require_api_key
from app.events import CLIENT_HEADER
from app.schemas import Message, PlanCreate, PlanPage, PlanPublic, ReplanCreate, ServiceError
from app.service import PLAN_ID_PATTERN, PlanService, SavedPlan
from app.store import Store, as_utc
from camtrack.plan import Plan

__all__ = ["PlanId", "plan_json", "router"]

router = APIRouter(prefix="/api/plans", tags=["plans"])

PlanId = Annotated[str, Path(pattern=PLAN_ID_PATTERN, description="12 url-safe characters")]
_JSON = "application/json"
_PLANNING_ERRORS: dict[int | str, dict[str, Any]] = {
    503: {"model": ServiceError, "description": "all planning workers busy (Retry-After)"},
    504: {"model": ServiceError, "description": "the planning deadline passed"},
}


def _iso(dt: datetime) -> str:
    return dt.isoformat(timespec="microseconds") + "Z"


def plan_json(plan_id: str, scene_id: str | None, created_at: datetime, plan_doc: bytes) -> bytes:
    """``{id, scene_id, created_at, ...plan_doc}`` without parsing the (large) plan document again."""
    head = orjson.dumps({"id": plan_id, "scene_id": scene_id, "created_at": _iso(created_at)})
    return head[:-1] + b"," + plan_doc[1:]


def _created(saved: SavedPlan) -> Response:
    return Response(plan_json(saved.id, saved.scene_id, saved.created_at, saved.doc), status_code=201,
                    media_type=_JSON, headers={"Location": f"/api/plans/{saved.id}"})


def _source(request: Request) -> str:
    """Who asked: the page's tab id (its client header), else ``"api"`` (see app/events.py)."""
    return request.headers.get(CLIENT_HEADER) or "api"


async def _raw_json(request: Request) -> Any:
    return orjson.loads(await request.body())  # FastAPI has already checked it is valid JSON


@router.post("", status_code=201, response_model=PlanPublic, dependencies=[Depends(require_api_key)],
             summary="Plan a tour", responses=_PLANNING_ERRORS,
             description="Takes the spec's plan request. An infeasible tour is also a plan (status "
                         "`infeasible`, with its `failure`). A deadline overrun answers 504 "
                         "`{\"detail\": {\"error\": \"timeout\", ...}}`; a full worker pool 503 + Retry-After.")
async def create_plan(body: PlanCreate, request: Request, service: PlanService = Depends(get_service)) -> Response:
    saved = await service.create(await _raw_json(request), source=_source(request))
    return _created(saved)


@router.get("", response_model=PlanPage, summary="Plan summaries, newest first")
def list_plans(store: Store = Depends(get_store),
               scene_id: Annotated[str | None, Query(pattern=SCENE_ID_PATTERN)] = None,
               limit: Annotated[int, Query(ge=1, le=1000)] = 50,
               offset: Annotated[int, Query(ge=0)] = 0) -> dict:
    rows, total = store.list_plans(scene_id=scene_id, limit=limit, offset=offset)
    items = [{"id": r.id, "scene_id": r.scene_id, "created_at": as_utc(r.created_at), "status": r.status,
              "planner": r.planner, "cost": r.cost, "planning_ms": r.planning_ms, "n_samples": r.n_samples,
              "parent_id": r.parent_id} for r in rows]
    return {"items": items, "total": total, "limit": limit, "offset": offset}


@router.get("/{plan_id}", response_model=PlanPublic, summary="One plan", responses={404: {"model": Message}})
def get_plan(plan_id: PlanId, service: PlanService = Depends(get_service)) -> Response:
    row = service.row(plan_id)
    return Response(plan_json(row.id, row.scene_id, row.created_at, row.doc.encode()), media_type=_JSON)


@router.delete("/{plan_id}", status_code=204, dependencies=[Depends(require_api_key)], summary="Delete a plan",
               responses={404: {"model": Message}})
def delete_plan(plan_id: PlanId, service: PlanService = Depends(get_service)) -> Response:
    service.delete(plan_id)
    return Response(status_code=204)


@router.get("/{plan_id}/export", summary="Download a plan as camtrack.plan/1 JSON or CSV",
            responses={200: {"content": {"text/csv": {"schema": {"type": "string"}},
                                         _JSON: {"schema": {"$ref": "#/components/schemas/PlanPublic"}}}},
                       404: {"model": Message}})
def export_plan(plan_id: PlanId, service: PlanService = Depends(get_service),
                format: Annotated[Literal["json", "csv"], Query()] = "json") -> Response:  # noqa: A002
    row = service.row(plan_id)
    if format == "csv":
        text = Plan.from_dict(orjson.loads(row.doc)).to_csv()
        return Response(text, media_type="text/csv; charset=utf-8",
                        headers={"Content-Disposition": f'attachment; filename="plan-{plan_id}.csv"'})
    return Response(row.doc.encode(), media_type=_JSON,
                    headers={"Content-Disposition": f'attachment; filename="plan-{plan_id}.json"'})


@router.post("/{plan_id}/replan", status_code=201, response_model=PlanPublic, dependencies=[Depends(require_api_key)],
             summary="Replan the rest of a tour from from_t", responses={404: {"model": Message},
                                                                          409: {"model": Message}, **_PLANNING_ERRORS},
             description="A new plan whose samples before `from_t` equal the original's exactly; it continues "
                         "from the camera's configuration at `from_t` under the new weights / params (merged "
                         "over the plan's own) and the new waypoints if given.")
async def replan_plan(plan_id: PlanId, body: ReplanCreate, request: Request,
                      service: PlanService = Depends(get_service)) -> Response:
    raw = await _raw_json(request)
    saved = await service.replan(plan_id, float(body.from_t), weights=raw.get("weights"), params=raw.get("params"),
                                 waypoints=raw.get("waypoints"), source=_source(request))
    return _created(saved)
