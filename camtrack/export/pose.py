"""Where the guide and the camera are at a time ``t`` of a plan (the viewer's playback and
every export animate through it)."""

from __future__ import annotations

import math
from dataclasses import dataclass

from camtrack.plan import Plan

__all__ = ["Pose", "pose_at"]


def _angle_lerp(a: float, b: float, u: float) -> float:
    d = (b - a + math.pi) % (2 * math.pi) - math.pi
    return a + u * d


@dataclass(frozen=True)
class Pose:
    t: float
    k: int
    guide: tuple[float, float, float]      # x, y, theta
    camera: tuple[float, float, float]     # x, y, heading


def pose_at(plan: Plan, t: float) -> Pose:
    """The guide's and camera's pose at time ``t``, linearly interpolated between samples."""
    if plan.n == 0:
        return Pose(t, 0, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0))
    t = min(max(t, float(plan.t[0])), float(plan.t[-1]))
    dt = plan.params.time_step or 1.0
    x = (t - float(plan.t[0])) / dt
    k = min(int(math.floor(x)), plan.n - 1)
    u = x - k if k < plan.n - 1 else 0.0
    k1 = min(k + 1, plan.n - 1)
    g0, g1, c0, c1 = plan.target[k], plan.target[k1], plan.camera[k], plan.camera[k1]
    guide = (g0[0] + u * (g1[0] - g0[0]), g0[1] + u * (g1[1] - g0[1]), _angle_lerp(g0[2], g1[2], u))
    cam = (c0[0] + u * (c1[0] - c0[0]), c0[1] + u * (c1[1] - c0[1]), _angle_lerp(c0[2], c1[2], u))
    return Pose(t, k, tuple(map(float, guide)), tuple(map(float, cam)))
