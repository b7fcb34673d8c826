"""Limits, each a setting: scene vertices / obstacles, grid cells, time steps, the planning
deadline (cooperative: the CPU is freed) and the bounded planning pool (503 quickly)."""

from __future__ import annotations

import concurrent.futures as cf
import json
import resource
import time

import httpx
import pytest

from _servers import Server


def _square(x: float, y: float, s: float = 0.5) -> list[list[float]]:
    return [[x, y], [x + s, y], [x + s, y + s], [x, y + s]]


def _scene(n_obstacles: int, ring: list | None = None) -> dict:
    obs = [{"id": f"o{i}", "polygon": _square(1 + (i % 100), 1 + (i // 100))} for i in range(n_obstacles)]
    if ring is not None:
        obs.append({"id": "big", "polygon": ring})
    return {"schema": "camtrack.scene/1", "name": "L", "bounds": [0, 0, 200, 200], "obstacles": obs}


def _circle(n: int) -> list[list[float]]:
    import math
    return [[100 + 50 * math.cos(2 * math.pi * k / n), 100 + 50 * math.sin(2 * math.pi * k / n)] for k in range(n)]


def test_settings_document_their_defaults():
    from app.config import Settings

    s = Settings()
    assert (s.max_body_bytes, s.max_scene_vertices, s.max_scene_obstacles, s.max_grid_cells, s.max_plan_steps,
            s.plan_deadline_s, s.max_concurrent_plans) == (5 * 1024 * 1024, 200_000, 5_000, 1_048_576, 20_000, 10.0, 2)
    doc = Settings.__doc__
    for name in ("max_body_bytes", "max_scene_vertices", "max_scene_obstacles", "max_grid_cells", "max_plan_steps",
                 "plan_deadline_s", "max_concurrent_plans"):
        assert name in doc


@pytest.mark.parametrize("how", ["json", "multipart", "inline-plan"])
def test_scene_obstacle_and_vertex_limits(make_client, how):
    c = make_client(max_scene_obstacles=50, max_scene_vertices=1000, viewer_enabled=False)
    cases = [(_scene(51), "51 obstacles exceed the limit of 50"), (_scene(0, _circle(1500)), "limit is 1000")]
    for doc, words in cases:
        t0 = time.perf_counter()
        if how == "json":
            r = c.post("/api/scenes", json=doc)
        elif how == "multipart":
            r = c.post("/api/scenes", files={"file": ("s.json", json.dumps(doc).encode(), "application/json")})
        else:
            r = c.post("/api/plans", json={"scene": doc, "waypoints": [[150, 150], [190, 190]]})
        assert r.status_code == 422, r.text
        assert time.perf_counter() - t0 < 2.0
        d = r.json()["detail"][0]
        assert words in d["msg"], d
        assert d["loc"][0] == "body" and ("obstacles" in d["loc"] or "file" in d["loc"])
    ok = c.post("/api/scenes", json=_scene(50))
    assert ok.status_code == 201, ok.text


def test_grid_cells_and_time_steps_limits(make_client):
    c = make_client(max_grid_cells=128 * 128, max_plan_steps=300, viewer_enabled=False)
    r = c.post("/api/plans", json={"scene_id": "paper-fig4", "params": {"grid": [129, 128]}})
    assert r.status_code == 422 and r.json()["detail"][0]["loc"] == ["body", "params", "grid"]
    assert "exceeds the limit of 16384 cells" in r.json()["detail"][0]["msg"]
    r = c.post("/api/plans", json={"scene_id": "paper-fig4", "params": {"max_steps": 301}})
    assert r.status_code == 422 and r.json()["detail"][0]["loc"] == ["body", "params", "max_steps"]
    # an unstated max_steps is lowered to the cap: fig4's 515-step tour no longer fits, which the
    # size estimate sees before any search, naming the parameter to change and the limit
    t0 = time.perf_counter()
    r = c.post("/api/plans", json={"scene_id": "paper-fig4"})
    assert r.status_code == 422 and r.json()["detail"][0]["loc"] == ["body", "params", "dt"], r.text
    assert "515 time steps" in r.json()["detail"][0]["msg"] and "limit of 300" in r.json()["detail"][0]["msg"]
    assert time.perf_counter() - t0 < 1.0
    r = c.post("/api/plans", json={"scene_id": "paper-fig3"})  # 257 steps
    assert r.status_code == 201 and r.json()["params"]["max_steps"] == 300
    pid = r.json()["id"]
    r = c.post(f"/api/plans/{pid}/replan", json={"from_t": 10.0, "params": {"grid": [512, 512]}})
    assert r.status_code == 422 and r.json()["detail"][0]["loc"] == ["body", "params", "grid"]


def _cpu() -> float:
    ru = resource.getrusage(resource.RUSAGE_SELF)
    return ru.ru_utime + ru.ru_stime


SLOW = {"scene_id": "westport", "planner": "optimal", "params": {"grid": [512, 512], "dphi_deg": 1.0}}


#: A plan of about 1.1 s in process (0.28 s with its tables shared), whose legality no other test plans (its camera radius):
#: its slice tables are not shared, so it cannot finish within a 0.5 s deadline (SLOW with
#: its tables shared from an earlier test of the same process took 0.39 s).
SLOWER = {"scene_id": "westport", "planner": "optimal",
          "params": {"grid": [512, 512], "dphi_deg": 0.9, "camera_radius": 0.23}}


def test_deadline_answers_504_and_frees_the_cpu(make_client):
    c = make_client(plan_deadline_s=0.5, timeout_grace_s=1.0, viewer_enabled=False)
    t0 = time.perf_counter()
    r = c.post("/api/plans", json=SLOWER)
    took = time.perf_counter() - t0
    assert r.status_code == 504, r.text[:300]
    assert r.json()["detail"]["error"] == "timeout" and "deadline" in r.json()["detail"]["message"]
    assert took < 0.5 + 1.0 + 2.0  # deadline + grace + a generous margin for a loaded machine
    # nothing keeps burning CPU after the answer: measure this process over the next second
    end = time.monotonic() + 3.0
    while c.app.state.pool.busy and time.monotonic() < end:
        time.sleep(0.02)
    assert c.app.state.pool.busy == 0, "a planning worker is still running past its deadline"
    cpu0, wall0 = _cpu(), time.monotonic()
    time.sleep(1.0)
    used = _cpu() - cpu0
    assert used < 0.2 * (time.monotonic() - wall0), f"{used:.2f} s of CPU in the second after the timeout"


def test_full_queue_answers_503_with_retry_after_quickly(tmp_path):
    """More concurrent long plans than workers and queue places, on a real server: those
    beyond the queue are refused at once with Retry-After; the queued ones are served or
    refused when their wait passes queue_wait_s, never left hanging."""
    env = {"CAMTRACK_MAX_CONCURRENT_PLANS": "2", "CAMTRACK_PLAN_DEADLINE_S": "3", "CAMTRACK_RETRY_AFTER_S": "2",
           "CAMTRACK_MAX_QUEUE": "1", "CAMTRACK_QUEUE_WAIT_S": "1"}
    with Server(tmp_path / "data", env=env) as server:

        def post(_: int) -> tuple[int, str | None, float]:
            t0 = time.perf_counter()
            r = httpx.post(f"{server.base}/api/plans", json=SLOW, timeout=30)
            return r.status_code, r.headers.get("retry-after"), time.perf_counter() - t0

        with cf.ThreadPoolExecutor(6) as ex:
            results = list(ex.map(post, range(6)))
        busy = [x for x in results if x[0] == 503]
        assert len(busy) >= 3, results
        assert all(ra is not None and int(ra) >= 2 for _, ra, _ in busy), results
        assert sum(took < 1.0 for _, _, took in busy) >= 3, results  # the queue's overflow: at once
        assert all(took < 3.0 for _, _, took in busy), results     # the queued one: after its 1 s wait
        assert all(code in (503, 504, 201) for code, _, _ in results), results
        # and the service is still healthy afterwards
        assert httpx.get(f"{server.base}/api/health", timeout=5).status_code == 200
