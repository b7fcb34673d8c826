"""Structured logs: one JSON object per line, with the request id and the plan id.

- :func:`configure_logging` sends every logger (uvicorn's included) to stderr as JSON lines
  ``{"ts", "level", "logger", "msg", "request_id"?, "plan_id"?, ...extra}`` (or plain text).
- :class:`RequestIdMiddleware` (pure ASGI) takes the client's ``X-Request-Id`` when it is a
  short printable token (else makes one), returns it on the answer, keeps it in a context
  variable for every line logged while the request is served (worker threads included:
  the planning pool copies the context), logs one ``request`` line per request (method,
  route, status, duration) and counts it in the metrics.
- :func:`set_plan_id` puts a plan's id on the lines that follow, in that request.
"""

from __future__ import annotations

import contextvars
import json
import logging
import sys
import time
import uuid
from typing import Any

__all__ = ["JsonFormatter", "RequestIdMiddleware", "configure_logging", "plan_id_var", "request_id_var",
           "set_plan_id"]

request_id_var: contextvars.ContextVar[str | None] = contextvars.ContextVar("camtrack_request_id", default=None)
plan_id_var: contextvars.ContextVar[str | None] = contextvars.ContextVar("camtrack_plan_id", default=None)
log = logging.getLogger("camtrack.http")

_STD = set(vars(logging.makeLogRecord({}))) | {"message", "asctime", "taskName", "color_message"}
_ID_OK = frozenset("abcdefghijklmnopqrstuvwxyzABCDEFGHIJKLMNOPQRSTUVWXYZ0123456789-_.:")


def set_plan_id(plan_id: str | None) -> None:
    """Name ``plan_id`` on every log line that follows in this context."""
    plan_id_var.set(plan_id)


class JsonFormatter(logging.Formatter):
    """A log record as one JSON object: time, level, logger, message, ids, extra fields."""

    def format(self, record: logging.LogRecord) -> str:
        out: dict[str, Any] = {"ts": round(record.created, 6), "level": record.levelname.lower(),
                               "logger": record.name, "msg": record.getMessage()}
        rid, pid = request_id_var.get(), plan_id_var.get()
        if rid:
            out["request_id"] = rid
        if pid:
            out["plan_id"] = pid
        for key, value in vars(record).items():
            if key not in _STD and not key.startswith("_") and key not in out:
                out[key] = value
        if record.exc_info:
            out["exc"] = self.formatException(record.exc_info)
        return json.dumps(out, default=str, ensure_ascii=False)


def configure_logging(level: str = "info", fmt: str = "json") -> None:
    """Every logger to stderr, as JSON lines (``fmt="json"``) or text, at ``level``."""
    handler = logging.StreamHandler(sys.stderr)
    handler.setFormatter(JsonFormatter() if fmt == "json" else logging.Formatter(
        "%(asctime)s %(levelname)s %(name)s: %(message)s"))
    root = logging.getLogger()
    root.handlers[:] = [handler]
    root.setLevel(level.upper())
    for name in ("uvicorn", "uvicorn.error", "uvicorn.access"):
        lg = logging.getLogger(name)
        lg.handlers[:] = []
        lg.propagate = True


def _request_id(headers: list[tuple[bytes, bytes]]) -> str:
    for key, value in headers:
        if key == b"x-request-id":
            try:
                text = value.decode("ascii")
            except UnicodeDecodeError:
                break
            if 0 < len(text) <= 128 and set(text) <= _ID_OK:
                return text
            break
    return uuid.uuid4().hex


def _route(scope: dict) -> str:
    route = scope.get("route")
    return getattr(route, "path", None) or "unmatched"


class RequestIdMiddleware:
    """Request ids, one access-log line and the HTTP metrics per request (module docstring).

    Parameters
    ----------
    app : ASGI application
    metrics : app.metrics.Metrics, optional
    """

    def __init__(self, app: Any, metrics: Any = None) -> None:
        self.app = app
        self.metrics = metrics

    async def __call__(self, scope: dict, receive: Any, send: Any) -> None:
        if scope["type"] != "http":
            await self.app(scope, receive, send)
            return
        rid = _request_id(scope.get("headers", []))
        token = request_id_var.set(rid)
        plan_token = plan_id_var.set(None)
        t0 = time.perf_counter()
        status = [500]

        async def send_with_id(msg: dict) -> None:
            if msg["type"] == "http.response.start":
                status[0] = msg["status"]
                msg = {**msg, "headers": [*msg.get("headers", []), (b"x-request-id", rid.encode())]}
            await send(msg)

        try:
            await self.app(scope, receive, send_with_id)
        finally:
            took = time.perf_counter() - t0
            route, method = _route(scope), scope.get("method", "")
            if self.metrics is not None:
                self.metrics.http_requests.labels(method, route, str(status[0])).inc()
                self.metrics.http_seconds.labels(method, route).observe(took)
            if route != "/metrics":
                log.info("%s %s %d %.1f ms", method, scope.get("path", ""), status[0], took * 1e3,
                         extra={"event": "request", "method": method, "route": route, "status": status[0],
                                "duration_ms": round(took * 1e3, 2)})
            plan_id_var.reset(plan_token)
            request_id_var.reset(token)
