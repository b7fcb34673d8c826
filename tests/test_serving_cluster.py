"""Several instances, one live system: two ``python -m app`` behind nginx, one PostgreSQL.

nginx is Debian's (``scripts/ensure_nginx.sh`` installs it; ``make test`` runs that), started
here on loopback with ``deploy/nginx.conf`` itself, its upstreams pointed at the two
instances. Checked: plans and tours made on one instance are served by the other; a page's
event stream on instance B hears of a plan made on A (PostgreSQL ``LISTEN`` / ``NOTIFY``)
within a second, and so does a stream through nginx; ``kill -9`` of one instance under load
loses no acknowledged plan and the other keeps serving through nginx.
"""

from __future__ import annotations

import concurrent.futures as cf
import random
import re
import shutil
import subprocess
import threading
import time
from pathlib import Path

import httpx
import orjson
import pytest

from _servers import ROOT, Server, free_port

pytestmark = [pytest.mark.timeout(300)]


def _nginx_binary() -> str:
    path = shutil.which("nginx") or ("/usr/sbin/nginx" if Path("/usr/sbin/nginx").exists() else None)
    if path is None:  # make test installs it; a missing one fails, never skips
        path = subprocess.run(["bash", str(ROOT / "scripts/ensure_nginx.sh")], check=True, text=True,
                              capture_output=True, timeout=600).stdout.strip()
    return path


class Nginx:
    """deploy/nginx.conf on loopback in front of ``upstreams`` (host:port strings)."""

    def __init__(self, workdir: Path, upstreams: list[str]) -> None:
        self.dir = workdir
        self.port = free_port()
        conf = (ROOT / "deploy/nginx.conf").read_text()
        servers = re.findall(r"server camtrack-[ab]:8000", conf)
        assert len(servers) == 2, "deploy/nginx.conf names two upstream servers"
        for old, new in zip(servers, upstreams):
            conf = conf.replace(old, f"server {new}", 1)
        conf = conf.replace("listen 80;", f"listen 127.0.0.1:{self.port};")
        paths = "".join(f"    {name}_temp_path {workdir}/{name};\n"
                        for name in ("client_body", "proxy", "fastcgi", "uwsgi", "scgi"))
        conf = conf.replace("http {\n", f"http {{\n    access_log {workdir}/access.log;\n{paths}", 1)
        workdir.mkdir(parents=True, exist_ok=True)
        (workdir / "nginx.conf").write_text(conf)
        self.proc: subprocess.Popen | None = None

    @property
    def base(self) -> str:
        return f"http://127.0.0.1:{self.port}"

    def __enter__(self) -> Nginx:
        cmd = [_nginx_binary(), "-p", str(self.dir), "-c", str(self.dir / "nginx.conf"),
               "-g", f"daemon off; pid {self.dir}/nginx.pid; error_log {self.dir}/error.log warn;"]
        self.proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.STDOUT)
        end = time.monotonic() + 20
        while True:
            try:
                if httpx.get(f"{self.base}/api/health", timeout=2).status_code == 200:
                    return self
            except httpx.TransportError:
                pass
            if self.proc.poll() is not None or time.monotonic() > end:
                err = (self.dir / "error.log").read_text() if (self.dir / "error.log").exists() else ""
                raise RuntimeError(f"nginx did not come up: {err[-2000:]}")
            time.sleep(0.05)

    def __exit__(self, *exc: object) -> None:
        if self.proc is not None and self.proc.poll() is None:
            self.proc.terminate()
            self.proc.wait(10)


class EventStream:
    """``GET /api/events`` read in a thread: (arrival time, event type, data) of each event."""

    def __init__(self, base: str) -> None:
        self.base = base
        self.events: list[tuple[float, str, dict]] = []
        self.ready = threading.Event()
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, daemon=True)

    def _run(self) -> None:
        # a read timeout past the server's 15 s keep-alive: a stream is never dropped while idle
        with httpx.Client(timeout=httpx.Timeout(5, read=30.0)) as c:
            while not self._stop.is_set():
                try:
                    with c.stream("GET", f"{self.base}/api/events") as r:
                        kind = None
                        for line in r.iter_lines():
                            self.ready.set()
                            if line.startswith("event: "):
                                kind = line[7:]
                            elif line.startswith("data: ") and kind:
                                self.events.append((time.monotonic(), kind, orjson.loads(line[6:])))
                            if self._stop.is_set():
                                return
                except httpx.HTTPError:
                    time.sleep(0.05)

    def first(self, kind: str, **match) -> tuple[float, dict] | None:
        for at, k, data in list(self.events):
            if k == kind and all(data.get(key) == v for key, v in match.items()):
                return at, data
        return None

    def __enter__(self) -> EventStream:
        self._thread.start()
        assert self.ready.wait(20), f"no event stream from {self.base}"
        return self

    def __exit__(self, *exc: object) -> None:
        self._stop.set()
        self._thread.join(5)


def _heard(stream: EventStream, kind: str, since: float, timeout: float = 5.0, **match) -> float:
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        hit = stream.first(kind, **match)
        if hit is not None:
            return hit[0] - since
        time.sleep(0.005)
    raise AssertionError(f"{stream.base} never heard {kind} {match}")


@pytest.fixture
def cluster(fresh_postgres_url, tmp_path):
    env = {"CAMTRACK_LOG_LEVEL": "info"}
    a = Server(tmp_path / "a", database_url=fresh_postgres_url, env=env)
    b = Server(tmp_path / "b", database_url=fresh_postgres_url, env=env)
    with cf.ThreadPoolExecutor(2) as ex:
        list(ex.map(lambda s: s.start(), (a, b)))
    try:
        with Nginx(tmp_path / "nginx", [f"127.0.0.1:{a.port}", f"127.0.0.1:{b.port}"]) as nginx:
            yield a, b, nginx
    finally:
        a.kill()
        b.kill()


def test_plans_tours_and_events_cross_instances(cluster):
    a, b, nginx = cluster
    with EventStream(a.base) as on_a, EventStream(b.base) as on_b, EventStream(nginx.base) as via_nginx, \
            httpx.Client(timeout=60) as c:
        for made_on, other_stream in ((a, on_b), (b, on_a)):
            t0 = time.monotonic()
            r = c.post(f"{made_on.base}/api/plans", json={"scene_id": "paper-fig4"},
                       headers={"X-Camtrack-Session": "tab-1"})
            assert r.status_code == 201, r.text
            pid = r.json()["id"]
            lag = _heard(other_stream, "plan_created", t0, id=pid)
            assert lag < 1.0, f"the other instance heard of {pid} after {lag:.3f} s"
            assert other_stream.first("plan_created", id=pid)[1]["session"] == "tab-1"
            other = b if made_on is a else a
            assert c.get(f"{other.base}/api/plans/{pid}").json() == r.json()
            _heard(via_nginx, "plan_created", t0, id=pid)
        # each event once per stream: an instance does not hear its own events back
        assert len([e for e in on_a.events if e[1] == "plan_created"]) == 2
        # through nginx, both instances serve the same plans
        ids = [c.post(f"{nginx.base}/api/plans", json={"scene_id": "paper-fig3"}).json()["id"] for _ in range(4)]
        for pid in ids:
            assert c.get(f"{a.base}/api/plans/{pid}").status_code == c.get(f"{b.base}/api/plans/{pid}").status_code == 200
        assert c.get(f"{a.base}/api/plans").json()["total"] == c.get(f"{b.base}/api/plans").json()["total"] == 6
        # tours: saved on one instance, served and announced on the other
        t0 = time.monotonic()
        r = c.post(f"{a.base}/api/tours", json={"name": "Shared tour", "scene_id": "paper-fig4",
                                                "waypoints": [[20, 20], [100, 100]]})
        assert r.status_code == 201, r.text
        tid = r.json()["id"]
        assert c.get(f"{b.base}/api/tours/{tid}").json()["name"] == "Shared tour"
        assert _heard(on_b, "tour_saved", t0, id=tid) < 1.0
        # requests through nginx carry a request id to the instance's log lines
        r = c.get(f"{nginx.base}/api/health", headers={"X-Request-Id": "from-the-client-1"})
        assert r.headers["x-request-id"] == "from-the-client-1"


def test_kill_9_of_one_instance_under_load(cluster):
    a, b, nginx = cluster
    acked: dict[str, bytes] = {}
    lock = threading.Lock()
    stop = threading.Event()
    failures: list[int] = []

    def writer(seed: int) -> None:
        rng = random.Random(seed)
        with httpx.Client(base_url=nginx.base, timeout=60) as c:
            while not stop.is_set():
                body = {"scene_id": rng.choice(["paper-fig3", "factory", "museum"]),
                        "weights": {"movement": rng.randint(0, 50)}}
                try:
                    r = c.post("/api/plans", json=body)
                except httpx.TransportError:
                    failures.append(-1)
                    continue
                if r.status_code == 201:
                    with lock:
                        acked[r.json()["id"]] = r.content
                elif r.status_code in (502, 503, 504):  # the dead instance's requests in flight, back-pressure
                    failures.append(r.status_code)
                    time.sleep(0.05)
                else:
                    raise AssertionError(f"{r.status_code}: {r.text[:300]}")

    threads = [threading.Thread(target=writer, args=(k,)) for k in range(4)]
    for t in threads:
        t.start()
    try:
        end = time.monotonic() + 30
        while len(acked) < 12 and time.monotonic() < end:
            time.sleep(0.02)
        before = len(acked)
        a.kill9()
        killed_at = time.monotonic()
        while len(acked) < before + 12 and time.monotonic() < killed_at + 30:
            time.sleep(0.02)
        after = len(acked) - before
    finally:
        stop.set()
        for t in threads:
            t.join(60)
    assert before >= 12 and after >= 12, (before, after)  # served before, and after, the kill
    with httpx.Client(base_url=nginx.base, timeout=60) as c:
        for pid, body in acked.items():
            r = c.get(f"/api/plans/{pid}")
            assert r.status_code == 200, f"acknowledged plan {pid} lost"
            assert orjson.loads(r.content) == orjson.loads(body)
        for _ in range(5):  # and the survivor keeps serving through nginx
            assert c.post("/api/plans", json={"scene_id": "paper-fig3"}).status_code == 201
        assert c.get("/api/health").status_code == 200
    assert len(failures) < 40, failures
    print(f"\nkill -9 under load: {before} plans before, {after} after, {len(failures)} failed requests "
          f"(in flight on the dead instance), every acknowledged plan intact")
