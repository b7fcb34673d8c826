"""Property tests over random scenes and tours: every ok plan passes the exact validator,
and every infeasible answer carries a correct failure report."""

from __future__ import annotations

import numpy as np
from hypothesis import HealthCheck, event, given, settings, strategies as st

from camtrack import Params, Scene, SceneError, Weights
from camtrack.guide import plan_guide
from camtrack.planner import plan_tour
from camtrack.tracking import ExactChecker, MotionChecker, Reason, TargetTrajectory, TrackingSpace
from camtrack.validate import validate_plan


@st.composite
def problems(draw):
    seed = draw(st.integers(0, 2**31 - 1))
    rng = np.random.default_rng(seed)
    n_obs = draw(st.integers(0, 25))
    obs = []
    for i in range(n_obs):
        x, y = rng.uniform(0, 120, 2)
        w, h = rng.uniform(1, 10, 2)
        blocks = ["both", "both", "motion", "view"][int(rng.integers(4))]
        obs.append({"id": f"o{i}", "polygon": [[x, y], [min(x + w, 128), y], [min(x + w, 128), min(y + h, 128)],
                                               [x, min(y + h, 128)]], "blocks": blocks})
    wps = rng.uniform(5, 123, (int(rng.integers(2, 4)), 2)).round(2).tolist()
    weights = Weights(1000, *[float(v) for v in rng.choice([0, 10, 100], 3)])
    params = Params(l_min=float(rng.choice([4, 12])), l0=20, l_max=float(rng.choice([30, 60])),
                    queue=draw(st.sampled_from(["two_level", "single"])))
    return obs, wps, weights, params


def _reachable_slices(scene: Scene, plan, params: Params) -> int:
    """Independent check: how many slices a forward sweep over the whole grid reaches."""
    plan_t = plan["t"]
    traj = TargetTrajectory(plan_t, plan["xy"], plan["theta"])
    sp = TrackingSpace(traj, params)
    chk, mot = ExactChecker(scene, sp), MotionChecker(sp)
    phi, l = sp.slice_configs()
    reach = chk.compute(0, phi, l) == Reason.LEGAL
    for k in range(1, len(plan_t)):
        if not reach.any():
            return k - 2
        prev_xy = sp.camera_xy(k - 1, phi, l)
        cur_xy = sp.camera_xy(k, phi, l)
        legal = chk.compute(k, phi, l) == Reason.LEGAL
        grid = reach.reshape(sp.n_phi, sp.n_l)
        new = np.zeros_like(grid)
        for di in (-1, 0, 1):
            for dj in (-1, 0, 1):
                src = np.zeros_like(grid)
                ii = slice(max(0, -di), sp.n_phi - max(0, di))
                jj = slice(max(0, -dj), sp.n_l - max(0, dj))
                ii2 = slice(max(0, di), sp.n_phi - max(0, -di))
                jj2 = slice(max(0, dj), sp.n_l - max(0, -dj))
                src[ii2, jj2] = grid[ii, jj]  # src[i, j] = reach[i - di, j - dj]
                idx = np.nonzero(src.ravel())[0]
                if len(idx) == 0:
                    continue
                pi, pj = np.divmod(idx, sp.n_l)
                parent = (pi - di) * sp.n_l + (pj - dj)
                ok = mot.ok(np.hypot(*(cur_xy[idx] - prev_xy[parent]).T))
                new.ravel()[idx[ok]] = True
        reach = new.ravel() & legal
    return len(plan_t) - 1 if reach.any() else len(plan_t) - 2


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(problems())
def test_random_plans_are_valid_or_correctly_infeasible(problem):
    obs, wps, weights, params = problem
    try:
        scene = Scene.from_dict({"name": "random", "bounds": [0, 0, 128, 128], "obstacles": obs,
                                 "tour": {"waypoints": wps}})
        plan = plan_tour(scene, weights=weights, params=params)
    except SceneError:
        event("input error")
        return  # waypoint inside an obstacle, unreachable, ...: a named input error
    event(plan.status)
    report = validate_plan(scene, plan)
    assert report.ok and report.continuous, report.summary()  # ok plans and infeasible prefixes, between samples too
    if plan.status == "ok":
        return
    assert plan.status == "infeasible"
    f = plan.failure
    assert f is not None and f.message
    assert plan.n == f.time_index  # the longest feasible prefix ends right before the failing step
    assert set(f.reasons) == {"collision", "occlusion", "speed", "bounds"}
    g = plan_guide(scene, np.asarray(wps), params)
    assert abs(f.t - g.t[f.time_index]) < 1e-9
    # completeness: the failing slice is not reachable even with the checks at the samples
    # only, or only the checks between samples (which the sweep does not make) keep it out
    deepest = _reachable_slices(scene, {"t": g.t, "xy": g.xy, "theta": g.theta}, params)
    assert deepest >= f.time_index - 1
    if deepest > f.time_index - 1:
        event("infeasible between samples")
