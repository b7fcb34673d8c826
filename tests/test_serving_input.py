"""Hostile input is a 4xx naming the field, never a 5xx: non-standard JSON, numbers that
overflow, huge query parameters, names that are too long or unprintable, searches too big
to start; and the OpenAPI document and the offline docs tell the truth."""

from __future__ import annotations

import re
import time

import pytest

FIG4 = {"scene_id": "paper-fig4"}
SMALL = {"name": "Hall", "bounds": [0, 0, 40, 40], "obstacles": [{"id": "p", "polygon": [[18, 18], [22, 18], [22, 22],
                                                                                        [18, 22]]}]}


def _post(c, path, text):
    return c.post(path, content=text.encode(), headers={"content-type": "application/json"})


@pytest.mark.parametrize("text,loc", [
    ('{"scene": {"bounds": [0, 0, NaN, 100]}, "waypoints": [[1, 1], [2, 2]]}', ["body", "scene", "bounds", 2]),
    ('{"scene_id": "paper-fig4", "params": {"l0": Infinity}}', ["body", "params", "l0"]),
    ('{"scene_id": "paper-fig4", "weights": {"time": -Infinity}}', ["body", "weights", "time"]),
    ('{"scene_id": "paper-fig4", "waypoints": [[1, 1], [2, 1e400]]}', ["body", "waypoints", 1, 1]),
    ('{"scene_id": "paper-fig4", "params": {"max_steps": ' + "9" * 500 + "}}", ["body", "params", "max_steps"]),
    ('{"scene_id": "paper-fig4", "start": {"phi_deg": NaN}}', ["body", "start", "phi_deg"]),
])
def test_non_standard_json_in_a_plan_is_422_naming_the_member(client, text, loc):
    r = _post(client, "/api/plans", text)
    assert r.status_code == 422, r.text
    d = r.json()["detail"][0]
    assert d["loc"] == loc and d["type"] == "json_invalid" and ("finite" in d["msg"] or "range" in d["msg"])


def test_non_standard_json_everywhere_else(client):
    r = _post(client, "/api/scenes", '{"name": "x", "bounds": [0, 0, 10, Infinity]}')
    assert r.status_code == 422 and r.json()["detail"][0]["loc"] == ["body", "bounds", 3]
    pid = client.post("/api/plans", json={"scene_id": "paper-fig3"}).json()["id"]
    r = _post(client, f"/api/plans/{pid}/replan", '{"from_t": NaN}')
    assert r.status_code == 422 and r.json()["detail"][0]["loc"] == ["body", "from_t"]
    r = _post(client, "/api/plans", "[" * 5000 + "]" * 5000)  # deeper than any parser's limit
    assert r.status_code == 422
    r = _post(client, "/api/plans", '{"scene_id": ')  # plain syntax errors: FastAPI's own 422
    assert r.status_code == 422 and r.json()["detail"][0]["type"] == "json_invalid"


@pytest.mark.parametrize("query", ["offset=501815133477262668100272128", "offset=9223372036854775808",
                                   "offset=-1", "limit=9223372036854775808", "limit=100000", "offset=1e3"])
def test_huge_or_bad_query_numbers_are_422(client, query):
    r = client.get(f"/api/plans?{query}")
    assert r.status_code == 422, r.text
    assert r.json()["detail"][0]["loc"][0] == "query"


def test_the_largest_offset_works(client):
    from app.routes.plans import MAX_OFFSET

    r = client.get(f"/api/plans?offset={MAX_OFFSET}")
    assert r.status_code == 200 and r.json()["items"] == [] and r.json()["offset"] == MAX_OFFSET


def test_a_huge_search_is_refused_at_once_naming_the_parameter_and_the_limit(client):
    t0 = time.perf_counter()
    r = client.post("/api/plans", json={"scene_id": "paper-fig4", "params": {"dphi_deg": 1e-6}})
    took = time.perf_counter() - t0
    assert r.status_code == 422, r.text
    d = r.json()["detail"][0]
    assert d["loc"] == ["body", "params", "dphi_deg"] and "over the limit of" in d["msg"] and "raise dphi_deg" in d["msg"]
    assert took < 1.0  # estimated, not searched (it used to answer 500 after 11.6 s)
    assert client.app.state.pool.busy == 0 and client.get("/api/plans").json()["total"] == 0
    assert 'camtrack_rejections_total{reason="search_size"} 1.0' in client.get("/metrics").text
    # and in a replan too
    pid = client.post("/api/plans", json=FIG4).json()["id"]
    r = client.post(f"/api/plans/{pid}/replan", json={"from_t": 10.0, "params": {"dphi_deg": 1e-5}})
    assert r.status_code == 422 and r.json()["detail"][0]["loc"] == ["body", "params", "dphi_deg"], r.text


def test_search_limits_are_settings(make_client):
    c = make_client(max_search_nodes=100_000, viewer_enabled=False)
    r = c.post("/api/plans", json=FIG4)  # 515 steps x 1241 configurations = 639 115
    assert r.status_code == 422 and "limit of 1e+05" in r.json()["detail"][0]["msg"], r.text
    r = c.post("/api/plans", json={"scene_id": "paper-fig4", "params": {"dphi_deg": 12}})
    assert r.status_code == 201, r.text


@pytest.mark.parametrize("field,value,loc", [
    ("name", "x" * 201, ["body", "name"]),
    ("name", "evil\u202egnp.exe", ["body", "name"]),
    ("name", "two\nlines", ["body", "name"]),
    ("obstacle_id", "a\x00b", ["body", "obstacles", 0, "id"]),
    ("obstacle_id", "y" * 300, ["body", "obstacles", 0, "id"]),
    ("kind", "k\u200b", ["body", "obstacles", 0, "kind"]),
    ("units", "u" * 40, ["body", "units"]),
])
def test_scene_names_are_short_and_printable(client, field, value, loc):
    doc = {**SMALL, "obstacles": [dict(SMALL["obstacles"][0])]}
    if field == "obstacle_id":
        doc["obstacles"][0]["id"] = value
    elif field == "kind":
        doc["obstacles"][0]["kind"] = value
    else:
        doc[field] = value
    r = client.post("/api/scenes", json=doc)
    assert r.status_code == 422, r.text
    assert r.json()["detail"][0]["loc"] == loc
    # the same scene inline in a plan request: the same check, under "scene"
    r = client.post("/api/plans", json={"scene": doc, "waypoints": [[2, 2], [38, 38]]})
    assert r.status_code == 422 and r.json()["detail"][0]["loc"] == ["body", "scene", *loc[1:]], r.text


def test_upload_file_names_and_form_names_are_checked(client):
    data = b'{"name": "N", "bounds": [0, 0, 10, 10]}'
    r = client.post("/api/scenes", files={"file": ("x" * 300 + ".json", data, "application/json")})
    assert r.status_code == 422 and r.json()["detail"][0]["loc"] == ["body", "file"]
    r = client.post("/api/scenes", files={"file": ("a\u2028b.json", data, "application/json")})
    assert r.status_code == 422 and r.json()["detail"][0]["loc"] == ["body", "file"]
    r = client.post("/api/scenes", files={"file": ("ok.json", data, "application/json")}, data={"name": "bad\x07"})
    assert r.status_code == 422 and r.json()["detail"][0]["loc"] == ["body", "name"]
    r = client.post("/api/scenes", files={"file": ("ok.json", data, "application/json")}, data={"name": "Hall ü 2"})
    assert r.status_code == 201 and r.json()["name"] == "Hall ü 2"
    long_desc = {**SMALL, "description": "line one\nline two\ttabbed"}  # line breaks are fine in a description
    assert client.post("/api/scenes", json=long_desc).status_code == 201


def test_headers_are_checked(client):
    r = client.post("/api/plans", json=FIG4, headers={"X-Camtrack-Session": "has space"})
    assert r.status_code == 422 and r.json()["detail"][0]["loc"][0] == "header"
    r = client.post("/api/plans", json=FIG4, headers={"X-Camtrack-Draft": "maybe"})
    assert r.status_code == 422 and r.json()["detail"][0]["loc"][0] == "header"
    r = client.post("/api/plans", json=FIG4, headers={"X-Camtrack-Client": "t" * 500})
    assert r.status_code == 422 and r.json()["detail"][0]["loc"] == ["header", "x-camtrack-client"]


def test_request_ids_are_echoed_or_made(client):
    r = client.get("/api/health", headers={"X-Request-Id": "abc-123.x"})
    assert r.headers["x-request-id"] == "abc-123.x"
    for bad in ("has space", "x" * 200, "<script>"):
        r = client.get("/api/health", headers={"X-Request-Id": bad})
        assert re.fullmatch(r"[0-9a-f]{32}", r.headers["x-request-id"]), bad
    assert re.fullmatch(r"[0-9a-f]{32}", client.get("/api/health").headers["x-request-id"])


# -- the OpenAPI document ------------------------------------------------------------------
def _ops(doc):
    for path, item in doc["paths"].items():
        for method, op in item.items():
            if method in ("get", "post", "put", "patch", "delete"):
                yield path, method, op


def test_openapi_declares_the_api_key_only_when_one_is_set(make_client):
    open_doc = make_client(viewer_enabled=False).get("/openapi.json").json()
    assert "securitySchemes" not in open_doc.get("components", {})
    assert not [(p, m) for p, m, op in _ops(open_doc) if op.get("security")]
    assert not [(p, m) for p, m, op in _ops(open_doc) if "401" in op["responses"]]
    keyed = make_client(api_key="k", viewer_enabled=False)
    doc = keyed.get("/openapi.json").json()
    secured = {(p, m) for p, m, op in _ops(doc) if op.get("security")}
    for p, m in (("/api/plans", "post"), ("/api/plans/{plan_id}", "delete"), ("/api/plans/{plan_id}/replan", "post"),
                 ("/api/scenes", "post"), ("/api/scenes/{scene_id}", "delete")):
        assert (p, m) in secured and "401" in doc["paths"][p][m]["responses"]
    assert not {(p, m) for p, m in secured if m == "get"}
    # what the document says is what the service does
    for p, m in secured:
        if "{" not in p:
            assert keyed.request(m.upper(), p, json={}).status_code == 401, (p, m)


def test_openapi_links_created_plans_and_scenes_to_their_operations(client):
    doc = client.get("/openapi.json").json()
    ids = {(p, m): op["operationId"] for p, m, op in _ops(doc)}
    for src in (("/api/plans", "post"), ("/api/plans/{plan_id}/replan", "post")):
        links = doc["paths"][src[0]][src[1]]["responses"]["201"]["links"]
        targets = {link["operationId"] for link in links.values()}
        for want in (("/api/plans/{plan_id}", "get"), ("/api/plans/{plan_id}", "delete"),
                     ("/api/plans/{plan_id}/replan", "post")):
            assert ids[want] in targets, (src, want)
        assert all(link["parameters"] == {"plan_id": "$response.body#/id"} for link in links.values())
    links = doc["paths"]["/api/scenes"]["post"]["responses"]["201"]["links"]
    assert ids[("/api/scenes/{scene_id}", "get")] in {v["operationId"] for v in links.values()}


def _properties(schema, where):
    if not isinstance(schema, dict):
        return
    for name, prop in schema.get("properties", {}).items():
        yield f"{where}.{name}", prop
        yield from _properties(prop, f"{where}.{name}")
    for key in ("items", "additionalProperties"):
        yield from _properties(schema.get(key), f"{where}[]")
    for key in ("anyOf", "oneOf", "allOf"):
        for sub in schema.get(key, []):
            yield from _properties(sub, where)


#: The library's documents (camtrack/documents.py) lack a unit on these numbers (counts, weights,
#: ids): reported to the library's engineers. Every other field of the service's own models
#: (app/schemas.py and the documents it serves) has a description, and every number its unit.
LIBRARY_UNITLESS = {"FailureDocument.time_index", "FailureReasons.bounds", "FailureReasons.collision",
                    "FailureReasons.occlusion", "FailureReasons.speed", "ObstacleDocument.id",
                    "PlanStatsDocument.expanded", "PlanStatsDocument.generated", "PlanStatsDocument.cost",
                    "PlanStatsDocument.legality_evaluated", "PlanStatsDocument.smoothed_segments",
                    "PlanWeights.time", "PlanWeights.direction", "PlanWeights.distance", "PlanWeights.movement",
                    "WeightsIn.time", "WeightsIn.direction", "WeightsIn.distance", "WeightsIn.movement",
                    "GeoJSONFeature.id", "PlanStatsDocument.beam_widenings", "PlanStatsDocument.proof_rounds",
                    "PlanStatsDocument.forbidden_moves", "PlanStatsDocument.accel_over_limit",
                    "PlanStatsDocument.reversals_per_100", "PlanStatsDocument.outer_share",
                    "PlanStatsDocument.smoothed_samples", "PlanStatsDocument.framing_limited_steps",
                    "SuggestionDocument.value"}  # counts, shares; a suggestion's unit is its own member


def _own_models() -> set[str]:
    """Component names of the service's models and the library documents they use."""
    import inspect

    import app.schemas
    import camtrack.documents
    from pydantic import BaseModel

    names = set()
    for mod in (app.schemas, camtrack.documents):
        names |= {n for n, v in vars(mod).items() if inspect.isclass(v) and issubclass(v, BaseModel)}
    return names


def test_every_api_field_has_a_description_and_numbers_their_unit(client):
    doc = client.get("/openapi.json").json()
    own = _own_models()
    undescribed, unitless = set(), set()
    for name, schema in doc["components"]["schemas"].items():
        if name not in own:  # the viewer's, tours' and scene tools' models are the page engineer's
            continue
        for where, prop in _properties(schema, name):
            if "$ref" in prop and len(prop) == 1:
                continue  # described where it is defined
            if not prop.get("description"):
                undescribed.add(where)
            types = {prop.get("type")} | {s.get("type") for s in prop.get("anyOf", [])}
            if types & {"number", "integer"} and "x-unit" not in prop:
                unitless.add(where)
    assert {"Health", "PlanPage", "PlanSummary", "ScenePublic", "PlanCreate", "PlanPublic"} <= own & set(
        doc["components"]["schemas"])
    assert not undescribed, sorted(undescribed)
    assert not unitless - LIBRARY_UNITLESS, sorted(unitless - LIBRARY_UNITLESS)
    for path in ("/api/plans", "/api/plans/{plan_id}", "/api/plans/{plan_id}/replan", "/api/scenes",
                 "/api/scenes/{scene_id}"):
        for method, op in doc["paths"][path].items():
            for p in op.get("parameters", []):
                assert p.get("description") or p["schema"].get("description"), (path, method, p["name"])


def test_strict_booleans_in_my_models(client):
    doc = client.get("/openapi.json").json()
    smoothing = doc["components"]["schemas"]["ParamsIn"]["properties"]["smoothing"]
    assert "boolean" in str(smoothing)
    r = client.post("/api/plans", json={"scene_id": "paper-fig3", "params": {"smoothing": 0}})
    assert r.status_code == 422 and r.json()["detail"][0]["loc"] == ["body", "params", "smoothing"]


def test_docs_and_redoc_are_served_offline(client):
    for page in ("/docs", "/redoc"):
        r = client.get(page)
        assert r.status_code == 200 and "text/html" in r.headers["content-type"]
        refs = re.findall(r'(?:src|href)\s*=\s*["\']([^"\']+)["\']', r.text)
        refs += re.findall(r'url:\s*["\']([^"\']+)["\']', r.text)
        assert refs, r.text
        remote = [u for u in refs if re.match(r"(https?:)?//", u)]
        assert not remote, (page, remote)
        for u in refs:
            if u.startswith("/"):
                assert client.get(u).status_code == 200, (page, u)
        assert "googleapis" not in r.text and "jsdelivr" not in r.text
    js = client.get("/docs-assets/swagger-ui-bundle.js")
    assert js.status_code == 200 and len(js.content) > 500_000
    assert client.get("/docs-assets/redoc.standalone.js").status_code == 200


def test_weights_past_the_largest_are_422_and_the_largest_plans_a_finite_cost(client):
    """1e300 made the cost infinite (answered as a null cost, against the schema: found by the
    stateful fuzzer); weights are bounded by MAX_WEIGHT, which still plans, at a finite cost."""
    from camtrack.params import MAX_WEIGHT

    for where in ("direction", "time"):
        r = client.post("/api/plans", json={"scene_id": "paper-fig3", "weights": {where: 1.7e308}})
        assert r.status_code == 422, r.text
        assert r.json()["detail"][0]["loc"][-2:] == ["weights", where], r.text
    pid = client.post("/api/plans", json={"scene_id": "paper-fig3"}).json()["id"]
    r = client.post(f"/api/plans/{pid}/replan", json={"from_t": 5.0, "weights": {"movement": 1e300}})
    assert r.status_code == 422 and "movement" in r.text, r.text
    big = {"time": MAX_WEIGHT, "direction": MAX_WEIGHT, "distance": MAX_WEIGHT, "movement": MAX_WEIGHT}
    r = client.post("/api/plans", json={"scene_id": "paper-fig3", "weights": big})
    assert r.status_code == 201, r.text
    cost = r.json()["stats"]["cost"]
    assert isinstance(cost, float) and 0 < cost < 1e300


def test_a_plan_written_with_a_weight_past_the_largest_still_reads():
    """Plans written before MAX_WEIGHT existed are read back (the bound is the request's)."""
    import camtrack
    from camtrack.plan import Plan

    doc = camtrack.plan_tour(camtrack.bundled_scene("paper-fig3")).to_dict()
    doc["weights"]["distance"] = 5e12
    assert Plan.from_dict(doc).weights.distance == 5e12
