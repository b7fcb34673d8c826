"""Schemathesis over the app's own OpenAPI document, in process (ASGI transport).

Every operation gets ``CAMTRACK_FUZZ_EXAMPLES`` generated requests (25 in ``make test``,
derandomized so a run is repeatable; ``make fuzz`` raises it). Passing means: no 5xx, the
status code and body conform to the documented responses, and every 4xx carries a
message that says what is wrong.
"""

from __future__ import annotations

import os
import time
from pathlib import Path

import pytest
import schemathesis
from hypothesis import HealthCheck, settings
from schemathesis.checks import (content_type_conformance, not_a_server_error, response_schema_conformance,
                                 status_code_conformance)

from app.config import Settings
from app.main import create_app

EXAMPLES = int(os.environ.get("CAMTRACK_FUZZ_EXAMPLES", "25"))
DERANDOMIZE = os.environ.get("CAMTRACK_FUZZ_RANDOM", "") == ""
DEADLINE_S = 1.0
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
