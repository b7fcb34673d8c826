"""Real layout maps with no parameters: per map of ``tests/data`` (ROS, MovingAI with
``.scen``, HouseExpo, GeoJSON, IMDF, the USC coverage benchmark) the import time, the
time of a plan request for its tour (the importer's own, else one across the map; see
``tests/_real_maps.py``) with no parameters, as the CLI and the API plan it (a default that
cannot follow the tour fitted, an infeasible answer's suggestion searched), the status and
the plan's size.
Targets: median plan at most 200 ms, worst at most 2 s. Each time is the median of
``--runs`` runs, after a warm-up (the kernels compile on first use). Writes a table to
stdout and ``benchmarks/results/maps.json``.

    .venv/bin/python benchmarks/bench_maps.py [--runs 3]
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT / "tests"))

from _real_maps import MAPS, load, tour  # noqa: E402

import camtrack  # noqa: E402
from camtrack.planner import forget_shared_work  # noqa: E402
from camtrack.request import PlanRequest  # noqa: E402

TARGET_MEDIAN_MS = 200.0
TARGET_WORST_MS = 2000.0


def bench_map(name: str, runs: int) -> dict:
    """Import and plan map ``name`` ``runs`` times; medians in ms."""
    imports, plans = [], []
    for _ in range(runs):
        t0 = time.perf_counter()
        scene = load(name)
        imports.append((time.perf_counter() - t0) * 1e3)
        wps = tour(scene)
        forget_shared_work()  # every run does all its work
        t0 = time.perf_counter()
        # the user's path (the CLI's and the API's): defaults that cannot follow are fitted,
        # an infeasible answer searches its suggestion; all of it is timed
        plan = PlanRequest.from_dict({"scene": scene.to_dict(), "waypoints": wps.tolist()},
                                     scene_lookup=lambda _: None).run()
        plans.append((time.perf_counter() - t0) * 1e3)
    status = "fitted" if plan.ok and plan.fitted else plan.status
    return {"map": name, "units": scene.units, "size": f"{scene.width:.4g} x {scene.height:.4g}",
            "obstacles": len(scene.obstacles), "import_ms": statistics.median(imports),
            "plan_ms": statistics.median(plans), "status": status, "samples": plan.n,
            "fitted": [f"{f['param']} {f['default']:g} -> {f['value']:g}" for f in plan.fitted],
            "expected": MAPS[name][2]}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=3)
    ap.add_argument("--out", default=str(ROOT / "benchmarks" / "results" / "maps.json"))
    args = ap.parse_args(argv)
    camtrack.warm_up()
    rows = [bench_map(name, args.runs) for name in MAPS]
    print(f"| map | units | size | obstacles | import ms | plan ms | status | samples |")
    print("| --- | --- | --- | ---: | ---: | ---: | --- | ---: |")
    for r in rows:
        status = f"ok, {', '.join(r['fitted'])} fitted" if r["fitted"] else r["status"]
        print(f"| {r['map']} | {r['units']} | {r['size']} | {r['obstacles']} | {r['import_ms']:.1f} | "
              f"{r['plan_ms']:.1f} | {status} | {r['samples']} |")
    plan_ms = [r["plan_ms"] for r in rows]
    med, worst = statistics.median(plan_ms), max(plan_ms)
    ok = sum(r["status"] == "ok" for r in rows)
    fitted = sum(r["status"] == "fitted" for r in rows)
    print(f"\nplan (the whole request): median {med:.1f} ms (target <= {TARGET_MEDIAN_MS:g}), worst {worst:.1f} ms "
          f"(target <= {TARGET_WORST_MS:g}); {ok} of {len(rows)} ok with the defaults, {fitted} ok with a default "
          f"fitted, the rest infeasible; as expected: {all(r['status'] == r['expected'] for r in rows)}")
    Path(args.out).write_text(json.dumps({"rows": rows, "median_plan_ms": med, "worst_plan_ms": worst,
                                          "targets": {"median_plan_ms": TARGET_MEDIAN_MS,
                                                      "worst_plan_ms": TARGET_WORST_MS}}, indent=1) + "\n")
    return 0 if med <= TARGET_MEDIAN_MS and worst <= TARGET_WORST_MS else 1


if __name__ == "__main__":
    sys.exit(main())
