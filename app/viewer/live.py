"""The live 3D viewer: a viser server beside the API (started in the app's lifespan).

One :class:`Viewer` per app. Each browser tab's page works in its own session, and the
viewer keeps one *channel* per session (``app/viewer/channels.py``): the plan it shows and
its playback clock. Every viewer client is bound to one channel, named in its websocket
URL (``?session=<id>``; none: the ``latest`` channel), and gets its own scene
(``client.scene``), panel (``app/viewer/gui.py``) and camera mode
(``app/viewer/follow.py``): so a plan made in one tab, or through the API, never takes
over another tab's viewer. A session may *watch* another channel (``follow``).

- Plans made through the API without a session are shown on the ``api`` channel (and on
  ``latest``); a page shows its own plans with ``POST /api/viewer/show`` once its newest
  request has answered, so a superseded request never flashes up.
- When the service has an API key, a client must bring a token
  (``app/viewer/auth.py``) or it gets nothing and is disconnected.

Plans are drawn on the viewer's own thread (:meth:`Viewer.submit_show`), one client at a
time under that client's lock, which the animation's poses take too; :meth:`Viewer.stop`
ends that thread before it stops the server, so nothing is drawn once the server stops. The server binds ``host=self.settings.host``.
"""

from __future__ import annotations

import asyncio
import logging
import threading
import time
from collections import defaultdict
from collections.abc import Coroutine
from concurrent.futures import Future, ThreadPoolExecutor
from typing import Any, TypeVar

import orjson

from app.errors import PlanNotFound
from app.events import EventBus
from app.service import PlanOptions, PlanService, StoredPlan
from app.viewer.auth import ViewerTokens, connection_of, disconnect
from app.viewer.channels import API, LATEST, Channel, Channels, Shown
from app.viewer.clients import ClientView
from app.viewer.clock import Ticker
from app.viewer.gui import ClientGui, api_base
from app.viewer.replanner import Replanner, ReplanJob, replan_time
from app.viewer.text import plain
from camtrack.export.pose import pose_at
from camtrack.export.scene3d import CAMERA_COLOUR
from camtrack.scene import Scene

__all__ = ["Shown", "Viewer"]

log = logging.getLogger(__name__)

T = TypeVar("T")


def _scene_key(stored: StoredPlan) -> str:
    assert stored.scene is not None
    if stored.row.scene_doc is not None:
        return "inline:" + stored.scene.sha256
    return _catalog_key(stored.scene_id, stored.scene)


def _catalog_key(scene_id: str, scene: Scene) -> str:
    """The drawn-scene key of the catalogue's scene ``scene_id``."""
    return f"id:{scene_id}:{scene.sha256}"


class Viewer:
    """The app's viewer: a viser server, its channels, clients and playback clocks."""

    def __init__(self, settings: Any, service: PlanService, bus: EventBus) -> None:
        self.settings, self.service, self.bus = settings, service, bus
        self.server: Any = None
        self.loop: asyncio.AbstractEventLoop | None = None
        self.channels = Channels()
        self.tokens = ViewerTokens()
        self.views: dict[int, ClientView] = {}
        self._draw_lock = threading.RLock()
        self._executor = ThreadPoolExecutor(max_workers=1, thread_name_prefix="camtrack-viewer")
        self._stop = threading.Event()
        self._ticker = Ticker(self._tick, self._stop)
        self._replanners: dict[str, Replanner] = {}
        self._unlisten: Any = None

    # -- lifecycle ------------------------------------------------------------------------
    @property
    def port(self) -> int | None:
        return None if self.server is None else int(self.server.get_port())

    @property
    def auth_required(self) -> bool:
        return self.settings.api_key is not None

    @property
    def shown(self) -> Shown:
        """What the ``latest`` channel shows."""
        return self.channels.get(LATEST).shown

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
        self.server.on_client_connect(self._on_connect)
        self.server.on_client_disconnect(self._on_disconnect)
        self._unlisten = self.bus.listen(self._on_event)
        first = next(iter(self.service.catalog.bundled), None)
        if first is not None:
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

    # -- clients ----------------------------------------------------------------------------
    def _on_connect(self, client: Any) -> None:
        conn = connection_of(self.server, client.client_id)
        if self.auth_required and not self.tokens.check(conn.token, conn.session):
            log.info("viewer: client %s refused (no valid token)", client.client_id)
            disconnect(self.server, client.client_id, "a viewer token is required")
            return
        key = conn.session or LATEST
        ch = self.channels.get(key)
        view = ClientView(client, key, conn.embedded)
        view.gui = ClientGui(client, self, view, speed=ch.clock.speed)
        view.follow.watch_user(client)
        if conn.embedded:
            try:
                client.gui.main_panel.minimize()  # collapsed beside the page; the user can open it
            except Exception:  # noqa: BLE001 - a cosmetic command
                log.debug("viewer: cannot minimise the panel", exc_info=True)
        with self._draw_lock:
            self.views[client.client_id] = view
        self._executor.submit(self._draw_view_safe, view)

    def _on_disconnect(self, client: Any) -> None:
        with self._draw_lock:
            self.views.pop(client.client_id, None)

    def _views_of(self, key: str) -> list[ClientView]:
        with self._draw_lock:
            return [v for v in self.views.values() if v.key == key]

    def _draw_view_safe(self, view: ClientView) -> None:
        ch = self.channels.get(view.key)
        if view.id not in self.views:
            return
        self._draw_views([view], ch.shown, ch.clock.t)
        self._sync_playback(ch, [view])

    def _draw_views(self, views: list[ClientView], shown: Shown, t: float) -> None:
        """Draw ``shown`` for each view, one view at a time (each under its own lock, so the
        animation of the others goes on meanwhile)."""
        api = api_base(self.settings)
        for v in views:
            with v.lock:
                if not self._live():
                    return
                try:
                    v.draw(shown, t, api)
                except Exception:  # noqa: BLE001 - one client's failure (gone mid-draw) is not the others'
                    log.warning("viewer: drawing for client %s failed", v.id, exc_info=True)

    # -- state and playback -----------------------------------------------------------------
    def state(self, key: str = LATEST) -> dict:
        """``{session, plan_id, scene_id, t, t_end, playing, speed, rev, watch, clients}``."""
        ch = self.channels.get(key)
        with ch.clock.lock:
            return {"session": key, "plan_id": ch.shown.plan_id, "scene_id": ch.shown.scene_id,
                    **ch.clock.snapshot(), "watch": ch.watch, "clients": len(self._views_of(key))}

    def _publish_state(self, key: str, reason: str) -> None:
        self.bus.publish("state", reason=reason, **self.state(key))

    def set_playback(self, key: str = LATEST, *, t: float | None = None, playing: bool | None = None,
                     speed: float | None = None, reason: str = "page") -> dict:
        """Scrub, play / pause or change the speed of a channel; returns its state."""
        ch = self.channels.get(key)
        ch.clock.set(t=t, playing=playing, speed=speed)
        self._sync_playback(ch)
        self._publish_state(key, reason)
        return self.state(key)

    def _sync_playback(self, ch: Channel, views: list[ClientView] | None = None) -> None:
        if not self._live():
            return
        with ch.clock.lock:
            t, playing, speed = ch.clock.t, ch.clock.playing, ch.clock.speed
        for v in views if views is not None else self._views_of(ch.key):
            if v.gui is not None:
                v.gui.show_playback(t, playing, speed)

    # Controls (a client's panel) -------------------------------------------------------------
    def toggle_play(self, view: ClientView) -> None:
        ch = self.channels.get(view.key)
        self.set_playback(view.key, playing=not ch.clock.playing, reason="viewer")

    def scrub(self, view: ClientView, *, t: float | None = None, speed: float | None = None) -> None:
        self.set_playback(view.key, t=t, speed=speed, reason="viewer")

    def set_through_camera(self, view: ClientView, on: bool) -> None:
        ch = self.channels.get(view.key)
        with view.lock:
            view.follow.set(view.client, on, ch.shown.scene)
            view.apply_layers()
        ch.clock.dirty = True

    def set_layers(self, view: ClientView) -> None:
        with view.lock:
            view.apply_layers()

    # -- showing plans -------------------------------------------------------------------------
    def _on_event(self, event: dict) -> None:
        if (event.get("type") == "plan_created" and event.get("session") is None
                and event.get("source") in ("api", None)):
            self._executor.submit(self._show_safe, event["id"], API, "api")

    def submit_show(self, plan_id: str, key: str = LATEST, reason: str = "page") -> Future:
        """:meth:`show` on the viewer's thread; returns a concurrent Future."""
        return self._executor.submit(self.show, plan_id, key=key, reason=reason)

    def show(self, plan_id: str, *, key: str = LATEST, reason: str = "page", keep_time: bool = True) -> dict:
        """Show a stored plan on channel ``key`` (and on ``latest``, and on the channels
        that watch them); called on the viewer's own thread. Keeps the playback time
        (clamped) when the plan is on the scene already shown and ``keep_time``; raises
        :class:`PlanNotFound` for an unknown plan or one whose scene is gone."""
        stored = self.service.load(plan_id)
        if stored.scene is None:
            raise PlanNotFound(plan_id)
        done: set[str] = set()
        queue = [(key, reason)] + ([(LATEST, reason)] if key != LATEST else [])
        while queue:
            k, why = queue.pop(0)
            if k in done:
                continue
            done.add(k)
            self._apply(self.channels.get(k), stored, why, keep_time)
            queue += [(w.key, "follow") for w in self.channels.watchers(k)]
        return self.state(key)

    def _apply(self, ch: Channel, stored: StoredPlan, reason: str, keep_time: bool) -> None:
        plan, scene, scene_key = stored.plan, stored.scene, _scene_key(stored)
        replanned = orjson.loads(stored.row.doc).get("replanned_from") if stored.row.parent_id else None
        if not self._live():
            return
        with ch.clock.lock:
            same_scene = scene_key == ch.shown.scene_key
            ch.shown = shown = Shown(stored.id, stored.scene_id, scene_key, plan, scene, replanned, reason)
            t0 = float(plan.t[0]) if plan.n else 0.0
            t_end = float(plan.t[-1]) if plan.n else 0.0
            t = ch.clock.load(t0, t_end, plan.n, keep_time=keep_time and same_scene)
        self._draw_views(self._views_of(ch.key), shown, t)
        self._sync_playback(ch)
        self._publish_state(ch.key, reason)

    def clear(self, key: str, scene_id: str | None = None) -> Future:
        """Channel ``key`` shows no plan (its inputs have no plan: the page says why): its
        scene alone, or the catalogue's scene ``scene_id`` when given (a scene the session's
        page has just uploaded and plans on next; an unknown id keeps the scene)."""

        def run() -> None:
            ch = self.channels.get(key)
            if not self._live():
                return
            scene = self.service.catalog.get(scene_id) if scene_id is not None else None
            with ch.clock.lock:
                old = ch.shown
                sid, skey, drawn = ((scene_id, _catalog_key(scene_id, scene), scene) if scene is not None
                                    else (old.scene_id, old.scene_key, old.scene))
                ch.shown = shown = Shown(None, sid, skey, None, drawn, None, "cleared")
                ch.clock.load(0.0, 0.0, 0, keep_time=False)
            self._draw_views(self._views_of(key), shown, 0.0)
            self._publish_state(key, "cleared")

        return self._executor.submit(run)

    def _show_safe(self, plan_id: str, key: str = LATEST, reason: str = "api") -> None:
        try:
            self.show(plan_id, key=key, reason=reason)
        except Exception:  # noqa: BLE001
            log.exception("viewer: cannot show plan %s", plan_id)

    def _show_scene_safe(self, scene_id: str) -> None:
        """Before any plan: the channels that show nothing show a catalogue scene alone."""
        scene = self.service.catalog.get(scene_id)
        if scene is None:
            return
        for key in (API, LATEST):
            ch = self.channels.get(key)
            with ch.clock.lock:
                if ch.shown.plan is None:
                    ch.shown = Shown(None, scene_id, _catalog_key(scene_id, scene), None, scene)

    def follow(self, key: str, target: str | None) -> dict:
        """Channel ``key`` watches ``target`` (``"api"``, ``"latest"``, another session's
        watch id; None: stop) and shows what it shows now."""
        ch = self.channels.get(key)
        resolved = self._resolve_watch(target)
        ch.watch = resolved
        watched = None
        if resolved is not None:
            watched = self.channels.get(resolved).shown.plan_id
            if watched is not None:
                self.submit_show_to(key, watched)
        self._publish_state(key, "follow")
        return {**self.state(key), "watched_plan_id": watched}

    def submit_show_to(self, key: str, plan_id: str) -> Future:
        def run() -> None:
            try:
                self._apply(self.channels.get(key), self.service.load(plan_id), "follow", False)
            except Exception:  # noqa: BLE001
                log.exception("viewer: cannot mirror plan %s", plan_id)

        return self._executor.submit(run)

    def _resolve_watch(self, target: str | None) -> str | None:
        if target in (None, ""):
            return None
        if target in (API, LATEST):
            return target
        for ch in self.channels.all():
            if ch.key not in (API, LATEST) and self.tokens.watch_id(ch.key) == target:
                return ch.key
        raise PlanNotFound(f"session {target}")

    def sessions(self, own: str | None) -> list[dict]:
        """The channels one may follow: ``api``, ``latest`` and the sessions showing a plan
        (by their public watch id, never their session id)."""
        out = []
        for ch in self.channels.all():
            if ch.shown.plan_id is None or ch.key == own:
                continue
            public = ch.key if ch.key in (API, LATEST) else self.tokens.watch_id(ch.key)
            scene = ch.shown.scene
            out.append({"id": public, "kind": ch.key if ch.key in (API, LATEST) else "session",
                        "plan_id": ch.shown.plan_id, "scene_id": ch.shown.scene_id,
                        "scene_name": scene.name if scene is not None else None,
                        "clients": len(self._views_of(ch.key))})
        return out

    # -- animation (the clock's thread) -------------------------------------------------------
    def _tick(self, elapsed: float) -> None:
        by_key: dict[str, list[ClientView]] = defaultdict(list)
        with self._draw_lock:
            for v in self.views.values():
                by_key[v.key].append(v)
        now = time.monotonic()
        for ch in self.channels.all():
            with ch.clock.lock:
                shown = ch.shown
                if shown.plan is None or shown.plan.n == 0:
                    continue
                t, dirty, ended = ch.clock.advance(elapsed)
            views = by_key.get(ch.key, [])
            if views:
                ch.touched = now
                if dirty:
                    pose = pose_at(shown.plan, t)
                    for v in views:
                        if not v.lock.acquire(timeout=0.02):
                            continue  # being drawn: it gets the pose with its plan
                        try:
                            if self._live():  # a view still on the previous plan moves on too
                                v.pose(pose)
                        finally:
                            v.lock.release()
            if ended or (dirty and views and now - ch.last_sync > 0.1):
                ch.last_sync = now
                self._sync_playback(ch, views)
            if ended:
                self._publish_state(ch.key, "ended")

    # -- replanning from the viewer -------------------------------------------------------------
    def request_replan(self, view: ClientView) -> None:
        """Replan the channel's plan from its current time with the client's weights (newest wins)."""
        ch = self.channels.get(view.key)
        with ch.clock.lock:
            shown, t = ch.shown, ch.clock.t
        if shown.plan is None or shown.plan_id is None or view.gui is None:
            return
        job = ReplanJob(shown.plan_id, shown.plan, t, view.gui.weight_values(), view.client, view.key)
        self._replanners.setdefault(view.key, Replanner(self._replan, self._replan_failed)).submit(job)

    def replan_now(self, plan_id: str, from_t: float, weights: dict, key: str = LATEST) -> str:
        """Replan synchronously, as "Replan from here" does; returns the new plan's id."""
        shown = self.channels.get(key).shown
        plan = shown.plan if shown.plan_id == plan_id and shown.plan is not None else self.service.load(plan_id).plan
        return self._replan(ReplanJob(plan_id, plan, from_t, dict(weights), key=key))

    def _note(self, key: str, text: str) -> None:
        for v in self._views_of(key):
            if v.gui is not None:
                v.gui.note(text)

    def _replan(self, job: ReplanJob) -> str:
        from_t = replan_time(job.plan, job.t)
        started = time.perf_counter()
        self._note(job.key, f"Replanning from t = {from_t:.1f} s…")
        session = None if job.key in (API, LATEST) else job.key
        opts = PlanOptions(source="viewer", session=session)
        saved = self._on_loop(self.service.replan(job.plan_id, from_t, weights=job.weights, options=opts))
        self.submit_show(saved.id, job.key, "viewer").result(timeout=30)
        ms = (time.perf_counter() - started) * 1000
        self._note(job.key, f"Replanned from t = {from_t:.1f} s in {ms:.0f} ms (plan `{saved.id}`).")
        return saved.id

    def _on_loop(self, coro: Coroutine[Any, Any, T]) -> T:
        """Run a service coroutine on the app's loop (its planning pool lives there) and
        wait; without a running app loop, on a loop of this thread's own."""
        if self.loop is not None and self.loop.is_running():
            return asyncio.run_coroutine_threadsafe(coro, self.loop).result(timeout=self.settings.plan_deadline_s + 30)
        return asyncio.run(coro)

    def _replan_failed(self, job: ReplanJob, e: Exception) -> None:
        msg = plain(getattr(e, "message", None) or str(e) or type(e).__name__, 300)
        self._note(job.key, "Replan failed: see the notification.")
        if job.client is not None:
            try:
                job.client.add_notification("Replan failed", msg, color="red", auto_close_seconds=6.0)
            except Exception:  # noqa: BLE001
                pass
