"""ROS ``map_server`` occupancy maps: a YAML file plus a PGM (P5 or P2) or PNG image.

The YAML gives ``image``, ``resolution`` (m per pixel), ``origin`` ``[x, y, yaw]`` (the
pose of the lower-left pixel's outer corner), ``negate``, ``occupied_thresh``,
``free_thresh`` and ``mode``. Per pixel value ``v`` (0..255; the mean of the colour
channels for a colour image) the occupancy is ``p = (255 - v) / 255``, or ``v / 255``
when ``negate`` is 1. ``p > occupied_thresh`` is occupied, ``p < free_thresh`` is free
and anything between is unknown (pixel 205 in maps saved by ``map_saver``).

Occupied pixels become obstacles ``blocks="both"`` (ids ``occ-k``). Unknown pixels become
obstacles too (``blocks="both"``, kind ``"unknown"``, ids ``unknown-k``): nobody can plan
through unmapped space. ``mode: scale`` is treated like ``trinary`` (its intermediate
values, and pixels with alpha < 255, are unknown); ``mode: raw`` reads ``v`` as an
occupancy percentage 0..100 (above 100, e.g. 255, is unknown). Image row 0 is the top.
A non-zero yaw is refused.
"""

from __future__ import annotations

import io
import math
import warnings
from pathlib import Path
from typing import Any

import numpy as np

from camtrack.scene.model import DEFAULT_LIMITS, Scene, SceneError, SceneLimits
from camtrack.scene.raster import occupancy_to_obstacles, raster_bounds

__all__ = ["MAX_PIXELS", "classify", "load_ros_map", "parse_ros_yaml", "read_pgm", "ros_map_to_scene"]

MAX_PIXELS = 64 * 1024 * 1024
_MODES = ("trinary", "scale", "raw")


# ---------------------------------------------------------------------- images
def read_pgm(data: bytes, *, where: str = "image") -> np.ndarray:
    """Decode a binary (P5) or ASCII (P2) PGM.

    Parameters
    ----------
    data : bytes
        The whole file.

    Returns
    -------
    ndarray of uint8, shape (H, W)
        Grey levels rescaled to 0..255 when the file's maxval is not 255.

    Raises
    ------
    SceneError
        For a wrong magic number, a bad header, more than :data:`MAX_PIXELS` pixels or
        truncated / malformed pixel data.
    """
    if not isinstance(data, (bytes, bytearray, memoryview)):
        raise SceneError(where, f"expected bytes, got {type(data).__name__}")
    data = bytes(data)
    magic = data[:2]
    if magic not in (b"P5", b"P2"):
        raise SceneError(where, f"not a PGM image: magic {magic!r}, expected b'P5' or b'P2'")
    # Header: magic, width, height, maxval as whitespace-separated tokens, '#' comments.
    tokens: list[bytes] = []
    pos = 2
    n = len(data)
    while len(tokens) < 3:
        while pos < n and data[pos : pos + 1].isspace():
            pos += 1
        if pos < n and data[pos : pos + 1] == b"#":
            while pos < n and data[pos : pos + 1] not in (b"\n", b"\r"):
                pos += 1
            continue
        start = pos
        while pos < n and not data[pos : pos + 1].isspace() and data[pos : pos + 1] != b"#":
            pos += 1
        if start == pos:
            raise SceneError(f"{where} header", "truncated PGM header: expected width, height and maxval")
        tokens.append(data[start:pos])
    try:
        w, h, maxval = (int(t) for t in tokens)
    except ValueError:
        raise SceneError(f"{where} header", f"width, height and maxval must be integers, got {tokens!r}") from None
    if w <= 0 or h <= 0:
        raise SceneError(f"{where} header", f"empty image {w} x {h}")
    if w * h > MAX_PIXELS:
        raise SceneError(
            f"{where} header", f"image of {w} x {h} = {w * h} pixels exceeds the limit of {MAX_PIXELS} pixels"
        )
    if not 0 < maxval < 65536:
        raise SceneError(f"{where} header", f"maxval {maxval} out of range 1..65535")
    if magic == b"P5":
        if pos >= n or not data[pos : pos + 1].isspace():
            raise SceneError(f"{where} header", "truncated PGM: no pixel data after the header")
        pos += 1  # exactly one whitespace byte separates the header from the raster
        bpp = 1 if maxval < 256 else 2
        need = w * h * bpp
        if n - pos < need:
            raise SceneError(
                where, f"truncated PGM data: header says {w} x {h} pixels ({need} bytes), found {n - pos} bytes"
            )
        dtype = np.uint8 if bpp == 1 else np.dtype(">u2")
        raw = np.frombuffer(data, dtype=dtype, count=w * h, offset=pos).reshape(h, w)
    else:
        try:
            vals = np.array(data[pos:].split(), dtype=np.int64)
        except ValueError:
            raise SceneError(where, "malformed P2 pixel data: expected decimal integers") from None
        if len(vals) < w * h:
            raise SceneError(
                where, f"truncated PGM data: header says {w} x {h} = {w * h} pixels, found {len(vals)} values"
            )
        raw = vals[: w * h].reshape(h, w)
        if raw.min() < 0 or raw.max() > maxval:
            raise SceneError(where, f"P2 pixel values must lie in 0..{maxval}")
    if maxval == 255:
        return raw.astype(np.uint8)
    return np.rint(raw.astype(np.float64) * (255.0 / maxval)).astype(np.uint8)


def _read_image(data: bytes, *, where: str) -> tuple[np.ndarray, np.ndarray | None]:
    """Decode a map image: ``(grey (H, W) 0..255, alpha (H, W) uint8 or None)``; grey is
    uint8 for 8-bit grey images (PGM, mode L), float otherwise (colour means, 16 bits)."""
    if data[:2] in (b"P5", b"P2"):
        return read_pgm(data, where=where), None
    from PIL import Image, UnidentifiedImageError  # Pillow only for maps that need it (a plan does not)

    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", Image.DecompressionBombWarning)
            img = Image.open(io.BytesIO(data))
    except Image.DecompressionBombError as e:
        raise SceneError(where, f"image too large: {e} (limit {MAX_PIXELS} pixels)") from None
    except UnidentifiedImageError:
        raise SceneError(where, "not a PGM, PNG or other image format Pillow can read") from None
    except Exception as e:  # noqa: BLE001 - Pillow raises many types on broken headers
        raise SceneError(where, f"cannot read image: {e}") from None
    w, h = img.size
    if w * h > MAX_PIXELS:
        raise SceneError(where, f"image of {w} x {h} = {w * h} pixels exceeds the limit of {MAX_PIXELS} pixels")
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", Image.DecompressionBombWarning)
            img.load()
    except Exception as e:  # noqa: BLE001
        raise SceneError(where, f"truncated or corrupt image data: {e}") from None
    alpha = None
    if img.mode in ("RGBA", "LA", "PA") or (img.mode == "P" and "transparency" in img.info):
        img = img.convert("RGBA")
        arr = np.asarray(img)
        alpha = arr[:, :, 3].copy()
        grey = arr[:, :, :3].astype(np.float64).mean(axis=2)
    elif img.mode in ("I;16", "I;16B", "I;16L", "I"):
        arr = np.asarray(img).astype(np.float64)
        top = 65535.0 if img.mode.startswith("I;16") else max(float(arr.max()), 1.0)
        grey = arr * (255.0 / top)
    elif img.mode in ("L", "1"):
        grey = np.asarray(img.convert("L"))
    else:
        grey = np.asarray(img.convert("RGB")).astype(np.float64).mean(axis=2)
    return grey, alpha


# ---------------------------------------------------------------------- YAML
def _number(meta: dict[str, Any], key: str, where: str, default: float | None = None) -> float:
    if key not in meta:
        if default is None:
            raise SceneError(f"{where}.{key}", "missing")
        return default
    v = meta[key]
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
        raise SceneError(f"{where}.{key}", f"expected a finite number, got {v!r}")
    return float(v)


def parse_ros_yaml(yaml_text: str, *, where: str = "yaml") -> dict[str, Any]:
    """Parse and check a map_server YAML; returns the normalised fields.

    Returns
    -------
    dict
        ``image`` (str), ``resolution``, ``origin`` (x, y, yaw), ``negate`` (bool),
        ``occupied_thresh``, ``free_thresh``, ``mode``.
    """
    import yaml  # only an import of a ROS map reads YAML

    try:
        meta = yaml.safe_load(yaml_text)
    except yaml.YAMLError as e:
        raise SceneError(where, f"invalid YAML: {e}") from None
    if not isinstance(meta, dict):
        raise SceneError(where, "a ROS map YAML must be a mapping with 'image', 'resolution', 'origin', ...")
    image = meta.get("image")
    if not isinstance(image, str) or not image:
        raise SceneError(f"{where}.image", "missing: the name of the map image")
    res = _number(meta, "resolution", where)
    if res <= 0:
        raise SceneError(f"{where}.resolution", f"must be > 0, got {res!r}")
    origin = meta.get("origin")
    if not isinstance(origin, (list, tuple)) or len(origin) not in (2, 3):
        raise SceneError(f"{where}.origin", f"expected [x, y, yaw], got {origin!r}")
    ovals = []
    for i, v in enumerate(origin):
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
            raise SceneError(f"{where}.origin[{i}]", f"expected a finite number, got {v!r}")
        ovals.append(float(v))
    if len(ovals) == 2:
        ovals.append(0.0)
    if ovals[2] != 0.0:
        raise SceneError(
            f"{where}.origin[2]", f"yaw {ovals[2]!r} rad: rotated maps are unsupported (only yaw 0)"
        )
    negate = meta.get("negate", 0)
    if negate not in (0, 1, True, False):
        raise SceneError(f"{where}.negate", f"must be 0 or 1, got {negate!r}")
    occ = _number(meta, "occupied_thresh", where, 0.65)
    free = _number(meta, "free_thresh", where, 0.196)
    if not (0.0 <= free <= occ <= 1.0):
        raise SceneError(where, f"need 0 <= free_thresh <= occupied_thresh <= 1, got {free} and {occ}")
    mode = meta.get("mode", "trinary")
    if mode not in _MODES:
        raise SceneError(f"{where}.mode", f"unknown mode {mode!r}; use one of {', '.join(_MODES)}")
    return {
        "image": image,
        "resolution": res,
        "origin": tuple(ovals),
        "negate": bool(negate),
        "occupied_thresh": occ,
        "free_thresh": free,
        "mode": mode,
    }


def classify(
    grey: np.ndarray,
    *,
    negate: bool,
    occupied_thresh: float,
    free_thresh: float,
    mode: str = "trinary",
    alpha: np.ndarray | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """Classify pixels as occupied or unknown (the rest is free).

    Parameters
    ----------
    grey : ndarray, shape (H, W)
        Pixel values 0..255 (uint8 images go through a 256-entry table, with the same
        result as their float values).
    alpha : ndarray of uint8, shape (H, W), optional

    Returns
    -------
    occupied, unknown : ndarray of bool, shape (H, W)
    """
    if np.asarray(grey).dtype == np.uint8:
        # 256 values: classify each once with the float arithmetic, then look the pixels up
        occ_lut, unk_lut = _classify_float(np.arange(256, dtype=np.float64), negate, occupied_thresh, free_thresh,
                                           mode)
        g8 = np.asarray(grey)
        occupied, free = occ_lut[g8], ~(occ_lut | unk_lut)[g8]
    else:
        occupied, unknown = _classify_float(np.asarray(grey, dtype=np.float64), negate, occupied_thresh,
                                            free_thresh, mode)
        free = ~occupied & ~unknown
    if mode == "scale" and alpha is not None:
        free &= alpha == 255
        occupied &= alpha == 255
    unknown = ~occupied & ~free
    return occupied, unknown


def _classify_float(g: np.ndarray, negate: bool, occupied_thresh: float, free_thresh: float,
                    mode: str) -> tuple[np.ndarray, np.ndarray]:
    """Occupied and unknown masks of float pixel values (alpha not considered)."""
    if mode == "raw":
        unknown_raw = g > 100
        p = g / 100.0
    else:
        unknown_raw = np.zeros(g.shape, dtype=bool)
        p = g / 255.0 if negate else (255.0 - g) / 255.0
    occupied = (p > occupied_thresh) & ~unknown_raw
    free = (p < free_thresh) & ~unknown_raw
    return occupied, ~occupied & ~free


# ---------------------------------------------------------------------- scenes
def ros_map_to_scene(yaml_text: str, image_bytes: bytes, *, name: str, where: str | None = None,
                     limits: SceneLimits | None = None) -> Scene:
    """Import a ROS map_server map from its YAML text and image bytes.

    Parameters
    ----------
    yaml_text : str
        The YAML file's text.
    image_bytes : bytes
        The image the YAML names (PGM P5/P2, PNG or any format Pillow reads).
    name : str
        Scene name.
    where : str, optional
        Prefix for error locations (defaults to ``name``).

    Returns
    -------
    Scene
        Bounds ``[ox, oy, ox + W * resolution, oy + H * resolution]``, units ``"m"``,
        ``resolution`` the map's; the summary in ``extra["import"]``.

    Raises
    ------
    SceneError
        For bad YAML fields, a rotated origin, unreadable, truncated or oversized images.
    """
    where = where or name or "map"
    meta = parse_ros_yaml(yaml_text, where=f"{where} yaml")
    grey, alpha = _read_image(image_bytes, where=f"{where} image {meta['image']!r}")
    occupied, unknown = classify(
        grey,
        negate=meta["negate"],
        occupied_thresh=meta["occupied_thresh"],
        free_thresh=meta["free_thresh"],
        mode=meta["mode"],
        alpha=alpha,
    )
    ox, oy, _ = meta["origin"]
    res = meta["resolution"]
    common = dict(origin=(ox, oy), resolution=res, row0_is_top=True, blocks="both")
    limits = limits or DEFAULT_LIMITS
    obstacles = occupancy_to_obstacles(occupied, id_prefix="occ", limits=limits, **common)
    obstacles += occupancy_to_obstacles(unknown, id_prefix="unknown", kind="unknown", limits=limits, **common)
    h, w = grey.shape
    summary = {"format": "ros", "units": "m", "resolution": res, "grid": [w, h],
               "occupied": sum(o.kind is None for o in obstacles), "unknown": sum(o.kind == "unknown" for o in obstacles),
               "warnings": []}
    if not (~occupied & ~unknown).any():
        summary["warnings"].append("the map has no free pixel: nowhere to walk")
    scene = Scene(
        name=name,
        bounds=raster_bounds((h, w), origin=(ox, oy), resolution=res),
        obstacles=tuple(obstacles),
        units="m",
        description=f"ROS occupancy map {meta['image']}, {w} x {h} px at {res:g} m/px",
        extra={"import": summary},
        resolution=res,
    )
    scene.validate(limits=limits)
    return scene


def load_ros_map(yaml_path: str | Path) -> Scene:
    """Load a ROS map from its YAML file; the image path is relative to the YAML's folder.

    Raises
    ------
    SceneError
        As :func:`ros_map_to_scene`, or when a file cannot be read.
    """
    path = Path(yaml_path)
    try:
        raw = path.read_bytes()
    except OSError as e:
        raise SceneError(str(path), f"cannot read: {e.strerror or e}") from None
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as e:
        raise SceneError(str(path), f"not UTF-8 text (byte {e.start}): not a ROS map YAML") from None
    meta = parse_ros_yaml(text, where=f"{path.name} yaml")
    img_path = path.parent / meta["image"]
    try:
        img = img_path.read_bytes()
    except OSError as e:
        raise SceneError(f"{path.name} yaml.image", f"cannot read image {str(img_path)!r}: {e.strerror or e}") from None
    return ros_map_to_scene(text, img, name=path.stem, where=path.name)
