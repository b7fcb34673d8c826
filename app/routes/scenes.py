"""``/api/scenes``: list, get, upload (JSON or multipart) and delete scenes."""

from __future__ import annotations

from dataclasses import replace
from pathlib import PurePosixPath
from typing import Annotated, Any

import orjson
from fastapi import APIRouter, Depends, HTTPException, Path, Query, Request, Response
from starlette.concurrency import run_in_threadpool
from starlette.datastructures import UploadFile
from starlette.formparsers import MultiPartException, MultiPartParser

from app.catalog import SCENE_ID_PATTERN, SceneCatalog, bundled_summary, row_summary
from app.deps import get_catalog, require_api_key
from app.errors import ServiceFieldError
from app.limits import scene_limits
from app.routes.viewer import session_key
from app.text import check_name, check_scene_text
from app.schemas import GeoJSONDocument, Message, SceneDocument, SceneList, ScenePublic, SceneUpload
from camtrack.defaults import scene_defaults
from camtrack.scene import Scene, SceneError, SceneLimits, geojson_to_scene, houseexpo_to_scene, parse_scene_bytes

router = APIRouter(prefix="/api/scenes", tags=["scenes"])

SceneId = Annotated[str, Path(pattern=SCENE_ID_PATTERN, description="bundled: the file stem; uploads: slug-suffix")]
_SCENE_EXT = (".yaml", ".yml", ".json", ".geojson", ".map")
_JSON_TYPES = ("application/json", "application/geo+json")

_UPLOAD_BODY = {
    "requestBody": {
        "required": True,
        "content": {
            "application/json": {"schema": {"anyOf": [{"$ref": "#/components/schemas/SceneDocument"},
                                                      {"$ref": "#/components/schemas/GeoJSONDocument"}]}},
            "application/geo+json": {"schema": {"$ref": "#/components/schemas/GeoJSONDocument"}},
            "multipart/form-data": {"schema": {"$ref": "#/components/schemas/SceneUpload"}},
        },
    }
}
EXTRA_SCHEMAS = (SceneDocument, GeoJSONDocument, SceneUpload)


def _json_format(doc: Any) -> str:
    if isinstance(doc, dict):
        if "schema" in doc or "bounds" in doc:
            return "camtrack.scene/1"
        if doc.get("type") in ("FeatureCollection", "Feature"):
            return "geojson"
        if "verts" in doc:
            return "houseexpo"
    return "unknown"


def _scene_from_json(doc: Any, limits: SceneLimits) -> tuple[Scene, str]:
    fmt = _json_format(doc)
    if fmt == "camtrack.scene/1":
        return Scene.from_dict(doc, limits=limits), fmt
    if fmt == "geojson":
        name = doc.get("name") if isinstance(doc.get("name"), str) else "GeoJSON scene"
        return geojson_to_scene(doc, name=name, limits=limits), fmt
    if fmt == "houseexpo":
        return houseexpo_to_scene(doc, limits=limits), fmt
    raise ServiceFieldError("", "expected a camtrack.scene/1 document ('schema' / 'bounds') or a GeoJSON "
                                "FeatureCollection; upload other formats as multipart/form-data")


def _file_format(filename: str, data: bytes) -> str:
    ext = PurePosixPath(filename).suffix.lower()
    if ext in (".yaml", ".yml"):
        return "ros"
    if ext == ".map":
        return "movingai"
    if ext == ".geojson":
        return "geojson"
    try:
        return _json_format(orjson.loads(data))
    except orjson.JSONDecodeError:
        return "unknown"


class InMemoryMultiPartParser(MultiPartParser):
    """Starlette's multipart parser, but file parts never spill to a temporary file: the
    body limit (``max_body_bytes``) already bounds what is held, and uploads are parsed
    in memory only. At most 16 files and 16 fields per upload."""

    spool_max_size = 1 << 62


async def _read_upload(request: Request) -> tuple[str, bytes, dict[str, bytes], str | None]:
    try:
        form = await InMemoryMultiPartParser(request.headers, request.stream(), max_files=16, max_fields=16,
                                             max_part_size=request.app.state.settings.max_body_bytes).parse()
    except MultiPartException as e:
        raise ServiceFieldError("", f"malformed multipart body: {e.message}", "multipart_invalid") from None
    files: list[tuple[str, str, bytes]] = []
    name = None
    for key, value in form.multi_items():
        if isinstance(value, UploadFile):
            files.append((key, value.filename or key, await value.read()))
        elif key == "name":
            name = value or None
    if not files:
        raise ServiceFieldError("file", "no file uploaded: send the scene as the form field 'file'")
    main = [f for f in files if f[0] == "file"]
    if len(main) != 1:
        main = [f for f in files if PurePosixPath(f[1]).suffix.lower() in _SCENE_EXT]
    if len(main) != 1:
        raise ServiceFieldError("file", "send exactly one scene file as the form field 'file' "
                                        "(companion files such as a ROS map image under any other name)")
    key, filename, data = main[0]
    extra = {fn: d for k, fn, d in files if (k, fn) != (key, filename)}
    max_chars = request.app.state.settings.max_name_chars
    for _k, fn, _d in files:
        check_name(fn, "file", max_chars)
    if name is not None:
        check_name(name, "name", max_chars)
    return filename, data, extra, name


@router.get("", response_model=SceneList, summary="List bundled and uploaded scenes")
def list_scenes(catalog: SceneCatalog = Depends(get_catalog)) -> dict:
    return {"items": catalog.summaries()}


@router.get("/{scene_id}", response_model=SceneDocument, summary="The full camtrack.scene/1 document",
            description="With `defaults=true` the document carries one more top-level member, `defaults`: the "
                        "parameters the scene is planned with when a request gives none (units, ranges and steps "
                        "at `/api/scenes/{id}/defaults`, which the `Link` header names).",
            responses={404: {"model": Message}})
def get_scene(scene_id: SceneId, catalog: SceneCatalog = Depends(get_catalog),
              defaults: Annotated[bool, Query(description="add the scene's effective default params")] = False
              ) -> Response:
    scene = catalog.get(scene_id)
    if scene is None:
        raise HTTPException(404, f"no scene with id {scene_id!r}")
    doc = scene.to_dict()
    if defaults:
        doc["defaults"] = scene_defaults(scene).to_dict()
    return Response(orjson.dumps(doc), media_type="application/json",
                    headers={"Link": f'</api/scenes/{scene_id}/defaults>; rel="describedby"'})


@router.post("", status_code=201, response_model=ScenePublic, openapi_extra=_UPLOAD_BODY,
             dependencies=[Depends(require_api_key)], summary="Upload a scene",
             description="A camtrack.scene/1 or GeoJSON JSON body, or a multipart upload of any format the "
                         "library imports (ROS YAML + image, MovingAI .map, HouseExpo JSON, GeoJSON).",
             responses={413: {"model": Message}, 415: {"model": Message}})
async def create_scene(request: Request, response: Response, catalog: SceneCatalog = Depends(get_catalog)) -> dict:
    ctype = request.headers.get("content-type", "").split(";")[0].strip().lower()
    settings = request.app.state.settings
    limits = scene_limits(settings)
    where = ""
    if ctype == "multipart/form-data":
        filename, data, extra, name = await _read_upload(request)

        def parse() -> tuple[Scene, str]:
            try:
                sc = parse_scene_bytes(filename, data, extra_files=extra, limits=limits)
            except SceneError as e:
                raise ServiceFieldError("file", f"{e.where}: {e.message}" if e.where else e.message) from None
            return sc, _file_format(filename, data)
        where = "file"
    elif ctype in _JSON_TYPES or ctype.endswith("+json"):
        body = await request.body()
        try:
            doc = orjson.loads(body)
        except orjson.JSONDecodeError as e:
            raise ServiceFieldError("", f"invalid JSON: {e}", "json_invalid") from None
        name = None

        def parse() -> tuple[Scene, str]:
            return _scene_from_json(doc, limits)
    else:
        raise HTTPException(415, "send application/json (camtrack.scene/1 or GeoJSON) or multipart/form-data")

    def parse_and_store() -> dict:
        scene, fmt = parse()
        if name:
            scene = replace(scene, name=name)
        check_scene_text(scene, settings.max_name_chars, where)
        return row_summary(catalog.add(scene, fmt))

    out = await run_in_threadpool(parse_and_store)
    response.headers["Location"] = f"/api/scenes/{out['id']}"
    _show_in_sessions_viewer(request, out["id"])
    return out


def _show_in_sessions_viewer(request: Request, scene_id: str) -> None:
    """A page uploads the scene it plans on next: its session's viewer shows that scene (no
    plan) rather than the last plan's. Uploads without a (well-formed) session header, as
    other services send them, change no viewer."""
    viewer = getattr(request.app.state, "viewer", None)
    if viewer is None or not request.headers.get("x-camtrack-session"):
        return
    try:
        key = session_key(request)
    except ServiceFieldError:
        return
    viewer.clear(key, scene_id=scene_id)


@router.delete("/{scene_id}", status_code=204, dependencies=[Depends(require_api_key)],
               summary="Delete an uploaded scene (bundled scenes answer 403)",
               responses={403: {"model": Message}, 404: {"model": Message}})
def delete_scene(scene_id: SceneId, catalog: SceneCatalog = Depends(get_catalog)) -> Response:
    if catalog.is_bundled(scene_id):
        raise HTTPException(403, f"scene {scene_id!r} is bundled and cannot be deleted")
    if not catalog.delete(scene_id):
        raise HTTPException(404, f"no scene with id {scene_id!r}")
    return Response(status_code=204)


__all__ = ["EXTRA_SCHEMAS", "bundled_summary", "router"]
