"""Section 2 of issue 3: the optimal (dynamic-programming) planner against BFP."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from _random_problems import SMALL, random_problem
from camtrack.bundled import bundled_scene
from camtrack.cost import CostModel
from camtrack.optimal import optimal_search
from camtrack.params import Params, Weights
from camtrack.planner import plan_tour, track
from camtrack.space import TrackingSpace
from camtrack.tracking import best_first_search
from camtrack.validate import validate_plan
from camtrack.validity import MotionChecker, ValidityChecker

WEIGHTS = [Weights(distance=100), Weights(distance=0, direction=100), Weights(distance=0, movement=100),
           Weights(distance=30, direction=20, movement=50)]
SETTINGS = settings(max_examples=30, deadline=None, suppress_health_check=[HealthCheck.too_slow])


def _searches(scene, traj, params, weights, start=None):
    space = TrackingSpace(traj, params)
    checker = ValidityChecker(scene, space, mode="table")
    motion = MotionChecker(space)
    cost = CostModel(weights, params, space.n_t)
    bfp = best_first_search(space, checker, motion, cost, start=start)
    opt = optimal_search(space, checker, motion, cost, start=start)
    return space, cost, bfp, opt


def _cost(space, cost, res):
    ks = np.arange(len(res.phi))
    return cost.path_cost(res.phi, res.l, space.camera_xy(ks, res.phi, res.l))


def _assert_feasible_path(space, checker_scene, res, motion_limit):
    """Every node legal (exact compute) and every step within the speed bound."""
    chk = ValidityChecker(checker_scene, space)
    ks = np.arange(len(res.phi))
    assert np.all(chk.compute(ks[1:], res.phi[1:], res.l[1:]) == 0)
    cam = space.camera_xy(ks, res.phi, res.l)
    assert np.all(np.hypot(*np.diff(cam, axis=0).T) <= motion_limit)


@SETTINGS
@given(seed=st.integers(0, 2**31 - 1), n_obs=st.integers(0, 14), w=st.sampled_from(WEIGHTS),
       given_start=st.booleans())
def test_optimal_cost_at_most_bfp(seed, n_obs, w, given_start):
    scene, traj = random_problem(seed, n_obstacles=n_obs)
    start = (0.1, 7.3) if given_start else None
    space, cost, bfp, opt = _searches(scene, traj, SMALL, w, start)
    if bfp.status == "ok":  # optimal is complete over the grid: it finds one too
        assert opt.status == "ok"
    if opt.status == "ok":
        assert len(opt.phi) == traj.n
        _assert_feasible_path(space, scene, opt, MotionChecker(space).limit)
        c_opt = _cost(space, cost, opt)
        assert c_opt == pytest.approx(opt.extra["optimal_cost"], rel=1e-9, abs=1e-9)
        if bfp.status == "ok":
            c_bfp = _cost(space, cost, bfp)
            assert c_opt <= c_bfp + 1e-9 * max(1.0, abs(c_bfp))
    else:
        assert opt.failure is not None and opt.failure.time_index >= 1 or len(opt.phi) == 0


@SETTINGS
@given(seed=st.integers(0, 2**31 - 1), n_obs=st.integers(0, 20), w=st.sampled_from(WEIGHTS))
def test_feasible_iff_bfp_when_speed_never_binds(seed, n_obs, w):
    # With a speed bound no grid move can exceed, legality is a property of nodes alone and
    # BFP (visited-on-generation) is complete too: both find a path or neither does.
    params = replace(SMALL, v_max=1000.0)
    scene, traj = random_problem(seed, n_obstacles=n_obs)
    space, cost, bfp, opt = _searches(scene, traj, params, w)
    assert (bfp.status == "ok") == (opt.status == "ok")
    if opt.status != "ok":
        # Both stop at the same first unreachable slice (the reachable sets are the same).
        assert opt.failure.time_index == bfp.failure.time_index


def test_infeasible_reports_prefix_and_reasons():
    # A wall across the whole workspace hides the target from every configuration.
    from camtrack.scene import Scene
    from camtrack.space import TargetTrajectory

    scene = Scene.from_dict({"name": "wall", "bounds": [0, 0, 60, 60], "obstacles": [
        {"id": "w", "polygon": [[0, 40], [60, 40], [60, 41], [0, 41]], "blocks": "view"}]})
    n = 40
    xy = np.column_stack([np.full(n, 30.0), np.linspace(20, 48, n)])  # walks through the view-only wall
    traj = TargetTrajectory(0.5 * np.arange(n), xy, np.full(n, np.pi / 2))
    space, cost, bfp, opt = _searches(scene, traj, SMALL, Weights())
    assert opt.status == "infeasible" and bfp.status == "infeasible"
    f = opt.failure
    assert 0 < f.time_index < n and len(opt.phi) == f.time_index
    assert f.reasons["occlusion"] > 0 and "time step" in f.message
    _assert_feasible_path(space, scene, opt, MotionChecker(space).limit)


def test_timeout_and_progress():
    scene, traj = random_problem(3, n_obstacles=0, n_steps=80)
    space = TrackingSpace(traj, SMALL)
    chk = ValidityChecker(scene, space, mode="table")
    res = optimal_search(space, chk, MotionChecker(space), CostModel(Weights(), SMALL, space.n_t), deadline=0.0)
    assert res.status == "timeout" and res.failure is not None
    seen = []
    res = optimal_search(space, chk, MotionChecker(space), CostModel(Weights(), SMALL, space.n_t), progress=seen.append)
    assert res.status == "ok" and seen and seen[-1] == 1.0 and all(0 <= x <= 1 for x in seen)


def test_rejects_bad_input():
    scene, traj = random_problem(1)
    space = TrackingSpace(traj, SMALL)
    chk = ValidityChecker(scene, space)
    args = (space, chk, MotionChecker(space), CostModel(Weights(), SMALL, space.n_t))
    with pytest.raises(ValueError):
        optimal_search(*args, start=(float("nan"), 8.0))
    with pytest.raises(ValueError):
        optimal_search(*args, block=0)


@pytest.mark.parametrize("sid", ["paper-fig3", "paper-fig4"])
def test_optimal_plans_validate_and_never_cost_more(sid):
    scene = bundled_scene(sid)
    for w in WEIGHTS[:3]:
        opt = plan_tour(scene, weights=w, planner="optimal")
        assert opt.status == "ok"
        rep = validate_plan(scene, opt)
        assert rep.ok, rep.summary()
        # smoothing never raises the cost: the smoothed optimal plan is at most the raw optimum
        raw = plan_tour(scene, weights=w, planner="optimal", params=replace(Params(), smoothing=False))
        assert opt.stats.cost <= raw.stats.cost + 1e-9 * max(1.0, raw.stats.cost)
        bfp_raw = plan_tour(scene, weights=w, planner="bfp", params=replace(Params(), smoothing=False))
        assert raw.stats.cost <= bfp_raw.stats.cost + 1e-9 * max(1.0, bfp_raw.stats.cost)


@SETTINGS
@given(seed=st.integers(0, 2**31 - 1), n_obs=st.integers(0, 10), planner=st.sampled_from(["bfp", "optimal"]))
def test_ok_plans_pass_exact_validator_on_random_problems(seed, n_obs, planner):
    scene, traj = random_problem(seed, n_obstacles=n_obs)
    res, camera, stats = track(scene, traj, weights=Weights(distance=50, movement=50), params=SMALL, planner=planner)
    if res.status == "ok":
        ks = np.arange(len(res.phi))
        _assert_feasible_path(TrackingSpace(traj, SMALL), scene, res, MotionChecker(TrackingSpace(traj, SMALL)).limit)
        assert np.all(np.abs(camera[:, 5]) <= SMALL.fov_half_angle + 1e-9)
        assert len(ks) == traj.n


@SETTINGS
@given(seed=st.integers(0, 2**31 - 1), n_obs=st.integers(0, 20), w=st.sampled_from(WEIGHTS))
def test_feasible_iff_bfp(seed, n_obs, w):
    # BFP keeps every legal start in OPEN and does not mark speed-only rejections visited,
    # so it is complete over the grid, like the DP: both find a path or neither does.
    scene, traj = random_problem(seed, n_obstacles=n_obs)
    _, _, bfp, opt = _searches(scene, traj, SMALL, w)
    assert (bfp.status == "ok") == (opt.status == "ok")
