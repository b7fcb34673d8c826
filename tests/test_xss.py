"""User text is data, never markup, wherever it is rendered: scene names, obstacle ids,
tour names, file names and messages that quote them, in the page, in the 3D viewer (its
markdown renders raw HTML, so it must be escaped there) and in the exported HTML tour.

A real server and real headless Chromium: scenes with hostile names (a script tag, an
iframe with srcdoc, event-handler attributes, markdown links to ``javascript:``) are
uploaded, planned, shown and exported; every payload would set ``window.__pwned`` (or its
parent's) if it ran, and none may, nor may any element it names appear.
"""

from __future__ import annotations

from urllib.parse import quote

import httpx
import pytest

from tests._live_server import LiveServer, start_server
from tests.test_page import T, open_page, session_of, settled, viewer_frame

pytestmark = [pytest.mark.timeout(300)]

PAYLOADS = [
    "<script>window.__pwned='script'</script>",
    "<iframe srcdoc=\"<script>parent.__pwned='srcdoc'</script>\"></iframe>",
    "<img src=x onerror=\"window.__pwned='img'\">",
    "<svg onload=\"window.__pwned='svg'\"></svg>",
    "[click me](javascript:window.__pwned='md')",
    "<a href=\"javascript:window.__pwned='a'\">x</a>",
]
NAME = " ".join(PAYLOADS)[:190]
INJECTED = "img[src='x'], svg[onload], iframe[srcdoc], a[href^='javascript'], [onerror], [onload], [onmouseover]"


def hostile_scene() -> dict:
    return {"schema": "camtrack.scene/1", "name": NAME, "units": "m", "bounds": [0, 0, 40, 20],
            "obstacles": [{"id": p[:100], "polygon": [[10 + 6 * i, 8], [12 + 6 * i, 8], [12 + 6 * i, 12], [10 + 6 * i, 12]],
                           "kind": "<b onmouseover=alert(1)>k</b>"} for i, p in enumerate(PAYLOADS[:4])],
            "tour": {"waypoints": [[3, 4], [37, 4]]}}


@pytest.fixture(scope="module")
def server(tmp_path_factory: pytest.TempPathFactory):
    srv = start_server(tmp_path_factory.mktemp("xss") / "data")
    yield srv
    srv.stop()


@pytest.fixture(scope="module")
def scene_id(server: LiveServer) -> str:
    r = httpx.post(f"{server.base}/api/scenes", json=hostile_scene(), timeout=30)
    assert r.status_code == 201, r.text
    return r.json()["id"]


def clean(frame) -> None:
    assert frame.evaluate("window.__pwned === undefined"), frame.evaluate("String(window.__pwned)")
    found = frame.evaluate(f"[...document.querySelectorAll({INJECTED!r})].map(e => e.outerHTML.slice(0, 80))")
    assert not found, found
    scripts = frame.evaluate("[...document.scripts].filter(s => s.text.includes('__pwned')).length")
    assert scripts == 0, "a payload became a script element"


def test_page_and_viewer_show_names_as_text(browser, server: LiveServer, scene_id: str) -> None:
    page, console = open_page(browser, server)
    page.select_option("#scene", scene_id)
    settled(page, f"window.__camtrack.sceneId === '{scene_id}' && window.__camtrack.plan")
    # the scene's name in the picker, obstacle ids in the map's tooltips: literally
    assert NAME in page.locator("#scene option:checked").text_content()
    titles = page.locator("#obstacles title").all_text_contents()
    assert any(PAYLOADS[0][:100] in t for t in titles)
    # a tour with a hostile name, saved and listed
    page.fill("#tour-name", PAYLOADS[2] + PAYLOADS[4])
    page.click("#tour-save")
    page.wait_for_function("document.querySelectorAll('#tour-list li button.linkish').length > 0", timeout=T)
    assert PAYLOADS[2] in page.locator("#tour-list .linkish").first.text_content()
    assert PAYLOADS[2] in page.text_content("#tour-current")
    # an upload whose file name and scene name are hostile: the status line quotes them as text
    page.set_input_files("#upload", files=[{"name": "<img src=x onerror=window.__pwned='file'>.json",
                                            "mimeType": "application/json",
                                            "buffer": httpx.Response(200, json={**hostile_scene(), "tour": None}).content}])
    page.wait_for_function("document.getElementById('status').textContent.includes('Uploaded')", timeout=T)
    assert "<script>" in page.text_content("#status")
    page.wait_for_timeout(500)
    clean(page)
    # the viewer: the embedded one, and one opened on its own (its panel open) whose status
    # markdown names the scene: escaped, shown as text
    frame = viewer_frame(page)
    page.select_option("#scene", scene_id)
    settled(page, f"window.__camtrack.sceneId === '{scene_id}' && window.__camtrack.plan")
    pid = page.evaluate("window.__camtrack.planId")
    ws = f"ws://127.0.0.1:{server.viewer_port}/?session={quote(session_of(page))}"
    direct = browser.new_page(viewport={"width": 1100, "height": 700})
    direct.goto(f"http://127.0.0.1:{server.viewer_port}/?websocket={quote(ws, safe='')}")
    direct.wait_for_function(f"document.body.innerText.includes('{pid}')", timeout=T)
    text = direct.evaluate("document.body.innerText")
    assert "<img src=x" in text or "<script>" in text, "the name is shown, as text"
    page.wait_for_timeout(500)
    for f in (frame, direct, page):
        clean(f)
    direct.close()
    assert not console.errors, console.errors
    page.close()


def test_exported_tour_runs_nothing(browser, server: LiveServer, scene_id: str, tmp_path) -> None:
    plan = httpx.post(f"{server.base}/api/plans", json={"scene_id": scene_id}, timeout=60).json()
    for fmt in ("html", "csv", "json"):
        r = httpx.get(f"{server.base}/api/plans/{plan['id']}/export", params={"format": fmt, "speed": 32}, timeout=120)
        assert r.status_code == 200
        if fmt != "json":
            assert "<script>window.__pwned" not in r.text, fmt
    html = httpx.get(f"{server.base}/api/plans/{plan['id']}/export", params={"format": "html", "speed": 32},
                     timeout=120).text
    path = tmp_path / "tour.html"
    path.write_text(html, encoding="utf-8")
    page = browser.new_page()
    errors: list[str] = []
    page.on("pageerror", lambda e: errors.append(str(e)))
    page.goto(path.as_uri())
    page.wait_for_function("window.__viserMutable !== undefined", timeout=T)
    page.wait_for_timeout(1500)
    assert page.title().startswith("camtrack tour: ") and "<script>" in page.title()
    clean(page)
    page.close()
