"""The beam planner (issue 11, "the fast planner is far from the best"): near-optimal on the
bundled scenes under the paper's three weightings, never infeasible where the optimal
planner finds a plan, and its band tables the same codes as the full ones; and the optimal
planner the default everywhere."""

from __future__ import annotations

import json
from dataclasses import replace

import numpy as np
import pytest
from _golden import PAPER_CASES

from camtrack.bundled import bundled_scene
from camtrack.cli import build_parser, main
from camtrack.params import Params, Weights
from camtrack.planner import DEFAULT_PLANNER, PLANNERS, plan_tour, track
from camtrack.request import PlanRequest
from camtrack.scene import Scene
from camtrack.tracking import TargetTrajectory, TrackingProblem, optimal_search
from camtrack.tracking.beam import BeamOptions, band_columns, beam_search
from camtrack.tracking.table import OUTSIDE_BAND
from camtrack.validate import validate_plan

#: The bundled scenes whose default tours plan on this branch (the real maps' tours need
#: the scene defaults wired into planning first, issue 10).
SCENES = ["factory", "museum", "paper-fig3", "paper-fig4", "westport"]
GAP = 0.10


@pytest.mark.parametrize("case", sorted(PAPER_CASES))
@pytest.mark.parametrize("sid", SCENES)
def test_beam_is_within_ten_percent_of_the_optimum(sid, case):
    scene, w = bundled_scene(sid), Weights(**PAPER_CASES[case])
    beam = plan_tour(scene, weights=w, planner="beam")
    opt = plan_tour(scene, weights=w, planner="optimal")
    assert beam.status == opt.status == "ok"
    assert beam.n == opt.n
    assert beam.stats.cost <= (1 + GAP) * opt.stats.cost + 1e-6, (beam.stats.cost, opt.stats.cost)
    assert beam.stats.beam_widenings == 0  # the first band holds a path on every bundled tour


def _corridor_scene() -> tuple[Scene, Params]:
    """The guide walks east facing north (sideways, as in the paper's figures): "behind" is
    south, where a long wall stands; the only legal cameras are far off to the east or west."""
    scene = Scene.from_dict({
        "name": "corridor", "bounds": [0, 0, 100, 60],
        "obstacles": [{"id": "wall", "polygon": [[0, 20], [100, 20], [100, 27], [0, 27]]}],
        "tour": {"waypoints": [[40, 30], [60, 30]]}})
    params = Params(l_min=4.0, l0=8.0, l_max=16.0, dphi_deg=6.0, v_max=6.0, guide_heading_deg=90.0)
    return scene, params


def _corridor_problem():
    from camtrack.guide import plan_guide

    scene, params = _corridor_scene()
    g = plan_guide(scene, scene.tour.waypoints, params)
    traj = TargetTrajectory(g.t, g.xy, g.theta)
    return TrackingProblem.build(scene, traj, params, Weights(direction=100), legality="table")


def test_widening_finds_the_corridor_a_narrow_band_misses():
    problem = _corridor_problem()
    opt = optimal_search(problem)
    assert opt.status == "ok" and np.abs(opt.phi[1:]).min() > np.radians(60)  # only far from "behind"
    narrow = BeamOptions(half_width_deg=12, use_bfp=False, widenings=1)
    out = beam_search(_corridor_problem(), options=narrow)
    assert out.result.status == "ok"
    assert out.widened == 2  # 12 and 24 degrees hold no path: the full DP found it
    xy = problem.space.camera_xy(np.arange(problem.space.n_t), out.result.phi, out.result.l)
    xo = problem.space.camera_xy(np.arange(problem.space.n_t), opt.phi, opt.l)
    assert problem.cost.path_cost(out.result.phi, out.result.l, xy) == pytest.approx(
        problem.cost.path_cost(opt.phi, opt.l, xo))
    once = beam_search(_corridor_problem(), options=BeamOptions(half_width_deg=40, use_bfp=False, widenings=1))
    assert once.result.status == "ok" and once.widened == 1  # 80 degrees reach the corridor


def test_beam_plans_the_corridor_and_says_infeasible_only_with_the_optimum():
    scene, params = _corridor_scene()
    beam = plan_tour(scene, params=params, planner="beam")
    assert beam.planner == "beam" and beam.status == "ok"
    # l_max too short to reach round the wall's end: nothing is legal, both say so alike
    blocked = replace(params, phi_range_deg=60.0)
    b = plan_tour(scene, params=blocked, planner="beam")
    o = plan_tour(scene, params=blocked, planner="optimal")
    assert b.status == o.status == "infeasible"
    assert b.failure.time_index == o.failure.time_index and b.failure.reasons == o.failure.reasons


def test_band_tables_are_the_full_tables_inside_the_band():
    from camtrack.tracking.table import forget_shared_tables

    forget_shared_tables()  # tables of its own: none left by other tests of this problem
    problem = _corridor_problem()
    table = problem.validity
    sp = problem.space
    band = band_columns(sp, [np.full(sp.n_t, 0.3)], np.radians(20))
    assert 0 < band.sum() < band.size
    part = table.band_tables(0, sp.n_t, band).reshape(sp.n_t, sp.n_phi, sp.n_l)
    assert table.columns_known() == band.sum()  # only the band was tabulated
    full = problem.validity.slice_tables(0, sp.n_t).reshape(sp.n_t, sp.n_phi, sp.n_l)
    np.testing.assert_array_equal(part[band], full[band])
    assert (part[~band] == OUTSIDE_BAND).all() and (full != OUTSIDE_BAND).all()
    k = sp.n_t // 2
    phi, l = np.repeat(sp.phi, sp.n_l), np.tile(sp.l, sp.n_phi)
    np.testing.assert_array_equal(full[k].ravel(), table.compute(k, phi, l))


def test_beam_plans_validate():
    # the validator's default on this branch (sample checks for the tests listed in
    # camtrack/validate/interim.py, until the planners guarantee every instant)
    for sid, case in [("factory", "c-direction"), ("paper-fig3", "d-movement"), ("westport", "b-distance")]:
        scene = bundled_scene(sid)
        plan = plan_tour(scene, weights=Weights(**PAPER_CASES[case]), planner="beam")
        report = validate_plan(scene, plan)
        assert plan.status == "ok" and report.ok, (sid, case, report.summary())


def test_time_weight_changes_nothing_under_beam():
    # f1 sums to the same over every complete path: the page says "inactive" (params.js)
    scene = bundled_scene("paper-fig3")
    for planner in ("beam", "optimal"):
        a = plan_tour(scene, weights=Weights(time=0, direction=100, distance=0), planner=planner)
        b = plan_tour(scene, weights=Weights(time=5000, direction=100, distance=0), planner=planner)
        np.testing.assert_array_equal(a.camera, b.camera)


def test_optimal_is_the_default_everywhere(tmp_path):
    assert DEFAULT_PLANNER == "optimal" and set(PLANNERS) == {"beam", "bfp", "optimal"}
    scene = bundled_scene("paper-fig3")
    assert plan_tour(scene).planner == "optimal"
    assert PlanRequest.from_dict({"scene_id": "paper-fig3"}, scene_lookup=bundled_scene).planner == "optimal"
    assert PlanRequest.from_dict({"scene_id": "paper-fig3", "planner": "bfp"},
                                 scene_lookup=bundled_scene).planner == "bfp"
    out = tmp_path / "plan.json"
    assert main(["plan", "paper-fig3", "--out", str(out), "--quiet"]) == 0
    assert json.loads(out.read_text())["planner"] == "optimal"
    args = build_parser().parse_args(["plan", "paper-fig3", "--planner", "beam"])
    assert args.planner == "beam"
    res, camera, stats = track(scene, _traj(scene), weights=Weights(), params=Params())
    assert res.status == "ok" and stats.legality == "table"


def _traj(scene):
    from camtrack.guide import plan_guide

    g = plan_guide(scene, scene.tour.waypoints, Params())
    return TargetTrajectory(g.t, g.xy, g.theta)
