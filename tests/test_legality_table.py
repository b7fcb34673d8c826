"""Section 1 of issue 3: the slice-table legality lookup is exact and mode-independent."""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from _random_problems import SMALL, random_problem
from camtrack.bundled import bundled_scenes
from camtrack.defaults import scene_defaults
from camtrack.guide import plan_guide
from camtrack.params import Params, Weights
from camtrack.planner import track
from camtrack.tracking import ExactChecker, Reason, SliceLegality, TableChecker, TargetTrajectory, TrackingSpace

WEIGHTS = [Weights(distance=100), Weights(distance=0, direction=100), Weights(distance=0, movement=100)]


def _tour_params(sid: str) -> Params:
    """The parameters a bundled scene's tour is planned with (its defaults, overrides included)."""
    return scene_defaults(bundled_scenes()[sid])


def _bundled_trajectory(sid: str, params: Params) -> tuple:
    scene = bundled_scenes()[sid]
    g = plan_guide(scene, scene.tour.waypoints, params)  # every bundled tour plans (test_bundled)
    return scene, TargetTrajectory(g.t, g.xy, g.theta)


def _assert_table_exact(scene, traj, params, ks) -> None:
    space = TrackingSpace(traj, params)
    exact = ExactChecker(scene, space)
    table = SliceLegality(scene, space).codes(ks)
    phi, l = space.slice_configs()
    ref = np.stack([exact.compute(int(k), phi, l) for k in ks])
    assert table.shape == ref.shape
    bad = np.argwhere(table != ref)
    assert len(bad) == 0, f"{len(bad)} nodes differ, first at slice {ks[bad[0][0]]} node {bad[0][1]}"


@pytest.mark.parametrize("sid", sorted(bundled_scenes()))
def test_table_equals_compute_on_bundled_scenes(sid):
    params = _tour_params(sid)
    scene, traj = _bundled_trajectory(sid, params)
    ks = np.arange(0, traj.n, 3)  # every third slice: all of their 1,241 nodes
    _assert_table_exact(scene, traj, params, ks)


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(seed=st.integers(0, 2**31 - 1), n_obs=st.integers(0, 12))
def test_table_equals_compute_on_random_scenes(seed, n_obs):
    scene, traj = random_problem(seed, n_obstacles=n_obs)
    _assert_table_exact(scene, traj, SMALL, np.arange(traj.n))


def test_slice_table_is_lazy_and_exact():
    scene, traj = random_problem(7, n_obstacles=8)
    space = TrackingSpace(traj, SMALL)
    chk = TableChecker(scene, space, block=8, share=False)
    phi, l = space.slice_configs()
    tab = chk.slice_table(5)
    assert chk.slices_known() == list(range(5, 5 + 8))  # the block asked for, not all
    np.testing.assert_array_equal(tab, chk.compute(5, phi, l))
    np.testing.assert_array_equal(chk.slice_tables(3, 6)[2], tab)


@pytest.mark.parametrize("sid", sorted(bundled_scenes()))
def test_edges_near_many_points_are_each_points(sid):
    grid = bundled_scenes()[sid].edge_grid("view")
    b = bundled_scenes()[sid].bounds
    rng = np.random.default_rng(3)
    x, y = rng.uniform(b[0], b[2], 200), rng.uniform(b[1], b[3], 200)
    for radius in (0.0, (b[2] - b[0]) / 20, (b[2] - b[0]) / 2):
        offs, items = grid.near_many(x, y, radius)
        assert offs.shape == (201,) and offs[-1] == len(items)
        for q in range(200):
            np.testing.assert_array_equal(items[offs[q]:offs[q + 1]], grid.near(x[q], y[q], radius))
    assert offs[-1] > 0  # the large radius finds edges


@pytest.mark.parametrize("sid", ["factory", "aws-warehouse"])
def test_tables_filled_by_several_threads_are_one_threads(sid, monkeypatch):
    """The slice tables split over threads give the same codes and the same counts of
    work (the stats' legality_evaluated) as one thread, and the threads really run."""
    import threading

    import camtrack.tracking.workers as W

    params = _tour_params(sid)
    scene, traj = _bundled_trajectory(sid, params)
    space = TrackingSpace(traj, params)
    seen = set()
    ray_codes = SliceLegality.ray_codes

    def spy(self, ks, iis):
        seen.add(threading.get_ident())
        return ray_codes(self, ks, iis)

    monkeypatch.setattr(SliceLegality, "ray_codes", spy)
    out = {}
    for threads in (1, 3):
        monkeypatch.setattr(W, "TABLE_THREADS", threads)
        monkeypatch.setattr(W, "MIN_COLUMNS", 16)
        seen.clear()
        chk = TableChecker(scene, space, block=64, share=False)
        codes = np.concatenate([chk.slice_tables(k, min(k + 64, space.n_t)) for k in range(0, space.n_t, 64)])
        out[threads] = (codes, chk.counts.evaluated, chk.counts.ambiguous, len(seen))
    (a, ev_a, amb_a, n_a), (b, ev_b, amb_b, n_b) = out[1], out[3]
    np.testing.assert_array_equal(a, b)
    assert (ev_a, amb_a) == (ev_b, amb_b)
    assert n_a == 1 and n_b >= 2
    assert (a == Reason.COLLISION).any() and (a == Reason.OCCLUSION).any()  # the tables decide both


@pytest.mark.parametrize("sid", sorted(bundled_scenes()))
@pytest.mark.parametrize("planner", ["bfp", "optimal"])
def test_modes_give_identical_plans_on_bundled_scenes(sid, planner):
    params = _tour_params(sid)
    scene, traj = _bundled_trajectory(sid, params)
    for w in (WEIGHTS if planner == "bfp" else WEIGHTS[:1]):
        out = [track(scene, traj, weights=w, params=replace(params, legality=m), planner=planner)
               for m in ("on_the_fly", "table")]
        (ra, ca, _), (rb, cb, _) = out
        assert ra.status == rb.status
        np.testing.assert_array_equal(ra.phi, rb.phi)
        np.testing.assert_array_equal(ra.l, rb.l)
        np.testing.assert_array_equal(ca, cb)


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(seed=st.integers(0, 2**31 - 1), n_obs=st.integers(0, 12), w=st.sampled_from(WEIGHTS),
       planner=st.sampled_from(["bfp", "optimal"]))
def test_modes_give_identical_plans_on_random_problems(seed, n_obs, w, planner):
    scene, traj = random_problem(seed, n_obstacles=n_obs)
    ra, ca, _ = track(scene, traj, weights=w, params=replace(SMALL, legality="on_the_fly"), planner=planner)
    rb, cb, _ = track(scene, traj, weights=w, params=replace(SMALL, legality="table"), planner=planner)
    assert ra.status == rb.status
    np.testing.assert_array_equal(ra.phi, rb.phi)
    np.testing.assert_array_equal(ra.l, rb.l)
    if ra.failure is not None:
        assert ra.failure.time_index == rb.failure.time_index


@pytest.mark.parametrize("sid", sorted(bundled_scenes()))
def test_the_compiled_distance_field_is_shapelys_to_the_bit(sid) -> None:
    """The raster's distances (a compiled GEOS point-to-segment) equal shapely's nearest-edge
    distances exactly, cell for cell, capped, on a grid that does not line up with the map."""
    import shapely

    from camtrack.kernels.raster import distance_field

    scene = bundled_scenes()[sid]
    edges = np.concatenate([np.column_stack([c[:-1], c[1:]]) for c in
                            (shapely.get_coordinates(r) for r in
                             shapely.get_parts(shapely.boundary(scene.any_geometry)))])
    x0, y0, x1, y1 = scene.bounds
    xs = np.linspace(x0 - 1.3, x1 + 0.7, 203)
    ys = np.linspace(y0 - 0.9, y1 + 1.1, 187)
    cap = 0.02 * max(x1 - x0, y1 - y0)
    got = distance_field(np.ascontiguousarray(edges), xs, ys, cap)
    X, Y = np.meshgrid(xs, ys)
    tree = shapely.STRtree(shapely.linestrings(edges.reshape(-1, 2, 2)))
    (which, _), dist = tree.query_nearest(shapely.points(X.ravel(), Y.ravel()), max_distance=cap,
                                          return_distance=True, all_matches=False)
    want = np.full(X.size, cap)
    want[which] = np.minimum(dist, cap)
    np.testing.assert_array_equal(got.ravel(), want)
    assert (got < cap).any() and (got == cap).any()


def _parity_cases():
    """(name, geometry, xs, ys): every bundled scene's obstacles on a lattice that does not line
    up with them, a ROS map's on the raster's own lattice (cell centres on its grid-aligned
    walls), and random polygons with holes and shared vertices."""
    import shapely

    from camtrack.scene import load_scene
    from camtrack.tracking.table import default_cell

    out = []
    for sid, scene in sorted(bundled_scenes().items()):
        x0, y0, x1, y1 = scene.bounds
        out.append((sid, scene.any_geometry, np.linspace(x0 - 1.3, x1 + 0.7, 203), np.linspace(y0 - 0.9, y1 + 1.1, 187)))
    ros = load_scene(str(Path(__file__).parent / "data" / "ros_maps" / "turtlebot3" / "map.yaml"))
    cell = default_cell(scene_defaults(ros), ros.bounds)
    x0, y0, x1, y1 = ros.bounds
    out.append(("turtlebot3", ros.any_geometry, np.arange(x0 - 2 * cell, x1 + 2 * cell, cell) + cell / 2,
                np.arange(y0 - 2 * cell, y1 + 2 * cell, cell) + cell / 2))
    rng = np.random.default_rng(3)
    for k in range(20):
        blobs = [shapely.Point(rng.uniform(0, 10, 2)).buffer(rng.uniform(0.5, 2.5), quad_segs=int(rng.integers(1, 6)))
                 for _ in range(int(rng.integers(1, 6)))]
        geom = shapely.union_all(blobs).difference(shapely.Point(rng.uniform(2, 8, 2)).buffer(0.7))
        grid = np.round(np.linspace(-1, 11, 97), int(rng.integers(0, 3)))  # rows through vertices sometimes
        out.append((f"random-{k}", geom, np.unique(grid), np.unique(grid + 0.125 * k)))
    return out


def test_the_crossing_parity_is_shapelys_containment() -> None:
    """The raster's signs: ``lattice_parity`` equals ``shapely.contains_xy`` at every lattice
    point farther from the boundary than ``SIGN_TOL`` (nearer ones the raster asks shapely)."""
    import shapely

    from camtrack.kernels.raster import distance_field, lattice_parity
    from camtrack.tracking.table import SIGN_TOL, _boundary_edges

    checked = near = 0
    for name, geom, xs, ys in _parity_cases():
        edges = _boundary_edges(geom)
        got = lattice_parity(edges, xs, ys)
        X, Y = np.meshgrid(xs, ys)
        want = shapely.contains_xy(geom, X, Y)
        far = distance_field(edges, xs, ys, 1.0) > SIGN_TOL * max(1.0, float(np.abs(edges).max()))
        assert np.array_equal(got[far], want[far]), name
        assert want.any() and (~want).any(), name
        checked += int(far.sum())
        near += int((~far).sum())
    assert checked > 500_000 and near > 0  # near: the ROS map's cell centres on its walls


def test_plans_of_one_legality_share_their_tables(monkeypatch):
    """A second checker of the same scene, guide poses, grid and legality parameters finds
    the first one's tables (the page replanning a tour with new weights tabulates
    nothing); another camera radius is another legality; the store keeps to its bytes."""
    import camtrack.tracking.table as T

    T.TABLES.clear()  # no tables left by other tests
    scene, traj = random_problem(11, n_obstacles=8)
    space = TrackingSpace(traj, SMALL)
    first = TableChecker(scene, space)
    a = first.slice_tables(0, space.n_t)
    assert first.counts.evaluated > 0
    again = TableChecker(scene, TrackingSpace(traj, SMALL))
    np.testing.assert_array_equal(again.slice_tables(0, space.n_t), a)
    assert again.counts.evaluated == 0  # nothing tabulated a second time
    other = TableChecker(scene, TrackingSpace(traj, replace(SMALL, camera_radius=SMALL.camera_radius * 2)))
    assert other.columns_known() == 0
    np.testing.assert_array_equal(other.slice_tables(0, space.n_t), SliceLegality(scene, other.space).codes(
        np.arange(space.n_t)))
    monkeypatch.setattr(T.TABLES, "limit", a.nbytes + 1)  # room for about one
    TableChecker(scene, TrackingSpace(traj, replace(SMALL, must_see_width=SMALL.must_see_width / 2)))
    assert len(T.TABLES) == 1
