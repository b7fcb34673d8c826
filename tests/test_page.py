"""The page in real headless Chromium (Debian's, driven by playwright) against a real server.

Loads ``/``, picks a scene, clicks three waypoints, moves a weight slider and checks that
a new plan arrived (status line and API), that the embedded viser client (this tab's own
session) holds the guide, camera and cone nodes, that the console stayed clean, and saves
non-blank screenshots to ``artifacts/``. Also measures slider change -> new plan drawn on
the 515-step paper case. The helpers here serve the other page tests (``test_page_*.py``).
"""

from __future__ import annotations

import statistics
from pathlib import Path

import httpx
import pytest

from tests._live_server import ARTIFACTS, LiveServer, image_variance, start_server


pytestmark = [pytest.mark.timeout(420)]

T = 60_000  # ms: generous, for a loaded 2-core machine


@pytest.fixture(scope="module")
def server(tmp_path_factory: pytest.TempPathFactory):
    srv = start_server(tmp_path_factory.mktemp("page") / "data")
    yield srv
    srv.stop()


class Console:
    def __init__(self, page) -> None:
        self.errors: list[str] = []
        page.on("console", lambda m: self.errors.append(f"console.{m.type}: {m.text}") if m.type == "error" else None)
        page.on("pageerror", lambda e: self.errors.append(f"pageerror: {e}"))
        page.on("requestfailed", lambda r: self.errors.append(f"request failed: {r.url} {r.failure}")
                if "/api/events" not in r.url and "/api/plans" not in r.url else None)
        page.on("response", lambda r: self.errors.append(f"HTTP {r.status}: {r.url}") if r.status == 404 else None)


def open_page(browser, server: LiveServer, path: str = "/", *, width: int = 1280, height: int = 720,
              wait_plan: bool = True, context=None):
    if context is not None:
        page = context.new_page()
        page.set_viewport_size({"width": width, "height": height})
    else:
        page = browser.new_page(viewport={"width": width, "height": height})
    console = Console(page)
    page.goto(server.base + path)
    if wait_plan:
        page.wait_for_function("window.__camtrack && window.__camtrack.plan && !window.__camtrack.pending", timeout=T)
    return page, console


def settled(page, cond: str = "true") -> None:
    """Wait until the page plans nothing and ``cond`` (JS) holds."""
    page.wait_for_function(f"window.__camtrack && !window.__camtrack.pending && ({cond})", timeout=T)


def session_of(page) -> str:
    return page.evaluate("window.__camtrack.session")


def viewer_state(server: LiveServer, page) -> dict:
    return httpx.get(f"{server.base}/api/viewer", headers={"X-Camtrack-Session": session_of(page)},
                     timeout=30).json()["state"]


def viewer_frame(page):
    page.wait_for_function("document.getElementById('viewer').src.startsWith('http')", timeout=T)
    frame = page.frame_locator("#viewer")
    frame.locator("body").wait_for(timeout=T)
    f = next(fr for fr in page.frames if fr != page.main_frame)
    f.wait_for_function("window.__viserMutable && !document.body.innerText.includes('Connecting...')", timeout=T)
    return f


def drawn_count(page) -> int:
    return page.evaluate("window.__camtrack.marks.drawn.length")


def wait_new_plan(page, n_before: int) -> dict:
    page.wait_for_function(f"window.__camtrack.marks.drawn.length > {n_before} && !window.__camtrack.pending",
                           timeout=T)
    return page.evaluate("window.__camtrack.marks.drawn.slice(-1)[0]")


def screenshot(page, name: str) -> Path:
    ARTIFACTS.mkdir(exist_ok=True)
    path = ARTIFACTS / name
    page.screenshot(path=str(path))
    assert image_variance(path) > 50, f"{name} looks blank"
    return path


def test_page_plan_tune_and_view(browser, server: LiveServer) -> None:
    page, console = open_page(browser, server)
    frame = viewer_frame(page)

    # pick a scene, start from no waypoints, click three on the map
    page.select_option("#scene", "factory")
    page.wait_for_function("window.__camtrack.sceneId === 'factory' && window.__camtrack.plan "
                           "&& !window.__camtrack.pending", timeout=T)
    page.click("#wp-clear")
    page.wait_for_function("window.__camtrack_map.waypoints.length === 0", timeout=T)
    for x, y in [(12, 38), (58, 39), (104, 56)]:
        sx, sy = page.evaluate(f"window.__camtrack_map.toScreen({x}, {y})")
        page.mouse.click(sx, sy)
    page.wait_for_function("window.__camtrack.plan && window.__camtrack.plan.waypoints.length === 3 "
                           "&& !window.__camtrack.pending", timeout=T)
    assert page.locator("#waypoints .wp").count() == 3
    status_before = page.text_content("#status")
    plan_before = page.evaluate("window.__camtrack.planId")

    # move a weight slider: a new plan arrives
    n = drawn_count(page)
    page.fill("#s-direction", "300")
    last = wait_new_plan(page, n)
    plan_id = page.evaluate("window.__camtrack.planId")
    assert plan_id != plan_before and last["id"] == plan_id
    status_after = page.text_content("#status")
    assert status_after != status_before and "ok" in status_after and "cost" in status_after
    got = httpx.get(f"{server.base}/api/plans/{plan_id}", timeout=30)
    assert got.status_code == 200 and got.json()["weights"]["direction"] == 300
    assert len(got.json()["waypoints"]) == 3
    page.wait_for_function("window.__camtrack.marks.viewerShown[window.__camtrack.planId] !== undefined", timeout=T)
    assert viewer_state(server, page)["plan_id"] == plan_id  # this tab's session in the viewer

    # the map shows the plan and the pose; the viewer holds guide, camera and cone
    for sel in (".path.guide", ".path.camera", "#cone", "#guide-marker", "#camera-marker"):
        assert page.locator(sel).count() == 1, sel
    frame.wait_for_function("['/guide', '/camera', '/cone', '/plan/guide_path', '/plan/camera_path']"
                            ".every(n => window.__viserMutable.nodeRefFromName[n])", timeout=T)

    # keyboard: select waypoint 2 and delete it; space plays
    page.locator("#waypoints .wp").nth(1).focus()
    n = drawn_count(page)
    page.keyboard.press("Delete")
    wait_new_plan(page, n)
    assert page.locator("#waypoints .wp").count() == 2
    page.locator("#map").focus()
    page.keyboard.press("Space")
    page.wait_for_function("window.__camtrack.playback.playing === true", timeout=T)
    page.wait_for_function("Number(document.getElementById('time').value) > 1", timeout=T)
    assert viewer_state(server, page)["playing"] is True
    screenshot(page, "page-factory.png")
    page.keyboard.press("Space")
    page.wait_for_function("window.__camtrack.playback.playing === false", timeout=T)

    assert not console.errors, console.errors

    # an upload the server rejects shows its message (Chromium itself logs the 422 response)
    page.set_input_files("#upload", files=[{"name": "broken.json", "mimeType": "application/json",
                                            "buffer": b'{"schema": "camtrack.scene/1", "bounds": [0, 0]}'}])
    page.wait_for_function("document.getElementById('status').textContent.startsWith('Upload failed')", timeout=T)
    assert "bounds" in page.text_content("#status")
    console.errors = [e for e in console.errors if "status of 422" not in e and "/api/scenes" not in e]

    assert not console.errors, console.errors
    page.close()


def test_page_latency_paper_fig4(browser, server: LiveServer) -> None:
    page, console = open_page(browser, server)
    viewer_frame(page)
    page.select_option("#scene", "paper-fig4")
    page.wait_for_function("window.__camtrack.sceneId === 'paper-fig4' && window.__camtrack.plan "
                           "&& window.__camtrack.plan.samples.length === 515 && !window.__camtrack.pending", timeout=T)
    page_ms, viewer_ms = [], []
    for value in (110, 120, 130, 140, 150):
        n = drawn_count(page)
        page.fill("#s-distance", str(value))
        last = wait_new_plan(page, n)
        page.wait_for_function(f"window.__camtrack.marks.viewerShown['{last['id']}'] !== undefined", timeout=T)
        page_ms.append(last["latency"])
        shown = page.evaluate(f"window.__camtrack.marks.viewerShown['{last['id']}']")
        change_at = last["at"] - last["latency"]
        viewer_ms.append(shown - change_at)
    print(f"\nslider -> plan drawn on the page (paper-fig4, 515 steps): median {statistics.median(page_ms):.0f} ms "
          f"(all: {', '.join(f'{v:.0f}' for v in page_ms)})")
    print(f"slider -> plan shown in the viewer: median {statistics.median(viewer_ms):.0f} ms")
    assert statistics.median(page_ms) < 5000
    assert statistics.median(viewer_ms) < 5000
    screenshot(page, "page-paper-fig4.png")
    assert not console.errors, console.errors
    page.close()


def test_infeasible_tour_marks_failure(browser, server: LiveServer) -> None:
    page, console = open_page(browser, server)
    page.select_option("#scene", "museum")
    page.wait_for_function("window.__camtrack.sceneId === 'museum' && window.__camtrack.plan "
                           "&& !window.__camtrack.pending", timeout=T)
    n = drawn_count(page)
    # a tiny view cone and a slow camera make the museum tour impossible somewhere
    page.fill("#s-fov_half_angle_deg", "1")
    page.fill("#s-v_max", "0.5")
    page.wait_for_function(f"window.__camtrack.marks.drawn.length > {n} && !window.__camtrack.pending "
                           "&& window.__camtrack.plan.status !== 'ok'", timeout=T)
    assert page.locator("#failure line").count() == 2  # the X
    assert page.locator("#failure text").count() == 1
    assert page.get_attribute("#status", "class").split()[-1] == "bad"
    screenshot(page, "page-infeasible.png")
    assert not console.errors, console.errors
    page.close()


def test_a_map_with_unknown_cells_opens_on_what_is_known(browser, server: LiveServer) -> None:
    """A ROS map (TurtleBot3's world: a 5.6 x 5.2 m hexagon in 19.2 x 19.2 m of unscanned
    cells) uploaded as its YAML and image opens fitted to its walls, not to its bounds;
    the factory (no unknown cells) still opens on its bounds."""
    page, console = open_page(browser, server)
    box = "document.getElementById('map').getAttribute('viewBox').split(' ').map(Number)"
    factory = page.evaluate(box)
    assert factory[2] > 100  # the factory: 100 m wide plus the margin
    ros = Path(__file__).parent / "data" / "ros_maps" / "turtlebot3"
    page.set_input_files("#upload", [str(ros / "map.yaml"), str(ros / "map.pgm")])
    page.wait_for_function("document.querySelectorAll('#obstacles path.unknown').length > 0", timeout=T)
    x, y, w, h = page.evaluate(box)
    assert 5.6 <= w <= 6.0 and 5.2 <= h <= 6.0, (x, y, w, h)  # the walls' extent, 1.5 % margin
    # the view (SVG units from the bounds' top-left corner) holds the walls: x in [-2.9, 2.7] m
    assert x <= -2.9 + 10.0 <= x + 0.2 and x + w >= 2.7 + 10.0
    page.locator("#zoom-fit").click()  # fit shows the same
    assert page.evaluate(box) == [x, y, w, h]
    assert not [e for e in console.errors if "/api/scenes" not in e], console.errors
    page.close()


def test_a_small_room_plans_with_its_default_fitted_and_the_page_says_so(browser, server: LiveServer) -> None:
    """The LSE arena (a 4 x 3 m ROS map) uploaded: the viewer shows it before any plan; a tour
    from corner to corner: the default l_min (1 m) cannot follow it; the page leaves l_min
    to the service, which fits it, and the page shows the plan ok, the fitted value on its
    slider and in the status."""
    page, console = open_page(browser, server)
    ros = Path(__file__).parent / "data" / "ros_maps" / "lse_arena"
    page.set_input_files("#upload", [str(ros / "lse_arena.yaml"), str(ros / "lse_arena.pgm")])
    page.wait_for_function("window.__camtrack.scene && window.__camtrack.scene.bounds[2] === 4", timeout=T)
    page.wait_for_function("window.__camtrack_map.waypoints.length === 0", timeout=T)
    # before any plan, the viewer shows the uploaded room, not the last plan's scene
    sid = page.evaluate("window.__camtrack.sceneId")
    frame = viewer_frame(page)
    frame.wait_for_function("(() => { const f = window.__viserMutable.nodeRefFromName['/world/floor'];"
                            " return f && Math.abs(f.position.x - 2) < 1e-6 && Math.abs(f.position.y - 1.5) < 1e-6; })()",
                            timeout=T)  # the floor is centred on the room (the factory's: 60, 40)
    state = viewer_state(server, page)
    assert state["scene_id"] == sid and state["plan_id"] is None, state
    for x, y in [(0.65, 2.34), (3.35, 0.65)]:
        sx, sy = page.evaluate(f"window.__camtrack_map.toScreen({x}, {y})")
        page.mouse.click(sx, sy)
    page.wait_for_function("window.__camtrack.plan && window.__camtrack.plan.waypoints.length === 2 "
                           "&& !window.__camtrack.pending", timeout=T)
    plan = page.evaluate("window.__camtrack.plan")
    assert plan["status"] == "ok" and [f["param"] for f in plan["fitted"]] == ["l_min"], plan.get("failure")
    value = plan["fitted"][0]["value"]
    assert plan["params"]["l_min"] == value < 1.0
    assert float(page.input_value("#n-l_min")) == pytest.approx(value)
    text = page.text_content("#status")
    assert "ok" in text and "l_min fitted to" in text and "cannot follow this tour" in text
    assert page.is_hidden("#apply-fix")
    screenshot(page, "page-fitted.png")
    assert not [e for e in console.errors if "/api/scenes" not in e], console.errors
    page.close()
