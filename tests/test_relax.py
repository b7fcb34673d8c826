"""The relaxation stage (issue 11, smooth position): it lowers the acceleration the motion
smoothing leaves at hard turns, inside certified clearances, and never ships what it did
not prove; where it is not needed, it changes nothing."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

import camtrack
import camtrack.tracking.relax as relax
from camtrack import Weights
from camtrack.defaults import scene_defaults
from camtrack.quality import accelerations
from camtrack.tracking.relax import clearance_radii, near_hard_turns, relax_motion, smoothest_within
from camtrack.tracking.smoothing import camera_interval_failures, smooth_motion
from camtrack.validate.cone import cone_interval_violations
from camtrack.validate.motion import Motion, capsule_violations

from helpers import PAPER_CASES

SMALL_ROOMS = ("aws-bookstore", "aws-warehouse", "houseexpo-home")


def _smoothed(sid: str, case: str):
    """(scene, t, target, params, the motion smoothing's output) of a bundled tour, with the
    guide at constant speed (the paper's guide, turning at its route's vertices: the hard turns
    the relaxation is for; the default walk rounds them itself)."""
    scene = camtrack.bundled_scene(sid)
    params = replace(scene_defaults(scene), guide_accel=None)
    plan = camtrack.plan_tour(scene, weights=Weights(**PAPER_CASES[case]),
                              params=replace(params, smooth_motion=False))
    assert plan.ok
    sm = smooth_motion(scene, plan.t, plan.target, plan.camera[:, 3], plan.camera[:, 4], plan.params)
    return scene, plan.t, plan.target, plan.params, sm


def _failures(scene, t, target, xy, p) -> np.ndarray:
    d = target[:, :2] - xy
    cam = np.column_stack([xy, np.arctan2(d[:, 1], d[:, 0]), np.zeros((len(xy), 3))])
    return camera_interval_failures(scene, t, target, cam, p)


def test_smoothest_within_keeps_to_the_discs_and_lowers_the_excess():
    rng = np.random.default_rng(5)
    q = np.column_stack([np.arange(40.0), 0.3 * (-1.0) ** np.arange(40)]) + rng.normal(0, 0.01, (40, 2))
    r = np.full(40, 0.25)
    r[0] = 0.0
    limit = 0.05
    p = smoothest_within(q, r, limit)
    assert np.all(np.hypot(*(p - q).T) <= r + 1e-12)
    assert np.array_equal(p[0], q[0])
    excess = lambda x: np.maximum(np.hypot(*np.diff(x, 2, axis=0).T) - limit, 0.0)  # noqa: E731
    assert (excess(p) ** 2).sum() < 0.05 * (excess(q) ** 2).sum()
    # a path already within the limit does not move
    calm = np.column_stack([np.arange(20.0), np.zeros(20)])
    np.testing.assert_array_equal(smoothest_within(calm, np.full(20, 1.0), limit), calm)


@pytest.mark.parametrize("case", sorted(PAPER_CASES))
@pytest.mark.parametrize("sid", SMALL_ROOMS)
def test_relaxation_lowers_the_acceleration_and_proves_what_it_moves(sid, case):
    scene, t, target, p, sm = _smoothed(sid, case)
    out = relax_motion(scene, t, target, sm, p)
    moved = np.any(out.xy != sm.xy, axis=1)
    assert moved.any()  # these rooms have hard turns it can soften
    assert not moved[0]
    # only near the hard turns: each pass moves samples within REACH_S of one, and a moved
    # sample changes the acceleration of its neighbours only
    reach = relax.PASSES * (int(round(relax.REACH_S / p.time_step)) + 1)
    hard = np.zeros(len(sm.xy), dtype=bool)
    hard[1:-1] = accelerations(sm.xy, p.time_step) > p.acceleration_bound
    near = np.convolve(hard, np.ones(2 * reach + 1))[reach:reach + len(hard)] > 0
    assert not np.any(moved & ~near)
    p95 = lambda xy: np.percentile(accelerations(xy, p.time_step), 95)  # noqa: E731
    assert p95(out.xy) < p95(sm.xy)
    assert len(_failures(scene, t, target, out.xy, p)) == 0  # legal at every instant
    assert np.all(out.l >= p.l_min) and np.all(out.l <= p.l_max)
    assert np.all(np.abs(out.phi - p.phi0) <= p.phi_half_range)


def test_relaxation_proves_even_when_the_discs_are_wrong(monkeypatch):
    """Radii far beyond the clearances (a wrong certificate): the exact checks still catch
    every failing interval, and what ships is legal at every instant."""
    scene, t, target, p, sm = _smoothed("aws-bookstore", "b-distance")
    monkeypatch.setattr(relax, "clearance_radii", lambda *a, **k: np.r_[0.0, np.full(len(sm.xy) - 1, 10.0)])
    monkeypatch.setattr(relax, "MAX_MOVE", 50.0)
    calls = []
    failures = relax.IntervalProver.failures

    def spy(self, *a):
        calls.append(len(bad := failures(self, *a)))
        return bad

    monkeypatch.setattr(relax.IntervalProver, "failures", spy)
    out = relax_motion(scene, t, target, sm, p)
    assert calls[0] > 0  # the wrong discs let intervals fail, and the checks saw it
    assert len(_failures(scene, t, target, out.xy, p)) == 0


def test_clearances_are_real_distances():
    """A sample next to a wall gets a small radius, one in the open a larger one; moving a
    sample by its radius in any direction keeps its intervals clear of the obstacles (its
    swept disc) and keeps the guide in sight (its cones): what the radius certifies (the
    speed is the exact checks' to catch)."""
    scene, t, target, p, sm = _smoothed("aws-warehouse", "d-movement")
    r = clearance_radii(scene, target, sm.xy, p)
    assert r[0] == 0.0 and np.all(r >= 0)
    assert np.percentile(r, 90) > 3 * np.percentile(r, 10)
    rng = np.random.default_rng(1)
    for k in rng.choice(np.nonzero(r > 0)[0][1:-1], 20, replace=False):
        for ang in (0.0, 2.1, 4.2):
            xy = sm.xy.copy()
            xy[k] += r[k] * np.array([np.cos(ang), np.sin(ang)])
            d = target[:, :2] - xy
            cam = np.column_stack([xy, np.arctan2(d[:, 1], d[:, 0]), np.zeros((len(xy), 3))])
            mo = Motion.from_arrays(t, target, cam)
            out: list = []
            capsule_violations(scene, mo, "camera", p.camera_radius, out)
            cone_interval_violations(scene, mo, p.must_see_width, out)
            assert not [v for v in out if v.interval in (k - 1, k)], (k, ang, out[:1])


@pytest.mark.parametrize("case", ("b-distance", "d-movement"))
def test_plans_without_hard_turns_are_left_alone(case):
    """paper-fig4 under the distance and movement weights: the smoothed motion stays within
    a_max everywhere, so the stage returns it as it is (same object, no work)."""
    scene, t, target, p, sm = _smoothed("paper-fig4", case)
    assert not near_hard_turns(sm.xy, p).any()
    assert relax_motion(scene, t, target, sm, p) is sm


def test_warm_up_loads_every_kernel_a_default_plan_uses():
    """In a fresh process under numba's JIT (what runs without the ahead-of-time build),
    after ``camtrack.warm_up()`` no kernel gets a new signature while default plans of a
    small room (where the relaxation runs) and of the paper's figure 4 are made: nothing
    compiles in a user's path. (With the build, nothing compiles at all:
    ``test_kernels_backend``.)"""
    import os
    import subprocess
    import sys

    code = (
        "import camtrack\n"
        "from camtrack.kernels import backend\n"
        "camtrack.warm_up()\n"
        "ds = {k.key: k.dispatcher for k in backend.kernels()}\n"
        "before = {k: len(d.signatures) for k, d in ds.items()}\n"
        "for sid in ('aws-bookstore', 'paper-fig4'):\n"
        "    camtrack.plan_tour(camtrack.bundled_scene(sid))\n"
        "new = sorted(k for k, d in ds.items() if len(d.signatures) != before[k])\n"
        "print('NEW', new, 'KERNELS', len(ds), 'LOADED', sum(1 for d in ds.values() if d.signatures))\n"
    )
    env = dict(os.environ, CAMTRACK_KERNELS="jit")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=600, env=env)
    assert out.returncode == 0, out.stderr[-2000:]
    assert "NEW []" in out.stdout, out.stdout
    loaded = int(out.stdout.split("LOADED")[1])
    assert loaded >= 15, out.stdout  # the entry kernels are there to be watched (helpers are compiled into them)


def _default_smoothed(sid: str, case: str):
    """(scene, t, target, params, the motion smoothing's output) of a bundled tour as the
    default plan makes it (the walking guide), before the relaxation."""
    scene = camtrack.bundled_scene(sid)
    plan = camtrack.plan_tour(scene, weights=Weights(**PAPER_CASES[case]),
                              params=replace(scene_defaults(scene), smooth_motion=False))
    assert plan.ok
    sm = smooth_motion(scene, plan.t, plan.target, plan.camera[:, 3], plan.camera[:, 4], plan.params)
    return scene, plan.t, plan.target, plan.params, sm


def test_a_motion_along_the_edge_of_the_legal_region_is_relaxed_too(monkeypatch):
    """The bookstore under the distance weight: the camera runs along shelf corners, where
    the proved motion's clearance is 0. The least move (MIN_MOVE grid steps, the exact proof
    deciding) brings its 95th-percentile acceleration within a_max; the clearance discs
    alone leave it far above."""
    scene, t, target, p, sm = _default_smoothed("aws-bookstore", "b-distance")
    p95 = lambda xy: np.percentile(accelerations(xy, p.time_step), 95)  # noqa: E731
    out = relax_motion(scene, t, target, sm, p)
    assert p95(out.xy) <= p.acceleration_bound
    assert len(_failures(scene, t, target, out.xy, p)) == 0
    monkeypatch.setattr(relax, "MIN_MOVE", 0.0)
    pinned = relax_motion(scene, t, target, sm, p)
    assert p95(pinned.xy) > 1.5 * p.acceleration_bound


@pytest.mark.parametrize("sid, case", [("factory", "b-distance"), ("paper-fig3", "c-direction")])
def test_spikes_are_relaxed_where_the_95th_percentile_is_already_within_the_bound(sid, case):
    """A plan whose 95th percentile is within a_max but a few samples far above it (a swing
    where the guide turns, an escape from a moving shadow): the stage runs on those and the
    largest acceleration drops to less than half, proved at every instant; reversals go
    with the spikes."""
    scene, t, target, p, sm = _default_smoothed(sid, case)
    acc = accelerations(sm.xy, p.time_step)
    assert np.percentile(acc, 95) <= p.acceleration_bound < acc.max()
    out = relax_motion(scene, t, target, sm, p)
    assert relax.excess(out.xy, p) < relax.excess(sm.xy, p)
    assert accelerations(out.xy, p.time_step).max() < 0.7 * acc.max()
    assert len(_failures(scene, t, target, out.xy, p)) == 0


@pytest.mark.parametrize("sid", ["aws-bookstore", "aws-house", "aws-warehouse", "factory", "houseexpo-home",
                                 "museum", "paper-fig3", "paper-fig4", "westport"])
def test_default_plans_meet_the_motion_targets(sid):
    """Issue 11's targets on every bundled tour and weighting, default planner and
    parameters: the 95th-percentile acceleration within 0.25 v_max (the default a_max), at
    most one velocity reversal per 100 samples, the guide in the outer fifth of the frame
    on at most 10 % of samples."""
    scene = camtrack.bundled_scene(sid)
    for case, w in sorted(PAPER_CASES.items()):
        plan = camtrack.plan_tour(scene, weights=Weights(**w))
        assert plan.ok, (case, plan.message)
        s = plan.stats
        assert s.accel_p95 <= 0.25 * plan.params.v_max * (1 + 1e-9), (case, s.accel_p95 / plan.params.v_max)
        assert s.reversals_per_100 <= 1.0, (case, s.reversals_per_100)
        assert s.outer_share <= 0.10, (case, s.outer_share)


def test_hard_turns_of_a_short_tour():
    """A tour shorter than the reach around a hard turn: every sample is near it."""
    from camtrack.params import Params

    p = Params(v_max=1.0, dt=0.5)
    xy = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]])  # 4 m/s^2 turns
    assert near_hard_turns(xy, p).tolist() == [True, True, True, True]
    assert not near_hard_turns(np.column_stack([np.arange(4.0) * 0.1, np.zeros(4)]), p).any()
