"""Load a scene from any supported file, on disk or in memory.

Formats, chosen by extension and then by content:

- ``.json``: a ``camtrack.scene/1`` document if it has ``schema`` or ``bounds``; GeoJSON
  if ``type`` is ``FeatureCollection`` (or ``Feature``); a HouseExpo plan if it has
  ``verts``.
- ``.geojson``: GeoJSON (camtrack or WRLD indoor dialect).
- ``.yaml`` / ``.yml``: a ROS map_server map; the YAML names its image.
- ``.map``: a MovingAI grid; ``scen`` (the text of a ``.scen`` file) picks its tour.
- ``.zip``, or a folder on disk holding ``level.geojson``: an IMDF archive; ``level``
  picks the level.
- ``.json`` with a WKT ``boundary`` and ``targets`` / ``cameras``: a USC
  coverage-benchmark scene.
- anything else: sniffed (a JSON object as for ``.json``, ``type octile`` as ``.map``, a
  zip's magic number as ``.zip``).

Text must be UTF-8 (a BOM is accepted). Only JSON and safe YAML parsers are used:
nothing is unpickled or evaluated.
"""

from __future__ import annotations

import json
from pathlib import Path, PurePosixPath, PureWindowsPath
from typing import Any

from camtrack.scene.geojson import geojson_to_scene
from camtrack.scene.houseexpo import houseexpo_to_scene
from camtrack.scene.imdf import imdf_to_scene, read_imdf_archive
from camtrack.scene.model import Scene, SceneError, SceneLimits
from camtrack.scene.movingai import movingai_to_scene
from camtrack.scene.ros import parse_ros_yaml, ros_map_to_scene
from camtrack.scene.usc import is_usc_scene, usc_to_scene

__all__ = ["MAX_FILE_BYTES", "load_scene", "parse_scene_bytes"]

MAX_FILE_BYTES = 256 * 1024 * 1024
_JSON_EXT = (".json",)
_GEOJSON_EXT = (".geojson",)
_YAML_EXT = (".yaml", ".yml")
_MAP_EXT = (".map",)
_ZIP_EXT = (".zip",)
_IMAGE_EXT = (".pgm", ".png", ".bmp", ".gif", ".tif", ".tiff", ".jpg", ".jpeg")


def _basename(name: str) -> str:
    """Last path component, whether the name uses / or \\ separators."""
    return PureWindowsPath(PurePosixPath(name).name).name


def _stem(filename: str) -> str:
    base = _basename(filename)
    return base.rsplit(".", 1)[0] if "." in base else base


def _decode(filename: str, data: bytes) -> str:
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError as e:
        raise SceneError(
            filename, f"not UTF-8 text (invalid byte 0x{data[e.start]:02x} at offset {e.start})"
        ) from None
    return text[1:] if text.startswith("\ufeff") else text


def _parse_json(filename: str, text: str) -> Any:
    try:
        return json.loads(text)
    except json.JSONDecodeError as e:
        raise SceneError(filename, f"invalid JSON at line {e.lineno} column {e.colno}: {e.msg}") from None
    except RecursionError:
        raise SceneError(filename, "invalid JSON: nested too deeply") from None


def _json_to_scene(filename: str, doc: Any, *, geojson_only: bool = False, limits: SceneLimits | None = None) -> Scene:
    name = _stem(filename)
    if not isinstance(doc, dict):
        raise SceneError(filename, f"expected a JSON object, got {type(doc).__name__}")
    if not geojson_only and ("schema" in doc or "bounds" in doc):
        return Scene.from_dict(doc, limits=limits)
    if geojson_only or doc.get("type") in ("FeatureCollection", "Feature"):
        return geojson_to_scene(doc, name=doc.get("name") if isinstance(doc.get("name"), str) else name, limits=limits)
    if "verts" in doc:
        return houseexpo_to_scene(doc, limits=limits)
    if is_usc_scene(doc):
        return usc_to_scene(doc, name=name, limits=limits)
    raise SceneError(
        filename,
        "unknown JSON scene format: expected a camtrack.scene/1 document ('schema' / 'bounds'), "
        "a GeoJSON FeatureCollection, a HouseExpo plan ('verts') or a USC scene ('boundary')",
    )


def parse_scene_bytes(filename: str, data: bytes, *, extra_files: dict[str, bytes] | None = None,
                      limits: SceneLimits | None = None, scen: str | None = None,
                      level: int | str | None = None) -> Scene:
    """Parse an uploaded scene file held in memory.

    Parameters
    ----------
    filename : str
        The upload's name; its extension picks the format (see the module docstring).
    data : bytes
        The file's content.
    extra_files : dict of str to bytes, optional
        Companion files by name, e.g. the image a ROS YAML names (looked up by
        basename).
    limits : SceneLimits, optional
        Caps on obstacles and vertices (default ``DEFAULT_LIMITS``), checked in the raw
        document or the raster before the geometry is built.
    scen : str, optional
        A MovingAI map only: the text of a ``.scen`` file, whose longest problem with
        clearance becomes the tour (:mod:`camtrack.scene.scen`).
    level : int or str, optional
        An IMDF archive only: the level's ordinal or id (default the ground level).

    Returns
    -------
    Scene

    Raises
    ------
    SceneError
        For non-UTF-8 text, invalid JSON or YAML, an unknown format, a missing companion
        file, an option given for another format or any importer error; the location
        names the file.
    """
    if not isinstance(filename, str):
        raise SceneError("filename", "must be a string")
    if not isinstance(data, (bytes, bytearray, memoryview)):
        raise SceneError(filename, f"expected bytes, got {type(data).__name__}")
    data = bytes(data)
    if len(data) > MAX_FILE_BYTES:
        raise SceneError(filename, f"file of {len(data)} bytes exceeds the limit of {MAX_FILE_BYTES} bytes")
    ext = PurePosixPath(_basename(filename)).suffix.lower()
    try:
        return _dispatch(filename, ext, data, extra_files or {}, limits, {"scen": scen, "level": level})
    except SceneError as e:
        if e.where.startswith(filename) or e.where.startswith(_basename(filename)):
            raise
        raise SceneError(f"{_basename(filename)}: {e.where}" if e.where else _basename(filename), e.message) from None


def _dispatch(filename: str, ext: str, data: bytes, extra: dict[str, bytes], limits: SceneLimits | None,
              options: dict[str, object]) -> Scene:
    base = _basename(filename)
    if ext in _IMAGE_EXT:
        raise SceneError(base, "a map image alone is not a scene: upload the ROS map YAML that names it")
    if ext in _ZIP_EXT or (ext not in _JSON_EXT + _GEOJSON_EXT + _YAML_EXT + _MAP_EXT and data[:4] == b"PK\x03\x04"):
        _only(options, "level", base)
        return imdf_to_scene(read_imdf_archive(data, where=base), level=options["level"], where=base,
                             limits=limits)
    text = _decode(base, data)
    head = text.lstrip()
    sniffed_map = ext not in _JSON_EXT + _GEOJSON_EXT + _YAML_EXT and head.startswith("type ") and "\nmap" in text
    if ext in _MAP_EXT or sniffed_map:
        _only(options, "scen", base)
        return movingai_to_scene(text, name=_stem(base), where=base, limits=limits, scen=options["scen"])
    _only(options, None, base)
    if ext in _JSON_EXT or ext in _GEOJSON_EXT:
        return _json_to_scene(base, _parse_json(base, text), geojson_only=ext in _GEOJSON_EXT, limits=limits)
    if ext in _YAML_EXT:
        return _ros_from_memory(base, text, extra, limits)
    # unknown extension: sniff
    if head.startswith("{"):
        return _json_to_scene(base, _parse_json(base, text), limits=limits)
    if head.startswith("image:") or "\nimage:" in text:
        return _ros_from_memory(base, text, extra, limits)
    raise SceneError(
        base,
        "unknown scene format: expected .json (camtrack.scene/1, GeoJSON, HouseExpo, USC), .geojson, "
        ".yaml/.yml (ROS map), .map (MovingAI) or .zip (IMDF)",
    )


def _only(options: dict[str, object], allowed: str | None, base: str) -> None:
    """Refuse an import option given for a format it does not apply to."""
    for key, fmt in (("scen", "MovingAI maps"), ("level", "IMDF archives")):
        if key != allowed and options.get(key) is not None:
            raise SceneError(key, f"applies to {fmt} only, not to {base}")


def _ros_from_memory(base: str, text: str, extra: dict[str, bytes], limits: SceneLimits | None = None) -> Scene:
    meta = parse_ros_yaml(text, where=f"{base} yaml")
    want = _basename(meta["image"])
    by_base = {_basename(k): v for k, v in extra.items()}
    if want not in by_base:
        have = ", ".join(sorted(by_base)) or "none"
        raise SceneError(f"{base} yaml.image", f"image {want!r} not among the uploaded files ({have})")
    return ros_map_to_scene(text, by_base[want], name=_stem(base), where=base, limits=limits)


def load_scene(path: str | Path, *, scen: str | None = None, level: int | str | None = None,
               limits: SceneLimits | None = None) -> Scene:
    """Load a scene file from disk (format by extension, then by content).

    A ROS YAML's image is read relative to the YAML's folder; a folder holding
    ``level.geojson`` is read as an IMDF archive.

    Parameters
    ----------
    path : str or Path
    scen : str, optional
        The text of a MovingAI ``.scen`` file (MovingAI maps only).
    level : int or str, optional
        The IMDF level's ordinal or id (IMDF archives only).
    limits : SceneLimits, optional

    Raises
    ------
    SceneError
        As :func:`parse_scene_bytes`, or when the file cannot be read.
    """
    p = Path(path)
    if p.is_dir():
        if scen is not None:
            raise SceneError("scen", f"applies to MovingAI maps only, not to the folder {p.name}")
        return imdf_to_scene(read_imdf_archive(p, where=p.name), level=level, where=p.name, limits=limits)
    try:
        size = p.stat().st_size
        if size > MAX_FILE_BYTES:
            raise SceneError(str(p), f"file of {size} bytes exceeds the limit of {MAX_FILE_BYTES} bytes")
        data = p.read_bytes()
    except OSError as e:
        raise SceneError(str(p), f"cannot read: {e.strerror or e}") from None
    extra: dict[str, bytes] = {}
    if p.suffix.lower() in _YAML_EXT:
        try:
            meta = parse_ros_yaml(_decode(p.name, data), where=f"{p.name} yaml")
        except SceneError:
            meta = None  # let parse_scene_bytes report it with the file's name
        if meta is not None:
            img = p.parent / meta["image"]
            try:
                extra[_basename(meta["image"])] = img.read_bytes()
            except OSError as e:
                raise SceneError(f"{p.name} yaml.image", f"cannot read image {str(img)!r}: {e.strerror or e}") from None
    return parse_scene_bytes(p.name, data, extra_files=extra, limits=limits, scen=scen, level=level)
