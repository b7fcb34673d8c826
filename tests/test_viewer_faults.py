"""Issue 6 section 4 (second half): slow and vanishing clients must not stall the server.

Against one real ``python -m app`` subprocess (viewer on), traffic on 127.0.0.1 only:

(a) a viser websocket client that connects and then never reads (receive buffer shrunk to
    4 KiB, ``max_queue=1``), pinned by a burst of heavy scene rebuilds until the server has
    megabytes queued for it, while a second client reads: during ~5 s of playback the
    reader keeps getting ``/guide`` pose updates at >= 10 / s, a newly connecting client
    still gets the whole scene, and ``GET /api/health`` (polled every 100 ms) stays < 1 s;
(b) viser clients that vanish abruptly (TCP reset, no close frame) mid-animation and
    mid-scene-dump: the reader keeps its update rate, the API answers, the server drops
    their sockets, and the server log holds no traceback;
(c) an SSE client (``GET /api/events``) that never reads plus one that resets abruptly:
    two well-behaved SSE clients still get every ``plan_created`` promptly. (Its few hundred
    events, ~50 kB, fit in the kernel's loopback send buffer, ~2.8 MB here, so uvicorn never
    blocks on it within the test; what bounds a stream that does block is the bus's
    per-subscriber queue, tested on a real EventBus: 256 events, the oldest dropped.)

Viser 1.1.1 (read from its source): each connection has its own producer tasks, one per
message buffer, so a blocked ``websocket.send`` parks only that connection's task; the
shared broadcast buffer replaces messages with the same redundancy key (a node's newer
pose or geometry replaces the older one), so a stalled client's backlog stays bounded by
the number of scene nodes, and it catches up with the newest state. Its keepalive ping
(20 s + 20 s timeout) eventually closes a client that reads nothing at all.
"""

from __future__ import annotations

import asyncio
import math
import re
import shutil
import socket
import statistics
import struct
import subprocess
import threading
import time


import httpx
import pytest

from tests._live_server import LiveServer, start_server, wait_for
from tests.test_viewer import camera_message, decode

import websockets  # noqa: E402  (a pinned dev dependency: a missing one fails, never skips)

pytestmark = pytest.mark.timeout(180)

SUBPROTOCOL = "viser-v1.1.1"


# -- helpers -----------------------------------------------------------------------------
class HealthPoller:
    """GET /api/health every ``interval`` s in a thread; records each latency (s)."""

    def __init__(self, base: str, interval: float = 0.1) -> None:
        self.base, self.interval = base, interval
        self.latencies: list[float] = []
        self.failures: list[str] = []
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, name="health-poller", daemon=True)

    def _run(self) -> None:
        with httpx.Client(base_url=self.base, timeout=10) as c:
            nxt = time.monotonic()
            while not self._stop.is_set():
                t = time.perf_counter()
                try:
                    r = c.get("/api/health")
                    if r.status_code != 200:
                        self.failures.append(f"HTTP {r.status_code}")
                except httpx.HTTPError as e:
                    self.failures.append(repr(e))
                self.latencies.append(time.perf_counter() - t)
                nxt += self.interval
                self._stop.wait(max(0.0, nxt - time.monotonic()))

    def __enter__(self) -> HealthPoller:
        self._thread.start()
        return self

    def __exit__(self, *exc: object) -> None:
        self._stop.set()
        self._thread.join(timeout=15)

    def summary(self) -> dict:
        lat = sorted(self.latencies)
        if not lat:
            return {"n": 0}

        def q(p: float) -> float:
            return lat[min(len(lat) - 1, math.ceil(p * len(lat)) - 1)] * 1000

        return {"n": len(lat), "p50_ms": q(0.5), "p99_ms": q(0.99), "max_ms": lat[-1] * 1000,
                "mean_ms": statistics.fmean(lat) * 1000}


def server_send_q(viewer_port: int, peer_port: int) -> int | None:
    """Bytes the server has queued in the kernel for one client (``ss``'s Send-Q)."""
    if shutil.which("ss") is None:
        return None
    out = subprocess.run(["ss", "-tnH", "state", "established", f"( sport = :{viewer_port} )"],
                         capture_output=True, text=True, timeout=10).stdout
    for line in out.splitlines():
        parts = line.split()
        if len(parts) >= 4 and parts[-1].endswith(f":{peer_port}"):
            return int(parts[1])
    return None


def established_to(port: int) -> int | None:
    if shutil.which("ss") is None:
        return None
    out = subprocess.run(["ss", "-tnH", "state", "established", f"( sport = :{port} )"],
                         capture_output=True, text=True, timeout=10).stdout
    return len([ln for ln in out.splitlines() if ln.strip()])


def reset(sock: socket.socket) -> None:
    """Drop a TCP connection with a reset: no close frame, no FIN."""
    sock.setsockopt(socket.SOL_SOCKET, socket.SO_LINGER, struct.pack("ii", 1, 0))
    sock.close()


def ws_reset(ws) -> None:
    """Drop a websocket client's TCP connection with a reset (SO_LINGER 0, then close)."""
    ws.transport.get_extra_info("socket").setsockopt(socket.SOL_SOCKET, socket.SO_LINGER, struct.pack("ii", 1, 0))
    ws.transport.abort()


def small_socket(port: int, rcvbuf: int = 4096) -> socket.socket:
    s = socket.socket()
    s.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, rcvbuf)  # before connect: sets the window
    s.connect(("127.0.0.1", port))
    return s


async def viser_connect(port: int, **kw):
    ws = await websockets.connect(f"ws://127.0.0.1:{port}", subprotocols=[SUBPROTOCOL], max_size=None,
                                  compression=None, open_timeout=30, **kw)
    await ws.send(camera_message())  # a client counts as connected after its first camera message
    return ws


class Reader:
    """A well-behaved viser client that reads in a task and counts ``/guide`` pose updates."""

    def __init__(self, ws) -> None:
        self.ws = ws
        self.guide_at: list[float] = []
        self.names: set[str] = set()
        self.bytes = 0
        self.task = asyncio.create_task(self._run())

    async def _run(self) -> None:
        try:
            async for raw in self.ws:
                if isinstance(raw, str):
                    continue
                self.bytes += len(raw)
                now = time.monotonic()
                for m in decode(raw):
                    name = m.get("name")
                    if name:
                        self.names.add(name)
                    if m.get("type") == "SetPositionMessage" and name == "/guide":
                        self.guide_at.append(now)
        except websockets.ConnectionClosed:
            pass

    def rate(self, t0: float, t1: float) -> float:
        return sum(1 for t in self.guide_at if t0 <= t <= t1) / max(t1 - t0, 1e-9)

    def max_gap(self, t0: float, t1: float) -> float:
        ts = [t0, *[t for t in self.guide_at if t0 <= t <= t1], t1]
        return max(b - a for a, b in zip(ts, ts[1:]))

    async def close(self) -> None:
        await self.ws.close()
        self.task.cancel()
        await asyncio.gather(self.task, return_exceptions=True)


async def wait_async(cond, timeout: float, what: str, interval: float = 0.05):
    end = time.monotonic() + timeout
    while True:
        v = cond()
        if v:
            return v
        if time.monotonic() > end:
            raise AssertionError(f"timed out after {timeout} s waiting for {what}")
        await asyncio.sleep(interval)


def heavy_scene() -> dict:
    """A 200 x 200 scene with 648 round 48-gon pillars in its upper half (about 5 MB of mesh)."""
    obstacles = []
    for i in range(36):
        for j in range(18):
            cx, cy = 12.5 + 5 * i, 105 + 5 * j
            ring = [[round(cx + 1.2 * math.cos(a), 4), round(cy + 1.2 * math.sin(a), 4)]
                    for a in (2 * math.pi * k / 48 for k in range(48))]
            obstacles.append({"id": f"p{i}_{j}", "polygon": ring, "blocks": "both", "height": 2.0})
    return {"schema": "camtrack.scene/1", "name": "Heavy pillars", "units": "m", "bounds": [0, 0, 200, 200],
            "obstacles": obstacles, "tour": {"waypoints": [[20, 30], [100, 40], [180, 30]]}}


def no_tracebacks(server: LiveServer) -> None:
    log = server.log()
    assert "Traceback" not in log, log[-4000:]
    assert not re.search(r"^(ERROR|Exception)", log, re.M), log[-4000:]


# -- fixtures ----------------------------------------------------------------------------
@pytest.fixture(scope="module")
def server(tmp_path_factory: pytest.TempPathFactory):
    srv = start_server(tmp_path_factory.mktemp("viewer-faults") / "data")
    yield srv
    srv.stop()


@pytest.fixture(scope="module")
def plans(server: LiveServer) -> dict[str, str]:
    """Plan ids: ``light`` (museum) and ``heavy`` (an uploaded 648-pillar scene); museum shown."""
    with httpx.Client(base_url=server.base, timeout=120) as c:
        r = c.post("/api/scenes", json=heavy_scene())
        assert r.status_code == 201, r.text
        heavy_scene_id = r.json()["id"]
        r = c.post("/api/plans", json={"scene_id": heavy_scene_id})
        assert r.status_code == 201, r.text
        heavy = r.json()["id"]
        r = c.post("/api/plans", json={"scene_id": "museum"})
        assert r.status_code == 201, r.text
        light = r.json()["id"]
        wait_for(lambda: c.get("/api/viewer").json()["state"]["plan_id"] == light, 60,
                 what="the viewer to show the museum plan")
    return {"light": light, "heavy": heavy}


def play(server: LiveServer) -> None:
    r = httpx.post(f"{server.base}/api/viewer/playback", json={"t": 0.0, "playing": True, "speed": 1.0}, timeout=30)
    assert r.status_code == 200 and r.json()["playing"] is True, r.text


# -- (a) a client that never reads ---------------------------------------------------------
def test_client_that_never_reads_stalls_no_one(server: LiveServer, plans: dict[str, str]) -> None:
    figures = asyncio.run(_never_reads(server, plans))
    print(f"\nnever-reading viser client: server had {figures['send_q'] / 1e6:.2f} MB queued for it "
          f"(kernel; {figures['pushed_mb']:.1f} MB pushed to the reader meanwhile); reader got "
          f"{figures['rate']:.1f} guide updates/s over {figures['span']:.1f} s of playback "
          f"(longest gap {figures['gap'] * 1000:.0f} ms); a new client got the scene in "
          f"{figures['join_s']:.2f} s; /api/health p50 {figures['health']['p50_ms']:.1f} ms, "
          f"p99 {figures['health']['p99_ms']:.1f} ms, max {figures['health']['max_ms']:.1f} ms "
          f"({figures['health']['n']} polls)")
    no_tracebacks(server)


async def _never_reads(server: LiveServer, plans: dict[str, str]) -> dict:
    vport = server.viewer_port
    sock = small_socket(vport)
    peer = sock.getsockname()[1]
    slow = await websockets.connect(f"ws://127.0.0.1:{vport}", sock=sock, subprotocols=[SUBPROTOCOL],
                                    max_size=None, max_queue=1, compression=None, open_timeout=30)
    await slow.send(camera_message())
    # from here on nobody reads `slow`: its library stops after one queued frame, its 4 KiB
    # kernel buffer fills, and everything else piles up on the server side
    reader = Reader(await viser_connect(vport))
    await wait_async(lambda: "/guide" in reader.names, 60, "the reader to receive the plan")
    with HealthPoller(server.base, 0.1) as health:
        async with httpx.AsyncClient(base_url=server.base, timeout=60) as api:
            # pin the slow client: rebuild the heavy scene a few times (each ~5 MB to every client)
            b0 = reader.bytes
            for _ in range(2):
                before = reader.bytes
                r = await api.post("/api/viewer/show", json={"plan_id": plans["heavy"]})
                assert r.status_code == 200, r.text
                # wait until the rebuild has gone out (viser coalesces a node replaced before it is sent)
                await wait_async(lambda: reader.bytes - before > 3e6, 60, "the reader to receive the heavy scene")
                r = await api.post("/api/viewer/show", json={"plan_id": plans["light"]})
                assert r.status_code == 200, r.text
            send_q = server_send_q(vport, peer)
            if send_q is not None:
                assert send_q > 1_000_000, f"the slow client is not backed up (Send-Q {send_q})"
            pushed_mb = (reader.bytes - b0) / 1e6

            await asyncio.to_thread(play, server)
            t0 = time.monotonic()
            await asyncio.sleep(5.0)
            t1 = time.monotonic()
            rate, gap = reader.rate(t0 + 0.5, t1), reader.max_gap(t0 + 0.5, t1)

            # a client connecting now still gets the whole scene
            tj = time.monotonic()
            joiner = Reader(await viser_connect(vport))
            await wait_async(lambda: {"/plan/guide_path", "/world/obstacles_both", "/guide"} <= joiner.names, 30,
                             "a new client to receive the scene")
            join_s = time.monotonic() - tj
            await joiner.close()
            assert (await api.get("/api/viewer")).json()["state"]["playing"] is True
        still = server_send_q(vport, peer)
    summary = health.summary()
    try:
        assert rate >= 10, f"the reading client got only {rate:.1f} guide updates/s"
        assert gap < 1.0, f"the reading client saw no update for {gap:.2f} s"
        assert not health.failures, health.failures[:5]
        assert summary["max_ms"] < 1000, summary
        if send_q is not None:
            assert still is not None and still > 0, "the slow client's connection went away or drained"
    finally:
        slow.transport.abort()
        await reader.close()
    return {"send_q": send_q or 0, "pushed_mb": pushed_mb, "rate": rate, "gap": gap, "span": t1 - t0 - 0.5,
            "join_s": join_s, "health": summary}


# -- (b) clients that vanish mid-animation ---------------------------------------------------
def test_abrupt_disconnects_mid_animation(server: LiveServer, plans: dict[str, str]) -> None:
    figures = asyncio.run(_abrupt(server, plans))
    print(f"\n{figures['dropped']} viser clients reset mid-animation / mid-scene-dump: reader kept "
          f"{figures['rate']:.1f} guide updates/s (longest gap {figures['gap'] * 1000:.0f} ms); "
          f"/api/health max {figures['health']['max_ms']:.1f} ms; server sockets left: {figures['left']}")
    no_tracebacks(server)


async def _abrupt(server: LiveServer, plans: dict[str, str]) -> dict:
    vport = server.viewer_port
    await asyncio.to_thread(lambda: httpx.post(f"{server.base}/api/viewer/show", json={"plan_id": plans["light"]},
                                               timeout=60).raise_for_status())
    await asyncio.to_thread(play, server)
    reader = Reader(await viser_connect(vport))
    await wait_async(lambda: len(reader.guide_at) > 10, 60, "the reader to see the animation")
    dropped = 0
    with HealthPoller(server.base, 0.1) as health:
        t0 = time.monotonic()
        for wave in range(3):
            # mid-animation: clients that have seen the guide move
            victims = [Reader(await viser_connect(vport)) for _ in range(3)]
            await wait_async(lambda: all(len(v.guide_at) >= 3 for v in victims), 30, "the victims to animate")
            for v in victims:
                v.task.cancel()
                ws_reset(v.ws)
                dropped += 1
            # mid-scene-dump: gone right after the handshake (the heavy scene on show in wave 1)
            if wave == 1:
                r = httpx.post(f"{server.base}/api/viewer/show", json={"plan_id": plans["heavy"]}, timeout=60)
                assert r.status_code == 200, r.text
            for _ in range(2):
                ws = await viser_connect(vport)
                ws_reset(ws)
                dropped += 1
            if wave == 1:
                r = httpx.post(f"{server.base}/api/viewer/show", json={"plan_id": plans["light"]}, timeout=60)
                assert r.status_code == 200, r.text
                await asyncio.to_thread(play, server)
            await asyncio.sleep(0.5)
        # a page script's view of the API while all that happened
        r = httpx.get(f"{server.base}/api/viewer", timeout=10)
        assert r.status_code == 200 and r.json()["state"]["plan_id"] == plans["light"]
        t_mid = time.monotonic()
        await asyncio.sleep(2.0)
        t1 = time.monotonic()
    rate = reader.rate(t_mid, t1)
    overall_gap = reader.max_gap(t0, t1)
    left = await asyncio.to_thread(lambda: wait_for(lambda: established_to(vport) in (1, None) and
                                                    (established_to(vport) or 1), 20, what="dead sockets to close"))
    await reader.close()
    summary = health.summary()
    assert rate >= 10, f"the reader got only {rate:.1f} guide updates/s after the resets"
    assert overall_gap < 2.0, f"the reader saw no update for {overall_gap:.2f} s"
    assert not health.failures, health.failures[:5]
    assert summary["max_ms"] < 1000, summary
    return {"dropped": dropped, "rate": rate, "gap": overall_gap, "health": summary, "left": left}


# -- (c) server-sent events -------------------------------------------------------------------
class SSEReader(threading.Thread):
    """A well-behaved ``GET /api/events`` client on a raw socket; records (time, type, data)."""

    def __init__(self, port: int) -> None:
        super().__init__(daemon=True)
        self.sock = socket.create_connection(("127.0.0.1", port), timeout=30)
        self.sock.sendall(b"GET /api/events HTTP/1.1\r\nHost: 127.0.0.1\r\nAccept: text/event-stream\r\n\r\n")
        self.events: list[tuple[float, str, str]] = []
        self._halt = threading.Event()
        self.start()

    def run(self) -> None:
        buf = b""
        self.sock.settimeout(0.5)
        while not self._halt.is_set():
            try:
                chunk = self.sock.recv(65536)
            except TimeoutError:
                continue
            except OSError:
                return
            if not chunk:
                return
            buf += chunk
            while b"\n\n" in buf:
                block, buf = buf.split(b"\n\n", 1)
                fields = dict(ln.split(": ", 1) for ln in block.decode(errors="replace").splitlines()
                              if ": " in ln and not ln.startswith(":"))
                if "event" in fields:
                    self.events.append((time.monotonic(), fields["event"], fields.get("data", "")))

    def got(self, plan_id: str) -> float | None:
        for t, ev, data in list(self.events):
            if ev == "plan_created" and plan_id in data:
                return t
        return None

    def stop(self) -> None:
        self._halt.set()
        self.join(timeout=5)
        self.sock.close()


def test_sse_slow_and_vanishing_clients(server: LiveServer, plans: dict[str, str]) -> None:
    port = int(server.base.rsplit(":", 1)[1])
    req = b"GET /api/events HTTP/1.1\r\nHost: 127.0.0.1\r\nAccept: text/event-stream\r\n\r\n"
    slow = small_socket(port)
    slow.sendall(req)  # ... and never read
    vanishing = socket.create_connection(("127.0.0.1", port), timeout=30)
    vanishing.sendall(req)
    head = b""
    while b"event: state" not in head:  # it has its hello: the stream is live
        chunk = vanishing.recv(65536)
        assert chunk, "the stream closed"
        head += chunk
    good = [SSEReader(port) for _ in range(2)]
    try:
        wait_for(lambda: all(any(ev == "state" for _, ev, _ in g.events) for g in good), 30,
                 what="the SSE clients' hello")
        reset(vanishing)
        # give the never-reading stream a backlog: a few hundred state events
        with httpx.Client(base_url=server.base, timeout=30) as c:
            for i in range(300):
                c.post("/api/viewer/playback", json={"speed": 1.0 + (i % 8) * 0.25})
            delays = []
            with HealthPoller(server.base, 0.1) as health:
                for _ in range(5):
                    t = time.monotonic()
                    r = c.post("/api/plans", json={"scene_id": "museum", "weights": {"distance": 100 + len(delays)}})
                    assert r.status_code == 201, r.text
                    pid = r.json()["id"]
                    wait_for(lambda: all(g.got(pid) for g in good), 10, what=f"plan_created {pid} on every stream")
                    delays.append(max(g.got(pid) for g in good) - t)
                # everything is still served: a new stream gets its hello at once
                late = SSEReader(port)
                wait_for(lambda: any(ev == "state" for _, ev, _ in late.events), 10, what="a new stream's hello")
                late.stop()
        summary = health.summary()
        print(f"\nSSE with a never-reading and a reset client: plan_created reached both good streams "
              f"{statistics.median(delays) * 1000:.0f} ms (median; max {max(delays) * 1000:.0f} ms) after the "
              f"POST was sent; /api/health max {summary['max_ms']:.1f} ms")
        assert max(delays) < 5.0
        assert summary["max_ms"] < 1000, summary
    finally:
        for g in good:
            g.stop()
        reset(slow)
    no_tracebacks(server)


def test_event_bus_bounds_a_stalled_subscriber() -> None:
    """A real EventBus: a subscriber that never consumes keeps only the newest 256 events."""
    from app.events import QUEUE_MAX, EventBus

    async def main() -> None:
        bus = EventBus()
        stalled, live = bus.subscribe(), bus.subscribe()
        got: list[int] = []

        async def consume() -> None:
            while len(got) < 2000:
                got.append((await live.get())["n"])

        task = asyncio.create_task(consume())
        for n in range(2000):
            bus.publish("state", n=n)
            if n % 100 == 0:
                await asyncio.sleep(0)
        await asyncio.wait_for(task, 10)
        assert got == list(range(2000)), "the live subscriber lost events"
        assert stalled.qsize() == QUEUE_MAX
        kept = [stalled.get_nowait()["n"] for _ in range(QUEUE_MAX)]
        assert kept == list(range(2000 - QUEUE_MAX, 2000)), "the stalled subscriber keeps the newest"

    asyncio.run(main())
