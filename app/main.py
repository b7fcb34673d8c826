"""The application factory: ``create_app(settings=None)``."""

from __future__ import annotations

import asyncio
import gc
from collections.abc import AsyncIterator
from contextlib import asynccontextmanager

from fastapi import FastAPI
from fastapi.middleware.cors import CORSMiddleware
from fastapi.responses import FileResponse, RedirectResponse, Response
from fastapi.staticfiles import StaticFiles
from starlette.concurrency import run_in_threadpool

from app.catalog import SceneCatalog
from app.config import Settings
from app.errors import install_handlers
from app.events import EventBus, chain_exit_signals
from app.jsonbody import StrictJSONMiddleware
from app.lifecycle import Background, warm_routes
from app.limits import BodyLimitMiddleware
from app.logs import RequestIdMiddleware
from app.metrics import Metrics
from app.openapi import install_openapi
from app.planning import PlanningPool
from app.routes import docs as docs_routes
from app.routes import metrics as metrics_routes
from app.routes import exports, health, plans, scene_tools, scenes, tours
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
`Retry-After` when the planning queue is full or the wait for a worker would pass
`CAMTRACK_QUEUE_WAIT_S`; 504 `{"detail": {"error": "timeout"}}` when planning passes its
deadline (`CAMTRACK_PLAN_DEADLINE_S`). Every answer carries `X-Request-Id` (the client's, if
it sent a short printable one). Numbers to watch: `GET /metrics` (Prometheus).
"""


def create_app(settings: Settings | None = None) -> FastAPI:
    """The service: its state on ``app.state`` (``settings``, ``store``, ``pool``, ``catalog``,
    ``events``, ``service``, ``metrics``, ``viewer``), the routers, the error handlers, the
    body limit, strict JSON, request ids and the background work (app/lifecycle.py)."""
    settings = settings or Settings()
    store = Store.open(str(settings.database_url))
    pool = PlanningPool(settings.max_concurrent_plans, settings.plan_deadline_s,
                        grace_s=settings.timeout_grace_s, retry_after_s=settings.retry_after_s,
                        max_queue=settings.max_queue, queue_wait_s=settings.queue_wait_s)
    catalog = SceneCatalog(store, bundled_scenes(), settings.scene_cache_size)
    metrics = Metrics()
    metrics.watch_pool(lambda: pool.queued, lambda: pool.busy, pool.max_workers)
    events = EventBus(on_publish=lambda type_: metrics.events_published.labels(type_).inc())
    service = PlanService(settings, store, catalog, pool, events, metrics)
    background = Background(settings, service, events, metrics)

    @asynccontextmanager
    async def lifespan(app: FastAPI) -> AsyncIterator[None]:
        # load the planning kernels (the ahead-of-time build, or numba's cache: ~0.3 s;
        # compiling them if neither has them) and plan tiny tours before serving, so no
        # request waits on a compilation
        await asyncio.to_thread(warm_up)
        await run_in_threadpool(warm_routes, app)  # also starts anyio's thread pool, as the first request would
        # what exists now lives as long as the service (modules, compiled kernels, the
        # catalogue): out of the cyclic collector's sight, a full collection no longer walks
        # it (a plan's document makes thousands of objects: the collections it triggered
        # cost its store 3 ms on average, 4.3 instead of 7.5); given back at shutdown
        gc.collect()
        gc.freeze()
        await background.start()
        if settings.viewer_enabled:  # the viser 3D viewer, on its own port (app/viewer/)
            app.state.viewer = Viewer(settings, service, events)
            app.state.viewer.start(asyncio.get_running_loop())
            chain_exit_signals(events)
        yield
        gc.unfreeze()
        await background.stop()
        events.close()
        if app.state.viewer is not None:
            app.state.viewer.stop()
        pool.shutdown()
        store.close()

    app = FastAPI(title="camtrack", version=health.VERSION, description=DESCRIPTION, lifespan=lifespan,
                  docs_url=None, redoc_url=None)  # offline docs: app/routes/docs.py
    app.state.settings = settings
    app.state.store = store
    app.state.pool = pool
    app.state.catalog = catalog
    app.state.events = events
    app.state.service = service
    app.state.metrics = metrics
    app.state.background = background
    app.state.viewer = None

    install_handlers(app)
    for router in (health.router, scenes.router, scene_tools.router, viewer_routes.router, plans.router,
                   exports.router, tours.router, metrics_routes.router):
        app.include_router(router)
    docs_routes.install_docs(app, settings.static_dir)
    _static(app, settings)
    app.add_middleware(StrictJSONMiddleware)
    if settings.cors_origins:
        app.add_middleware(CORSMiddleware, allow_origins=settings.cors_origins, allow_methods=["*"],
                           allow_headers=["*"])
    app.add_middleware(BodyLimitMiddleware, max_body_bytes=settings.max_body_bytes)
    app.add_middleware(RequestIdMiddleware, metrics=metrics)
    install_openapi(app, scenes.EXTRA_SCHEMAS, api_key_set=settings.api_key is not None)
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
