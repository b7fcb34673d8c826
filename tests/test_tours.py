"""``/api/tours``: saved tours (create, list, get, replace, delete), their checks, the API
key on writes, the ``tour_saved`` / ``tour_deleted`` events, and storage on SQLite and
PostgreSQL through the shared store."""

from __future__ import annotations

import pytest

from app.store import Store
from app.tours import NAME_MAX, TourStore, clean_name

TOUR = {"name": "Morning tour", "scene_id": "museum", "waypoints": [[5, 20], [30, 22], [55, 20]],
        "weights": {"direction": 50}, "params": {"l_min": 1.0, "l0": 3.0, "l_max": 6.0}, "planner": "bfp"}


def test_crud(client) -> None:
    events: list[dict] = []
    stop = client.app.state.events.listen(events.append)
    try:
        r = client.post("/api/tours", json=TOUR, headers={"X-Camtrack-Session": "tab-1"})
        assert r.status_code == 201, r.text
        tour = r.json()
        assert len(tour["id"]) == 12 and r.headers["location"] == f"/api/tours/{tour['id']}"
        assert tour["waypoints"] == TOUR["waypoints"] and tour["weights"] == {"direction": 50.0}
        assert tour["params"] == TOUR["params"] and tour["planner"] == "bfp"
        assert client.get(f"/api/tours/{tour['id']}").json() == tour
        listed = client.get("/api/tours").json()
        assert listed["total"] == 1 and listed["items"][0]["id"] == tour["id"]
        assert client.get("/api/tours", params={"scene_id": "factory"}).json()["total"] == 0
        req = client.get(f"/api/tours/{tour['id']}/request").json()
        assert req == {"scene_id": "museum", "waypoints": TOUR["waypoints"], "weights": {"direction": 50.0},
                       "params": TOUR["params"], "planner": "bfp"}
        plan = client.post("/api/plans", json=req)  # a tour is a plan request
        assert plan.status_code == 201 and plan.json()["weights"]["direction"] == 50
        r = client.put(f"/api/tours/{tour['id']}", json={**TOUR, "name": "Evening tour", "planner": "optimal"})
        assert r.status_code == 200 and r.json()["name"] == "Evening tour" and r.json()["planner"] == "optimal"
        assert r.json()["created_at"] == tour["created_at"] and r.json()["updated_at"] >= tour["updated_at"]
        assert client.delete(f"/api/tours/{tour['id']}").status_code == 204
        assert client.get(f"/api/tours/{tour['id']}").status_code == 404
        assert client.delete(f"/api/tours/{tour['id']}").status_code == 404
    finally:
        stop()
    kinds = [(e["type"], e.get("session")) for e in events if e["type"].startswith("tour_")]
    assert kinds == [("tour_saved", "tab-1"), ("tour_saved", None), ("tour_deleted", None)]


@pytest.mark.parametrize("body,loc", [
    ({**TOUR, "name": ""}, "name"),
    ({**TOUR, "name": "x" * (NAME_MAX + 1)}, "name"),
    ({**TOUR, "name": "evil\u202eoverride"}, "name"),
    ({**TOUR, "name": "line\nbreak"}, "name"),
    ({**TOUR, "scene_id": "no-such-scene"}, "scene_id"),
    ({**TOUR, "waypoints": [[1, "x"]]}, "waypoints"),
    ({**TOUR, "weights": {"direction": -1}}, "weights"),
    ({**TOUR, "params": {"l_min": 9, "l0": 2}}, "params"),
    ({**TOUR, "waypoints": [[5, 20], [-50, 20]]}, "waypoints"),
    ({**TOUR, "params": {"nonsense": 1}}, "params"),
    ({**TOUR, "planner": "magic"}, "planner"),
    ({**TOUR, "extra": 1}, "extra"),
])
def test_refused(client, body, loc) -> None:
    r = client.post("/api/tours", json=body)
    assert r.status_code == 422, r.text
    assert r.json()["detail"][0]["loc"][1] == loc, r.json()
    assert client.get("/api/tours").json()["total"] == 0


def test_names_are_kept_as_written() -> None:
    for name in ("<script>alert(1)</script>", "Führung · 東京", "[x](javascript:alert(1))"):
        assert clean_name(name) == name
    assert clean_name("  padded  ") == "padded"


def test_api_key_guards_writes(make_client) -> None:
    c = make_client(api_key="k3y", viewer_enabled=False)
    assert c.post("/api/tours", json=TOUR).status_code == 401
    r = c.post("/api/tours", json=TOUR, headers={"X-API-Key": "k3y"})
    assert r.status_code == 201
    tid = r.json()["id"]
    assert c.get(f"/api/tours/{tid}").status_code == 200 and c.get("/api/tours").status_code == 200
    assert c.put(f"/api/tours/{tid}", json=TOUR).status_code == 401
    assert c.delete(f"/api/tours/{tid}").status_code == 401
    assert c.delete(f"/api/tours/{tid}", headers={"X-API-Key": "k3y"}).status_code == 204


def test_store_on_both_backends(database_url: str) -> None:
    store = Store.open(database_url)
    try:
        tours = TourStore(store)
        a = tours.add(name="A", scene_id="museum", fields={"waypoints": [[1, 2], [3, 4]], "weights": {},
                                                           "params": {}, "planner": "bfp"})
        b = tours.add(name="B", scene_id="factory", fields={"waypoints": [], "weights": {}, "params": {},
                                                            "planner": "optimal"})
        items, total = tours.page()
        assert total == 2 and {t.id for t in items} == {a.id, b.id}
        assert tours.get(a.id).waypoints == [[1, 2], [3, 4]]
        assert tours.update(b.id, name="B2", scene_id="factory", fields={"planner": "bfp"}).name == "B2"
        assert tours.update("x" * 12, name="n", scene_id="s", fields={}) is None
        assert tours.delete(a.id) and not tours.delete(a.id)
        assert TourStore(store).page()[1] == 1  # a second store on the same database sees the same table
    finally:
        store.close()
