"""The triangle index of the exact validator (camtrack/validate/pieces.py): its proof that a
polygon's triangles tile it says yes to real triangulations and no to every wrong one, and
the index answers the same (geometry, obstacle) pairs as the whole polygons."""

from __future__ import annotations

import numpy as np
import pytest
import shapely

from camtrack.bundled import bundled_scene, bundled_scenes
from camtrack.scene import Scene
from camtrack.validate.pieces import Pieces, pieces, tiles_exactly

L_SHAPE = shapely.Polygon([(0, 0), (6, 0), (6, 2), (2, 2), (2, 6), (0, 6)])
HOLED = shapely.Polygon([(0, 0), (10, 0), (10, 8), (0, 8)],
                        [[(1, 1), (1, 3), (3, 3), (3, 1)], [(5, 4), (8, 4), (8, 7), (5, 7)]])


def _tris(g: shapely.Polygon) -> np.ndarray:
    return shapely.get_parts(shapely.constrained_delaunay_triangles(g))


def _says(g: shapely.Polygon, tris) -> bool:
    tris = np.asarray(list(tris), dtype=object)
    return bool(tiles_exactly(np.array([g], dtype=object), tris, np.zeros(len(tris), dtype=np.int64))[0])


def _random_polygons(seed: int, n: int) -> list[shapely.Polygon]:
    rng = np.random.default_rng(seed)
    out = []
    for _ in range(n):
        c = rng.uniform(0, 100, 2)
        k = int(rng.integers(3, 40))
        ang = np.sort(rng.uniform(0, 2 * np.pi, k))
        rad = rng.uniform(0.5, 10, k)
        star = shapely.Polygon(np.column_stack([c[0] + rad * np.cos(ang), c[1] + rad * np.sin(ang)]))
        if not star.is_valid or star.area == 0:
            continue
        if rng.random() < 0.3:  # a hole
            hole = shapely.Point(*c).buffer(0.3 * float(rad.min()), 5)
            star = star.difference(hole) if star.contains(hole) else star
        out.append(star)
    return out


@pytest.mark.parametrize("g", [shapely.box(0, 0, 2, 1), L_SHAPE, HOLED, shapely.Point(0, 0).buffer(3, 16)])
def test_a_triangulation_tiles_its_polygon(g):
    assert _says(g, _tris(g))


def test_random_and_bundled_polygons_agree_with_area_and_cover_checks():
    polys = _random_polygons(7, 200)
    for name in sorted(bundled_scenes()):
        polys += [o.geometry for o in bundled_scene(name).obstacles]
    geoms = np.asarray(polys, dtype=object)
    tris, owner = shapely.get_parts(shapely.constrained_delaunay_triangles(geoms), return_index=True)
    said = tiles_exactly(geoms, tris, owner)
    area = np.bincount(owner, weights=shapely.area(tris), minlength=len(geoms))
    covered = np.ones(len(geoms), dtype=bool)
    np.logical_and.at(covered, owner, shapely.covers(geoms[owner], tris))
    assert said.sum() > 0.95 * len(geoms)  # a proof that never says yes would pass what follows
    # where it says yes, the triangles are inside and add up to the polygon
    assert np.all(covered[said])
    assert np.allclose(area[said], shapely.area(geoms[said]), rtol=1e-12, atol=0)


@pytest.mark.parametrize("g", [L_SHAPE, HOLED])
def test_wrong_triangles_are_refused(g):
    tris = list(_tris(g))
    assert not _says(g, tris[1:])  # one missing
    assert not _says(g, tris + tris[:1])  # one twice: a double cover
    assert not _says(g, [])
    other = shapely.affinity.translate(g, 0.5, 0)
    assert not _says(g, _tris(other))  # another polygon's
    hull = g.convex_hull
    assert not _says(g, _tris(hull))  # the hull's: covers more than g
    moved = shapely.transform(tris[0], lambda xy: xy + np.array([1e-9, 0.0]))
    assert not _says(g, [moved] + tris[1:])  # a vertex not the polygon's own
    a, b = shapely.get_coordinates(tris[0])[:2]
    flat = shapely.Polygon([a, b, (a + b) / 2])
    assert not _says(g, tris + [flat])  # a degenerate triangle


def test_a_folded_triangulation_is_refused():
    # the square's two triangles, and a third laid over one of them with its edges cancelling
    # the second's only if orientation were taken as given: reoriented, it adds a double cover
    sq = shapely.box(0, 0, 1, 1)
    t1 = shapely.Polygon([(0, 0), (1, 0), (1, 1)])
    t2 = shapely.Polygon([(0, 0), (1, 1), (0, 1)])
    assert _says(sq, [t1, t2])
    assert not _says(sq, [t1, t2, shapely.Polygon([(0, 0), (1, 1), (1, 0)]), t1])


def test_the_index_answers_what_the_whole_polygons_answer():
    polys = _random_polygons(11, 60) + [shapely.affinity.translate(HOLED, 40, 40)]
    scene = Scene.from_dict({"name": "pieces", "bounds": [-20, -20, 120, 120],
                             "obstacles": [{"id": f"o{i}", "polygon": [list(p) for p in g.exterior.coords],
                                            "holes": [[list(p) for p in r.coords] for r in g.interiors]}
                                           for i, g in enumerate(polys)]})
    index = pieces(scene, "motion")
    assert isinstance(index, Pieces) and index.n_pieces > len(polys)  # split into triangles
    assert pieces(scene, "view") is index  # every obstacle blocks both: one index
    rng = np.random.default_rng(3)
    probes = shapely.buffer(shapely.points(rng.uniform(-10, 110, (400, 2))), rng.uniform(0.1, 6, 400))
    geoms = index.geoms
    for predicate, distance in (("intersects", None), ("dwithin", 1.5)):
        got = set(zip(*index.query(probes, predicate, distance)))
        whole = shapely.STRtree(geoms)
        qi, gi = (whole.query(probes, predicate="dwithin", distance=distance) if distance
                  else whole.query(probes, predicate=predicate))
        assert got == set(zip(qi.tolist(), gi.tolist()))
        assert len(got) > 20


def test_kinds_with_the_same_obstacles_share_one_index_union_and_edge_grid():
    both = Scene.from_dict({"name": "both", "bounds": [0, 0, 20, 20],
                            "obstacles": [{"id": "a", "polygon": [[2, 2], [4, 2], [4, 4], [2, 4]]},
                                          {"id": "b", "polygon": [[3, 3], [6, 3], [6, 6], [3, 6]]}]})
    assert both.edge_grid("motion") is both.edge_grid("view") is both.edge_grid("any")
    assert pieces(both, "motion") is pieces(both, "view")
    assert both.motion_geometry.equals(shapely.union_all([o.geometry for o in both.obstacles]))
    split = Scene.from_dict({"name": "split", "bounds": [0, 0, 20, 20],
                             "obstacles": [{"id": "a", "polygon": [[2, 2], [4, 2], [4, 4], [2, 4]]},
                                           {"id": "glass", "polygon": [[8, 8], [9, 8], [9, 12], [8, 12]],
                                            "blocks": "motion"}]})
    assert split.edge_grid("motion") is split.edge_grid("any")
    assert split.edge_grid("view") is not split.edge_grid("motion")
    assert len(split.edge_grid("view").edges) == 4 and len(split.edge_grid("motion").edges) == 8
    assert pieces(split, "view") is not pieces(split, "motion")
    assert not split.view_geometry.intersects(shapely.Point(8.5, 10))
