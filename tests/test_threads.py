"""Planning one scene from several threads at once: no crash, and the same plans as in series.

GEOS prepared geometries must not be queried from two threads at once; the scene gives each
thread its own prepared copy, which is what lets the service's workers share scenes.
"""

from __future__ import annotations

from concurrent.futures import ThreadPoolExecutor

import numpy as np

from camtrack import Scene, Weights, bundled_scene, plan_tour


def test_threads_share_a_scene_and_agree_with_serial_plans():
    doc = bundled_scene("museum").to_dict()
    scene = Scene.from_dict(doc)  # a fresh scene: nothing prepared or cached yet
    jobs = [(w, planner) for w in (Weights(distance=100), Weights(distance=0, direction=100))
            for planner in ("bfp", "optimal")] * 2
    with ThreadPoolExecutor(max_workers=4) as pool:
        together = list(pool.map(lambda job: plan_tour(scene, weights=job[0], planner=job[1]), jobs))
    serial = Scene.from_dict(doc)
    for (w, planner), plan in zip(jobs, together):
        alone = plan_tour(serial, weights=w, planner=planner)
        assert plan.status == alone.status == "ok"
        assert np.array_equal(plan.camera, alone.camera) and plan.stats.cost == alone.stats.cost
