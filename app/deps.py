"""Dependencies shared by the routers: the app's state (settings, store, catalogue, planning
pool, plan service) and the optional API key.

The getters are ``async`` (FastAPI would otherwise run each in a worker thread, a thread hop
per dependency per request); :func:`require_api_key` is the one API-key check of every REST
write (the viewer's endpoints and tours use it too): keep its name and behaviour.
"""

from __future__ import annotations

import secrets

from fastapi import Depends, HTTPException, Request, Security
from fastapi.security import APIKeyHeader

from app.catalog import SceneCatalog
from app.config import Settings
from app.planning import PlanningPool
from app.service import PlanService
from app.store import Store

__all__ = ["get_catalog", "get_pool", "get_service", "get_settings", "get_store", "require_api_key"]

_api_key_header = APIKeyHeader(name="X-API-Key", auto_error=False,
                               description="Needed by write endpoints when the service has an API key set")


async def get_settings(request: Request) -> Settings:
    return request.app.state.settings


async def get_store(request: Request) -> Store:
    return request.app.state.store


async def get_catalog(request: Request) -> SceneCatalog:
    return request.app.state.catalog


async def get_pool(request: Request) -> PlanningPool:
    return request.app.state.pool


async def get_service(request: Request) -> PlanService:
    return request.app.state.service


def require_api_key(key: str | None = Security(_api_key_header),
                    settings: Settings = Depends(get_settings)) -> None:
    """Write endpoints: when ``settings.api_key`` is set, ``X-API-Key`` must match it."""
    if settings.api_key is None:
        return
    if key is None or not secrets.compare_digest(key.encode(), settings.api_key.encode()):
        raise HTTPException(401, "missing or wrong X-API-Key", headers={"WWW-Authenticate": "X-API-Key"})
