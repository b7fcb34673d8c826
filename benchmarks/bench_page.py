"""Slider change -> new plan drawn, in headless Chromium on the 515-step paper case (paper-fig4).

Starts a real server (``python -m app``) on free ports, opens the page with the embedded
viewer, moves the distance-weight slider ~10 times (waiting for each plan) and writes the
median latencies to ``benchmarks/results/page.json``:

- ``page_ms``: from the slider's input event to the new plan drawn on the map (debounce,
  request, planning, response, drawing);
- ``viewer_ms``: from the same input event to the viewer reporting it shows that plan (its
  ``state`` event back on the page's event stream).
"""

from __future__ import annotations

import json
import platform
import statistics
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from tests._live_server import CHROMIUM, CHROMIUM_ARGS, start_server  # noqa: E402

OUT = ROOT / "benchmarks" / "results" / "page.json"
T = 60_000


def main(n_changes: int = 10) -> dict:
    from playwright.sync_api import sync_playwright

    with tempfile.TemporaryDirectory() as tmp:
        srv = start_server(Path(tmp) / "data")
        try:
            with sync_playwright() as p:
                browser = p.chromium.launch(executable_path=CHROMIUM, args=CHROMIUM_ARGS)
                page = browser.new_page(viewport={"width": 1280, "height": 720})
                # the page as `make run` recommends it: http://localhost:PORT/ (the viewer is then
                # named 127.0.0.1, another site, so Chromium draws the 3D view in its own process)
                page.goto(srv.base.replace("127.0.0.1", "localhost") + "/")
                page.wait_for_function("window.__camtrack && window.__camtrack.plan", timeout=T)
                page.select_option("#scene", "paper-fig4")
                page.wait_for_function("window.__camtrack.sceneId === 'paper-fig4' && window.__camtrack.plan && "
                                       "window.__camtrack.plan.samples.length === 515 && !window.__camtrack.pending",
                                       timeout=T)
                time.sleep(1.0)  # let the viewer's first scene load settle
                rows = []
                for i in range(n_changes + 1):  # the first is a warm-up
                    n = page.evaluate("window.__camtrack.marks.drawn.length")
                    page.fill("#s-distance", str(110 + 10 * i))
                    page.wait_for_function(f"window.__camtrack.marks.drawn.length > {n} && "
                                           "!window.__camtrack.pending", timeout=T)
                    d = page.evaluate("window.__camtrack.marks.drawn.slice(-1)[0]")
                    page.wait_for_function(f"window.__camtrack.marks.viewerShown['{d['id']}'] !== undefined",
                                           timeout=T)
                    shown = page.evaluate(f"window.__camtrack.marks.viewerShown['{d['id']}']")
                    plan = page.evaluate("window.__camtrack.plan")
                    rows.append({"page_ms": d["latency"], "viewer_ms": shown - (d["at"] - d["latency"]),
                                 "planning_ms": plan["stats"]["planning_ms"], "planner": plan["planner"]})
                browser.close()
        finally:
            srv.stop()
    rows = rows[1:]
    result = {
        "case": "paper-fig4 (515 steps), distance-weight slider",
        "planner": rows[-1]["planner"] if rows else None,
        "n": len(rows),
        "page_ms_median": round(statistics.median(r["page_ms"] for r in rows), 1),
        "viewer_ms_median": round(statistics.median(r["viewer_ms"] for r in rows), 1),
        "planning_ms_median": round(statistics.median(r["planning_ms"] for r in rows), 1),
        "page_ms": [round(r["page_ms"], 1) for r in rows],
        "viewer_ms": [round(r["viewer_ms"], 1) for r in rows],
        "debounce_ms": 30,
        "browser": "headless Debian chromium, SwiftShader WebGL",
        "machine": f"{platform.machine()}, {platform.python_version()}",
    }
    OUT.parent.mkdir(parents=True, exist_ok=True)
    OUT.write_text(json.dumps(result, indent=2) + "\n")
    print(f"slider -> plan drawn: page median {result['page_ms_median']} ms, viewer median "
          f"{result['viewer_ms_median']} ms (planning median {result['planning_ms_median']} ms; n={len(rows)}) "
          f"-> {OUT.relative_to(ROOT)}")
    return result


if __name__ == "__main__":
    main()
