"""The exact validator between samples: hand-made plans whose samples are all valid but
whose interpolated motion is not (a chord cutting an obstacle's corner, a pillar passing
through the cone, camera and guide passing closer than l_min, the view angle leaving the
cone), each caught with its interval, instant, check and obstacle, and a valid
counterpart of each; limits from the caller rather than the plan (library and CLI)."""

from __future__ import annotations

import json
import math
import subprocess
import sys
from dataclasses import replace

import numpy as np
import pytest

from camtrack import Params, Plan, PlanStats, Scene, Weights
from camtrack.geometry import wrap_angle
from camtrack.validate import ValidationReport, Violation, interval_violations, validate_plan

from helpers import box

BASE = Params(l_min=4.0, l0=8.0, l_max=16.0)


def make_scene(*obstacles: dict, bounds=(0, 0, 100, 100)) -> Scene:
    return Scene.from_dict({"name": "hand-made", "bounds": list(bounds), "obstacles": list(obstacles)})


def make_plan(scene: Scene, guide, camera, *, theta=None, heading=None, params: Params = BASE,
              t=None, status: str = "ok") -> Plan:
    """A plan whose samples are exactly ``guide`` and ``camera`` (N, 2), the guide facing
    ``theta`` (default: away from the first camera, so that phi starts at 0), the camera
    looking at the guide (or along ``heading``), every sample consistent (phi, l and
    view_angle derived from the positions)."""
    g, c = np.asarray(guide, dtype=float), np.asarray(camera, dtype=float)
    n = len(g)
    if theta is None:
        theta = math.atan2(g[0, 1] - c[0, 1], g[0, 0] - c[0, 0])
    theta = np.broadcast_to(np.asarray(theta, dtype=float), (n,)).copy()
    d = c - g
    phi = wrap_angle(np.arctan2(d[:, 1], d[:, 0]) - theta - np.pi)
    bearing = np.arctan2(-d[:, 1], -d[:, 0])
    head = bearing if heading is None else np.asarray(heading, dtype=float)
    camera_arr = np.column_stack([c, wrap_angle(head), phi, np.hypot(d[:, 0], d[:, 1]), wrap_angle(head - bearing)])
    p = params.resolved()
    times = np.arange(n) * p.time_step if t is None else np.asarray(t, dtype=float)
    return Plan(status, "bfp", scene.name, scene.sha256, g[[0, -1]].copy(), Weights(), p, times,
                np.column_stack([g, theta]), camera_arr, PlanStats())


def only(report: ValidationReport, check: str) -> list[Violation]:
    return [v for v in report.violations if v.check == check]


def samples_pass(scene: Scene, plan: Plan, params: Params | None = None) -> None:
    """Every check made at the samples passes: what fails is between them."""
    assert not [v for v in validate_plan(scene, plan, params).violations if v.interval is None]


# -- a chord cutting an obstacle's corner -------------------------------------------------------------

CORNER = make_scene(box("glass", 50, 40, 60, 50, blocks="motion"))
GUIDE_STILL = [[45.0, 57.0], [45.0, 57.0]]


def test_camera_chord_cutting_a_corner_is_caught():
    # both camera discs 1.1 from the glass, the chord y = x + 0.6 passes 0.42 from its corner (50, 50)
    plan = make_plan(CORNER, GUIDE_STILL, [[48.9, 49.5], [50.5, 51.1]])
    samples_pass(CORNER, plan)
    rep = validate_plan(CORNER, plan)
    assert not rep.ok and rep.continuous and rep.intervals == (0,)
    (v,) = only(rep, "collision")
    assert (v.interval, v.obstacle, v.sample, v.unproved) == (0, "glass", None, False)
    # the nearest point of the chord to the corner: the projection of (50, 50) on it
    assert v.tau == pytest.approx(((50 - 48.9) + (50 - 49.5)) / 2 / 1.6, abs=1e-9)
    assert v.t == pytest.approx(v.tau * plan.params.time_step)
    assert "0.424264" in v.message and "camera" in v.message
    assert "interval 0 at t = " in str(v) and "collision" in rep.summary()


def test_camera_chord_passing_the_corner_is_valid():
    plan = make_plan(CORNER, GUIDE_STILL, [[48.5, 49.5], [50.5, 51.5]])  # 0.707 from the corner
    rep = validate_plan(CORNER, plan)
    assert rep.ok, rep.summary()
    assert rep.checked_intervals == 1 and "every instant" in rep.summary()


def test_camera_jumping_through_a_thin_wall_is_caught():
    wall = make_scene(box("pane", 40, 49.9, 60, 50.1, blocks="motion"))
    plan = make_plan(wall, [[50.0, 44.0], [50.0, 44.0]], [[49.0, 48.0], [50.0, 52.0]], params=replace(BASE, dt=1.0))
    samples_pass(wall, plan)
    (v,) = interval_violations(wall, plan.t, plan.target, plan.camera, plan.params)
    assert (v.check, v.interval, v.obstacle) == ("collision", 0, "pane") and "distance 0 " in v.message


def test_guide_chord_cutting_a_corner_is_caught():
    # the guide (radius 0.5) turns around a pillar's corner; the camera is far away
    sc = make_scene(box("pillar", 50, 40, 60, 50, blocks="motion"))
    plan = make_plan(sc, [[48.9, 49.5], [50.5, 51.1]], [[40.0, 58.0], [41.6, 59.6]])
    samples_pass(sc, plan)
    (v,) = validate_plan(sc, plan).violations
    assert (v.check, v.interval, v.obstacle) == ("collision", 0, "pillar") and "guide disc" in v.message


# -- a pillar passing through the cone between samples ------------------------------------------------

def _pillar_plan(sc: Scene, params: Params = BASE) -> Plan:
    # guide and camera translate right by 2; the cone (base 2 wide at the guide) sweeps x in [39, 43]
    return make_plan(sc, [[40.0, 60.0], [42.0, 60.0]], [[40.0, 50.0], [42.0, 50.0]], theta=math.pi / 2,
                     params=params)


def test_pillar_between_camera_and_guide_mid_interval_is_caught():
    sc = make_scene(box("pillar", 40.9, 54.0, 41.1, 56.0, blocks="view"))
    plan = _pillar_plan(sc)
    samples_pass(sc, plan)
    rep = validate_plan(sc, plan)
    (v,) = rep.violations
    assert (v.check, v.interval, v.obstacle, v.unproved) == ("occlusion", 0, "pillar", False)
    assert v.tau == 0.5 and v.t == pytest.approx(0.25)  # the first midpoint already shows it


def test_narrow_occlusion_found_by_bisection():
    # a narrow cone (s = 0.1) and a thin pillar: occluded only for tau in about [0.2875, 0.3175]
    params = replace(BASE, must_see_width=0.1)
    sc = make_scene(box("pillar", 40.6, 54.0, 40.61, 56.0, blocks="both"))
    plan = _pillar_plan(sc, params)
    samples_pass(sc, plan)
    (v,) = validate_plan(sc, plan).violations
    assert (v.check, v.interval, v.obstacle) == ("occlusion", 0, "pillar")
    assert 0.2875 - 1e-9 <= v.tau <= 0.3175 + 1e-9 and v.tau == 0.3125  # the 4th halving's midpoint


def test_pillar_beside_the_swept_cones_is_valid():
    sc = make_scene(box("pillar", 43.6, 54.0, 43.8, 56.0, blocks="view"), box("banner", 36.0, 54.0, 38.5, 56.0,
                                                                               blocks="view"))
    rep = validate_plan(sc, _pillar_plan(sc))
    assert rep.ok, rep.summary()


def test_an_obstacle_only_blocking_motion_does_not_occlude():
    sc = make_scene(box("glass", 40.9, 54.0, 41.1, 56.0, blocks="motion"))
    assert validate_plan(sc, _pillar_plan(sc)).ok


# -- camera and guide passing closer than l_min ----------------------------------------------------------

def _crossing_plan(params: Params) -> Plan:
    # the guide walks right, the camera left 4 below it: 5.66 apart at the samples, 4 at the middle
    p = replace(params, dt=1.0)
    return make_plan(EMPTY, [[40.0, 60.0], [44.0, 60.0]], [[44.0, 56.0], [40.0, 56.0]], theta=math.pi / 2, params=p)


EMPTY = make_scene()


def test_camera_and_guide_closer_than_l_min_mid_interval_is_caught():
    plan = _crossing_plan(replace(BASE, l_min=5.0))
    samples_pass(EMPTY, plan)
    (v,) = validate_plan(EMPTY, plan).violations
    assert (v.check, v.interval, v.tau, v.obstacle) == ("distance", 0, 0.5, None)
    assert v.t == pytest.approx(0.5) and "falls to 4 " in v.message


def test_camera_and_guide_crossing_above_l_min_is_valid():
    assert validate_plan(EMPTY, _crossing_plan(replace(BASE, l_min=3.99))).ok


# -- the view angle leaving the cone mid-interval -----------------------------------------------------------

def _pass_by_plan(fov_deg: float) -> Plan:
    # the camera passes 4 below a standing guide, turning at a constant rate while the bearing turns
    # fastest at the closest point: the view angle is 0 at both samples, not in between
    p = replace(BASE, l_min=3.0, dt=4.0, fov_half_angle_deg=fov_deg)
    return make_plan(EMPTY, [[50.0, 54.0], [50.0, 54.0]], [[40.0, 50.0], [60.0, 50.0]], theta=math.pi / 2, params=p)


def _max_view_angle(plan: Plan) -> tuple[float, float]:
    tau = np.linspace(0, 1, 100_001)
    c = plan.camera[0, :2] + tau[:, None] * (plan.camera[1, :2] - plan.camera[0, :2])
    head = plan.camera[0, 2] + tau * wrap_angle(plan.camera[1, 2] - plan.camera[0, 2])
    va = np.abs(wrap_angle(head - np.arctan2(54.0 - c[:, 1], 50.0 - c[:, 0])))
    return float(np.degrees(va.max())), float(tau[va.argmax()])


def test_view_angle_leaving_the_cone_mid_interval_is_caught():
    plan = _pass_by_plan(15.0)
    samples_pass(EMPTY, plan)
    worst, where = _max_view_angle(plan)
    assert worst > 15
    (v,) = validate_plan(EMPTY, plan).violations
    assert (v.check, v.interval, v.obstacle) == ("view_angle", 0, None)
    # the exact extreme: one of the two symmetric maxima (tau and 1 - tau)
    assert min(abs(v.tau - where), abs(1 - v.tau - where)) < 1e-4 and f"{worst:.4f}" in v.message


def test_view_angle_within_a_wider_cone_is_valid():
    worst, _ = _max_view_angle(_pass_by_plan(15.0))
    assert validate_plan(EMPTY, _pass_by_plan(worst + 1e-3)).ok


def _swing_plan(phi_range_deg: float) -> Plan:
    # the camera passes 4 below a standing guide whose heading turns with it at a constant rate
    # (136.4 deg); the bearing turns fastest at the closest point, so phi = 100 deg at both samples
    # swings to about 100 -+ 17 deg in between
    p = replace(BASE, l_min=3.0, dt=4.0, fov_half_angle_deg=30.0, phi_range_deg=phi_range_deg)
    d0, d1 = math.atan2(-4, -10), math.atan2(-4, 10)
    theta0 = d0 - math.pi - math.radians(100)
    return make_plan(EMPTY, [[50.0, 54.0], [50.0, 54.0]], [[40.0, 50.0], [60.0, 50.0]],
                     theta=[theta0, theta0 + (d1 - d0)], params=p)


def test_tracking_direction_leaving_its_range_mid_interval_is_caught():
    plan = _swing_plan(220.0)
    samples_pass(EMPTY, plan)
    assert np.degrees(plan.camera[:, 3]) == pytest.approx([100.0, 100.0])
    (v,) = validate_plan(EMPTY, plan).violations
    assert (v.check, v.interval, v.obstacle) == ("direction", 0, None) and 0.5 < v.tau < 1
    tau = np.linspace(0, 1, 100_001)  # dense: phi(tau) = phi_0 + sigma(tau) - tau * dtheta
    d = np.column_stack([-10 + 20 * tau, np.full_like(tau, -4.0)])
    phi = 100 + np.degrees(np.unwrap(np.arctan2(d[:, 1], d[:, 0])) - math.atan2(-4, -10)) - tau * np.degrees(
        math.atan2(-4, 10) - math.atan2(-4, -10))
    assert phi.max() > 110 and v.tau == pytest.approx(tau[phi.argmax()], abs=1e-4)
    assert f"{phi.max():.4f}" in v.message


def test_tracking_direction_within_a_wider_range_is_valid():
    assert validate_plan(EMPTY, _swing_plan(240.0)).ok


# -- limits from the caller, not the plan ------------------------------------------------------------------

WALK = make_scene(box("hall-pillar", 60.0, 70.0, 64.0, 74.0))
REQUEST = {"scene": WALK.to_dict(), "waypoints": [[20.0, 50.0], [30.0, 50.0]],
           "params": BASE.to_dict()}  # every limit stated (the scene's metric defaults would differ)


def _loose_plan(*, fast: bool = True) -> Plan:
    """A plan of REQUEST's tour whose document states v_max 20 and a 30 deg view cone and,
    with ``fast``, uses them: the camera jumps 8 in one step and looks 20 deg off the guide."""
    n = 21
    g = np.column_stack([np.linspace(20, 30, n), np.full(n, 50.0)])
    c = g + [-8.0, 0.0]
    if fast:
        c[10:] += [0.0, 8.0]  # a jump of 8 between samples 9 and 10: 16 / s
    heading = np.arctan2(g[:, 1] - c[:, 1], g[:, 0] - c[:, 0])
    if fast:
        heading[5] += math.radians(20)
    loose = replace(BASE, v_max=20.0, fov_half_angle_deg=30.0, phi_range_deg=300.0, l_max=20.0)
    plan = make_plan(WALK, g, c, heading=heading, params=loose)
    return replace(plan, waypoints=np.array(REQUEST["waypoints"]))


def test_a_plan_with_looser_limits_validates_against_itself_only():
    from camtrack.bundled import bundled_scene
    from camtrack.request import PlanRequest

    plan = _loose_plan()
    own = validate_plan(WALK, plan)
    assert own.ok and own.limits_from == "plan" and "limits from the plan's own params" in own.summary()
    req = PlanRequest.from_dict(REQUEST, scene_lookup=bundled_scene)
    rep = validate_plan(WALK, plan, req.params, waypoints=req.waypoints)
    assert not rep.ok and rep.limits_from == "caller" and rep.waypoints_from == "caller"
    assert "limits from the caller" in rep.summary()
    checks = {v.check for v in rep.violations}
    assert {"limits", "speed", "view_angle"} <= checks
    limits = " ".join(v.message for v in only(rep, "limits"))
    assert "v_max = 20" in limits and "fov_half_angle_deg = 30" in limits
    assert [v.sample for v in only(rep, "view_angle")] == [5]
    assert [v.sample for v in only(rep, "speed")] == [10]


def test_a_plan_merely_stating_looser_limits_is_not_a_plan_for_the_request():
    plan = _loose_plan(fast=False)
    rep = validate_plan(WALK, plan, replace(BASE, phi_range_deg=300.0, l_max=20.0))
    assert {v.check for v in rep.violations} == {"limits"}
    stricter = replace(plan, params=replace(plan.params, v_max=3.0, fov_half_angle_deg=10.0))
    assert validate_plan(WALK, stricter, replace(BASE, phi_range_deg=300.0, l_max=20.0)).ok


def test_caller_waypoints_are_the_ones_checked():
    plan = _loose_plan(fast=False)
    rep = validate_plan(WALK, plan, waypoints=np.array([[20.0, 50.0], [40.0, 50.0]]))
    (v,) = rep.violations
    assert v.check == "waypoints" and "waypoint 1" in v.message and rep.waypoints_from == "caller"


def test_the_stated_dt_must_be_the_samples_spacing():
    plan = _loose_plan(fast=False)
    lying = replace(plan, params=replace(plan.params, dt=1.0))  # states 1.0 s, samples 0.5 s apart
    rep = validate_plan(WALK, lying)
    assert {v.check for v in rep.violations} == {"times"} and len(rep.violations) == plan.n - 1
    late = replace(plan, t=plan.t + 0.5)
    assert [v.sample for v in validate_plan(WALK, late).violations] == [0]


def _cli(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "camtrack.cli", "validate", *args], capture_output=True, text=True,
                          timeout=120)


def test_cli_validates_against_the_request(tmp_path):
    scene_file, plan_file, req_file = tmp_path / "walk.json", tmp_path / "plan.json", tmp_path / "req.json"
    scene_file.write_text(json.dumps(WALK.to_dict()))
    plan_file.write_text(json.dumps(_loose_plan().to_dict()))
    req_file.write_text(json.dumps(REQUEST))
    own = _cli(str(scene_file), str(plan_file))
    assert own.returncode == 0, own.stdout + own.stderr
    assert "no --request" in own.stdout and "plan's own limits" in own.stdout and "valid:" in own.stdout
    r = _cli(str(scene_file), str(plan_file), "--request", str(req_file))
    assert r.returncode == 1, r.stdout + r.stderr
    assert "INVALID" in r.stdout and "limits from the caller" in r.stdout
    assert "v_max = 20" in r.stdout and "speed" in r.stdout and "view_angle" in r.stdout
    other = tmp_path / "other.json"
    other.write_text(json.dumps({"scene_id": "factory"}))
    r = _cli(str(scene_file), str(plan_file), "--request", str(other))
    assert r.returncode == 2 and "scene_id 'factory'" in r.stderr and "not" in r.stderr and r.stdout == ""
    bad = tmp_path / "bad.json"
    bad.write_text(json.dumps({**REQUEST, "params": {"v_max": -1}}))
    r = _cli(str(scene_file), str(plan_file), "--request", str(bad))
    assert r.returncode == 2 and "params.v_max" in r.stderr


def test_cli_reports_a_mid_interval_violation(tmp_path):
    sc = make_scene(box("pillar", 40.9, 54.0, 41.1, 56.0, blocks="view"))
    (tmp_path / "s.json").write_text(json.dumps(sc.to_dict()))
    (tmp_path / "p.json").write_text(json.dumps(_pillar_plan(sc).to_dict()))
    r = _cli(str(tmp_path / "s.json"), str(tmp_path / "p.json"))
    assert r.returncode == 1 and "interval 0 at t = 0.25 s" in r.stdout and "'pillar'" in r.stdout


# -- the API ------------------------------------------------------------------------------------------------

def test_interval_violations_takes_plain_arrays():
    sc = make_scene(box("pillar", 40.9, 54.0, 41.1, 56.0, blocks="view"))
    plan = _pillar_plan(sc)
    (v,) = interval_violations(sc, plan.t.tolist(), plan.target.tolist(), plan.camera.tolist(), BASE)
    assert (v.check, v.interval, v.tau, v.obstacle) == ("occlusion", 0, 0.5, "pillar")
    assert interval_violations(sc, plan.t[:1], plan.target[:1], plan.camera[:1], BASE) == []
    with pytest.raises(ValueError, match="expected t"):
        interval_violations(sc, plan.t, plan.target[:, :2], plan.camera, BASE)
    bad = plan.camera.copy()
    bad[0, 0] = np.nan
    with pytest.raises(ValueError, match="non-finite"):
        interval_violations(sc, plan.t, plan.target, bad, BASE)


def test_a_cone_not_proved_within_the_depth_is_reported_as_such():
    params = replace(BASE, must_see_width=0.1)
    sc = make_scene(box("pillar", 40.6, 54.0, 40.61, 56.0, blocks="both"))
    plan = _pillar_plan(sc, params)
    (v,) = interval_violations(sc, plan.t, plan.target, plan.camera, params, depth=2)
    assert (v.check, v.interval, v.obstacle, v.unproved) == ("occlusion", 0, "pillar", True)
    assert "not proved" in v.message and "2 halvings" in v.message
    assert not validate_plan(sc, replace(plan, params=params)).ok


def test_sample_violations_are_not_repeated_by_their_intervals():
    sc = make_scene(box("pillar", 39.5, 54.0, 41.5, 56.0, blocks="view"))  # in every cone
    plan = _pillar_plan(sc)
    iv = interval_violations(sc, plan.t, plan.target, plan.camera, BASE)
    assert [(v.interval, v.tau) for v in iv] == [(0, 0.0)]  # a closed interval: its ends count
    rep = validate_plan(sc, plan)
    assert [(v.sample, v.interval) for v in rep.violations] == [(0, None), (1, None)]


def test_violation_and_report_stay_compatible():
    v = Violation("speed", "too fast", 3, 1.5)
    assert (v.interval, v.tau, v.obstacle, v.unproved) == (None, None, None, False)
    assert str(v) == "sample 3 (t = 1.500 s): speed: too fast"
    r = ValidationReport((), 5, ("times",))
    assert r.ok and r.summary().startswith("valid: 5 samples")


def test_the_sample_only_option_misses_what_is_between():
    """``continuous=False`` makes the checks at the samples only, and says so; they miss the
    pillar between the samples that the default (continuous) checks find."""
    sc = make_scene(box("pillar", 40.9, 54.0, 41.1, 56.0, blocks="view"))
    old = validate_plan(sc, _pillar_plan(sc), continuous=False)
    assert old.ok and not old.continuous and "at the samples only" in old.summary()
    assert not validate_plan(sc, _pillar_plan(sc)).ok
