""""Through the camera" in real headless Chromium: the followed camera's own frustum and
path are hidden for the client that rides the camera, and only for it (another viewer of
the same session still sees them); the Show toggles hide and show groups per client."""

from __future__ import annotations

from urllib.parse import quote

import pytest

from tests._live_server import LiveServer, start_server
from tests.test_page import T, open_page, screenshot, session_of, settled, viewer_frame

pytestmark = [pytest.mark.timeout(300)]


@pytest.fixture(scope="module")
def server(tmp_path_factory: pytest.TempPathFactory):
    srv = start_server(tmp_path_factory.mktemp("camera") / "data")
    yield srv
    srv.stop()


def visible(frame, name: str) -> bool:
    return frame.evaluate(f"(() => {{ const o = window.__viserMutable.nodeRefFromName[{name!r}];"
                          f" return !!o && o.visible; }})()")


def test_camera_mode_hides_the_followed_camera(browser, server: LiveServer) -> None:
    page, console = open_page(browser, server)
    page.select_option("#scene", "museum")
    settled(page, "window.__camtrack.sceneId === 'museum' && window.__camtrack.plan")
    pid = page.evaluate("window.__camtrack.planId")
    embedded = viewer_frame(page)
    embedded.wait_for_function("['/camera', '/plan/camera_path', '/plan/guide_path', '/cone']"
                               ".every(n => window.__viserMutable.nodeRefFromName[n])", timeout=T)
    # a second viewer of the same session, opened on its own
    ws = f"ws://127.0.0.1:{server.viewer_port}/?session={quote(session_of(page))}"
    direct = browser.new_page(viewport={"width": 1000, "height": 700})
    direct.goto(f"http://127.0.0.1:{server.viewer_port}/?websocket={quote(ws, safe='')}")
    direct.wait_for_function("window.__viserMutable && !document.body.innerText.includes('Connecting...') && "
                             "['/camera', '/plan/camera_path'].every(n => window.__viserMutable.nodeRefFromName[n])",
                             timeout=T)
    direct.wait_for_function(f"document.body.innerText.includes('{pid}')", timeout=T)
    assert visible(direct, "/camera") and visible(direct, "/plan/camera_path")
    direct.get_by_label("Through the camera").check()
    direct.wait_for_function("!window.__viserMutable.nodeRefFromName['/camera'].visible", timeout=T)
    assert not visible(direct, "/plan/camera_path"), "the followed camera's path is drawn across the view"
    assert visible(direct, "/plan/guide_path") and visible(direct, "/guide")
    # the embedded viewer of the same session is not riding the camera: it still shows them
    assert visible(embedded, "/camera") and visible(embedded, "/plan/camera_path")
    page.keyboard.press("Space")  # play: the riding view moves with the camera
    direct.wait_for_timeout(1500)
    screenshot(direct, "viewer-through-camera.png")
    # off again: the frustum comes back
    direct.get_by_label("Through the camera").uncheck()
    direct.wait_for_function("window.__viserMutable.nodeRefFromName['/camera'].visible", timeout=T)
    # the Show toggles: hide the cones in this client only
    direct.get_by_text("Show", exact=True).click()
    direct.get_by_label("Cones").uncheck()
    direct.wait_for_function("!window.__viserMutable.nodeRefFromName['/cone'].visible", timeout=T)
    assert visible(embedded, "/cone")
    direct.get_by_label("Obstacles").uncheck()
    direct.wait_for_function("!window.__viserMutable.nodeRefFromName['/world/obstacles_both'].visible", timeout=T)
    assert not console.errors, console.errors
    direct.close()
    page.close()
