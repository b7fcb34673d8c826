"""The guide's path against an independent exact oracle: a path exactly when the waypoints are
connected for the guide's disc, monotonic in the radius, clear between samples, the blocking
passage named truly; plus termination and the grid parameter's irrelevance.

**The oracle.** The free space for a radius ``rho`` is the bounds shrunk by ``rho`` minus every
obstacle grown by a disc of radius ``rho``. It is computed here with shapely, independently of
the planner, from two sides (``TAU`` = 3e-3):

* *strict*: every obstacle edge grown by ``shapely.buffer(edge, r (1 + TAU), quad_segs=16)``
  (a two-point line: GEOS does not simplify it). Its vertices lie on the circle of radius
  ``r (1 + TAU)`` and its chords no nearer than ``r (1 + TAU) cos(pi / 64) > 1.0018 r``, so
  the strict free space lies inside the exact free space for ``1.0018 r``. The planner
  promises a path whenever that one connects the waypoints (its band is ``1 / cos(pi / 64) -
  1 = 1.2e-3``, :mod:`camtrack.guide.search`), so waypoints in one strict part must get a path;
* *generous*: edges grown by ``r (1 - TAU)`` (chords inside the circle), in the bounds shrunk by
  ``r (1 - TAU)``: it contains the exact free space for ``r``, so waypoints in different
  generous parts have no path and must get a :class:`GuideError`.

Between the two (a passage within 0.3% of ``2 r``) nothing is asserted.
"""

from __future__ import annotations

import math
import re
import threading
import time
from dataclasses import replace

import numpy as np
import pytest
import shapely
from hypothesis import HealthCheck, assume, event, given, settings
from hypothesis import strategies as st

from camtrack.guide import GuideError, SearchTimeout, plan_guide
from camtrack.params import Params
from camtrack.scene.model import Scene
from camtrack.termination import Termination

TAU = 3e-3
SIZE = 20.0
P = Params(dt=0.5, guide_speed=1.0, guide_radius=0.5, max_turn_rate_deg=30.0)
PASSAGE = re.compile(r"blocked by a passage (\S+) (\S+) wide at \[(\S+), (\S+)\]; feasible with guide_radius <= (\S+)$")


def grown(scene: Scene, d: float) -> shapely.Geometry:
    """Every obstacle and its edges buffered by ``d`` (see the module docstring)."""
    geoms = np.array([o.geometry for o in scene.obstacles], dtype=object)
    xy, ring = shapely.get_coordinates(shapely.get_rings(geoms), return_index=True)
    same = ring[:-1] == ring[1:]
    edges = shapely.linestrings(np.stack([xy[:-1][same], xy[1:][same]], axis=1))
    return shapely.union_all(np.concatenate([geoms, shapely.buffer(edges, d, quad_segs=16)]))


def free_parts(scene: Scene, shrink: float, grow: float) -> np.ndarray:
    x0, y0, x1, y1 = scene.bounds
    space = shapely.box(x0 + shrink, y0 + shrink, x1 - shrink, y1 - shrink)
    if scene.obstacles:
        space = space.difference(grown(scene, grow))
    return shapely.get_parts(space)


def part_of(parts: np.ndarray, p) -> int:
    hit = np.nonzero(shapely.intersects(parts, shapely.Point(*p)))[0]
    return int(hit[0]) if len(hit) else -1


def oracle(scene: Scene, a, b, r: float) -> bool | None:
    """True: a path must exist; False: none may; None: within the tolerance (r > 0)."""
    strict = free_parts(scene, r * (1 + TAU), r * (1 + TAU))
    ia, ib = part_of(strict, a), part_of(strict, b)
    if ia >= 0 and ia == ib:
        return True
    loose = free_parts(scene, r * (1 - TAU), r * (1 - TAU))
    ia, ib = part_of(loose, a), part_of(loose, b)
    if ia >= 0 and ib >= 0 and ia != ib:
        return False
    return None


def scene_of(obstacles: list[dict]) -> Scene:
    return Scene.from_dict({"bounds": [0, 0, SIZE, SIZE], "obstacles": obstacles})


def plans(scene: Scene, wps, params: Params) -> bool:
    try:
        plan_guide(scene, np.asarray(wps, float), params)
    except GuideError as exc:
        assert "cannot be reached" in exc.message, exc.message
        return False
    return True


def _polygon(draw, i: int) -> dict | None:
    x, y = draw(st.floats(0.5, SIZE - 0.5)), draw(st.floats(0.5, SIZE - 0.5))
    if draw(st.booleans()):
        w, h = draw(st.floats(0.2, 7)), draw(st.floats(0.2, 7))
        pts = [[x, y], [min(x + w, SIZE), y], [min(x + w, SIZE), min(y + h, SIZE)], [x, min(y + h, SIZE)]]
    else:  # a convex polygon, possibly with sharp corners
        k = draw(st.integers(3, 6))
        rad = draw(st.floats(0.4, 4))
        ang = np.sort(np.asarray(draw(st.lists(st.floats(0, 2 * math.pi), min_size=k, max_size=k))))
        pts = np.clip(np.column_stack([x + rad * np.cos(ang), y + rad * np.sin(ang)]), 0, SIZE).tolist()
    g = shapely.Polygon(pts)
    if not g.is_valid or g.area < 1e-2:
        return None
    return {"id": f"o{i}", "polygon": pts, "blocks": draw(st.sampled_from(["both", "motion", "view"]))}


@st.composite
def gap_scenes(draw):
    """A wall across the scene at a random angle with a gap of width 2 r (1 + u), |u| <= 5%,
    flat or pointed ends, some clutter, and two waypoints on opposite sides."""
    r = draw(st.sampled_from([0.1, 0.25, 0.5, 1.0]))
    u = draw(st.floats(-0.05, 0.05))
    phi = draw(st.floats(0, math.pi))
    c = np.array([draw(st.floats(8, 12)), draw(st.floats(8, 12))])
    d = np.array([math.cos(phi), math.sin(phi)])
    n = np.array([-d[1], d[0]])
    t = draw(st.floats(0.1, 1.0))
    obstacles = []
    for k, sgn in enumerate((-1, 1)):
        e0 = c + sgn * d * r * (1 + u)
        e1 = c + sgn * d * 40
        if draw(st.booleans()):
            pts = [e0 + n * t / 2, e1 + n * t / 2, e1 - n * t / 2, e0 - n * t / 2]
        else:
            pts = [e0, e0 + sgn * d * t + n * t / 2, e1 + n * t / 2, e1 - n * t / 2, e0 + sgn * d * t - n * t / 2]
        g = shapely.Polygon(pts).intersection(shapely.box(0, 0, SIZE, SIZE))
        assume(g.geom_type == "Polygon" and not g.is_empty)
        obstacles.append({"id": f"wall{k}", "polygon": np.asarray(g.exterior.coords)[:-1].tolist()})
    for i in range(draw(st.integers(0, 4))):
        o = _polygon(draw, i)
        if o is not None:
            obstacles.append(o)
    a = c + n * draw(st.floats(2, 8)) + d * draw(st.floats(-5, 5))
    b = c - n * draw(st.floats(2, 8)) + d * draw(st.floats(-5, 5))
    return obstacles, np.array([a, b]), r


@st.composite
def clutter_scenes(draw):
    obstacles = [o for o in (_polygon(draw, i) for i in range(draw(st.integers(1, 12)))) if o is not None]
    wps = np.array([[draw(st.floats(0, SIZE)), draw(st.floats(0, SIZE))] for _ in range(2)])
    return obstacles, wps, draw(st.sampled_from([0.1, 0.3, 0.5, 1.0, 1.5]))


def _usable(obstacles, wps, r):
    try:
        scene = scene_of(obstacles)
        plan_guide(scene, wps[:1].repeat(2, axis=0), replace(P, guide_radius=r * (1 + 2 * TAU)))
    except Exception:  # an invalid scene, or a waypoint too near an obstacle for the oracle
        return None
    try:
        plan_guide(scene, wps[1:].repeat(2, axis=0), replace(P, guide_radius=r * (1 + 2 * TAU)))
    except GuideError:
        return None
    return scene


@settings(max_examples=120, deadline=None, suppress_health_check=[HealthCheck.too_slow, HealthCheck.filter_too_much])
@given(st.one_of(gap_scenes(), clutter_scenes()))
def test_path_exactly_when_connected(case) -> None:
    obstacles, wps, r = case
    scene = _usable(obstacles, wps, r)
    assume(scene is not None)
    want = oracle(scene, wps[0], wps[1], r)
    assume(want is not None)
    event("connected" if want else "separated")
    assert plans(scene, wps, replace(P, guide_radius=r)) == want


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow, HealthCheck.filter_too_much])
@given(st.one_of(gap_scenes(), clutter_scenes()), st.floats(0.0, 1.0 - 2 * TAU))
def test_monotonic_in_radius(case, shrink) -> None:
    """Success at r2 implies success at every r1 <= r2 (1 - 2 TAU): a search that succeeds at
    r2 shows the bottleneck is at least r2, and r1 is then outside the search's band."""
    obstacles, wps, r2 = case
    scene = _usable(obstacles, wps, r2)
    assume(scene is not None)
    assume(plans(scene, wps, replace(P, guide_radius=r2)))
    assert plans(scene, wps, replace(P, guide_radius=r2 * shrink))


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow, HealthCheck.filter_too_much])
@given(st.one_of(gap_scenes(), clutter_scenes()))
def test_every_sample_chord_is_clear(case) -> None:
    """The disc swept between consecutive samples keeps the radius from every obstacle and stays
    inside the bounds (to 1e-9, the rounding of an interpolated sample)."""
    obstacles, wps, r = case
    scene = _usable(obstacles, wps, r)
    assume(scene is not None)
    try:
        gp = plan_guide(scene, wps, replace(P, guide_radius=r))
    except GuideError:
        assume(False)
    chords = shapely.linestrings(np.stack([gp.xy[:-1], gp.xy[1:]], axis=1))
    moving = np.any(gp.xy[:-1] != gp.xy[1:], axis=1)
    d = shapely.distance(shapely.union_all([o.geometry for o in scene.obstacles]), chords[moving])
    assert np.all(d >= r - 1e-9), d.min()
    assert np.all(gp.xy >= r - 1e-9) and np.all(gp.xy <= SIZE - r + 1e-9)


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow, HealthCheck.filter_too_much])
@given(gap_scenes())
def test_blocked_leg_names_its_passage(case) -> None:
    """A wall whose gap is narrower than 2 r: the message gives the gap's width, a point in the
    gap and a radius that passes, and that radius does pass."""
    obstacles, wps, r = case
    obstacles = obstacles[:2]  # the wall alone: its gap is the only passage
    scene = _usable(obstacles, wps, r)
    assume(scene is not None)
    walls = [shapely.Polygon(o["polygon"]) for o in obstacles]
    gap = float(shapely.distance(walls[0], walls[1]))
    assume(gap < 2 * r * (1 - TAU))
    with pytest.raises(GuideError) as info:
        plan_guide(scene, wps, replace(P, guide_radius=r))
    assert info.value.where == "waypoints[1]"
    m = PASSAGE.search(info.value.message)
    assert m, info.value.message
    width, units, x, y, fit = float(m[1]), m[2], float(m[3]), float(m[4]), float(m[5])
    assert units == "m"
    assert width == pytest.approx(gap, rel=5e-3)  # printed to 3 significant digits
    # the middle of a closest pair of points of the two walls (not unique between parallel
    # ends), printed to a fortieth of the width
    p = shapely.Point(x, y)
    for w in walls:
        assert float(shapely.distance(w, p)) == pytest.approx(gap / 2, abs=gap / 20)
    assert gap / 2 * (1 - 1e-2) <= fit <= gap / 2
    gp = plan_guide(scene, wps, replace(P, guide_radius=fit))
    assert gp.n > 1


def test_passage_between_a_corner_and_the_bounds() -> None:
    # a box 0.6 from the top side of the bounds: the passage's other wall is the bounds' edge
    sc = scene_of([{"id": "block", "polygon": [[9, 0], [11, 0], [11, 19.4], [9, 19.4]]}])
    wps = np.array([[3.0, 5.0], [17.0, 5.0]])
    with pytest.raises(GuideError) as info:
        plan_guide(sc, wps, replace(P, guide_radius=0.35))
    m = PASSAGE.search(info.value.message)
    assert m, info.value.message
    assert float(m[1]) == pytest.approx(0.6, rel=1e-3)
    assert 9 <= float(m[3]) <= 11 and float(m[4]) == pytest.approx(19.7, abs=0.6 / 40)
    assert plan_guide(sc, wps, replace(P, guide_radius=float(m[5]))).n > 1


def test_cancel_and_deadline_stop_a_long_search() -> None:
    # a comb of 30 walls: the only way is a long zigzag, hundreds of expansions
    walls = []
    for k in range(30):
        y0, y1 = (0.0, 19.0) if k % 2 else (1.0, 20.0)
        x0, x1 = 0.6 * k + 0.5, 0.6 * k + 0.7
        walls.append({"id": f"w{k}", "polygon": [[x0, y0], [x1, y0], [x1, y1], [x0, y1]]})
    sc = scene_of(walls)
    wps = np.array([[0.2, 10.0], [19.8, 10.0]])
    params = replace(P, guide_radius=0.1)
    assert plan_guide(sc, wps, params).grid_expanded > 30
    cancel = threading.Event()
    cancel.set()
    with pytest.raises(SearchTimeout):
        plan_guide(sc, wps, params, deadline=Termination(cancel=cancel))
    with pytest.raises(SearchTimeout):
        plan_guide(sc, wps, params, deadline=time.monotonic() - 1)
    assert plan_guide(sc, wps, params, deadline=Termination.after(60)).n > 1


def test_grid_parameter_plays_no_part() -> None:
    sc = scene_of([{"id": "wall", "polygon": [[9, 0], [11, 0], [11, 15], [9, 15]]},
                   {"id": "pin", "polygon": [[14, 4], [14.3, 4], [14.3, 4.3]]}])
    wps = np.array([[3.0, 5.0], [17.0, 5.0], [3.0, 12.0]])
    a = plan_guide(sc, wps, replace(P, grid=(8, 8)))
    b = plan_guide(sc, wps, replace(P, grid=(1024, 1024)))
    np.testing.assert_array_equal(a.xy, b.xy)
    np.testing.assert_array_equal(a.theta, b.theta)


def test_turns_take_few_segments() -> None:
    """Around a box corner the guide turns in one straight-segment bend, not in the search's
    many small ones; the bend stays clear and close to the taut string (two tangents to the
    corner's circle of radius r and the arc between them)."""
    sc = scene_of([{"id": "box", "polygon": [[8, 8], [12, 8], [12, 12], [8, 12]]}])
    wps = np.array([[10.0, 6.0], [14.0, 10.0], [10.0, 14.0], [6.0, 10.0], [10.0, 6.0]])  # each leg grazes a corner
    gp = plan_guide(sc, wps, P)
    assert len(gp.polyline) == len(wps) + 4
    segs = shapely.linestrings(np.stack([gp.polyline[:-1], gp.polyline[1:]], axis=1))
    assert np.all(shapely.distance(sc.obstacles[0].geometry, segs) >= P.guide_radius)
    r, dist = P.guide_radius, math.hypot(2.0, 2.0)
    arc = math.pi - 2 * math.acos(r / dist)
    taut = 4 * (2 * math.sqrt(dist ** 2 - r ** 2) + r * arc)
    length = np.hypot(*np.diff(gp.polyline, axis=0).T).sum()
    assert taut <= length <= taut * 1.01


@pytest.mark.parametrize("corners", ["flat", "pointed"])
def test_a_gap_a_ten_thousandth_wider_than_the_guide_passes(corners: str) -> None:
    """Within the first search's band (1.2e-3) the second, finer one decides: a gap 1e-4
    wider than the guide's diameter passes, one 1e-4 narrower does not."""
    if corners == "flat":
        walls = [{"id": "a", "polygon": [[9, 0], [11, 0], [11, 9.6], [9, 9.6]]},
                 {"id": "b", "polygon": [[9, 10.4], [11, 10.4], [11, 20], [9, 20]]}]
    else:  # two wedges pointing at each other: a vertex-to-vertex gap
        walls = [{"id": "a", "polygon": [[8, 0], [12, 0], [10, 9.6]]},
                 {"id": "b", "polygon": [[10, 10.4], [12, 20], [8, 20]]}]
    sc = scene_of(walls)
    wps = np.array([[3.0, 5.0], [17.0, 15.0]])  # the path must bend in the gap
    gp = plan_guide(sc, wps, replace(P, guide_radius=0.4 * (1 - 1e-4)))
    assert len(gp.polyline) > 2
    assert np.all(shapely.distance(shapely.union_all([w.geometry for w in sc.obstacles]),
                                   shapely.linestrings(np.stack([gp.polyline[:-1], gp.polyline[1:]], axis=1)))
                  >= 0.4 * (1 - 1e-4))
    with pytest.raises(GuideError, match="blocked by a passage 0.8 m wide"):
        plan_guide(sc, wps, replace(P, guide_radius=0.4 * (1 + 1e-4)))


def test_turn_near_the_bounds_stays_inside_them() -> None:
    """A diamond whose top corner is 0.65 below the top side of the bounds: a guide of radius
    0.3 turns round it by about 80 degrees. In one bend the bend's vertex would lie 0.4 above
    the corner, outside the bounds shrunk by the radius: the turn takes two bends instead."""
    sc = scene_of([{"id": "diamond", "polygon": [[10, 13.35], [13, 16.35], [10, 19.35], [7, 16.35]]}])
    wps = np.array([[7.2, 17.3], [12.8, 17.3]])
    params = replace(P, guide_radius=0.3)
    gp = plan_guide(sc, wps, params)
    assert len(gp.polyline) == 4
    assert np.all(gp.polyline[:, 1] <= SIZE - 0.3)
    segs = shapely.linestrings(np.stack([gp.polyline[:-1], gp.polyline[1:]], axis=1))
    assert np.all(shapely.distance(sc.obstacles[0].geometry, segs) >= 0.3)
