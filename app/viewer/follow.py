"""Per-browser "Through the camera": each client gets its own checkbox; while it is on,
that client's view rides the planned camera at eye height, looking at the guide.

A user who drags the view pauses the following for :data:`FOLLOW_IDLE_S` (a camera
update that is not one the viewer sent is the user's). Turning it off puts the view back
to the scene's overview.
"""

from __future__ import annotations

import collections
import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from app.viewer.pose import Pose
from app.viewer.scene3d import EYE_HEIGHT, overview_camera
from camtrack.scene import Scene

__all__ = ["FOLLOW_IDLE_S", "Followers", "Lens"]

FOLLOW_IDLE_S = 1.5


@dataclass(frozen=True)
class Lens:
    """What a follower's view takes from the shown plan: the camera's half field of view
    (rad), the plan's ``l_min`` and the scene's figure scale."""

    fov_half: float = 0.3
    l_min: float = 1.0
    scale: float = 1.0


@dataclass
class _Follower:
    enabled: bool = False
    paused_until: float = 0.0
    sent: collections.deque = field(default_factory=lambda: collections.deque(maxlen=45))
    checkbox: Any = None


class Followers:
    """The clients' follow state; ``shown_scene()`` gives the scene for the overview."""

    def __init__(self, shown_scene: Callable[[], Scene | None]) -> None:
        self._shown_scene = shown_scene
        self._by_client: dict[int, _Follower] = {}

    def connect(self, client: Any) -> None:
        """A new browser: its checkbox and the two callbacks that drive following."""
        f = _Follower()
        self._by_client[client.client_id] = f
        f.checkbox = client.gui.add_checkbox("Through the camera", initial_value=False, order=0.5,
                                             hint="See the tour through the planned camera (eye height 1.6). "
                                                  "Drag to look around; following resumes after 1.5 s.")

        @f.checkbox.on_update
        def _(ev: Any) -> None:
            f.enabled = bool(ev.target.value)
            f.paused_until = 0.0
            if not f.enabled:
                scene = self._shown_scene()
                if scene is not None:
                    pos, look = overview_camera(scene)
                    with client.atomic():
                        client.camera.position = pos
                        client.camera.look_at = look
                client.camera.fov = math.radians(50.0)
                client.camera.near = 0.01

        @client.camera.on_update
        def _(cam: Any) -> None:
            if not f.enabled:
                return
            p = np.asarray(cam.position, dtype=float)
            if not any(np.allclose(p, q, atol=1e-3, rtol=0) for q in list(f.sent)):
                f.paused_until = time.monotonic() + FOLLOW_IDLE_S  # the user moved the view

    def disconnect(self, client: Any) -> None:
        self._by_client.pop(client.client_id, None)

    def follow(self, clients: dict[int, Any], pose: Pose, lens: Callable[[], Lens]) -> None:
        """Move every following client's view to ``pose``'s camera (``clients``: the
        server's, by id; ``lens()`` is read once, when a view moves)."""
        now = time.monotonic()
        current: Lens | None = None
        for cid, f in list(self._by_client.items()):
            if not f.enabled or now < f.paused_until:
                continue
            client = clients.get(cid)
            if client is None:
                continue
            gx, gy, _ = pose.guide
            cx, cy, _ = pose.camera
            pos = np.array([cx, cy, EYE_HEIGHT])
            look = np.array([gx, gy, 1.2])
            if f.sent and np.allclose(f.sent[-1], pos, atol=1e-6, rtol=0):
                continue
            f.sent.append(pos)
            with client.atomic():
                client.camera.position = pos
                client.camera.look_at = look
            current = current or lens()
            # clip the camera's own frustum (drawn around this very viewpoint) out of the view
            near = float(min(1.25 * current.scale, max(0.05, 0.5 * current.l_min)))
            if abs(client.camera.near - near) > 1e-6:
                client.camera.near = near
            aspect = max(client.camera.image_width, 1) / max(client.camera.image_height, 1)
            client.camera.fov = float(min(2 * math.atan(math.tan(current.fov_half * 1.6) / aspect), 2.0))
