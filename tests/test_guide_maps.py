"""The guide on real maps (tests/data, see NOTICE.md): far-apart tours get clear paths, points
the free space separates get an error naming the passage, MovingAI optimal lengths bound the
path's length, and the guide's time on a huge map and on the bundled scenes.

Connectivity comes from the shapely oracle of :mod:`test_guide_exact` (strict parts: must be
joined; generous parts: must be separated)."""

from __future__ import annotations

import statistics
import time
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
import shapely
from test_guide_exact import PASSAGE, TAU, free_parts, part_of

import camtrack
from camtrack.defaults import scene_defaults
from camtrack.guide import GuideError, plan_guide
from camtrack.params import Params
from camtrack.scene.model import Scene

DATA = Path(__file__).parent / "data"
#: map -> (file, guide radius for far-apart tours)
MAPS = {
    "turtlebot3": ("ros_maps/turtlebot3/map.yaml", 0.15),
    "lse_arena": ("ros_maps/lse_arena/lse_arena.yaml", 0.1),
    "arena": ("movingai/maps/arena.map", 0.4),
    "room-32-32-4": ("movingai/maps/room-32-32-4.map", 0.3),
    "maze-32-32-2": ("movingai/maps/maze-32-32-2.map", 0.3),
    "houseexpo": ("houseexpo/house_expo_room_0000.json", 0.2),
    "westport": ("wrld_westport_house/westport-house-floor-gf.geojson", 0.3),
}
#: map -> (radius at which some rooms are cut off, radius at which they are joined)
SPLITS = {
    "turtlebot3": (0.38, 0.25),
    "room-32-32-4": (0.6, 0.4),
    "maze-32-32-2": (0.7, 0.4),
    "houseexpo": (0.45, 0.3),
    "westport": (0.7, 0.3),
}
P = Params(dt=0.2, guide_speed=1.0, max_steps=1_000_000)
_SCENES: dict[str, Scene] = {}


def load(name: str) -> Scene:
    if name not in _SCENES:
        _SCENES[name] = camtrack.load_scene(DATA / MAPS[name][0])
    return _SCENES[name]


def assert_clear(scene: Scene, poly: np.ndarray, r: float) -> None:
    """Every segment of the polyline keeps r from every obstacle (shapely) and r inside the bounds."""
    obstacles = shapely.union_all([o.geometry for o in scene.obstacles])
    moving = np.any(poly[:-1] != poly[1:], axis=1)
    segs = shapely.linestrings(np.stack([poly[:-1][moving], poly[1:][moving]], axis=1))
    d = shapely.distance(obstacles, segs)
    assert np.all(d >= r if r > 0 else d > 0), d.min()
    x0, y0, x1, y1 = scene.bounds
    assert np.all(poly >= [x0 + r, y0 + r]) and np.all(poly <= [x1 - r, y1 - r])


def far_tour(part: shapely.Geometry, k: int, seed: int = 0) -> np.ndarray:
    """k points of ``part`` spread far apart: greedy farthest points among 200 random ones."""
    rng = np.random.default_rng(seed)
    x0, y0, x1, y1 = part.bounds
    cand = rng.uniform([x0, y0], [x1, y1], size=(4000, 2))
    cand = cand[shapely.contains_xy(part, cand[:, 0], cand[:, 1])][:200]
    tour = [cand[0]]
    for _ in range(k - 1):
        d = np.min(np.hypot(*(cand[:, None] - np.asarray(tour)[None]).transpose(2, 0, 1)), axis=1)
        tour.append(cand[int(np.argmax(d))])
    return np.asarray(tour)


@pytest.mark.parametrize("name", sorted(MAPS))
def test_far_apart_tour_gets_a_clear_path(name: str) -> None:
    scene = load(name)
    r = MAPS[name][1]
    parts = free_parts(scene, r * (1 + TAU), r * (1 + TAU))  # strict: points inside are joined
    big = parts[int(np.argmax(shapely.area(parts)))]
    tour = far_tour(big, 6)
    gp = plan_guide(scene, tour, replace(P, guide_radius=r))
    assert_clear(scene, gp.polyline, r)
    np.testing.assert_array_equal(gp.xy[gp.waypoint_index], tour)
    assert np.all(np.hypot(*np.diff(gp.xy, axis=0).T) <= P.guide_speed * P.time_step + 1e-9)


def _cut_off_pair(scene: Scene, r: float, r_join: float) -> tuple[np.ndarray, np.ndarray]:
    """Two waypoints (clearance >= r) that the generous free space for r separates and the
    strict free space for r_join joins."""
    seeds = free_parts(scene, r * 1.05, r * 1.05)
    seeds = seeds[np.argsort(-shapely.area(seeds))][:40]
    pts = shapely.get_coordinates(shapely.point_on_surface(seeds))
    loose = free_parts(scene, r * (1 - TAU), r * (1 - TAU))
    join = free_parts(scene, r_join * (1 + TAU), r_join * (1 + TAU))
    cut = [part_of(loose, p) for p in pts]
    joined = [part_of(join, p) for p in pts]
    for i in range(len(pts)):
        for j in range(i + 1, len(pts)):
            if cut[i] >= 0 and cut[j] >= 0 and cut[i] != cut[j] and joined[i] >= 0 and joined[i] == joined[j]:
                return pts[i], pts[j]
    raise AssertionError("no such pair: the test's radii do not fit the map")


@pytest.mark.parametrize("name", sorted(SPLITS))
def test_cut_off_waypoint_names_the_passage(name: str) -> None:
    scene = load(name)
    r, r_join = SPLITS[name]
    a, b = _cut_off_pair(scene, r, r_join)
    with pytest.raises(GuideError) as info:
        plan_guide(scene, np.array([a, b]), replace(P, guide_radius=r))
    assert info.value.where == "waypoints[1]"
    m = PASSAGE.search(info.value.message)
    assert m, info.value.message
    width, fit = float(m[1]), float(m[5])
    assert 2 * r_join * (1 - TAU) <= width < 2 * r * (1 + TAU)
    assert r_join * (1 - 2 * TAU) <= fit <= width / 2 * (1 + 5e-3)
    x = np.array([float(m[3]), float(m[4])])
    clearance = float(shapely.distance(shapely.union_all([o.geometry for o in scene.obstacles]), shapely.Point(x)))
    x0, y0, x1, y1 = scene.bounds
    clearance = min(clearance, x[0] - x0, x1 - x[0], x[1] - y0, y1 - x[1])
    assert clearance == pytest.approx(width / 2, abs=width / 20)  # the middle of the passage, to 1/40 of it
    gp = plan_guide(scene, np.array([a, b]), replace(P, guide_radius=fit))
    assert_clear(scene, gp.polyline, fit)


def _scen_rows(scen: str) -> list[tuple[int, int, int, int, float]]:
    rows = []
    for line in (DATA / "movingai" / "scen" / scen).read_text().splitlines()[1:]:
        f = line.split("\t")
        if len(f) >= 9:
            rows.append((int(f[4]), int(f[5]), int(f[6]), int(f[7]), float(f[8])))
    return rows


@pytest.mark.parametrize("radius", [0.0, 0.1])
@pytest.mark.parametrize(("name", "scen"), [("arena", "arena.map.scen"), ("room-32-32-4", "room-32-32-4-even-1.scen")])
def test_movingai_paths_are_never_longer_than_the_octile_optimum(name: str, scen: str, radius: float) -> None:
    """A cell-centre octile path keeps 0.5 from every blocked cell, more than the guide's
    search needs for these radii, so the any-angle path is at most as long (the .scen files
    print about 6 significant digits). The importer smooths staircase walls by up to half a
    cell, so a few cell centres may lie nearer a wall than the radius: those rows are left out."""
    scene = load(name)
    h = scene.bounds[3]
    rows = _scen_rows(scen)
    params = replace(P, guide_radius=radius)
    checked = 0
    for sx, sy, gx, gy, optimal in rows:
        wps = np.array([[sx + 0.5, h - sy - 0.5], [gx + 0.5, h - gy - 0.5]])
        try:
            gp = plan_guide(scene, wps, params)
        except GuideError as exc:
            assert "cannot be reached" not in exc.message, exc.message
            continue
        length = float(np.hypot(*np.diff(gp.polyline, axis=0).T).sum())
        assert length <= optimal * (1 + 1e-5) + 1e-9, (sx, sy, gx, gy, length, optimal)
        assert_clear(scene, gp.polyline, radius)
        checked += 1
    assert checked >= 0.95 * len(rows) and checked > 100


def _rooms_map(path: Path, n: int = 4000, room: int = 200, wall: int = 6, door: int = 30) -> Path:
    """A ROS map of n x n px at 5 cm: a grid of rooms, each wall with a door in its middle."""
    img = np.full((n, n), 254, np.uint8)
    for k in range(0, n + 1, room):
        img[max(k - wall // 2, 0):k + wall // 2, :] = 0
        img[:, max(k - wall // 2, 0):k + wall // 2] = 0
    for i in range(0, n, room):
        c = i + room // 2
        for k in range(room, n, room):
            img[k - wall // 2:k + wall // 2, c - door // 2:c + door // 2] = 254
            img[c - door // 2:c + door // 2, k - wall // 2:k + wall // 2] = 254
    (path / "rooms.pgm").write_bytes(b"P5\n%d %d\n255\n" % (n, n) + img.tobytes())
    (path / "rooms.yaml").write_text("image: rooms.pgm\nresolution: 0.05\norigin: [0.0, 0.0, 0.0]\nnegate: 0\n"
                                     "occupied_thresh: 0.65\nfree_thresh: 0.196\n")
    return path / "rooms.yaml"


def test_local_tour_on_a_huge_map_costs_what_its_rooms_cost(tmp_path: Path) -> None:
    """4000 x 4000 px (200 m, 400 rooms): a tour through two doors of one corner of the map
    plans in at most 0.5 s on a freshly loaded scene (its index built on the way)."""
    plan_guide(load("arena"), np.array([[5.5, 5.5], [40.5, 40.5]]), replace(P, guide_radius=0.3))  # compile
    scene = camtrack.load_scene(_rooms_map(tmp_path))
    assert len(scene.obstacles) > 300
    tour = np.array([[53.0, 52.0], [66.0, 52.5], [66.0, 67.0], [54.0, 66.0]])
    t0 = time.perf_counter()
    gp = plan_guide(scene, tour, replace(P, guide_radius=0.2))
    elapsed = time.perf_counter() - t0
    assert elapsed <= 0.5, elapsed
    assert_clear(scene, gp.polyline, 0.2)


BUNDLED = camtrack.bundled_scenes()


@pytest.mark.parametrize("sid", sorted(BUNDLED))
def test_bundled_guide_plans_in_10_ms(sid: str) -> None:
    """Median CPU time of the guide's route and constant-speed samples for the scene's tour,
    warm (compiled, indexed), within 10 ms, and of the default walk (rounded corners, each
    segment between samples proved) within 60 ms: the best median of three rounds of nine,
    as other processes share the machine's cores."""
    scene = BUNDLED[sid]
    for params, bound in ((replace(scene_defaults(scene), guide_accel=None), 0.010), (scene_defaults(scene), 0.060)):
        plan_guide(scene, scene.tour.waypoints, params)  # every bundled tour plans (a GuideError fails)
        medians = []
        for _ in range(3):
            times = []
            for _ in range(9):
                t0 = time.process_time()
                plan_guide(scene, scene.tour.waypoints, params)
                times.append(time.process_time() - t0)
            medians.append(statistics.median(times))
            if medians[-1] <= bound:
                break
        assert min(medians) <= bound, (params.guide_accel, medians)
