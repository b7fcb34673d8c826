"""Exports of a plan a user takes elsewhere (the REST API's ``/api/plans/{id}/export`` and
``camtrack export`` both call :func:`export_plan`).

- ``json``: the ``camtrack.plan/1`` document;
- ``csv``: one row per sample, units in the header, degree columns beside radians
  (:mod:`~camtrack.export.tables`);
- ``gltf``: binary glTF 2.0, the camera and the guide as animated nodes, the obstacles as
  meshes (:mod:`~camtrack.export.gltf`);
- ``mp4``: the tour through the camera, rendered offscreen (:mod:`~camtrack.export.video`);
- ``html``: the standalone animated 3D tour (:mod:`~camtrack.export.html`, viser's serializer).
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from typing import Any

from camtrack.plan import Plan
from camtrack.scene import Scene

__all__ = ["FORMATS", "Export", "export_plan"]

#: format -> (media type, file extension)
FORMATS: dict[str, tuple[str, str]] = {
    "json": ("application/json", "json"),
    "csv": ("text/csv; charset=utf-8", "csv"),
    "gltf": ("model/gltf-binary", "glb"),
    "mp4": ("video/mp4", "mp4"),
    "html": ("text/html; charset=utf-8", "html"),
}


@dataclass(frozen=True)
class Export:
    """An export's bytes, media type and suggested file name."""

    data: bytes
    media_type: str
    filename: str


def export_plan(scene: Scene, plan: Plan, fmt: str, *, name: str = "plan", doc: dict[str, Any] | None = None,
                speed: float = 4.0, max_frames: int = 900) -> Export:
    """``plan`` (made on ``scene``) as ``fmt`` (one of :data:`FORMATS`).

    ``name`` is the file name's stem; ``doc`` the plan document to write for ``json``
    (default ``plan.to_dict()``); ``speed`` and ``max_frames`` pace the animated formats.
    """
    if fmt not in FORMATS:
        raise ValueError(f"unknown export format {fmt!r}; use one of {', '.join(FORMATS)}")
    media, ext = FORMATS[fmt]
    if fmt == "json":
        data = json.dumps(doc if doc is not None else plan.to_dict(), separators=(",", ":")).encode()
    elif fmt == "csv":
        from camtrack.export.tables import plan_csv

        data = plan_csv(plan, scene.units).encode()
    elif fmt == "gltf":
        from camtrack.export.gltf import tour_glb

        data = tour_glb(scene, plan)
    elif fmt == "mp4":
        from camtrack.export.video import tour_mp4

        data = tour_mp4(scene, plan, speed=speed, max_frames=max_frames)
    else:
        from camtrack.export.html import tour_html

        data = tour_html(scene, plan, speed=speed, max_frames=max_frames).encode()
    return Export(data, media, f"{name}.{ext}")
