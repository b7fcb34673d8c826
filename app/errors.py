"""The service's errors, and the one place they are mapped to HTTP (the exception handlers).

Field errors, 422 ``{"detail": [{"loc": [...], "msg": ..., "type": ...}]}`` (the shape
FastAPI uses for its own validation errors):

- every :class:`camtrack.errors.FieldError` (the library's ``SceneError``, ``ParamsError``,
  ``RequestError``, ``PlanError``, ``ReplanError``, ...) and the service's own
  :class:`ServiceFieldError` / :class:`LimitError`, which derive from it; ``loc`` is
  ``["body", *where_to_loc(where)]`` (``"waypoints[2]"`` -> ``["body", "waypoints", 2]``).

Other service errors, each its own small class:

- :class:`NotFound` (:class:`PlanNotFound`) -> 404 ``{"detail": message}``;
- :class:`Conflict` (:class:`SceneConflict`) -> 409 ``{"detail": message}``;
- :class:`ServiceBusy` -> 503 ``{"detail": {"error": "busy", "message": ...}}`` with
  ``Retry-After``;
- :class:`PlanTimeout` -> 504 ``{"detail": {"error": "timeout", "message": ...}}``;
- :class:`ClientGone` -> 499 (nginx's "client closed request"): the client disconnected
  and its plan was cancelled; nobody reads this answer, it is for the logs.
"""

from __future__ import annotations

import re
from typing import Any

from fastapi import FastAPI, Request
from starlette.responses import JSONResponse

from camtrack.errors import FieldError

__all__ = ["ClientGone", "Conflict", "LimitError", "NotFound", "PlanNotFound", "PlanTimeout", "SceneConflict", "ServiceBusy",
           "ServiceError", "ServiceFieldError", "document_error_responses", "install_handlers", "where_to_loc"]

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


# -- field errors (422) --------------------------------------------------------------------
class ServiceFieldError(FieldError):
    """A field of the request body that the service refuses (the library's errors aside).

    ``where`` is a path into the body as in the library (``"file"``, ``"scene.obstacles"``;
    ``""`` for the body as a whole); ``type`` is the 422 entry's ``type``; ``source`` the
    first element of its ``loc``: ``"body"``, or ``"header"`` / ``"query"`` with ``where``
    the header's or parameter's name.
    """

    def __init__(self, where: str, message: str, type_: str = "value_error", *, source: str = "body") -> None:
        super().__init__(where, message)
        self.type = type_
        self.source = source


class LimitError(ServiceFieldError):
    """A request past one of the service's size limits (``max_grid_cells``, ...)."""


# -- other service errors --------------------------------------------------------------------
class ServiceError(Exception):
    """A service error that names no field; ``message`` says what happened."""

    def __init__(self, message: str) -> None:
        super().__init__(message)
        self.message = message


class NotFound(ServiceError):
    """An unknown id (404)."""


class PlanNotFound(NotFound):
    """No stored plan with this id."""

    def __init__(self, plan_id: str) -> None:
        super().__init__(f"no plan with id {plan_id!r}")
        self.plan_id = plan_id


class Conflict(ServiceError):
    """The request cannot be done in the current state (409)."""


class SceneConflict(Conflict):
    """A stored plan's scene is gone or has changed since the plan was made."""


class PlanTimeout(ServiceError):
    """The planning deadline passed."""


class ServiceBusy(ServiceError):
    """No planning worker within reach; retry after ``retry_after`` seconds.

    ``reason`` is ``"queue_full"`` or ``"queue_wait"`` (see :mod:`app.planning`).
    """

    def __init__(self, message: str, retry_after: int, *, reason: str = "queue_full") -> None:
        super().__init__(message)
        self.retry_after = retry_after
        self.reason = reason


class ClientGone(ServiceError):
    """The client disconnected before its answer; its plan was cancelled."""


# -- the handlers: the only mapping to HTTP -------------------------------------------------
def validation_body(loc: list[str | int], msg: str, type_: str = "value_error") -> dict[str, Any]:
    return {"detail": [{"loc": loc, "msg": msg, "type": type_}]}


def _field_error(request: Request, exc: FieldError) -> JSONResponse:
    source = getattr(exc, "source", "body")
    loc = ["body", *where_to_loc(exc.where)] if source == "body" else [source, exc.where]
    body = validation_body(loc, exc.message, getattr(exc, "type", "value_error"))
    return JSONResponse(body, status_code=422)


def _not_found(request: Request, exc: NotFound) -> JSONResponse:
    return JSONResponse({"detail": exc.message}, status_code=404)


def _conflict(request: Request, exc: Conflict) -> JSONResponse:
    return JSONResponse({"detail": exc.message}, status_code=409)


def _timeout(request: Request, exc: PlanTimeout) -> JSONResponse:
    return JSONResponse({"detail": {"error": "timeout", "message": exc.message}}, status_code=504)


def _busy(request: Request, exc: ServiceBusy) -> JSONResponse:
    return JSONResponse({"detail": {"error": "busy", "message": exc.message}}, status_code=503,
                        headers={"Retry-After": str(exc.retry_after)})


def _gone(request: Request, exc: ClientGone) -> JSONResponse:
    return JSONResponse({"detail": exc.message}, status_code=499)


def install_handlers(app: FastAPI) -> None:
    app.add_exception_handler(FieldError, _field_error)
    app.add_exception_handler(NotFound, _not_found)
    app.add_exception_handler(Conflict, _conflict)
    app.add_exception_handler(PlanTimeout, _timeout)
    app.add_exception_handler(ServiceBusy, _busy)
    app.add_exception_handler(ClientGone, _gone)


_MESSAGE_REF = {"$ref": "#/components/schemas/Message"}
_VALIDATION_REF = {"$ref": "#/components/schemas/HTTPValidationError"}


def document_error_responses(schema: dict[str, Any]) -> dict[str, Any]:
    """Declare in an OpenAPI document the errors every operation can answer.

    422 (validation, FastAPI's shape) wherever there are parameters or a body, 400 and 413
    where there is a body, 401 where the optional API key applies. The handlers above and
    the body limit produce these; FastAPI only declares 422 for bodies it parses itself.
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
