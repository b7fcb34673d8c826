"""Real layout maps plan with no parameters: every map in ``tests/data`` (ROS, MovingAI with
``.scen``, HouseExpo, GeoJSON, IMDF, the USC coverage benchmark) imports, and a tour across
it plans ``ok`` with the scene's defaults and passes the validator; where a camera with the
defaults cannot follow, a defaulted view preference is fitted to the tour (the plan says
which, and the default really is infeasible), or, where none helps, the answer is
``infeasible`` with a suggestion that, applied, plans ``ok``.

The validator checks every instant between samples too (its default).
"""

from __future__ import annotations

import pytest

from _real_maps import MAPS, load, tour
from camtrack.defaults import effective_params, scene_defaults
from camtrack.planner import plan_tour
from camtrack.request import PlanRequest
from camtrack.validate import validate_plan


def _request(scene, wps) -> PlanRequest:
    """The request a user sends with no parameters (the CLI's and the API's path)."""
    return PlanRequest.from_dict({"scene": scene.to_dict(), "waypoints": wps.tolist()}, scene_lookup=lambda s: None)


@pytest.mark.parametrize("name", sorted(MAPS))
def test_real_map_plans_with_no_parameters(name):
    scene = load(name)
    expected = MAPS[name][2]
    wps = tour(scene)
    req = _request(scene, wps)
    assert req.params == scene_defaults(scene)  # nothing given: the scene's defaults, not the paper's
    plan = req.run()
    assert plan.status == ("ok" if expected == "fitted" else expected), (name, plan.failure and plan.failure.message)
    assert bool(plan.fitted) == (expected == "fitted"), plan.fitted
    if plan.status == "ok":
        report = validate_plan(scene, plan)
        assert report.ok, report.summary()
        for f in plan.fitted:  # the default was truly infeasible, and the fitted value is planned
            assert getattr(plan.params, f["param"]) == f["value"] != f["default"] == getattr(req.params, f["param"])
            assert plan_tour(scene, waypoints=wps, params=req.params).status == "infeasible"
            assert f["param"] in f["message"] and f["unit"] in f["message"]
        return
    sug = plan.failure.suggestion
    if sug is None:  # no single change fixes it: the message says what was tried, and it is true
        assert "no change of one parameter" in plan.failure.message
        assert plan_tour(scene, waypoints=wps, params=effective_params(scene, {"l_min": scene_defaults(scene).guide_radius
                                                                               + scene_defaults(scene).camera_radius})
                         ).status == "infeasible"
        return
    assert sug["unit"] and sug["message"].endswith(sug["unit"]) and sug["param"] in sug["message"]
    fixed = plan_tour(scene, waypoints=wps, params=effective_params(scene, {sug["param"]: sug["value"]}))
    assert fixed.status == "ok", sug
    assert validate_plan(scene, fixed).ok


def test_metric_maps_get_human_scale_and_unitless_the_papers_scaled():
    house = load("ros/aws_small_house")
    arena = load("movingai/arena")
    assert house.units == "m" and scene_defaults(house).l_max == 5.0
    assert arena.units != "m" and scene_defaults(arena).l_max == pytest.approx(60 * 49 / 128)
