"""The plan service (``app/service.py``) behind its two doors: the REST routes and the 3D viewer.

Real objects only: the app on a temporary SQLite file, its planning pool and event bus,
and a real viser viewer (on a free port) whose "Replan from here" is ``Viewer.replan_now``.
Plans are stored under loose limits first, then replanned by a service with the default
``max_plan_steps`` and a small ``max_grid_cells``: both doors must apply the same limits,
because both call the same ``PlanService.replan``.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest
from fastapi.testclient import TestClient

from app.config import Settings
from app.errors import LimitError, PlanNotFound, SceneConflict, where_to_loc
from app.main import create_app

WEIGHTS = {"direction": 50.0}
APP = Path(__file__).resolve().parent.parent / "app"


@pytest.fixture
def stored(tmp_path: Path) -> tuple[Path, dict[str, str]]:
    """Plans made under loose limits: a 30 000-step cap and a 256 x 256 guide grid."""
    data = tmp_path / "data"
    loose = Settings(data_dir=data, viewer_enabled=False, max_plan_steps=50_000)
    with TestClient(create_app(loose)) as c:
        steps = c.post("/api/plans", json={"scene_id": "paper-fig3", "params": {"max_steps": 30_000}})
        grid = c.post("/api/plans", json={"scene_id": "paper-fig3", "params": {"grid": [256, 256]}})
        assert steps.status_code == grid.status_code == 201, (steps.text, grid.text)
        assert steps.json()["params"]["max_steps"] == 30_000
    return data, {"steps": steps.json()["id"], "grid": grid.json()["id"]}


@pytest.fixture
def strict(stored):
    """The same store served with max_grid_cells 128 x 128 (and the default 20 000 steps), viewer on."""
    data, ids = stored
    settings = Settings(data_dir=data, max_grid_cells=128 * 128, viewer_port=0)
    with TestClient(create_app(settings)) as c:
        events: list[dict] = []
        c.app.state.events.listen(events.append)
        yield c, ids, events


def test_viewer_replan_passes_the_same_limits_as_the_rest_replan(strict):
    c, ids, events = strict
    viewer = c.app.state.viewer
    assert viewer is not None and viewer.port

    # a grid past the limit: refused through both doors, naming the same field
    r = c.post(f"/api/plans/{ids['grid']}/replan", json={"from_t": 10.0, "weights": WEIGHTS})
    assert r.status_code == 422 and r.json()["detail"][0]["loc"] == ["body", "params", "grid"], r.text
    with pytest.raises(LimitError) as refused:
        viewer.replan_now(ids["grid"], 10.0, WEIGHTS)
    assert ["body", *where_to_loc(refused.value.where)] == ["body", "params", "grid"]
    assert refused.value.message == r.json()["detail"][0]["msg"]

    # a stated max_steps past the cap is refused; the plan's own is lowered to it, through both doors
    r = c.post(f"/api/plans/{ids['steps']}/replan", json={"from_t": 10.0, "params": {"max_steps": 30_000}})
    assert r.status_code == 422 and r.json()["detail"][0]["loc"] == ["body", "params", "max_steps"], r.text
    r = c.post(f"/api/plans/{ids['steps']}/replan", json={"from_t": 10.0, "weights": WEIGHTS})
    assert r.status_code == 201, r.text
    rest = r.json()
    viewer_id = viewer.replan_now(ids["steps"], 10.0, WEIGHTS)
    via_viewer = c.get(f"/api/plans/{viewer_id}").json()
    for new in (rest, via_viewer):
        assert new["params"]["max_steps"] == 20_000
        assert new["replanned_from"] == {"plan_id": ids["steps"], "from_t": 10.0}
        assert new["weights"]["direction"] == 50.0
    assert via_viewer["samples"] == rest["samples"] and via_viewer["params"] == rest["params"]
    assert c.get("/api/viewer").json()["state"]["plan_id"] == viewer_id  # the viewer shows its replan

    created = [e for e in events if e["type"] == "plan_created"]
    assert [(e["id"], e["source"], e["parent_id"]) for e in created] == [
        (rest["id"], "api", ids["steps"]), (viewer_id, "viewer", ids["steps"])]
    listed = {p["id"]: p["parent_id"] for p in c.get("/api/plans").json()["items"]}
    assert listed[viewer_id] == listed[rest["id"]] == ids["steps"]
    assert len(listed) == 4  # the refused replans stored nothing


def test_a_stored_plan_whose_scene_is_gone(make_client):
    """One loader for every door: replan and the tour export answer 409, the viewer 404."""
    c = make_client(viewer_port=0)
    sid = c.post("/api/scenes", json=c.get("/api/scenes/paper-fig3").json()).json()["id"]
    plan = c.post("/api/plans", json={"scene_id": sid}).json()
    assert c.post("/api/viewer/show", json={"plan_id": plan["id"]}).status_code == 200
    assert c.delete(f"/api/scenes/{sid}").status_code == 204

    service = c.app.state.service
    stored = service.load(plan["id"])
    assert stored.scene is None and stored.plan.n == len(plan["samples"])
    with pytest.raises(SceneConflict):
        stored.require_scene()
    for r in (c.post(f"/api/plans/{plan['id']}/replan", json={"from_t": 5.0}),
              c.get(f"/api/plans/{plan['id']}/tour.html")):
        assert r.status_code == 409 and "no longer exists" in r.json()["detail"], r.text
    r = c.post("/api/viewer/show", json={"plan_id": plan["id"]})
    assert r.status_code == 404 and r.json() == {"detail": f"no plan with id {plan['id']!r}"}
    with pytest.raises(PlanNotFound):
        service.load("x" * 12)
    with pytest.raises(PlanNotFound):
        c.app.state.viewer.replan_now("x" * 12, 5.0, {})


def test_only_the_http_layer_speaks_http():
    """The service, the viewer and the rest raise typed errors; only the routers, their
    dependencies and the body limit use ``HTTPException`` (the handlers map the rest)."""
    http_layer = {APP / "deps.py", APP / "limits.py", *(APP / "routes").glob("*.py")}
    for path in sorted(set(APP.rglob("*.py")) - http_layer):
        tree = ast.parse(path.read_text(encoding="utf-8"))
        names = {n.id for n in ast.walk(tree) if isinstance(n, ast.Name)}
        names |= {a.name for n in ast.walk(tree) if isinstance(n, ast.ImportFrom) for a in n.names}
        assert "HTTPException" not in names, f"{path.relative_to(APP.parent)} uses HTTPException"
