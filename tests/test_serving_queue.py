"""Admission and cancellation on a real uvicorn (``python -m app``), with concurrent clients.

- A burst of 30 plans on 2 workers, each a tour's first plan (paper-fig4 with the optimal
  planner and a camera radius of its own, so that no plan reuses another's tables or
  verdicts: ~0.1-0.3 s each on these cores), is queued, not refused: every one is answered 201, the queue depth shows in ``/api/health``
  and ``/metrics`` meanwhile, and health keeps answering (the tight figures -- health under
  100 ms, the burst's p50 / p95 -- are ``make bench``'s: benchmarks/bench_burst.py).
- A client that disconnects mid-plan cancels it: the worker is free again soon after, the
  process's CPU goes back to idle, nothing is stored; one that disconnects while queued
  leaves the queue.
"""

from __future__ import annotations

import concurrent.futures as cf
import json
import os
import socket
import threading
import time

import httpx
import pytest

from _servers import Server

BURST = {"scene_id": "paper-fig4", "planner": "optimal"}


def first_plan(i: int) -> dict:
    """The burst's ``i``-th request: :data:`BURST` with a camera radius of its own (the scene's
    0.5 times 1 + (i + 1) / 1000), a legality no other request shares: a whole first plan's work."""
    return {**BURST, "params": {"camera_radius": 0.5 * (1 + (i + 1) / 1000)}}


SLOW = {"scene_id": "paper-fig4", "planner": "optimal", "params": {"dphi_deg": 0.6}}  # ~4 s in process

pytestmark = [pytest.mark.timeout(240)]


class HealthWatch:
    """Polls ``/api/health`` every ``period`` s in a thread: latencies and the largest queue."""

    def __init__(self, base: str, period: float = 0.02) -> None:
        self.base, self.period = base, period
        self.latencies: list[float] = []
        self.max_queued = 0
        self.failures: list[str] = []
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, daemon=True)

    def _run(self) -> None:
        with httpx.Client(base_url=self.base, timeout=10) as c:
            while not self._stop.is_set():
                t0 = time.perf_counter()
                try:
                    r = c.get("/api/health")
                    self.latencies.append(time.perf_counter() - t0)
                    if r.status_code != 200:
                        self.failures.append(f"{r.status_code}")
                    else:
                        self.max_queued = max(self.max_queued, r.json()["planning_queued"])
                except httpx.HTTPError as e:
                    self.failures.append(repr(e))
                self._stop.wait(self.period)

    def __enter__(self) -> HealthWatch:
        self._thread.start()
        return self

    def __exit__(self, *exc: object) -> None:
        self._stop.set()
        self._thread.join(15)


def _metric(base: str, name: str) -> float:
    text = httpx.get(f"{base}/metrics", timeout=10).text
    for line in text.splitlines():
        if line.startswith(name + " ") or line.startswith(name + "{"):
            if line.split(" ")[0] == name or line.startswith(name + "{"):
                return float(line.rsplit(" ", 1)[1])
    return 0.0


def test_a_burst_of_30_plans_is_queued_and_all_served(tmp_path):
    # the default 10 s wait holds 30 plans of 0.3 s on 2 workers (4.5 s); a longer one keeps the
    # test meaningful on a machine slowed down by other work (bench_burst.py uses the defaults)
    env = {"CAMTRACK_QUEUE_WAIT_S": "60", "CAMTRACK_PLAN_DEADLINE_S": "30"}
    with Server(tmp_path / "data", env=env) as server:
        httpx.post(f"{server.base}/api/plans", json=BURST, timeout=60).raise_for_status()  # warm the scene
        barrier = threading.Barrier(30)

        def post(i: int) -> tuple[int, float]:
            with httpx.Client(timeout=60) as c:
                barrier.wait(30)
                t0 = time.perf_counter()
                r = c.post(f"{server.base}/api/plans", json=first_plan(i))
                return r.status_code, time.perf_counter() - t0

        with HealthWatch(server.base) as health, cf.ThreadPoolExecutor(30) as ex:
            results = list(ex.map(post, range(30)))
        codes = [code for code, _ in results]
        assert codes == [201] * 30, codes
        assert health.max_queued >= 5, health.max_queued  # they waited in the queue, visibly
        assert not health.failures, health.failures[:5]
        assert max(health.latencies) < 2.0, max(health.latencies)  # generous here; bench_burst.py: < 100 ms
        assert max(took for _, took in results) < 90.0  # within queue_wait_s + plan_deadline_s
        assert httpx.get(f"{server.base}/api/plans", timeout=10).json()["total"] == 31
        assert _metric(server.base, "camtrack_rejections_total") == 0.0
        assert _metric(server.base, "camtrack_queue_depth") == 0.0


def _send_and_hold(port: int, body: dict, headers: str = "") -> socket.socket:
    """Send a plan request on a raw socket and keep the connection open (no read)."""
    data = json.dumps(body).encode()
    s = socket.create_connection(("127.0.0.1", port), timeout=30)
    s.sendall(b"POST /api/plans HTTP/1.1\r\nHost: 127.0.0.1\r\nContent-Type: application/json\r\n"
              + headers.encode() + b"Content-Length: " + str(len(data)).encode() + b"\r\n\r\n" + data)
    return s


def _wait(cond, timeout: float, what: str) -> float:
    end = time.monotonic() + timeout
    while not cond():
        if time.monotonic() > end:
            raise AssertionError(f"timed out waiting for {what}")
        time.sleep(0.002)
    return time.monotonic()


def _cpu_s(pid: int) -> float:
    with open(f"/proc/{pid}/stat") as f:
        fields = f.read().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def test_a_client_that_disconnects_cancels_its_plan(tmp_path):
    env = {"CAMTRACK_MAX_CONCURRENT_PLANS": "1", "CAMTRACK_LOG_LEVEL": "info"}
    with Server(tmp_path / "data", env=env) as server, httpx.Client(base_url=server.base, timeout=30) as c:

        def health() -> dict:
            return c.get("/api/health").json()

        running = _send_and_hold(server.port, SLOW)
        _wait(lambda: health()["planning_busy"] == 1, 30, "the slow plan to start")
        queued = _send_and_hold(server.port, SLOW)
        _wait(lambda: health()["planning_queued"] == 1, 30, "the second plan to queue")

        queued.close()  # gone while waiting: it leaves the queue, the running plan goes on
        _wait(lambda: health()["planning_queued"] == 0, 5, "the queue to empty")
        assert health()["planning_busy"] == 1

        time.sleep(0.3)  # well into the search
        closed = time.monotonic()
        running.close()
        freed = _wait(lambda: health()["planning_busy"] == 0, 10, "the worker to be free")
        assert freed - closed < 2.0, freed - closed  # generous; the server's own figure is below
        assert _metric(server.base, "camtrack_cancellations_total") == 2.0
        # the server's measure, from the disconnect seen to the worker free (bench: p95 < 50 ms)
        assert _metric(server.base, 'camtrack_cancel_seconds_bucket{le="0.25"}') >= 1.0

        # nothing keeps burning CPU, nothing was stored
        cpu0, wall0 = _cpu_s(server.proc.pid), time.monotonic()
        time.sleep(1.0)
        used = _cpu_s(server.proc.pid) - cpu0
        assert used < 0.25 * (time.monotonic() - wall0), f"{used:.2f} s of CPU in the second after the cancel"
        assert c.get("/api/plans").json()["total"] == 0
        # and the worker serves the next plan at once
        r = c.post("/api/plans", json={"scene_id": "paper-fig3"})
        assert r.status_code == 201, r.text
        log = server.log.read_text()
        assert '"event": "cancelled"' in log and '"freed_ms"' in log
        assert '"level": "error"' not in log, log[-3000:]
