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

__all__ = ["FieldError", "PlanTimeout", "ServiceBusy", "document_error_responses", "install_handlers", "where_to_loc"]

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


_MESSAGE_REF = {"$ref": "#/components/schemas/Message"}
_VALIDATION_REF = {"$ref": "#/components/schemas/HTTPValidationError"}


def document_error_responses(schema: dict[str, Any]) -> dict[str, Any]:
    """Declare in an OpenAPI document the errors every operation can answer.

    422 (validation, FastAPI's shape) wherever there are parameters or a body, 413 where
    there is a body, 401 where the optional API key applies. The handlers above and the
    body limit produce these; FastAPI only declares 422 for bodies it parses itself.
    """
    comps = schema.setdefault("components", {}).setdefault("schemas", {})
    comps.setdefault("Message", {"title": "Message", "type": "object", "required": ["detail"],
                                 "properties": {"detail": {"title": "Detail", "type": "string"}}})
    if "HTTPValidationError" not in comps:
        comps["ValidationError"] = {
            "title": "ValidationError", "type": "object", "required": ["loc", "msg", "type"],
            "properties": {"loc": {"type": "array", "items": {"anyOf": [{"type": "string"}, {"type": "integer"}]}},
                           "msg": {"type": "string"}, "type": {"type": "string"}}}
        comps["HTTPValidationError"] = {"title": "HTTPValidationError", "type": "object", "properties": {
            "detail": {"type": "array", "items": {"$ref": "#/components/schemas/ValidationError"}}}}

    def add(responses: dict, code: str, description: str, ref: dict) -> None:
        responses.setdefault(code, {"description": description, "content": {"application/json": {"schema": ref}}})

    for item in schema.get("paths", {}).values():
        for method, op in item.items():
            if not isinstance(op, dict) or method not in ("get", "post", "put", "patch", "delete"):
                continue
            responses = op.setdefault("responses", {})
            if op.get("parameters") or op.get("requestBody"):
                add(responses, "422", "Validation Error", _VALIDATION_REF)
            if op.get("requestBody"):
                add(responses, "400", "a body that cannot be parsed at all", _MESSAGE_REF)
                add(responses, "413", "request body over max_body_bytes", _MESSAGE_REF)
            if op.get("security"):
                add(responses, "401", "missing or wrong X-API-Key (when the service has an API key)", _MESSAGE_REF)
    return schema
