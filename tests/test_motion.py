"""Camera motion worth watching (issue 11): the motion smoothing never ships an illegal
step and makes the motion smoother; centred framing keeps the guide central, inside the
cone at every instant and within the angular limits where the cone allows; the paper's
configuration still gives the paper's plan; old documents still read; the quality
formulas mean what they say."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

import camtrack
from camtrack.defaults import effective_params
from camtrack import Params, Weights
from camtrack.documents import PlanDocument
from camtrack.geometry import wrap_angle
from camtrack.plan import Plan
from camtrack.quality import accelerations, motion_quality, reversals
from camtrack.tracking import view_angles
from camtrack.tracking.framing import centred_headings
from camtrack.tracking.relax import relax_motion
from camtrack.tracking.smoothing import smooth_motion
from camtrack.planner import track
from camtrack.validate import interval_violations, validate_plan
from camtrack.validate.motion import Motion, range_interval_violations

from _random_problems import SMALL, random_problem
from helpers import PAPER_CASES

SCENES = ("paper-fig3", "paper-fig4", "factory", "museum", "westport")
PAPER_CONFIG = {"smooth_motion": False, "framing": "lazy"}


def _params(scene, **over) -> Params:
    return effective_params(scene, over)  # the scene's defaults, as plan_tour takes them, with ``over``


def _plans(sid: str, case: str):
    """(default plan, the same tour in the paper's configuration)."""
    sc = camtrack.bundled_scene(sid)
    w = Weights(**PAPER_CASES[case])
    return sc, camtrack.plan_tour(sc, weights=w), camtrack.plan_tour(sc, weights=w, params=_params(sc, **PAPER_CONFIG))


def _view_angle_failures(plan) -> list:
    out: list = []
    range_interval_violations(Motion.from_arrays(plan.t, plan.target, plan.camera), plan.params, out)
    return [v for v in out if v.check == "view_angle"]


@pytest.mark.parametrize("case", sorted(PAPER_CASES))
@pytest.mark.parametrize("sid", SCENES)
def test_smoothing_never_ships_an_illegal_step(sid, case):
    """Every violation of the default plan at any instant lies on an interval the search
    made (both ends the search's own samples): the stage proves whatever it moves. Where
    the search's path is valid the default plan is too."""
    sc, plan, paper = _plans(sid, case)
    assert plan.ok and paper.ok
    assert plan.stats.smoothed_samples > 0
    moved = np.any(plan.camera[:, :2] != paper.camera[:, :2], axis=1)
    report = validate_plan(sc, plan, continuous=True)
    for v in report.violations:
        assert v.check != "view_angle", v  # the framing's: never
        assert v.interval is not None, v  # nothing at the samples
        assert not (moved[v.interval] or moved[v.interval + 1]), v
    raw_heading = np.arctan2(*(paper.target[:, 1::-1] - paper.camera[:, 1::-1]).T)
    unsmoothed = replace(paper, camera=np.column_stack([paper.camera[:, :2], raw_heading, paper.camera[:, 3:5],
                                                        np.zeros(paper.n)]))
    if validate_plan(sc, unsmoothed, continuous=True).ok:
        assert report.ok, report.summary()


@pytest.mark.parametrize("case", sorted(PAPER_CASES))
@pytest.mark.parametrize("sid", SCENES)
def test_smoothing_makes_the_motion_smoother(sid, case):
    _, plan, paper = _plans(sid, case)
    s, r = plan.stats, paper.stats
    # never more reversals than the search's path, but for one where the guide turns a
    # sharp corner and the direction range makes the camera swing round (within the
    # target of one per 100 samples); strictly fewer on the paths with stair steps
    assert s.reversals_per_100 <= max(r.reversals_per_100, 1.0)
    if r.reversals_per_100 > 2.0:
        assert s.reversals_per_100 < r.reversals_per_100
    # lower, or (a path already nearly straight, whose few sharp turns smoothing spreads
    # over more samples) within the target of 0.25 v_max per second
    assert s.accel_p95 < r.accel_p95 or s.accel_p95 <= 0.25 * plan.params.v_max
    # fewer samples over a_max (3 to 7 times fewer on these tours); the largest acceleration may
    # grow a little where the guide turns while the camera rides the edge of the direction range
    # (the smoothed path clamped into it: museum 10.7 -> 12.4 m/s^2), never by a quarter
    assert s.accel_over_limit < r.accel_over_limit or s.accel_over_limit == 0
    assert s.accel_max <= 1.25 * r.accel_max


@pytest.mark.parametrize("case", sorted(PAPER_CASES))
@pytest.mark.parametrize("sid", ("paper-fig3", "paper-fig4", "factory"))
def test_centred_framing_keeps_the_guide_central_and_in_the_cone(sid, case):
    _, plan, paper = _plans(sid, case)
    assert plan.stats.outer_share <= 0.10
    assert paper.stats.outer_share > 0.3  # the lazy pass frames it on the edge
    fov = plan.params.fov_half_angle
    assert np.all(np.abs(plan.camera[:, 5]) <= fov)
    assert _view_angle_failures(plan) == []


def test_angular_limits_hold_where_the_cone_allows():
    sc = camtrack.bundled_scene("factory")
    plan = camtrack.plan_tour(sc, weights=Weights(**PAPER_CASES["b-distance"]))
    p, dt = plan.params, plan.params.time_step
    omega = wrap_angle(np.diff(plan.camera[:, 2])) / dt
    alpha = np.diff(omega) / dt
    assert plan.stats.framing_limited_steps == 0
    assert np.all(np.abs(omega) <= math.radians(p.omega_max_deg) * (1 + 1e-9))
    assert np.all(np.abs(alpha) <= math.radians(p.alpha_max_deg) * (1 + 1e-9))
    assert plan.stats.omega_max_deg <= p.omega_max_deg * (1 + 1e-9)


def test_the_cone_wins_over_tight_angular_limits():
    sc = camtrack.bundled_scene("factory")
    params = _params(sc, omega_max_deg=2.0, alpha_max_deg=4.0)
    plan = camtrack.plan_tour(sc, weights=Weights(**PAPER_CASES["b-distance"]), params=params)
    assert plan.ok
    assert plan.stats.framing_limited_steps > 0
    assert np.all(np.abs(plan.camera[:, 5]) <= params.fov_half_angle)
    assert _view_angle_failures(plan) == []


def test_centred_framing_holds_the_offset_and_ignores_motion_inside_the_dead_zone():
    n, dt = 200, 0.5
    t = np.arange(n) * dt
    ang = np.linspace(0.0, 1.0, n)  # the guide walks an arc around a still camera
    target = np.column_stack([20 * np.cos(ang), 20 * np.sin(ang), ang + math.pi / 2])
    cam = np.zeros((n, 2))
    p = Params(dt=dt, frame_offset_deg=5.0, dead_zone_deg=1.0)
    fr = centred_headings(t, target, cam, p)
    offset = -np.degrees(fr.view_angle[40:-40])  # bearing - heading
    assert np.all(np.abs(offset - 5.0) <= 1.0 + 0.2)
    wobble = target.copy()
    wobble[:, :2] = 20 * np.column_stack([np.ones(n), 0.01 * np.sin(np.arange(n))])  # +-0.6 deg
    still = centred_headings(t, wobble, cam, Params(dt=dt, dead_zone_deg=1.0))
    assert np.ptp(still.heading) == 0.0


def test_lazy_framing_is_the_papers_view_angle_pass():
    sc = camtrack.bundled_scene("paper-fig4")
    plan = camtrack.plan_tour(sc, params=_params(sc, **PAPER_CONFIG))
    heading, va = view_angles(plan.camera[:, :2], plan.target[:, :2], plan.params.fov_half_angle)
    assert np.array_equal(plan.camera[:, 2], heading)
    assert np.array_equal(plan.camera[:, 5], va)
    assert plan.stats.smoothed_samples == 0


def test_smooth_motion_keeps_the_first_sample_and_the_ranges():
    sc, plan, paper = _plans("museum", "b-distance")
    p = paper.params
    sm = smooth_motion(sc, paper.t, paper.target, paper.camera[:, 3], paper.camera[:, 4], p)
    assert np.array_equal(sm.xy[0], paper.camera[0, :2])
    assert np.all((sm.l >= p.l_min) & (sm.l <= p.l_max))
    assert np.all(np.abs(sm.phi - p.phi0) <= p.phi_half_range)
    # the default plan is this motion, relaxed where samples accelerate more than a_max
    assert np.array_equal(relax_motion(sc, paper.t, paper.target, sm, p).xy, plan.camera[:, :2])


def test_old_plan_documents_without_the_new_fields_still_read():
    sc = camtrack.bundled_scene("paper-fig3")
    doc = camtrack.plan_tour(sc).to_dict()
    for name in ("smooth_motion", "a_max", "framing", "frame_offset_deg", "dead_zone_deg", "omega_max_deg",
                 "alpha_max_deg"):
        del doc["params"][name]
    for name in ("accel_max", "accel_p95", "accel_over_limit", "omega_max_deg", "reversals_per_100", "outer_share",
                 "smoothed_samples", "framing_limited_steps"):
        del doc["stats"][name]
    PlanDocument.model_validate(doc)
    plan = Plan.from_dict(doc)
    assert plan.stats.accel_p95 == 0.0 and plan.params.framing == "centred"


def test_new_params_are_checked():
    for bad in ({"a_max": 0.0}, {"framing": "wobbly"}, {"frame_offset_deg": 20.0}, {"dead_zone_deg": -1.0}, {"dead_zone_deg": 91.0},
                {"omega_max_deg": 0.0}, {"alpha_max_deg": -5.0}):
        with pytest.raises(camtrack.ParamsError):
            Params.from_dict(bad)
    Params.from_dict({"fov_half_angle_deg": 0.5})  # a narrow cone with the default dead zone is fine
    assert Params().acceleration_bound == Params().v_max / 4
    assert Params(a_max=2.0).acceleration_bound == 2.0


def test_quality_formulas():
    dt = 0.5
    line = np.column_stack([np.arange(10.0), np.zeros(10)])
    assert np.allclose(accelerations(line, dt), 0.0)
    zig = np.column_stack([np.arange(10.0), np.zeros(10)])
    zig[5:, 0] = 8.0 - np.arange(5.0)  # forward to x = 4, back from x = 8: one reversal
    zig[4, 0] = 9.0
    assert int(reversals(zig, 0.05).sum()) == 1
    cam = np.column_stack([line, np.zeros(10), np.zeros(10), np.zeros(10), np.full(10, math.radians(14))])
    q = motion_quality(cam, dt, v_max=4.0, fov_half_angle=math.radians(15), a_max=1.0)
    assert q.outer_share == 1.0 and q.reversals_per_100 == 0.0 and q.accel_over_limit == 0
    jitter = np.column_stack([0.001 * (-1.0) ** np.arange(10), np.zeros(10)])  # standing still, shaking
    assert int(reversals(jitter, 0.0).sum()) == 8
    assert int(reversals(jitter, 0.1).sum()) == 0


@settings(max_examples=25, deadline=None)
@given(seed=st.integers(0, 10_000), case=st.sampled_from(sorted(PAPER_CASES)))
def test_random_problems_smoothing_and_framing_never_add_a_violation(seed, case):
    """On random scenes: what the motion smoothing moves and what the framing turns is legal
    at every instant (the search's own intervals may still fail until it proves them)."""
    scene, traj = random_problem(seed, n_steps=60)
    w = Weights(**PAPER_CASES[case])
    res, camera, stats = track(scene, traj, weights=w, params=SMALL)
    _, raw, _ = track(scene, traj, weights=w, params=replace(SMALL, **PAPER_CONFIG))
    if res.status != "ok":
        return
    m = len(camera)
    target = np.column_stack([traj.xy[:m], traj.theta[:m]])
    moved = np.any(camera[:, :2] != raw[:, :2], axis=1)
    assert not moved[0]
    for v in interval_violations(scene, traj.t[:m], target, camera, SMALL):
        if v.message.startswith("guide disc"):
            continue  # the guide's path (bounds, collision) is not the camera's
        assert v.check != "view_angle", v
        assert not (moved[v.interval] or moved[v.interval + 1]), v
    assert stats.outer_share <= 0.10 or stats.framing_limited_steps > 0
