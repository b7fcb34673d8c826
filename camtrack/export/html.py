"""The animated tour as one standalone HTML page (viser's scene serializer)."""

from __future__ import annotations

import html
import re

import numpy as np

from camtrack.export.pose import pose_at
from camtrack.export.scene3d import apply_pose, build_plan, build_scene, overview_camera
from camtrack.plan import Plan
from camtrack.scene import Scene

__all__ = ["FPS", "tour_html"]

FPS = 30.0
_TITLE = re.compile(r"<title>.*?</title>", re.S)


def tour_html(scene: Scene, plan: Plan, *, speed: float = 4.0, max_frames: int = 900) -> str:
    """The tour played at ``speed`` x real time, at most ``max_frames`` frames (30 per second).

    Built in a private, short-lived viser server (port chosen by the OS) so live viewers
    are not disturbed. The scene's name appears only in the page's title, escaped.
    """
    # viser takes ~0.25 s to import: only processes that draw (viewer, export) pay for it
    import viser

    server = viser.ViserServer(host="127.0.0.1", port=0, verbose=False)
    try:
        server.scene.set_up_direction("+z")
        pos, look = overview_camera(scene)
        server.initial_camera.position = pos
        server.initial_camera.look_at = look
        build_scene(server, scene)
        nodes = build_plan(server, scene, plan)
        ser = server.get_scene_serializer()
        if nodes is not None and plan.n:
            t0, t1 = float(plan.t[0]), float(plan.t[-1])
            frames = max(2, min(max_frames, int((t1 - t0) / speed * FPS) + 1))
            pause = (t1 - t0) / speed / (frames - 1)
            for t in np.linspace(t0, t1, frames):
                with server.atomic():
                    apply_pose(nodes, pose_at(plan, float(t)))
                ser.insert_sleep(pause)
        page = ser.as_html()
    finally:
        server.stop()
    title = f"<title>camtrack tour: {html.escape(scene.name, quote=True)}</title>"
    if _TITLE.search(page):
        return _TITLE.sub(lambda _m: title, page, count=1)
    return page.replace("</head>", title + "</head>", 1)
