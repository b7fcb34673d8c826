"""Several instances: two ``python -m app`` processes on different ports share one
PostgreSQL database; each serves the plans and scenes the other created."""

from __future__ import annotations

import concurrent.futures as cf

import httpx

from _servers import Server


def test_two_instances_share_one_postgres_database(fresh_postgres_url, tmp_path):
    a = Server(tmp_path / "a", database_url=fresh_postgres_url)
    b = Server(tmp_path / "b", database_url=fresh_postgres_url)
    # start both at once on the empty database: table creation must not race
    with cf.ThreadPoolExecutor(2) as ex:
        list(ex.map(lambda s: s.start(), (a, b)))
    try:
        assert a.port != b.port
        with httpx.Client(base_url=a.base, timeout=60) as ca, httpx.Client(base_url=b.base, timeout=60) as cb:
            made = {}
            for name, c in (("a", ca), ("b", cb)):
                for sid in ("paper-fig4", "factory"):
                    r = c.post("/api/plans", json={"scene_id": sid})
                    assert r.status_code == 201, r.text
                    made[r.json()["id"]] = (name, r.json())
            for pid, (origin, plan) in made.items():
                other = cb if origin == "a" else ca
                got = other.get(f"/api/plans/{pid}")
                assert got.status_code == 200 and got.json() == plan
            assert ca.get("/api/plans").json()["total"] == cb.get("/api/plans").json()["total"] == 4
            # a scene uploaded to b is plannable and replannable through a
            doc = {"name": "Shared", "bounds": [0, 0, 128, 128], "obstacles": [],
                   "tour": {"waypoints": [[20, 64], [100, 64]]}}
            r = cb.post("/api/scenes", json=doc)
            assert r.status_code == 201, r.text
            sid = r.json()["id"]
            r = ca.post("/api/plans", json={"scene_id": sid})
            assert r.status_code == 201, r.text
            r2 = cb.post(f"/api/plans/{r.json()['id']}/replan", json={"from_t": 10.0})
            assert r2.status_code == 201, r2.text
            assert ca.get(f"/api/plans/{r2.json()['id']}").json() == r2.json()
            # a delete on one instance is seen by the other
            pid = next(iter(made))
            assert ca.delete(f"/api/plans/{pid}").status_code == 204
            assert cb.get(f"/api/plans/{pid}").status_code == 404
    finally:
        a.kill()
        b.kill()
