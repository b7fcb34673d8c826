"""The OpenAPI document, made to tell the truth.

FastAPI's generated document is completed here (:func:`install_openapi`):

- models only named by ``openapi_extra`` (the scene upload's bodies) are added;
- the errors every operation can answer are declared (:func:`app.errors.document_error_responses`);
- the ``X-API-Key`` security is declared only when a key is configured (without one,
  writes are open, and a document saying otherwise would be a lie): on every operation
  that :func:`app.deps.require_api_key` guards, and nowhere else;
- the answers that create a plan (``POST /api/plans``, ``POST /api/plans/{plan_id}/replan``)
  and a scene link to the operations on what they created (OpenAPI links: the id in the
  answer's body is the next request's path parameter), which clients and schemathesis'
  stateful tests follow; a scene's answers (the list, an upload) link to planning it.
"""

from __future__ import annotations

from typing import Any

from fastapi import FastAPI
from fastapi.openapi.utils import get_openapi
from pydantic import BaseModel

from app.errors import document_error_responses

__all__ = ["install_openapi", "link_created", "link_plan_requests"]

_WRITES = ("post", "put", "patch", "delete")
_METHODS = ("get", *_WRITES)
#: operation creating a resource -> (its answer's status, the path parameter its id fills)
_CREATORS = {("/api/plans", "post"): ("201", "plan_id"), ("/api/plans/{plan_id}/replan", "post"): ("201", "plan_id"),
             ("/api/scenes", "post"): ("201", "scene_id")}


def _link_name(op: dict[str, Any]) -> str:
    """``get_plan_api_plans__plan_id__get`` -> ``get_plan`` (FastAPI's ids begin with the function's name)."""
    op_id = op.get("operationId", "")
    return op_id.split("_api_", 1)[0] or op_id


def link_created(schema: dict[str, Any]) -> None:
    """Add links from every creating operation's answer to the operations taking its id."""
    paths = schema.get("paths", {})
    for (path, method), (status, param) in _CREATORS.items():
        resp = paths.get(path, {}).get(method, {}).get("responses", {}).get(status)
        if resp is None:
            continue
        links = resp.setdefault("links", {})
        for target_path, item in paths.items():
            if "{" + param + "}" not in target_path:
                continue
            for target_method, op in item.items():
                if target_method not in _METHODS or "operationId" not in op:
                    continue
                wanted = [p["name"] for p in op.get("parameters", []) if p.get("in") == "path"]
                if wanted != [param]:
                    continue
                links.setdefault(_link_name(op), {
                    "operationId": op["operationId"], "parameters": {param: "$response.body#/id"},
                    "description": f"{target_method.upper()} {target_path} on the id this answer created"})


def link_plan_requests(schema: dict[str, Any]) -> None:
    """Link the answers naming scenes to ``POST /api/plans`` on them (their default tour)."""
    paths = schema.get("paths", {})
    create = paths.get("/api/plans", {}).get("post", {}).get("operationId")
    if create is None:
        return
    for path, method, status, expr in (("/api/scenes", "post", "201", "$response.body#/id"),
                                       ("/api/scenes", "get", "200", "$response.body#/items/0/id")):
        resp = paths.get(path, {}).get(method, {}).get("responses", {}).get(status)
        if resp is not None:
            resp.setdefault("links", {})["create_plan"] = {
                "operationId": create, "requestBody": {"scene_id": expr},
                "description": "POST /api/plans: plan the scene's default tour"}


def _security(schema: dict[str, Any], key_set: bool) -> None:
    """Keep the API-key security only when a key is configured."""
    if key_set:
        return
    for item in schema.get("paths", {}).values():
        for method, op in item.items():
            if isinstance(op, dict) and method in _METHODS:
                op.pop("security", None)
    comps = schema.get("components", {})
    comps.pop("securitySchemes", None)


def install_openapi(app: FastAPI, models: tuple[type[BaseModel], ...], *, api_key_set: bool) -> None:
    """Replace ``app.openapi`` with the completed document (built once, then cached)."""

    def openapi() -> dict:
        if app.openapi_schema:
            return app.openapi_schema
        schema = get_openapi(title=app.title, version=app.version, description=app.description, routes=app.routes)
        comps = schema.setdefault("components", {}).setdefault("schemas", {})
        for model in models:
            js = model.model_json_schema(ref_template="#/components/schemas/{model}")
            for name, sub in js.pop("$defs", {}).items():
                comps.setdefault(name, sub)
            comps.setdefault(model.__name__, js)
        _security(schema, api_key_set)
        document_error_responses(schema)
        link_created(schema)
        link_plan_requests(schema)
        app.openapi_schema = schema
        return schema

    app.openapi = openapi  # type: ignore[method-assign]
