"""The interval verdicts the motion smoothing and relaxation keep (camtrack.tracking.smoothing.
INTERVALS): an interval checked before, to the bit, gets the verdict it got, and only new
intervals are checked; the answers are those of checking everything afresh."""

from __future__ import annotations

import numpy as np

import camtrack
import camtrack.tracking.smoothing as smoothing
from camtrack import Weights
from camtrack.tracking.smoothing import camera_interval_failures, forget_interval_verdicts

from helpers import PAPER_CASES


def _motion(sid: str):
    scene = camtrack.bundled_scene(sid)
    plan = camtrack.plan_tour(scene, weights=Weights(**PAPER_CASES["c-direction"]))
    assert plan.ok
    return scene, plan


def _jiggled(plan, rng, n_moved: int, scale: float) -> np.ndarray:
    """The plan's camera with ``n_moved`` random samples moved by up to ``scale``: some of
    their intervals fail (cut a wall, lose the guide, pass v_max)."""
    cam = plan.camera.copy()
    k = rng.choice(np.arange(1, plan.n), n_moved, replace=False)
    cam[k, :2] += rng.uniform(-scale, scale, (n_moved, 2))
    d = plan.target[:, :2] - cam[:, :2]
    cam[:, 2] = np.arctan2(d[:, 1], d[:, 0])
    return cam


def test_kept_verdicts_are_the_fresh_ones_and_only_new_intervals_are_checked(monkeypatch):
    scene, plan = _motion("aws-bookstore")
    p = plan.params
    asked = []
    fresh_check = smoothing._failures

    def spy(scene_, full, k, p_):
        asked.append(len(k))
        return fresh_check(scene_, full, k, p_)

    monkeypatch.setattr(smoothing, "_failures", spy)
    rng = np.random.default_rng(4)
    forget_interval_verdicts()
    cams = [_jiggled(plan, rng, 12, 1.5) for _ in range(4)]
    n_failed = 0
    for cam in cams + cams:  # each motion twice: the second time all from the store
        kept = camera_interval_failures(scene, plan.t, plan.target, cam, p)
        forget_interval_verdicts()
        fresh = camera_interval_failures(scene, plan.t, plan.target, cam, p)
        np.testing.assert_array_equal(kept, fresh)
        n_failed += len(fresh)
    assert n_failed > 0  # the jiggles made failing intervals: the verdicts kept include failures
    # the first motion checked everything; the kept store (forgotten after each kept call
    # here) answered the unchanged intervals of the next ones without checking them
    forget_interval_verdicts()
    asked.clear()
    camera_interval_failures(scene, plan.t, plan.target, cams[0], p)
    camera_interval_failures(scene, plan.t, plan.target, cams[1], p)
    assert asked[0] == plan.n - 1 and asked[1] <= 4 * 12  # only intervals touching a sample moved in one of them
    asked.clear()
    some = camera_interval_failures(scene, plan.t, plan.target, cams[1], p, np.arange(10, 40))
    assert asked == []  # all kept
    full = camera_interval_failures(scene, plan.t, plan.target, cams[1], p)
    np.testing.assert_array_equal(some, full[(full >= 10) & (full < 40)])


def test_other_limits_are_other_verdicts():
    """A camera radius that makes an interval fail: its verdict is not taken from the store
    of the radius it passed with."""
    from dataclasses import replace

    scene, plan = _motion("aws-bookstore")
    forget_interval_verdicts()
    ok = camera_interval_failures(scene, plan.t, plan.target, plan.camera, plan.params)
    assert len(ok) == 0  # a valid plan
    fat = camera_interval_failures(scene, plan.t, plan.target, plan.camera, replace(plan.params, camera_radius=1.5))
    assert len(fat) > 0
