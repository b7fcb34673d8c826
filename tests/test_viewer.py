"""The viser viewer at the websocket level (no browser), against a real server subprocess.

A ``websockets`` client speaking ``viser-v1.1.1`` connects, receives the scene and the
plan, presses "Replan from here" (a ``GuiUpdateMessage``) and receives the new trajectory,
then presses Play and sees the guide node move over time.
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
            for m in decode(raw):
                self.messages.append((time.monotonic(), m))
                if until(m):
                    return m

    def find(self, pred):
        return [m for _, m in self.messages if pred(m)]


def gui_uuid(client: Client, label: str) -> str:
    hits = client.find(lambda m: m.get("type", "").startswith("Gui") and (m.get("props") or {}).get("label") == label)
    assert hits, f"no GUI element labelled {label!r}"
    return hits[-1]["uuid"]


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
    asyncio.run(_session(server, plan_id))


async def _session(server: LiveServer, plan_id: str) -> None:
    async with websockets.connect(f"ws://127.0.0.1:{server.viewer_port}", subprotocols=["viser-v1.1.1"],
                                  max_size=None, open_timeout=30) as ws:
        c = Client(ws)
        await ws.send(camera_message())  # a client counts as connected after its first camera message

        # 1. the scene and the plan
        def is_node(name: str, type_: str | None = None):
            return lambda m: m.get("name") == name and (type_ is None or m.get("type") == type_)

        await c.pump(lambda m: (m.get("props") or {}).get("label") == "Through the camera", 60, "the per-client GUI")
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
        assert abs(new["replanned_from"]["from_t"] - 40.0) < 1e-6
        pts = np.asarray(new_path["props"]["points"]).reshape(-1, 3)
        assert len(pts) == 2 * (len(new["samples"]) - 1)  # segments: (N - 1) x 2 points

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
