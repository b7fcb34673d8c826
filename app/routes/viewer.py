"""The viewer's HTTP side: its address and state, playback, the event stream, the tour export.

- ``GET /api/viewer``: ``{url, port, enabled, state}``; ``state`` is the viewer's shown plan
  and playback clock ``{plan_id, scene_id, t, t_end, playing, speed, rev}``.
- ``POST /api/viewer/playback`` ``{t?, playing?, speed?}``: change the shared playback.
- ``POST /api/viewer/show`` ``{plan_id}``: show a stored plan in every browser.
- ``GET /api/events``: server-sent events, ``plan_created`` and ``state`` (see app/events.py).
- ``GET /api/plans/{id}/tour.html``: the animated tour as a standalone HTML page.
"""

from __future__ import annotations

import asyncio
import time
from typing import Annotated

import orjson
from fastapi import APIRouter, Depends, HTTPException, Query, Request, Response
from fastapi.responses import FileResponse, StreamingResponse
from pydantic import BaseModel, Field
from starlette.concurrency import run_in_threadpool

from app.deps import get_service
from app.events import CLOSED, EventBus
from app.routes.plans import PlanId
from app.schemas import Message
from app.service import PLAN_ID_PATTERN, PlanService
from app.viewer import Viewer, tour_html

router = APIRouter(tags=["viewer"])

STREAM_MAX_S = 300.0   # streams end after this long; EventSource reconnects on its own
KEEPALIVE_S = 15.0


class Playback(BaseModel):
    t: float | None = Field(None, description="playback time (s)")
    playing: bool | None = None
    speed: float | None = Field(None, gt=0, le=32, description="playback speed (x real time)")


class Show(BaseModel):
    plan_id: str = Field(pattern=PLAN_ID_PATTERN)


def _viewer(request: Request) -> Viewer:
    v = getattr(request.app.state, "viewer", None)
    if v is None:
        raise HTTPException(503, "the viewer is not running")
    return v


def _bus(request: Request) -> EventBus:
    return request.app.state.events


@router.get("/api/viewer", summary="The 3D viewer's address and its state")
def viewer_info(request: Request) -> dict:
    v = getattr(request.app.state, "viewer", None)
    if v is None or v.port is None:
        return {"enabled": False, "url": None, "port": None, "state": None}
    settings = request.app.state.settings
    host = settings.host if settings.host not in ("0.0.0.0", "::", "") else (request.url.hostname or "localhost")
    return {"enabled": True, "url": f"http://{host}:{v.port}/", "port": v.port, "state": v.state()}


@router.post("/api/viewer/playback", summary="Play, pause, scrub or change the speed (all browsers)")
def viewer_playback(body: Playback, request: Request) -> dict:
    return _viewer(request).set_playback(t=body.t, playing=body.playing, speed=body.speed, reason="page")


@router.post("/api/viewer/show", summary="Show a stored plan in the viewer (all browsers)",
             responses={404: {"model": Message, "description": "no such plan"}})
async def viewer_show(body: Show, request: Request) -> dict:
    return await asyncio.wrap_future(_viewer(request).submit_show(body.plan_id))  # unknown: PlanNotFound, 404


def _sse(event: dict) -> bytes:
    data = {k: v for k, v in event.items() if k != "type"}
    return b"event: " + event["type"].encode() + b"\ndata: " + orjson.dumps(data) + b"\n\n"


@router.get("/api/events", summary="Server-sent events: plan_created, state",
            response_class=StreamingResponse, responses={200: {"content": {"text/event-stream": {}}}})
async def events(request: Request) -> StreamingResponse:
    bus = _bus(request)
    q = bus.subscribe()
    v = getattr(request.app.state, "viewer", None)

    async def stream():
        started = time.monotonic()
        try:
            yield b"retry: 500\n\n"
            if v is not None:
                yield _sse({"type": "state", "reason": "hello", **v.state()})
            while time.monotonic() - started < STREAM_MAX_S:
                try:
                    ev = await asyncio.wait_for(q.get(), timeout=KEEPALIVE_S)
                except TimeoutError:
                    if await request.is_disconnected():
                        break
                    yield b": keepalive\n\n"
                    continue
                if ev is CLOSED or ev.get("type") == CLOSED["type"]:
                    break
                yield _sse(ev)
        finally:
            bus.unsubscribe(q)

    return StreamingResponse(stream(), media_type="text/event-stream",
                             headers={"Cache-Control": "no-cache", "X-Accel-Buffering": "no"})


@router.get("/api/plans/{plan_id}/tour.html", summary="The animated tour as a standalone HTML page",
            responses={200: {"content": {"text/html": {}}}, 404: {"description": "no such plan"}})
async def tour_page(plan_id: PlanId, service: PlanService = Depends(get_service),
                    speed: Annotated[float, Query(gt=0, le=64, description="playback speed (x real time)")] = 4.0,
                    download: bool = True) -> Response:
    stored = service.load(plan_id)
    html = await run_in_threadpool(tour_html, stored.require_scene(), stored.plan, speed=speed)
    headers = {"Content-Disposition": f'attachment; filename="tour-{plan_id}.html"'} if download else {}
    return Response(html, media_type="text/html; charset=utf-8", headers=headers)


@router.get("/favicon.ico", include_in_schema=False)
def favicon(request: Request) -> Response:
    path = request.app.state.settings.static_dir / "favicon.svg"
    if not path.is_file():
        raise HTTPException(404, "no favicon")
    return FileResponse(path, media_type="image/svg+xml")
