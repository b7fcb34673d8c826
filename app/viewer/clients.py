"""One connected viewer browser: its channel, its own scene nodes, panel and camera mode.

Scenes are per client (``client.scene``): each browser sees its own session's plan, and
a client's layer toggles and "Through the camera" hide nodes for that client only.
"""

from __future__ import annotations

import math
import threading
from dataclasses import dataclass, field
from typing import Any

from app.viewer.channels import Shown
from app.viewer.follow import Follow, Lens
from app.viewer.gui import ClientGui
from camtrack.export.pose import Pose, pose_at
from camtrack.export.scene3d import (PlanNodes, SceneNodes, apply_pose, build_paths, build_plan, build_scene,
                                     figure_key, overview_camera, scene_scale, set_layers)

__all__ = ["ClientView"]


@dataclass
class ClientView:
    """A viewer client bound to a channel (``key``)."""

    client: Any
    key: str
    embedded: bool = False
    gui: ClientGui | None = None
    scene_key: str | None = None
    scene_nodes: SceneNodes | None = None
    nodes: PlanNodes | None = None
    plan_id: str | None = None
    follow: Follow = field(default_factory=Follow)
    lens: Lens = field(default_factory=Lens)
    figure: tuple | None = None
    lock: threading.Lock = field(default_factory=threading.Lock)

    @property
    def id(self) -> int:
        return int(self.client.client_id)

    def draw(self, shown: Shown, t: float, api: str) -> None:
        """Draw ``shown`` (its scene when it changed, then its plan) at time ``t``."""
        client = self.client
        with client.atomic():
            if shown.scene is not None and shown.scene_key != self.scene_key:
                self.scene_nodes = build_scene(client, shown.scene)
                self.scene_key = shown.scene_key
                if not self.follow.enabled:
                    pos, look = overview_camera(shown.scene)
                    client.camera.position = pos
                    client.camera.look_at = look
            if shown.plan is not None and shown.scene is not None:
                key = (shown.scene_key, figure_key(shown.plan))
                if self.nodes is not None and shown.plan.n and key == self.figure:
                    self.nodes.guide_path, self.nodes.camera_path = build_paths(client, shown.plan)  # figures kept
                    self.nodes.width = shown.plan.params.must_see_width
                else:
                    self.nodes = build_plan(client, shown.scene, shown.plan)
                self.figure = key if self.nodes is not None else None
                if self.nodes is not None:
                    apply_pose(self.nodes, pose_at(shown.plan, t))
                p = shown.plan.params
                self.lens = Lens(math.radians(p.fov_half_angle_deg), p.l_min, scene_scale(shown.scene))
            else:
                for name in ("/plan", "/guide", "/camera", "/cone"):
                    client.scene.remove_by_name(name)
                self.nodes, self.figure = None, None
            self.plan_id = shown.plan_id
            self.apply_layers()
        if self.gui is not None:
            self.gui.show_plan(shown.plan, shown.plan_id, shown.scene, api, replanned_from=shown.replanned_from,
                               reason=shown.reason)

    def apply_layers(self) -> None:
        layers = self.gui.layer_values() if self.gui is not None else {}
        set_layers(self.scene_nodes, self.nodes, layers, through_camera=self.follow.enabled)

    def pose(self, pose: Pose) -> None:
        """Move this client's plan nodes, and its view when it rides the camera."""
        if self.nodes is not None:
            with self.client.atomic():
                apply_pose(self.nodes, pose)
        self.follow.follow(self.client, pose, self.lens)
