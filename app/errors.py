"""Errors at the edge: the library's typed errors and the service's own, mapped to HTTP.

- ``RequestError``, ``SceneError``, ``ParamsError``, ``ReplanError``, ``PlanError`` and
  :class:`FieldError` -> 422 ``{"detail": [{"loc": [...], "msg": ..., "type": ...}]}``,
  the shape FastAPI uses for its own validation errors; ``loc`` is the failing field's
  path (``["body", "waypoints", 2]``).
- :class:`PlanTimeout` -> 504 ``{"detail": {"error": "timeout", "message": ...}}``.
- :class:`ServiceBusy` -> 503 ``{"detail": {"error": "busy", "message": ...}}`` with
  ``Retry-After``.
"""

from __future__ import annotations

import re
from typing import Any

from fastapi import FastAPI, Request
from starlette.responses import JSONResponse

from camtrack.params import ParamsError
from camtrack.plan import PlanError
from camtrack.replan import ReplanError
from camtrack.request import RequestError
from camtrack.scene import SceneError

__all__ = ["FieldError", "PlanTimeout", "ServiceBusy", "install_handlers", "where_to_loc"]

_ID_NOTE = re.compile(r"\s*\(id '(?:[^'\\]|\\.)*'\)|\s*\(id \"(?:[^\"\\]|\\.)*\"\)")
_TOKEN = re.compile(r"\[(\d+)\]|([^.\[\]]+)")


def where_to_loc(where: str) -> list[str | int]:
    """``"obstacles[3] (id 'a').polygon[2]"`` -> ``["obstacles", 3, "polygon", 2]``."""
    where = _ID_NOTE.sub("", where or "").strip()
    out: list[str | int] = []
    for m in _TOKEN.finditer(where):
        if m.group(1) is not None:
            out.append(int(m.group(1)))
        elif m.group(2).strip():
            out.append(m.group(2).strip())
    return out


class FieldError(Exception):
    """A 422 naming one field; ``loc`` is the full path (``["body", "file"]``)."""

    def __init__(self, loc: list[str | int], msg: str, type_: str = "value_error") -> None:
        super().__init__(msg)
        self.loc, self.msg, self.type = loc, msg, type_


class PlanTimeout(Exception):
    """The planning deadline passed."""

    def __init__(self, message: str) -> None:
        super().__init__(message)
        self.message = message


class ServiceBusy(Exception):
    """Every planning worker is busy."""

    def __init__(self, message: str, retry_after: int) -> None:
        super().__init__(message)
        self.message, self.retry_after = message, retry_after


def validation_body(loc: list[str | int], msg: str, type_: str = "value_error") -> dict[str, Any]:
    return {"detail": [{"loc": loc, "msg": msg, "type": type_}]}


def _library_error(request: Request, exc: Exception) -> JSONResponse:
    where, message = getattr(exc, "where", ""), getattr(exc, "message", str(exc))
    return JSONResponse(validation_body(["body", *where_to_loc(where)], message), status_code=422)


def _field_error(request: Request, exc: FieldError) -> JSONResponse:
    return JSONResponse(validation_body(exc.loc, exc.msg, exc.type), status_code=422)


def _timeout(request: Request, exc: PlanTimeout) -> JSONResponse:
    return JSONResponse({"detail": {"error": "timeout", "message": exc.message}}, status_code=504)


def _busy(request: Request, exc: ServiceBusy) -> JSONResponse:
    return JSONResponse({"detail": {"error": "busy", "message": exc.message}}, status_code=503,
                        headers={"Retry-After": str(exc.retry_after)})


def install_handlers(app: FastAPI) -> None:
    for cls in (RequestError, SceneError, ParamsError, ReplanError, PlanError):
        app.add_exception_handler(cls, _library_error)
    app.add_exception_handler(FieldError, _field_error)
    app.add_exception_handler(PlanTimeout, _timeout)
    app.add_exception_handler(ServiceBusy, _busy)
