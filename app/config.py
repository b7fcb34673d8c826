"""Settings from the environment (prefix ``CAMTRACK_``), via pydantic-settings."""

from __future__ import annotations

from pathlib import Path

from pydantic import Field, model_validator
from pydantic_settings import BaseSettings, SettingsConfigDict

__all__ = ["Settings"]


class Settings(BaseSettings):
    """Every setting of the service; each one can be set as ``CAMTRACK_<NAME>``.

    ``database_url`` defaults to ``sqlite:///{data_dir}/camtrack.db``; any SQLAlchemy URL
    (e.g. ``postgresql+psycopg://...``) works unchanged, and on PostgreSQL the instances
    sharing the database share their live events too (``LISTEN`` / ``NOTIFY``).
    ``cors_origins`` takes a JSON list in the environment
    (``CAMTRACK_CORS_ORIGINS='["http://localhost:8080"]'``).

    Limits (each ``CAMTRACK_<NAME>``; defaults): ``max_body_bytes`` 5 MiB (413);
    ``max_scene_vertices`` 200 000 and ``max_scene_obstacles`` 5 000 per scene, counted in
    the raw document / importer output before any geometry work (422); ``max_grid_cells``
    1 048 576 for ``params.grid`` (422); ``max_plan_steps`` 20 000 caps ``params.max_steps``
    (422 when asked for more; the default ``max_steps`` is lowered to it);
    ``max_search_nodes`` 20 000 000 configurations and ``max_search_bytes`` 512 MiB of
    search memory, estimated before any search (422 naming the parameter to change);
    ``max_name_chars`` 200 for scene names, obstacle ids and file names (422);
    ``plan_deadline_s`` 10 s per plan from the moment a worker starts it, checked
    cooperatively by the search, which then stops (504); ``max_concurrent_plans`` 2
    planning workers, with up to ``max_queue`` 64 plans waiting for one for at most
    ``queue_wait_s`` 10 s: past either a plan gets 503 with ``Retry-After`` (at least
    ``retry_after_s``). The service binds ``host`` 127.0.0.1 by default, CORS is closed
    (``cors_origins`` empty) and ``api_key`` (unset) guards every REST write.

    Storage: ``draft_ttl_s`` 600 s for plans sent with ``X-Camtrack-Draft: 1``;
    ``plan_retention_s`` (unset: kept for ever) for the others; ``purge_interval_s`` 30 s
    between purges. Logs: ``log_format`` ``json`` (one JSON object per line) or ``text``.
    """

    model_config = SettingsConfigDict(env_prefix="CAMTRACK_", extra="ignore")

    host: str = "127.0.0.1"
    port: int = Field(8000, ge=0, le=65535)
    data_dir: Path = Path("./data")
    database_url: str | None = None
    plan_deadline_s: float = Field(10.0, gt=0, description="deadline of one plan's search, from its start (s)")
    timeout_grace_s: float = Field(2.0, ge=0, description="extra wait past the deadline before giving up on a worker")
    max_concurrent_plans: int = Field(2, ge=1, description="planning workers (threads)")
    max_queue: int = Field(64, ge=0, description="plans that may wait for a worker (503 beyond)")
    queue_wait_s: float = Field(10.0, ge=0, description="longest wait for a worker (s); 503 when it would pass")
    retry_after_s: int = Field(1, ge=0)
    max_body_bytes: int = Field(5 * 1024 * 1024, ge=1, description="largest request body in bytes (413 beyond)")
    max_scene_vertices: int = Field(200_000, ge=3, description="most polygon vertices (all rings) in one scene (422)")
    max_scene_obstacles: int = Field(5_000, ge=0, description="most obstacles in one scene (422)")
    max_grid_cells: int = Field(1_048_576, ge=4, description="largest params.grid columns x rows (422)")
    max_plan_steps: int = Field(20_000, ge=2, description="cap on params.max_steps, the time steps of a tour (422)")
    max_search_nodes: int = Field(20_000_000, ge=1, description="most (t, phi, l) configurations of a search (422)")
    max_search_bytes: int = Field(512 * 1024 * 1024, ge=1, description="most search memory, estimated (422)")
    max_name_chars: int = Field(200, ge=1, description="longest scene name, obstacle id or file name (422)")
    api_key: str | None = None
    cors_origins: list[str] = []
    viewer_port: int = 8080
    viewer_enabled: bool = Field(True, description="start the viser 3D viewer on viewer_port in the lifespan")
    static_dir: Path = Path(__file__).resolve().parent.parent / "static"
    scene_cache_size: int = Field(64, ge=0, description="parsed and prepared scenes kept (by id and by content)")
    draft_ttl_s: float = Field(600.0, gt=0, description="life of a draft plan (X-Camtrack-Draft: 1), s")
    plan_retention_s: float | None = Field(None, gt=0, description="life of other plans (s); unset keeps them")
    purge_interval_s: float = Field(30.0, gt=0, description="seconds between purges of expired plans")
    switch_interval_s: float = Field(0.001, gt=0, le=0.1, description="the interpreter's thread switch interval "
                                     "(python -m app): short, so requests are answered while plans run")
    log_level: str = "info"
    log_format: str = Field("json", pattern="^(json|text)$", description="json lines or plain text")

    @model_validator(mode="after")
    def _default_database_url(self) -> Settings:
        if self.api_key == "":  # CAMTRACK_API_KEY= (empty, as compose passes an unset variable): no key
            self.api_key = None
        if not self.database_url:
            self.database_url = f"sqlite:///{self.data_dir / 'camtrack.db'}"
        return self

    @property
    def is_sqlite(self) -> bool:
        return str(self.database_url).startswith("sqlite")

    @property
    def is_postgres(self) -> bool:
        return str(self.database_url).startswith("postgres")
