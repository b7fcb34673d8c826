"""camtrack's REST API service (FastAPI): scenes, plans, mid-tour replanning, storage."""

from app.main import create_app

__all__ = ["create_app"]
