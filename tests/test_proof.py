"""Plans are proved between samples (camtrack.tracking.proof): a step the raw search takes
through an obstacle between samples is forbidden and the search runs again; every ok plan
passes the continuous validator."""

from __future__ import annotations

import json
from dataclasses import replace

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from _random_problems import SMALL, random_problem
from camtrack import Scene, Weights
from camtrack.bundled import bundled_scenes
from camtrack.documents import PlanDocument
from camtrack.kernels.steps import Forbidden
from camtrack.plan import Plan
from camtrack.planner import PLANNERS, plan_tour, track
from camtrack.tracking import TargetTrajectory, TrackingProblem, best_first_search, optimal_search, view_angles
from camtrack.tracking.proof import StepProver, proved_search, step_codes
from camtrack.validate import interval_violations, validate_plan

from helpers import PAPER_CASES

SCENES = bundled_scenes()


def _camera(problem, res):
    """The (N, 6) camera array of a raw search result (heading on the guide)."""
    n = len(res.phi)
    cam = problem.space.camera_xy(np.arange(n), res.phi, res.l)
    d = problem.trajectory.xy[:n] - cam
    return np.column_stack([cam, np.arctan2(d[:, 1], d[:, 0]), res.phi, res.l, np.zeros(n)])


def _between(scene, traj, camera, params, *, skip=("view_angle",)):
    n = len(camera)
    target = np.column_stack([traj.xy[:n], traj.theta[:n]])
    return [v for v in interval_violations(scene, traj.t[:n], target, camera, params) if v.check not in skip]


def _pin_problem():
    """A guide walking east; the camera, at its side, passes a 0.1-unit motion-blocking pin
    that lies between two of its sample discs (radius 0.4, one unit apart)."""
    params = replace(SMALL, phi0_deg=90.0)
    scene = Scene.from_dict({"name": "pin", "bounds": [0, 0, 60, 60], "obstacles": [
        {"id": "pin", "polygon": [[12.45, 21.15], [12.55, 21.15], [12.55, 21.25], [12.45, 21.25]],
         "blocks": "motion"}]})
    n = 20
    traj = TargetTrajectory(0.5 * np.arange(n), np.column_stack([10.0 + np.arange(n), np.full(n, 30.0)]), np.zeros(n))
    return scene, traj, params, Weights(direction=100, distance=100)


def test_raw_search_cuts_the_pin_between_samples_and_the_proved_plan_does_not():
    scene, traj, params, w = _pin_problem()
    problem = TrackingProblem.build(scene, traj, params, w, legality="table")
    raw = optimal_search(problem)
    assert raw.status == "ok"
    cuts = _between(scene, traj, _camera(problem, raw), params)
    assert [(v.check, v.obstacle) for v in cuts] == [("collision", "pin")]  # the raw optimum sweeps into it
    for planner in PLANNERS:
        res, camera, stats = track(scene, traj, weights=w, params=params, planner=planner)
        assert res.status == "ok" and len(camera) == traj.n
        assert _between(scene, traj, camera, params, skip=()) == [], planner
        assert stats.proof_rounds >= 1
    from camtrack.tracking.proof import forget_shared_verdicts

    forget_shared_verdicts()
    res, camera, stats = track(scene, traj, weights=w, params=params, planner="optimal")
    assert stats.proof_rounds >= 2 and stats.forbidden_moves >= 1  # the optimum had to be searched again
    again, camera_again, stats = track(scene, traj, weights=w, params=params, planner="optimal")
    assert stats.proof_rounds == 1 and stats.forbidden_moves >= 1  # the pin's moves forbidden from the start
    np.testing.assert_array_equal(camera_again, camera)


def test_raw_bfp_loses_the_guide_between_samples_and_the_proved_plan_does_not():
    # found by search over random problems: BFP's raw path has a cone occluded between samples
    scene, traj = random_problem(131, n_obstacles=10)
    w = Weights(distance=50, movement=50)
    problem = TrackingProblem.build(scene, traj, SMALL, w)
    raw = best_first_search(problem)
    assert raw.status == "ok"
    assert "occlusion" in {v.check for v in _between(scene, traj, _camera(problem, raw), SMALL)}
    res, camera, stats = track(scene, traj, weights=w, params=SMALL, planner="bfp")
    assert res.status == "ok" and stats.proof_rounds >= 2 and stats.forbidden_moves >= 1
    assert _between(scene, traj, camera, SMALL, skip=()) == []


@pytest.mark.parametrize("search", [best_first_search, optimal_search])
def test_a_forbidden_move_is_not_taken(search):
    scene, traj, params, w = _pin_problem()
    problem = TrackingProblem.build(scene, traj, params, w, legality="table")
    first = search(problem)
    prover = StepProver(problem, None)
    keys = prover.keys(first.phi, first.l)
    fb = Forbidden(np.array([keys[5]], dtype=np.int64), np.array([3], dtype=np.int64))
    again = search(problem, forbidden=fb)
    assert again.status == "ok"
    new = prover.keys(again.phi, again.l)
    assert keys[5] not in set(new.tolist()) and np.array_equal(np.sort(keys), keys)  # keys grow with time


def test_proved_search_cuts_a_stopped_search_at_its_first_unproved_step():
    scene, traj, params, w = _pin_problem()
    problem = TrackingProblem.build(scene, traj, params, w, legality="table")
    raw = optimal_search(problem)
    bad = int(np.nonzero(step_codes(problem, raw.phi, raw.l))[0][0])
    res, stats = proved_search(problem, lambda fb: replace(optimal_search(problem, forbidden=fb), status="timeout"))
    assert res.status == "timeout" and len(res.phi) == bad + 1 and stats.rounds == 1
    assert not step_codes(problem, res.phi, res.l).any()


def test_view_angles_keep_the_guide_in_the_cone_between_samples():
    # the camera circles a standing guide 12 degrees a step: its bearing is far from linear in time
    n = 40
    a = np.radians(12.0) * np.arange(n)
    target = np.zeros((n, 2))
    cam = np.column_stack([6 * np.cos(a), 6 * np.sin(a)]) + np.linspace(0, 3, n)[:, None] * [1, 0]
    fov = np.radians(15.0)
    heading, va = view_angles(cam, target, fov)
    assert np.all(np.abs(va) <= fov)
    t = 0.5 * np.arange(n)
    camera = np.column_stack([cam, heading, np.zeros(n), np.hypot(*cam.T), va])
    params = replace(SMALL, fov_half_angle_deg=15.0)
    out = interval_violations(Scene.from_dict({"name": "open", "bounds": [-20, -20, 20, 20], "obstacles": []}),
                              t, np.column_stack([target, np.zeros(n)]), camera, params)
    assert [v for v in out if v.check == "view_angle"] == []


@pytest.mark.parametrize("planner", PLANNERS)
@pytest.mark.parametrize("case", sorted(PAPER_CASES))
@pytest.mark.parametrize("sid", sorted(SCENES))
def test_every_bundled_ok_plan_is_valid_between_samples(sid, case, planner):
    scene = SCENES[sid]
    plan = plan_tour(scene, weights=Weights(**PAPER_CASES[case]), planner=planner)
    assert plan.status == "ok", plan.failure  # every bundled tour plans with every planner
    report = validate_plan(scene, plan, plan.params)
    assert report.ok and report.continuous and report.checked_intervals == max(plan.n - 1, 0), report.summary()
    assert plan.stats.proof_rounds >= 1


def test_plan_documents_without_the_proof_stats_still_read():
    plan = plan_tour(SCENES["paper-fig3"])
    doc = json.loads(json.dumps(plan.to_dict()))
    assert doc["stats"]["proof_rounds"] == plan.stats.proof_rounds >= 1
    for key in ("proof_rounds", "forbidden_moves"):
        del doc["stats"][key]
    PlanDocument.model_validate(doc)
    again = Plan.from_dict(doc)
    assert again.stats.proof_rounds == 0 and again.stats.forbidden_moves == 0


@settings(max_examples=12, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(seed=st.integers(0, 2**31 - 1), n_obs=st.integers(0, 12), planner=st.sampled_from(PLANNERS))
def test_random_ok_plans_are_valid_between_samples(seed, n_obs, planner):
    scene, traj = random_problem(seed, n_obstacles=n_obs)
    res, camera, stats = track(scene, traj, weights=Weights(distance=50, movement=50), params=SMALL, planner=planner)
    assert stats.proof_rounds >= 1
    # ok paths and infeasible prefixes alike; the random target path itself is not planned (it may cross obstacles)
    camera_vs = [v for v in _between(scene, traj, camera, SMALL, skip=()) if not v.message.startswith("guide disc")]
    assert camera_vs == []


def test_out_of_rounds_the_proved_prefix_is_kept_and_the_answer_says_why():
    scene, traj, params, w = _pin_problem()
    problem = TrackingProblem.build(scene, traj, params, w, legality="table")
    res, stats = proved_search(problem, lambda fb: optimal_search(problem, forbidden=fb), max_rounds=1)
    assert res.status == "infeasible" and stats.rounds == 1 and stats.forbidden >= 1
    assert "1 search rounds" in res.failure.message and res.failure.reasons["collision"] == 1
    assert len(res.phi) == res.failure.time_index and not step_codes(problem, res.phi, res.l).any()


def test_proofs_of_one_problem_share_their_verdicts():
    """A second proved search of the same problem and start (the page replanning with new
    weights) finds the first's move verdicts and checks nothing again, to the same path;
    another speed bound is another store."""
    import camtrack.tracking.proof as P

    P.VERDICTS.clear()  # no verdicts left by other tests
    scene, traj, params, w = _pin_problem()

    def run(p, weights):
        problem = TrackingProblem.build(scene, traj, p, weights, legality="table")
        return proved_search(problem, lambda fb: optimal_search(problem, forbidden=fb))

    first, s1 = run(params, w)
    assert s1.rounds >= 2 and s1.proved > 0  # the pin forced a re-search
    again, s2 = run(params, w)
    np.testing.assert_array_equal(again.phi, first.phi)
    np.testing.assert_array_equal(again.l, first.l)
    assert s2.proved == 0 and s2.rounds == s1.rounds
    other, s3 = run(params, Weights(direction=100, movement=100))  # new weights: the same verdicts
    assert s3.proved < s1.proved
    _, s4 = run(replace(params, v_max=params.v_max * 1.5), w)
    assert s4.proved > 0 and len(P.VERDICTS) == 2


@pytest.mark.parametrize("sid", ["paper-fig3", "paper-fig4"])
def test_the_optimal_planner_starts_from_the_invalid_moves_earlier_plans_found(sid):
    """The page's slider: plans of one tour with new weights each. With the verdicts of the
    earlier plans, the optimal planner forbids their invalid moves from its first search
    and needs fewer rounds, to exactly the plans it makes from scratch (its proved path is
    the optimum over the valid moves whatever invalid ones it is forbidden); BFP, greedy,
    is not seeded: its plans and search counts are the ones from scratch."""
    import camtrack.tracking.proof as P

    scene = SCENES[sid]
    slider = [Weights(time=1000, direction=100 * (1 - x), distance=100 * x, movement=10) for x in (0, .25, .5, .75, 1)]
    slider += [Weights(**PAPER_CASES["c-direction"])]

    def plans(planner, share):
        P.VERDICTS.clear()
        out = []
        for w in slider:
            if not share:
                P.VERDICTS.clear()
            out.append(plan_tour(scene, weights=w, planner=planner))
        return out

    fresh, shared = plans("optimal", False), plans("optimal", True)
    for a, b in zip(fresh, shared):
        assert a.ok and b.ok
        np.testing.assert_array_equal(a.camera, b.camera)
        assert a.stats.cost == b.stats.cost
        assert b.stats.proof_rounds <= a.stats.proof_rounds
    assert sum(b.stats.proof_rounds for b in shared) < sum(a.stats.proof_rounds for a in fresh)
    assert max(b.stats.forbidden_moves for b in shared[1:]) > 0  # the seeded moves are counted
    for a, b in zip(plans("bfp", False)[:3], plans("bfp", True)[:3]):
        np.testing.assert_array_equal(a.camera, b.camera)
        assert (a.stats.expanded, a.stats.proof_rounds) == (b.stats.expanded, b.stats.proof_rounds)


def test_step_verdicts_are_kept_and_are_the_fresh_ones(monkeypatch):
    """Steps between any configurations (the post-processing's shortcuts) are proved once per
    problem: asked again, to the bit, they get the verdict they got, without a check; a
    changed end is a new step. The kept verdicts are those of checking afresh, failures
    included."""
    import camtrack.tracking.proof as P

    scene, traj, params, w = _pin_problem()
    problem = TrackingProblem.build(scene, traj, params, w, legality="table")
    raw = optimal_search(problem)
    checked = []
    fresh = P.move_codes

    def spy(*a):
        checked.append(len(a[1]))
        return fresh(*a)

    monkeypatch.setattr(P, "move_codes", spy)
    P.forget_shared_verdicts()
    first = step_codes(problem, raw.phi, raw.l)
    assert first.any()  # the raw optimum's step through the pin fails
    again = step_codes(problem, raw.phi, raw.l)
    np.testing.assert_array_equal(again, first)
    assert checked == [len(raw.phi) - 1]  # the second answer came from the store
    phi = raw.phi.copy()
    phi[5] += 1e-3
    moved = step_codes(problem, phi, raw.l)
    assert checked[1:] == [2]  # the two steps touching sample 5
    P.forget_shared_verdicts()
    np.testing.assert_array_equal(step_codes(problem, phi, raw.l), moved)
