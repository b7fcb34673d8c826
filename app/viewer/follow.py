"""One browser's "Through the camera": while it is on, that client's view rides the planned
camera at eye height, looking at the guide, and the followed camera's own frustum and
path are hidden for that client (they would be drawn across its view).

A user who drags the view pauses the following for :data:`FOLLOW_IDLE_S` (a camera
update that is not one the viewer sent is the user's). Turning it off puts the view back
to the scene's overview.
"""

from __future__ import annotations

import collections
import math
import time
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from camtrack.export.pose import Pose
from camtrack.export.scene3d import EYE_HEIGHT, overview_camera
from camtrack.scene import Scene

__all__ = ["FOLLOW_IDLE_S", "Follow", "Lens"]

FOLLOW_IDLE_S = 1.5


@dataclass(frozen=True)
class Lens:
    """What a follower's view takes from the shown plan: the camera's half field of view
    (rad), the plan's ``l_min`` and the scene's figure scale."""

    fov_half: float = 0.3
    l_min: float = 1.0
    scale: float = 1.0


@dataclass
class Follow:
    """A client's follow state."""

    enabled: bool = False
    paused_until: float = 0.0
    sent: collections.deque = field(default_factory=lambda: collections.deque(maxlen=45))

    def watch_user(self, client: Any) -> None:
        """Pause following when the user moves the view."""

        @client.camera.on_update
        def _(cam: Any) -> None:
            if not self.enabled:
                return
            p = np.asarray(cam.position, dtype=float)
            if not any(np.allclose(p, q, atol=1e-3, rtol=0) for q in list(self.sent)):
                self.paused_until = time.monotonic() + FOLLOW_IDLE_S

    def set(self, client: Any, on: bool, scene: Scene | None) -> None:
        self.enabled, self.paused_until = on, 0.0
        self.sent.clear()
        if not on:
            if scene is not None:
                pos, look = overview_camera(scene)
                with client.atomic():
                    client.camera.position = pos
                    client.camera.look_at = look
            client.camera.fov = math.radians(50.0)
            client.camera.near = 0.01

    def follow(self, client: Any, pose: Pose, lens: Lens) -> None:
        """Move the client's view to ``pose``'s camera (when on and not paused)."""
        if not self.enabled or time.monotonic() < self.paused_until:
            return
        gx, gy, _ = pose.guide
        cx, cy, _ = pose.camera
        pos = np.array([cx, cy, EYE_HEIGHT])
        if self.sent and np.allclose(self.sent[-1], pos, atol=1e-6, rtol=0):
            return
        self.sent.append(pos)
        with client.atomic():
            client.camera.position = pos
            client.camera.look_at = np.array([gx, gy, 1.2])
        near = float(min(0.5 * lens.scale, max(0.05, 0.25 * lens.l_min)))
        if abs(client.camera.near - near) > 1e-6:
            client.camera.near = near
        aspect = max(client.camera.image_width, 1) / max(client.camera.image_height, 1)
        client.camera.fov = float(min(2 * math.atan(math.tan(lens.fov_half * 1.6) / aspect), 2.0))
