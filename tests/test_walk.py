"""The guide's walk (camtrack/guide/walk.py): at rest at the ends and at every waypoint,
corners rounded inside the clearance, acceleration within guide_accel, every segment between
samples clear on the exact polygons, and the heading turning only as the guide walks."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest
import shapely

import camtrack
from camtrack.defaults import scene_defaults
from camtrack.guide import plan_guide
from camtrack.guide.walk import Gait, walk
from camtrack.params import Params
from camtrack.scene import Scene

METRIC = sorted(sid for sid, sc in camtrack.bundled_scenes().items() if scene_defaults(sc).guide_accel is not None)


def accelerations(xy: np.ndarray, dt: float) -> np.ndarray:
    return np.hypot(*np.diff(xy, 2, axis=0).T) / dt**2


def test_the_metric_scenes_walk_and_the_paper_scenes_keep_constant_speed():
    assert {"aws-bookstore", "aws-house", "factory", "museum"} <= set(METRIC)
    for sid in ("paper-fig3", "paper-fig4"):
        sc = camtrack.bundled_scene(sid)
        p = scene_defaults(sc)
        assert p.guide_accel is None
        g = plan_guide(sc, sc.tour.waypoints, p)
        step = np.hypot(*np.diff(g.xy, axis=0).T)
        assert np.all(step <= p.guide_speed * p.time_step * (1 + 1e-12))
        assert all(np.any(np.all(g.xy == v, axis=1)) for v in g.polyline)  # every vertex a sample


@pytest.mark.parametrize("sid", METRIC)
def test_bundled_walks_keep_their_promises(sid: str):
    sc = camtrack.bundled_scene(sid)
    p = scene_defaults(sc)
    g = plan_guide(sc, sc.tour.waypoints, p)
    dt, v, a, r = p.time_step, p.guide_speed, p.guide_accel, p.guide_radius
    wps = np.asarray(sc.tour.waypoints, float)
    assert np.array_equal(g.xy[g.waypoint_index], wps)  # every waypoint a sample, exactly
    assert np.all(np.diff(g.t) == pytest.approx(dt))
    step = np.hypot(*np.diff(g.xy, axis=0).T)
    assert step.max() <= v * dt * (1 + 1e-9)
    acc = accelerations(g.xy, dt)
    assert acc.max() <= a * (1 + 1e-6), (acc.max(), a)
    # at rest at the ends and at every waypoint: the steps next to one are what a start from rest allows
    for k in g.waypoint_index:
        near = step[max(k - 1, 0):k + 1]
        assert np.all(near <= 0.5 * a * dt * dt * (1 + 1e-6) + 1e-12), (k, near)
    # every segment between samples keeps the radius from every obstacle (an independent check)
    obstacles = shapely.union_all([o.geometry for o in sc.obstacles])
    segs = shapely.linestrings(np.stack([g.xy[:-1], g.xy[1:]], axis=1))
    assert shapely.distance(obstacles, segs).min() >= r
    x0, y0, x1, y1 = sc.bounds
    assert g.xy[:, 0].min() >= x0 + r and g.xy[:, 0].max() <= x1 - r
    assert g.xy[:, 1].min() >= y0 + r and g.xy[:, 1].max() <= y1 - r
    # the heading turns in proportion to the speed: never on the spot
    turn = np.abs((np.diff(g.theta) + math.pi) % (2 * math.pi) - math.pi)
    assert np.all(turn <= math.radians(p.max_turn_rate_deg) * step / v + 1e-9)
    # smoother than the constant-speed guide on the same route
    const = plan_guide(sc, sc.tour.waypoints, replace(p, guide_accel=None))
    assert acc.max() < accelerations(const.xy, dt).max()


def test_random_routes_stay_within_the_bound_and_hit_every_waypoint():
    rng = np.random.default_rng(7)
    everywhere = lambda a, b: np.ones(len(a), bool)  # noqa: E731
    room = lambda q: np.full(len(q), 1e9)  # noqa: E731
    for _ in range(40):
        m = int(rng.integers(2, 9))
        poly = np.cumsum(rng.normal(0.0, 3.0, (m, 2)), axis=0)
        vidx = np.unique(np.concatenate([[0, m - 1], rng.integers(0, m, 2)]))
        v, a, dt = float(rng.uniform(0.5, 2.0)), float(rng.uniform(0.2, 2.0)), float(rng.uniform(0.05, 0.5))
        xy, widx = walk(poly, vidx, Gait(v, a, dt, 100_000), (everywhere, room), None)
        assert np.array_equal(xy[widx], poly[vidx])
        assert np.hypot(*np.diff(xy, axis=0).T).max() <= v * dt * (1 + 1e-9)
        assert accelerations(xy, dt).max() <= a * (1 + 1e-6)


def test_a_corner_without_room_is_a_stop_at_the_vertex():
    """A wall along the route ending where the route turns: no room inside the turn, so the
    guide stops at the vertex itself; with a test that refuses every cut, every corner."""
    poly = np.array([[0.0, 0.0], [5.0, 0.0], [5.0, 5.0]])
    cuts_refused = lambda a, b: ~((a[:, 0] != b[:, 0]) & (a[:, 1] != b[:, 1]))  # noqa: E731  only axis-parallel
    room = lambda q: np.full(len(q), 1.0)  # noqa: E731
    xy, widx = walk(poly, np.array([0, 2]), Gait(1.0, 0.5, 0.2, 10_000), (cuts_refused, room), None)
    assert np.any(np.all(xy == poly[1], axis=1))
    k = int(np.nonzero(np.all(xy == poly[1], axis=1))[0][0])
    assert np.hypot(*(xy[k + 1] - xy[k])) <= 0.5 * 0.5 * 0.2**2 * (1 + 1e-6)  # from rest
    assert accelerations(xy, 0.2).max() <= 0.5 * (1 + 1e-6)
    free = lambda a, b: np.ones(len(a), bool)  # noqa: E731
    rounded, _ = walk(poly, np.array([0, 2]), Gait(1.0, 0.5, 0.2, 10_000), (free, room), None)
    assert not np.any(np.all(rounded == poly[1], axis=1)) and len(rounded) < len(xy)  # cut, and sooner


def test_a_leg_whose_own_segments_fail_falls_back_to_constant_speed():
    poly = np.array([[0.0, 0.0], [3.0, 0.0], [3.0, 3.0]])
    nothing = lambda a, b: np.zeros(len(a), bool)  # noqa: E731
    room = lambda q: np.zeros(len(q))  # noqa: E731
    got = []
    xy, widx = walk(poly, np.array([0, 2]), Gait(1.0, 0.5, 0.5, 10_000), (nothing, room),
                    lambda leg: got.append(leg) or leg)
    assert len(got) == 1 and np.array_equal(xy, poly) and list(widx) == [0, 2]


def test_max_steps_counts_the_walk():
    sc = camtrack.bundled_scene("aws-house")
    p = scene_defaults(sc)
    n = plan_guide(sc, sc.tour.waypoints, p).n
    with pytest.raises(camtrack.GuideError) as e:
        plan_guide(sc, sc.tour.waypoints, replace(p, max_steps=n - 1))
    assert e.value.where == "params.max_steps" and "guide_accel" in e.value.message


def test_guide_accel_is_checked_and_scaled_with_the_units():
    with pytest.raises(camtrack.ParamsError) as e:
        Params.from_dict({"guide_accel": 0})
    assert e.value.where == "params.guide_accel"
    hall = {"format": "camtrack.scene", "version": 1, "name": "hall", "units": "cm", "bounds": [0, 0, 1000, 1000],
            "obstacles": []}
    assert scene_defaults(Scene.from_dict(hall)).guide_accel == pytest.approx(50.0)  # 0.5 m/s^2 in cm


def test_repeated_vertices_and_waypoints_walk_too():
    """A route with a vertex twice (a zero-length segment hiding a turn) and a waypoint given
    twice: the turn is still rounded or stopped at, the repeated waypoint is one sample."""
    poly = np.array([[0.0, 0.0], [4.0, 0.0], [4.0, 0.0], [4.0, 4.0], [4.0, 4.0], [0.0, 4.0]])
    free = lambda a, b: np.ones(len(a), bool)  # noqa: E731
    room = lambda q: np.full(len(q), 1.0)  # noqa: E731
    xy, widx = walk(poly, np.array([0, 3, 4, 5]), Gait(1.0, 0.5, 0.2, 10_000), (free, room), None)
    assert widx[1] == widx[2] and np.array_equal(xy[widx], poly[[0, 3, 4, 5]])
    assert accelerations(xy, 0.2).max() <= 0.5 * (1 + 1e-6)


def test_a_replan_mid_walk_goes_on_at_the_guides_speed():
    """Replanned from a sample where the guide walks fast, the new walk starts at
    that speed along its route (Gait.start_speed), not from rest: no sudden stop at the joint."""
    sc = camtrack.bundled_scene("aws-house")
    plan = camtrack.plan_tour(sc)
    p, dt = plan.params, plan.params.time_step
    step = np.hypot(*np.diff(plan.target[:, :2], axis=0).T)
    n = len(step)
    k0 = n // 4 + int(np.argmax(step[n // 4: 3 * n // 4]))  # the fastest sample of the middle half
    assert step[k0 - 1] >= 0.5 * p.guide_speed * dt
    new = camtrack.replan(sc, plan, float(plan.t[k0]))
    assert new.status == "ok"
    np.testing.assert_array_equal(new.target[: k0 + 1], plan.target[: k0 + 1])
    joint = accelerations(new.target[:, :2], dt)[k0 - 1]
    assert joint <= 1.5 * p.guide_accel, joint  # a stop there would be about guide_speed / dt
    assert p.guide_speed / dt > 10 * p.guide_accel
