"""The tour rendered through the planned camera as an MP4 video.

Frames are drawn offscreen in numpy by a column ray caster of the extruded obstacles:
for every pixel column a ray from the camera (at eye height, along the planned heading)
meets the obstacles' edges; the nearest few hits per column are painted far to near as
vertical spans from each obstacle's bottom to its top (so one sees over a low conveyor
and under a hanging banner), shaded by distance and by the wall's angle to the ray; glass
is blended translucent, unknown map space is not drawn (it is flat). The guide is a
billboard (body and head) occluded by nearer walls. ``imageio-ffmpeg``'s ffmpeg encodes
the frames (H.264, yuv420p).
"""

from __future__ import annotations

import math
import os
import tempfile
from dataclasses import dataclass

import numpy as np

from camtrack.export.pose import pose_at
from camtrack.export.scene3d import EYE_HEIGHT, GROUP_STYLE, group_of, obstacle_height
from camtrack.plan import Plan
from camtrack.scene import Scene

__all__ = ["Edges", "frame_times", "render_frame", "scene_edges", "tour_mp4"]

_SKY_TOP, _SKY_LOW = np.array([196, 214, 232.0]), np.array([236, 240, 244.0])
_FLOOR_NEAR, _FLOOR_FAR = np.array([206, 204, 196.0]), np.array([232, 231, 226.0])
_GUIDE, _HEAD = np.array([209, 73, 91.0]), np.array([240, 200, 170.0])


@dataclass(frozen=True)
class Edges:
    """Every vertical wall face: segment ends (n, 2) each, heights, colours and opacity."""

    a: np.ndarray
    b: np.ndarray
    z0: np.ndarray
    z1: np.ndarray
    rgb: np.ndarray
    alpha: np.ndarray


def scene_edges(scene: Scene) -> Edges:
    """The wall faces of every obstacle (unknown space has none) and of the bounds."""
    a, b, z0, z1, rgb, alpha = [], [], [], [], [], []
    for o in scene.obstacles:
        group = group_of(o.kind, o.blocks)
        if group == "unknown":
            continue
        lo, hi = obstacle_height(o.kind, o.blocks, o.height)
        colour, opacity = GROUP_STYLE[group]
        for ring in (o.polygon, *o.holes):
            r = np.asarray(ring, dtype=float)
            a.append(r)
            b.append(np.roll(r, -1, axis=0))
            n = len(r)
            z0.append(np.full(n, lo))
            z1.append(np.full(n, hi))
            rgb.append(np.tile(colour, (n, 1)))
            alpha.append(np.full(n, 1.0 if opacity is None or group == "view" else opacity))
    xmin, ymin, xmax, ymax = scene.bounds
    box = np.array([[xmin, ymin], [xmax, ymin], [xmax, ymax], [xmin, ymax]])
    a.append(box)
    b.append(np.roll(box, -1, axis=0))
    z0.append(np.zeros(4))
    z1.append(np.full(4, 3.0))
    rgb.append(np.tile((222, 218, 208), (4, 1)))
    alpha.append(np.ones(4))
    cat = np.concatenate
    return Edges(cat(a), cat(b), cat(z0), cat(z1), cat(rgb).astype(float), cat(alpha))


def frame_times(plan: Plan, *, speed: float = 4.0, fps: float = 30.0, max_frames: int = 900) -> np.ndarray:
    """The plan times of the video's frames: ``speed`` x real time at ``fps``, at most
    ``max_frames`` frames (and at least 2 for a plan with samples)."""
    if plan.n == 0:
        return np.zeros(0)
    t0, t1 = float(plan.t[0]), float(plan.t[-1])
    n = max(2, min(max_frames, int((t1 - t0) / speed * fps) + 1))
    return np.linspace(t0, t1, n)


def _background(w: int, h: int) -> np.ndarray:
    u = np.linspace(0.0, 1.0, h // 2)[:, None]
    sky = _SKY_TOP * (1 - u) + _SKY_LOW * u
    v = np.linspace(0.0, 1.0, h - h // 2)[:, None]
    floor = _FLOOR_FAR * (1 - v) + _FLOOR_NEAR * v
    return np.repeat(np.vstack([sky, floor])[:, None, :], w, axis=1)


def _hits(edges: Edges, cam: np.ndarray, angles: np.ndarray, k: int) -> tuple[np.ndarray, np.ndarray]:
    """Per column the ``k`` nearest edge hits: (distance along the ray, edge index), inf / -1 when none."""
    d = np.stack([np.cos(angles), np.sin(angles)], axis=1)          # (W, 2)
    e = edges.b - edges.a                                           # (E, 2)
    w = edges.a - cam                                               # (E, 2)
    denom = d[:, :1] * e[None, :, 1] - d[:, 1:] * e[None, :, 0]    # (W, E)
    with np.errstate(divide="ignore", invalid="ignore"):
        t = (w[None, :, 0] * e[None, :, 1] - w[None, :, 1] * e[None, :, 0]) / denom
        u = (w[None, :, 0] * d[:, 1:] - w[None, :, 1] * d[:, :1]) / denom
    t = np.where((np.abs(denom) > 1e-12) & (u >= 0) & (u <= 1) & (t > 1e-3), t, np.inf)
    k = min(k, t.shape[1])
    idx = np.argpartition(t, k - 1, axis=1)[:, :k] if t.shape[1] > k else np.tile(np.arange(t.shape[1]), (len(t), 1))
    dist = np.take_along_axis(t, idx, axis=1)
    order = np.argsort(-dist, axis=1)                               # far to near
    return np.take_along_axis(dist, order, axis=1), np.take_along_axis(idx, order, axis=1)


def _spans(edges: Edges, c: np.ndarray, depth: np.ndarray, f: float, horizon: float) -> tuple[np.ndarray, np.ndarray]:
    d = np.maximum(depth, 1e-6)
    return horizon - (edges.z1[c] - EYE_HEIGHT) * f / d, horizon - (edges.z0[c] - EYE_HEIGHT) * f / d


def render_frame(edges: Edges, pose, *, width: int = 480, height: int = 270, fov_half: float = math.radians(40),
                 guide_radius: float = 0.3, layers: int = 6) -> np.ndarray:
    """One frame (height, width, 3) uint8 seen from ``pose``'s camera looking along its heading."""
    cx, cy, heading = pose.camera
    gx, gy, _ = pose.guide
    cam = np.array([cx, cy])
    f = (width / 2) / math.tan(fov_half)
    rel = np.arctan((1 - 2 * (np.arange(width) + 0.5) / width) * math.tan(fov_half))
    dist, idx = _hits(edges, cam, heading + rel, layers)
    perp = dist * np.cos(rel)[:, None]                              # (W, k), far to near
    img = _background(width, height).astype(np.float32)
    rows = np.arange(height, dtype=np.float32)[:, None]
    horizon = height / 2
    ray = np.stack([np.cos(heading + rel), np.sin(heading + rel)], axis=1)
    e = edges.b - edges.a
    en = e / np.maximum(np.linalg.norm(e, axis=1, keepdims=True), 1e-12)
    for j in range(perp.shape[1]):
        depth = perp[:, j]
        ok = np.isfinite(depth)
        if not ok.any():
            continue
        c = np.where(ok, idx[:, j], 0)
        top, bottom = _spans(edges, c, depth, f, horizon)
        mask = ok[None, :] & (rows >= top[None, :]) & (rows <= bottom[None, :])
        lambert = 0.55 + 0.45 * np.abs(en[c, 0] * ray[:, 1] - en[c, 1] * ray[:, 0])
        fog = np.clip(1 - depth / 120.0, 0.35, 1.0)[:, None]
        rgb = (edges.rgb[c] * lambert[:, None] * fog + 235 * (1 - fog)).astype(np.float32)[None, :, :]
        alpha = edges.alpha[c]
        if np.all(alpha[ok] >= 1):
            np.copyto(img, np.broadcast_to(rgb, img.shape), where=mask[:, :, None])
        else:
            a = (mask * alpha[None, :]).astype(np.float32)[:, :, None]
            img += (rgb - img) * a
    fwd = np.array([math.cos(heading), math.sin(heading)])
    g_rel = np.array([gx, gy]) - cam
    depth = float(g_rel @ fwd)
    if depth > 0.05:
        lat = float(g_rel @ np.array([-fwd[1], fwd[0]]))
        _guide(img, rows, edges, (perp, idx), depth, width / 2 - lat / depth * f, f, horizon, guide_radius)
    return np.clip(img, 0, 255).astype(np.uint8)


def _guide(img: np.ndarray, rows: np.ndarray, edges: Edges, hits: tuple[np.ndarray, np.ndarray], depth: float,
           x: float, f: float, horizon: float, radius: float) -> None:
    """The guide's billboard at screen column ``x``, hidden where an opaque wall is nearer."""
    perp, idx = hits
    width = img.shape[1]
    half = max(radius / depth * f, 1.0)
    lo, hi = max(int(math.floor(x - half)), 0), min(int(math.ceil(x + half)) + 1, width)
    if lo >= hi:
        return
    cols = np.arange(lo, hi)
    covered = np.zeros((img.shape[0], hi - lo), dtype=bool)
    for j in range(perp.shape[1]):
        d = perp[lo:hi, j]
        ok = np.isfinite(d) & (d < depth)
        if not ok.any():
            continue
        c = np.where(ok, idx[lo:hi, j], 0)
        ok &= edges.alpha[c] >= 1
        top, bottom = _spans(edges, c, d, f, horizon)
        covered |= ok[None, :] & (rows >= top[None, :]) & (rows <= bottom[None, :])
    for z0, z1, rgb, shrink in ((0.0, 1.25, _GUIDE, 1.0), (1.25, 1.6, _HEAD, 0.6)):
        sel = np.abs(cols + 0.5 - x) <= half * shrink
        top = horizon - (z1 - EYE_HEIGHT) * f / depth
        bottom = horizon - (z0 - EYE_HEIGHT) * f / depth
        mask = sel[None, :] & (rows >= top) & (rows <= bottom) & ~covered
        view = img[:, lo:hi]
        view[mask] = rgb


def tour_mp4(scene: Scene, plan: Plan, *, speed: float = 4.0, fps: float = 30.0, width: int = 480,
             height: int = 270, max_frames: int = 900) -> bytes:
    """The tour through the camera as MP4 bytes: one frame per :func:`frame_times` entry."""
    import imageio_ffmpeg

    width, height = width - width % 2, height - height % 2
    edges = scene_edges(scene)
    fov_half = float(np.clip(math.radians(plan.params.fov_half_angle_deg) * 1.6, math.radians(25),
                             math.radians(55)))
    fd, path = tempfile.mkstemp(suffix=".mp4")
    os.close(fd)
    try:
        writer = imageio_ffmpeg.write_frames(path, (width, height), fps=fps, codec="libx264", pix_fmt_in="rgb24",
                                             pix_fmt_out="yuv420p", macro_block_size=2, ffmpeg_log_level="error",
                                             output_params=["-movflags", "+faststart"])
        writer.send(None)
        for t in frame_times(plan, speed=speed, fps=fps, max_frames=max_frames):
            frame = render_frame(edges, pose_at(plan, float(t)), width=width, height=height, fov_half=fov_half,
                                 guide_radius=max(plan.params.guide_radius, 0.2))
            writer.send(np.ascontiguousarray(frame))
        writer.close()
        with open(path, "rb") as fh:
            return fh.read()
    finally:
        os.unlink(path)
