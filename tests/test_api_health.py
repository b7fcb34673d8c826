"""Health, the index page, settings, the API key, CORS and the OpenAPI document."""

from __future__ import annotations

from app.config import Settings


def test_health(client):
    r = client.get("/api/health")
    assert r.status_code == 200
    body = r.json()
    assert body["status"] == "ok" and body["database"] == "ok"
    assert body["bundled_scenes"] >= 1
    assert body["planning_workers"] == 2 and body["planning_busy"] == 0


def test_settings_defaults_and_environment(monkeypatch, tmp_path):
    for key in ("CAMTRACK_PORT", "CAMTRACK_DATA_DIR", "CAMTRACK_DATABASE_URL"):
        monkeypatch.delenv(key, raising=False)
    s = Settings()
    assert (s.host, s.port, s.plan_deadline_s, s.max_concurrent_plans) == ("127.0.0.1", 8000, 10.0, 2)
    assert s.max_body_bytes == 5 * 1024 * 1024 and s.api_key is None and s.cors_origins == []
    monkeypatch.setenv("CAMTRACK_PORT", "9123")
    monkeypatch.setenv("CAMTRACK_DATA_DIR", str(tmp_path))
    s = Settings()
    assert s.port == 9123
    assert s.database_url == f"sqlite:///{tmp_path / 'camtrack.db'}"


def test_index_redirects_to_docs_without_a_page(make_client, tmp_path):
    c = make_client(static_dir=tmp_path / "no-static")
    r = c.get("/", follow_redirects=False)
    assert r.status_code in (302, 307) and r.headers["location"] == "/docs"
    assert c.get("/docs").status_code == 200


def test_index_serves_the_static_page(make_client, tmp_path):
    static = tmp_path / "static"
    static.mkdir()
    (static / "index.html").write_text("<html><body>camtrack viewer</body></html>")
    (static / "app.js").write_text("console.log(1)")
    c = make_client(static_dir=static)
    assert "camtrack viewer" in c.get("/").text
    assert c.get("/static/app.js").text == "console.log(1)"
    assert c.get("/static/../config.py").status_code == 404


def test_api_key_guards_writes_only(make_client):
    c = make_client(api_key="s3cret")
    assert c.get("/api/scenes").status_code == 200
    assert c.post("/api/plans", json={"scene_id": "paper-fig4"}).status_code == 401
    assert c.post("/api/plans", json={"scene_id": "paper-fig4"}, headers={"X-API-Key": "nope"}).status_code == 401
    r = c.post("/api/plans", json={"scene_id": "paper-fig4"}, headers={"X-API-Key": "s3cret"})
    assert r.status_code == 201
    assert c.delete(f"/api/plans/{r.json()['id']}").status_code == 401


def test_cors_closed_by_default_and_open_when_configured(make_client):
    headers = {"Origin": "http://viewer.example", "Access-Control-Request-Method": "POST"}
    closed = make_client()
    assert "access-control-allow-origin" not in closed.options("/api/plans", headers=headers).headers
    opened = make_client(cors_origins=["http://viewer.example"])
    r = opened.options("/api/plans", headers=headers)
    assert r.headers["access-control-allow-origin"] == "http://viewer.example"


def test_openapi_lists_every_endpoint_with_models(client):
    doc = client.get("/openapi.json").json()
    paths = doc["paths"]
    expected = {
        ("/api/health", "get"), ("/api/scenes", "get"), ("/api/scenes", "post"),
        ("/api/scenes/{scene_id}", "get"), ("/api/scenes/{scene_id}", "delete"),
        ("/api/plans", "get"), ("/api/plans", "post"), ("/api/plans/{plan_id}", "get"),
        ("/api/plans/{plan_id}", "delete"), ("/api/plans/{plan_id}/replan", "post"),
        ("/api/plans/{plan_id}/export", "get"),
    }
    got = {(p, m) for p, ops in paths.items() for m in ops}
    assert expected <= got
    schemas = doc["components"]["schemas"]

    def ref(op, status, ctype="application/json"):
        return op["responses"][status]["content"][ctype]["schema"].get("$ref", "")

    assert ref(paths["/api/health"]["get"], "200").endswith("/Health")
    assert ref(paths["/api/scenes"]["get"], "200").endswith("/SceneList")
    assert ref(paths["/api/scenes"]["post"], "201").endswith("/ScenePublic")
    assert ref(paths["/api/scenes/{scene_id}"]["get"], "200").endswith("/SceneDocument")
    assert ref(paths["/api/plans"]["get"], "200").endswith("/PlanPage")
    for p in ("/api/plans", "/api/plans/{plan_id}/replan"):
        op = paths[p]["post"]
        assert ref(op, "201").endswith("/PlanPublic")
        assert {"422", "503", "504"} <= set(op["responses"])
    assert paths["/api/plans"]["post"]["requestBody"]["content"]["application/json"]["schema"]["$ref"].endswith("/PlanCreate")
    assert paths["/api/plans/{plan_id}/replan"]["post"]["requestBody"]["content"]["application/json"]["schema"][
        "$ref"].endswith("/ReplanCreate")
    upload = paths["/api/scenes"]["post"]["requestBody"]["content"]
    assert {"application/json", "multipart/form-data"} <= set(upload)
    for name in ("PlanCreate", "PlanPublic", "ReplanCreate", "SceneDocument", "GeoJSONDocument", "SceneUpload",
                 "Sample", "ParamsIn", "WeightsIn", "ServiceError"):
        assert name in schemas, name
    assert {"samples", "id", "scene_id", "created_at", "status", "failure"} <= set(schemas["PlanPublic"]["properties"])
    # every $ref resolves
    import json
    text = json.dumps(doc)
    import re
    for name in set(re.findall(r'"#/components/schemas/([^"]+)"', text)):
        assert name in schemas, name
