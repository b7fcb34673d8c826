"""Issue 6 section 7: replan storms. A real server, real headless Chromium, ten raw viser clients.

The page (``/``, paper-fig4, 515 steps) gets 100 weight-slider ``input`` events in 2 s,
alternating the distance and the direction weight, each to a new value. They come in 20
bursts of 5 (2 ms apart, bursts 100 ms apart): a gap longer than the page's 60 ms debounce
ends each burst, so the page really sends up to ~20 plan requests in 2 s, each superseding
(aborting) the one before -- the worst case for the server. (Evenly spaced 20 ms events
would all be swallowed by the debounce; the benchmark measures both.) Meanwhile:

- a thread polls ``GET /api/health`` every 50 ms: p99 < 100 ms (the max is reported);
- ten viser websocket clients stay connected and read everything.

Then every client must end on the plan of the last setting, within a few seconds:

- the page: ``window.__camtrack.planId``, its status line, and the stored plan's weights;
- the viewer: ``GET /api/viewer`` ``state.plan_id``;
- each viser client: the viewer's status markdown names the shown plan (``plan `<id>```);
  that id is the robust signal (one GUI element, updated once per shown plan), and it is
  cross-checked against the geometry each client received last for ``/plan/guide_path``
  (its segments' end points equal the stored plan's guide samples).

Coalescing: the viewer's shows must not pile up. The test counts the plans each viser
client saw named and the page's ``POST /api/viewer/show`` calls; neither may exceed the
page's plan requests, and all settle within seconds of the last change.
"""

from __future__ import annotations

import asyncio
import math
import re
import sqlite3
import threading
import time
from dataclasses import dataclass, field

import httpx
import numpy as np
import pytest

from tests._live_server import LiveServer, start_server, wait_for
from tests.test_viewer import camera_message, decode
from tests.test_viewer_faults import HealthPoller

import websockets  # noqa: E402  (a pinned dev dependency: a missing one fails, never skips)

pytestmark = [pytest.mark.timeout(240)]

T = 60_000  # ms, for page waits on a loaded machine
PLAN_RE = re.compile(r"plan `([A-Za-z0-9_-]{12})`")
SUBPROTOCOL = "viser-v1.1.1"

# 100 input events over 2 s: (delay from the start in ms, slider, value)


def storm_schedule(pattern: str = "bursts", n: int = 100, span_ms: float = 2000.0) -> list[tuple[float, str, float]]:
    out = []
    for i in range(n):
        if pattern == "bursts":  # 20 bursts of 5 events 2 ms apart, bursts 100 ms apart
            at = (i // 5) * (span_ms / (n / 5)) + (i % 5) * 2.0
        else:  # evenly spaced
            at = i * span_ms / n
        key = "distance" if i % 2 == 0 else "direction"
        value = 105.0 + 5 * (i // 2) if key == "distance" else 5.0 + 5 * (i // 2)
        out.append((at, key, value))
    return out


STORM_JS = """
async (schedule) => {
  const t0 = performance.now();
  let lastAt = 0;
  for (const [at, key, value] of schedule) {
    const wait = t0 + at - performance.now();
    if (wait > 0) await new Promise((r) => setTimeout(r, wait));
    const el = document.getElementById(`s-${key}`);
    el.value = String(value);
    el.dispatchEvent(new Event("input", { bubbles: true }));
    lastAt = performance.timeOrigin + performance.now();
  }
  return { lastAt, tookMs: performance.now() - t0 };
}
"""


# -- ten viser clients in their own event loop ------------------------------------------------
@dataclass
class ViserWatcher:
    """One reading viser client: which plan the status markdown names, and the last guide path."""

    index: int
    plan_id: str | None = None
    plan_at: float = 0.0             # time.time() when the current plan_id arrived
    plans_seen: list[str] = field(default_factory=list)
    guide_path: np.ndarray | None = None
    status_uuid: str | None = None     # the status markdown's GUI element
    error: str | None = None

    def on(self, m: dict, now: float) -> None:
        t = m.get("type", "")
        if t == "LineSegmentsMessage" and m.get("name") == "/plan/guide_path":
            self.guide_path = np.asarray(m["props"]["points"], dtype=np.float32).reshape(-1, 3)
        if t == "GuiMarkdownMessage":
            content = (m.get("props") or {}).get("_markdown")
        elif t == "GuiUpdateMessage":
            content = (m.get("updates") or {}).get("_markdown")
        else:
            return
        # only the status line reads "**<scene>** · plan `<id>` · ..." (app/viewer/gui.py ViewerGui.show_plan)
        if not content or " · plan `" not in content:
            return
        self.status_uuid = self.status_uuid or m.get("uuid")
        hit = PLAN_RE.search(content)
        if m.get("uuid") == self.status_uuid and hit and hit.group(1) != self.plan_id:
            self.plan_id, self.plan_at = hit.group(1), now
            self.plans_seen.append(self.plan_id)


class ViserCrowd:
    """``n`` viser clients reading in a background thread's event loop."""

    def __init__(self, port: int, n: int = 10) -> None:
        self.port, self.n = port, n
        self.watchers = [ViserWatcher(i) for i in range(n)]
        self.loop = asyncio.new_event_loop()
        self._ready = threading.Event()
        self._stopping: asyncio.Event | None = None
        self.thread = threading.Thread(target=self._run, name="viser-crowd", daemon=True)

    def __enter__(self) -> ViserCrowd:
        self.thread.start()
        if not self._ready.wait(60):
            raise AssertionError("the viser clients did not connect")
        return self

    def __exit__(self, *exc: object) -> None:
        if self._stopping is not None:
            self.loop.call_soon_threadsafe(self._stopping.set)
        self.thread.join(timeout=30)

    def _run(self) -> None:
        asyncio.set_event_loop(self.loop)
        self.loop.run_until_complete(self._main())
        self.loop.close()

    async def _main(self) -> None:
        self._stopping = asyncio.Event()
        conns = []
        for _ in range(self.n):
            ws = await websockets.connect(f"ws://127.0.0.1:{self.port}", subprotocols=[SUBPROTOCOL], max_size=None,
                                          compression=None, open_timeout=30)
            await ws.send(camera_message())
            conns.append(ws)
        self._ready.set()
        tasks = [asyncio.create_task(self._read(ws, w)) for ws, w in zip(conns, self.watchers)]
        await self._stopping.wait()
        for ws in conns:
            await ws.close()
        for t in tasks:
            t.cancel()
        await asyncio.gather(*tasks, return_exceptions=True)

    async def _read(self, ws, w: ViserWatcher) -> None:
        try:
            async for raw in ws:
                if isinstance(raw, bytes):
                    now = time.time()
                    for m in decode(raw):
                        w.on(m, now)
        except websockets.ConnectionClosed as e:
            if not (self._stopping and self._stopping.is_set()):
                w.error = repr(e)


# -- the storm ----------------------------------------------------------------------------------
def guide_xy(plan: dict) -> np.ndarray:
    return np.array([[s["target"]["x"], s["target"]["y"]] for s in plan["samples"]], dtype=np.float32)


def path_matches(points: np.ndarray | None, plan: dict) -> bool:
    if points is None:
        return False
    xy = guide_xy(plan)
    if len(xy) < 2 or len(points) != 2 * (len(xy) - 1):
        return False
    starts = points[0::2, :2]
    return bool(np.allclose(starts, xy[:-1], atol=1e-3) and np.allclose(points[-1, :2], xy[-1], atol=1e-3))


def open_paper_fig4(browser, server: LiveServer):
    page = browser.new_page(viewport={"width": 1280, "height": 720})
    errors: list[str] = []
    page.on("pageerror", lambda e: errors.append(f"pageerror: {e}"))
    page.goto(server.base + "/")
    page.wait_for_function("window.__camtrack && window.__camtrack.plan && !window.__camtrack.pending", timeout=T)
    page.select_option("#scene", "paper-fig4")
    page.wait_for_function("window.__camtrack.sceneId === 'paper-fig4' && window.__camtrack.plan "
                           "&& window.__camtrack.plan.samples.length === 515 && !window.__camtrack.pending "
                           "&& window.__camtrack.marks.viewerShown[window.__camtrack.planId] !== undefined",
                           timeout=T)
    return page, errors


def run_storm(page, server: LiveServer, crowd: ViserCrowd, schedule, *, settle_s: float = 30.0) -> dict:
    """Fire ``schedule`` on the page; wait until page, viewer and crowd show the last setting."""
    requests = {"plans": 0, "show": 0}

    def on_request(r) -> None:
        if r.method == "POST" and r.url.endswith("/api/plans"):
            requests["plans"] += 1
        elif r.method == "POST" and r.url.endswith("/api/viewer/show"):
            requests["show"] += 1

    page.on("request", on_request)
    last = {key: value for _, key, value in schedule}
    seen_before = [len(w.plans_seen) for w in crowd.watchers]
    with HealthPoller(server.base, 0.05) as health:
        t_storm = time.time()
        res = page.evaluate(STORM_JS, [list(s) for s in schedule])
        last_at = res["lastAt"] / 1000.0

        def page_final():
            st = page.evaluate("({pending: window.__camtrack.pending, id: window.__camtrack.planId,"
                               " w: window.__camtrack.plan && window.__camtrack.plan.weights})")
            if st["pending"] or not st["id"] or not st["w"]:
                return None
            return st if all(math.isclose(st["w"][k], v) for k, v in last.items()) else None

        final = wait_for(page_final, settle_s, 0.05, "the page to show the plan of the last setting")
        plan_id = final["id"]
        page.wait_for_function(f"window.__camtrack.marks.viewerShown['{plan_id}'] !== undefined", timeout=settle_s * 1000)
        wait_for(lambda: httpx.get(f"{server.base}/api/viewer", timeout=10).json()["state"]["plan_id"] == plan_id,
                 settle_s, 0.05, "the viewer state to name the last plan")
        wait_for(lambda: all(w.plan_id == plan_id for w in crowd.watchers), settle_s, 0.05,
                 "every viser client to show the last plan")
        t_done = time.time()
        time.sleep(0.3)  # a little quiet after convergence: nothing stale may follow
    page.remove_listener("request", on_request)

    marks = page.evaluate(f"""(() => {{ const m = window.__camtrack.marks;
        const d = m.drawn.filter((x) => x.id === '{plan_id}').slice(-1)[0];
        return {{ drawnAt: performance.timeOrigin + d.at,
                  viewerAt: performance.timeOrigin + m.viewerShown['{plan_id}'],
                  status: document.getElementById('status').textContent }}; }})()""")
    plan = httpx.get(f"{server.base}/api/plans/{plan_id}", timeout=30).json()
    return {
        "plan_id": plan_id, "plan": plan, "last": last, "storm_ms": res["tookMs"], "status": marks["status"],
        "requests": dict(requests), "health": health.summary(), "health_failures": list(health.failures),
        "latencies_ms": [x * 1000 for x in health.latencies],
        "page_converge_ms": (marks["drawnAt"] / 1000 - last_at) * 1000,
        "viewer_state_converge_ms": (marks["viewerAt"] / 1000 - last_at) * 1000,
        "viser_converge_ms": [(w.plan_at - last_at) * 1000 for w in crowd.watchers],
        "viser_plans_seen": [len(w.plans_seen) - b for w, b in zip(crowd.watchers, seen_before)],
        "viser_paths_match": [path_matches(w.guide_path, plan) for w in crowd.watchers],
        "viser_errors": [w.error for w in crowd.watchers if w.error],
        "stale_after": [w.plan_id for w in crowd.watchers if w.plan_id != plan_id],
        "wall_s": t_done - t_storm,
    }


# -- the test ---------------------------------------------------------------------------------
@pytest.fixture(scope="module")
def server(tmp_path_factory: pytest.TempPathFactory):
    srv = start_server(tmp_path_factory.mktemp("storm") / "data")
    yield srv
    srv.stop()


def stored_rows(server: LiveServer) -> tuple[int, int]:
    """(kept plans, drafts) in the server's database, expired drafts not yet purged included."""
    con = sqlite3.connect(server.log_path.parent / "camtrack.db")
    try:
        kept, drafts = con.execute("SELECT COALESCE(SUM(expires_at IS NULL), 0), "
                                   "COALESCE(SUM(expires_at IS NOT NULL), 0) FROM plans").fetchone()
    finally:
        con.close()
    return int(kept), int(drafts)


def test_replan_storm_one_page_ten_viewers(browser, server: LiveServer) -> None:
    page, errors = open_paper_fig4(browser, server)
    with ViserCrowd(server.viewer_port, 10) as crowd:
        wait_for(lambda: all(w.plan_id for w in crowd.watchers), 60, what="the viser clients to get the plan")
        rows_before = stored_rows(server)
        r = run_storm(page, server, crowd, storm_schedule("bursts"))
        rows_after = stored_rows(server)

    h = r["health"]
    print(f"\nreplan storm: 100 slider inputs in {r['storm_ms']:.0f} ms -> {r['requests']['plans']} plan requests, "
          f"{r['requests']['show']} viewer shows; /api/health ({h['n']} polls every 50 ms) "
          f"p50 {h['p50_ms']:.1f} ms, p99 {h['p99_ms']:.1f} ms, max {h['max_ms']:.1f} ms")
    print(f"last change -> last plan drawn on the page {r['page_converge_ms']:.0f} ms, shown in the viewer "
          f"(page's state event) {r['viewer_state_converge_ms']:.0f} ms, named in all 10 viser clients "
          f"{max(r['viser_converge_ms']):.0f} ms (plans each viser client saw: {sorted(set(r['viser_plans_seen']))})")

    # responsive throughout
    assert not r["health_failures"], r["health_failures"][:5]
    assert h["p99_ms"] < 100, h
    assert h["max_ms"] < 1000, h
    # the page: the plan of the last setting, stored with exactly those weights
    w = r["plan"]["weights"]
    for k, v in r["last"].items():
        assert math.isclose(w[k], v), (k, w[k], v)
    assert r["plan"]["status"] == "ok" and "ok" in r["status"] and "cost" in r["status"]
    # the viewer and every viser client: that plan, its trajectory included
    assert httpx.get(f"{server.base}/api/viewer", timeout=10).json()["state"]["plan_id"] == r["plan_id"]
    assert not r["viser_errors"], r["viser_errors"]
    assert not r["stale_after"], r["stale_after"]
    assert all(r["viser_paths_match"]), r["viser_paths_match"]
    # coalesced: no backlog of shows, and everything settled within seconds
    assert r["requests"]["plans"] <= 40, r["requests"]
    assert r["requests"]["show"] <= r["requests"]["plans"]
    assert max(r["viser_plans_seen"]) <= r["requests"]["plans"]
    assert r["page_converge_ms"] < 10_000 and max(r["viser_converge_ms"]) < 10_000
    # the database stays bounded: the storm's plans are drafts (they expire after draft_ttl_s and
    # are purged); at most the settled plan is kept
    kept = rows_after[0] - rows_before[0]
    drafts = rows_after[1] - rows_before[1]
    assert kept <= 1, (rows_before, rows_after)
    assert 1 <= drafts <= r["requests"]["plans"], (rows_before, rows_after, r["requests"])
    assert not errors, errors
    page.close()
