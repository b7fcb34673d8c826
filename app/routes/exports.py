"""Downloads of a stored plan: ``GET /api/plans/{id}/export?format=...`` and its scene.

- ``json``: the ``camtrack.plan/1`` document as stored; ``csv``: units in the header,
  degree columns beside radians; ``gltf``: binary glTF 2.0 (``.glb``: the camera and the
  guide as animated nodes, the obstacles as meshes); ``mp4``: the tour through the camera
  (rendered offscreen, one render at a time: 503 with ``Retry-After`` while one runs);
  ``html``: the standalone animated 3D tour. The library's :func:`camtrack.export.export_plan`
  makes them all (``camtrack export`` too).
- ``GET /api/plans/{id}/scene``: the scene document the plan was made on (inline or stored),
  so a page can draw any plan, whatever scene it names.
"""

from __future__ import annotations

import threading
from collections import OrderedDict
from typing import Annotated, Literal

from fastapi import APIRouter, Depends, Query, Response
from starlette.concurrency import run_in_threadpool

from app.deps import get_service
from app.errors import ServiceBusy
from app.routes.plans import PlanId
from app.schemas import Message
from app.service import PlanService
from camtrack.export import FORMATS, export_plan

__all__ = ["router"]

router = APIRouter(prefix="/api/plans", tags=["exports"])

_RENDER = threading.Semaphore(1)
_CACHE: OrderedDict[tuple[str, str, float], tuple[bytes, str, str]] = OrderedDict()
_CACHE_LOCK = threading.Lock()
_CACHE_MAX = 8
_CONTENT = {media.split(";")[0]: {} for media, _ in FORMATS.values()}


def _cached(key: tuple[str, str, float]) -> tuple[bytes, str, str] | None:
    with _CACHE_LOCK:
        hit = _CACHE.get(key)
        if hit is not None:
            _CACHE.move_to_end(key)
        return hit


def _remember(key: tuple[str, str, float], value: tuple[bytes, str, str]) -> None:
    with _CACHE_LOCK:
        _CACHE[key] = value
        while len(_CACHE) > _CACHE_MAX:
            _CACHE.popitem(last=False)


@router.get("/{plan_id}/export", summary="Download a plan: json, csv, gltf (glTF 2.0 binary), mp4 or html",
            responses={200: {"content": _CONTENT}, 404: {"model": Message}, 409: {"model": Message},
                       503: {"model": Message}})
async def export_plan_route(plan_id: PlanId, service: PlanService = Depends(get_service),
                            format: Annotated[Literal["json", "csv", "gltf", "mp4", "html"], Query()] = "json",  # noqa: A002
                            speed: Annotated[float, Query(gt=0, le=64, description="mp4 / html: x real time")] = 4.0
                            ) -> Response:
    row = service.row(plan_id)  # a deleted or expired plan is gone, cached export or not
    if format == "json":
        return Response(row.doc.encode(), media_type="application/json",
                        headers={"Content-Disposition": f'attachment; filename="plan-{plan_id}.json"'})
    key = (plan_id, format, float(speed))
    hit = _cached(key)
    if hit is None:
        stored = service.load(plan_id)
        scene = stored.require_scene()
        heavy = format in ("mp4", "html")
        if heavy and not _RENDER.acquire(blocking=False):
            raise ServiceBusy("another video or tour export is being rendered; try again shortly", 5)
        try:
            out = await run_in_threadpool(export_plan, scene, stored.plan, format, name=f"plan-{plan_id}",
                                          speed=speed)
        finally:
            if heavy:
                _RENDER.release()
        hit = (out.data, out.media_type, out.filename)
        _remember(key, hit)
    data, media, filename = hit
    return Response(data, media_type=media, headers={"Content-Disposition": f'attachment; filename="{filename}"'})


@router.get("/{plan_id}/scene", summary="The scene document a plan was made on",
            responses={404: {"model": Message}, 409: {"model": Message}})
def plan_scene(plan_id: PlanId, service: PlanService = Depends(get_service)) -> dict:
    stored = service.load(plan_id)
    return stored.require_scene().to_dict()
