"""The viser viewer at the websocket level (no browser), against a real server subprocess.

A ``websockets`` client speaking ``viser-v1.1.1`` connects, receives the scene and the
plan, presses "Replan from here" (a ``GuiUpdateMessage``) and receives the new trajectory,
then presses Play and sees the guide node move over time. Clients of two page sessions
(``?session=`` in the websocket URL) each see their own session's plan only, and the API's
plans reach neither; unknown map space is drawn flat and faint; user text in the panel's
markdown is escaped.
"""

from __future__ import annotations

import asyncio
import time
from pathlib import Path

import httpx
import msgpack
import numpy as np
import pytest
import zstandard

from tests._live_server import LiveServer, start_server, wait_for

import websockets  # noqa: E402  (a pinned dev dependency: a missing one fails, never skips)

pytestmark = pytest.mark.timeout(240)


def decode(raw: bytes) -> list[dict]:
    """One server frame: [8 B raw len][8 B compressed len][zstd(msgpack)] + 8-aligned buffers."""
    n_raw = int.from_bytes(raw[0:8], "little")
    n_comp = int.from_bytes(raw[8:16], "little")
    inner = zstandard.ZstdDecompressor().decompress(raw[16:16 + n_comp], max_output_size=n_raw)
    payload = msgpack.unpackb(inner, raw=False, strict_map_key=False)
    buffers, off = [], 16 + n_comp
    for length in payload.get("binaryBufferLengths", ()):
        off += (8 - off % 8) % 8
        buffers.append(raw[off:off + length])
        off += length

    def fill(v):
        if isinstance(v, dict):
            if "__binary_index" in v and "dtype" in v:
                return np.frombuffer(buffers[v["__binary_index"]], dtype=np.dtype(v["dtype"]))
            return {k: fill(x) for k, x in v.items()}
        if isinstance(v, list):
            return [fill(x) for x in v]
        return v

    return [fill(m) for m in payload["messages"]]


def camera_message() -> bytes:
    return msgpack.packb({"type": "ViewerCameraMessage", "wxyz": [1.0, 0.0, 0.0, 0.0], "position": [0.0, -50.0, 50.0],
                          "fov": 0.9, "near": 0.01, "far": 1000.0, "image_height": 720, "image_width": 1280,
                          "look_at": [50.0, 40.0, 0.0], "up_direction": [0.0, 0.0, 1.0]})


class Client:
    def __init__(self, ws) -> None:
        self.ws = ws
        self.messages: list[tuple[float, dict]] = []

    async def pump(self, until, timeout: float, what: str):
        """Receive until ``until(message)`` is truthy for a message received from now on."""
        end = time.monotonic() + timeout
        while True:
            left = end - time.monotonic()
            if left <= 0:
                raise AssertionError(f"timed out after {timeout} s waiting for {what}")
            try:
                raw = await asyncio.wait_for(self.ws.recv(), timeout=left)
            except TimeoutError:
                continue
            if isinstance(raw, str):
                continue
            hit = None
            for m in decode(raw):  # keep every message of the frame, even past the one awaited
                self.messages.append((time.monotonic(), m))
                if hit is None and until(m):
                    hit = m
            if hit is not None:
                return hit

    async def wait(self, pred, timeout: float, what: str):
        """Like :meth:`pump`, but a message received already counts too."""
        hits = self.find(pred)
        return hits[-1] if hits else await self.pump(pred, timeout, what)

    def find(self, pred):
        return [m for _, m in self.messages if pred(m)]


def gui_uuid(client: Client, label: str) -> str:
    hits = client.find(lambda m: m.get("type", "").startswith("Gui") and (m.get("props") or {}).get("label") == label)
    assert hits, f"no GUI element labelled {label!r}"
    return hits[-1]["uuid"]


def gui_markdown(client: Client) -> list[str]:
    out = []
    for m in client.find(lambda m: m.get("type") in ("GuiMarkdownMessage", "GuiUpdateMessage")):
        content = (m.get("props") or {}).get("_markdown") or (m.get("updates") or {}).get("_markdown")
        if content:
            out.append(content)
    return out


def is_node(name: str, type_: str | None = None):
    return lambda m: m.get("name") == name and (type_ is None or m.get("type") == type_)


async def connect(port: int, session: str | None = None, token: str | None = None):
    query = "&".join(f"{k}={v}" for k, v in (("session", session), ("token", token)) if v)
    ws = await websockets.connect(f"ws://127.0.0.1:{port}/" + (f"?{query}" if query else ""),
                                  subprotocols=["viser-v1.1.1"], max_size=None, open_timeout=30)
    await ws.send(camera_message())  # a client counts as connected after its first camera message
    return ws


@pytest.fixture
def server(tmp_path: Path):
    srv = start_server(tmp_path / "data")
    yield srv
    srv.stop()


def test_viewer_websocket(server: LiveServer) -> None:
    r = httpx.post(f"{server.base}/api/plans", json={"scene_id": "museum"}, timeout=60)
    assert r.status_code == 201, r.text
    plan_id = r.json()["id"]
    wait_for(lambda: httpx.get(f"{server.base}/api/viewer").json()["state"]["plan_id"] == plan_id, 30,
             what="the viewer to show the API's plan")
    dt = r.json()["params"]["dt"]  # a replan starts from the sample nearest the scrubbed time
    asyncio.run(_session(server, plan_id, round(40.0 / dt) * dt))


async def _session(server: LiveServer, plan_id: str, t_mid: float) -> None:
    async with await connect(server.viewer_port) as ws:
        c = Client(ws)
        # 1. the scene and the plan (this client's own scene: drawn once it has connected)
        await c.wait(lambda m: (m.get("props") or {}).get("label") == "Through the camera", 60, "the per-client GUI")
        await c.wait(is_node("/cone"), 60, "the plan's nodes")
        for name in ("/world/obstacles_both", "/world/grid", "/plan/guide_path", "/plan/camera_path", "/guide",
                     "/guide/nose", "/camera", "/cone"):
            assert c.find(is_node(name)), f"no {name} node"
        frustum = c.find(is_node("/camera"))[0]
        assert frustum["type"] == "CameraFrustumMessage"
        banners = c.find(is_node("/world/obstacles_view"))[0]
        z = np.asarray(banners["props"]["vertices"]).reshape(-1, 3)[:, 2]
        assert z.min() >= 1.8 - 1e-6, "banners hang: they do not touch the floor"
        glass = c.find(is_node("/world/obstacles_motion"))[0]
        assert 0 < glass["props"]["opacity"] < 0.5
        path0 = np.asarray(c.find(is_node("/plan/guide_path"))[0]["props"]["points"]).reshape(-1, 3)
        assert len(path0) > 10
        assert any("replans from" in (m.get("props") or {}).get("label", "").lower() or
                   "replan from the current time" in str((m.get("props") or {}).get("_markdown", "")).lower()
                   for m in c.find(lambda m: m.get("type", "").startswith("Gui"))), "the tuning says it replans from now"

        # 2. scrub to the middle (a GUI slider), change a weight, press "Replan from here"
        time_uuid = gui_uuid(c, "Time (s)")
        await ws.send(msgpack.packb({"type": "GuiUpdateMessage", "uuid": time_uuid, "updates": {"value": 40.0}}))
        wait_for(lambda: abs(httpx.get(f"{server.base}/api/viewer").json()["state"]["t"] - 40.0) < 1e-6, 20,
                 what="the scrub to reach the viewer state")
        replan_uuid = gui_uuid(c, "Replan from here")
        await ws.send(msgpack.packb({"type": "GuiUpdateMessage", "uuid": replan_uuid, "updates": {"value": True}}))
        new_path = await c.pump(is_node("/plan/guide_path", "LineSegmentsMessage"), 90, "the replanned trajectory")
        state = httpx.get(f"{server.base}/api/viewer").json()["state"]
        assert state["plan_id"] != plan_id
        new = httpx.get(f"{server.base}/api/plans/{state['plan_id']}").json()
        assert new["replanned_from"]["plan_id"] == plan_id
        assert abs(new["replanned_from"]["from_t"] - t_mid) < 1e-6
        pts = np.asarray(new_path["props"]["points"]).reshape(-1, 3)
        assert len(pts) == 2 * (len(new["samples"]) - 1)  # segments: (N - 1) x 2 points
        await c.wait(lambda m: any(f"Replanned from t = {t_mid:.1f}" in x for x in gui_markdown(c)), 30,
                     "the plan's note")

        # 3. play: the guide node moves over time
        play_uuid = gui_uuid(c, "Play")
        t_play = time.monotonic()
        await ws.send(msgpack.packb({"type": "GuiUpdateMessage", "uuid": play_uuid, "updates": {"value": True}}))
        seen: list[tuple[float, tuple]] = []

        def moved(m):
            if m.get("type") == "SetPositionMessage" and m.get("name") == "/guide":
                seen.append((time.monotonic(), tuple(m["position"])))
            return len({p for _, p in seen}) >= 10

        await c.pump(moved, 60, "the guide to move while playing")
        assert httpx.get(f"{server.base}/api/viewer").json()["state"]["playing"] is True
        span = seen[-1][0] - seen[0][0]
        assert span > 0.1, "updates spread over time, not one burst"
        xy = np.array([p[:2] for _, p in seen])
        assert np.hypot(*(xy[-1] - xy[0])) > 0.1
        rate = len(seen) / max(seen[-1][0] - t_play, 1e-3)
        print(f"\nguide updates while playing: {len(seen)} in {seen[-1][0] - t_play:.2f} s ({rate:.0f}/s)")


def _post(server: LiveServer, path: str, session: str | None = None, **kw) -> httpx.Response:
    headers = {"X-Camtrack-Session": session} if session else {}
    return httpx.post(f"{server.base}{path}", headers=headers, timeout=60, **kw)


def test_sessions_see_their_own_plans_only(server: LiveServer) -> None:
    """Two page sessions' viewer clients each get their own plan; an API plan reaches neither."""
    a = _post(server, "/api/plans", "sess-a", json={"scene_id": "museum"}).json()
    b = _post(server, "/api/plans", "sess-b", json={"scene_id": "factory"}).json()
    asyncio.run(_two_sessions(server, a, b))


async def _two_sessions(server: LiveServer, a: dict, b: dict) -> None:
    async with await connect(server.viewer_port, "sess-a") as wa, await connect(server.viewer_port, "sess-b") as wb:
        ca, cb = Client(wa), Client(wb)
        await ca.wait(lambda m: (m.get("props") or {}).get("label") == "Through the camera", 60, "A's GUI")
        await cb.wait(lambda m: (m.get("props") or {}).get("label") == "Through the camera", 60, "B's GUI")
        assert _post(server, "/api/viewer/show", "sess-a", json={"plan_id": a["id"]}).status_code == 200
        assert _post(server, "/api/viewer/show", "sess-b", json={"plan_id": b["id"]}).status_code == 200
        pa = await ca.pump(is_node("/plan/guide_path", "LineSegmentsMessage"), 60, "A's plan")
        pb = await cb.pump(is_node("/plan/guide_path", "LineSegmentsMessage"), 60, "B's plan")
        got_a = np.asarray(pa["props"]["points"]).reshape(-1, 2, 3)[:, 0, :2]
        got_b = np.asarray(pb["props"]["points"]).reshape(-1, 2, 3)[:, 0, :2]
        want_a = np.array([[s["target"]["x"], s["target"]["y"]] for s in a["samples"][:-1]])
        want_b = np.array([[s["target"]["x"], s["target"]["y"]] for s in b["samples"][:-1]])
        assert np.allclose(got_a, want_a, atol=1e-3) and np.allclose(got_b, want_b, atol=1e-3)
        assert any(f"plan `{a['id']}`" in x for x in gui_markdown(ca))
        assert not any(f"plan `{b['id']}`" in x for x in gui_markdown(ca)), "A saw B's plan"
        assert not any(f"plan `{a['id']}`" in x for x in gui_markdown(cb)), "B saw A's plan"
        # the API's plan (no session) takes over neither
        api_plan = httpx.post(f"{server.base}/api/plans", json={"scene_id": "museum", "weights": {"direction": 77}},
                              timeout=60).json()
        wait_for(lambda: httpx.get(f"{server.base}/api/viewer").json()["state"]["plan_id"] == api_plan["id"], 30,
                 what="the latest channel to show the API plan")
        await asyncio.sleep(1.0)
        for c in (ca, cb):
            try:
                await c.pump(lambda m: False, 0.5, "nothing")
            except AssertionError:
                pass
            assert not any(api_plan["id"] in x for x in gui_markdown(c)), "an API plan took over a session's viewer"
        for sess, plan in (("sess-a", a), ("sess-b", b)):
            st = httpx.get(f"{server.base}/api/viewer", headers={"X-Camtrack-Session": sess}).json()["state"]
            assert st["plan_id"] == plan["id"] and st["session"] == sess
        # A follows the API's plans: now it shows them
        r = _post(server, "/api/viewer/follow", "sess-a", json={"target": "api"})
        assert r.status_code == 200 and r.json()["watch"] == "api"
        await ca.wait(lambda m: any(api_plan["id"] in x for x in gui_markdown(ca)), 30, "A to follow the API")
        assert not any(api_plan["id"] in x for x in gui_markdown(cb))


def test_unknown_space_is_flat_and_names_are_text(server: LiveServer) -> None:
    scene = {"schema": "camtrack.scene/1", "name": "<img src=x onerror=alert(1)> [x](javascript:alert(2)) **b**",
             "units": "m", "bounds": [0, 0, 40, 20],
             "obstacles": [{"id": "wall", "polygon": [[18, 0], [20, 0], [20, 8], [18, 8]], "kind": "wall"},
                           {"id": "unknown-0", "polygon": [[30, 12], [40, 12], [40, 20], [30, 20]], "kind": "unknown"}],
             "tour": {"waypoints": [[4, 4], [36, 4]]}}
    r = httpx.post(f"{server.base}/api/scenes", json=scene, timeout=30)
    assert r.status_code == 201, r.text
    plan = _post(server, "/api/plans", "sess-u", json={"scene_id": r.json()["id"]}).json()
    assert _post(server, "/api/viewer/show", "sess-u", json={"plan_id": plan["id"]}).status_code == 200
    asyncio.run(_unknown(server, plan["id"]))


async def _unknown(server: LiveServer, plan_id: str) -> None:
    async with await connect(server.viewer_port, "sess-u") as ws:
        c = Client(ws)
        await c.wait(is_node("/world/obstacles_unknown"), 60, "the unknown space")
        await c.wait(lambda m: any(f"plan `{plan_id}`" in x for x in gui_markdown(c)), 30, "the status line")
        unknown = [m for m in c.find(is_node("/world/obstacles_unknown")) if "props" in m][-1]
        z = np.asarray(unknown["props"]["vertices"]).reshape(-1, 3)[:, 2]
        assert z.max() <= 0.05, "unknown space is a flat sheet, not a wall"
        assert unknown["props"]["opacity"] < 0.5
        walls = [m for m in c.find(is_node("/world/obstacles_both")) if "props" in m][-1]
        walls = np.asarray(walls["props"]["vertices"]).reshape(-1, 3)[:, 2]
        assert walls.max() >= 2.5
        status = next(x for x in gui_markdown(c) if f"plan `{plan_id}`" in x)
        assert "<img" not in status and "](javascript" not in status and "**b**" not in status
        assert "&lt;img" in status


def test_an_upload_from_a_page_shows_its_scene_in_that_sessions_viewer_only(server: LiveServer) -> None:
    """A page uploads the map it plans on next: its session's viewer shows that scene (no
    plan) at once; an upload without a session (another service) and a malformed session
    header change no viewer, and the upload is stored either way."""
    room = {"name": "upload room", "units": "m", "bounds": [0, 0, 5, 4], "obstacles": []}
    shown = _post(server, "/api/plans", "sess-up", json={"scene_id": "museum"}).json()
    assert _post(server, "/api/viewer/show", "sess-up", json={"plan_id": shown["id"]}).status_code == 200

    def state(sess=None):
        hdr = {"X-Camtrack-Session": sess} if sess else {}
        return httpx.get(f"{server.base}/api/viewer", headers=hdr, timeout=30).json()["state"]

    latest = state()
    other = httpx.post(f"{server.base}/api/scenes", json={**room, "name": "api upload"}, timeout=30)
    bad = httpx.post(f"{server.base}/api/scenes", json={**room, "name": "bad header"}, timeout=30,
                     headers={"X-Camtrack-Session": "x" * 300})
    assert other.status_code == 201 and bad.status_code == 201
    up = _post(server, "/api/scenes", "sess-up", json=room)
    assert up.status_code == 201
    wait_for(lambda: state("sess-up")["scene_id"] == up.json()["id"], 30, what="the session's viewer to show the upload")
    assert state("sess-up")["plan_id"] is None
    assert state()["scene_id"] == latest["scene_id"] and state()["plan_id"] == latest["plan_id"]
