"""One browser's viewer panel (each client has its own: ``client.gui``).

- a status line (scene, plan, status, cost) and the plan's own note (replanned from ...);
- "Through the camera";
- Playback: play / pause, time scrub, speed (this session's clock);
- Show: cones, paths, frustum, obstacles;
- Tuning: the weight sliders and "Replan from here", which replan the rest of the tour
  *from the current time* (the page's sliders replan the whole tour);
- Export: links to the plan's downloads.

Each control's callback sits beside it and calls :class:`Controls`. The viewer writes
values with ``show_playback`` / ``show_plan``; while it does, ``syncing`` is set and the
callbacks ignore the echo. Every user string goes through :func:`~app.viewer.text.md_text`.
"""

from __future__ import annotations

from typing import Any, Protocol

from app.viewer.text import md_text
from camtrack.export.scene3d import LAYERS
from camtrack.plan import Plan
from camtrack.scene import Scene

__all__ = ["ClientGui", "Controls", "WEIGHT_SLIDERS", "api_base"]

#: (weight, slider maximum, initial value)
WEIGHT_SLIDERS = (("time", 2000.0, 1000.0), ("direction", 1000.0, 0.0), ("distance", 1000.0, 100.0),
                  ("movement", 1000.0, 0.0))
TUNING_HINT = ("These sliders **replan from the current time**: the tour before it stays as it is "
               "(the page's sliders replan the whole tour).")


class Controls(Protocol):
    """What a client's panel asks of the viewer."""

    def toggle_play(self, view: Any) -> None: ...

    def scrub(self, view: Any, *, t: float | None = None, speed: float | None = None) -> None: ...

    def request_replan(self, view: Any) -> None: ...

    def set_through_camera(self, view: Any, on: bool) -> None: ...

    def set_layers(self, view: Any) -> None: ...


def api_base(settings: Any) -> str:
    """The API's address as a browser beside the viewer reaches it."""
    host = settings.host if settings.host not in ("0.0.0.0", "::", "") else "localhost"
    return f"http://{host}:{settings.port}"


class ClientGui:
    """The panel's controls, built into ``client.gui`` at once; ``view`` is passed back to
    the controls' callbacks."""

    def __init__(self, client: Any, controls: Controls, view: Any, *, speed: float) -> None:
        gui = client.gui
        self.syncing = False
        self.status = gui.add_markdown("Waiting for a plan: open the page and pick a scene.")
        self.plan_note = gui.add_markdown("")
        self.through = gui.add_checkbox("Through the camera", initial_value=False,
                                        hint="See the tour through the planned camera (eye height 1.6). "
                                             "Drag to look around; following resumes after 1.5 s.")
        with gui.add_folder("Playback"):
            self.play = gui.add_button("Play", hint="Play / pause the tour")
            self.time = gui.add_slider("Time (s)", min=0.0, max=1.0, step=0.1, initial_value=0.0)
            self.speed = gui.add_slider("Speed (x)", min=0.25, max=16.0, step=0.25, initial_value=speed)
        with gui.add_folder("Show", expand_by_default=False):
            self.layers = {name: gui.add_checkbox(name.capitalize(), initial_value=True) for name in LAYERS}
        with gui.add_folder("Tuning: replans from now", expand_by_default=False):
            gui.add_markdown(TUNING_HINT)
            self.weights = {name: gui.add_slider(name.capitalize(), min=0.0, max=mx, step=1.0, initial_value=v)
                            for name, mx, v in WEIGHT_SLIDERS}
            self.replan = gui.add_button("Replan from here",
                                         hint="Replan the rest of the tour from the current time with these weights")
            self.replan_note = gui.add_markdown("")
        with gui.add_folder("Export", expand_by_default=False):
            self.export = gui.add_markdown("No plan yet.")
        self._connect(controls, view)

    def _connect(self, controls: Controls, view: Any) -> None:
        def by_user(ev: Any) -> bool:  # the browser's change, not the viewer's own write
            return ev.client is not None and not self.syncing

        @self.play.on_click
        def _(ev: Any) -> None:
            controls.toggle_play(view)

        @self.time.on_update
        def _(ev: Any) -> None:
            if by_user(ev):
                controls.scrub(view, t=float(ev.target.value))

        @self.speed.on_update
        def _(ev: Any) -> None:
            if by_user(ev):
                controls.scrub(view, speed=float(ev.target.value))

        @self.through.on_update
        def _(ev: Any) -> None:
            controls.set_through_camera(view, bool(ev.target.value))

        for box in self.layers.values():
            @box.on_update
            def _(ev: Any) -> None:
                controls.set_layers(view)

        for slider in self.weights.values():
            @slider.on_update
            def _(ev: Any) -> None:
                if by_user(ev):
                    controls.request_replan(view)

        @self.replan.on_click
        def _(ev: Any) -> None:
            controls.request_replan(view)

    # -- reading and drawing --------------------------------------------------------------
    def weight_values(self) -> dict[str, float]:
        return {name: float(s.value) for name, s in self.weights.items()}

    def layer_values(self) -> dict[str, bool]:
        return {name: bool(b.value) for name, b in self.layers.items()}

    def note(self, text: str) -> None:
        """The line under "Replan from here" (viewer text, already safe)."""
        self.replan_note.content = text

    def show_playback(self, t: float, playing: bool, speed: float) -> None:
        self.syncing = True
        try:
            self.play.label = "Pause" if playing else "Play"
            self.time.value = round(t, 1)
            self.speed.value = speed
        finally:
            self.syncing = False

    def show_plan(self, plan: Plan | None, plan_id: str | None, scene: Scene | None, api: str, *,
                  replanned_from: dict | None = None, reason: str = "") -> None:
        """The status line, the plan's note, the time range, the plan's weights and the
        export links (``api``: the API's base address, :func:`api_base`)."""
        name = md_text(scene.name) if scene else ""
        self.syncing = True
        try:
            if plan is None:
                if reason == "cleared":
                    self.status.content = f"**{name}**: no plan for the current inputs (the page says why)."
                else:
                    self.status.content = (f"**{name}**: no plan yet: open the page to plan a tour." if name
                                           else "Waiting for a plan: open the page and pick a scene.")
                self.plan_note.content = ""
                self.export.content = "No plan yet."
                return
            t0 = float(plan.t[0]) if plan.n else 0.0
            t1 = float(plan.t[-1]) if plan.n > 1 else t0 + 1.0
            self.time.min, self.time.max = t0, t1
            for wname, slider in self.weights.items():
                slider.value = float(min(getattr(plan.weights, wname), slider.max))
            st = plan.stats
            line = (f"**{name}** · plan `{plan_id}` · **{plan.status}** · "
                    f"{plan.n} samples · cost {st.cost:.1f} · camera path {st.camera_path_length:.1f}")
            if plan.failure is not None and plan.status != "ok":
                line += f"  \n⚠ {md_text(plan.failure.message, 400)}"
            self.status.content = line
            note = ""
            if replanned_from:
                note = (f"Replanned from t = {float(replanned_from.get('from_t') or 0):.1f} s of plan "
                        f"`{replanned_from.get('plan_id')}`.")
            for f in plan.fitted:
                unit = f" {f.get('unit')}" if f.get("unit") else ""
                note = (note + "  \n" if note else "") + md_text(
                    f"{f.get('param')} fitted to {f.get('value'):g}{unit} (the default {f.get('default'):g}{unit} "
                    "cannot follow this tour).", 200)
            if reason.startswith("follow"):
                note = (note + "  \n" if note else "") + "Watching another session (read only)."
            self.plan_note.content = note
            base = f"{api}/api/plans/{plan_id}"
            self.export.content = "  \n".join([
                f"[Animated 3D tour (HTML)]({base}/export?format=html)",
                f"[Video through the camera (MP4)]({base}/export?format=mp4)",
                f"[glTF 2.0 for Blender / Unity / three.js]({base}/export?format=gltf)",
                f"[CSV (units in the header)]({base}/export?format=csv) · [Plan JSON]({base}/export?format=json)"])
        finally:
            self.syncing = False
