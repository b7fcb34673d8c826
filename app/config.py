"""Settings from the environment (prefix ``CAMTRACK_``), via pydantic-settings."""

from __future__ import annotations

from pathlib import Path

from pydantic import Field, model_validator
from pydantic_settings import BaseSettings, SettingsConfigDict

__all__ = ["Settings"]


class Settings(BaseSettings):
    """Every setting of the service; each one can be set as ``CAMTRACK_<NAME>``.

    ``database_url`` defaults to ``sqlite:///{data_dir}/camtrack.db``; any SQLAlchemy URL
    (e.g. ``postgresql+psycopg://...``) works unchanged. ``cors_origins`` takes a JSON
    list in the environment (``CAMTRACK_CORS_ORIGINS='["http://localhost:8080"]'``).
    """

    model_config = SettingsConfigDict(env_prefix="CAMTRACK_", extra="ignore")

    host: str = "127.0.0.1"
    port: int = Field(8000, ge=0, le=65535)
    data_dir: Path = Path("./data")
    database_url: str | None = None
    plan_deadline_s: float = Field(10.0, gt=0)
    timeout_grace_s: float = Field(2.0, ge=0, description="extra wait past the deadline before giving up on a worker")
    max_concurrent_plans: int = Field(2, ge=1)
    retry_after_s: int = Field(1, ge=0)
    max_body_bytes: int = Field(5 * 1024 * 1024, ge=1)
    api_key: str | None = None
    cors_origins: list[str] = []
    viewer_port: int = 8080
    static_dir: Path = Path(__file__).resolve().parent.parent / "static"
    scene_cache_size: int = Field(64, ge=0)
    log_level: str = "info"

    @model_validator(mode="after")
    def _default_database_url(self) -> Settings:
        if not self.database_url:
            self.database_url = f"sqlite:///{self.data_dir / 'camtrack.db'}"
        return self

    @property
    def is_sqlite(self) -> bool:
        return str(self.database_url).startswith("sqlite")
