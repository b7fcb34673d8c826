"""Building a scene and a plan into a viser scene (the live viewer's clients, the HTML export).

- :func:`build_scene`: a floor, a grid and the obstacles extruded to their heights
  (defaults per kind, :func:`obstacle_height`), one mesh per group: walls and machines
  (``both``), glass (``motion``, translucent), hanging banners (``view``) and unknown map
  space (kind ``"unknown"``: drawn flat and faint on the floor, not as walls);
- :func:`build_plan`: both paths as lines, the guide as a figure with a nose showing its
  heading, the camera as a frustum along its heading, the visibility cone as a
  translucent triangle (:class:`PlanNodes`);
- :func:`apply_pose`: moves those nodes to a :class:`~camtrack.export.pose.Pose`;
- :func:`set_layers`: shows or hides the groups (cones, paths, frustum, obstacles).

Every function takes a *target*: anything with a viser ``scene`` attribute (a server, or a
client for per-client scenes). Only :func:`camera_wxyz` imports viser (lazily).
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import shapely

from camtrack.defaults import scene_scale as defaults_scale
from camtrack.export.pose import Pose
from camtrack.geometry import cone_triangles
from camtrack.plan import Plan
from camtrack.render import BLOCK_COLOURS
from camtrack.scene import Scene

__all__ = ["CAMERA_COLOUR", "EYE_HEIGHT", "GROUPS", "LAYERS", "PlanNodes", "SceneNodes", "apply_pose", "build_paths",
           "build_plan", "build_scene", "figure_key", "camera_wxyz", "extrude", "group_of", "obstacle_height", "overview_camera", "scene_scale",
           "set_layers"]

EYE_HEIGHT = 1.6
BANNER_BOTTOM = 1.8
UNKNOWN_HEIGHT = 0.02
GUIDE_COLOUR = (209, 73, 91)      # the map's guide red  (#d1495b)
CAMERA_COLOUR = (46, 134, 171)    # the map's camera blue (#2e86ab)
CONE_COLOUR = (59, 178, 115)      # the map's cone green (#3bb273)
#: The obstacle groups, one mesh each.
GROUPS = ("both", "motion", "view", "unknown")
#: What a user can show or hide.
LAYERS = ("cones", "paths", "frustum", "obstacles")
KIND_HEIGHT = {"wall": 3.0, "glass": 2.5, "banner": 3.5, "curtain": 3.5, "pillar": 4.0, "column": 4.0,
               "machine": 2.5, "rack": 4.0, "desk": 0.8, "table": 0.8, "conveyor": 1.0, "vitrine": 1.2,
               "rope": 1.0, "statue": 2.5, "stairs": 1.0, "elevator": 3.0, "exterior": 3.0, "water": 0.05}
BLOCKS_HEIGHT = {"both": 3.0, "motion": 1.2, "view": 3.5}
GROUP_STYLE = {"both": ((74, 79, 87), None), "motion": ((174, 214, 241), 0.3), "view": ((232, 163, 61), 0.85),
               "unknown": ((150, 150, 150), 0.25)}


def group_of(kind: str | None, blocks: str) -> str:
    """The mesh group of an obstacle: ``unknown`` for unknown map space, else its ``blocks``."""
    return "unknown" if (kind or "").lower() == "unknown" else blocks


def obstacle_height(kind: str | None, blocks: str, height: float | None) -> tuple[float, float]:
    """``(bottom, top)`` of an obstacle's extrusion; banners (view-only) hang from 1.8 m,
    unknown space is a flat sheet on the floor."""
    if group_of(kind, blocks) == "unknown":
        return 0.0, UNKNOWN_HEIGHT
    top = height if height is not None and height > 0 else KIND_HEIGHT.get((kind or "").lower(),
                                                                            BLOCKS_HEIGHT[blocks])
    if blocks == "view":
        return BANNER_BOTTOM, max(top, BANNER_BOTTOM + 1.0)
    return 0.0, top


def _caps(poly: shapely.Polygon, z0: float, z1: float, n: int, *, bottom: bool) -> tuple[list, list, int]:
    verts: list[np.ndarray] = []
    faces: list[np.ndarray] = []
    tris = shapely.constrained_delaunay_triangles(poly)
    levels = ((z1, (0, 1, 2)), (z0, (0, 2, 1))) if bottom else ((z1, (0, 1, 2)),)
    for tri in getattr(tris, "geoms", ()):
        xy = np.asarray(tri.exterior.coords)[:3]
        for z, order in levels:
            verts.append(np.column_stack([xy, np.full(3, z)]))
            faces.append(np.array([[n + order[0], n + order[1], n + order[2]]]))
            n += 3
    return verts, faces, n


def extrude(poly: shapely.Polygon, z0: float, z1: float, *, walls: bool = True) -> tuple[np.ndarray, np.ndarray]:
    """Vertices and faces of a polygon (with holes) extruded from z0 to z1 (``walls=False``:
    the top face only)."""
    verts, faces, n = _caps(poly, z0, z1, 0, bottom=walls)
    for ring in [poly.exterior, *poly.interiors] if walls else []:
        xy = np.asarray(ring.coords)
        a, b = xy[:-1], xy[1:]
        m = len(a)
        if m == 0:
            continue
        quad = np.empty((m, 4, 3))
        quad[:, 0, :2], quad[:, 1, :2], quad[:, 2, :2], quad[:, 3, :2] = a, b, b, a
        quad[:, 0, 2] = quad[:, 1, 2] = z0
        quad[:, 2, 2] = quad[:, 3, 2] = z1
        verts.append(quad.reshape(-1, 3))
        base = n + 4 * np.arange(m)[:, None]
        faces.append(np.vstack([np.hstack([base + 0, base + 1, base + 2]), np.hstack([base + 0, base + 2, base + 3])]))
        n += 4 * m
    if not verts:
        return np.zeros((0, 3)), np.zeros((0, 3), dtype=np.uint32)
    return np.vstack(verts), np.vstack(faces).astype(np.uint32)


@functools.lru_cache(maxsize=16)
def obstacle_meshes(scene: Scene) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """``{group: (vertices float32 (n, 3), faces uint32 (m, 3))}`` for the non-empty groups
    (cached per scene: every viewer client of a scene draws the same meshes)."""
    groups: dict[str, tuple[list[np.ndarray], list[np.ndarray]]] = {g: ([], []) for g in GROUPS}
    for o in scene.obstacles:
        group = group_of(o.kind, o.blocks)
        z0, z1 = obstacle_height(o.kind, o.blocks, o.height)
        v, f = extrude(shapely.Polygon(o.polygon, list(o.holes)), z0, z1, walls=group != "unknown")
        vs, fs = groups[group]
        offset = sum(len(x) for x in vs)
        vs.append(v)
        fs.append(f + offset)
    return {g: (np.vstack(vs).astype(np.float32), np.vstack(fs).astype(np.uint32))
            for g, (vs, fs) in groups.items() if vs}


def _yaw_wxyz(yaw: float) -> tuple[float, float, float, float]:
    return (math.cos(yaw / 2), 0.0, 0.0, math.sin(yaw / 2))


def camera_wxyz(heading: float) -> np.ndarray:
    """Orientation of a viser camera frame (+Z forward, -Y up) looking along ``heading``."""
    # viser takes ~0.25 s to import: only processes that draw (viewer, export) pay for it
    import viser.transforms as tf

    c, s = math.cos(heading), math.sin(heading)
    rot = np.array([[s, 0.0, c], [-c, 0.0, s], [0.0, -1.0, 0.0]])  # columns: x, y, z axes
    return tf.SO3.from_matrix(rot).wxyz


def scene_scale(scene: Scene) -> float:
    """Size of the plan's figures: human size on a metric map (1 in metres, 100 in cm...);
    on a unit-less map relative to a 60-unit scene, from 1 to 2."""
    sc = defaults_scale(scene)
    if sc.metric and sc.metres_per_unit:
        return 1.0 / sc.metres_per_unit
    return min(2.0, max(1.0, max(scene.width, scene.height) / 60.0))


def overview_camera(scene: Scene) -> tuple[tuple[float, float, float], tuple[float, float, float]]:
    """``(position, look_at)`` of a camera that sees the whole scene from above its front edge:
    at 0.62 times the span, or higher where its line of sight to the scene's middle would pass
    the front edge below 1.6 times the tallest obstacle (the 2.5 m walls of a 4 x 3 m room
    hid the room from 0.62 times its span)."""
    xmin, ymin, xmax, ymax = scene.bounds
    cx, cy = (xmin + xmax) / 2, (ymin + ymax) / 2
    span = max(xmax - xmin, ymax - ymin)
    back, ahead = 0.3 * span, cy + 0.05 * span - ymin  # the camera's offset before ymin, the target's after
    top = max((obstacle_height(o.kind, o.blocks, o.height)[1] for o in scene.obstacles), default=0.0)
    z = max(0.62 * span, 1.6 * top * (back + ahead) / ahead) if ahead > 0 else 0.62 * span
    return (cx, ymin - back, z), (cx, cy + 0.05 * span, 0.0)


@dataclass
class SceneNodes:
    """The scene's obstacle meshes by group (for :func:`set_layers`)."""

    obstacles: dict[str, Any] = field(default_factory=dict)


def build_scene(target: Any, scene: Scene) -> SceneNodes:
    """Replace ``/world`` with the scene's floor, grid and obstacles."""
    sc = target.scene
    xmin, ymin, xmax, ymax = scene.bounds
    w, h = xmax - xmin, ymax - ymin
    cx, cy = (xmin + xmax) / 2, (ymin + ymax) / 2
    sc.remove_by_name("/world")
    sc.add_box("/world/floor", color=(236, 236, 230), dimensions=(w, h, 0.02), position=(cx, cy, -0.011),
               cast_shadow=False, receive_shadow=0.3)
    cell = 1.0 if max(w, h) <= 80 else 2.0
    sc.add_grid("/world/grid", width=w, height=h, plane="xy", position=(cx, cy, 0.001), cell_size=cell,
                section_size=cell * 10, cell_color=(205, 205, 200), section_color=(160, 160, 155),
                fade_distance=max(w, h) * 4, shadow_opacity=0.0)
    nodes = SceneNodes()
    for group, (v, f) in obstacle_meshes(scene).items():
        colour, opacity = GROUP_STYLE[group]
        if group in ("both", "motion", "view"):
            colour = (174, 214, 241) if group == "motion" else _rgb(BLOCK_COLOURS[group])
        nodes.obstacles[group] = sc.add_mesh_simple(
            f"/world/obstacles_{group}", v, f, color=colour, flat_shading=True, side="double",
            cast_shadow=group == "both", opacity=opacity)
    return nodes


def _rgb(hex_colour: str) -> tuple[int, int, int]:
    h = hex_colour.lstrip("#")
    return int(h[0:2], 16), int(h[2:4], 16), int(h[4:6], 16)


@dataclass
class PlanNodes:
    """The scene nodes :func:`apply_pose` moves; ``width`` is the plan's must-see width."""

    guide: Any
    camera: Any
    cone: Any
    width: float
    guide_path: Any = None
    camera_path: Any = None


def build_paths(target: Any, plan: Plan) -> list[Any]:
    """(Re)draw the guide's and the camera's paths; returns their two handles."""
    out = []
    for name, xy, colour in (("/plan/guide_path", plan.target[:, :2], GUIDE_COLOUR),
                             ("/plan/camera_path", plan.camera[:, :2], CAMERA_COLOUR)):
        pts = np.column_stack([xy, np.full(len(xy), 0.05)]).astype(np.float32)
        if len(pts) < 2:
            pts = np.vstack([pts, pts])
        seg = np.stack([pts[:-1], pts[1:]], axis=1)
        out.append(target.scene.add_line_segments(name, seg, colors=colour, thickness=3.0, thickness_units="screen"))
    return out


def figure_key(plan: Plan) -> tuple[float, float]:
    """What the guide's figure and the camera's frustum depend on: a new plan with the same
    key keeps them (only its paths are drawn again)."""
    return (float(plan.params.guide_radius), float(plan.params.fov_half_angle_deg))


def build_plan(target: Any, scene: Scene, plan: Plan) -> PlanNodes | None:
    """Replace the plan's nodes (paths, guide, camera, cone); None for a plan without samples."""
    sc = target.scene
    for name in ("/plan", "/guide", "/camera", "/cone"):
        sc.remove_by_name(name)
    if plan.n == 0:
        return None
    s = scene_scale(scene)
    paths = build_paths(target, plan)
    r = max(plan.params.guide_radius, 0.25 * s)
    guide = sc.add_frame("/guide", show_axes=False)
    body_h = 1.7 * s
    sc.add_cylinder("/guide/body", radius=r * 0.8, height=body_h * 0.72, color=GUIDE_COLOUR,
                    position=(0.0, 0.0, body_h * 0.36))
    sc.add_icosphere("/guide/head", radius=r * 0.55, color=(240, 200, 170), position=(0.0, 0.0, body_h * 0.86))
    sc.add_box("/guide/nose", color=(40, 40, 40), dimensions=(r * 1.6, r * 0.35, r * 0.35),
               position=(r * 0.9, 0.0, body_h * 0.6))
    fov_h = math.radians(plan.params.fov_half_angle_deg)
    aspect = 16 / 9
    fov_v = 2 * math.atan(math.tan(fov_h) / aspect)
    # the camera's glyph at human size, but no more than a few percent of a small room
    span = max(scene.width, scene.height)
    camera = sc.add_camera_frustum("/camera", fov=fov_v, aspect=aspect, scale=min(1.2 * s, 0.15 * span),
                                   color=CAMERA_COLOUR, thickness=3.0, thickness_units="screen")
    sc.add_icosphere("/camera/dot", radius=min(0.2 * s, 0.025 * span), color=CAMERA_COLOUR)
    cone = sc.add_mesh_simple("/cone", np.zeros((3, 3), dtype=np.float32), np.array([[0, 1, 2]], dtype=np.uint32),
                              color=CONE_COLOUR, opacity=0.35, side="double", cast_shadow=False, receive_shadow=False)
    return PlanNodes(guide, camera, cone, plan.params.must_see_width, paths[0], paths[1])


def apply_pose(nodes: PlanNodes, pose: Pose) -> None:
    """Move the guide, the camera (at eye height) and the visibility cone to ``pose``."""
    gx, gy, gth = pose.guide
    cx, cy, ch = pose.camera
    nodes.guide.position = (gx, gy, 0.0)
    nodes.guide.wxyz = _yaw_wxyz(gth)
    nodes.camera.position = (cx, cy, EYE_HEIGHT)
    nodes.camera.wxyz = camera_wxyz(ch)
    tri = cone_triangles(np.array([[cx, cy]]), np.array([[gx, gy]]), nodes.width)[0]
    nodes.cone.vertices = np.column_stack([tri, np.full(3, EYE_HEIGHT - 0.1)]).astype(np.float32)


def set_layers(scene_nodes: SceneNodes | None, plan_nodes: PlanNodes | None, layers: dict[str, bool], *,
               through_camera: bool = False) -> None:
    """Show or hide the groups of :data:`LAYERS`; ``through_camera`` also hides the followed
    camera's own frustum, path and view cone (they would be drawn across the view)."""
    if scene_nodes is not None:
        for handle in scene_nodes.obstacles.values():
            handle.visible = bool(layers.get("obstacles", True))
    if plan_nodes is None:
        return
    plan_nodes.cone.visible = bool(layers.get("cones", True)) and not through_camera
    plan_nodes.camera.visible = bool(layers.get("frustum", True)) and not through_camera
    paths = bool(layers.get("paths", True))
    if plan_nodes.guide_path is not None:
        plan_nodes.guide_path.visible = paths
    if plan_nodes.camera_path is not None:
        plan_nodes.camera_path.visible = paths and not through_camera
