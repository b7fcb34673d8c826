"""The 3D viewer (viser): the live :class:`Viewer` beside the API.

Modules: ``live`` (the :class:`Viewer` facade), ``channels`` (what each session's viewer
shows, and its playback clock), ``clients`` (one browser: its own scene, panel and camera
mode), ``clock`` (playback and the animation thread), ``gui`` (a client's panel),
``follow`` ("Through the camera"), ``replanner`` (replans from the viewer), ``auth``
(connection tokens) and ``text`` (user text in viser's markdown). The drawing itself and
the tour export live in the library, :mod:`camtrack.export`.
"""

from app.viewer.channels import Shown
from app.viewer.live import Viewer
from camtrack.export.html import tour_html
from camtrack.export.pose import Pose, pose_at
from camtrack.export.scene3d import EYE_HEIGHT, PlanNodes, apply_pose, build_plan, build_scene, obstacle_height

__all__ = ["EYE_HEIGHT", "PlanNodes", "Pose", "Shown", "Viewer", "apply_pose", "build_plan", "build_scene",
           "obstacle_height", "pose_at", "tour_html"]
