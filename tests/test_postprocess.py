"""Post-processing: smoothing never raises the cost nor breaks validity; the view-angle
pass keeps the guide in the cone and turns no more than needed."""

from __future__ import annotations

import math

import numpy as np
from hypothesis import given, settings, strategies as st

from camtrack import Params, Weights
from camtrack.geometry import wrap_angle
from camtrack.tracking import Reason, TrackingProblem, best_first_search, smooth_path, view_angles

from helpers import box, scene, straight_trajectory


def _problem(seed: int):
    rng = np.random.default_rng(seed)
    obs = []
    for i in range(12):
        x, y = rng.uniform(5, 120, 2)
        if abs(y - 64) < 4:
            continue
        obs.append(box(f"b{i}", x, y, x + rng.uniform(2, 6), y + rng.uniform(2, 6), ["both", "view", "motion"][i % 3]))
    sc = scene(obs)
    traj = straight_trajectory(100, start=(30.0, 64.0), heading=0.0)
    return sc, traj, Params()


@settings(max_examples=15, deadline=None)
@given(seed=st.integers(0, 10_000), wd=st.sampled_from([0, 100]), wl=st.sampled_from([0, 100]),
       wm=st.sampled_from([0, 100]))
def test_smoothing_never_raises_cost_and_keeps_every_sample_legal(seed, wd, wl, wm):
    sc, traj, p = _problem(seed)
    problem = TrackingProblem.build(sc, traj, p, Weights(1000, wd, wl, wm))
    sp, chk, mot, cost = problem.space, problem.validity, problem.motion, problem.cost
    res = best_first_search(problem)
    if res.status != "ok":
        return
    ks = np.arange(sp.n_t)
    before = cost.path_cost(res.phi, res.l, sp.camera_xy(ks, res.phi, res.l))
    phi, l, _ = smooth_path(problem, res.phi, res.l)
    cam = sp.camera_xy(ks, phi, l)
    assert cost.path_cost(phi, l, cam) <= before + 1e-9
    assert np.all(chk.compute(ks, phi, l) == Reason.LEGAL)
    assert np.all(mot.ok(np.hypot(*np.diff(cam, axis=0).T)))
    assert phi[0] == res.phi[0] and l[-1] == res.l[-1]


def test_smoothing_straightens_a_zigzag_when_it_pays():
    sc = scene([])
    traj = straight_trajectory(40, start=(40.0, 64.0))
    p = Params()
    problem = TrackingProblem.build(sc, traj, p, Weights(1000, 0, 0, 100))
    sp, cost = problem.space, problem.cost
    phi = np.where(np.arange(40) % 2 == 0, 0.0, p.dphi)  # jitter: costs movement every step
    l = np.full(40, 20.0)
    ks = np.arange(40)
    before = cost.path_cost(phi, l, sp.camera_xy(ks, phi, l))
    phi2, l2, replaced = smooth_path(problem, phi, l)
    after = cost.path_cost(phi2, l2, sp.camera_xy(ks, phi2, l2))
    assert replaced > 0 and after < 0.7 * before


def test_view_angle_pass_keeps_guide_in_cone_with_least_rotation():
    rng = np.random.default_rng(7)
    n = 300
    cam = np.cumsum(rng.normal(0, 1.0, (n, 2)), axis=0)
    tgt = cam + np.column_stack([np.cos(np.linspace(0, 6, n)), np.sin(np.linspace(0, 6, n))]) * 15
    fov = math.radians(15)
    heading, va = view_angles(cam, tgt, fov)
    d = tgt - cam
    bearing = np.arctan2(d[:, 1], d[:, 0])
    assert np.all(np.abs(va) <= fov)
    assert np.allclose(wrap_angle(heading - bearing), va)
    assert va[0] == 0.0
    turn = np.abs(wrap_angle(np.diff(heading)))
    # needed turn: how far the bearing left the cone around the previous heading
    excess = np.maximum(np.abs(wrap_angle(heading[:-1] - bearing[1:])) - fov, 0.0)
    assert np.all(turn <= excess + 1e-6)
    assert np.all((turn == 0) | (excess > 0))  # never turns when not needed
    assert np.any(turn > 0)


def test_view_angle_pass_does_not_turn_for_a_still_target():
    cam = np.zeros((50, 2))
    ang = np.radians(np.linspace(0, 10, 50))  # stays within +-15 deg of the start
    tgt = np.column_stack([np.cos(ang), np.sin(ang)]) * 20
    heading, va = view_angles(cam, tgt, math.radians(15))
    assert np.all(heading == heading[0])
