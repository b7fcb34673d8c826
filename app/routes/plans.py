"""``/api/plans``: plan, get, list, delete and replan mid-tour (exports: app/routes/exports.py).

Headers of ``POST /api/plans`` and ``POST /api/plans/{id}/replan``:

- ``X-Camtrack-Draft: 1``: a draft, stored for ``draft_ttl_s`` only (the page sends it while
  a user tunes); the same request again without it stores a plan that is kept;
- ``X-Camtrack-Session: <opaque id>``: echoed as ``session`` in the ``plan_created`` event;
- ``X-Camtrack-Client``: the page's tab id, echoed as ``source``.

A client that disconnects while its plan waits or runs cancels it (:func:`until_disconnected`):
the search stops within a few milliseconds, the worker is free, nothing is stored.
"""

from __future__ import annotations

import asyncio
import logging
import threading
import time
from collections.abc import Awaitable
from datetime import datetime
from typing import Annotated, Any, TypeVar

import orjson
from fastapi import APIRouter, Depends, Header, Path, Query, Request, Response

from app.catalog import SCENE_ID_PATTERN
from app.deps import get_service, get_store, require_api_key
from app.errors import ClientGone
from app.events import CLIENT_HEADER
from app.jsonbody import parsed_body
from app.logs import set_plan_id
from app.schemas import Message, PlanCreate, PlanPage, PlanPublic, ReplanCreate, ServiceError
from app.service import PLAN_ID_PATTERN, PlanOptions, PlanService, SavedPlan
from app.store import Store, as_utc
from app.text import check_header_id

__all__ = ["MAX_OFFSET", "PlanId", "plan_json", "router", "until_disconnected"]

log = logging.getLogger(__name__)
T = TypeVar("T")
#: How long a cancelled request waits for its worker to let go before it answers anyway (s).
FREE_WAIT_S = 5.0
#: The largest ``offset`` of ``GET /api/plans`` (a 32-bit signed integer: every database takes it).
MAX_OFFSET = 2**31 - 1

router = APIRouter(prefix="/api/plans", tags=["plans"])

PlanId = Annotated[str, Path(pattern=PLAN_ID_PATTERN, description="12 url-safe characters")]
_JSON = "application/json"
_PLANNING_ERRORS: dict[int | str, dict[str, Any]] = {
    503: {"model": ServiceError, "description": "the planning queue is full, or the wait for a worker would pass "
                                                "queue_wait_s (Retry-After)"},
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


def _options(request: Request, draft: str | None, session: str | None) -> PlanOptions:
    """Who asked (the page's tab id, else ``"api"``), the session, draft or not, and the
    cancellation event that :func:`until_disconnected` sets."""
    source = check_header_id(request.headers.get(CLIENT_HEADER), CLIENT_HEADER) or "api"
    return PlanOptions(source=source, session=check_header_id(session, "x-camtrack-session"),
                       draft=(draft or "").strip() in ("1", "true", "yes"), cancel=threading.Event(),
                       started=threading.Event(), finished=threading.Event())


async def _raw_json(request: Request) -> Any:
    try:
        return parsed_body(request)  # parsed once, strictly, by app.jsonbody
    except LookupError:
        return orjson.loads(await request.body())  # FastAPI has already checked it is valid JSON


async def _disconnected(request: Request) -> float:
    """Wait for the client's disconnect (the body has been read: nothing else can come)."""
    while True:
        msg = await request.receive()
        if msg["type"] == "http.disconnect":
            return time.monotonic()


async def until_disconnected(request: Request, options: PlanOptions, work: Awaitable[T], metrics: Any) -> T:
    """Await ``work``; if the client disconnects first, set ``options.cancel`` (the search
    stops), wait for the worker to let go (``options.finished``; at most ``FREE_WAIT_S``),
    and raise :class:`ClientGone`."""
    task = asyncio.ensure_future(work)
    watch = asyncio.ensure_future(_disconnected(request))
    try:
        await asyncio.wait({task, watch}, return_when=asyncio.FIRST_COMPLETED)
    except asyncio.CancelledError:
        task.cancel()
        raise
    finally:
        if not watch.done():
            watch.cancel()
    if task.done():
        return task.result()
    seen = watch.result()
    options.cancel.set()
    task.cancel()
    try:
        await task
    except BaseException:  # noqa: BLE001 - cancelled, or what the cancelled plan raised
        pass
    end = seen + FREE_WAIT_S
    while options.started.is_set() and not options.finished.is_set() and time.monotonic() < end:
        await asyncio.sleep(0.001)  # the worker is stopping: its search polls the event every few ms
    freed = time.monotonic() - seen
    metrics.cancellations.inc()
    metrics.cancel_seconds.observe(freed)
    log.info("client disconnected: plan cancelled, worker free %.1f ms after the disconnect", freed * 1e3,
             extra={"event": "cancelled", "freed_ms": round(freed * 1e3, 2), "running": options.started.is_set()})
    raise ClientGone("the client disconnected: its plan was cancelled")


_DRAFT = Annotated[str | None, Header(alias="X-Camtrack-Draft", pattern=r"^\s*(0|1|true|false|yes|no)?\s*$",
                                      description="1: a draft, kept for draft_ttl_s (default 600 s) only")]
_SESSION = Annotated[str | None, Header(alias="X-Camtrack-Session", pattern=r"^[!-~]{1,128}$",
                                        description="an opaque id, echoed as session in the plan_created event")]


@router.post("", status_code=201, response_model=PlanPublic, dependencies=[Depends(require_api_key)],
             summary="Plan a tour", responses=_PLANNING_ERRORS,
             description="Takes the spec's plan request. An infeasible tour is also a plan (status "
                         "`infeasible`, with its `failure`). A deadline overrun answers 504 "
                         "`{\"detail\": {\"error\": \"timeout\", ...}}`; a plan waits for a worker (up to "
                         "`queue_wait_s`), 503 + Retry-After only when the queue is full or the wait would pass it. "
                         "Headers: `X-Camtrack-Draft: 1` (a draft, expires after `draft_ttl_s`; post the same "
                         "request without it to keep a plan), `X-Camtrack-Session` (echoed in `plan_created`). "
                         "A client that disconnects cancels its plan.")
async def create_plan(body: PlanCreate, request: Request, service: PlanService = Depends(get_service),
                      draft: _DRAFT = None, session: _SESSION = None) -> Response:
    opts = _options(request, draft, session)
    saved = await until_disconnected(request, opts, service.create(await _raw_json(request), options=opts),
                                     service.metrics)
    set_plan_id(saved.id)
    return _created(saved)


@router.get("", response_model=PlanPage, summary="Plan summaries, newest first")
def list_plans(store: Store = Depends(get_store),
               scene_id: Annotated[str | None, Query(pattern=SCENE_ID_PATTERN,
                                                     description="only the plans of this scene")] = None,
               limit: Annotated[int, Query(ge=1, le=1000, description="page size (count, 1 to 1000)")] = 50,
               offset: Annotated[int, Query(ge=0, le=MAX_OFFSET,
                                            description="summaries to skip (count, 0 to 2^31 - 1)")] = 0) -> dict:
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


@router.post("/{plan_id}/replan", status_code=201, response_model=PlanPublic, dependencies=[Depends(require_api_key)],
             summary="Replan the rest of a tour from from_t", responses={404: {"model": Message},
                                                                          409: {"model": Message}, **_PLANNING_ERRORS},
             description="A new plan whose samples before `from_t` equal the original's exactly; it continues "
                         "from the camera's configuration at `from_t` under the new weights / params (merged "
                         "over the plan's own) and the new waypoints if given.")
async def replan_plan(plan_id: PlanId, body: ReplanCreate, request: Request,
                      service: PlanService = Depends(get_service), draft: _DRAFT = None,
                      session: _SESSION = None) -> Response:
    raw = await _raw_json(request)
    opts = _options(request, draft, session)
    work = service.replan(plan_id, float(body.from_t), weights=raw.get("weights"), params=raw.get("params"),
                          waypoints=raw.get("waypoints"), options=opts)
    saved = await until_disconnected(request, opts, work, service.metrics)
    set_plan_id(saved.id)
    return _created(saved)
