"""Request limits: the body size (a pure ASGI middleware answering 413 past
``max_body_bytes``), the size of scenes and plans, and the size of a search, estimated
before it is queued (422 naming the field).

The middleware checks ``Content-Length`` up front and also counts the bytes actually
streamed (a chunked body has no length, and a client may lie about it).
"""

from __future__ import annotations

from dataclasses import replace
from typing import Any

from starlette.exceptions import HTTPException
from starlette.responses import JSONResponse

from app.errors import LimitError
from camtrack.estimate import SearchSize, SizeLimits, check_size, check_speed, estimate
from camtrack.params import Params
from camtrack.scene import Scene, SceneError, SceneLimits, count_points

__all__ = ["BodyLimitMiddleware", "BodyTooLarge", "check_inline_scene", "check_search_size", "limit_params",
           "scene_limits", "size_limits"]


class BodyTooLarge(HTTPException):
    """Raised from ``receive`` once the streamed body passes the limit (413)."""

    def __init__(self, limit: int) -> None:
        super().__init__(413, f"request body exceeds the limit of {limit} bytes")


class BodyLimitMiddleware:
    def __init__(self, app: Any, max_body_bytes: int) -> None:
        self.app = app
        self.max = max_body_bytes

    def _reject(self) -> JSONResponse:
        return JSONResponse({"detail": f"request body exceeds the limit of {self.max} bytes"}, status_code=413)

    async def __call__(self, scope: dict, receive: Any, send: Any) -> None:
        if scope["type"] != "http":
            await self.app(scope, receive, send)
            return
        for key, value in scope.get("headers", ()):
            if key == b"content-length":
                try:
                    n = int(value)
                except ValueError:
                    n = 0  # the server rejects a malformed length; the byte count still applies
                if n > self.max:
                    await self._reject()(scope, receive, send)
                    return
        seen = 0
        started = False

        async def limited_receive() -> dict:
            nonlocal seen
            msg = await receive()
            if msg["type"] == "http.request":
                seen += len(msg.get("body", b""))
                if seen > self.max:
                    raise BodyTooLarge(self.max)
            return msg

        async def tracking_send(msg: dict) -> None:
            nonlocal started
            if msg["type"] == "http.response.start":
                started = True
            await send(msg)

        try:
            await self.app(scope, limited_receive, tracking_send)
        except BodyTooLarge:
            if started:
                raise
            await self._reject()(scope, receive, send)


# -- scene and plan size limits (settings max_scene_*, max_grid_cells, max_plan_steps) -----
def scene_limits(settings: Any) -> SceneLimits:
    """The library's :class:`SceneLimits` from the service settings."""
    return SceneLimits(max_vertices=settings.max_scene_vertices, max_obstacles=settings.max_scene_obstacles)


def check_inline_scene(raw: Any, settings: Any) -> None:
    """A plan request's inline ``scene``: count obstacles and vertices in the raw document
    (before it is parsed); :class:`LimitError` at ``scene.obstacles`` past a limit (422)."""
    if not isinstance(raw, dict) or not isinstance(raw.get("scene"), dict):
        return
    obstacles = raw["scene"].get("obstacles")
    if not isinstance(obstacles, list):
        return
    try:
        lim = scene_limits(settings)
        lim.check(obstacles=len(obstacles))
        lim.check(vertices=count_points(obstacles, lim.max_vertices))
    except SceneError as e:
        raise LimitError("scene.obstacles", e.message) from None


def limit_params(params: Params, given: Any, settings: Any) -> Params:
    """Apply ``max_grid_cells`` and ``max_plan_steps`` to a request's resolved params.

    ``given`` is the request's raw ``params`` object. A grid or ``max_steps`` past its
    limit is a :class:`LimitError` naming the field (422); an unstated ``max_steps`` (one
    not in ``given``) is lowered to the cap.
    """
    gx, gy = params.grid
    if gx * gy > settings.max_grid_cells:
        raise LimitError("params.grid",
                         f"grid {gx} x {gy} = {gx * gy} cells exceeds the limit of {settings.max_grid_cells} cells")
    if params.max_steps > settings.max_plan_steps:
        if isinstance(given, dict) and "max_steps" in given:
            raise LimitError("params.max_steps",
                             f"max_steps {params.max_steps} exceeds the limit of {settings.max_plan_steps} steps")
        params = replace(params, max_steps=settings.max_plan_steps)
    return params


def size_limits(settings: Any) -> SizeLimits:
    """The library's :class:`SizeLimits` from the service settings."""
    return SizeLimits(max_nodes=settings.max_search_nodes, max_memory_bytes=settings.max_search_bytes,
                      max_steps=settings.max_plan_steps)


def check_search_size(scene: Scene, waypoints: Any, params: Params, settings: Any) -> SearchSize:
    """Estimate the search of touring ``waypoints`` (None: the scene's tour) and refuse it
    at once when it passes the limits: the library's :class:`ParamsError` names the
    parameter to change, the estimate and the limit (422); so is a grid and time step that
    cap the camera below the guide's speed. Returns the estimate."""
    if waypoints is None:
        waypoints = scene.tour.waypoints if scene.tour is not None else ()
    size = estimate(scene, waypoints, params)
    check_size(size, params, size_limits(settings))
    check_speed(params, scene.units or "units")
    return size
