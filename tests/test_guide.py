"""The guide's path: exact clearance, time sampling, waypoints, headings and errors."""

from __future__ import annotations

import math
import re
import time
from dataclasses import replace

import numpy as np
import pytest
import shapely
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from camtrack.guide import GuideError, GuidePath, SearchTimeout, plan_guide
from camtrack.params import Params
from camtrack.scene.model import Scene, SceneError


def box(oid: str, x0: float, y0: float, x1: float, y1: float, blocks: str = "both") -> dict:
    return {"id": oid, "polygon": [[x0, y0], [x1, y0], [x1, y1], [x0, y1]], "blocks": blocks}


def scene(bounds, *obstacles) -> Scene:
    return Scene.from_dict({"bounds": list(bounds), "obstacles": list(obstacles)})


P = Params(dt=0.5, guide_speed=1.0, guide_radius=0.5, waypoint_tolerance=1.0, max_turn_rate_deg=30.0)


def assert_valid(sc: Scene, wps: np.ndarray, gp: GuidePath, params: Params) -> None:
    """Every invariant of a guide path."""
    wps = np.asarray(wps, dtype=float)
    dt = params.time_step
    r = params.guide_radius
    poly = gp.polyline
    # exact clearance of every polyline segment
    segs = shapely.linestrings(np.stack([poly[:-1], poly[1:]], axis=1))
    nonzero = np.hypot(*np.diff(poly, axis=0).T) > 0
    if sc.obstacles:
        d = shapely.distance(sc.any_geometry, segs[nonzero])
        assert np.all(d >= r) if r > 0 else np.all(d > 0), d.min()
    xmin, ymin, xmax, ymax = sc.bounds
    assert np.all(poly[:, 0] >= xmin + r) and np.all(poly[:, 0] <= xmax - r)
    assert np.all(poly[:, 1] >= ymin + r) and np.all(poly[:, 1] <= ymax - r)
    # evenly spaced in time
    assert gp.t.shape == (gp.n,) and gp.xy.shape == (gp.n, 2) and gp.theta.shape == (gp.n,)
    np.testing.assert_allclose(gp.t, np.arange(gp.n) * dt)
    # speed bound
    steps = np.hypot(*np.diff(gp.xy, axis=0).T)
    assert np.all(steps <= params.guide_speed * dt + 1e-9)
    # waypoints in order within tolerance; the last sample is the last waypoint
    wi = gp.waypoint_index
    assert wi.shape == (len(wps),) and wi[0] == 0 and wi[-1] == gp.n - 1
    assert np.all(np.diff(wi) >= 0)
    assert np.all(np.hypot(*(gp.xy[wi] - wps).T) <= params.waypoint_tolerance)
    np.testing.assert_array_equal(gp.xy[-1], wps[-1])
    # waypoints are polyline vertices, in order
    pos = [int(np.nonzero(np.all(poly == w, axis=1))[0][0]) for w in wps[:1]]
    for w in wps[1:]:
        hits = np.nonzero(np.all(poly[pos[-1]:] == w, axis=1))[0]
        assert len(hits), f"waypoint {w} is not a polyline vertex"
        pos.append(pos[-1] + int(hits[0]))
    # every polyline vertex is a sample, in order, and the samples from one vertex to the next
    # lie on that segment: moving linearly between consecutive samples, the guide stays on the
    # polyline (point-to-segment distances in numpy: GEOS divides by zero on segments of
    # denormal length, which random scenes do produce)
    at = [0]
    for v in poly[1:]:
        hits = np.nonzero(np.all(gp.xy[at[-1]:] == v, axis=1))[0]
        assert len(hits), f"vertex {v} is not a sample"
        at.append(at[-1] + int(hits[0]))
    assert at[-1] == gp.n - 1
    for k in range(len(poly) - 1):
        pa, ab = poly[k], poly[k + 1] - poly[k]
        q = gp.xy[at[k]:at[k + 1] + 1]
        u = np.clip(((q - pa) @ ab) / max(float(ab @ ab), 1e-300), 0.0, 1.0)
        assert np.all(np.hypot(*(pa + u[:, None] * ab - q).T) < 1e-9)
    # heading: finite, wrapped, rate limited (or fixed)
    assert np.all(np.isfinite(gp.theta)) and np.all(np.abs(gp.theta) <= math.pi)
    if params.guide_heading_deg is None:
        dth = (np.diff(gp.theta) + math.pi) % (2 * math.pi) - math.pi
        assert np.all(np.abs(dth) <= math.radians(params.max_turn_rate_deg) * dt + 1e-9)
    else:
        np.testing.assert_allclose(np.cos(gp.theta), math.cos(math.radians(params.guide_heading_deg)), atol=1e-12)
        np.testing.assert_allclose(np.sin(gp.theta), math.sin(math.radians(params.guide_heading_deg)), atol=1e-12)


def test_straight_line_when_nothing_in_the_way() -> None:
    sc = scene((0, 0, 20, 20), box("far", 15, 15, 19, 19))
    wps = np.array([[2.0, 2.0], [12.0, 2.0], [12.0, 10.0]])
    gp = plan_guide(sc, wps, P)
    np.testing.assert_array_equal(gp.polyline, wps)
    assert gp.grid_expanded == 0
    assert_valid(sc, wps, gp, P)
    # 10 m at 0.5 m per step = 20 steps, then 8 m = 16 steps
    assert gp.n == 1 + 20 + 16
    assert gp.waypoint_index.tolist() == [0, 20, 36]
    np.testing.assert_allclose(gp.xy[1], [2.5, 2.0])


def test_goes_around_a_wall() -> None:
    sc = scene((0, 0, 20, 20), box("wall", 9, 0, 11, 15))
    wps = np.array([[3.0, 5.0], [17.0, 5.0]])
    gp = plan_guide(sc, wps, P)
    assert_valid(sc, wps, gp, P)
    assert len(gp.polyline) > 2
    assert gp.grid_expanded > 0
    # the detour passes above the wall's top (y = 15) by the radius
    assert gp.polyline[:, 1].max() >= 15.5 - 1e-9
    length = np.hypot(*np.diff(gp.polyline, axis=0).T).sum()
    # shortened: close to the taut string over the wall's two top corners (+ radius)
    taut = 2 * math.hypot(6.0, 10.5) + 2.0
    assert taut - 1e-6 <= length <= taut * 1.05


def test_view_only_obstacles_block_the_guide() -> None:
    sc = scene((0, 0, 20, 20), box("curtain", 9, 0, 11, 15, blocks="view"))
    wps = np.array([[3.0, 5.0], [17.0, 5.0]])
    gp = plan_guide(sc, wps, P)
    assert_valid(sc, wps, gp, P)
    assert gp.polyline[:, 1].max() >= 15.5 - 1e-9


def test_small_pin_on_the_straight_line_is_walked_around_closely() -> None:
    # a 0.2 m pin on the diagonal: the path bends around its corner, close to the taut string
    sc = scene((0, 0, 4, 4), box("pin", 1.9, 1.9, 2.1, 2.1))
    params = replace(P, guide_radius=0.1)
    wps = np.array([[0.5, 0.5], [3.5, 3.5]])
    gp = plan_guide(sc, wps, params)
    assert_valid(sc, wps, gp, params)
    assert len(gp.polyline) > 2
    length = np.hypot(*np.diff(gp.polyline, axis=0).T).sum()
    corner = np.array([1.9, 2.1])  # around the pin's top-left corner (or its mirror image)
    taut = 2 * math.sqrt(float(np.sum((corner - wps[0]) ** 2)) - 0.1 ** 2) + 0.1 * 0.5  # tangents + a short arc
    assert taut - 0.05 <= length <= taut + 0.05


def test_fixed_heading_honoured() -> None:
    sc = scene((0, 0, 20, 20), box("wall", 9, 0, 11, 15))
    wps = np.array([[3.0, 5.0], [17.0, 5.0]])
    params = replace(P, guide_heading_deg=90.0)
    gp = plan_guide(sc, wps, params)
    assert_valid(sc, wps, gp, params)
    np.testing.assert_allclose(gp.theta, math.pi / 2)


def test_heading_follows_path_rate_limited() -> None:
    sc = scene((0, 0, 20, 20))
    wps = np.array([[2.0, 2.0], [12.0, 2.0], [2.0, 2.0]])  # a U-turn
    params = replace(P, max_turn_rate_deg=30.0)
    gp = plan_guide(sc, wps, params)
    assert_valid(sc, wps, gp, params)
    assert gp.theta[0] == pytest.approx(0.0)  # the first segment's direction
    k = gp.waypoint_index[1]
    lim = math.radians(30.0) * params.time_step
    # the turn of 180 degrees takes 180 / 15 = 12 steps, starting at the waypoint's sample
    assert gp.theta[k - 1] == pytest.approx(0.0)
    assert abs(gp.theta[k]) == pytest.approx(lim)
    assert abs(abs(gp.theta[k + 11]) - math.pi) < 1e-9
    assert abs(gp.theta[k + 10]) < math.pi - lim / 2
    # a fast turn rate follows the path at once
    gp2 = plan_guide(sc, wps, replace(P, max_turn_rate_deg=1000.0))
    assert abs(abs(gp2.theta[k]) - math.pi) < 1e-9


def test_initial_heading_continues_a_replanned_tour() -> None:
    sc = scene((0, 0, 20, 20))
    wps = np.array([[2.0, 2.0], [12.0, 2.0]])
    gp = plan_guide(sc, wps, P, initial_heading=math.pi / 2)
    assert_valid(sc, wps, gp, P)
    lim = math.radians(P.max_turn_rate_deg) * P.time_step
    assert gp.theta[0] == pytest.approx(math.pi / 2)
    assert gp.theta[1] == pytest.approx(math.pi / 2 - lim)
    assert gp.theta[6] == pytest.approx(0.0, abs=1e-12)
    fixed = replace(P, guide_heading_deg=30.0)
    np.testing.assert_allclose(plan_guide(sc, wps, fixed, initial_heading=1.0).theta, math.radians(30.0))


def test_turn_wraps_the_short_way() -> None:
    sc = scene((0, 0, 20, 20))
    # heading from ~+170 deg to ~-170 deg: the short turn is 20 degrees through 180
    wps = np.array([[18.0, 9.0], [8.0, 10.7632698], [2.0, 9.7052]])
    gp = plan_guide(sc, wps, P)
    assert_valid(sc, wps, gp, P)
    assert np.all(np.abs(gp.theta) > math.radians(160))


def test_speed_larger_than_tolerance_still_visits_waypoints() -> None:
    sc = scene((0, 0, 40, 40))
    params = replace(P, guide_speed=5.0, waypoint_tolerance=0.5)  # 2.5 m per step
    wps = np.array([[2.0, 2.0], [3.3, 2.0], [30.0, 20.0], [30.0, 21.0]])
    gp = plan_guide(sc, wps, params)
    assert_valid(sc, wps, gp, params)
    np.testing.assert_array_equal(gp.xy[gp.waypoint_index], wps)


def test_repeated_waypoint() -> None:
    sc = scene((0, 0, 20, 20))
    wps = np.array([[2.0, 2.0], [5.0, 2.0], [5.0, 2.0], [5.0, 6.0]])
    gp = plan_guide(sc, wps, P)
    assert_valid(sc, wps, gp, P)
    assert gp.waypoint_index[1] == gp.waypoint_index[2]


def test_unreachable_waypoint_names_its_index() -> None:
    ring = {"id": "pen", "polygon": [[12, 12], [18, 12], [18, 18], [12, 18]],
            "holes": [[[13, 13], [17, 13], [17, 17], [13, 17]]]}
    sc = scene((0, 0, 20, 20), ring)
    wps = np.array([[2.0, 2.0], [8.0, 2.0], [15.0, 15.0]])
    with pytest.raises(GuideError) as info:
        plan_guide(sc, wps, P)
    assert info.value.where == "waypoints[2]"
    assert "waypoint 2 at [15, 15] cannot be reached from waypoint 1" in str(info.value)
    assert "no passage joins them, whatever the guide's radius" in str(info.value)
    assert isinstance(info.value, SceneError)
    with pytest.raises(GuideError, match="no passage joins them"):
        plan_guide(sc, wps, replace(P, guide_radius=0.0))


def test_narrow_gap_unreachable_for_a_wide_guide() -> None:
    sc = scene((0, 0, 20, 20), box("a", 9, 0, 11, 9.6), box("b", 9, 10.4, 11, 20))
    wps = np.array([[3.0, 10.0], [17.0, 10.0]])
    with pytest.raises(GuideError) as info:
        plan_guide(sc, wps, P)  # the gap is 0.8 wide, the guide 1.0
    assert info.value.where == "waypoints[1]"
    m = re.search(r"blocked by a passage (\S+) m wide at \[(\S+), (\S+)\]; feasible with guide_radius <= (\S+)$",
                  info.value.message)
    assert m, info.value.message
    width, x, y, fit = (float(v) for v in m.groups())
    assert width == pytest.approx(0.8, rel=1e-3)
    assert 9 <= x <= 11 and y == pytest.approx(10.0, abs=1e-3)  # somewhere along the 2 m long gap
    assert 0.39 <= fit <= 0.4
    assert_valid(sc, wps, plan_guide(sc, wps, replace(P, guide_radius=fit)), replace(P, guide_radius=fit))
    gp = plan_guide(sc, wps, replace(P, guide_radius=0.3))
    assert_valid(sc, wps, gp, replace(P, guide_radius=0.3))
    with pytest.raises(GuideError):
        plan_guide(sc, wps, replace(P, guide_radius=0.401))


@pytest.mark.parametrize("blocks", ["both", "motion", "view"])
def test_waypoint_inside_obstacle(blocks: str) -> None:
    sc = scene((0, 0, 20, 20), box("crate", 5, 5, 8, 8, blocks=blocks))
    wps = np.array([[2.0, 2.0], [6.0, 6.0], [15.0, 2.0]])
    with pytest.raises(GuideError, match="inside .*obstacle 'crate'") as info:
        plan_guide(sc, wps, P)
    assert info.value.where == "waypoints[1]"


def test_waypoint_too_close_to_obstacle() -> None:
    sc = scene((0, 0, 20, 20), box("crate", 5, 5, 8, 8))
    wps = np.array([[2.0, 2.0], [8.2, 6.0]])
    with pytest.raises(GuideError, match="closer than guide_radius") as info:
        plan_guide(sc, wps, P)
    assert info.value.where == "waypoints[1]"


@pytest.mark.parametrize(
    ("wps", "where", "match"),
    [
        ([[2.0, 2.0]], "waypoints", "at least 2"),
        ([[2.0, 2.0], [25.0, 2.0]], "waypoints[1]", "outside the bounds"),
        ([[0.2, 2.0], [5.0, 2.0]], "waypoints[0]", "edge of the bounds"),
        ([[2.0, 2.0], [5.0, float("nan")]], "waypoints[1]", "non-finite"),
        ([1.0, 2.0, 3.0], "waypoints", "shape"),
    ],
)
def test_bad_waypoints(wps, where, match) -> None:
    sc = scene((0, 0, 20, 20))
    with pytest.raises(GuideError, match=match) as info:
        plan_guide(sc, np.array(wps), P)
    assert info.value.where == where


def test_max_steps_limit() -> None:
    sc = scene((0, 0, 20, 20))
    wps = np.array([[2.0, 2.0], [18.0, 2.0]])  # 32 steps, 33 samples
    assert plan_guide(sc, wps, replace(P, max_steps=33)).n == 33
    with pytest.raises(GuideError, match="max_steps = 32") as info:
        plan_guide(sc, wps, replace(P, max_steps=32))
    assert info.value.where == "params.max_steps"


def test_deterministic() -> None:
    sc = scene((0, 0, 20, 20), box("wall", 9, 0, 11, 15), box("w2", 3, 10, 6, 19))
    wps = np.array([[3.0, 5.0], [17.0, 5.0], [4.0, 8.0], [8.0, 18.0]])
    a, b = plan_guide(sc, wps, P), plan_guide(sc, wps, P)
    np.testing.assert_array_equal(a.xy, b.xy)
    np.testing.assert_array_equal(a.theta, b.theta)
    assert_valid(sc, wps, a, P)


def test_grazing_at_exactly_the_radius_is_clear() -> None:
    sc = scene((0, 0, 20, 20), box("bench", 5, 0, 8, 3))
    wps = np.array([[2.0, 3.5], [12.0, 3.5]])  # passes the bench's top at exactly 0.5
    gp = plan_guide(sc, wps, P)
    np.testing.assert_array_equal(gp.polyline, wps)
    assert_valid(sc, wps, gp, P)


def test_deadline_passed_raises_search_timeout() -> None:
    sc = scene((0, 0, 20, 20), box("wall", 9, 0, 11, 15))
    wps = np.array([[3.0, 5.0], [17.0, 5.0]])
    with pytest.raises(SearchTimeout):
        plan_guide(sc, wps, P, deadline=time.monotonic() - 1.0)
    assert plan_guide(sc, wps, P, deadline=time.monotonic() + 60.0).n > 2


def test_zero_radius_guide() -> None:
    sc = scene((0, 0, 20, 20), box("wall", 9, 0, 11, 15))
    params = replace(P, guide_radius=0.0)
    wps = np.array([[3.0, 5.0], [17.0, 5.0]])
    gp = plan_guide(sc, wps, params)
    assert_valid(sc, wps, gp, params)


@st.composite
def box_scenes(draw):
    size = 20.0
    n = draw(st.integers(0, 6))
    obs = []
    for i in range(n):
        x0 = draw(st.floats(0, size - 1, allow_nan=False))
        y0 = draw(st.floats(0, size - 1, allow_nan=False))
        w = draw(st.floats(0.2, 8, allow_nan=False))
        h = draw(st.floats(0.2, 8, allow_nan=False))
        blocks = draw(st.sampled_from(["both", "motion", "view"]))
        obs.append(box(f"b{i}", x0, y0, min(x0 + w, size), min(y0 + h, size), blocks))
    k = draw(st.integers(2, 4))
    wps = [[draw(st.floats(0, size, allow_nan=False)), draw(st.floats(0, size, allow_nan=False))]
           for _ in range(k)]
    radius = draw(st.sampled_from([0.0, 0.3, 0.5, 1.0]))
    heading = draw(st.sampled_from([None, 45.0]))
    return scene((0, 0, size, size), *obs), np.array(wps), replace(P, guide_radius=radius, guide_heading_deg=heading)


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(box_scenes())
def test_property_random_box_scenes(case) -> None:
    sc, wps, params = case
    try:
        gp = plan_guide(sc, wps, params)
    except GuideError as exc:
        assert exc.where.startswith("waypoints")
        return
    assert_valid(sc, wps, gp, params)
