"""The application factory: ``create_app(settings=None)``."""

from __future__ import annotations

import asyncio
from collections.abc import AsyncIterator
from contextlib import asynccontextmanager

from fastapi import FastAPI
from fastapi.middleware.cors import CORSMiddleware
from fastapi.openapi.utils import get_openapi
from fastapi.responses import FileResponse, RedirectResponse, Response
from fastapi.staticfiles import StaticFiles
from pydantic import BaseModel

from app.catalog import SceneCatalog
from app.config import Settings
from app.errors import document_error_responses, install_handlers
from app.limits import BodyLimitMiddleware
from app.events import EventBus, chain_exit_signals
from app.planning import PlanningPool
from app.routes import health, plans, scenes
from app.routes import viewer as viewer_routes
from app.service import PlanService
from app.store import Store
from app.viewer import Viewer
from camtrack.bundled import bundled_scenes
from camtrack.planner import warm_up

__all__ = ["create_app"]

DESCRIPTION = """\
Plan a tour guide's path and a virtual camera's tracking motion (camtrack).

Errors: 422 `{"detail": [{"loc": [...], "msg": ..., "type": ...}]}` naming the field;
404 unknown ids; 413 bodies over `max_body_bytes`; 503 `{"detail": {"error": "busy"}}` with
`Retry-After` when every planning worker is busy; 504 `{"detail": {"error": "timeout"}}` when
planning passes its deadline (`CAMTRACK_PLAN_DEADLINE_S`).
"""


def create_app(settings: Settings | None = None) -> FastAPI:
    """The service: its state on ``app.state`` (``settings``, ``store``, ``pool``, ``catalog``,
    ``events``, ``service``, ``viewer``), the routers, the error handlers and the body limit."""
    settings = settings or Settings()
    store = Store.open(str(settings.database_url))
    pool = PlanningPool(settings.max_concurrent_plans, settings.plan_deadline_s,
                        grace_s=settings.timeout_grace_s, retry_after_s=settings.retry_after_s)
    catalog = SceneCatalog(store, bundled_scenes(), settings.scene_cache_size)
    events = EventBus()
    service = PlanService(settings, store, catalog, pool, events)

    @asynccontextmanager
    async def lifespan(app: FastAPI) -> AsyncIterator[None]:
        # compile (or load from numba's cache: ~0.3 s) the planning kernels before serving,
        # so no request waits on a compilation
        await asyncio.to_thread(warm_up)
        if settings.viewer_enabled:  # the viser 3D viewer, on its own port (app/viewer/)
            app.state.viewer = Viewer(settings, service, events)
            app.state.viewer.start(asyncio.get_running_loop())
            chain_exit_signals(events)
        yield
        events.close()
        if app.state.viewer is not None:
            app.state.viewer.stop()
        pool.shutdown()
        store.close()

    app = FastAPI(title="camtrack", version=health.VERSION, description=DESCRIPTION, lifespan=lifespan)
    app.state.settings = settings
    app.state.store = store
    app.state.pool = pool
    app.state.catalog = catalog
    app.state.events = events
    app.state.service = service
    app.state.viewer = None

    install_handlers(app)
    for router in (health.router, scenes.router, viewer_routes.router, plans.router):
        app.include_router(router)
    _static(app, settings)
    if settings.cors_origins:
        app.add_middleware(CORSMiddleware, allow_origins=settings.cors_origins, allow_methods=["*"],
                           allow_headers=["*"])
    app.add_middleware(BodyLimitMiddleware, max_body_bytes=settings.max_body_bytes)
    _extra_openapi_schemas(app, scenes.EXTRA_SCHEMAS)
    return app


def _static(app: FastAPI, settings: Settings) -> None:
    static_dir = settings.static_dir
    if static_dir.is_dir():
        app.mount("/static", StaticFiles(directory=static_dir), name="static")

    @app.get("/", include_in_schema=False)
    def index() -> Response:
        page = static_dir / "index.html"
        if page.is_file():
            return FileResponse(page)
        return RedirectResponse("/docs")


def _extra_openapi_schemas(app: FastAPI, models: tuple[type[BaseModel], ...]) -> None:
    """Add models only named by ``openapi_extra`` (the scene upload body) to the components."""

    def openapi() -> dict:
        if app.openapi_schema:
            return app.openapi_schema
        schema = get_openapi(title=app.title, version=app.version, description=app.description, routes=app.routes)
        comps = schema.setdefault("components", {}).setdefault("schemas", {})
        for model in models:
            js = model.model_json_schema(ref_template="#/components/schemas/{model}")
            for name, sub in js.pop("$defs", {}).items():
                comps.setdefault(name, sub)
            comps.setdefault(model.__name__, js)
        app.openapi_schema = document_error_responses(schema)
        return schema

    app.openapi = openapi  # type: ignore[method-assign]
