"""A short load run in the suite: 10 clients for 5 s against a real uvicorn; no errors
(503 + Retry-After is back-pressure, retried) and no lost plans. ``make bench`` runs the
long one (benchmarks/load_test.py: 50 clients, 60 s)."""

from __future__ import annotations

import sys
from pathlib import Path

from _servers import Server

sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "benchmarks"))
from load_test import run_load  # noqa: E402


def test_short_load_has_no_errors_and_loses_no_plans(tmp_path):
    with Server(tmp_path / "data") as server:
        report = run_load(server.base, clients=10, duration=8.0, max_requests=2000)
    assert report["errors"] == 0, report["error_samples"]
    assert report["plans_lost"] == 0, report["lost_samples"]
    assert report["plans_created"] >= 5 and report["latency"]["get"]["n"] >= 5
    assert report["latency"]["get"]["p95_ms"] < 2000
    print(f"\nshort load: {report['throughput_rps']} req/s, p50/p95/p99 {report['latency']['all']['p50_ms']}/"
          f"{report['latency']['all']['p95_ms']}/{report['latency']['all']['p99_ms']} ms, "
          f"{report['busy_503_retried']} x 503 retried, {report['plans_created']} plans, none lost")
