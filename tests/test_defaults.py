"""Scale-aware defaults, parameter specs for the page, and the search-size estimate."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

import camtrack
from camtrack import ParamsError, Scene
from camtrack.defaults import scene_defaults, scene_scale
from camtrack.specs import param_specs
from camtrack.estimate import SizeLimits, check_size, estimate
from camtrack.tracking import TargetTrajectory, TrackingSpace


def _scene(units: str, size: float) -> Scene:
    return Scene.from_dict({"name": "s", "units": units, "bounds": [0, 0, size, size / 2], "obstacles": []})


def test_paper_scenes_get_the_papers_numbers():
    sc = camtrack.bundled_scene("paper-fig4")
    p = scene_defaults(sc)
    assert (p.l_min, p.l0, p.l_max, p.dphi_deg, p.fov_half_angle_deg) == (12.0, 20.0, 60.0, 3.0, 15.0)
    assert p.dt == 0.5  # the paper's stated time step, from the scene's tour
    bare = scene_defaults(replace(sc, tour=replace(sc.tour, params={})))
    assert bare.dt is None and math.isclose(bare.time_step, bare.step / bare.v_max)
    assert replace(bare, dt=0.5, guide_heading_deg=None) == camtrack.Params()  # unit-less 128: the paper's set


def test_metric_scenes_get_human_scale_in_their_unit():
    m = scene_defaults(_scene("m", 40))
    cm = scene_defaults(_scene("cm", 4000))
    assert (m.l_min, m.l0, m.l_max, m.guide_radius, m.v_max) == (1.0, 2.5, 5.0, 0.3, 2.0)
    assert math.isclose(cm.l0, 250.0) and math.isclose(cm.v_max, 200.0) and cm.dphi_deg == m.dphi_deg
    assert scene_scale(_scene("ft", 100)).metric and not scene_scale(_scene("cell", 32)).metric


def test_unitless_scenes_scale_the_papers_set_with_their_size():
    small = scene_defaults(_scene("cell", 32))
    assert math.isclose(small.l_max, 60 * 32 / 128) and math.isclose(small.guide_radius, 0.5 * 32 / 128)


def test_tour_params_override_the_defaults():
    sc = camtrack.bundled_scene("westport")
    p = scene_defaults(sc)
    assert p.l_max == sc.tour.params["l_max"] and p.camera_radius == sc.tour.params["camera_radius"]


def test_specs_cover_every_parameter_with_the_scenes_units():
    specs = {s.name: s for s in param_specs(camtrack.bundled_scene("westport"))}
    assert set(specs) >= ({f for f in camtrack.Params.__dataclass_fields__} - {"grid"}) | {"time", "direction",
                                                                                         "distance", "movement"}
    assert "grid" not in specs  # still read for old requests, but the exact guide uses no grid
    assert specs["l0"].unit == "m" and specs["l0"].step == pytest.approx(0.01) and specs["v_max"].unit == "m/s"
    assert specs["l0"].minimum <= specs["l0"].default <= specs["l0"].maximum
    assert specs["queue"].kind == "choice" and "single" in specs["queue"].choices
    for s in specs.values():
        assert all(v is None or math.isfinite(v) for v in (s.minimum, s.maximum, s.step)), s


def test_estimate_matches_the_real_grid():
    sc = camtrack.bundled_scene("paper-fig4")
    p = scene_defaults(sc)
    size = estimate(sc, sc.tour.waypoints, p)
    n = 10
    sp = TrackingSpace(TargetTrajectory(np.arange(n) * 0.5, np.zeros((n, 2)), np.zeros(n)), p)
    assert (size.n_phi, size.n_l) == (sp.n_phi, sp.n_l)
    plan = camtrack.plan_tour(sc, params=p)
    assert size.steps <= plan.n  # a lower bound: the guide's path is never shorter than the straight lines


def test_size_check_refuses_a_huge_search_at_once_naming_the_fix():
    sc = camtrack.bundled_scene("paper-fig4")
    p = replace(scene_defaults(sc), dt=0.5, dphi_deg=0.01)
    with pytest.raises(ParamsError) as e:
        check_size(estimate(sc, sc.tour.waypoints, p), p, SizeLimits(max_nodes=5_000_000))
    assert e.value.where == "params.dphi_deg" and "at least" in e.value.message
    fix = float(e.value.message.rsplit("at least ", 1)[1])
    ok = replace(p, dphi_deg=fix * 1.01)
    check_size(estimate(sc, sc.tour.waypoints, ok), ok, SizeLimits(max_nodes=5_000_000))  # the fix fits
    derived = replace(p, dt=None, dphi_deg=1e-6)
    with pytest.raises(ParamsError, match="dphi_deg") as e:
        check_size(estimate(sc, sc.tour.waypoints, derived), derived)
    assert e.value.where == "params.dphi_deg"
