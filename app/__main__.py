"""``python -m app``: serve the API with uvicorn on settings.host:settings.port."""

from __future__ import annotations

import sys

import uvicorn

from app.config import Settings
from app.main import create_app


def main() -> None:
    settings = Settings()
    app = create_app(settings)
    base = f"http://{settings.host}:{settings.port}"
    n = len(app.state.catalog.bundled)
    print(f"camtrack API on {base}  ({n} bundled scenes, data in {settings.database_url})", flush=True)
    print(f"  docs:    {base}/docs", flush=True)
    print(f"  openapi: {base}/openapi.json", flush=True)
    print(f"  health:  {base}/api/health", flush=True)
    page = base.replace("127.0.0.1", "localhost")
    print(f"  page:    {page}/  (or {base}/; the 3D viewer on port {settings.viewer_port})", flush=True)
    uvicorn.run(app, host=settings.host, port=settings.port, log_level=settings.log_level)


if __name__ == "__main__":
    sys.exit(main())
