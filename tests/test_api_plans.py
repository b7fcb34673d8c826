"""``/api/plans``: plan, get, list, delete, replan; errors, limits, deadline, the queue.

(Downloads, ``/api/plans/{id}/export``, are app/routes/exports.py's, tested with it.)
"""

from __future__ import annotations

import asyncio
import threading
import time

import orjson
import pytest

from camtrack.bundled import bundled_scene
from camtrack.plan import Plan
from camtrack.validate import validate_plan

FIG4 = {"scene_id": "paper-fig4"}
INFEASIBLE = {"scene": {"name": "Narrow", "bounds": [0, 0, 40, 40],
                        "obstacles": [{"id": "w", "polygon": [[18, 0], [22, 0], [22, 26], [18, 26]]}]},
              "waypoints": [[5, 5], [35, 5]],
              # the paper's view distances (a metric scene's own defaults, 1 to 5 m, would plan ok)
              "params": {"grid": [40, 40], "l_min": 12, "l0": 20, "l_max": 60}}


@pytest.fixture
def fig4(client):
    r = client.post("/api/plans", json=FIG4)
    assert r.status_code == 201, r.text
    return r.json()


def test_create_returns_the_plan_with_its_id(client, fig4):
    assert fig4["schema"] == "camtrack.plan/1" and fig4["status"] == "ok"
    assert len(fig4["id"]) == 12 and fig4["scene_id"] == "paper-fig4" and fig4["created_at"].endswith("Z")
    assert len(fig4["samples"]) == 515 and fig4["failure"] is None
    assert validate_plan(bundled_scene("paper-fig4"), Plan.from_dict(fig4)).ok


def test_get_returns_the_same_document(client, fig4):
    r = client.get(f"/api/plans/{fig4['id']}")
    assert r.status_code == 200 and r.headers["content-type"] == "application/json"
    assert r.json() == fig4


def test_list_newest_first_filter_and_paging(client):
    ids = [client.post("/api/plans", json=FIG4).json()["id"] for _ in range(3)]
    other = client.post("/api/plans", json={"scene_id": "paper-fig3"}).json()["id"]
    page = client.get("/api/plans").json()
    assert [p["id"] for p in page["items"]] == [other, *reversed(ids)] and page["total"] == 4
    only4 = client.get("/api/plans", params={"scene_id": "paper-fig4"}).json()
    assert [p["id"] for p in only4["items"]] == list(reversed(ids)) and only4["total"] == 3
    page2 = client.get("/api/plans", params={"scene_id": "paper-fig4", "limit": 1, "offset": 1}).json()
    assert [p["id"] for p in page2["items"]] == [ids[1]]
    s = page["items"][1]
    assert s["status"] == "ok" and s["planner"] == "optimal" and s["n_samples"] == 515 and s["cost"] > 0
    assert s["planning_ms"] > 0 and s["parent_id"] is None and "samples" not in s
    assert client.get("/api/plans", params={"limit": 0}).status_code == 422


def test_delete(client, fig4):
    assert client.delete(f"/api/plans/{fig4['id']}").status_code == 204
    assert client.get(f"/api/plans/{fig4['id']}").status_code == 404
    assert client.delete(f"/api/plans/{fig4['id']}").status_code == 404


def test_a_deleted_plan_is_not_served_from_the_export_cache(client, fig4):
    url = f"/api/plans/{fig4['id']}/export"
    first = client.get(url, params={"format": "csv"})
    assert first.status_code == 200 and first.content.startswith(b"t [s],")
    assert client.get(url, params={"format": "csv"}).content == first.content  # cached
    assert client.delete(f"/api/plans/{fig4['id']}").status_code == 204
    for fmt in ("csv", "json"):
        assert client.get(url, params={"format": fmt}).status_code == 404


@pytest.mark.parametrize("path", ["/api/plans/AAAAAAAAAAAA", "/api/plans/AAAAAAAAAAAA/export",
                                  "/api/plans/short", "/api/plans/..%2F..%2Fsecret12"])
def test_unknown_or_bad_plan_ids(client, path):
    assert client.get(path).status_code in (404, 422)
    if "AAAA" in path and "export" not in path:
        assert client.get(path).status_code == 404
        assert client.post(f"{path}/replan", json={"from_t": 1.0}).status_code == 404


def test_infeasible_tour_is_a_plan(client):
    r = client.post("/api/plans", json=INFEASIBLE)
    assert r.status_code == 201, r.text
    plan = r.json()
    assert plan["status"] == "infeasible" and plan["scene_id"] is None
    f = plan["failure"]
    assert f["time_index"] == len(plan["samples"]) and sum(f["reasons"].values()) > 0 and f["message"]
    assert client.get(f"/api/plans/{plan['id']}").json()["status"] == "infeasible"


@pytest.mark.parametrize("body,loc", [
    ({"scene_id": "paper-fig4", "waypoints": [[1, 1], [500, 2]]}, ["body", "waypoints", 1]),
    ({"scene_id": "paper-fig4", "waypoints": [[1, 1], [2, "a"]]}, ["body", "waypoints", 1, 1]),
    ({"scene_id": "paper-fig4", "params": {"l_min": 70}}, ["body", "params", "l0"]),
    ({"scene_id": "paper-fig4", "params": {"l_min": "12"}}, ["body", "params", "l_min"]),
    ({"scene_id": "paper-fig4", "weights": {"distance": -1}}, ["body", "weights", "distance"]),
    ({"scene_id": "paper-fig4", "bogus": 1}, ["body", "bogus"]),
    ({"scene_id": "paper-fig4", "planner": "magic"}, ["body", "planner"]),
    ({"scene_id": "no-such-scene"}, ["body", "scene_id"]),
    ({}, ["body", "scene_id"]),
    ({"scene": {"bounds": [0, 0, 10, 10], "obstacles": [{"polygon": [[1, 1], [20, 1], [2, 2]]}]},
      "waypoints": [[0, 0], [5, 5]]}, ["body", "scene", "obstacles", 0, "polygon", 1]),
    ({"scene_id": "paper-fig4", "start": {"l": 500}}, ["body", "start", "l"]),
])
def test_invalid_request_is_422_naming_the_field(client, body, loc):
    r = client.post("/api/plans", json=body)
    assert r.status_code == 422, r.text
    err = r.json()["detail"][0]
    assert err["loc"] == loc and isinstance(err["msg"], str) and err["msg"]


def test_malformed_json_is_422(client):
    r = client.post("/api/plans", content=b'{"scene_id": ', headers={"Content-Type": "application/json"})
    assert r.status_code == 422 and r.json()["detail"][0]["type"] == "json_invalid"


def test_oversized_body_is_413_by_length_and_by_stream(make_client):
    c = make_client(max_body_bytes=1000)
    big = {"scene_id": "paper-fig4", "waypoints": [[1.0, 1.0]] * 200}
    assert c.post("/api/plans", json=big).status_code == 413

    def chunks():  # no Content-Length: chunked transfer
        for _ in range(10):
            yield b" " * 300

    r = c.post("/api/plans", content=chunks(), headers={"Content-Type": "application/json"})
    assert "content-length" not in r.request.headers  # only the byte count can catch it
    assert r.status_code == 413
    assert c.post("/api/plans", json=FIG4).status_code == 201  # small bodies still pass


def _assert_prefix_equal(old, new, from_t):
    k = 0
    for a, b in zip(old["samples"], new["samples"]):
        if a["t"] >= from_t:
            break
        assert a == b, f"sample {k} differs"
        k += 1
    assert k == int(round(from_t / old["params"]["dt"]))


def test_replan_keeps_the_prefix_and_validates(client, fig4):
    r = client.post(f"/api/plans/{fig4['id']}/replan",
                    json={"from_t": 42.0, "weights": {"direction": 80}, "params": {"l0": 25}})
    assert r.status_code == 201, r.text
    new = r.json()
    assert new["id"] != fig4["id"] and new["scene_id"] == "paper-fig4"
    assert new["replanned_from"] == {"plan_id": fig4["id"], "from_t": 42.0}
    assert new["weights"]["direction"] == 80 and new["weights"]["distance"] == 100  # merged
    assert new["params"]["l0"] == 25 and new["params"]["guide_heading_deg"] == fig4["params"]["guide_heading_deg"]
    _assert_prefix_equal(fig4, new, 42.0)
    assert new["samples"][100:] != fig4["samples"][100:]
    assert new["status"] == "ok"
    assert validate_plan(bundled_scene("paper-fig4"), Plan.from_dict(new)).ok
    listed = client.get("/api/plans").json()["items"]
    assert listed[0]["id"] == new["id"] and listed[0]["parent_id"] == fig4["id"]
    assert client.get(f"/api/plans/{new['id']}").json() == new


def test_replan_with_new_waypoints(client, fig4):
    wps = [[90.0, 100.0], [60.0, 110.0]]  # (towards [30, 80] an obstacle hides the guide at every instant)
    r = client.post(f"/api/plans/{fig4['id']}/replan", json={"from_t": 60.0, "waypoints": wps})
    assert r.status_code == 201, r.text
    new = r.json()
    _assert_prefix_equal(fig4, new, 60.0)
    assert new["status"] == "ok"
    report = validate_plan(bundled_scene("paper-fig4"), Plan.from_dict(new))
    assert report.ok, report.summary()
    last = new["samples"][-1]["target"]
    assert abs(last["x"] - 60) <= 1.0 + 1e-6 and abs(last["y"] - 110) <= 1.0 + 1e-6


def test_replan_of_an_inline_scene_plan(client):
    doc = {"scene": client.get("/api/scenes/paper-fig3").json()}
    old = client.post("/api/plans", json=doc).json()
    assert old["scene_id"] is None
    r = client.post(f"/api/plans/{old['id']}/replan", json={"from_t": 20.0})
    assert r.status_code == 201, r.text
    _assert_prefix_equal(old, r.json(), 20.0)


@pytest.mark.parametrize("body,loc", [
    ({}, ["body", "from_t"]),
    ({"from_t": 1e9}, ["body", "from_t"]),
    ({"from_t": 10.0, "params": {"dt": 0.25}}, ["body", "params", "dt"]),
    ({"from_t": 10.0, "params": {"l_max": 5}}, ["body", "params", "l0"]),
    ({"from_t": 10.0, "weights": {"movement": -2}}, ["body", "weights", "movement"]),
    ({"from_t": 10.0, "waypoints": [[1, 1], [999, 1]]}, ["body", "waypoints", 1]),
    ({"from_t": 10.0, "extra": True}, ["body", "extra"]),
])
def test_replan_errors_name_the_field(client, fig4, body, loc):
    r = client.post(f"/api/plans/{fig4['id']}/replan", json=body)
    assert r.status_code == 422, r.text
    assert r.json()["detail"][0]["loc"] == loc


def test_replan_after_the_scene_is_deleted_is_409(client):
    sid = client.post("/api/scenes", json=client.get("/api/scenes/paper-fig3").json()).json()["id"]
    plan = client.post("/api/plans", json={"scene_id": sid}).json()
    assert client.delete(f"/api/scenes/{sid}").status_code == 204
    assert client.post(f"/api/plans/{plan['id']}/replan", json={"from_t": 5.0}).status_code == 409


def _wait_idle(pool, timeout=5.0):
    end = time.monotonic() + timeout
    while pool.busy and time.monotonic() < end:
        time.sleep(0.01)
    return pool.busy == 0


def test_deadline_overrun_is_a_timeout_error(make_client):
    c = make_client(plan_deadline_s=0.001)
    t0 = time.perf_counter()
    r = c.post("/api/plans", json=FIG4)
    assert r.status_code == 504, r.text
    assert r.json()["detail"]["error"] == "timeout" and "deadline" in r.json()["detail"]["message"]
    assert time.perf_counter() - t0 < 2.0
    assert _wait_idle(c.app.state.pool, 1.0)  # no worker left running
    assert c.get("/api/plans").json()["total"] == 0  # a timed-out plan is not stored


def _blocking(pool):
    """Hold the pool's only worker until the returned event is set."""
    started, release = threading.Event(), threading.Event()

    def block(stop):
        started.set()
        release.wait(5)

    t = threading.Thread(target=lambda: asyncio.run(pool.run(block)))
    t.start()
    assert started.wait(5)
    return t, release


def test_full_queue_answers_503_with_retry_after_at_once(make_client):
    c = make_client(max_concurrent_plans=1, max_queue=0)
    pool = c.app.state.pool
    t, release = _blocking(pool)
    try:
        t0 = time.perf_counter()
        r = c.post("/api/plans", json=FIG4)
        assert r.status_code == 503 and r.headers["retry-after"] == "1"
        assert r.json()["detail"]["error"] == "busy" and time.perf_counter() - t0 < 0.5
        assert "wait already" in r.json()["detail"]["message"]
    finally:
        release.set()
        t.join()
    assert _wait_idle(pool)
    assert c.post("/api/plans", json=FIG4).status_code == 201
    assert 'camtrack_rejections_total{reason="queue_full"} 1.0' in c.get("/metrics").text


def test_a_plan_waits_for_a_worker_then_is_served(make_client):
    c = make_client(max_concurrent_plans=1, max_queue=4, queue_wait_s=10)
    pool = c.app.state.pool
    t, release = _blocking(pool)
    result = {}
    waiter = threading.Thread(target=lambda: result.setdefault("r", c.post("/api/plans", json=FIG4)))
    try:
        waiter.start()
        end = time.monotonic() + 5
        while pool.queued == 0 and time.monotonic() < end:
            time.sleep(0.005)
        assert pool.queued == 1 and c.get("/api/health").json()["planning_queued"] == 1
        assert "camtrack_queue_depth 1.0" in c.get("/metrics").text
    finally:
        release.set()
        t.join()
        waiter.join(30)
    assert result["r"].status_code == 201, result["r"].text
    assert pool.queued == 0 and _wait_idle(pool)


def test_a_wait_past_queue_wait_s_answers_503(make_client):
    c = make_client(max_concurrent_plans=1, max_queue=4, queue_wait_s=0.3)
    pool = c.app.state.pool
    t, release = _blocking(pool)
    try:
        t0 = time.perf_counter()
        r = c.post("/api/plans", json=FIG4)
        took = time.perf_counter() - t0
        assert r.status_code == 503 and "retry-after" in r.headers, r.text
        assert "within 0.3 s" in r.json()["detail"]["message"] and 0.25 < took < 3.0
        assert pool.queued == 0  # it left the queue
    finally:
        release.set()
        t.join()
    assert _wait_idle(pool)


def test_server_answers_while_planning(make_client):
    c = make_client()
    result = {}
    t = threading.Thread(target=lambda: result.setdefault("r", c.post("/api/plans", json=FIG4)))
    t.start()
    while c.app.state.pool.busy == 0 and t.is_alive():
        time.sleep(0.001)
    t0 = time.perf_counter()
    assert c.get("/api/health").status_code == 200
    assert time.perf_counter() - t0 < 0.1
    t.join()
    assert result["r"].status_code == 201


def test_concurrent_plans_on_one_scene(make_client):
    """Two workers planning the same scene at once (shared prepared geometry crashed GEOS)."""
    c = make_client(max_concurrent_plans=2)
    codes: list[int] = []

    def run():
        for _ in range(8):
            r = c.post("/api/plans", json=FIG4)
            codes.append(r.status_code)
            if r.status_code == 503:
                time.sleep(0.05)

    threads = [threading.Thread(target=run) for _ in range(2)]
    [t.start() for t in threads]
    [t.join() for t in threads]
    assert set(codes) <= {201, 503} and codes.count(201) >= 8
    assert c.get("/api/plans").json()["total"] == codes.count(201)


def test_plans_persist_across_instances(make_client):
    first = make_client()
    plan = first.post("/api/plans", json=FIG4).json()
    second = make_client()
    got = second.get(f"/api/plans/{plan['id']}")
    assert got.status_code == 200 and got.json() == plan
    assert second.get("/api/plans").json()["items"][0]["id"] == plan["id"]


def test_sqlite_is_in_wal_mode(client, data_dir):
    import sqlite3
    con = sqlite3.connect(data_dir / "camtrack.db")
    assert con.execute("PRAGMA journal_mode").fetchone()[0] == "wal"
    cols = {r[1] for r in con.execute("PRAGMA table_info(plans)")}
    assert {"id", "scene_id", "created_at", "status", "planner", "cost", "planning_ms", "doc"} <= cols
    indexed = {r[2] for name, in con.execute("SELECT name FROM sqlite_master WHERE type='index' AND tbl_name='plans'")
               for r in con.execute(f"PRAGMA index_info({name})")}
    assert {"id", "scene_id", "created_at", "status", "planner", "cost", "planning_ms"} <= indexed
    con.close()


def test_stored_document_is_json_text(client, fig4, data_dir):
    import sqlite3
    con = sqlite3.connect(data_dir / "camtrack.db")
    (doc,) = con.execute("SELECT doc FROM plans WHERE id = ?", (fig4["id"],)).fetchone()
    con.close()
    assert isinstance(doc, str) and orjson.loads(doc)["samples"] == fig4["samples"]
