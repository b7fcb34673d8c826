"""Section 2 of issue 3: the optimal (dynamic-programming) planner against BFP."""

from __future__ import annotations

from dataclasses import replace

import time

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from _random_problems import SMALL, random_problem
import camtrack
from camtrack.bundled import bundled_scene
from camtrack.params import Params, Weights
from camtrack.scene import Scene
from camtrack.planner import plan_tour, track
from camtrack.tracking import (NEIGHBOUR_OFFSETS, CostModel, ExactChecker, Reason, TargetTrajectory, TrackingProblem,
                               best_first_search, optimal_search)
from camtrack.tracking.proof import proved_search
from camtrack.validate import validate_plan

WEIGHTS = [Weights(distance=100), Weights(distance=0, direction=100), Weights(distance=0, movement=100),
           Weights(distance=30, direction=20, movement=50)]
SETTINGS = settings(max_examples=30, deadline=None, suppress_health_check=[HealthCheck.too_slow])


def _searches(scene, traj, params, weights, start=None, *, rounds=None):
    """Both planners with their paths proved between samples (as plan_tour runs them);
    ``rounds`` receives the optimal search's proof rounds."""
    problem = TrackingProblem.build(scene, traj, params, weights, legality="table")
    bfp, _ = proved_search(problem, lambda fb: best_first_search(problem, start=start, forbidden=fb), start=start)
    opt, proof = proved_search(problem, lambda fb: optimal_search(problem, start=start, forbidden=fb), start=start)
    if rounds is not None:
        rounds.append(proof.rounds)
    return problem, bfp, opt


def _keeps_l_min(sp, k, src_pos, dst_pos):
    """Whether the view distance stays >= l_min (less 1e-10) between samples k - 1 and k
    under linear interpolation: the minimum of |D(tau)|, D linear (camera - guide)."""
    d0 = src_pos - sp.trajectory.xy[k - 1]
    v = (dst_pos - sp.trajectory.xy[k]) - d0
    vv = np.einsum("...i,...i->...", v, v)
    with np.errstate(divide="ignore", invalid="ignore"):
        tau = np.clip(np.where(vv > 0, -np.einsum("...i,...i->...", d0, v) / vv, 0.0), 0.0, 1.0)
    return np.hypot(*(d0 + tau[..., None] * v).transpose(2, 0, 1)) >= sp.params.l_min - 1e-10


def _reference_optimum(problem, start=None):
    """The least plan cost by a plain numpy DP over the same grid (an independent oracle)."""
    sp, cost, limit = problem.space, problem.cost, problem.motion.limit
    n_phi, n_l = sp.n_phi, sp.n_l
    phi_g, l_g = np.meshgrid(sp.phi, sp.l, indexing="ij")
    legal = [problem.validity.compute(k, phi_g.ravel(), l_g.ravel()).reshape(n_phi, n_l) == Reason.LEGAL
             for k in range(sp.n_t)]
    pos = [sp.camera_xy(k, phi_g, l_g) for k in range(sp.n_t)]
    c = np.where(legal[0], 0.0, np.inf)
    if start is not None:
        c = np.full((n_phi, n_l), np.inf)
        c[sp.nearest_index(*start)] = 0.0
        pos[0] = np.broadcast_to(sp.camera_xy(0, np.array([start[0]]), np.array([start[1]]))[0], pos[0].shape)
    for k in range(1, sp.n_t):
        best = np.full((n_phi, n_l), np.inf)
        for di, dj in NEIGHBOUR_OFFSETS:
            src = np.full((n_phi, n_l), np.inf)
            src_pos = np.zeros((n_phi, n_l, 2))
            ti = slice(max(di, 0), n_phi + min(di, 0))
            si = slice(max(-di, 0), n_phi + min(-di, 0))
            tj = slice(max(dj, 0), n_l + min(dj, 0))
            sj = slice(max(-dj, 0), n_l + min(-dj, 0))
            src[ti, tj] = c[si, sj]
            src_pos[ti, tj] = pos[k - 1][si, sj]
            disp = np.hypot(*(pos[k] - src_pos).transpose(2, 0, 1))
            step = cost.step_cost(phi_g, l_g, disp)
            best = np.minimum(best, np.where((disp <= limit) & _keeps_l_min(sp, k, src_pos, pos[k]), src + step, np.inf))
        c = np.where(legal[k], best, np.inf)
    return float(c.min())


def _cost(space, cost, res):
    ks = np.arange(len(res.phi))
    return cost.path_cost(res.phi, res.l, space.camera_xy(ks, res.phi, res.l))


def _assert_feasible_path(space, checker_scene, res, motion_limit):
    """Every node legal (exact compute) and every step within the speed bound."""
    chk = ExactChecker(checker_scene, space)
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
    rounds = []
    problem, bfp, opt = _searches(scene, traj, SMALL, w, start, rounds=rounds)
    space, cost = problem.space, problem.cost
    if bfp.status == "ok":  # optimal is complete over the grid: it finds one too
        assert opt.status == "ok"
    if opt.status == "ok":
        assert len(opt.phi) == traj.n
        _assert_feasible_path(space, scene, opt, problem.motion.limit)
        c_opt = _cost(space, cost, opt)
        ref = _reference_optimum(problem, start)  # over the grid's moves, without the proof between samples
        tie = cost.tie_break_bound()  # the searches' movement tie-break: at most this above the optimum
        if rounds == [1]:  # the unconstrained optimum was proved: it is the optimum
            assert ref - 1e-9 * max(1.0, abs(ref)) <= c_opt <= ref + tie + 1e-9 * max(1.0, abs(ref))
        else:  # moves proved invalid were forbidden: the optimum over the rest costs no less
            assert c_opt >= ref - 1e-9 * max(1.0, abs(ref))
        if bfp.status == "ok":
            c_bfp = _cost(space, cost, bfp)
            assert c_opt <= c_bfp + tie + 1e-9 * max(1.0, abs(c_bfp))
    else:
        assert opt.failure is not None and opt.failure.time_index >= 1 or len(opt.phi) == 0


@SETTINGS
@given(seed=st.integers(0, 2**31 - 1), n_obs=st.integers(0, 20), w=st.sampled_from(WEIGHTS))
def test_feasible_iff_bfp_when_speed_never_binds(seed, n_obs, w):
    # With a speed bound no grid move can exceed, legality is a property of nodes alone and
    # BFP (visited-on-generation) is complete too: both find a path or neither does.
    params = replace(SMALL, v_max=1000.0)
    scene, traj = random_problem(seed, n_obstacles=n_obs)
    problem, bfp, opt = _searches(scene, traj, params, w)
    assert (bfp.status == "ok") == (opt.status == "ok")
    if opt.status != "ok":
        # Both stop at the same first unreachable slice (the reachable sets are the same).
        assert opt.failure.time_index == bfp.failure.time_index


def test_infeasible_reports_prefix_and_reasons():
    # A wall across the whole workspace hides the target from every configuration.
    scene = Scene.from_dict({"name": "wall", "bounds": [0, 0, 60, 60], "obstacles": [
        {"id": "w", "polygon": [[0, 40], [60, 40], [60, 41], [0, 41]], "blocks": "view"}]})
    n = 40
    xy = np.column_stack([np.full(n, 30.0), np.linspace(20, 48, n)])  # walks through the view-only wall
    traj = TargetTrajectory(0.5 * np.arange(n), xy, np.full(n, np.pi / 2))
    problem, bfp, opt = _searches(scene, traj, SMALL, Weights())
    assert opt.status == "infeasible" and bfp.status == "infeasible"
    f = opt.failure
    assert 0 < f.time_index < n and len(opt.phi) == f.time_index
    assert f.reasons["occlusion"] > 0 and "time step" in f.message
    _assert_feasible_path(problem.space, scene, opt, problem.motion.limit)


def test_timeout_and_progress():
    scene, traj = random_problem(3, n_obstacles=0, n_steps=80)
    problem = TrackingProblem.build(scene, traj, SMALL, Weights(), legality="table")
    res = optimal_search(problem, deadline=0.0)
    assert res.status == "timeout" and res.failure is not None
    seen = []
    res = optimal_search(problem, progress=seen.append)
    assert res.status == "ok" and seen and seen[-1] == 1.0 and all(0 <= x <= 1 for x in seen)


def test_rejects_bad_input():
    scene, traj = random_problem(1)
    problem = TrackingProblem.build(scene, traj, SMALL, Weights())
    with pytest.raises(ValueError):
        optimal_search(problem, start=(float("nan"), 8.0))
    with pytest.raises(ValueError):
        optimal_search(problem, block=0)
    with pytest.raises(TypeError):
        optimal_search(problem.space)


@pytest.mark.parametrize("sid", ["paper-fig3", "paper-fig4"])
def test_optimal_plans_validate_and_never_cost_more(sid):
    scene = bundled_scene(sid)
    for w in WEIGHTS[:3]:
        opt = plan_tour(scene, weights=w, planner="optimal")
        assert opt.status == "ok"
        rep = validate_plan(scene, opt)
        assert rep.ok, rep.summary()
        # the path smoothing never raises the cost (beyond the searches' tie-break): the
        # shortcut optimal path costs at most the raw optimum (the motion smoothing, which
        # trades cost for bounded acceleration, is off in both)
        tie = CostModel(w, opt.params, opt.n).tie_break_bound()
        shortcut = plan_tour(scene, weights=w, planner="optimal", params=replace(Params(), smooth_motion=False))
        raw = plan_tour(scene, weights=w, planner="optimal",
                        params=replace(Params(), smoothing=False, smooth_motion=False))
        assert shortcut.stats.cost <= raw.stats.cost + tie + 1e-9 * max(1.0, raw.stats.cost)
        bfp_raw = plan_tour(scene, weights=w, planner="bfp", params=replace(Params(), smoothing=False,
                                                                            smooth_motion=False))
        assert raw.stats.cost <= bfp_raw.stats.cost + tie + 1e-9 * max(1.0, bfp_raw.stats.cost)


@SETTINGS
@given(seed=st.integers(0, 2**31 - 1), n_obs=st.integers(0, 10), planner=st.sampled_from(["bfp", "optimal"]))
def test_ok_plans_pass_exact_validator_on_random_problems(seed, n_obs, planner):
    scene, traj = random_problem(seed, n_obstacles=n_obs)
    res, camera, stats = track(scene, traj, weights=Weights(distance=50, movement=50), params=SMALL, planner=planner)
    if res.status == "ok":
        ks = np.arange(len(res.phi))
        problem = TrackingProblem.build(scene, traj, SMALL, Weights())
        _assert_feasible_path(problem.space, scene, res, problem.motion.limit)
        assert np.all(np.abs(camera[:, 5]) <= SMALL.fov_half_angle + 1e-9)
        assert len(ks) == traj.n


@SETTINGS
@given(seed=st.integers(0, 2**31 - 1), n_obs=st.integers(0, 20), w=st.sampled_from(WEIGHTS))
def test_feasible_iff_bfp(seed, n_obs, w):
    # BFP keeps every legal start in OPEN and does not mark speed-only rejections visited,
    # so it is complete over the grid, like the DP: both find a path or neither does.
    scene, traj = random_problem(seed, n_obstacles=n_obs)
    _, bfp, opt = _searches(scene, traj, SMALL, w)
    assert (bfp.status == "ok") == (opt.status == "ok")


def test_a_huge_view_distance_range_costs_no_more_than_the_map():
    """Slice tables stop their cone-axis samples at the bounds' diagonal: an l_max of
    400,000 on a 128-unit map once asked for tens of GB (the service's worker went on
    allocating after its 504 until the machine ran out of memory)."""
    scene = camtrack.bundled_scene("paper-fig3")

    def rss_mb() -> float:
        return next(int(x.split()[1]) for x in open("/proc/self/status") if x.startswith("VmRSS")) / 1024

    before = rss_mb()
    params = Params.from_dict({"dt": 0.5, "dphi_deg": 0.12, "phi_range_deg": 20, "l_min": 0.0, "l0": 197214.0, "l_max": 394428.0,
                               "guide_speed": 1000.0, "v_max": 1000.0})
    plan = camtrack.plan_tour(scene, params=params, planner="optimal", deadline=time.monotonic() + 60)
    assert plan.status in ("ok", "infeasible")
    assert rss_mb() - before < 1000


def _forbid(keys: np.ndarray) -> "Forbidden":
    from camtrack.kernels.steps import Forbidden

    keys = np.unique(np.asarray(keys, dtype=np.int64))
    return Forbidden(keys, np.full(len(keys), 3, dtype=np.int64))


@pytest.mark.parametrize("sid", ["paper-fig4", "museum"])
def test_a_resumed_search_is_a_full_search_with_less_work(sid):
    """A second search with more forbidden moves, resumed from the first's saved
    cost-to-come, returns the path a search from slice 1 returns, having done less work;
    forbidding moves early in the tour restarts it from the start."""
    from camtrack.tracking import Resume
    from camtrack.tracking.proof import StepProver

    scene = bundled_scene(sid)
    params = camtrack.defaults.scene_defaults(scene)
    plan = plan_tour(scene, weights=Weights(distance=0, direction=100), params=replace(params, smooth_motion=False))
    traj = TargetTrajectory(plan.t, plan.target[:, :2], plan.target[:, 2])
    problem = TrackingProblem.build(scene, traj, params, Weights(distance=0, direction=100), legality="table")
    memo = Resume()
    first = optimal_search(problem, resume=memo, block=16)
    keys = StepProver(problem, None).keys(first.phi, first.l)
    late = _forbid(keys[[len(keys) * 3 // 4, len(keys) * 3 // 4 + 5]])
    resumed = optimal_search(problem, forbidden=late, resume=memo, block=16)
    fresh = optimal_search(problem, forbidden=late, block=16)
    assert resumed.status == fresh.status == "ok"
    np.testing.assert_array_equal(resumed.phi, fresh.phi)
    np.testing.assert_array_equal(resumed.l, fresh.l)
    assert not np.array_equal(fresh.phi, first.phi) or not np.array_equal(fresh.l, first.l)  # the ban mattered
    assert resumed.expanded < 0.5 * fresh.expanded  # a quarter of the tour searched again
    # more bans, now early: from the start again, still the full search's path
    early = _forbid(np.concatenate([late.keys, keys[[3]]]))
    again = optimal_search(problem, forbidden=early, resume=memo, block=16)
    full = optimal_search(problem, forbidden=early, block=16)
    np.testing.assert_array_equal(again.phi, full.phi)
    assert again.expanded == full.expanded
