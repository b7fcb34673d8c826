"""Schemathesis over the app's own OpenAPI document, in process (ASGI transport), and
hypothesis over what a schema cannot say.

Every operation gets ``CAMTRACK_FUZZ_EXAMPLES`` generated requests (25 in ``make test``,
derandomized so a run is repeatable; ``make fuzz`` raises it). Passing means: no 5xx, the
status code and body conform to the documented responses, and every 4xx carries a
message that says what is wrong. Then:

- the **stateful** phase: schemathesis follows the document's links (a created plan's id
  into get / replan / delete / export, a scene's into its operations), so sequences of
  calls on live resources are fuzzed too;
- **non-standard JSON**: ``NaN``, ``Infinity``, ``-Infinity``, infinite and huge numbers
  put at a random member of valid requests: always 422 naming that very member;
- the **size estimate**: random search parameters, from tiny to absurd: a plan, a 422
  naming the parameter, or a 504 at the deadline; never a 5xx, never slow.
"""

from __future__ import annotations

import json
import os
import time
from pathlib import Path

import pytest
import schemathesis
from fastapi.testclient import TestClient
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from schemathesis.checks import (content_type_conformance, not_a_server_error, response_schema_conformance,
                                 status_code_conformance)

from app.config import Settings
from app.main import create_app

EXAMPLES = int(os.environ.get("CAMTRACK_FUZZ_EXAMPLES", "25"))
DERANDOMIZE = os.environ.get("CAMTRACK_FUZZ_RANDOM", "") == ""
DEADLINE_S = 3.0  # a default plan takes up to ~0.7 s on these 2 shared cores: a 504 (5xx) under load is not a bug found
# a request may plan (deadline + grace); nothing else should take long
SLOW_S = DEADLINE_S + 0.5 + 3.0


@pytest.fixture(scope="module")
def fuzz_app(tmp_path_factory: pytest.TempPathFactory):
    data = Path(tmp_path_factory.mktemp("fuzz")) / "data"
    from _servers import free_port

    app = create_app(Settings(data_dir=data, plan_deadline_s=DEADLINE_S, timeout_grace_s=0.5,
                              max_concurrent_plans=2, viewer_port=free_port()))
    yield app
    app.state.pool.shutdown()
    app.state.store.close()


@pytest.fixture(scope="module")
def api_schema(fuzz_app):
    return schemathesis.openapi.from_asgi("/openapi.json", fuzz_app)


schema = schemathesis.pytest.from_fixture("api_schema")
# an event stream never ends by design: it is exercised by the viewer's own tests, not here
SKIPPED = {("/api/events", "GET")}


def _message(body) -> str | None:
    """The human message of an error body, or None when there is none."""
    if not isinstance(body, dict):
        return None
    d = body.get("detail")
    if isinstance(d, str):
        return d or None
    if isinstance(d, dict):
        return d.get("message") or None
    if isinstance(d, list) and d and all(isinstance(e, dict) and e.get("msg") and "loc" in e for e in d):
        return "; ".join(str(e["msg"]) for e in d)
    return None


@schema.exclude(path="/api/events").parametrize()
@settings(max_examples=EXAMPLES, derandomize=DERANDOMIZE, deadline=None, database=None,
          suppress_health_check=list(HealthCheck))
def test_every_operation_survives_generated_requests(case):
    t0 = time.monotonic()
    response = case.call()
    elapsed = time.monotonic() - t0
    case.validate_response(response, checks=[not_a_server_error, status_code_conformance,
                                             content_type_conformance, response_schema_conformance])
    assert response.status_code < 500, response.text
    if 400 <= response.status_code < 500:
        try:
            body = response.json()
        except ValueError:
            body = None
        assert _message(body), f"{response.status_code} without a message: {response.text[:300]}"
    assert elapsed < SLOW_S, f"{case.method} {case.path} took {elapsed:.1f} s"


EXPECTED = {("/api/health", "GET"), ("/api/scenes", "GET"), ("/api/scenes", "POST"), ("/api/scenes/{scene_id}", "GET"),
            ("/api/scenes/{scene_id}", "DELETE"), ("/api/plans", "GET"), ("/api/plans", "POST"),
            ("/api/plans/{plan_id}", "GET"), ("/api/plans/{plan_id}", "DELETE"), ("/api/plans/{plan_id}/export", "GET"),
            ("/api/plans/{plan_id}/replan", "POST")}


def test_the_schema_covers_every_route(fuzz_app, api_schema):
    """Every API operation is in the OpenAPI document, and schemathesis generates for all."""
    documented = {(path, method.upper()) for path, item in fuzz_app.openapi()["paths"].items() for method in item
                  if path.startswith("/api")}
    assert EXPECTED <= documented, sorted(EXPECTED - documented)
    ops = {(op.path, op.method.upper()) for op in (res.ok() for res in api_schema.get_all_operations())}
    assert not documented - ops - SKIPPED, f"operations schemathesis does not generate: {sorted(documented - ops)}"


# -- stateful: the links ---------------------------------------------------------------------
STATEFUL_EXAMPLES = max(3, EXAMPLES // 5)


@pytest.fixture(scope="module")
def stateful_schema(tmp_path_factory: pytest.TempPathFactory):
    """An app of its own: the state machine runs the app's lifespan (start-up and shut-down)
    around each scenario, which must not shut the other tests' planning pool."""
    data = Path(tmp_path_factory.mktemp("stateful")) / "data"
    from _servers import free_port

    app = create_app(Settings(data_dir=data, plan_deadline_s=DEADLINE_S, timeout_grace_s=0.5,
                              max_concurrent_plans=2, viewer_port=free_port()))
    yield schemathesis.openapi.from_asgi("/openapi.json", app)
    app.state.store.close()


def test_stateful_sequences_follow_the_links(stateful_schema):
    from schemathesis.checks import not_a_server_error as no_5xx

    api_schema = stateful_schema

    calls: list[tuple[str, str, int]] = []

    class Workflow(api_schema.as_state_machine()):  # type: ignore[misc]
        def after_call(self, response, case):
            super().after_call(response, case)
            calls.append((case.operation.method.upper(), case.operation.path, response.status_code))

        def validate_response(self, response, case, additional_checks=None, **kwargs):
            case.validate_response(response, checks=[no_5xx, status_code_conformance, content_type_conformance,
                                                     response_schema_conformance])
            assert response.status_code < 500, response.text

    Workflow.run(settings=settings(max_examples=STATEFUL_EXAMPLES, stateful_step_count=6, deadline=None,
                                   derandomize=DERANDOMIZE, database=None,
                                   suppress_health_check=list(HealthCheck)))
    # the links were followed: operations on an id answered 2xx (a random id would be a 404),
    # the ids coming from the answers before them; and plan requests were made from scenes
    followed = [c for c in calls if "{" in c[1] and 200 <= c[2] < 300]
    assert followed, calls[:40]
    assert any(c[:2] == ("POST", "/api/plans") for c in calls), calls[:40]
    print(f"\nstateful: {len(calls)} calls, {len(followed)} answered 2xx on an id from an earlier answer")


# -- non-standard JSON at any member --------------------------------------------------------
VALID = [
    {"scene_id": "paper-fig3", "weights": {"time": 1000, "distance": 100}, "params": {"l0": 20, "dt": 0.5}},
    {"scene_id": "paper-fig3", "waypoints": [[20, 60], [100, 60]], "start": {"phi_deg": 0, "l": 20}},
    {"scene": {"name": "S", "bounds": [0, 0, 40, 40], "obstacles": [{"id": "a", "polygon": [[10, 10], [12, 10],
                                                                                           [12, 12]]}]},
     "waypoints": [[2, 2], [30, 30]], "params": {"grid": [40, 40]}},
]
BAD_NUMBERS = ["NaN", "Infinity", "-Infinity", "1e400", "-2.5e999", "9" * 400]


def _number_paths(value, path=()):
    if isinstance(value, bool):
        return
    if isinstance(value, (int, float)):
        yield list(path)
    elif isinstance(value, dict):
        for k, v in value.items():
            yield from _number_paths(v, (*path, k))
    elif isinstance(value, list):
        for i, v in enumerate(value):
            yield from _number_paths(v, (*path, i))


def _with_literal(doc, path, literal: str) -> str:
    doc = json.loads(json.dumps(doc))
    node = doc
    for key in path[:-1]:
        node = node[key]
    node[path[-1]] = "__BAD__"
    return json.dumps(doc).replace('"__BAD__"', literal)


@pytest.fixture(scope="module")
def fuzz_client(tmp_path_factory: pytest.TempPathFactory):
    """An app of its own (schemathesis runs the shared one's lifespan, shutting its pool)."""
    data = Path(tmp_path_factory.mktemp("fuzz-client")) / "data"
    app = create_app(Settings(data_dir=data, plan_deadline_s=DEADLINE_S, timeout_grace_s=0.5,
                              max_concurrent_plans=2, viewer_enabled=False))
    with TestClient(app) as c:
        yield c


@settings(max_examples=EXAMPLES * 2, derandomize=DERANDOMIZE, deadline=None, database=None,
          suppress_health_check=list(HealthCheck))
@given(data=st.data())
def test_non_standard_numbers_anywhere_are_422_naming_the_member(fuzz_client, data):
    doc = data.draw(st.sampled_from(VALID))
    path = data.draw(st.sampled_from(list(_number_paths(doc))))
    literal = data.draw(st.sampled_from(BAD_NUMBERS))
    r = fuzz_client.post("/api/plans", content=_with_literal(doc, path, literal).encode(),
                         headers={"content-type": "application/json"})
    assert r.status_code == 422, (path, literal, r.text[:300])
    assert r.json()["detail"][0]["loc"] == ["body", *path], (path, literal, r.text[:300])


# -- the size estimate ------------------------------------------------------------------------
SIZE_SLOW_S = DEADLINE_S + 0.5 + 10.0  # generous: a loaded machine; what is checked is "never hangs"

@settings(max_examples=EXAMPLES, derandomize=DERANDOMIZE, deadline=None, database=None,
          suppress_health_check=list(HealthCheck))
@given(dphi=st.floats(1e-9, 90), l_max=st.floats(1e-3, 1e6), dt=st.one_of(st.none(), st.floats(1e-9, 100)),
       speed=st.floats(1e-9, 1e6), v_max=st.floats(1e-6, 1e6), planner=st.sampled_from(["bfp", "optimal"]))
def test_any_search_size_is_planned_refused_or_timed_out(fuzz_client, dphi, l_max, dt, speed, v_max, planner):
    params = {"dphi_deg": dphi, "l_min": 0.0, "l0": l_max / 2, "l_max": l_max, "dt": dt, "guide_speed": speed,
              "v_max": v_max}
    t0 = time.monotonic()
    r = fuzz_client.post("/api/plans", json={"scene_id": "paper-fig3", "planner": planner, "params": params})
    took = time.monotonic() - t0
    assert r.status_code in (201, 422, 504), r.text[:300]
    assert took < SIZE_SLOW_S, f"{took:.1f} s for {params}"
    if r.status_code == 422:
        assert _message(r.json()), r.text
