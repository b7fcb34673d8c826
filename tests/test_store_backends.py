"""The storage, on both backends: every test here runs on SQLite and on PostgreSQL
(``database_url`` fixture; PostgreSQL from scripts/ensure_postgres.sh, failing if absent)."""

from __future__ import annotations

import threading
from datetime import timedelta

import orjson
import pytest
from fastapi.testclient import TestClient

from app.config import Settings
from app.main import create_app
from app.store import PlanRow, SceneRow, Store, utcnow


def _plan_row(pid: str, scene_id: str | None = "paper-fig4", cost: float = 1.0, when=None, parent=None) -> PlanRow:
    doc = {"schema": "camtrack.plan/1", "id_hint": pid, "samples": [{"t": i * 0.5} for i in range(50)]}
    return PlanRow(id=pid, scene_id=scene_id, created_at=when or utcnow(), status="ok", planner="bfp", cost=cost,
                   planning_ms=12.5, n_samples=50, parent_id=parent, doc=orjson.dumps(doc).decode(), scene_doc=None)


def test_store_plans_round_trip_list_and_delete(database_url):
    store = Store.open(database_url)
    try:
        t0 = utcnow()
        for k in range(5):
            store.add_plan(_plan_row(f"plan-{k:07d}", scene_id="a" if k % 2 else "b", cost=k,
                                     when=t0 + timedelta(seconds=k)))
        got = store.get_plan("plan-0000003")
        assert got is not None and got.cost == 3.0 and orjson.loads(got.doc)["id_hint"] == "plan-0000003"
        rows, total = store.list_plans(scene_id=None, limit=10, offset=0)
        assert total == 5 and [r.id for r in rows] == [f"plan-{k:07d}" for k in (4, 3, 2, 1, 0)]
        rows, total = store.list_plans(scene_id="a", limit=1, offset=1)
        assert total == 2 and [r.id for r in rows] == ["plan-0000001"]
        assert store.delete_plan("plan-0000003") and not store.delete_plan("plan-0000003")
        assert store.get_plan("plan-0000003") is None
    finally:
        store.close()


def test_store_duplicate_plan_id_is_rejected_whole(database_url):
    store = Store.open(database_url)
    try:
        store.add_plan(_plan_row("dup-00000001", cost=1))
        with pytest.raises(Exception):  # noqa: B017 - IntegrityError on either backend
            store.add_plan(_plan_row("dup-00000001", cost=2))
        assert store.get_plan("dup-00000001").cost == 1.0
        assert store.list_plans(scene_id=None, limit=10, offset=0)[1] == 1
    finally:
        store.close()


def test_store_scenes(database_url):
    store = Store.open(database_url)
    try:
        row = SceneRow(id="s-abc123", name="S", created_at=utcnow(), source_format="camtrack.scene/1",
                       sha256="0" * 64, obstacle_count=0, has_tour=False, bounds="[0,0,1,1]", doc='{"bounds":[0,0,1,1]}')
        store.add_scene(row)
        assert store.get_scene("s-abc123").name == "S" and [r.id for r in store.list_scenes()] == ["s-abc123"]
        assert store.delete_scene("s-abc123") and store.get_scene("s-abc123") is None
    finally:
        store.close()


def test_store_concurrent_writers_lose_nothing(database_url):
    store = Store.open(database_url)
    errors: list[BaseException] = []

    def writer(w: int) -> None:
        try:
            for k in range(25):
                store.add_plan(_plan_row(f"w{w}-{k:09d}", cost=w * 100 + k))
        except BaseException as e:  # noqa: BLE001
            errors.append(e)

    try:
        threads = [threading.Thread(target=writer, args=(w,)) for w in range(4)]
        for t in threads:
            t.start()
        for t in threads:
            t.join(60)
        assert not errors and store.list_plans(scene_id=None, limit=1000, offset=0)[1] == 100
    finally:
        store.close()


def test_two_stores_on_one_database_see_each_others_writes(database_url):
    a, b = Store.open(database_url), Store.open(database_url)  # create_all twice is harmless
    try:
        a.add_plan(_plan_row("from-a-00001"))
        b.add_plan(_plan_row("from-b-00001"))
        assert b.get_plan("from-a-00001") is not None and a.get_plan("from-b-00001") is not None
    finally:
        a.close()
        b.close()


# -- the API over each backend (a subset of test_api_plans) -----------------------------
@pytest.fixture
def backend_client(database_url, tmp_path):
    settings = Settings(data_dir=tmp_path / "data", database_url=database_url, viewer_enabled=False)
    with TestClient(create_app(settings)) as c:
        yield c


def test_api_plan_get_list_replan_delete(backend_client):
    c = backend_client
    r = c.post("/api/plans", json={"scene_id": "paper-fig4"})
    assert r.status_code == 201, r.text
    plan = r.json()
    assert c.get(f"/api/plans/{plan['id']}").json() == plan
    r2 = c.post(f"/api/plans/{plan['id']}/replan", json={"from_t": 20.0, "weights": {"movement": 50}})
    assert r2.status_code == 201, r2.text
    new = r2.json()
    assert new["replanned_from"] == {"plan_id": plan["id"], "from_t": 20.0}
    page = c.get("/api/plans").json()
    assert page["total"] == 2 and [p["id"] for p in page["items"]] == [new["id"], plan["id"]]
    assert page["items"][0]["parent_id"] == plan["id"]
    assert c.delete(f"/api/plans/{plan['id']}").status_code == 204
    assert c.get(f"/api/plans/{plan['id']}").status_code == 404
    assert c.get(f"/api/plans/{new['id']}").status_code == 200


def test_api_scene_upload_then_plan_on_it(backend_client):
    c = backend_client
    doc = {"schema": "camtrack.scene/1", "name": "Hall", "bounds": [0, 0, 128, 128], "obstacles": [],
           "tour": {"waypoints": [[20, 64], [100, 64]]}}
    r = c.post("/api/scenes", json=doc)
    assert r.status_code == 201, r.text
    sid = r.json()["id"]
    assert c.get(f"/api/scenes/{sid}").json()["name"] == "Hall"
    r = c.post("/api/plans", json={"scene_id": sid})
    assert r.status_code == 201, r.text
    assert c.get("/api/plans", params={"scene_id": sid}).json()["total"] == 1
