"""The continuous-time validator is fast enough for the planners' repair step: a valid
515-step plan of paper-fig4 (70 obstacles) in 25 ms, 2,000 steps of westport (73
obstacles) in 100 ms; tested with a generous bound (10x) since the machine is shared
(``benchmarks/bench_validate.py`` prints the medians)."""

from __future__ import annotations

import statistics
import time
from dataclasses import replace

import numpy as np

import camtrack
from camtrack import Params, Weights
from camtrack.defaults import scene_defaults
from camtrack.validate import interval_violations, validate_plan


def _stricter(p: Params) -> Params:
    return replace(p, l_min=p.l_min * 1.01 + 0.01, fov_half_angle_deg=p.fov_half_angle_deg - 1.0,
                   camera_radius=p.camera_radius * 1.4 + 0.1, guide_radius=p.guide_radius * 1.3,
                   must_see_width=p.must_see_width * 1.2)


def _median_ms(fn, runs: int = 5) -> float:
    fn()
    times = []
    for _ in range(runs):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times) * 1e3


def test_paper_fig4_515_steps_within_25_ms_times_10():
    scene = camtrack.bundled_scene("paper-fig4")
    limits = scene_defaults(scene)
    plan = camtrack.plan_tour(scene, weights=Weights(), params=_stricter(limits))
    assert plan.n == 515 and len(scene.obstacles) == 70
    report = validate_plan(scene, plan, limits)
    ms = _median_ms(lambda: validate_plan(scene, plan, limits))
    iv = _median_ms(lambda: interval_violations(scene, plan.t, plan.target, plan.camera, limits))
    assert ms <= 250 and iv <= 250, (ms, iv, report.summary())


def test_westport_2000_steps_within_100_ms_times_10():
    scene = camtrack.bundled_scene("westport")
    limits = scene_defaults(scene)
    w = scene.tour.waypoints.tolist()
    loop = w + w[::-1][1:]
    plan = camtrack.plan_tour(scene, waypoints=np.array(loop + loop[1:] * 8), weights=Weights(direction=100, distance=0),
                              params=_stricter(limits))
    assert plan.n >= 2000 and len(scene.obstacles) == 73
    t, target, camera = plan.t[:2000], plan.target[:2000], plan.camera[:2000]
    iv = _median_ms(lambda: interval_violations(scene, t, target, camera, limits))
    assert iv <= 1000, iv
