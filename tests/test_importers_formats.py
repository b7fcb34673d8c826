"""Importers added for users' own maps: floor outlines and CRSs in GeoJSON, IMDF archives,
MovingAI scenarios as tours, USC coverage-benchmark scenes, units and resolution, the
import summary, the speed of large rasters, and every sample map importing with a tour the
guide can walk (tests/data, see NOTICE.md)."""

from __future__ import annotations

import json
import math
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest
import shapely

from camtrack.params import Params
from camtrack.scene import Scene, SceneError, geojson_to_scene, load_scene, parse_scene_bytes, scene_to_geojson
from camtrack.scene.imdf import imdf_to_scene, read_imdf_archive
from camtrack.scene.movingai import movingai_to_scene
from camtrack.scene.scen import pick_scen_tour
from camtrack.scene.waypoints import check_waypoints

DATA = Path(__file__).parent / "data"
ROOT = Path(__file__).resolve().parent.parent
R_EARTH = 6371008.8
IMDF_ZIP = DATA / "imdf/riverside-library.zip"
IMDF_DIR = DATA / "imdf/riverside-library"


def rect(x0, y0, x1, y1):
    return [[x0, y0], [x1, y0], [x1, y1], [x0, y1], [x0, y0]]


def feature(coords, **props):
    return {"type": "Feature", "properties": props, "geometry": {"type": "Polygon", "coordinates": [coords]}}


def to_lonlat(xy, lon0=10.0, lat0=56.0):
    x, y = np.asarray(xy, float).T
    return np.column_stack([lon0 + np.degrees(x / (R_EARTH * math.cos(math.radians(lat0)))),
                            lat0 + np.degrees(y / R_EARTH)])


def floor_plan(outline_props: dict) -> dict:
    """A 20 x 12 m floor (its outline a feature), two rooms with walls and a door, a table."""
    return {"type": "FeatureCollection", "coordinates": "planar", "features": [
        feature(rect(0, 0, 20, 12), **outline_props),
        feature(rect(0, 6, 10, 6.2), type="wall", id="w1"),
        feature(rect(10, 6, 20, 6.2), type="wall", id="w2"),
        feature(rect(4, 5.9, 5, 6.3), type="door", id="d1"),
        feature(rect(0, 0, 20, 6), type="room", id="r1"),
        feature(rect(0, 6.2, 20, 12), category="shop", id="r2"),
        feature(rect(12, 2, 14, 3), type="furniture", id="t1"),
    ]}


# ---------------------------------------------------------------------- GeoJSON floor outlines
@pytest.mark.parametrize("props", [{"type": "floor", "id": "f"}, {"category": "Level", "id": "f"},
                                   {"class": "building-outline", "id": "f"}, {"indoor": "footprint", "id": "f"}])
def test_a_floor_outline_feature_is_the_walkable_area(props):
    scene = geojson_to_scene(floor_plan(props))
    g = scene.motion_geometry
    for p in [(2, 2), (15, 10), (4.5, 6.1)]:  # rooms and the door
        assert not g.intersects(shapely.Point(p)), p
    assert g.contains(shapely.Point(8, 6.1))  # the wall
    assert g.contains(shapely.Point(13, 2.5))  # the table
    assert g.contains(shapely.Point(-0.5, 5))  # outside the outline: the exterior wall
    assert not any(o.id.startswith(("floor", "Level", "building", "footprint")) for o in scene.obstacles)
    summary = scene.extra["import"]
    assert summary["format"] == "geojson" and summary["floor"] == 1 and summary["walls"] == 2
    assert summary["doors"] == 1 and summary["rooms"] == 2 and summary["exterior"] == 1
    assert any("'furniture'" in w for w in summary["warnings"])  # a value camtrack does not know
    check_waypoints(scene, [[2, 2], [18, 10]], radius=0.3)
    # the summary round-trips through the document and through GeoJSON
    assert Scene.from_dict(json.loads(json.dumps(scene.to_dict()))).extra["import"] == summary
    assert geojson_to_scene(scene_to_geojson(scene)).to_dict() == scene.to_dict()


def test_a_polygon_holding_all_the_others_is_the_floor_outline():
    doc = floor_plan({"name": "ground floor"})  # no role at all, no blocks
    scene = geojson_to_scene(doc)
    assert not scene.motion_geometry.intersects(shapely.Point(2, 2))
    (w,) = [w for w in scene.extra["import"]["warnings"] if "floor outline" in w]
    assert "covering 78 % of the bounds" in w and "features[0]" in w  # 240 of 22 x 14 m²
    # camtrack's explicit dialect is taken as given, outline or not
    explicit = {"type": "FeatureCollection", "coordinates": "planar", "bbox": [0, 0, 20, 12], "features": [
        feature(rect(0, 0, 20, 12), blocks="both", id="slab"), feature(rect(2, 2, 3, 3), blocks="both", id="box")]}
    s2 = geojson_to_scene(explicit)
    assert {o.id for o in s2.obstacles} == {"slab", "box"}
    assert any("'slab' covers" in w for w in s2.extra["import"]["warnings"])


def test_wrld_documents_import_as_before():
    path = DATA / "wrld_westport_house/westport-house-floor-gf.geojson"
    bundled = json.loads((ROOT / "scenes/westport.json").read_text())
    scene = load_scene(path)
    assert scene.to_dict()["obstacles"] == bundled["obstacles"]
    s = scene.extra["import"]
    assert (s["floor"], s["walls"], s["doors"], s["glass"], s["rooms"], s["warnings"]) == (1, 39, 36, 20, 2, [])


# ---------------------------------------------------------------------- CRS
def _house(points_xy, crs: str | None, **extra):
    doc = {"type": "FeatureCollection", "features": [
        feature(np.asarray(points_xy[0]).tolist(), type="floor", id="f"),
        feature(np.asarray(points_xy[1]).tolist(), type="stairs", id="s")], **extra}
    if crs:
        doc["crs"] = {"type": "name", "properties": {"name": crs}}
    return doc


def test_web_mercator_is_reprojected_not_read_as_metres():
    from pyproj import Transformer

    house = [np.array(rect(0, 0, 12, 9)), np.array(rect(5, 4, 6, 5))]  # a 12 x 9 m house at 56 degrees north
    lonlat = [to_lonlat(r) for r in house]
    merc = Transformer.from_crs("EPSG:4326", "EPSG:3857", always_xy=True)
    as_3857 = [np.column_stack(merc.transform(r[:, 0], r[:, 1])) for r in lonlat]
    ref = geojson_to_scene(_house(lonlat, None))
    scene = geojson_to_scene(_house(as_3857, "EPSG:3857"))
    assert scene.units == "m" and scene.bounds[:2] == (0.0, 0.0)
    assert scene.width == pytest.approx(ref.width, rel=1e-6) and scene.width == pytest.approx(14.0, rel=1e-3)
    assert scene.height == pytest.approx(11.0, rel=1e-3)  # not 1.79 times too large
    notes = scene.extra["import"]["warnings"]
    assert scene.extra["import"]["crs"] == "EPSG:3857" and any("reprojected" in n and "1.79" in n for n in notes)
    # the URN spelling too
    urn = geojson_to_scene(_house(as_3857, "urn:ogc:def:crs:EPSG::3857"))
    assert urn.width == pytest.approx(scene.width, rel=1e-9)


def test_projected_metres_and_feet():
    box = [np.array(rect(500000, 200000, 500010, 200008)), np.array(rect(500004, 200004, 500005, 200005))]
    bng = geojson_to_scene(_house(box, "EPSG:27700"))
    assert bng.bounds == (499999.0, 199999.0, 500011.0, 200009.0) and bng.units == "m"
    assert bng.extra["import"]["warnings"] == []
    feet = [np.array(rect(1000000, 200000, 1000040, 200030)), np.array(rect(1000010, 200010, 1000011, 200011))]
    ny = geojson_to_scene(_house(feet, "EPSG:2263"), margin=0.0)  # NY Long Island, US survey feet
    assert ny.width == pytest.approx(40 * 0.3048006096, rel=1e-9) and ny.units == "m"
    assert any("US survey foot" in w and "converted to metres" in w for w in ny.extra["import"]["warnings"])


@pytest.mark.parametrize("crs,words", [("EPSG:999999", "unknown CRS"), ("not a crs at all", "unknown CRS"),
                                       ("EPSG:4258", "not WGS 84"), ("EPSG:5703", "neither projected")])
def test_crs_that_cannot_be_read_as_metres_is_refused(crs, words):
    house = [np.array(rect(0, 0, 1, 1)), np.array(rect(0.2, 0.2, 0.4, 0.4))]
    with pytest.raises(SceneError, match=words) as e:
        geojson_to_scene(_house(house, crs))
    assert e.value.where == "crs"
    with pytest.raises(SceneError, match="crs"):
        geojson_to_scene({"type": "FeatureCollection", "crs": {"type": "link"}, "features": []})
    wgs84_3d = geojson_to_scene(_house([to_lonlat(r) for r in house], "EPSG:4979"))
    assert wgs84_3d.width == pytest.approx(3.0, rel=1e-3)  # WGS 84 3D reads as CRS84


# ---------------------------------------------------------------------- IMDF
def test_imdf_archive_zip_and_folder():
    zipped = load_scene(IMDF_ZIP)
    folder = load_scene(IMDF_DIR)
    assert zipped.to_dict() == folder.to_dict()
    assert parse_scene_bytes("venue.zip", IMDF_ZIP.read_bytes()).to_dict() == zipped.to_dict()
    assert zipped.name == "Riverside Library, level G" and zipped.units == "m" and zipped.resolution is None
    assert zipped.width == pytest.approx(42.0, abs=0.01) and zipped.height == pytest.approx(26.0, abs=0.01)
    s = zipped.extra["import"]
    assert (s["format"], s["level"], s["units_free"], s["units_blocked"], s["doors"], s["fixtures"], s["kiosks"]) \
        == ("imdf", "ordinal 0", 9, 4, 12, 8, 1)
    g = zipped.motion_geometry

    def at(x, y):  # the generator's metres (tests/data/imdf/generate_sample.py) to the scene's
        return shapely.Point(x + 1.0, y + 1.0)

    assert not g.intersects(at(5, 12)) and not g.intersects(at(20, 5.2))  # corridor, reading room
    assert g.contains(at(20, 22)) and g.contains(at(26, 18)) and g.contains(at(29.5, 15.5))  # staff, stairs, lift
    assert g.contains(at(18, 16)) is False  # restroom: free
    assert not g.intersects(at(18.8, 10)) and g.contains(at(15, 10))  # a door in the wall, and the wall
    assert not g.intersects(at(10, 5)) and g.contains(at(10, 2))  # the door from the lobby
    assert not g.intersects(at(5, 10.02))  # lobby and corridor are open to each other: no wall
    shelves = [o for o in zipped.obstacles if o.kind == "furniture" and o.height == 2.2]
    assert len(shelves) == 3 and g.contains(at(19, 2.3))
    assert [o.kind for o in zipped.obstacles].count("kiosk") == 1
    check_waypoints(zipped, [[6, 13], [20, 4.8]], radius=0.3)


def test_imdf_levels():
    files = read_imdf_archive(IMDF_ZIP)
    first = imdf_to_scene(files, level=1)
    assert first.name == "Riverside Library, level 1"
    by_id = imdf_to_scene(files, level=json.loads((IMDF_DIR / "level.geojson").read_text())["features"][1]["id"])
    assert by_id.to_dict()["obstacles"] == first.to_dict()["obstacles"] and by_id.bounds == first.bounds
    assert load_scene(IMDF_ZIP, level="1").to_dict() == first.to_dict()
    void = [o for o in first.obstacles if o.kind == "opentobelow"]
    assert void and {o.blocks for o in void} == {"motion"}
    with pytest.raises(SceneError, match=r"no level with ordinal 7; the archive has 0 \(G\), 1 \(1\)") as e:
        imdf_to_scene(files, level=7)
    assert e.value.where == "level"
    with pytest.raises(SceneError, match="no level with id"):
        imdf_to_scene(files, level="nope")
    with pytest.raises(SceneError, match="applies to IMDF archives only"):
        load_scene(DATA / "movingai/maps/arena.map", level=0)


# ---------------------------------------------------------------------- MovingAI scenarios
@pytest.mark.parametrize("stem,scen,moved", [("arena", "arena.map.scen", True),
                                             ("room-32-32-4", "room-32-32-4-even-1.scen", False)])
def test_movingai_scen_tour(stem, scen, moved):
    text = (DATA / f"movingai/maps/{stem}.map").read_text()
    scen_text = (DATA / f"movingai/scen/{scen}").read_text()
    scene = load_scene(DATA / f"movingai/maps/{stem}.map", scen=scen_text)
    assert scene.units == "cell" and scene.resolution == 1.0
    assert scene.tour is not None and len(scene.tour.waypoints) == 2
    check_waypoints(scene, scene.tour.waypoints, radius=1.0)
    t = scene.extra["import"]["tour"]
    rows = [ln.split("\t") for ln in scen_text.splitlines()[1:] if ln.strip()]
    assert t["optimal"] == max(float(r[8]) for r in rows) or not moved and t["candidates"] < len(rows)
    assert bool(scene.extra["import"]["warnings"]) == moved
    from camtrack.guide import plan_guide

    plan_guide(scene, scene.tour.waypoints, Params(guide_radius=0.3, dt=0.2))
    # the pick: the longest problem with clearance at both ends
    m = movingai_to_scene(text, name=stem)
    assert m.tour is None
    pick = pick_scen_tour(~_blocked(text), scen_text)
    assert pick.line == t["line"]


def _blocked(text):
    lines = text.splitlines()
    return np.array([[ch not in ".GS" for ch in row] for row in lines[lines.index("map") + 1:] if row])


def test_scen_errors_name_the_line():
    text = (DATA / "movingai/maps/room-32-32-4.map").read_text()
    with pytest.raises(SceneError, match="version") as e:
        movingai_to_scene(text, name="r", scen="0\tm\t32\t32\t1\t1\t2\t2\t1\n")
    assert "line 1" in e.value.where
    with pytest.raises(SceneError, match="49 x 49 map, but the map is 32 x 32") as e:
        movingai_to_scene(text, name="r", scen=(DATA / "movingai/scen/arena.map.scen").read_text())
    assert e.value.where == "r scen line 2"
    with pytest.raises(SceneError, match="expected 9 fields"):
        movingai_to_scene(text, name="r", scen="version 1\n0\tm\t32\t32\n")
    with pytest.raises(SceneError, match="applies to MovingAI maps only"):
        load_scene(DATA / "houseexpo/house_expo_room_0000.json", scen="version 1\n")


# ---------------------------------------------------------------------- USC
USC = sorted((DATA / "usc_coverage_benchmark/scenes").glob("*.json"))


@pytest.mark.parametrize("path", USC, ids=lambda p: p.stem)
def test_usc_scenes(path):
    doc = json.loads(path.read_text())
    scene = load_scene(path)
    assert scene.bounds == (-15.0, -15.0, 15.0, 15.0) and scene.units == "m"
    assert len(scene.obstacles) == len(doc["obstacles"])
    for o, raw in zip(scene.obstacles, doc["obstacles"]):  # placed at the first point of the path
        first = [float(v) for v in raw["path"].split("((")[1].rstrip(")").split(",")[0].split()]
        shape = np.array([[float(v) for v in p.split()] for p in raw["shape"].split("((")[1].rstrip(")").split(",")])
        assert o.geometry.equals(shapely.Polygon(shape + first))
    usc = scene.extra["usc"]
    assert len(usc["cameras"]) == len(doc["cameras"]) and usc["camera_fov_half_angle_deg"] == doc["cameraFoV"]
    moving_target = "," in doc["targets"][0]["path"]
    if moving_target or len(doc["targets"]) > 1:
        assert scene.tour is not None
        from camtrack.guide import plan_guide

        check_waypoints(scene, scene.tour.waypoints, radius=0.3)
        plan_guide(scene, scene.tour.waypoints, Params(guide_radius=0.3, dt=0.2))
    else:
        assert scene.tour is None


def test_usc_bad_wkt():
    base = json.loads(USC[0].read_text())
    for key, value, words in [("boundary", "POLYGON((0 0, 1 x))", "not a number"),
                              ("boundary", "CIRCLE(0 0 1)", "expected WKT"),
                              ("boundary", "POLYGON((0 0, 1 1, 2))", "pairs of numbers"),
                              ("boundary", "POLYGON((0 0, 1 1, 2 2))", "simple polygon")]:
        with pytest.raises(SceneError, match=words) as e:
            parse_scene_bytes("s.json", json.dumps({**base, key: value}).encode())
        assert key in e.value.where


# ---------------------------------------------------------------------- units, resolution, documents
def test_units_and_resolution():
    ros = load_scene(DATA / "ros_maps/turtlebot3/map.yaml")
    assert (ros.units, ros.resolution) == ("m", 0.05)
    assert ros.to_dict()["resolution"] == 0.05 and ros.extra["import"]["format"] == "ros"
    grid = load_scene(DATA / "movingai/maps/maze-32-32-2.map")
    assert (grid.units, grid.resolution) == ("cell", 1.0)
    he = load_scene(DATA / "houseexpo/house_expo_room_0000.json")
    assert (he.units, he.resolution) == ("m", None) and "resolution" not in he.to_dict()
    back = Scene.from_dict(json.loads(json.dumps(ros.to_dict())))
    assert back.resolution == 0.05 and back.sha256 == ros.sha256
    old = json.loads((ROOT / "scenes/factory.json").read_text())
    assert "resolution" not in old and Scene.from_dict(old).resolution is None
    for bad in (0, -1, "0.05", True, float("inf")):
        with pytest.raises(SceneError, match="finite number > 0") as e:
            Scene.from_dict({"bounds": [0, 0, 1, 1], "resolution": bad})
        assert e.value.where == "resolution"


def test_cli_import_prints_the_summary(tmp_path):
    out = tmp_path / "arena.json"
    r = subprocess.run([sys.executable, "-m", "camtrack.cli", "import", str(DATA / "movingai/maps/arena.map"),
                        "--scen", str(DATA / "movingai/scen/arena.map.scen"), "--out", str(out)],
                       capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    assert "(movingai)" in r.stderr and "49 x 49 cell" in r.stderr and "resolution 1 cell" in r.stderr
    assert "tour of 2 waypoints" in r.stderr and "warning:" in r.stderr
    assert Scene.from_dict(json.loads(out.read_text())).tour is not None
    r = subprocess.run([sys.executable, "-m", "camtrack.cli", "import", str(IMDF_ZIP), "--level", "1"],
                       capture_output=True, text=True, timeout=120)
    assert r.returncode == 0 and "level ordinal 1" in r.stderr and json.loads(r.stdout)["name"].endswith("level 1")
    r = subprocess.run([sys.executable, "-m", "camtrack.cli", "import", str(IMDF_ZIP), "--level", "9"],
                       capture_output=True, text=True, timeout=120)
    assert r.returncode == 2 and "level" in r.stderr and "ordinal 9" in r.stderr


# ---------------------------------------------------------------------- every sample map
SAMPLES = [
    "ros_maps/turtlebot3/map.yaml", "ros_maps/lse_arena/lse_arena.yaml", "ros_maps/aws_small_house/map.yaml",
    "ros_maps/aws_small_warehouse/map.yaml", "ros_maps/aws_bookstore/map.yaml", "movingai/maps/arena.map",
    "movingai/maps/room-32-32-4.map", "movingai/maps/maze-32-32-2.map", "houseexpo/house_expo_room_0000.json",
    "wrld_westport_house/westport-house-floor-gf.geojson", "imdf/riverside-library.zip",
    *(f"usc_coverage_benchmark/scenes/{p.name}" for p in USC),
]


@pytest.mark.parametrize("rel", SAMPLES)
def test_every_sample_map_imports(rel):
    scene = load_scene(DATA / rel)
    scene.validate()
    summary = scene.extra["import"]
    assert summary["format"] and isinstance(summary["warnings"], list) and summary["units"] == scene.units
    assert scene.units in ("m", "cell")
    assert (scene.resolution is not None) == (summary["format"] in ("ros", "movingai"))


@pytest.mark.parametrize("sid", ["aws-house", "aws-warehouse", "aws-bookstore", "houseexpo-home"])
def test_bundled_real_maps_have_walkable_tours(sid):
    from camtrack.guide import plan_guide

    scene = Scene.from_dict(json.loads((ROOT / f"scenes/{sid}.json").read_text()))
    assert scene.tour is not None and 5 <= len(scene.tour.waypoints) <= 8 and scene.extra.get("source")
    assert not scene.tour.params  # the camera's defaults follow the scene's scale
    check_waypoints(scene, scene.tour.waypoints, radius=1.0)  # open floor
    plan_guide(scene, scene.tour.waypoints, Params(guide_radius=0.3, dt=0.2))


# ---------------------------------------------------------------------- speed and memory
BIG_MAP = textwrap.dedent('''
    import resource, sys, time
    import numpy as np
    rng = np.random.default_rng(2)
    n = 4000
    a = np.full((n, n), 205, np.uint8)
    a[100:-100, 100:-100] = 254
    for k in range(100, n - 100, 300):          # walls every 12 to 15 m, doors in them
        a[k:k + 4, 100:-100] = 0
        a[100:-100, k:k + 4] = 0
    for k in range(250, n - 100, 300):
        a[k - 3:k + 7, 100:-100:150] = 254
        a[100:-100:150, k - 3:k + 7] = 254
    for _ in range(3000):                         # furniture
        y, x = rng.integers(120, n - 160, 2)
        a[y:y + rng.integers(8, 40), x:x + rng.integers(8, 40)] = 0
    occ = a == 0                                  # ragged walls and scan noise
    nb = np.zeros_like(occ)
    nb[1:] |= occ[:-1]; nb[:-1] |= occ[1:]; nb[:, 1:] |= occ[:, :-1]; nb[:, :-1] |= occ[:, 1:]
    free = a == 254
    a[nb & free & (rng.random(a.shape) < 0.3)] = 0
    a[free & (rng.random(a.shape) < 0.001)] = 0
    out = sys.argv[1]
    open(out + "/m.pgm", "wb").write(b"P5\\n%d %d\\n255\\n" % (n, n) + a.tobytes())
    open(out + "/m.yaml", "w").write("image: m.pgm\\nresolution: 0.05\\norigin: [0.0, 0.0, 0.0]\\n")
''')
IMPORT_BIG_MAP = textwrap.dedent('''
    import resource, sys, time
    from camtrack.scene import load_scene
    t0 = time.perf_counter()
    scene = load_scene(sys.argv[1] + "/m.yaml")
    dt = time.perf_counter() - t0
    hwm = next(int(x.split()[1]) for x in open("/proc/self/status") if x.startswith("VmHWM"))  # this image only (ru_maxrss keeps the forking parent's peak)
    print(dt, hwm / 1024, len(scene.obstacles), scene.n_vertices)
''')


def test_a_4000_by_4000_map_imports_in_5_s_and_500_mb(tmp_path):
    """A building floor of 200 x 200 m at 0.05 m/px with ragged walls and scan noise, as a
    laser map gives them; the import alone is measured, in a fresh process (peak RSS of the
    whole process, the interpreter and its libraries included)."""
    r = subprocess.run([sys.executable, "-c", BIG_MAP, str(tmp_path)], capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    r = subprocess.run([sys.executable, "-c", IMPORT_BIG_MAP, str(tmp_path)], capture_output=True, text=True,
                       timeout=300, cwd=ROOT)
    assert r.returncode == 0, r.stderr
    seconds, peak_mb, n_obstacles, n_vertices = (float(v) for v in r.stdout.split())
    print(f"\n4000 x 4000 map: {seconds:.2f} s, peak RSS {peak_mb:.0f} MB, {n_obstacles:.0f} obstacles, "
          f"{n_vertices:.0f} vertices")
    assert n_obstacles > 10_000
    assert seconds <= 5.0
    assert peak_mb <= 500.0


def test_ragged_raster_keeps_the_half_cell_guarantee():
    from camtrack.scene.raster import occupancy_to_obstacles

    rng = np.random.default_rng(5)
    blocked = np.zeros((300, 300), dtype=bool)
    blocked[::40, :] = blocked[:, ::40] = True
    blocked |= np.roll(blocked, 1, axis=0) & (rng.random(blocked.shape) < 0.4)
    blocked |= rng.random(blocked.shape) < 0.01
    obs = occupancy_to_obstacles(blocked, origin=(-3.0, 2.0), resolution=0.1, row0_is_top=True)
    assert all(o.geometry.is_valid and o.geometry.area > 0 for o in obs)
    union = shapely.union_all([o.geometry for o in obs])
    cells = blocked[::-1]
    rr, cc = np.nonzero(cells)
    exact = shapely.union_all(shapely.box(-3 + cc * 0.1, 2 + rr * 0.1, -3 + (cc + 1) * 0.1, 2 + (rr + 1) * 0.1))
    assert shapely.hausdorff_distance(union.boundary, exact.boundary) <= 0.05 + 1e-9
    assert shapely.symmetric_difference(union, exact).area <= 0.5 * exact.boundary.length * 0.05
