"""The 3D viewer (viser): the live :class:`Viewer` beside the API and the tour export.

Modules: ``live`` (the :class:`Viewer` facade), ``scene3d`` (the scene and plan drawn into
a viser server), ``pose`` (where guide and camera are at a time), ``clock`` (playback and
the animation thread), ``gui`` (the shared panel), ``follow`` (per-browser "Through the
camera"), ``replanner`` (replans from the viewer) and ``export`` (:func:`tour_html`).
"""

from app.viewer.export import tour_html
from app.viewer.live import Shown, Viewer
from app.viewer.pose import Pose, pose_at
from app.viewer.scene3d import EYE_HEIGHT, PlanNodes, apply_pose, build_plan, build_scene, obstacle_height

__all__ = ["EYE_HEIGHT", "PlanNodes", "Pose", "Shown", "Viewer", "apply_pose", "build_plan", "build_scene",
           "obstacle_height", "pose_at", "tour_html"]
