"""Storage that does not grow with every slider tick: drafts expire and are purged, plans
have an optional retention, older databases get the new column, sessions reach the event."""

from __future__ import annotations

import sqlite3
import time

import orjson

from app.store import Store

FIG3 = {"scene_id": "paper-fig3"}
DRAFT = {"X-Camtrack-Draft": "1"}


def _until(cond, timeout: float = 10.0) -> bool:
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        if cond():
            return True
        time.sleep(0.02)
    return cond()


def test_drafts_expire_and_are_purged_and_can_be_kept(make_client):
    c = make_client(draft_ttl_s=0.6, purge_interval_s=0.1, viewer_enabled=False)
    store = c.app.state.store
    draft = c.post("/api/plans", json=FIG3, headers=DRAFT)
    kept = c.post("/api/plans", json=FIG3)  # the same request without the header: a plan that is kept
    assert draft.status_code == kept.status_code == 201
    d, k = draft.json()["id"], kept.json()["id"]
    assert c.get(f"/api/plans/{d}").status_code == 200 and c.get("/api/plans").json()["total"] == 2
    r = c.post(f"/api/plans/{d}/replan", json={"from_t": 10.0}, headers=DRAFT)  # a draft's replan, a draft too
    assert r.status_code == 201
    assert _until(lambda: store.count_plans() == 1, 10), store.count_plans()
    assert c.get(f"/api/plans/{d}").status_code == 404 and c.get(f"/api/plans/{r.json()['id']}").status_code == 404
    assert c.get(f"/api/plans/{k}").status_code == 200 and c.get("/api/plans").json()["total"] == 1
    metrics = c.get("/metrics").text
    assert 'camtrack_plans_purged_total{why="draft"} 2.0' in metrics
    assert 'camtrack_plans_total{draft="true",planner="optimal",status="ok"} 2.0' in metrics


def test_an_expired_draft_is_gone_before_the_purge(make_client):
    c = make_client(draft_ttl_s=0.2, purge_interval_s=3600, viewer_enabled=False)
    pid = c.post("/api/plans", json=FIG3, headers=DRAFT).json()["id"]
    time.sleep(0.4)
    assert c.get(f"/api/plans/{pid}").status_code == 404
    assert c.post(f"/api/plans/{pid}/replan", json={"from_t": 5.0}).status_code == 404
    assert c.get("/api/plans").json()["total"] == 0 and c.app.state.store.count_plans() == 1
    assert c.app.state.service.purge() == (1, 0) and c.app.state.store.count_plans() == 0


def test_retention_of_plans_is_off_by_default_and_configurable(make_client, tmp_path):
    c = make_client(purge_interval_s=0.1, viewer_enabled=False)
    pid = c.post("/api/plans", json=FIG3).json()["id"]
    time.sleep(0.4)
    assert c.get(f"/api/plans/{pid}").status_code == 200
    other = make_client(data_dir=tmp_path / "other", plan_retention_s=0.3, purge_interval_s=0.1,
                        viewer_enabled=False)
    old = other.post("/api/plans", json=FIG3).json()["id"]
    assert _until(lambda: other.get(f"/api/plans/{old}").status_code == 404, 10)
    assert 'camtrack_plans_purged_total{why="retention"} 1.0' in other.get("/metrics").text


def test_a_storm_of_drafts_leaves_the_database_bounded(make_client):
    c = make_client(draft_ttl_s=0.5, purge_interval_s=0.1, viewer_enabled=False)
    store = c.app.state.store
    most = 0
    t0 = time.monotonic()
    for k in range(60):
        r = c.post("/api/plans", json={**FIG3, "weights": {"distance": 100 + k}}, headers=DRAFT)
        assert r.status_code == 201
        most = max(most, store.count_plans())
    took = time.monotonic() - t0
    # at any moment only the drafts of the last ttl (plus one purge interval) are stored
    rate = 60 / took
    assert most <= rate * (0.5 + 0.1) * 2 + 5, (most, rate)
    assert _until(lambda: store.count_plans() == 0, 10), store.count_plans()


def test_plan_created_carries_the_session_and_the_draft_flag(make_client):
    c = make_client(viewer_enabled=False)
    events: list[dict] = []
    c.app.state.events.listen(events.append)
    c.post("/api/plans", json=FIG3, headers={"X-Camtrack-Session": "tab-42", **DRAFT})
    c.post("/api/plans", json=FIG3)
    created = [e for e in events if e["type"] == "plan_created"]
    assert [(e["session"], e["draft"], e["source"]) for e in created] == [("tab-42", True, "api"),
                                                                        (None, False, "api")]


def test_an_older_database_gets_the_new_column(tmp_path):
    path = tmp_path / "old.db"
    con = sqlite3.connect(path)  # the plans table as the first release made it, with a plan in it
    con.execute("CREATE TABLE plans (seq INTEGER PRIMARY KEY AUTOINCREMENT, id VARCHAR(32) UNIQUE, "
                "scene_id VARCHAR(120), created_at DATETIME, status VARCHAR(20), planner VARCHAR(20), cost FLOAT, "
                "planning_ms FLOAT, n_samples INTEGER, parent_id VARCHAR(32), doc TEXT, scene_doc TEXT)")
    con.execute("INSERT INTO plans (id, scene_id, created_at, status, planner, cost, planning_ms, n_samples, "
                "parent_id, doc, scene_doc) VALUES ('old-00000001', 'paper-fig3', '2026-01-01 00:00:00.000000', "
                "'ok', 'bfp', 1.0, 2.0, 3, NULL, ?, NULL)", (orjson.dumps({"schema": "camtrack.plan/1"}).decode(),))
    con.commit()
    con.close()
    store = Store.open(f"sqlite:///{path}")
    try:
        assert store.get_plan("old-00000001") is not None
        assert store.list_plans(scene_id=None, limit=10, offset=0)[1] == 1
    finally:
        store.close()
    con = sqlite3.connect(path)
    cols = {r[1] for r in con.execute("PRAGMA table_info(plans)")}
    idx = {r[1] for r in con.execute("PRAGMA index_list(plans)")}
    con.close()
    assert "expires_at" in cols and "ix_plans_expires_at" in idx
    Store.open(f"sqlite:///{path}").close()  # a second start changes nothing
