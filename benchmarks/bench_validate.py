"""The continuous-time validator's speed: ``validate_plan`` (samples and every instant
between them) and ``interval_violations`` (the intervals alone, the planners' repair step)
on a valid 515-step plan of ``paper-fig4`` (70 obstacles) and a valid 2,000-step plan of
``westport`` (73 obstacles). Targets: 25 ms and 100 ms. Prints medians.

The plans are planned under slightly stricter limits than the scene's (a margin the
planners do not keep yet) and validated against the scene's own, so that they are valid.

    .venv/bin/python benchmarks/bench_validate.py [--runs 21]
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from dataclasses import replace
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

import camtrack  # noqa: E402
from camtrack import Params, Weights  # noqa: E402
from camtrack.defaults import scene_defaults  # noqa: E402
from camtrack.validate import interval_violations, validate_plan  # noqa: E402


def stricter(p: Params) -> Params:
    """The limits with a margin: what a plan made under them keeps between samples."""
    return replace(p, l_min=p.l_min * 1.01 + 0.01, fov_half_angle_deg=p.fov_half_angle_deg - 1.0,
                   camera_radius=p.camera_radius * 1.4 + 0.1, guide_radius=p.guide_radius * 1.3,
                   must_see_width=p.must_see_width * 1.2)


def cases() -> list[tuple[str, camtrack.Scene, camtrack.Plan, Params, int]]:
    """(name, scene, plan, limits, steps to check) of the two benchmark cases."""
    fig4 = camtrack.bundled_scene("paper-fig4")
    limits = scene_defaults(fig4)
    plan4 = camtrack.plan_tour(fig4, weights=Weights(), params=stricter(limits))
    west = camtrack.bundled_scene("westport")
    wlimits = scene_defaults(west)
    w = west.tour.waypoints.tolist()
    loop = w + w[::-1][1:]
    tour = loop + loop[1:] * 8
    planw = camtrack.plan_tour(west, waypoints=np.array(tour), weights=Weights(direction=100, distance=0),
                               params=stricter(wlimits))
    return [("paper-fig4", fig4, plan4, limits, plan4.n), ("westport", west, planw, wlimits, 2000)]


def median_ms(fn, runs: int) -> float:
    fn()
    times = []
    for _ in range(runs):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times) * 1e3


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=21)
    args = ap.parse_args(argv)
    print(f"{'case':12s} {'steps':>6s} {'obstacles':>9s} {'valid':>6s} {'validate_plan ms':>17s} "
          f"{'interval_violations ms':>23s}")
    for name, scene, plan, limits, steps in cases():
        t, tg, cm = plan.t[:steps], plan.target[:steps], plan.camera[:steps]
        part = replace(plan, t=t, target=tg, camera=cm, status="ok" if steps == plan.n else "infeasible")
        report = validate_plan(scene, part, limits)
        vp = median_ms(lambda: validate_plan(scene, part, limits), args.runs)
        iv = median_ms(lambda: interval_violations(scene, t, tg, cm, limits), args.runs)
        print(f"{name:12s} {len(t):6d} {len(scene.obstacles):9d} {str(report.ok):>6s} {vp:17.1f} {iv:23.1f}")
        if not report.ok:
            print("  " + report.summary().replace("\n", "\n  "))
    return 0


if __name__ == "__main__":
    sys.exit(main())
