"""``/api/scenes``: list, get, upload in every format, delete, errors and persistence."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

DATA = Path(__file__).parent / "data"


def box(oid, x0, y0, x1, y1, blocks="both"):
    return {"id": oid, "polygon": [[x0, y0], [x1, y0], [x1, y1], [x0, y1]], "blocks": blocks}


SCENE = {
    "schema": "camtrack.scene/1", "name": "Test hall", "units": "m", "bounds": [0, 0, 100, 80],
    "obstacles": [box("pillar", 40, 30, 50, 40), box("glass", 70, 10, 72, 30, "motion")],
    "tour": {"waypoints": [[10, 10], [90, 60]]},
}


def test_list_has_the_bundled_scenes(client):
    items = client.get("/api/scenes").json()["items"]
    fig4 = next(s for s in items if s["id"] == "paper-fig4")
    assert fig4["bundled"] is True and fig4["has_tour"] is True
    assert fig4["bounds"] == [0, 0, 128, 128] and fig4["obstacle_count"] == 70


def test_get_bundled_scene_document(client):
    r = client.get("/api/scenes/paper-fig4")
    assert r.status_code == 200
    doc = r.json()
    assert doc["schema"] == "camtrack.scene/1" and len(doc["obstacles"]) == 70 and "tour" in doc


@pytest.mark.parametrize("sid", ["nope", "no-such-scene-123"])
def test_unknown_scene_is_404(client, sid):
    assert client.get(f"/api/scenes/{sid}").status_code == 404
    assert client.delete(f"/api/scenes/{sid}").status_code == 404


@pytest.mark.parametrize("sid", ["..", "..%2F..%2Fetc", "a b", ".hidden"])
def test_bad_scene_ids_are_rejected(client, sid):
    assert client.get(f"/api/scenes/{sid}").status_code in (404, 422)


def test_create_get_list_delete(client):
    r = client.post("/api/scenes", json=SCENE)
    assert r.status_code == 201, r.text
    out = r.json()
    sid = out["id"]
    assert sid.startswith("test-hall-") and len(sid) == len("test-hall-") + 6
    assert r.headers["location"] == f"/api/scenes/{sid}"
    assert out["obstacle_count"] == 2 and out["has_tour"] and not out["bundled"]
    assert out["source_format"] == "camtrack.scene/1" and out["created_at"].endswith("Z")
    doc = client.get(f"/api/scenes/{sid}").json()
    assert doc["name"] == "Test hall" and doc["bounds"] == [0, 0, 100, 80]
    assert [o["id"] for o in doc["obstacles"]] == ["pillar", "glass"] and doc["obstacles"][1]["blocks"] == "motion"
    assert sid in [s["id"] for s in client.get("/api/scenes").json()["items"]]
    assert client.delete(f"/api/scenes/{sid}").status_code == 204
    assert client.get(f"/api/scenes/{sid}").status_code == 404
    assert sid not in [s["id"] for s in client.get("/api/scenes").json()["items"]]


def test_bundled_scene_cannot_be_deleted(client):
    assert client.delete("/api/scenes/paper-fig4").status_code == 403
    assert client.get("/api/scenes/paper-fig4").status_code == 200


def test_uploaded_scene_can_be_planned(client):
    sid = client.post("/api/scenes", json=SCENE).json()["id"]
    r = client.post("/api/plans", json={"scene_id": sid, "params": {"grid": [50, 40]}})
    assert r.status_code == 201, r.text
    assert r.json()["scene_id"] == sid and r.json()["status"] in ("ok", "infeasible")


def test_geojson_body(client):
    gj = {"type": "FeatureCollection", "name": "Yard", "coordinates": "planar", "bbox": [0, 0, 50, 50],
          "features": [{"type": "Feature", "properties": {"id": "shed", "blocks": "view", "height": 2.5},
                        "geometry": {"type": "Polygon",
                                     "coordinates": [[[10, 10], [20, 10], [20, 20], [10, 20], [10, 10]]]}}]}
    r = client.post("/api/scenes", json=gj)
    assert r.status_code == 201, r.text
    assert r.json()["source_format"] == "geojson"
    doc = client.get(f"/api/scenes/{r.json()['id']}").json()
    assert doc["bounds"] == [0, 0, 50, 50]
    assert doc["obstacles"][0]["blocks"] == "view" and doc["obstacles"][0]["height"] == 2.5


def test_multipart_ros_yaml_with_image(client):
    d = DATA / "ros_maps" / "lse_arena"
    files = [("file", ("lse_arena.yaml", (d / "lse_arena.yaml").read_bytes(), "application/x-yaml")),
             ("image", ("lse_arena.pgm", (d / "lse_arena.pgm").read_bytes(), "image/x-portable-graymap"))]
    r = client.post("/api/scenes", files=files, data={"name": "LSE arena"})
    assert r.status_code == 201, r.text
    out = r.json()
    assert out["source_format"] == "ros" and out["name"] == "LSE arena" and out["obstacle_count"] > 0


def test_multipart_ros_yaml_without_its_image_is_422(client):
    d = DATA / "ros_maps" / "lse_arena"
    r = client.post("/api/scenes", files={"file": ("lse_arena.yaml", (d / "lse_arena.yaml").read_bytes())})
    assert r.status_code == 422
    err = r.json()["detail"][0]
    assert err["loc"] == ["body", "file"] and "lse_arena.pgm" in err["msg"]


@pytest.mark.parametrize("path,fmt", [("movingai/maps/room-32-32-4.map", "movingai"),
                                      ("houseexpo/house_expo_room_0000.json", "houseexpo"),
                                      ("wrld_westport_house/westport-house-floor-gf.geojson", "geojson")])
def test_multipart_other_formats(client, path, fmt):
    p = DATA / path
    r = client.post("/api/scenes", files={"file": (p.name, p.read_bytes())})
    assert r.status_code == 201, r.text
    assert r.json()["source_format"] == fmt and r.json()["obstacle_count"] > 0
    assert client.get(f"/api/scenes/{r.json()['id']}").status_code == 200


def test_invalid_scene_names_the_field(client):
    bad = {**SCENE, "obstacles": [box("a", 10, 10, 20, 20), box("b", 90, 70, 120, 75)]}
    r = client.post("/api/scenes", json=bad)
    assert r.status_code == 422
    err = r.json()["detail"][0]
    assert err["loc"] == ["body", "obstacles", 1, "polygon", 1] and "outside the bounds" in err["msg"]


def test_missing_bounds_and_invalid_json_and_unknown_format(client):
    r = client.post("/api/scenes", json={"name": "x", "obstacles": [], "schema": "camtrack.scene/1"})
    assert r.status_code == 422 and r.json()["detail"][0]["loc"] == ["body", "bounds"]
    r = client.post("/api/scenes", content=b"{not json", headers={"Content-Type": "application/json"})
    assert r.status_code == 422 and r.json()["detail"][0]["type"] == "json_invalid"
    r = client.post("/api/scenes", json={"hello": 1})
    assert r.status_code == 422 and r.json()["detail"][0]["loc"] == ["body"]
    r = client.post("/api/scenes", content=b"bounds: 1", headers={"Content-Type": "text/plain"})
    assert r.status_code == 415


def test_oversized_scene_upload_is_413(make_client):
    c = make_client(max_body_bytes=2000)
    big = {**SCENE, "description": "x" * 5000}
    assert c.post("/api/scenes", json=big).status_code == 413
    files = {"file": ("room.map", (DATA / "movingai/maps/arena.map").read_bytes())}  # 2485 bytes
    assert c.post("/api/scenes", files=files).status_code == 413


def test_uploaded_scenes_persist_across_instances(make_client):
    first = make_client()
    sid = first.post("/api/scenes", json=SCENE).json()["id"]
    second = make_client()
    assert second.get(f"/api/scenes/{sid}").json()["name"] == "Test hall"
    assert sid in [s["id"] for s in second.get("/api/scenes").json()["items"]]


def test_scene_document_round_trips(client):
    doc = client.get("/api/scenes/paper-fig3").json()
    doc["name"] = "Copy of figure 3"
    sid = client.post("/api/scenes", content=json.dumps(doc), headers={"Content-Type": "application/json"}).json()["id"]
    again = client.get(f"/api/scenes/{sid}").json()
    assert again["obstacles"] == doc["obstacles"] and again["tour"] == doc["tour"]


@pytest.mark.parametrize("radius", [64.0, 100.0, 1e6, 5.5e161])
def test_a_guide_too_big_for_the_bounds_stands_nowhere(client, radius):
    """A radius no guide fits with (found by the stateful fuzzing: 5.5e161 made GEOS fail, 500):
    up to the scene's size the whole map is forbidden and a snapped point has nowhere to go;
    beyond it both doors answer 422 naming the radius."""
    r = client.post("/api/scenes/paper-fig4/snap", json={"points": [[64, 64]], "guide_radius": radius})
    area = client.get("/api/scenes/paper-fig4/standable", params={"guide_radius": radius})
    if radius <= 128:
        assert r.status_code == 200 and r.json()["points"] == [None]
        rings = area.json()["forbidden"]
        assert len(rings) == 1 and sorted(map(tuple, rings[0][0])) == [(0, 0), (0, 128), (128, 0), (128, 128)]
    else:
        assert r.status_code == 422 and "guide_radius" in r.text
        assert area.status_code == 422 and "guide_radius" in area.text


def test_a_snapped_waypoint_is_one_the_planner_accepts(client):
    """The page snaps a waypoint dropped too near an obstacle to the nearest standable spot;
    that spot must pass the planner's own check (the TurtleBot3 map's pillars, seen as a
    user: a snapped waypoint 0.299 from a pillar was refused for a guide radius of 0.3, the
    grown pillars' arcs being chords inside the true distance)."""
    from camtrack.scene import Scene
    from camtrack.scene.waypoints import check_waypoints

    doc = {"name": "Pillars", "bounds": [0, 0, 10, 10], "units": "m",
           "obstacles": [{"id": "pillar", "polygon": [[4, 4], [5, 4], [5, 5], [4, 5]]},
                         {"id": "post", "polygon": [[7, 2], [7.3, 2.1], [7.2, 2.4]]}]}
    sid = client.post("/api/scenes", json=doc).json()["id"]
    scene = Scene.from_dict(doc)
    ang = np.linspace(0, 2 * np.pi, 97)
    near = np.concatenate([np.column_stack([5 + 0.1 * np.cos(ang), 5 + 0.1 * np.sin(ang)]),
                           np.column_stack([7.2 + 0.15 * np.cos(ang), 2.2 + 0.15 * np.sin(ang)])])
    for radius in (0.3, 1.0):
        r = client.post(f"/api/scenes/{sid}/snap", json={"points": near.tolist(), "guide_radius": radius})
        assert r.status_code == 200
        got = np.array(r.json()["points"], dtype=float)
        assert np.all(np.hypot(*(got - near).T) > 0)  # every one was moved
        check_waypoints(scene, got, radius=radius)  # and every one is accepted
