"""One door, one lock: with ``CAMTRACK_API_KEY`` set, nothing is written through the viewer
without the key. Every viewer door is tried without it and with it, on a real server:

- the viewer's websocket: a client without a valid token (none, forged, expired, or one
  issued for another session) gets no scene and no controls and is disconnected; with a
  token from ``POST /api/viewer/token`` (which itself needs the key) it gets its session;
- ``POST /api/viewer/playback``, ``/show``, ``/clear``, ``/follow`` and ``/token``: 401
  without the key, 200 with it; reads (``GET /api/viewer``, ``/sessions``) stay open.
"""

from __future__ import annotations

import asyncio
import time

import httpx
import pytest
import websockets

from app.viewer.auth import ViewerTokens
from tests._servers import Server, free_port
from tests.test_viewer import Client, connect

pytestmark = pytest.mark.timeout(240)
KEY = "door-key-0123456789"


@pytest.fixture(scope="module")
def server(tmp_path_factory: pytest.TempPathFactory):
    srv = Server(tmp_path_factory.mktemp("doors") / "data",
                 env={"CAMTRACK_VIEWER_ENABLED": "true", "CAMTRACK_VIEWER_PORT": str(free_port()),
                      "CAMTRACK_API_KEY": KEY})
    with srv:
        yield srv


def _h(session: str | None = "tab-1", key: str | None = None) -> dict:
    h = {}
    if session:
        h["X-Camtrack-Session"] = session
    if key:
        h["X-API-Key"] = key
    return h


def test_http_doors(server: Server) -> None:
    base = server.base
    plan = httpx.post(f"{base}/api/plans", json={"scene_id": "museum"}, headers=_h(key=KEY), timeout=60).json()
    doors = [("/api/viewer/playback", {"t": 1.0, "playing": False}), ("/api/viewer/show", {"plan_id": plan["id"]}),
             ("/api/viewer/clear", None), ("/api/viewer/follow", {"target": "api"}), ("/api/viewer/token", None)]
    for path, body in doors:
        for key in (None, "wrong-key"):
            r = httpx.post(base + path, json=body, headers=_h(key=key), timeout=30)
            assert r.status_code == 401, (path, key, r.status_code)
        r = httpx.post(base + path, json=body, headers=_h(key=KEY), timeout=30)
        assert r.status_code == 200, (path, r.text)
    info = httpx.get(f"{base}/api/viewer", headers=_h(), timeout=30).json()
    assert info["auth_required"] is True and info["state"]["session"] == "tab-1"
    assert httpx.get(f"{base}/api/viewer/sessions", timeout=30).status_code == 200


def test_websocket_door(server: Server) -> None:
    base = server.base
    port = httpx.get(f"{base}/api/viewer", timeout=30).json()["port"]
    plan = httpx.post(f"{base}/api/plans", json={"scene_id": "museum"}, headers=_h("tab-2", KEY), timeout=60).json()
    assert httpx.post(f"{base}/api/viewer/show", json={"plan_id": plan["id"]}, headers=_h("tab-2", KEY),
                      timeout=60).status_code == 200
    token = httpx.post(f"{base}/api/viewer/token", headers=_h("tab-2", KEY), timeout=30).json()["token"]
    other = httpx.post(f"{base}/api/viewer/token", headers=_h("tab-3", KEY), timeout=30).json()["token"]
    expired = "1000." + token.split(".", 1)[1]
    forged = token.split(".", 1)[0] + "." + "0" * 32
    for sess, tok in ((None, None), ("tab-2", None), ("tab-2", forged), ("tab-2", expired), ("tab-2", other)):
        got = asyncio.run(_refused(port, sess, tok))
        assert got["closed"], f"a client with session {sess!r} and token {tok!r} stayed connected"
        assert not got["nodes"] and not got["gui"], (sess, tok, got)
    got = asyncio.run(_admitted(port, token, plan["id"]))
    assert got


async def _refused(port: int, session: str | None, token: str | None) -> dict:
    ws = await connect(port, session, token)
    c = Client(ws)
    closed = False
    end = time.monotonic() + 10
    try:
        while time.monotonic() < end:
            try:
                await c.pump(lambda m: False, 1.0, "anything")
            except AssertionError:
                pass
    except websockets.ConnectionClosed:
        closed = True
    finally:
        await ws.close()
    nodes = [m.get("name") for m in c.find(lambda m: str(m.get("name", "")).startswith(("/world", "/plan", "/guide")))]
    gui = [m for m in c.find(lambda m: (m.get("props") or {}).get("label") in ("Replan from here", "Play"))]
    return {"closed": closed, "nodes": nodes, "gui": gui}


async def _admitted(port: int, token: str, plan_id: str) -> bool:
    async with await connect(port, "tab-2", token) as ws:
        c = Client(ws)
        await c.wait(lambda m: m.get("name") == "/plan/guide_path", 60, "the session's plan")
        await c.wait(lambda m: (m.get("props") or {}).get("label") == "Replan from here", 60, "the session's panel")
        return True


def test_a_session_reconnects_with_its_expired_token_but_no_one_else_does() -> None:
    """viser's client reconnects with the URL it first used: a session that connected with a
    valid token may come back with it after it expired (for ``reconnect_s`` after its last
    connection); a token never used, another session's, a forged one may not."""
    now = [1_000_000.0]
    tokens = ViewerTokens(ttl_s=600, reconnect_s=3600, clock=lambda: now[0])
    unused = tokens.issue("tab")
    now[0] += 601
    assert not tokens.check(unused, "tab")  # expired before it was ever used
    token = tokens.issue("tab")
    assert tokens.check(token, "tab")
    now[0] += 3000
    assert tokens.check(token, "tab")  # expired, but the session connected 3000 s ago
    assert not tokens.check(token, "tab-2")
    assert not tokens.check(token.split(".", 1)[0] + "." + "0" * 32, "tab")
    now[0] += 3601
    assert not tokens.check(token, "tab")  # too long since its last connection
