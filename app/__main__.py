"""``python -m app``: serve the API with uvicorn on settings.host:settings.port, logging JSON lines."""

from __future__ import annotations

import sys

import uvicorn

from app.config import Settings
from app.logs import configure_logging
from app.main import create_app


def main() -> None:
    settings = Settings()
    configure_logging(settings.log_level, settings.log_format)
    # the planners hold the GIL for much of their work: a shorter switch interval (default 5 ms)
    # lets the event loop answer between their slices (health, the queue, SSE) within milliseconds
    sys.setswitchinterval(settings.switch_interval_s)
    app = create_app(settings)
    base = f"http://{settings.host}:{settings.port}"
    n = len(app.state.catalog.bundled)
    print(f"camtrack API on {base}  ({n} bundled scenes, data in {settings.database_url})", flush=True)
    print(f"  docs:    {base}/docs", flush=True)
    print(f"  openapi: {base}/openapi.json", flush=True)
    print(f"  health:  {base}/api/health", flush=True)
    page = base.replace("127.0.0.1", "localhost")
    print(f"  page:    {page}/  (or {base}/; the 3D viewer on port {settings.viewer_port})", flush=True)
    print(f"  metrics: {base}/metrics", flush=True)
    # logging is configured above (JSON lines); the access log is app.logs.RequestIdMiddleware's
    uvicorn.run(app, host=settings.host, port=settings.port, log_level=settings.log_level, log_config=None,
                access_log=False)


if __name__ == "__main__":
    sys.exit(main())
