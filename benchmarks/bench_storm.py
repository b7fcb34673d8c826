"""Replan storm benchmark (issue 6 section 7): 100 weight changes in 2 s from one page, 10 viewers.

Starts a real server (``python -m app``) on free ports, opens the page in headless Chromium
on paper-fig4 (515 steps), connects ten raw viser websocket clients, and fires the storm of
``tests/test_replan_storm.py`` twice: ``bursts`` (20 bursts of 5 inputs; each burst ends past
the page's 60 ms debounce, so ~20 superseding plan requests) and ``even`` (one input every
20 ms; the debounce absorbs them). For each it prints ``GET /api/health`` latency
p50 / p95 / p99 / max (polled every 50 ms) and the time from the last change to the last
plan drawn on the page, shown in the viewer, and named in all ten viser clients, and writes
``benchmarks/results/storm.json``.
"""

from __future__ import annotations

import json
import math
import platform
import statistics
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from tests._live_server import CHROMIUM, CHROMIUM_ARGS, start_server, wait_for  # noqa: E402
from tests.test_replan_storm import ViserCrowd, open_paper_fig4, run_storm, storm_schedule  # noqa: E402

OUT = ROOT / "benchmarks" / "results" / "storm.json"


def pct(values: list[float], p: float) -> float:
    v = sorted(values)
    return v[min(len(v) - 1, math.ceil(p * len(v)) - 1)]


def main(rounds: int = 2) -> dict:
    from playwright.sync_api import sync_playwright

    results: dict = {"machine": {"python": platform.python_version(), "platform": platform.platform()},
                     "viewer_clients": 10, "changes": 100, "span_s": 2.0, "runs": {}}
    with tempfile.TemporaryDirectory() as tmp:
        srv = start_server(Path(tmp) / "data")
        try:
            with sync_playwright() as p:
                browser = p.chromium.launch(executable_path=CHROMIUM, args=CHROMIUM_ARGS)
                page, errors = open_paper_fig4(browser, srv)
                with ViserCrowd(srv.viewer_port, 10) as crowd:
                    wait_for(lambda: all(w.plan_id for w in crowd.watchers), 60, what="the viser clients")
                    for pattern in ("bursts", "even"):
                        runs = []
                        for _ in range(rounds):
                            # restart from the defaults so every storm's values are new
                            page.evaluate("""() => { for (const [k, v] of [['distance', 100], ['direction', 0]]) {
                                const el = document.getElementById(`s-${k}`); el.value = String(v);
                                el.dispatchEvent(new Event('input', { bubbles: true })); } }""")
                            wait_for(lambda: page.evaluate("!window.__camtrack.pending && "
                                                           "window.__camtrack.plan.weights.distance === 100 && "
                                                           "window.__camtrack.plan.weights.direction === 0"),
                                     60, what="the page to settle")
                            time.sleep(0.5)
                            runs.append(run_storm(page, srv, crowd, storm_schedule(pattern)))
                        lat = [x for r in runs for x in r["latencies_ms"]]
                        out = {
                            "health_ms": {"n": len(lat), "p50": pct(lat, 0.50), "p95": pct(lat, 0.95),
                                          "p99": pct(lat, 0.99), "max": max(lat)},
                            "health_failures": sum(len(r["health_failures"]) for r in runs),
                            "plan_requests": [r["requests"]["plans"] for r in runs],
                            "viewer_shows": [r["requests"]["show"] for r in runs],
                            "last_change_to_page_ms": [round(r["page_converge_ms"]) for r in runs],
                            "last_change_to_viewer_state_ms": [round(r["viewer_state_converge_ms"]) for r in runs],
                            "last_change_to_all_viser_clients_ms": [round(max(r["viser_converge_ms"])) for r in runs],
                            "plans_each_viser_client_saw": [max(r["viser_plans_seen"]) for r in runs],
                            "all_clients_on_last_plan": all(not r["stale_after"] and all(r["viser_paths_match"])
                                                            for r in runs),
                        }
                        results["runs"][pattern] = out
                        h = out["health_ms"]
                        print(f"storm ({pattern}, {rounds} runs): plan requests {out['plan_requests']}, viewer shows "
                              f"{out['viewer_shows']}; /api/health p50 {h['p50']:.1f} p95 {h['p95']:.1f} "
                              f"p99 {h['p99']:.1f} max {h['max']:.1f} ms ({h['n']} polls)")
                        print(f"  last change -> page {out['last_change_to_page_ms']} ms, viewer state "
                              f"{out['last_change_to_viewer_state_ms']} ms, all 10 viser clients "
                              f"{out['last_change_to_all_viser_clients_ms']} ms; every client on the last plan: "
                              f"{out['all_clients_on_last_plan']}")
                results["page_errors"] = errors
                page.close()
                browser.close()
        finally:
            srv.stop()
    results["median_last_change_to_all_ms"] = statistics.median(
        v for r in results["runs"].values() for v in r["last_change_to_all_viser_clients_ms"])
    OUT.parent.mkdir(parents=True, exist_ok=True)
    OUT.write_text(json.dumps(results, indent=2) + "\n")
    print(f"wrote {OUT.relative_to(ROOT)}")
    return results


if __name__ == "__main__":
    main()
