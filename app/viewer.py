"""The live 3D viewer: a viser server beside the API (started in the app's lifespan).

One :class:`Viewer` per app. It shows one plan at a time (``state.plan_id``) to every
connected browser, and owns the shared playback clock (``t``, ``playing``, ``speed``)
that the page follows through ``GET /api/events``:

- the scene: obstacles extruded to their heights (defaults per kind), motion-only obstacles
  (glass) translucent light blue, view-only ones (banners) as hanging slabs, a floor + grid;
- the plan: the guide as a figure with a nose showing its heading, the camera as a frustum
  along its heading, the visibility cone as a translucent triangle, both paths as lines;
- GUI: play / pause, speed, time scrub, "Through the camera" (per browser), weight sliders
  and "Replan from here" (the library's replan through the service's planning pool and
  store), the tour's export link;
- a 30 fps animation thread (one per server) that moves the nodes inside
  ``server.atomic()`` and drives the followers' cameras.

Plans the API makes without the page's client header (curl, scripts) are shown at once;
the page asks for its own plans with ``POST /api/viewer/show`` once its newest request
has answered, so a superseded request never flashes up in the viewer.
"""

from __future__ import annotations

import asyncio
import collections
import logging
import math
import threading
import time
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import orjson
import shapely

from app.events import EventBus
from camtrack.geometry import cone_triangles
from camtrack.params import Weights
from camtrack.plan import Plan
from camtrack.render import BLOCK_COLOURS
from camtrack.scene import Scene

__all__ = ["EYE_HEIGHT", "Viewer", "obstacle_height", "pose_at", "tour_html"]

log = logging.getLogger(__name__)

EYE_HEIGHT = 1.6
BANNER_BOTTOM = 1.8
FPS = 30.0
FOLLOW_IDLE_S = 1.5
GUIDE_COLOUR = (209, 73, 91)      # the map's guide red  (#d1495b)
CAMERA_COLOUR = (46, 134, 171)    # the map's camera blue (#2e86ab)
CONE_COLOUR = (59, 178, 115)      # the map's cone green (#3bb273)
_KIND_HEIGHT = {"wall": 3.0, "glass": 2.5, "banner": 3.5, "curtain": 3.5, "pillar": 4.0, "column": 4.0,
                "machine": 2.5, "rack": 4.0, "desk": 0.8, "table": 0.8, "conveyor": 1.0, "vitrine": 1.2,
                "rope": 1.0, "statue": 2.5, "stairs": 1.0, "elevator": 3.0, "exterior": 3.0}
_BLOCKS_HEIGHT = {"both": 3.0, "motion": 1.2, "view": 3.5}


def _rgb(hex_colour: str) -> tuple[int, int, int]:
    h = hex_colour.lstrip("#")
    return int(h[0:2], 16), int(h[2:4], 16), int(h[4:6], 16)


def obstacle_height(kind: str | None, blocks: str, height: float | None) -> tuple[float, float]:
    """``(bottom, top)`` of an obstacle's extrusion; banners (view-only) hang from 1.8 m."""
    top = height if height is not None and height > 0 else _KIND_HEIGHT.get((kind or "").lower(),
                                                                             _BLOCKS_HEIGHT[blocks])
    if blocks == "view":
        return BANNER_BOTTOM, max(top, BANNER_BOTTOM + 1.0)
    return 0.0, top


def _extrude(poly: shapely.Polygon, z0: float, z1: float) -> tuple[np.ndarray, np.ndarray]:
    """Vertices and faces of a polygon (with holes) extruded from z0 to z1."""
    verts: list[np.ndarray] = []
    faces: list[np.ndarray] = []
    n = 0
    tris = shapely.constrained_delaunay_triangles(poly)
    for tri in getattr(tris, "geoms", ()):
        xy = np.asarray(tri.exterior.coords)[:3]
        for z, order in ((z1, (0, 1, 2)), (z0, (0, 2, 1))):
            verts.append(np.column_stack([xy, np.full(3, z)]))
            faces.append(np.array([[n + order[0], n + order[1], n + order[2]]]))
            n += 3
    for ring in [poly.exterior, *poly.interiors]:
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


def _yaw_wxyz(yaw: float) -> tuple[float, float, float, float]:
    return (math.cos(yaw / 2), 0.0, 0.0, math.sin(yaw / 2))


def _camera_wxyz(heading: float) -> np.ndarray:
    """Orientation of a viser camera frame (+Z forward, -Y up) looking along ``heading``."""
    import viser.transforms as tf

    c, s = math.cos(heading), math.sin(heading)
    rot = np.array([[s, 0.0, c], [-c, 0.0, s], [0.0, -1.0, 0.0]])  # columns: x, y, z axes
    return tf.SO3.from_matrix(rot).wxyz


def _scale(scene: Scene) -> float:
    return max(1.0, max(scene.width, scene.height) / 60.0)


# -- building the scene into any viser server (live or the export's) -----------------------
def build_scene(server: Any, scene: Scene) -> None:
    sc = server.scene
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
    groups: dict[str, tuple[list[np.ndarray], list[np.ndarray]]] = {b: ([], []) for b in ("both", "motion", "view")}
    for o in scene.obstacles:
        z0, z1 = obstacle_height(o.kind, o.blocks, o.height)
        v, f = _extrude(shapely.Polygon(o.polygon, list(o.holes)), z0, z1)
        vs, fs = groups[o.blocks]
        offset = sum(len(x) for x in vs)
        vs.append(v)
        fs.append(f + offset)
    style = {"both": {"opacity": None}, "motion": {"opacity": 0.3}, "view": {"opacity": 0.85}}
    for blocks, (vs, fs) in groups.items():
        if not vs:
            continue
        colour = (174, 214, 241) if blocks == "motion" else _rgb(BLOCK_COLOURS[blocks])
        sc.add_mesh_simple(f"/world/obstacles_{blocks}", np.vstack(vs).astype(np.float32),
                           np.vstack(fs).astype(np.uint32), color=colour, flat_shading=True, side="double",
                           cast_shadow=blocks == "both", **style[blocks])


@dataclass
class PlanNodes:
    guide: Any
    camera: Any
    cone: Any
    width: float


def build_plan(server: Any, scene: Scene, plan: Plan) -> PlanNodes | None:
    sc = server.scene
    sc.remove_by_name("/plan")
    sc.remove_by_name("/guide")
    sc.remove_by_name("/camera")
    sc.remove_by_name("/cone")
    if plan.n == 0:
        return None
    s = _scale(scene)
    z = 0.05
    for name, xy, colour in (("/plan/guide_path", plan.target[:, :2], GUIDE_COLOUR),
                             ("/plan/camera_path", plan.camera[:, :2], CAMERA_COLOUR)):
        pts = np.column_stack([xy, np.full(len(xy), z)]).astype(np.float32)
        if len(pts) < 2:
            pts = np.vstack([pts, pts])
        seg = np.stack([pts[:-1], pts[1:]], axis=1)
        sc.add_line_segments(name, seg, colors=colour, thickness=3.0, thickness_units="screen")
    r = max(plan.params.guide_radius, 0.25) * min(s, 2.0)
    guide = sc.add_frame("/guide", show_axes=False)
    body_h = 1.7 * min(s, 2.0)
    sc.add_cylinder("/guide/body", radius=r * 0.8, height=body_h * 0.72, color=GUIDE_COLOUR,
                    position=(0.0, 0.0, body_h * 0.36))
    sc.add_icosphere("/guide/head", radius=r * 0.55, color=(240, 200, 170), position=(0.0, 0.0, body_h * 0.86))
    sc.add_box("/guide/nose", color=(40, 40, 40), dimensions=(r * 1.6, r * 0.35, r * 0.35),
               position=(r * 0.9, 0.0, body_h * 0.6))
    fov_h = math.radians(plan.params.fov_half_angle_deg)
    aspect = 16 / 9
    fov_v = 2 * math.atan(math.tan(fov_h) / aspect)
    camera = sc.add_camera_frustum("/camera", fov=fov_v, aspect=aspect, scale=1.2 * s, color=CAMERA_COLOUR,
                                   thickness=3.0, thickness_units="screen")
    sc.add_icosphere("/camera/dot", radius=0.35 * min(s, 2.0), color=CAMERA_COLOUR)
    cone = sc.add_mesh_simple("/cone", np.zeros((3, 3), dtype=np.float32), np.array([[0, 1, 2]], dtype=np.uint32),
                              color=CONE_COLOUR, opacity=0.35, side="double", cast_shadow=False, receive_shadow=False)
    return PlanNodes(guide, camera, cone, plan.params.must_see_width)


def apply_pose(nodes: PlanNodes, pose: Pose) -> None:
    gx, gy, gth = pose.guide
    cx, cy, ch = pose.camera
    nodes.guide.position = (gx, gy, 0.0)
    nodes.guide.wxyz = _yaw_wxyz(gth)
    nodes.camera.position = (cx, cy, EYE_HEIGHT)
    nodes.camera.wxyz = _camera_wxyz(ch)
    tri = cone_triangles(np.array([[cx, cy]]), np.array([[gx, gy]]), nodes.width)[0]
    nodes.cone.vertices = np.column_stack([tri, np.full(3, EYE_HEIGHT - 0.1)]).astype(np.float32)


def _overview_camera(scene: Scene) -> tuple[tuple[float, float, float], tuple[float, float, float]]:
    xmin, ymin, xmax, ymax = scene.bounds
    cx, cy = (xmin + xmax) / 2, (ymin + ymax) / 2
    span = max(xmax - xmin, ymax - ymin)
    return (cx, ymin - 0.3 * span, 0.62 * span), (cx, cy + 0.05 * span, 0.0)


def tour_html(scene: Scene, plan: Plan, *, speed: float = 4.0, max_frames: int = 900) -> str:
    """The animated tour as one standalone HTML page (viser's scene serializer).

    Built in a private, short-lived viser server so live viewers are not disturbed.
    """
    import viser

    server = viser.ViserServer(host="127.0.0.1", port=0, verbose=False)
    try:
        server.scene.set_up_direction("+z")
        pos, look = _overview_camera(scene)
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
        return ser.as_html()
    finally:
        server.stop()


# -- the live viewer ---------------------------------------------------------------------
@dataclass
class _Follower:
    enabled: bool = False
    paused_until: float = 0.0
    sent: collections.deque = field(default_factory=lambda: collections.deque(maxlen=45))
    checkbox: Any = None


class Viewer:
    """The app's viewer: a viser server, its GUI, the shown plan and the playback clock."""

    def __init__(self, settings: Any, store: Any, catalog: Any, pool: Any, bus: EventBus) -> None:
        self.settings, self.store, self.catalog, self.pool, self.bus = settings, store, catalog, pool, bus
        self.server: Any = None
        self.loop: asyncio.AbstractEventLoop | None = None
        self._lock = threading.RLock()
        self._shown_lock = threading.Lock()
        self._executor = ThreadPoolExecutor(max_workers=1, thread_name_prefix="camtrack-viewer")
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        self._unlisten: Any = None
        self._followers: dict[int, _Follower] = {}
        # what is shown
        self.plan_id: str | None = None
        self.scene_id: str | None = None
        self.scene_key: str | None = None
        self.plan: Plan | None = None
        self.scene: Scene | None = None
        self.nodes: PlanNodes | None = None
        self.t = 0.0
        self.playing = False
        self.speed = 4.0
        self.rev = 0
        self._dirty = True
        self._last_slider = 0.0
        # replanning from the viewer (coalesced: the newest request wins)
        self._replan_running = False
        self._replan_pending: tuple | None = None
        self._gui_sync = False

    # -- lifecycle ------------------------------------------------------------------
    @property
    def port(self) -> int | None:
        return None if self.server is None else int(self.server.get_port())

    def start(self, loop: asyncio.AbstractEventLoop | None = None) -> None:
        import viser

        self.loop = loop
        self.server = viser.ViserServer(host=self.settings.host, port=self.settings.viewer_port, verbose=False)
        self.server.gui.configure_theme(control_width="medium", dark_mode=False,
                                        show_logo=False, show_share_button=False, brand_color=CAMERA_COLOUR)
        self.server.scene.set_up_direction("+z")
        self._build_gui()
        self.server.on_client_connect(self._on_connect)
        self.server.on_client_disconnect(self._on_disconnect)
        self._unlisten = self.bus.listen(self._on_event)
        first = next(iter(self.catalog.bundled), None)
        try:
            rows, _ = self.store.list_plans(scene_id=None, limit=1, offset=0)
        except Exception:  # noqa: BLE001 - an unreadable store must not stop the service
            rows = []
        if rows:
            self._executor.submit(self._show_safe, rows[0].id)
        elif first is not None:
            self._executor.submit(self._show_scene_safe, first)
        self._thread = threading.Thread(target=self._animate, name="camtrack-viewer-anim", daemon=True)
        self._thread.start()

    def stop(self) -> None:
        self._stop.set()
        if self._unlisten:
            self._unlisten()
        if self._thread is not None:
            self._thread.join(timeout=2)
        self._executor.shutdown(wait=True, cancel_futures=True)  # no scene updates after the server stops
        with self._shown_lock:
            server, self.server = self.server, None
        if server is not None:
            server.stop()

    # -- state -------------------------------------------------------------------------
    def state(self) -> dict:
        with self._lock:
            t_end = float(self.plan.t[-1]) if self.plan is not None and self.plan.n else 0.0
            return {"plan_id": self.plan_id, "scene_id": self.scene_id, "t": round(self.t, 4), "t_end": t_end,
                    "playing": self.playing, "speed": self.speed, "rev": self.rev}

    def _publish_state(self, reason: str) -> None:
        self.bus.publish("state", reason=reason, **self.state())

    def set_playback(self, *, t: float | None = None, playing: bool | None = None, speed: float | None = None,
                     reason: str = "page") -> dict:
        with self._lock:
            t_end = float(self.plan.t[-1]) if self.plan is not None and self.plan.n else 0.0
            t0 = float(self.plan.t[0]) if self.plan is not None and self.plan.n else 0.0
            if speed is not None and math.isfinite(speed):
                self.speed = float(min(max(speed, 0.1), 32.0))
            if t is not None and math.isfinite(t):
                self.t = float(min(max(t, t0), t_end))
            if playing is not None:
                if playing and self.t >= t_end - 1e-9:
                    self.t = t0  # play again from the start
                self.playing = bool(playing) and self.plan is not None and self.plan.n > 1
            self.rev += 1
            self._dirty = True
        self._sync_gui_playback()
        self._publish_state(reason)
        return self.state()

    # -- events ------------------------------------------------------------------------
    def _on_event(self, event: dict) -> None:
        if event.get("type") == "plan_created" and event.get("source") in ("api", None):
            self._executor.submit(self._show_safe, event["id"])

    def show(self, plan_id: str, *, reason: str = "page", keep_time: bool = True) -> dict:
        """Show a stored plan in every browser (called on the viewer's own thread)."""
        row = self.store.get_plan(plan_id)
        if row is None:
            raise KeyError(plan_id)
        plan = Plan.from_dict(orjson.loads(row.doc))
        if row.scene_doc is not None:
            scene = Scene.from_dict(orjson.loads(row.scene_doc))
            key = "inline:" + scene.sha256
        else:
            scene = self.catalog.get(row.scene_id) if row.scene_id else None
            key = f"id:{row.scene_id}:{scene.sha256 if scene else ''}"
        if scene is None:
            raise KeyError(f"scene of plan {plan_id}")
        with self._shown_lock:
            if self.server is None or self._stop.is_set():
                return self.state()
            with self.server.atomic():
                if key != self.scene_key:
                    build_scene(self.server, scene)
                    pos, look = _overview_camera(scene)
                    self.server.initial_camera.position = pos
                    self.server.initial_camera.look_at = look
                    for client in self.server.get_clients().values():
                        with client.atomic():
                            client.camera.position = pos
                            client.camera.look_at = look
                nodes = build_plan(self.server, scene, plan)
                with self._lock:
                    same_scene = key == self.scene_key
                    self.plan_id, self.scene_id, self.scene_key = plan_id, row.scene_id, key
                    self.plan, self.scene, self.nodes = plan, scene, nodes
                    t0 = float(plan.t[0]) if plan.n else 0.0
                    t_end = float(plan.t[-1]) if plan.n else 0.0
                    if not (keep_time and same_scene):
                        self.t, self.playing = t0, False
                    self.t = min(max(self.t, t0), t_end)
                    if self.playing and self.t >= t_end:
                        self.playing = False
                    self.rev += 1
                    self._dirty = True
                    if nodes is not None:
                        apply_pose(nodes, pose_at(plan, self.t))
                        self._dirty = False
        self._sync_gui_plan()
        self._publish_state(reason)
        return self.state()

    def _show_safe(self, plan_id: str, reason: str = "api") -> None:
        try:
            self.show(plan_id, reason=reason)
        except Exception:  # noqa: BLE001
            log.exception("viewer: cannot show plan %s", plan_id)

    def _show_scene_safe(self, scene_id: str) -> None:
        scene = self.catalog.get(scene_id)
        if scene is None or self.server is None:
            return
        with self._shown_lock:
            if self.server is None or self._stop.is_set():
                return
            build_scene(self.server, scene)
            pos, look = _overview_camera(scene)
            self.server.initial_camera.position = pos
            self.server.initial_camera.look_at = look
            with self._lock:
                self.scene, self.scene_id, self.scene_key = scene, scene_id, f"id:{scene_id}:{scene.sha256}"
        self._sync_gui_plan()

    def submit_show(self, plan_id: str) -> Any:
        """``show`` on the viewer's thread; returns a concurrent Future."""
        return self._executor.submit(self.show, plan_id)

    # -- GUI ---------------------------------------------------------------------------
    def _build_gui(self) -> None:
        gui = self.server.gui
        self.g_status = gui.add_markdown("Waiting for a plan: open the page and pick a scene.")
        with gui.add_folder("Playback"):
            self.g_play = gui.add_button("Play", icon=None, hint="Play / pause the tour (all browsers)")
            self.g_time = gui.add_slider("Time (s)", min=0.0, max=1.0, step=0.1, initial_value=0.0)
            self.g_speed = gui.add_slider("Speed (x)", min=0.25, max=16.0, step=0.25, initial_value=self.speed)
        with gui.add_folder("Live tuning"):
            self.g_weights = {
                name: gui.add_slider(name.capitalize(), min=0.0, max=mx, step=1.0, initial_value=v)
                for name, mx, v in (("time", 2000.0, 1000.0), ("direction", 1000.0, 0.0),
                                    ("distance", 1000.0, 100.0), ("movement", 1000.0, 0.0))
            }
            self.g_replan = gui.add_button("Replan from here",
                                           hint="Replan the rest of the tour from the current time "
                                                "with these weights")
            self.g_replan_note = gui.add_markdown("")
        with gui.add_folder("Export", expand_by_default=False):
            self.g_export = gui.add_markdown("No plan yet.")
        self.g_play.on_click(self._gui_play)
        self.g_time.on_update(self._gui_time)
        self.g_speed.on_update(self._gui_speed)
        for slider in self.g_weights.values():
            slider.on_update(self._gui_weight)
        self.g_replan.on_click(lambda ev: self.request_replan(client=ev.client))

    def _gui_play(self, ev: Any) -> None:
        self.set_playback(playing=not self.playing, reason="viewer")

    def _gui_time(self, ev: Any) -> None:
        if ev.client is None or self._gui_sync:
            return
        self.set_playback(t=float(ev.target.value), reason="viewer")

    def _gui_speed(self, ev: Any) -> None:
        if ev.client is None or self._gui_sync:
            return
        self.set_playback(speed=float(ev.target.value), reason="viewer")

    def _gui_weight(self, ev: Any) -> None:
        if ev.client is None or self._gui_sync:
            return
        self.request_replan(client=ev.client)

    def _sync_gui_playback(self) -> None:
        if self.server is None or self._stop.is_set():
            return
        with self._lock:
            t, playing, speed = self.t, self.playing, self.speed
        self._gui_sync = True
        try:
            self.g_play.label = "Pause" if playing else "Play"
            self.g_time.value = round(t, 1)
            self.g_speed.value = speed
        finally:
            self._gui_sync = False

    def _sync_gui_plan(self) -> None:
        if self.server is None or self._stop.is_set():
            return
        with self._lock:
            plan, plan_id, scene = self.plan, self.plan_id, self.scene
        self._gui_sync = True
        try:
            if plan is None:
                self.g_status.content = f"**{scene.name if scene else ''}**: no plan yet: open the page to plan a tour."
                return
            t0 = float(plan.t[0]) if plan.n else 0.0
            t1 = float(plan.t[-1]) if plan.n > 1 else t0 + 1.0
            self.g_time.min, self.g_time.max = t0, t1
            for name, slider in self.g_weights.items():
                slider.value = float(min(getattr(plan.weights, name), slider.max))
            st = plan.stats
            line = (f"**{scene.name if scene else ''}** · plan `{plan_id}` · **{plan.status}** · "
                    f"{plan.n} samples · cost {st.cost:.1f} · camera path {st.camera_path_length:.1f}")
            if plan.failure is not None and plan.status != "ok":
                line += f"  \n⚠ {plan.failure.message}"
            self.g_status.content = line
            host = self.settings.host if self.settings.host not in ("0.0.0.0", "::", "") else "localhost"
            url = f"http://{host}:{self.settings.port}/api/plans/{plan_id}/tour.html"
            self.g_export.content = (f"[Download the animated tour (HTML)]({url})  \n"
                                     f"[Plan JSON](http://{host}:{self.settings.port}/api/plans/{plan_id}/export)")
        finally:
            self._gui_sync = False
        self._sync_gui_playback()

    # -- per-client camera following -------------------------------------------------------
    def _on_connect(self, client: Any) -> None:
        f = _Follower()
        self._followers[client.client_id] = f
        f.checkbox = client.gui.add_checkbox("Through the camera", initial_value=False, order=0.5,
                                             hint="See the tour through the planned camera (eye height 1.6). "
                                                  "Drag to look around; following resumes after 1.5 s.")

        @f.checkbox.on_update
        def _(ev: Any) -> None:
            f.enabled = bool(ev.target.value)
            f.paused_until = 0.0
            if not f.enabled:
                with self._lock:
                    scene = self.scene
                if scene is not None:
                    pos, look = _overview_camera(scene)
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

    def _on_disconnect(self, client: Any) -> None:
        self._followers.pop(client.client_id, None)

    def _follow(self, pose: Pose) -> None:
        if self.server is None:
            return
        now = time.monotonic()
        clients = self.server.get_clients()
        for cid, f in list(self._followers.items()):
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
            with self._lock:
                fov_h = math.radians(self.plan.params.fov_half_angle_deg) if self.plan is not None else 0.3
                l_min = self.plan.params.l_min if self.plan is not None else 1.0
                s = _scale(self.scene) if self.scene is not None else 1.0
            # clip the camera's own frustum (drawn around this very viewpoint) out of the view
            near = float(min(1.25 * s, max(0.05, 0.5 * l_min)))
            if abs(client.camera.near - near) > 1e-6:
                client.camera.near = near
            aspect = max(client.camera.image_width, 1) / max(client.camera.image_height, 1)
            client.camera.fov = float(min(2 * math.atan(math.tan(fov_h * 1.6) / aspect), 2.0))

    # -- animation thread ------------------------------------------------------------------
    def _animate(self) -> None:
        period = 1.0 / FPS
        nxt = time.monotonic()
        last = nxt
        while not self._stop.is_set():
            nxt += period
            delay = nxt - time.monotonic()
            if delay > 0:
                self._stop.wait(delay)
            else:
                nxt = time.monotonic()
            now = time.monotonic()
            elapsed, last = now - last, now
            try:
                self._tick(elapsed)
            except Exception:  # noqa: BLE001
                log.exception("viewer animation tick failed")

    def _tick(self, elapsed: float) -> None:
        ended = False
        with self._lock:
            plan, nodes = self.plan, self.nodes
            if plan is None or nodes is None or plan.n == 0:
                return
            if self.playing:
                self.t += elapsed * self.speed
                t_end = float(plan.t[-1])
                if self.t >= t_end:
                    self.t, self.playing, ended = t_end, False, True
                    self.rev += 1
                self._dirty = True
            dirty, self._dirty = self._dirty, False
            t = self.t
        pose = pose_at(plan, t)
        if dirty and self.server is not None:
            with self._shown_lock:
                if self.nodes is nodes:
                    with self.server.atomic():
                        apply_pose(nodes, pose)
        self._follow(pose)
        now = time.monotonic()
        if ended or (dirty and now - self._last_slider > 0.1):
            self._last_slider = now
            self._sync_gui_playback()
        if ended:
            self._publish_state("ended")

    # -- replanning from the viewer ---------------------------------------------------------
    def request_replan(self, *, client: Any = None) -> None:
        """Replan the shown plan from the current time with the GUI's weights (newest wins)."""
        with self._lock:
            if self.plan is None or self.plan_id is None:
                return
            weights = {name: float(s.value) for name, s in self.g_weights.items()}
            req = (self.plan_id, self.t, weights, client)
            if self._replan_running:
                self._replan_pending = req
                return
            self._replan_running = True
        threading.Thread(target=self._replan_loop, args=(req,), name="camtrack-viewer-replan", daemon=True).start()

    def _replan_loop(self, req: tuple) -> None:
        while req is not None:
            try:
                self._replan_once(*req)
            except Exception as e:  # noqa: BLE001
                client = req[3]
                msg = getattr(e, "message", None) or str(e) or type(e).__name__
                self.g_replan_note.content = f"Replan failed: {msg}"
                if client is not None:
                    try:
                        client.add_notification("Replan failed", msg, color="red", auto_close_seconds=6.0)
                    except Exception:  # noqa: BLE001
                        pass
            with self._lock:
                req, self._replan_pending = self._replan_pending, None
                if req is None:
                    self._replan_running = False

    def replan_now(self, plan_id: str, from_t: float, weights: dict) -> str:
        """Replan synchronously through the service's pool and store; returns the new plan's id."""
        return self._replan_once(plan_id, from_t, weights, None)

    def _replan_once(self, plan_id: str, from_t: float, weights: dict, client: Any) -> str:
        from app.routes.plans import _plan_scene, _save
        from camtrack.replan import replan

        row = self.store.get_plan(plan_id)
        if row is None:
            raise KeyError(f"plan {plan_id} is gone")
        plan = Plan.from_dict(orjson.loads(row.doc))
        scene = _plan_scene(row, plan, self.catalog)
        w = Weights.from_dict({**plan.weights.to_dict(), **weights})
        scene_doc = None if row.scene_doc is None else orjson.loads(row.scene_doc)
        dt = plan.params.time_step
        k0 = int(round((from_t - float(plan.t[0])) / dt)) if plan.n else 0
        from_t = float(plan.t[min(max(k0, 0), max(plan.n - 2, 0))]) if plan.n else 0.0
        t_start = time.perf_counter()
        self.g_replan_note.content = f"Replanning from t = {from_t:.1f} s…"

        def work(deadline: float) -> tuple[str, bytes]:
            new = replan(scene, plan, from_t, weights=w, deadline=deadline)
            if new.status == "timeout":
                raise TimeoutError(new.failure.message if new.failure else "planning deadline passed")
            return _save(self.store, new, scene_id=row.scene_id, scene_doc=scene_doc, parent_id=row.id,
                         from_t=from_t)

        if self.loop is not None and self.loop.is_running():
            saved = asyncio.run_coroutine_threadsafe(self.pool.run(work), self.loop).result(
                timeout=self.settings.plan_deadline_s + 30)
        else:
            saved = work(time.monotonic() + self.settings.plan_deadline_s)
        new_id = saved[0]
        self.bus.publish("plan_created", id=new_id, scene_id=row.scene_id, source="viewer", parent_id=row.id)
        self.submit_show(new_id).result(timeout=30)
        ms = (time.perf_counter() - t_start) * 1000
        self.g_replan_note.content = f"Replanned from t = {from_t:.1f} s in {ms:.0f} ms (plan `{new_id}`)."
        return new_id
