"""The viewer's shared GUI panel (every browser sees the same one).

- a status line (scene, plan, status, cost);
- Playback: play / pause, time scrub, speed;
- Live tuning: the four weight sliders and "Replan from here" (a weight change replans too);
- Export: links to the animated tour (HTML) and the plan's JSON.

Each control's callback sits beside it and calls the viewer (:class:`Controls`). The
viewer writes values with ``show_playback`` / ``show_plan``; while it does, ``syncing`` is
set and the callbacks ignore the echo.
"""

from __future__ import annotations

from typing import Any, Protocol

from camtrack.plan import Plan
from camtrack.scene import Scene

__all__ = ["Controls", "ViewerGui", "api_base"]

#: (weight, slider maximum, initial value)
WEIGHT_SLIDERS = (("time", 2000.0, 1000.0), ("direction", 1000.0, 0.0), ("distance", 1000.0, 100.0),
                  ("movement", 1000.0, 0.0))


class Controls(Protocol):
    """What the GUI asks of the viewer."""

    def toggle_play(self) -> None: ...

    def set_playback(self, *, t: float | None = None, playing: bool | None = None, speed: float | None = None,
                     reason: str = "page") -> dict: ...

    def request_replan(self, *, client: Any = None) -> None: ...


def api_base(settings: Any) -> str:
    """The API's address as a browser beside the viewer reaches it."""
    host = settings.host if settings.host not in ("0.0.0.0", "::", "") else "localhost"
    return f"http://{host}:{settings.port}"


class ViewerGui:
    """The panel's controls, built into ``server.gui`` at once."""

    def __init__(self, server: Any, controls: Controls, *, speed: float) -> None:
        gui = server.gui
        self.syncing = False
        self.status = gui.add_markdown("Waiting for a plan: open the page and pick a scene.")
        with gui.add_folder("Playback"):
            self.play = gui.add_button("Play", icon=None, hint="Play / pause the tour (all browsers)")
            self.time = gui.add_slider("Time (s)", min=0.0, max=1.0, step=0.1, initial_value=0.0)
            self.speed = gui.add_slider("Speed (x)", min=0.25, max=16.0, step=0.25, initial_value=speed)
        with gui.add_folder("Live tuning"):
            self.weights = {name: gui.add_slider(name.capitalize(), min=0.0, max=mx, step=1.0, initial_value=v)
                            for name, mx, v in WEIGHT_SLIDERS}
            self.replan = gui.add_button("Replan from here",
                                         hint="Replan the rest of the tour from the current time with these weights")
            self.replan_note = gui.add_markdown("")
        with gui.add_folder("Export", expand_by_default=False):
            self.export = gui.add_markdown("No plan yet.")
        self._connect(controls)

    def _connect(self, controls: Controls) -> None:
        def by_user(ev: Any) -> bool:  # a browser's change, not the viewer's own write
            return ev.client is not None and not self.syncing

        @self.play.on_click
        def _(ev: Any) -> None:
            controls.toggle_play()

        @self.time.on_update
        def _(ev: Any) -> None:
            if by_user(ev):
                controls.set_playback(t=float(ev.target.value), reason="viewer")

        @self.speed.on_update
        def _(ev: Any) -> None:
            if by_user(ev):
                controls.set_playback(speed=float(ev.target.value), reason="viewer")

        for slider in self.weights.values():
            @slider.on_update
            def _(ev: Any) -> None:
                if by_user(ev):
                    controls.request_replan(client=ev.client)

        @self.replan.on_click
        def _(ev: Any) -> None:
            controls.request_replan(client=ev.client)

    # -- reading and drawing --------------------------------------------------------------
    def weight_values(self) -> dict[str, float]:
        return {name: float(s.value) for name, s in self.weights.items()}

    def note(self, text: str) -> None:
        """The line under "Replan from here"."""
        self.replan_note.content = text

    def show_playback(self, t: float, playing: bool, speed: float) -> None:
        self.syncing = True
        try:
            self.play.label = "Pause" if playing else "Play"
            self.time.value = round(t, 1)
            self.speed.value = speed
        finally:
            self.syncing = False

    def show_plan(self, plan: Plan | None, plan_id: str | None, scene: Scene | None, api: str) -> None:
        """The status line, the time range, the plan's weights and the export links
        (``api``: the API's base address, :func:`api_base`)."""
        name = scene.name if scene else ""
        self.syncing = True
        try:
            if plan is None:
                self.status.content = f"**{name}**: no plan yet: open the page to plan a tour."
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
                line += f"  \n⚠ {plan.failure.message}"
            self.status.content = line
            self.export.content = (f"[Download the animated tour (HTML)]({api}/api/plans/{plan_id}/tour.html)  \n"
                                   f"[Plan JSON]({api}/api/plans/{plan_id}/export)")
        finally:
            self.syncing = False
