"""The live 3D viewer: a viser server beside the API (started in the app's lifespan).

One :class:`Viewer` per app. It shows one plan at a time (:class:`Shown`) to every
connected browser and owns the shared playback clock that the page follows through
``GET /api/events``. It wires the pieces of this package:

- ``scene3d``: the scene and the plan drawn into the server;
- ``clock``: the playback clock and the 30 fps animation thread, which moves the nodes
  inside ``server.atomic()`` and drives the followers' cameras;
- ``gui``: the shared panel (playback, weight sliders, "Replan from here", export links);
- ``follow``: each browser's "Through the camera";
- ``replanner``: replans from the viewer, through the plan service (``app/service.py``).

Where the state lives: what is shown in :attr:`Viewer.shown` (replaced whole) and the
playback in :attr:`Viewer.clock`; both change under ``clock.lock``. Plans and scenes are
drawn one at a time on the viewer's own thread (:meth:`Viewer.submit_show`); that and the
animation's poses hold ``_draw_lock``, which :meth:`Viewer.stop` also takes, so nothing is
drawn once the server stops.

Plans the API makes without the page's client header (curl, scripts) are shown at once;
the page asks for its own plans with ``POST /api/viewer/show`` once its newest request
has answered, so a superseded request never flashes up in the viewer.
"""

from __future__ import annotations

import asyncio
import dataclasses
import logging
import math
import threading
import time
from collections.abc import Coroutine
from concurrent.futures import Future, ThreadPoolExecutor
from dataclasses import dataclass
from typing import Any, TypeVar

from app.errors import PlanNotFound
from app.events import EventBus
from app.service import PlanService, StoredPlan
from app.viewer.clock import PlaybackClock, Ticker
from app.viewer.follow import Followers, Lens
from app.viewer.gui import ViewerGui, api_base
from app.viewer.pose import pose_at
from app.viewer.replanner import Replanner, ReplanJob, replan_time
from app.viewer.scene3d import (CAMERA_COLOUR, PlanNodes, apply_pose, build_plan, build_scene, overview_camera,
                                scene_scale)
from camtrack.plan import Plan
from camtrack.scene import Scene

__all__ = ["Shown", "Viewer"]

log = logging.getLogger(__name__)

T = TypeVar("T")


@dataclass(frozen=True)
class Shown:
    """What the viewer shows: a stored plan (or, before the first, just a scene)."""

    plan_id: str | None = None
    scene_id: str | None = None
    scene_key: str | None = None  # the drawn scene: a new plan on the same key keeps it
    plan: Plan | None = None
    scene: Scene | None = None
    nodes: PlanNodes | None = None


def _scene_key(stored: StoredPlan) -> str:
    assert stored.scene is not None
    if stored.row.scene_doc is not None:
        return "inline:" + stored.scene.sha256
    return f"id:{stored.scene_id}:{stored.scene.sha256}"


class Viewer:
    """The app's viewer: a viser server, its GUI, the shown plan and the playback clock."""

    def __init__(self, settings: Any, service: PlanService, bus: EventBus) -> None:
        self.settings, self.service, self.bus = settings, service, bus
        self.server: Any = None
        self.loop: asyncio.AbstractEventLoop | None = None
        self.shown = Shown()
        self.clock = PlaybackClock()
        self.gui: ViewerGui | None = None
        self.followers = Followers(lambda: self.shown.scene)
        self._draw_lock = threading.Lock()
        self._executor = ThreadPoolExecutor(max_workers=1, thread_name_prefix="camtrack-viewer")
        self._stop = threading.Event()
        self._ticker = Ticker(self._tick, self._stop)
        self._replanner = Replanner(self._replan, self._replan_failed)
        self._unlisten: Any = None
        self._last_slider = 0.0

    # -- lifecycle ------------------------------------------------------------------------
    @property
    def port(self) -> int | None:
        return None if self.server is None else int(self.server.get_port())

    def start(self, loop: asyncio.AbstractEventLoop | None = None) -> None:
        """Serve on ``settings.viewer_port``; ``loop``: the app's event loop, where the
        viewer's replans run (through the planning pool)."""
        # viser takes ~0.25 s to import: a service with the viewer off never loads it
        import viser

        self.loop = loop
        self.server = viser.ViserServer(host=self.settings.host, port=self.settings.viewer_port, verbose=False)
        self.server.gui.configure_theme(control_width="medium", dark_mode=False,
                                        show_logo=False, show_share_button=False, brand_color=CAMERA_COLOUR)
        self.server.scene.set_up_direction("+z")
        self.gui = ViewerGui(self.server, self, speed=self.clock.speed)
        self.server.on_client_connect(self.followers.connect)
        self.server.on_client_disconnect(self.followers.disconnect)
        self._unlisten = self.bus.listen(self._on_event)
        first = next(iter(self.service.catalog.bundled), None)
        try:
            newest = self.service.newest_plan_id()
        except Exception:  # noqa: BLE001 - an unreadable store must not stop the service
            newest = None
        if newest is not None:
            self._executor.submit(self._show_safe, newest)
        elif first is not None:
            self._executor.submit(self._show_scene_safe, first)
        self._ticker.start()

    def stop(self) -> None:
        self._stop.set()
        if self._unlisten:
            self._unlisten()
        self._ticker.join(timeout=2)
        self._executor.shutdown(wait=True, cancel_futures=True)  # no scene updates after the server stops
        with self._draw_lock:
            server, self.server = self.server, None
        if server is not None:
            server.stop()

    def _live(self) -> bool:
        return self.server is not None and not self._stop.is_set()

    # -- state and playback -----------------------------------------------------------------
    def state(self) -> dict:
        """``{plan_id, scene_id, t, t_end, playing, speed, rev}``."""
        with self.clock.lock:
            return {"plan_id": self.shown.plan_id, "scene_id": self.shown.scene_id, **self.clock.snapshot()}

    def _publish_state(self, reason: str) -> None:
        self.bus.publish("state", reason=reason, **self.state())

    def set_playback(self, *, t: float | None = None, playing: bool | None = None, speed: float | None = None,
                     reason: str = "page") -> dict:
        """Scrub, play / pause or change the speed for every browser; returns the state."""
        self.clock.set(t=t, playing=playing, speed=speed)
        self._sync_playback()
        self._publish_state(reason)
        return self.state()

    def toggle_play(self) -> None:
        self.set_playback(playing=not self.clock.playing, reason="viewer")

    # -- showing plans -------------------------------------------------------------------------
    def _on_event(self, event: dict) -> None:
        if event.get("type") == "plan_created" and event.get("source") in ("api", None):
            self._executor.submit(self._show_safe, event["id"])

    def submit_show(self, plan_id: str) -> Future:
        """:meth:`show` on the viewer's thread; returns a concurrent Future."""
        return self._executor.submit(self.show, plan_id)

    def show(self, plan_id: str, *, reason: str = "page", keep_time: bool = True) -> dict:
        """Show a stored plan in every browser (called on the viewer's own thread).

        Keeps the playback time (clamped) when the plan is on the scene already shown and
        ``keep_time``; raises :class:`PlanNotFound` for an unknown plan or one whose scene
        is gone.
        """
        stored = self.service.load(plan_id)
        if stored.scene is None:
            raise PlanNotFound(plan_id)
        plan, scene, key = stored.plan, stored.scene, _scene_key(stored)
        with self._draw_lock:
            if not self._live():
                return self.state()
            with self.server.atomic():
                if key != self.shown.scene_key:
                    self._draw_scene(scene, move_clients=True)
                nodes = build_plan(self.server, scene, plan)
                with self.clock.lock:
                    same_scene = key == self.shown.scene_key
                    self.shown = Shown(plan_id, stored.scene_id, key, plan, scene, nodes)
                    t0 = float(plan.t[0]) if plan.n else 0.0
                    t_end = float(plan.t[-1]) if plan.n else 0.0
                    t = self.clock.load(t0, t_end, plan.n, keep_time=keep_time and same_scene)
                    if nodes is not None:
                        apply_pose(nodes, pose_at(plan, t))
                        self.clock.dirty = False
        self._sync_plan()
        self._publish_state(reason)
        return self.state()

    def _show_safe(self, plan_id: str, reason: str = "api") -> None:
        try:
            self.show(plan_id, reason=reason)
        except Exception:  # noqa: BLE001
            log.exception("viewer: cannot show plan %s", plan_id)

    def _show_scene_safe(self, scene_id: str) -> None:
        """Before any plan: draw a catalogue scene alone."""
        scene = self.service.catalog.get(scene_id)
        if scene is None or self.server is None:
            return
        with self._draw_lock:
            if not self._live():
                return
            self._draw_scene(scene, move_clients=False)
            with self.clock.lock:
                self.shown = dataclasses.replace(self.shown, scene=scene, scene_id=scene_id,
                                                 scene_key=f"id:{scene_id}:{scene.sha256}")
        self._sync_plan()

    def _draw_scene(self, scene: Scene, *, move_clients: bool) -> None:
        build_scene(self.server, scene)
        pos, look = overview_camera(scene)
        self.server.initial_camera.position = pos
        self.server.initial_camera.look_at = look
        if move_clients:
            for client in self.server.get_clients().values():
                with client.atomic():
                    client.camera.position = pos
                    client.camera.look_at = look

    # -- the GUI ------------------------------------------------------------------------------
    def _sync_playback(self) -> None:
        if not self._live() or self.gui is None:
            return
        with self.clock.lock:
            t, playing, speed = self.clock.t, self.clock.playing, self.clock.speed
        self.gui.show_playback(t, playing, speed)

    def _sync_plan(self) -> None:
        if not self._live() or self.gui is None:
            return
        shown = self.shown
        self.gui.show_plan(shown.plan, shown.plan_id, shown.scene, api_base(self.settings))
        if shown.plan is not None:
            self._sync_playback()

    def _note(self, text: str) -> None:
        if self.gui is not None:
            self.gui.note(text)

    # -- animation (the clock's thread) -------------------------------------------------------
    def _tick(self, elapsed: float) -> None:
        with self.clock.lock:
            shown = self.shown
            if shown.plan is None or shown.nodes is None or shown.plan.n == 0:
                return
            t, dirty, ended = self.clock.advance(elapsed)
        pose = pose_at(shown.plan, t)
        if dirty and self.server is not None:
            with self._draw_lock:
                if self.server is not None and self.shown.nodes is shown.nodes:
                    with self.server.atomic():
                        apply_pose(shown.nodes, pose)
        if self.server is not None:
            self.followers.follow(self.server.get_clients(), pose, self._lens)
        now = time.monotonic()
        if ended or (dirty and now - self._last_slider > 0.1):
            self._last_slider = now
            self._sync_playback()
        if ended:
            self._publish_state("ended")

    def _lens(self) -> Lens:
        shown = self.shown  # one snapshot: plan and scene together
        plan, scene = shown.plan, shown.scene
        scale = scene_scale(scene) if scene is not None else 1.0
        if plan is None:
            return Lens(scale=scale)
        return Lens(math.radians(plan.params.fov_half_angle_deg), plan.params.l_min, scale)

    # -- replanning from the viewer -------------------------------------------------------------
    def request_replan(self, *, client: Any = None) -> None:
        """Replan the shown plan from the current time with the GUI's weights (newest wins)."""
        with self.clock.lock:
            shown, t = self.shown, self.clock.t
        if shown.plan is None or shown.plan_id is None or self.gui is None:
            return
        self._replanner.submit(ReplanJob(shown.plan_id, shown.plan, t, self.gui.weight_values(), client))

    def replan_now(self, plan_id: str, from_t: float, weights: dict) -> str:
        """Replan synchronously, as "Replan from here" does; returns the new plan's id."""
        shown = self.shown
        plan = shown.plan if shown.plan_id == plan_id and shown.plan is not None else self.service.load(plan_id).plan
        return self._replan(ReplanJob(plan_id, plan, from_t, dict(weights)))

    def _replan(self, job: ReplanJob) -> str:
        from_t = replan_time(job.plan, job.t)
        started = time.perf_counter()
        self._note(f"Replanning from t = {from_t:.1f} s…")
        saved = self._on_loop(self.service.replan(job.plan_id, from_t, weights=job.weights, source="viewer"))
        self.submit_show(saved.id).result(timeout=30)
        ms = (time.perf_counter() - started) * 1000
        self._note(f"Replanned from t = {from_t:.1f} s in {ms:.0f} ms (plan `{saved.id}`).")
        return saved.id

    def _on_loop(self, coro: Coroutine[Any, Any, T]) -> T:
        """Run a service coroutine on the app's loop (its planning pool lives there) and
        wait; without a running app loop, on a loop of this thread's own."""
        if self.loop is not None and self.loop.is_running():
            return asyncio.run_coroutine_threadsafe(coro, self.loop).result(timeout=self.settings.plan_deadline_s + 30)
        return asyncio.run(coro)

    def _replan_failed(self, job: ReplanJob, e: Exception) -> None:
        msg = getattr(e, "message", None) or str(e) or type(e).__name__
        self._note(f"Replan failed: {msg}")
        if job.client is not None:
            try:
                job.client.add_notification("Replan failed", msg, color="red", auto_close_seconds=6.0)
            except Exception:  # noqa: BLE001
                pass
