"""``/api/plans``: plan, get, list, delete, replan mid-tour and export plans."""

from __future__ import annotations

import math
import secrets
from dataclasses import replace as dc_replace
from datetime import datetime
from typing import Annotated, Any, Literal

import numpy as np
import orjson
from fastapi import APIRouter, Depends, HTTPException, Path, Query, Request, Response

from app.catalog import SCENE_ID_PATTERN, SceneCatalog
from app.deps import get_catalog, get_pool, get_store, require_api_key
from app.errors import FieldError, PlanTimeout
from app.events import publish_plan_created
from app.limits import check_inline_scene, limit_params
from app.planning import PlanningPool
from app.schemas import Message, PlanCreate, PlanPage, PlanPublic, ReplanCreate, ServiceError
from app.store import PlanRow, Store, as_utc, utcnow
from camtrack.params import Params, ParamsError, Weights
from camtrack.plan import Plan
from camtrack.replan import replan
from camtrack.request import PlanRequest
from camtrack.scene import Scene

router = APIRouter(prefix="/api/plans", tags=["plans"])

PLAN_ID_PATTERN = r"^[A-Za-z0-9_-]{12}$"
PlanId = Annotated[str, Path(pattern=PLAN_ID_PATTERN, description="12 url-safe characters")]
_JSON = "application/json"
_PLANNING_ERRORS: dict[int | str, dict[str, Any]] = {
    503: {"model": ServiceError, "description": "all planning workers busy (Retry-After)"},
    504: {"model": ServiceError, "description": "the planning deadline passed"},
}


def new_plan_id() -> str:
    return secrets.token_urlsafe(9)


def _iso(dt: datetime) -> str:
    return dt.isoformat(timespec="microseconds") + "Z"


def _response_bytes(head: bytes, plan_doc: bytes) -> bytes:
    """``{head..., plan_doc...}`` without parsing the (large) plan document again."""
    return head[:-1] + b"," + plan_doc[1:]


def _save(store: Store, plan: Plan, *, scene_id: str | None, scene_doc: dict | None,
          parent_id: str | None = None, from_t: float | None = None) -> tuple[str, bytes]:
    doc = plan.to_dict()
    if parent_id is not None:
        doc["replanned_from"] = {"plan_id": parent_id, "from_t": from_t}
    body = orjson.dumps(doc)
    row = PlanRow(id=new_plan_id(), scene_id=scene_id, created_at=utcnow(), status=plan.status,
                  planner=plan.planner, cost=float(plan.stats.cost), planning_ms=float(plan.stats.planning_ms),
                  n_samples=plan.n, parent_id=parent_id, doc=body.decode(),
                  scene_doc=None if scene_doc is None else orjson.dumps(scene_doc).decode())
    store.add_plan(row)
    head = orjson.dumps({"id": row.id, "scene_id": scene_id, "created_at": _iso(row.created_at)})
    return row.id, _response_bytes(head, body)


def _created(saved: tuple[str, bytes]) -> Response:
    plan_id, body = saved
    return Response(body, status_code=201, media_type=_JSON, headers={"Location": f"/api/plans/{plan_id}"})


def _timeout_message(plan: Plan) -> str:
    msg = plan.failure.message if plan.failure is not None else "the planning deadline passed"
    return f"{msg} (deadline {plan.stats.planning_ms:.0f} ms into planning)"


async def _raw_json(request: Request) -> Any:
    return orjson.loads(await request.body())  # FastAPI has already checked it is valid JSON


@router.post("", status_code=201, response_model=PlanPublic, dependencies=[Depends(require_api_key)],
             summary="Plan a tour", responses=_PLANNING_ERRORS,
             description="Takes the spec's plan request. An infeasible tour is also a plan (status "
                         "`infeasible`, with its `failure`). A deadline overrun answers 504 "
                         "`{\"detail\": {\"error\": \"timeout\", ...}}`; a full worker pool 503 + Retry-After.")
async def create_plan(body: PlanCreate, request: Request, store: Store = Depends(get_store),
                      catalog: SceneCatalog = Depends(get_catalog), pool: PlanningPool = Depends(get_pool)) -> Response:
    raw = await _raw_json(request)
    check_inline_scene(raw, request.app.state.settings)
    req = PlanRequest.from_dict(raw, scene_lookup=catalog.get)
    req = dc_replace(req, params=limit_params(req.params, raw.get("params"), request.app.state.settings))
    scene_doc = None if req.scene_id is not None else req.scene.to_dict()

    def work(deadline: float) -> tuple[str, bytes]:
        plan = req.run(deadline=deadline)
        if plan.status == "timeout":
            raise PlanTimeout(_timeout_message(plan))
        return _save(store, plan, scene_id=req.scene_id, scene_doc=scene_doc)

    saved = await pool.run(work)
    publish_plan_created(request, saved, req.scene_id)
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


def _row_or_404(store: Store, plan_id: str) -> PlanRow:
    row = store.get_plan(plan_id)
    if row is None:
        raise HTTPException(404, f"no plan with id {plan_id!r}")
    return row


@router.get("/{plan_id}", response_model=PlanPublic, summary="One plan", responses={404: {"model": Message}})
def get_plan(plan_id: PlanId, store: Store = Depends(get_store)) -> Response:
    row = _row_or_404(store, plan_id)
    head = orjson.dumps({"id": row.id, "scene_id": row.scene_id, "created_at": _iso(row.created_at)})
    return Response(_response_bytes(head, row.doc.encode()), media_type=_JSON)


@router.delete("/{plan_id}", status_code=204, dependencies=[Depends(require_api_key)], summary="Delete a plan",
               responses={404: {"model": Message}})
def delete_plan(plan_id: PlanId, store: Store = Depends(get_store)) -> Response:
    if not store.delete_plan(plan_id):
        raise HTTPException(404, f"no plan with id {plan_id!r}")
    return Response(status_code=204)


@router.get("/{plan_id}/export", summary="Download a plan as camtrack.plan/1 JSON or CSV",
            responses={200: {"content": {"text/csv": {"schema": {"type": "string"}},
                                         _JSON: {"schema": {"$ref": "#/components/schemas/PlanPublic"}}}},
                       404: {"model": Message}})
def export_plan(plan_id: PlanId, store: Store = Depends(get_store),
                format: Annotated[Literal["json", "csv"], Query()] = "json") -> Response:  # noqa: A002
    row = _row_or_404(store, plan_id)
    if format == "csv":
        text = Plan.from_dict(orjson.loads(row.doc)).to_csv()
        return Response(text, media_type="text/csv; charset=utf-8",
                        headers={"Content-Disposition": f'attachment; filename="plan-{plan_id}.csv"'})
    return Response(row.doc.encode(), media_type=_JSON,
                    headers={"Content-Disposition": f'attachment; filename="plan-{plan_id}.json"'})


# -- replanning ----------------------------------------------------------------------
def _plan_scene(row: PlanRow, plan: Plan, catalog: SceneCatalog) -> Scene:
    if row.scene_doc is not None:
        scene = Scene.from_dict(orjson.loads(row.scene_doc))
    else:
        scene = catalog.get(row.scene_id) if row.scene_id else None
        if scene is None:
            raise HTTPException(409, f"the plan's scene {row.scene_id!r} no longer exists: cannot replan")
    if plan.scene_sha256 and scene.sha256 != plan.scene_sha256:
        raise HTTPException(409, f"scene {row.scene_id!r} has changed since the plan was made: cannot replan")
    return scene


def _merged_params(plan: Plan, given: dict | None) -> Params:
    base = plan.params_dict()
    if given:
        derived_dp = plan.params.dp is not None and math.isclose(plan.params.dp, plan.params.l_max * plan.params.dphi)
        if derived_dp and "dp" not in given and ({"l_max", "dphi_deg"} & set(given)):
            base["dp"] = None  # it was derived from l_max * dphi: derive it again
    return Params.from_dict({**base, **(given or {})})


def _merged_weights(plan: Plan, given: dict | None) -> Weights:
    weights = Weights.from_dict({**plan.weights.to_dict(), **(given or {})})
    for name, v in weights.to_dict().items():
        if v < 0:
            raise ParamsError(f"weights.{name}", f"must be >= 0, got {v}")
    return weights


def _waypoints(raw: Any) -> np.ndarray | None:
    if raw is None:
        return None
    if not isinstance(raw, list) or len(raw) < 1:
        raise FieldError(["body", "waypoints"], "give at least 1 waypoint as [[x, y], ...]")
    for i, w in enumerate(raw):
        if (not isinstance(w, list) or len(w) != 2
                or not all(isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v) for v in w)):
            raise FieldError(["body", "waypoints", i], f"expected [x, y] finite numbers, got {w!r}")
    return np.asarray(raw, dtype=float)


@router.post("/{plan_id}/replan", status_code=201, response_model=PlanPublic, dependencies=[Depends(require_api_key)],
             summary="Replan the rest of a tour from from_t", responses={404: {"model": Message},
                                                                          409: {"model": Message}, **_PLANNING_ERRORS},
             description="A new plan whose samples before `from_t` equal the original's exactly; it continues "
                         "from the camera's configuration at `from_t` under the new weights / params (merged "
                         "over the plan's own) and the new waypoints if given.")
async def replan_plan(plan_id: PlanId, body: ReplanCreate, request: Request, store: Store = Depends(get_store),
                      catalog: SceneCatalog = Depends(get_catalog), pool: PlanningPool = Depends(get_pool)) -> Response:
    raw = await _raw_json(request)
    row = _row_or_404(store, plan_id)
    plan = Plan.from_dict(orjson.loads(row.doc))
    scene = _plan_scene(row, plan, catalog)
    weights = _merged_weights(plan, raw.get("weights"))
    params = limit_params(_merged_params(plan, raw.get("params")), raw.get("params"), request.app.state.settings)
    waypoints = _waypoints(raw.get("waypoints"))
    from_t = float(body.from_t)
    scene_doc = None if row.scene_doc is None else orjson.loads(row.scene_doc)

    def work(deadline: float) -> tuple[str, bytes]:
        new = replan(scene, plan, from_t, weights=weights, params=params, waypoints=waypoints, deadline=deadline)
        if new.status == "timeout":
            raise PlanTimeout(_timeout_message(new))
        return _save(store, new, scene_id=row.scene_id, scene_doc=scene_doc, parent_id=row.id, from_t=from_t)

    saved = await pool.run(work)
    publish_plan_created(request, saved, row.scene_id, parent_id=row.id)
    return _created(saved)
