"""The compiled hull test of the planners' cone proofs (camtrack/kernels/hulls.py): what it
calls clear shapely finds farther than the distance asked, and it does call most far hulls
clear (a test that never says clear would pass the first check and save nothing)."""

from __future__ import annotations

import numpy as np
import pytest
import shapely

from camtrack.kernels.hulls import CLEAR_MARGIN, point_hulls_clear, point_hulls_distance
from camtrack.scene import Scene


def _scene(seed: int) -> Scene:
    rng = np.random.default_rng(seed)
    obstacles = []
    for q in range(25):
        c = rng.uniform(5, 95, 2)
        if q % 3 == 0:  # a non-convex L
            pts = [[0, 0], [6, 0], [6, 2], [2, 2], [2, 6], [0, 6]]
        else:
            w, h = rng.uniform(0.5, 4, 2)
            pts = [[-w, -h], [w, -h], [w, h], [-w, h]]
        obstacles.append({"id": f"o{q}", "polygon": (np.asarray(pts, dtype=float) + c).tolist()})
    return Scene.from_dict({"name": f"hulls-{seed}", "bounds": [0, 0, 100, 100], "obstacles": obstacles})


def _point_sets(rng: np.random.Generator, n: int) -> np.ndarray:
    """(n, 6, 2) point sets: spread ones, thin ones, collinear ones and single points."""
    centre = rng.uniform(-5, 105, (n, 1, 2))
    spread = rng.uniform(0.01, 12, (n, 1, 1))
    pts = centre + spread * rng.normal(size=(n, 6, 2))
    kind = rng.integers(0, 4, n)
    line = centre + rng.uniform(-1, 1, (n, 6, 1)) * rng.normal(size=(n, 1, 2)) * spread
    pts[kind == 1] = line[kind == 1]  # collinear
    pts[kind == 2] = np.repeat(centre[kind == 2], 6, axis=1)  # one point six times
    return pts


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_point_hulls_clear_is_sound_and_useful(seed):
    scene = _scene(seed)
    region = shapely.union_all([o.geometry for o in scene.view_obstacles])
    rng = np.random.default_rng(100 + seed)
    pts = _point_sets(rng, 3000)
    reach = rng.choice([0.0, 0.3, 2.0, 7.0], len(pts))
    clear = point_hulls_clear(pts, reach, scene.edge_grid("view"))
    hulls = shapely.convex_hull(shapely.multipoints(pts))
    dist = shapely.distance(hulls, region)
    assert np.all(dist[clear] > reach[clear] + CLEAR_MARGIN / 2), "called clear within reach"
    far = dist > reach + 0.01
    assert clear[far].mean() > 0.99, f"only {clear[far].mean():.3f} of the far hulls called clear"
    assert not clear[dist <= reach].any()
    assert clear.any() and (~clear).any()


def test_kernel_hulls_match_shapely_hulls():
    """The hull the kernel finds from six points gets the verdict the hull shapely builds
    gets (its vertices as the point set, padded with its first vertex)."""
    scene = _scene(3)
    rng = np.random.default_rng(7)
    pts = _point_sets(rng, 500)
    hulls = shapely.convex_hull(shapely.multipoints(pts))
    xy, owner = shapely.get_coordinates(hulls, return_index=True)
    verts = np.repeat(xy[np.searchsorted(owner, np.arange(len(pts)))][:, None, :], 7, axis=1)
    for h in range(len(pts)):
        own = xy[owner == h]
        verts[h, :len(own)] = own
    reach = np.full(len(pts), 1.0)
    grid = scene.edge_grid("view")
    assert np.array_equal(point_hulls_clear(verts, reach, grid), point_hulls_clear(pts, reach, grid))


def test_a_hull_inside_an_obstacle_or_around_one_is_not_clear():
    scene = Scene.from_dict({"name": "box", "bounds": [0, 0, 20, 20],
                             "obstacles": [{"id": "b", "polygon": [[5, 5], [15, 5], [15, 15], [5, 15]]}]})
    grid = scene.edge_grid("view")
    inside = np.array([[[8, 8], [9, 8], [9, 9], [8, 9], [8.5, 8.5], [8.2, 8.7]]], dtype=float)
    around = np.array([[[1, 1], [19, 1], [19, 19], [1, 19], [10, 10], [2, 18]]], dtype=float)
    away = np.array([[[0.5, 0.5], [2, 0.5], [2, 2], [0.5, 2], [1, 1], [1.5, 1.5]]], dtype=float)
    for pts, want in ((inside, False), (around, False), (away, True)):
        assert bool(point_hulls_clear(pts, np.zeros(1), grid)[0]) is want
    assert not point_hulls_clear(away, np.array([5.0]), grid)[0]  # 3 from the box: within 5


@pytest.mark.parametrize("seed", [0, 1])
def test_point_hulls_distance_is_shapelys_below_the_cap(seed):
    """The relaxation's clearances (camtrack.validate.pieces.clear_distance): the distance
    shapely measures from each hull to the region, to rounding, where it is below the cap;
    the cap where it is not; 0 for hulls that reach into an obstacle."""
    scene = _scene(seed)
    region = shapely.union_all([o.geometry for o in scene.view_obstacles])
    rng = np.random.default_rng(200 + seed)
    pts = _point_sets(rng, 3000)
    cap = 3.0
    got = point_hulls_distance(pts, cap, scene.edge_grid("view"))
    dist = shapely.distance(shapely.convex_hull(shapely.multipoints(pts)), region)
    np.testing.assert_allclose(got, np.minimum(dist, cap), rtol=0, atol=1e-9)
    assert (dist == 0).sum() > 50 and ((dist > 0) & (dist < cap)).sum() > 300 and (dist > cap).sum() > 300
