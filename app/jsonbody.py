"""Strict JSON bodies: standard JSON only, parsed once, errors naming the field.

JSON has no ``NaN``, ``Infinity`` or ``-Infinity``, and a number such as ``1e400`` is
infinite as a double. Python's ``json`` (which FastAPI uses) accepts all of them, so they
used to reach the library and answer 500. :class:`StrictJSONMiddleware` (pure ASGI, so it
never hides a client's disconnect) reads every JSON body of a write request, parses it
with orjson (standard JSON, finite numbers, integers up to 64 bits), and

- answers 422 ``{"detail": [{"loc": ["body", ...path], "msg": ..., "type": "json_invalid"}]}``
  naming the member at fault for a non-standard constant, an infinite or huge number, or
  nesting deeper than orjson's limit (the path is found by a second, slow parse that only
  runs for such a body);
- leaves other syntax errors to FastAPI, which answers its own 422 ``json_invalid``;
- keeps the parsed document in ``scope["state"]["json_body"]`` (:func:`parsed_body`), so
  the routes do not parse it again.
"""

from __future__ import annotations

import json
import math
from typing import Any

import orjson
from starlette.responses import JSONResponse

__all__ = ["StrictJSONMiddleware", "find_bad_number", "parsed_body"]

_METHODS = {"POST", "PUT", "PATCH"}
_STATE_KEY = "json_body"
_MISSING = object()


class _Bad:
    """What the slow parse puts in place of a value standard JSON does not allow."""

    def __init__(self, message: str) -> None:
        self.message = message


def _parse_constant(name: str) -> _Bad:
    return _Bad(f"{name} is not valid JSON: numbers must be finite")


def _parse_float(text: str) -> float | _Bad:
    v = float(text)
    return v if math.isfinite(v) else _Bad(f"{text} is out of range: numbers must be finite doubles")


def _parse_int(text: str) -> int | float | _Bad:
    digits = text.lstrip("-")
    if len(digits) <= 19:
        return int(text)
    v = float(text) if len(digits) <= 400 else math.inf
    return v if math.isfinite(v) else _Bad(f"integer {text[:24]}... is out of range")


def find_bad_number(text: str | bytes) -> tuple[list[str | int], str] | None:
    """The first non-standard or infinite number of a JSON text: ``(path, message)``.

    ``None`` when the text has none (or is not JSON at all: that is another error).
    ``path`` is a list of member names and array indices, as in a 422's ``loc``.
    """
    try:
        doc = json.loads(text, parse_constant=_parse_constant, parse_float=_parse_float, parse_int=_parse_int)
    except RecursionError:
        return [], "JSON nested too deeply"
    except ValueError:
        return None
    stack: list[tuple[Any, list[str | int]]] = [(doc, [])]
    while stack:
        value, path = stack.pop()
        if isinstance(value, _Bad):
            return path, value.message
        if isinstance(value, dict):
            stack.extend((v, [*path, k]) for k, v in reversed(list(value.items())))
        elif isinstance(value, list):
            stack.extend((v, [*path, i]) for i, v in reversed(list(enumerate(value))))
    return None


def _is_json(headers: list[tuple[bytes, bytes]]) -> bool:
    for key, value in headers:
        if key == b"content-type":
            ctype = value.split(b";", 1)[0].strip().lower()
            return ctype == b"application/json" or (ctype.startswith(b"application/") and ctype.endswith(b"+json"))
    return False


def parsed_body(request: Any) -> Any:
    """The request's JSON document as :class:`StrictJSONMiddleware` parsed it.

    Raises
    ------
    LookupError
        When the middleware parsed nothing for this request (no JSON content type, an
        empty body, or a syntax error that FastAPI answers itself).
    """
    state = request.scope.get("state") or {}
    doc = state.get(_STATE_KEY, _MISSING)
    if doc is _MISSING:
        raise LookupError("no parsed JSON body for this request")
    return doc


class StrictJSONMiddleware:
    """Parse JSON write bodies strictly (see the module docstring)."""

    def __init__(self, app: Any) -> None:
        self.app = app

    async def __call__(self, scope: dict, receive: Any, send: Any) -> None:
        if scope["type"] != "http" or scope.get("method") not in _METHODS or not _is_json(scope.get("headers", [])):
            await self.app(scope, receive, send)
            return
        chunks: list[bytes] = []
        while True:
            msg = await receive()
            if msg["type"] != "http.request":  # the client left before sending its body
                return
            chunks.append(msg.get("body", b""))
            if not msg.get("more_body", False):
                break
        body = b"".join(chunks)
        if body:
            try:
                scope.setdefault("state", {})[_STATE_KEY] = orjson.loads(body)
            except orjson.JSONDecodeError:
                bad = find_bad_number(body)
                if bad is not None:
                    loc, message = bad
                    await JSONResponse({"detail": [{"loc": ["body", *loc], "msg": message, "type": "json_invalid"}]},
                                       status_code=422)(scope, receive, send)
                    return
        replayed = False

        async def replay() -> dict:
            nonlocal replayed
            if not replayed:
                replayed = True
                return {"type": "http.request", "body": body, "more_body": False}
            return await receive()  # after the body: the disconnect, whenever it comes

        await self.app(scope, replay, send)
