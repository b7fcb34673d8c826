"""The viewer's HTTP side: its address and per-session state, playback, following, tokens,
the event stream, the tour export.

Every call names the page's session with the ``X-Camtrack-Session`` header (or a
``session`` query parameter); none means the ``latest`` channel (the viewer opened on its
own). Writes need ``X-API-Key`` when the service has one.

- ``GET /api/viewer``: ``{url, port, enabled, auth_required, state}``; ``state`` is the
  session's ``{session, plan_id, scene_id, t, t_end, playing, speed, rev, watch, clients}``.
- ``POST /api/viewer/token``: ``{token, expires_in, query}``: what a browser puts in the
  viewer's websocket URL (needed when the service has an API key).
- ``POST /api/viewer/playback`` ``{t?, playing?, speed?}``: the session's playback.
- ``POST /api/viewer/show`` ``{plan_id}``: show a stored plan in the session's viewer.
- ``POST /api/viewer/clear``: show no plan (the page's inputs have none).
- ``POST /api/viewer/follow`` ``{target}``: watch ``"api"``, ``"latest"`` or another
  session (by the ``id`` of ``GET /api/viewer/sessions``); null stops.
- ``GET /api/viewer/sessions``: what one can follow.
- ``GET /api/events``: server-sent events: ``plan_created``, ``tour_saved``,
  ``tour_deleted`` and the session's own ``state``.
- ``GET /api/plans/{id}/tour.html``: the animated tour as a standalone HTML page.
"""

from __future__ import annotations

import asyncio
import re
import time
from typing import Annotated
from urllib.parse import urlencode

import orjson
from fastapi import APIRouter, Depends, HTTPException, Query, Request, Response
from fastapi.responses import FileResponse, StreamingResponse
from pydantic import BaseModel, Field
from starlette.concurrency import run_in_threadpool

from app.deps import get_service, require_api_key
from app.errors import ServiceFieldError
from app.events import CLOSED, EventBus
from app.routes.plans import PlanId
from app.schemas import Message
from app.service import PLAN_ID_PATTERN, PlanService
from app.viewer import Viewer, tour_html
from app.viewer.channels import LATEST

router = APIRouter(tags=["viewer"])

STREAM_MAX_S = 300.0   # streams end after this long; EventSource reconnects on its own
KEEPALIVE_S = 15.0
SESSION_PATTERN = r"^[!-~]{1,128}$"
_WRITE = [Depends(require_api_key)]


class Playback(BaseModel):
    t: float | None = Field(None, description="playback time (s)")
    playing: bool | None = None
    speed: float | None = Field(None, gt=0, le=32, description="playback speed (x real time)")


class Show(BaseModel):
    plan_id: str = Field(pattern=PLAN_ID_PATTERN)


class Follow(BaseModel):
    target: str | None = Field(None, max_length=64, description='"api", "latest", a session\'s watch id, or null')


def session_key(request: Request, session: str | None = None) -> str:
    """The request's session (header, else query), else ``latest``; 422 for a malformed one."""
    value = request.headers.get("x-camtrack-session") or session
    if not value:
        return LATEST
    if not re.match(SESSION_PATTERN, value) or value in ("api",):
        raise ServiceFieldError("x-camtrack-session", "must be 1 to 128 printable ASCII characters (and not 'api')",
                                source="header")
    return value


def _viewer(request: Request) -> Viewer:
    v = getattr(request.app.state, "viewer", None)
    if v is None:
        raise HTTPException(503, "the viewer is not running")
    return v


def _bus(request: Request) -> EventBus:
    return request.app.state.events


@router.get("/api/viewer", summary="The 3D viewer's address and the session's state")
def viewer_info(request: Request, session: Annotated[str | None, Query(max_length=128)] = None) -> dict:
    v = getattr(request.app.state, "viewer", None)
    if v is None or v.port is None:
        return {"enabled": False, "url": None, "port": None, "state": None, "auth_required": False}
    settings = request.app.state.settings
    host = settings.host if settings.host not in ("0.0.0.0", "::", "") else (request.url.hostname or "localhost")
    return {"enabled": True, "url": f"http://{host}:{v.port}/", "port": v.port, "auth_required": v.auth_required,
            "state": v.state(session_key(request, session))}


@router.post("/api/viewer/token", dependencies=_WRITE, summary="A short-lived token for the viewer's websocket")
def viewer_token(request: Request) -> dict:
    v = _viewer(request)
    key = session_key(request)
    token = v.tokens.issue(key)
    query = urlencode({"session": key, "token": token, "embed": 1})
    return {"token": token, "expires_in": v.tokens.ttl_s, "query": query,
            "watch_id": None if key == LATEST else v.tokens.watch_id(key)}


@router.post("/api/viewer/playback", dependencies=_WRITE, summary="Play, pause, scrub or change the speed")
def viewer_playback(body: Playback, request: Request) -> dict:
    return _viewer(request).set_playback(session_key(request), t=body.t, playing=body.playing, speed=body.speed,
                                         reason="page")


@router.post("/api/viewer/show", dependencies=_WRITE, summary="Show a stored plan in the session's viewer",
             responses={404: {"model": Message, "description": "no such plan"}})
async def viewer_show(body: Show, request: Request) -> dict:
    v = _viewer(request)
    return await asyncio.wrap_future(v.submit_show(body.plan_id, session_key(request)))  # unknown: 404


@router.post("/api/viewer/clear", dependencies=_WRITE, summary="Show no plan in the session's viewer")
async def viewer_clear(request: Request) -> dict:
    v = _viewer(request)
    key = session_key(request)
    await asyncio.wrap_future(v.clear(key))
    return v.state(key)


@router.post("/api/viewer/follow", dependencies=_WRITE, summary="Watch another session or the API's plans",
             responses={404: {"model": Message}})
def viewer_follow(body: Follow, request: Request) -> dict:
    key = session_key(request)
    if key == LATEST:
        raise ServiceFieldError("x-camtrack-session", "following needs a session (X-Camtrack-Session)",
                                source="header")
    return _viewer(request).follow(key, body.target)


@router.get("/api/viewer/sessions", summary="What a page can follow")
def viewer_sessions(request: Request) -> dict:
    v = getattr(request.app.state, "viewer", None)
    if v is None:
        return {"items": []}
    key = session_key(request)
    return {"items": v.sessions(key)}


def _sse(event: dict) -> bytes:
    data = {k: v for k, v in event.items() if k != "type"}
    return b"event: " + event["type"].encode() + b"\ndata: " + orjson.dumps(data) + b"\n\n"


@router.get("/api/events", summary="Server-sent events: plan_created, tour_saved, tour_deleted, state",
            response_class=StreamingResponse, responses={200: {"content": {"text/event-stream": {}}}})
async def events(request: Request, session: Annotated[str | None, Query(max_length=128)] = None
                 ) -> StreamingResponse:
    bus = _bus(request)
    key = session_key(request, session)
    q = bus.subscribe()
    v = getattr(request.app.state, "viewer", None)

    async def stream():
        started = time.monotonic()
        try:
            yield b"retry: 500\n\n"
            if v is not None:
                yield _sse({"type": "state", "reason": "hello", **v.state(key)})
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
                if ev.get("type") == "state" and ev.get("session", LATEST) != key:
                    continue  # another session's playback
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
