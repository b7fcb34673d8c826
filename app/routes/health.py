"""``GET /api/health``."""

from __future__ import annotations

from importlib import metadata

from fastapi import APIRouter, Depends
from sqlalchemy import text

from app.catalog import SceneCatalog
from app.deps import get_catalog, get_pool, get_store
from app.planning import PlanningPool
from app.schemas import Health
from app.store import Store

router = APIRouter(prefix="/api", tags=["health"])

try:
    VERSION = metadata.version("camtrack")
except metadata.PackageNotFoundError:  # pragma: no cover - running from a bare checkout
    VERSION = "0.0.0"


@router.get("/health", response_model=Health, summary="Liveness and database check")
def health(store: Store = Depends(get_store), catalog: SceneCatalog = Depends(get_catalog),
           pool: PlanningPool = Depends(get_pool)) -> Health:
    with store.engine.connect() as conn:
        conn.execute(text("SELECT 1"))
    return Health(status="ok", version=VERSION, database="ok", bundled_scenes=len(catalog.bundled),
                  planning_workers=pool.max_workers, planning_busy=pool.busy, planning_queued=pool.queued,
                  queue_limit=pool.max_queue)
