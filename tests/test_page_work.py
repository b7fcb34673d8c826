"""The page as a tool people use all day, in real headless Chromium against a real server:
own sessions per tab, a plan with an inline scene made through the API breaks nothing, no
stale state, undo / redo, zoom and pan, parameters from the scene's specs with units,
waypoint errors on the map, snapping, the time weight's rule, requests that respect the
server (one in flight, drafts), and the page offline."""

from __future__ import annotations

import asyncio
import json
import threading
import time

import httpx
import msgpack
import pytest

from tests._live_server import LiveServer, start_server
from tests.test_viewer import Client, connect, gui_uuid
from tests.test_page import T, open_page, screenshot, session_of, settled, viewer_state

pytestmark = [pytest.mark.timeout(600)]


@pytest.fixture(scope="module")
def server(tmp_path_factory: pytest.TempPathFactory):
    srv = start_server(tmp_path_factory.mktemp("page-work") / "data")
    yield srv
    srv.stop()


def in_thread(coro) -> None:
    """Run a coroutine to its end on a thread of its own (playwright's sync API owns this one's loop)."""
    err: list[BaseException] = []

    def run() -> None:
        try:
            asyncio.run(coro)
        except BaseException as e:  # noqa: BLE001
            err.append(e)

    t = threading.Thread(target=run)
    t.start()
    t.join(180)
    if err:
        raise err[0]


def plan_id(page) -> str | None:
    return page.evaluate("window.__camtrack.planId")


def wait_plan_change(page, before: str | None) -> str:
    settled(page, f"window.__camtrack.planId && window.__camtrack.planId !== {json.dumps(before)}")
    return plan_id(page)


def choose_scene(page, scene_id: str) -> None:
    page.select_option("#scene", scene_id)
    settled(page, f"window.__camtrack.sceneId === '{scene_id}' && window.__camtrack.plan")


def click_map(page, x: float, y: float) -> None:
    sx, sy = page.evaluate(f"window.__camtrack_map.toScreen({x}, {y})")
    page.mouse.click(sx, sy)


def inline_scene(name: str = "Inline hall") -> dict:
    return {"schema": "camtrack.scene/1", "name": name, "units": "m", "bounds": [0, 0, 30, 20],
            "obstacles": [{"id": "pillar", "polygon": [[14, 8], [16, 8], [16, 12], [14, 12]]}],
            "tour": {"waypoints": [[3, 10], [27, 10]],
                     "params": {"l_min": 1, "l0": 2.5, "l_max": 5, "v_max": 2, "must_see_width": 0.5,
                                "fov_half_angle_deg": 30, "guide_radius": 0.3, "camera_radius": 0.2,
                                "waypoint_tolerance": 0.25, "dphi_deg": 4}}}


# -- sessions -------------------------------------------------------------------------------
def test_two_tabs_are_two_sessions(browser, server: LiveServer) -> None:
    a, ca = open_page(browser, server)
    b, cb = open_page(browser, server)
    assert session_of(a) != session_of(b)
    choose_scene(a, "museum")
    choose_scene(b, "factory")
    a_plan = plan_id(a)
    before = plan_id(b)
    b.fill("#s-direction", "250")
    b_plan = wait_plan_change(b, before)
    a.wait_for_timeout(1500)
    assert plan_id(a) == a_plan and a.evaluate("window.__camtrack.sceneId") == "museum", "tab B changed tab A"
    a.wait_for_function("window.__camtrack.marks.viewerShown[window.__camtrack.planId] !== undefined", timeout=T)
    assert viewer_state(server, a)["plan_id"] == a_plan
    assert viewer_state(server, b)["plan_id"] == b_plan
    # an API client's plan takes over no page and no page's viewer
    r = httpx.post(f"{server.base}/api/plans", json={"scene_id": "museum", "weights": {"distance": 5}}, timeout=60)
    assert r.status_code == 201
    a.wait_for_timeout(1500)
    assert plan_id(a) == a_plan and plan_id(b) == b_plan
    assert viewer_state(server, a)["plan_id"] == a_plan and viewer_state(server, b)["plan_id"] == b_plan
    # a reload of a tab keeps its own session and its own work
    sess = session_of(b)
    b.reload()
    settled(b, "window.__camtrack.plan")
    assert session_of(b) == sess and b.evaluate("window.__camtrack.sceneId") == "factory"
    assert b.evaluate("window.__camtrack.plan.weights.direction") == 250
    assert not ca.errors and not cb.errors, ca.errors + cb.errors
    a.close()
    b.close()


def test_an_inline_scene_plan_breaks_no_page_and_can_be_followed(browser, server: LiveServer) -> None:
    r = httpx.post(f"{server.base}/api/plans", json={"scene": inline_scene()}, timeout=60)
    assert r.status_code == 201 and r.json()["status"] == "ok", r.text
    inline_id = r.json()["id"]
    page, console = open_page(browser, server)
    assert "Error" not in page.text_content("#status")
    assert page.locator("#map .obst").count() > 0 and page.locator("#params input[type=range]").count() > 5
    # follow the API's plans: the inline scene's plan is drawn, read only
    page.select_option("#follow", "api")
    settled(page, f"window.__camtrack.planId === '{inline_id}'")
    assert page.locator("#map .obst").count() == 1  # the inline hall's pillar
    assert page.locator("#map .path.guide").count() == 1
    assert "Watching" in page.text_content("#status")
    n = page.locator("#waypoints .wp").count()
    click_map(page, 10, 5)
    page.wait_for_timeout(300)
    assert page.locator("#waypoints .wp").count() == n, "following is read only"
    page.select_option("#follow", "")
    settled(page, "window.__camtrack.plan && window.__camtrack.sceneId !== null")
    assert page.evaluate("window.__camtrack.planId") != inline_id
    assert not console.errors, console.errors
    page.close()


# -- correct state ---------------------------------------------------------------------------
def test_no_stale_state(browser, server: LiveServer) -> None:
    page, console = open_page(browser, server)
    choose_scene(page, "museum")
    assert page.locator("#map .path.guide").count() == 1
    assert "disabled" not in page.get_attribute("#export-gltf", "class")
    # Clear: nothing drawn, nothing to export, the viewer shows no plan, and the page says why
    page.click("#wp-clear")
    settled(page, "window.__camtrack.plan === null")
    assert page.locator("#map .path").count() == 0 and page.locator("#cone").count() == 0
    for sel in ("#export", "#export-gltf", "#export-mp4", "#export-csv", "#export-json"):
        assert "disabled" in page.get_attribute(sel, "class"), sel
    assert "waypoints" in page.text_content("#status").lower()
    end = time.monotonic() + 20
    while viewer_state(server, page)["plan_id"] is not None and time.monotonic() < end:
        time.sleep(0.1)
    assert viewer_state(server, page)["plan_id"] is None, "the viewer kept the old plan"
    # invalid waypoints: the same, with the reason
    click_map(page, 4, 4)
    click_map(page, 20, 10)
    settled(page, "window.__camtrack.plan")
    assert page.evaluate("window.__camtrack.plan.waypoints.length") == 2
    page.fill("#n-guide_radius", "400")
    page.press("#n-guide_radius", "Enter")
    settled(page, "window.__camtrack.plan === null && document.querySelector('#waypoints .wp.bad')")
    assert page.locator("#map .path").count() == 0
    assert page.get_attribute("#status", "class").split()[-1] == "bad"
    console.errors = [e for e in console.errors if "status of 422" not in e]  # Chromium logs the refusal
    assert not console.errors, console.errors
    page.close()


def test_a_replan_note_belongs_to_its_plan(browser, server: LiveServer) -> None:
    """"Replan from here" in this tab's viewer: the page adopts the plan and its note; the next
    plan (a new edit) has no such note."""
    page, console = open_page(browser, server)
    choose_scene(page, "museum")
    pid, sess = plan_id(page), session_of(page)
    page.wait_for_function(f"window.__camtrack.marks.viewerShown['{pid}'] !== undefined", timeout=T)
    in_thread(_press_replan(server, sess))
    settled(page, f"window.__camtrack.plan && window.__camtrack.plan.replanned_from "
                  f"&& window.__camtrack.plan.replanned_from.plan_id === '{pid}'")
    assert "replanned from" in page.text_content("#status").lower()
    page.fill("#s-distance", "150")
    settled(page, "window.__camtrack.plan && window.__camtrack.plan.weights.distance === 150")
    assert "replanned from" not in page.text_content("#status").lower()
    assert not console.errors, console.errors
    page.close()


async def _press_replan(server: LiveServer, session: str) -> None:
    async with await connect(server.viewer_port, session) as ws:
        c = Client(ws)
        await c.wait(lambda m: (m.get("props") or {}).get("label") == "Replan from here", 60, "the panel")
        await c.wait(lambda m: m.get("name") == "/plan/guide_path", 60, "the plan")
        await ws.send(msgpack.packb({"type": "GuiUpdateMessage", "uuid": gui_uuid(c, "Replan from here"),
                                     "updates": {"value": True}}))
        await c.pump(lambda m: m.get("name") == "/plan/guide_path" and m.get("type") == "LineSegmentsMessage", 90,
                     "the replanned path")


# -- parameters -------------------------------------------------------------------------------
def test_every_parameter_has_a_control_with_its_unit(browser, server: LiveServer) -> None:
    page, console = open_page(browser, server)
    choose_scene(page, "museum")
    specs = httpx.get(f"{server.base}/api/scenes/museum/defaults").json()["specs"]
    for s in specs:
        assert page.locator(f"#s-{s['name']}").count() == 1, s["name"]
        if s["unit"]:
            row_unit = page.evaluate(f"document.getElementById('s-{s['name']}').closest('.numeric, select, span.pairs, input')"
                                     f" && document.getElementById('s-{s['name']}').closest('.sliders')"
                                     f".querySelectorAll('.unit').length")
            assert row_unit, s["name"]
    # a metric map: centimetre steps; the guide radius is editable
    assert page.get_attribute("#s-guide_radius", "step") == "0.01"
    assert page.get_attribute("#s-l0", "step") == "0.01"
    units = page.locator("#params .unit").all_text_contents()
    assert "m" in units and "m/s" in units and "deg" in units
    # a typed value is kept exactly and planned with
    before = plan_id(page)
    page.fill("#n-l_min", "0.3")
    page.press("#n-l_min", "Enter")
    wait_plan_change(page, before)
    assert page.evaluate("window.__camtrack.plan.params.l_min") == 0.3
    assert page.input_value("#n-l_min") == "0.3"
    # reset to the scene's defaults
    page.click("#reset-defaults")
    settled(page, "window.__camtrack.plan && window.__camtrack.plan.params.l_min !== 0.3")
    d = httpx.get(f"{server.base}/api/scenes/museum/defaults").json()["params"]
    assert page.input_value("#n-l_min") == str(d["l_min"]).rstrip("0").rstrip(".")
    assert not console.errors, console.errors
    page.close()


def test_time_weight_says_when_it_acts(browser, server: LiveServer) -> None:
    page, console = open_page(browser, server)
    choose_scene(page, "factory")
    settled(page, "window.__camtrack.plan && window.__camtrack.plan.planner === 'optimal'")  # the default
    assert page.is_disabled("#s-time") and "optimal" in page.text_content("#time-note")
    page.check("input[name=planner][value=beam]")
    settled(page, "window.__camtrack.plan && window.__camtrack.plan.planner === 'beam'")
    assert page.is_disabled("#s-time") and "beam" in page.text_content("#time-note")
    page.check("input[name=planner][value=bfp]")
    page.click("#params details summary")
    page.select_option("#s-queue", "single")
    settled(page, "window.__camtrack.plan && window.__camtrack.plan.params.queue === 'single'")
    assert page.is_enabled("#s-time") and "inactive" not in page.text_content("#time-note")
    assert not console.errors, console.errors
    page.close()


# -- waypoints --------------------------------------------------------------------------------
def test_waypoint_errors_are_marked_on_the_map(browser, server: LiveServer, tmp_path) -> None:
    page, console = open_page(browser, server)
    choose_scene(page, "museum")
    scene = httpx.get(f"{server.base}/api/scenes/museum").json()
    ob = next(o for o in scene["obstacles"] if o["blocks"] == "both")
    xs, ys = [p[0] for p in ob["polygon"]], [p[1] for p in ob["polygon"]]
    inside = [(min(xs) + max(xs)) / 2, (min(ys) + max(ys)) / 2]
    good = scene["tour"]["waypoints"]
    req = {"scene_id": "museum", "waypoints": [good[0], inside, good[-1]], "planner": "bfp"}
    f = tmp_path / "bad.request.json"
    f.write_text(json.dumps(req))
    page.set_input_files("#tour-import", str(f))
    settled(page, "document.querySelector('#waypoints .wp.bad')")
    bad = page.locator("#waypoints .wp.bad")
    assert bad.count() == 1 and bad.get_attribute("data-wp") == "1" and bad.locator("text").text_content() == "2"
    text = page.text_content("#problems")
    assert text.startswith("Waypoint 2:") and "waypoint 1 " not in text
    assert page.locator("#map .path").count() == 0
    # the map shades where the guide cannot stand, and a dropped waypoint snaps out of it
    assert page.locator("#forbidden path").count() == 1
    page.click("#wp-clear")
    settled(page, "window.__camtrack.plan === null")
    click_map(page, *inside)
    page.wait_for_function("window.__camtrack_map.waypoints.length === 1", timeout=T)
    page.wait_for_timeout(800)
    p = page.evaluate("window.__camtrack_map.waypoints[0]")
    r = httpx.post(f"{server.base}/api/scenes/museum/snap", json={"points": [p], "guide_radius": 0.3}).json()
    assert r["points"][0] == p, f"the waypoint {p} was not snapped to a legal spot"
    assert p != inside
    console.errors = [e for e in console.errors if "status of 422" not in e]  # Chromium logs the refusal
    assert not console.errors, console.errors
    page.close()


def test_undo_and_redo(browser, server: LiveServer) -> None:
    page, console = open_page(browser, server)
    choose_scene(page, "factory")
    n = page.evaluate("window.__camtrack_map.waypoints.length")
    page.click("#wp-clear")
    settled(page, "window.__camtrack_map.waypoints.length === 0")
    page.locator("#map").focus()
    page.keyboard.press("Control+z")
    settled(page, f"window.__camtrack_map.waypoints.length === {n} && window.__camtrack.plan")
    page.keyboard.press("Control+Shift+z")
    settled(page, "window.__camtrack_map.waypoints.length === 0")
    page.click("#undo")
    settled(page, f"window.__camtrack_map.waypoints.length === {n} && window.__camtrack.plan")
    # a parameter edit undoes too
    page.fill("#s-direction", "420")
    settled(page, "window.__camtrack.plan && window.__camtrack.plan.weights.direction === 420")
    page.click("#undo")
    settled(page, "window.__camtrack.plan && window.__camtrack.plan.weights.direction === 0")
    assert page.input_value("#n-direction") == "0"
    page.click("#redo")
    settled(page, "window.__camtrack.plan && window.__camtrack.plan.weights.direction === 420")
    assert not console.errors, console.errors
    page.close()


# -- the map -----------------------------------------------------------------------------------
def test_zoom_pan_fit_scale_and_coordinates(browser, server: LiveServer) -> None:
    page, console = open_page(browser, server)
    choose_scene(page, "factory")
    vb = lambda: [float(v) for v in page.get_attribute("#map", "viewBox").split()]  # noqa: E731
    full = vb()
    box = page.locator("#map").bounding_box()
    cx, cy = box["x"] + box["width"] / 2, box["y"] + box["height"] / 2
    page.mouse.move(cx, cy)
    page.mouse.wheel(0, -600)
    page.wait_for_timeout(200)
    zoomed = vb()
    assert zoomed[2] < full[2] * 0.7, "the wheel zooms in"
    scale_zoomed = page.text_content("#scalebar")
    n = page.evaluate("window.__camtrack_map.waypoints.length")
    page.mouse.move(cx, cy)
    page.mouse.down()
    page.mouse.move(cx + 80, cy + 40, steps=6)
    page.mouse.up()
    panned = vb()
    assert panned[0] < zoomed[0] and panned[1] < zoomed[1], "dragging empty space pans"
    assert page.evaluate("window.__camtrack_map.waypoints.length") == n, "a pan adds no waypoint"
    page.click("#zoom-fit")
    assert vb() == pytest.approx(full)
    page.click("#zoom-in")
    assert vb()[2] < full[2]
    assert "m" in scale_zoomed and "grid" in scale_zoomed
    page.mouse.move(cx, cy)
    coords = page.text_content("#coords")
    assert coords.startswith("x ") and " y " in coords
    assert page.locator("#grid path").count() == 1
    assert not console.errors, console.errors
    page.close()


# -- respecting the server -------------------------------------------------------------------------
def test_one_request_in_flight_and_drafts(browser, server: LiveServer) -> None:
    page, console = open_page(browser, server)
    choose_scene(page, "paper-fig4")
    page.check("input[name=planner][value=optimal]")
    settled(page, "window.__camtrack.plan && window.__camtrack.plan.planner === 'optimal'")
    inflight, peak, statuses, drafts = [0], [0], [], []
    lock = threading.Lock()

    def started(req):
        if req.method == "POST" and req.url.endswith("/api/plans"):
            with lock:
                inflight[0] += 1
                peak[0] = max(peak[0], inflight[0])
                drafts.append(req.headers.get("x-camtrack-draft"))

    def ended(req):
        if req.method == "POST" and req.url.endswith("/api/plans"):
            with lock:
                inflight[0] -= 1

    page.on("request", started)
    page.on("requestfinished", ended)
    page.on("requestfailed", ended)
    page.on("response", lambda r: statuses.append(r.status) if r.url.endswith("/api/plans") else None)
    page.evaluate("""async () => { const el = document.getElementById('s-distance');
        for (let v = 110; v <= 400; v += 5) { el.value = String(v); el.dispatchEvent(new Event('input'));
          await new Promise((r) => setTimeout(r, 15)); }
        el.dispatchEvent(new Event('change')); }""")
    settled(page, "window.__camtrack.plan && window.__camtrack.plan.weights.distance === 400")
    assert peak[0] <= 1, f"{peak[0]} plan requests in flight at once"
    assert statuses.count(503) == 0, statuses
    assert drafts and all(d == "1" for d in drafts), drafts
    # saving the tour stores a kept plan (no draft header)
    drafts.clear()
    page.fill("#tour-name", "kept tour")
    page.click("#tour-save")
    page.wait_for_function("document.getElementById('tour-current').textContent.includes('kept tour')", timeout=T)
    settled(page, "true")
    page.wait_for_timeout(500)
    assert None in drafts, "the saved tour's plan is not a draft"
    assert not console.errors, console.errors
    page.close()


def test_cancel_stops_planning(browser, server: LiveServer) -> None:
    page, console = open_page(browser, server)
    choose_scene(page, "paper-fig4")
    settled(page, "window.__camtrack.plan")
    page.check("input[name=planner][value=beam]")  # a new plan of about 0.1 s (the default is optimal)
    page.wait_for_selector("#cancel:not([hidden])", timeout=T)
    page.evaluate("document.getElementById('cancel').click()")
    settled(page, "window.__camtrack.plan === null")
    assert "cancelled" in page.text_content("#status").lower()
    assert page.is_hidden("#spinner")
    console.errors = [e for e in console.errors if "/api/plans" not in e]
    assert not console.errors, console.errors
    page.close()


# -- offline ------------------------------------------------------------------------------------------
def test_offline_keeps_the_work_and_says_so(browser, server: LiveServer) -> None:
    ctx = browser.new_context(viewport={"width": 1280, "height": 720})
    urls: list[str] = []
    ctx.on("request", lambda r: urls.append(r.url))
    page, console = open_page(browser, server, context=ctx)
    choose_scene(page, "museum")
    ctx.set_offline(True)
    page.fill("#s-direction", "123")
    settled(page, "window.__camtrack.plan === null")
    assert page.text_content("#status").startswith("Offline")
    assert page.input_value("#n-direction") == "123", "the edit is kept"
    ctx.set_offline(False)
    settled(page, "window.__camtrack.plan && window.__camtrack.plan.weights.direction === 123")
    # everything the page loaded came from this server (no CDN): it works without the internet
    hosts = {u.split("/")[2] for u in urls if u.startswith("http")}
    assert all(h.startswith(("127.0.0.1", "localhost")) for h in hosts), hosts
    console.errors = [e for e in console.errors if "ERR_INTERNET_DISCONNECTED" not in e and "net::" not in e]
    assert not console.errors, console.errors
    ctx.close()


# -- layout ---------------------------------------------------------------------------------------------
def _fits(page) -> list[str]:
    """Controls that stick out of the viewport sideways, or texts cut off."""
    return page.evaluate("""() => {
      const bad = [], W = document.documentElement.clientWidth;
      if (document.documentElement.scrollWidth > W) bad.push('horizontal scroll ' + document.documentElement.scrollWidth);
      for (const el of document.querySelectorAll('button, select, input, .status, .playback, .exports, #map, #viewer, .legend')) {
        if (el.type === 'file' || el.hidden || el.closest('[hidden]') || el.closest('details:not([open])')) continue;
        const r = el.getBoundingClientRect();
        if (r.width === 0 && r.height === 0) continue;
        if (el.id !== 'viewer' && (r.left < -1 || r.right > W + 1)) bad.push((el.id || el.className || el.tagName) + ' sticks out');
      }
      const s = document.getElementById('status');
      if (s.scrollWidth > s.clientWidth + 1) bad.push('status cut off');
      return bad; }""")


@pytest.mark.parametrize("width,height", [(1280, 800), (800, 900)])
def test_layout(browser, server: LiveServer, width: int, height: int) -> None:
    page, console = open_page(browser, server, width=width, height=height)
    choose_scene(page, "factory")
    page.fill("#s-fov_half_angle_deg", "1")
    page.fill("#s-v_max", "0.3")  # a long failure message in the status line
    settled(page, "window.__camtrack.plan && window.__camtrack.plan.status !== 'ok'")
    assert _fits(page) == []
    vb = page.locator("#viewer").bounding_box()
    mb = page.locator("#map").bounding_box()
    assert vb["width"] > 300 and vb["height"] > 250 and mb["width"] > 300 and mb["height"] > 250
    if width <= 860:  # stacked: controls, then map, then viewer
        assert page.locator(".controls").bounding_box()["y"] < mb["y"] < vb["y"]
    screenshot(page, f"page-layout-{width}.png")
    assert not console.errors, console.errors
    page.close()


# -- tours ------------------------------------------------------------------------------------------------
def test_tours_by_url_save_and_share(browser, server: LiveServer) -> None:
    tour = {"name": "Gallery walk", "scene_id": "museum", "waypoints": [[5, 20], [30, 22], [55, 20]],
            "weights": {"direction": 60, "distance": 80}, "params": {"l_min": 1.0, "l0": 2.0, "l_max": 4.0},
            "planner": "bfp"}
    r = httpx.post(f"{server.base}/api/tours", json=tour, timeout=30)
    assert r.status_code == 201, r.text
    tid = r.json()["id"]
    page, console = open_page(browser, server, f"/?tour={tid}")
    settled(page, "window.__camtrack.sceneId === 'museum' && window.__camtrack.plan")
    plan = page.evaluate("window.__camtrack.plan")
    assert plan["waypoints"] == tour["waypoints"] and plan["weights"]["direction"] == 60
    assert plan["params"]["l0"] == 2.0 and plan["params"]["l_max"] == 4.0
    assert page.input_value("#tour-name") == "Gallery walk"
    # edit, save (PUT on the same tour), share its link
    before = plan_id(page)
    page.fill("#s-direction", "90")
    wait_plan_change(page, before)
    page.click("#tour-save")
    page.wait_for_function("document.getElementById('tour-current').textContent.includes('Gallery walk')", timeout=T)
    got = httpx.get(f"{server.base}/api/tours/{tid}").json()
    assert got["weights"]["direction"] == 90
    page.context.grant_permissions(["clipboard-read", "clipboard-write"])
    page.click("#tour-share")
    assert page.input_value("#tour-link").endswith(f"/?tour={tid}")
    # save as new: a second tour, listed
    page.fill("#tour-name", "Gallery walk, copy")
    page.click("#tour-save-new")
    page.wait_for_function("document.querySelectorAll('#tour-list li button.linkish').length >= 2", timeout=T)
    names = [t["name"] for t in httpx.get(f"{server.base}/api/tours").json()["items"]]
    assert "Gallery walk" in names and "Gallery walk, copy" in names
    # an unknown tour id says so and still gives a working page
    page2, console2 = open_page(browser, server, "/?tour=AAAAAAAAAAAA")
    assert page2.evaluate("window.__camtrack.plan !== null")
    console2.errors = [e for e in console2.errors if "404" not in e]
    assert not console.errors and not console2.errors, console.errors + console2.errors
    page.close()
    page2.close()


def test_an_infeasible_tour_offers_its_suggestion_and_applying_it_plans_ok(browser, server: LiveServer) -> None:
    """A camera radius of 6 m makes the museum tour infeasible (the walking guide, slowing at
    its corners, is filmed with 3 m); the failure's verified suggestion is a button, and
    clicking it applies the change and plans ok."""
    page, console = open_page(browser, server)
    choose_scene(page, "museum")
    assert page.is_hidden("#apply-fix")
    before = plan_id(page)
    page.fill("#n-camera_radius", "6")
    page.press("#n-camera_radius", "Enter")
    settled(page, f"window.__camtrack.plan && window.__camtrack.planId !== {json.dumps(before)}"
                  " && window.__camtrack.plan.status === 'infeasible'")
    sug = page.evaluate("window.__camtrack.plan.failure.suggestion")
    assert sug and sug["param"] in page.text_content("#apply-fix") and sug["unit"] in page.text_content("#apply-fix")
    before = plan_id(page)
    page.click("#apply-fix")
    settled(page, f"window.__camtrack.plan && window.__camtrack.planId !== {json.dumps(before)}")
    plan = page.evaluate("window.__camtrack.plan")
    assert plan["status"] == "ok" and plan["params"][sug["param"]] == sug["value"]
    assert plan["params"]["camera_radius"] == (sug["value"] if sug["param"] == "camera_radius" else 6)
    assert page.is_hidden("#apply-fix")
    assert not console.errors, console.errors
    page.close()
