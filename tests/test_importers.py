"""Importers: real sample maps (tests/data, see NOTICE.md) and synthetic edge cases.

Each real sample is checked against an independent reading of the source file (Pillow
for the PGMs, a plain character scan for MovingAI, haversine distances for GeoJSON).
"""

from __future__ import annotations

import io
import json
import math
import struct
import time
import zlib
from collections import deque
from pathlib import Path

import numpy as np
import pytest
import shapely
from PIL import Image

from camtrack.scene import (
    Scene,
    SceneError,
    geojson_to_scene,
    houseexpo_to_scene,
    load_ros_map,
    load_scene,
    movingai_to_scene,
    occupancy_to_obstacles,
    parse_scene_bytes,
    ros_map_to_scene,
    scene_to_geojson,
)
from camtrack.scene.ros import read_pgm

DATA = Path(__file__).parent / "data"
R_EARTH = 6371008.8
ROS_YAML = "image: m.pgm\nresolution: 0.5\norigin: [1.0, 2.0, 0.0]\nnegate: {negate}\noccupied_thresh: {occ}\nfree_thresh: {free}\n"


# ---------------------------------------------------------------------- helpers
def pgm_p5(arr: np.ndarray, maxval: int = 255) -> bytes:
    h, w = arr.shape
    return f"P5\n# test\n{w} {h}\n{maxval}\n".encode() + arr.astype(np.uint8).tobytes()


def pgm_p2(arr: np.ndarray, maxval: int = 255) -> bytes:
    h, w = arr.shape
    body = "\n".join(" ".join(str(int(v)) for v in row) for row in arr)
    return f"P2\n{w} {h}\n{maxval}\n{body}\n".encode()


def cell_centres(shape, origin, res, row0_is_top=True):
    """World centres of every cell, arrays of shape (H, W)."""
    h, w = shape
    rr, cc = np.mgrid[0:h, 0:w]
    x = origin[0] + (cc + 0.5) * res
    y = origin[1] + ((h - rr - 0.5) if row0_is_top else (rr + 0.5)) * res
    return x, y


def deep(mask: np.ndarray) -> np.ndarray:
    """Cells whose whole 3 x 3 neighbourhood (inside the raster) shares their value."""
    p = np.pad(mask, 1, mode="edge")
    same = np.ones(mask.shape, dtype=bool)
    for dy in (0, 1, 2):
        for dx in (0, 1, 2):
            same &= p[dy : dy + mask.shape[0], dx : dx + mask.shape[1]] == mask
    return same


def edge_count(mask: np.ndarray) -> int:
    """Number of unit cell edges on the boundary of the blocked region (raster border included)."""
    p = np.pad(mask, 1).astype(np.int8)
    return int(np.abs(np.diff(p, axis=0)).sum() + np.abs(np.diff(p, axis=1)).sum())


def components4(mask: np.ndarray) -> int:
    h, w = mask.shape
    seen = np.zeros_like(mask)
    n = 0
    for r, c in zip(*np.nonzero(mask)):
        if seen[r, c]:
            continue
        n += 1
        seen[r, c] = True
        q = deque([(r, c)])
        while q:
            y, x = q.popleft()
            for yy, xx in ((y + 1, x), (y - 1, x), (y, x + 1), (y, x - 1)):
                if 0 <= yy < h and 0 <= xx < w and mask[yy, xx] and not seen[yy, xx]:
                    seen[yy, xx] = True
                    q.append((yy, xx))
    return n


def check_raster_scene(scene: Scene, blocked: np.ndarray, origin, res, *, geometry=None, min_agree=0.999):
    """Obstacle area and cell membership agree with the raster within half a cell."""
    g = scene.motion_geometry if geometry is None else geometry
    area = g.area
    cells = blocked.sum() * res * res
    tol = edge_count(blocked) * res * (res / 2)
    assert abs(area - cells) <= tol, (area, cells, tol)
    x, y = cell_centres(blocked.shape, origin, res)
    inside = shapely.contains_xy(g, x, y)
    touches = shapely.intersects_xy(g, x, y)
    d = deep(blocked)
    assert inside[d & blocked].all(), "a deep blocked cell centre is not inside an obstacle"
    assert not touches[d & ~blocked].any(), "a deep free cell centre touches an obstacle"
    assert (inside == blocked).mean() >= min_agree


def haversine(lon1, lat1, lon2, lat2):
    p1, p2 = math.radians(lat1), math.radians(lat2)
    dp, dl = p2 - p1, math.radians(lon2 - lon1)
    a = math.sin(dp / 2) ** 2 + math.cos(p1) * math.cos(p2) * math.sin(dl / 2) ** 2
    return 2 * R_EARTH * math.asin(math.sqrt(a))


def square(cx, cy, r):
    return [[cx - r, cy - r], [cx + r, cy - r], [cx + r, cy + r], [cx - r, cy + r], [cx - r, cy - r]]


def feature(coords, **props):
    return {"type": "Feature", "properties": props, "geometry": {"type": "Polygon", "coordinates": [coords]}}


# ---------------------------------------------------------------------- raster
def test_raster_ring_keeps_hole_and_exact_area():
    blocked = np.ones((5, 5), dtype=bool)
    blocked[1:4, 1:4] = False
    obs = occupancy_to_obstacles(blocked, origin=(10.0, 20.0), resolution=2.0, row0_is_top=True)
    assert len(obs) == 1
    (o,) = obs
    assert len(o.holes) == 1
    assert o.geometry.area == pytest.approx(16 * 4.0)
    assert shapely.Polygon(o.holes[0]).bounds == (12.0, 22.0, 18.0, 28.0)
    assert o.geometry.exterior.is_ccw


def test_raster_orientation_and_diagonal_split():
    blocked = np.zeros((3, 4), dtype=bool)
    blocked[0, 0] = True  # top-left
    blocked[1, 1] = True  # touches it only at a corner
    top = occupancy_to_obstacles(blocked, origin=(1.0, 2.0), resolution=0.5, row0_is_top=True, id_prefix="t")
    assert [o.id for o in top] == ["t-0", "t-1"]
    boxes = sorted(o.geometry.bounds for o in top)
    assert boxes == [(1.0, 3.0, 1.5, 3.5), (1.5, 2.5, 2.0, 3.0)]
    bottom = occupancy_to_obstacles(blocked, origin=(1.0, 2.0), resolution=0.5, row0_is_top=False)
    assert sorted(o.geometry.bounds for o in bottom) == [(1.0, 2.0, 1.5, 2.5), (1.5, 2.5, 2.0, 3.0)]


def test_raster_random_rasters_are_valid_and_faithful():
    rng = np.random.default_rng(7)
    for trial in range(20):
        h, w = rng.integers(1, 40, size=2)
        blocked = rng.random((h, w)) < rng.uniform(0.1, 0.9)
        if trial % 3 == 0:  # blobs, not salt and pepper
            blocked = np.kron(blocked[: h // 4 + 1, : w // 4 + 1], np.ones((4, 4), dtype=bool))[:h, :w]
        res, origin = 0.25, (-3.0, 5.0)
        obs = occupancy_to_obstacles(blocked, origin=origin, resolution=res, row0_is_top=True)
        scene = Scene("r", (origin[0], origin[1], origin[0] + w * res, origin[1] + h * res), tuple(obs))
        scene.validate()
        for o in obs:
            assert o.geometry.is_valid and o.geometry.area > 0
        if blocked.any():
            check_raster_scene(scene, blocked, origin, res, min_agree=0.97)
        else:
            assert obs == []


def test_raster_rejects_bad_input():
    with pytest.raises(SceneError, match="boolean"):
        occupancy_to_obstacles(np.zeros((2, 2)), resolution=1.0, row0_is_top=True)
    with pytest.raises(SceneError, match="2-D"):
        occupancy_to_obstacles(np.zeros(4, dtype=bool), resolution=1.0, row0_is_top=True)
    with pytest.raises(SceneError, match="> 0"):
        occupancy_to_obstacles(np.zeros((2, 2), dtype=bool), resolution=0.0, row0_is_top=True)
    with pytest.raises(SceneError, match="unknown value 'walls'"):
        occupancy_to_obstacles(np.ones((2, 2), dtype=bool), resolution=1.0, row0_is_top=True, blocks="walls")


# ---------------------------------------------------------------------- ROS
def test_turtlebot3_map_matches_its_pgm_and_is_fast():
    yaml_path = DATA / "ros_maps/turtlebot3/map.yaml"
    img = (DATA / "ros_maps/turtlebot3/map.pgm").read_bytes()
    t0 = time.perf_counter()
    scene = ros_map_to_scene(yaml_path.read_text(), img, name="turtlebot3")
    elapsed = time.perf_counter() - t0
    assert elapsed < 1.0, f"import took {elapsed:.2f} s"
    scene.validate()
    assert load_ros_map(yaml_path).to_dict() == scene.to_dict() | {"name": "map"}

    grey = np.asarray(Image.open(io.BytesIO(img))).astype(float)  # independent decoder
    h, w = grey.shape
    assert (h, w) == (384, 384)
    assert scene.bounds == pytest.approx((-10.0, -10.0, -10.0 + w * 0.05, -10.0 + h * 0.05))
    p = (255.0 - grey) / 255.0
    occupied, unknown = p > 0.65, (p >= 0.196) & (p <= 0.65)
    assert (grey == 205).sum() == unknown.sum() > 0  # MANIFEST: 205 is unknown

    occ = [o for o in scene.obstacles if o.kind is None]
    unk = [o for o in scene.obstacles if o.kind == "unknown"]
    assert occ and unk and len(occ) + len(unk) == len(scene.obstacles)
    assert all(o.blocks == "both" for o in scene.obstacles)
    origin, res = (-10.0, -10.0), 0.05
    check_raster_scene(scene, occupied, origin, res, geometry=shapely.union_all([o.geometry for o in occ]))
    check_raster_scene(scene, unknown, origin, res, geometry=shapely.union_all([o.geometry for o in unk]))
    # the free fraction: about 5 % of this map is mapped free space
    free = scene.bounds_polygon.difference(scene.motion_geometry).area / (scene.width * scene.height)
    assert free == pytest.approx((p < 0.196).mean(), abs=0.01)


def test_lse_arena():
    scene = load_scene(DATA / "ros_maps/lse_arena/lse_arena.yaml")
    scene.validate()
    grey = np.asarray(Image.open(DATA / "ros_maps/lse_arena/lse_arena.pgm")).astype(float)
    assert grey.shape == (60, 80)
    assert scene.bounds == pytest.approx((0.0, 0.0, 80 * 0.05, 60 * 0.05))
    assert not [o for o in scene.obstacles if o.kind == "unknown"]  # this map has no 205 pixels
    check_raster_scene(scene, (255 - grey) / 255 > 0.65, (0.0, 0.0), 0.05)


@pytest.mark.parametrize("encode", [pgm_p5, pgm_p2], ids=["P5", "P2"])
def test_ros_thresholds_and_negate(encode):
    # one row of pixels, left to right: black, 205 (unknown grey), 254 (almost white), white
    row = np.array([[0, 205, 254, 255]], dtype=np.uint8)
    img = encode(row)

    def kinds(**kw):
        meta = dict(negate=0, occ=0.65, free=0.196) | kw
        scene = ros_map_to_scene(ROS_YAML.format(**meta), img, name="t")
        out = []
        for i in range(4):
            pt = shapely.Point(1.0 + (i + 0.5) * 0.5, 2.25)
            hit = [o.kind or "occupied" for o in scene.obstacles if o.geometry.contains(pt)]
            out.append(hit[0] if hit else "free")
        return out, scene

    got, scene = kinds()
    assert got == ["occupied", "unknown", "free", "free"]
    assert scene.bounds == (1.0, 2.0, 3.0, 2.5)
    # negate: p = v / 255, so white is occupied and 205 (p = 0.80) is occupied too
    assert kinds(negate=1)[0] == ["free", "occupied", "occupied", "occupied"]
    # a higher occupied threshold turns 205 (p = 0.80) into unknown again
    assert kinds(negate=1, occ=0.9)[0] == ["free", "unknown", "occupied", "occupied"]
    # free_thresh 0 leaves nothing free: p = 0 for white is not < 0
    assert kinds(free=0.0)[0] == ["occupied", "unknown", "unknown", "unknown"]


def test_ros_maxval_png_and_row0_top():
    arr = np.full((2, 3), 255, dtype=np.uint8)
    arr[0, 0] = 0  # top-left pixel occupied
    yaml_text = ROS_YAML.format(negate=0, occ=0.65, free=0.196)
    expected = ros_map_to_scene(yaml_text, pgm_p5(arr), name="t")
    (o,) = expected.obstacles
    assert o.geometry.bounds == (1.0, 2.5, 1.5, 3.0)  # top row is y high
    four_bit = pgm_p5(np.where(arr == 255, 15, 0), maxval=15)
    assert ros_map_to_scene(yaml_text, four_bit, name="t").to_dict() == expected.to_dict()
    buf = io.BytesIO()
    Image.fromarray(arr).save(buf, format="PNG")
    assert ros_map_to_scene(yaml_text, buf.getvalue(), name="t").to_dict() == expected.to_dict()
    rgb = io.BytesIO()
    Image.fromarray(np.dstack([arr] * 3)).save(rgb, format="PNG")
    assert ros_map_to_scene(yaml_text, rgb.getvalue(), name="t").to_dict() == expected.to_dict()


def _png_header_only(w: int, h: int) -> bytes:
    def chunk(t, d):
        return struct.pack(">I", len(d)) + t + d + struct.pack(">I", zlib.crc32(t + d))

    return b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", struct.pack(">IIBBBBB", w, h, 8, 0, 0, 0, 0)) + chunk(b"IEND", b"")


def test_ros_bad_images():
    yaml_text = ROS_YAML.format(negate=0, occ=0.65, free=0.196)
    good = pgm_p5(np.zeros((10, 10), dtype=np.uint8))
    with pytest.raises(SceneError, match="truncated PGM data") as e:
        ros_map_to_scene(yaml_text, good[:-7], name="t")
    assert "10 x 10" in e.value.message and "m.pgm" in e.value.where
    with pytest.raises(SceneError, match="truncated PGM data"):
        read_pgm(pgm_p2(np.zeros((3, 3)))[:-4])
    with pytest.raises(SceneError, match="truncated PGM header"):
        read_pgm(b"P5\n10")
    with pytest.raises(SceneError, match=r"100000 x 100000 = 10000000000 pixels exceeds the limit"):
        read_pgm(b"P5\n100000 100000\n255\n\x00\x00")
    with pytest.raises(SceneError, match=r"10000 x 10000 = 100000000 pixels exceeds the limit"):
        ros_map_to_scene(yaml_text, _png_header_only(10000, 10000), name="t")
    with pytest.raises(SceneError, match="image too large"):
        ros_map_to_scene(yaml_text, _png_header_only(40000, 40000), name="t")
    with pytest.raises(SceneError, match=r"magic b'P6'"):
        read_pgm(b"P6\n1 1\n255\n\x00\x00\x00")
    with pytest.raises(SceneError, match="not a PGM, PNG"):
        ros_map_to_scene(yaml_text, b"GIF? no, just text", name="t")
    with pytest.raises(SceneError, match="integers"):
        read_pgm(b"P5\nten 10\n255\n")


def test_ros_bad_yaml():
    img = pgm_p5(np.zeros((2, 2), dtype=np.uint8))
    rotated = "image: m.pgm\nresolution: 0.05\norigin: [0, 0, 0.5]\n"
    with pytest.raises(SceneError, match="rotated maps are unsupported") as e:
        ros_map_to_scene(rotated, img, name="t")
    assert e.value.where.endswith("origin[2]")
    with pytest.raises(SceneError, match="resolution"):
        ros_map_to_scene("image: m.pgm\nresolution: -1\norigin: [0, 0, 0]\n", img, name="t")
    with pytest.raises(SceneError, match="origin"):
        ros_map_to_scene("image: m.pgm\nresolution: 1\norigin: [0, .nan, 0]\n", img, name="t")
    with pytest.raises(SceneError, match="unknown mode"):
        ros_map_to_scene("image: m.pgm\nresolution: 1\norigin: [0, 0, 0]\nmode: fuzzy\n", img, name="t")
    # safe YAML only: a Python object tag is refused, not constructed
    evil = "image: !!python/object/apply:os.system ['true']\nresolution: 1\norigin: [0, 0, 0]\n"
    with pytest.raises(SceneError, match="invalid YAML"):
        ros_map_to_scene(evil, img, name="t")


# ---------------------------------------------------------------------- MovingAI
def _scan_map(text: str) -> np.ndarray:
    """Blocked (not . G S) cells of a .map by a plain character scan, shape (H, W)."""
    lines = text.splitlines()
    start = lines.index("map") + 1
    return np.array([[ch not in ".GS" for ch in row] for row in lines[start:] if row])


@pytest.mark.parametrize("stem,scen", [("arena", "arena.map.scen"), ("room-32-32-4", "room-32-32-4-even-1.scen")])
def test_movingai_samples(stem, scen):
    text = (DATA / f"movingai/maps/{stem}.map").read_text()
    scene = load_scene(DATA / f"movingai/maps/{stem}.map")
    scene.validate()
    blocked = _scan_map(text)
    h, w = blocked.shape
    assert scene.bounds == (0.0, 0.0, float(w), float(h))
    assert scene.name == stem and scene.tour is None
    # every 4-connected blocked region is one obstacle
    assert len(scene.obstacles) == components4(blocked)
    check_raster_scene(scene, blocked, (0.0, 0.0), 1.0)
    # every scenario start and goal is a free cell centre; the benchmark's own data
    rows = [ln.split("\t") for ln in (DATA / f"movingai/scen/{scen}").read_text().splitlines()[1:] if ln.strip()]
    assert len(rows) > 50
    g = scene.motion_geometry
    for row in rows:
        assert (int(row[2]), int(row[3])) == (w, h)
        for sx, sy in ((int(row[4]), int(row[5])), (int(row[6]), int(row[7]))):
            assert not blocked[sy, sx]
            assert not g.intersects(shapely.Point(sx + 0.5, h - sy - 0.5)), (sx, sy)
    # and cell size scales everything
    big = movingai_to_scene(text, name=stem, cell_size=2.5)
    assert big.bounds == (0.0, 0.0, 2.5 * w, 2.5 * h)
    assert big.motion_geometry.area == pytest.approx(6.25 * scene.motion_geometry.area)


def test_movingai_water_is_motion_only():
    text = "type octile\nheight 3\nwidth 4\nmap\n@...\n.WW.\n..T.\n"
    scene = movingai_to_scene(text, name="pond")
    water = [o for o in scene.obstacles if o.kind == "water"]
    assert len(water) == 1 and water[0].blocks == "motion" and water[0].id == "water-0"
    assert water[0].geometry.bounds == (1.0, 1.0, 3.0, 2.0)
    solid = [o for o in scene.obstacles if o.kind != "water"]
    assert {o.blocks for o in solid} == {"both"} and len(solid) == 2
    pond = shapely.Point(2.0, 1.5)
    assert scene.motion_geometry.contains(pond) and not scene.view_geometry.intersects(pond)
    with pytest.raises(SceneError, match="unknown cell character 'X'"):
        movingai_to_scene(text.replace("T", "X"), name="bad")
    with pytest.raises(SceneError, match="cell_size"):
        movingai_to_scene(text, name="pond", cell_size=0)


# ---------------------------------------------------------------------- HouseExpo
def test_houseexpo_sample():
    doc = json.loads((DATA / "houseexpo/house_expo_room_0000.json").read_text())
    scene = load_scene(DATA / "houseexpo/house_expo_room_0000.json")
    scene.validate()
    assert scene.name == doc["id"]
    lo, hi = doc["bbox"]["min"], doc["bbox"]["max"]
    assert scene.bounds == pytest.approx((lo[0] - 0.2, lo[1] - 0.2, hi[0] + 0.2, hi[1] + 0.2))
    v = np.array(doc["verts"])
    shoelace = 0.5 * abs(np.dot(v[:, 0], np.roll(v[:, 1], -1)) - np.dot(v[:, 1], np.roll(v[:, 0], -1)))
    free = scene.bounds_polygon.difference(scene.motion_geometry).area
    assert free == pytest.approx(shoelace, rel=1e-9)
    assert all(o.blocks == "both" and o.kind == "wall" for o in scene.obstacles)
    g = scene.motion_geometry
    assert not g.intersects(shapely.Point(2.5, 1.5))  # inside the storage room
    assert g.contains(shapely.Point(1.5, 2.59))  # the thin interior wall slit between y 2.54 and 2.64
    assert g.contains(shapely.Point(0.05, 4.0))  # the outer wall
    assert houseexpo_to_scene(doc, name="plan").name == "plan"


def test_houseexpo_bad():
    with pytest.raises(SceneError, match="needs at least 3 points"):
        houseexpo_to_scene({"verts": [[0, 0], [1, 1]], "bbox": {"min": [0, 0], "max": [1, 1]}})
    with pytest.raises(SceneError, match="outside the bbox") as e:
        houseexpo_to_scene({"verts": [[0, 0], [2, 0], [2, 2]], "bbox": {"min": [0, 0], "max": [1, 1]}})
    assert e.value.where == "verts[1]"


# ---------------------------------------------------------------------- GeoJSON / WRLD
def test_westport_house():
    path = DATA / "wrld_westport_house/westport-house-floor-gf.geojson"
    doc = json.loads(path.read_text())
    scene = load_scene(path)
    scene.validate()
    lonlat = np.vstack([np.array(f["geometry"]["coordinates"][0]) for f in doc["features"]])
    (lon0, lat0), (lon1, lat1) = lonlat.min(axis=0), lonlat.max(axis=0)
    width = haversine(lon0, (lat0 + lat1) / 2, lon1, (lat0 + lat1) / 2)
    height = haversine((lon0 + lon1) / 2, lat0, (lon0 + lon1) / 2, lat1)
    assert 50 < width < 62 and 60 < height < 66  # MANIFEST: "about 50 x 63 m" (see the report)
    assert scene.bounds[:2] == (0.0, 0.0)
    assert scene.width == pytest.approx(width + 2.0, abs=0.05)  # 1 m margin each side
    assert scene.height == pytest.approx(height + 2.0, abs=0.05)

    types = [f["properties"]["type"] for f in doc["features"]]
    kinds = [o.kind for o in scene.obstacles]
    assert kinds.count("glass") == types.count("window") == 20
    assert kinds.count("stairs") == types.count("stairs")
    assert kinds.count("wall") >= types.count("wall") == 39
    assert kinds.count("exterior") == 1
    assert "door" not in kinds and "bathroom" not in kinds
    assert {o.blocks for o in scene.obstacles if o.kind == "glass"} == {"motion"}

    # each feature's interior point, projected independently, lands where its type says
    lonc, latc = (lon0 + lon1) / 2, (lat0 + lat1) / 2

    def proj(ring):
        ring = np.asarray(ring)[:, :2]
        x = R_EARTH * math.cos(math.radians(latc)) * np.radians(ring[:, 0] - lon0) + 1.0
        y = R_EARTH * np.radians(ring[:, 1] - lat0) + 1.0
        return np.column_stack([x, y])

    for f, t in zip(doc["features"], types):
        pt = shapely.Polygon(proj(f["geometry"]["coordinates"][0])).representative_point()
        moves, sees = scene.motion_geometry.intersects(pt), scene.view_geometry.intersects(pt)
        expect = {"door": (False, False), "bathroom": (False, False), "window": (True, False)}.get(t, (True, True))
        if t == "building_outline":
            continue
        assert (moves, sees) == expect, (f["properties"], t)
    # outside the outline is not floor
    assert scene.motion_geometry.contains(shapely.Point(0.5, 0.5))
    # exact round trip through planar GeoJSON text
    back = geojson_to_scene(json.loads(json.dumps(scene_to_geojson(scene))))
    assert back.to_dict() == scene.to_dict()


def test_wrld_derived_walls_from_rooms():
    # two rooms side by side in a 10 x 4 m outline, a door in their shared boundary, no wall features
    doc = {
        "type": "FeatureCollection",
        "coordinates": "planar",
        "features": [
            feature([[0, 0], [10, 0], [10, 4], [0, 4], [0, 0]], type="building_outline", id=1),
            feature([[0, 0], [5, 0], [5, 4], [0, 4], [0, 0]], type="room", id=2),
            feature([[5, 0], [10, 0], [10, 4], [5, 4], [5, 0]], type="room", id=3),
            feature([[4.8, 1.5], [5.2, 1.5], [5.2, 2.5], [4.8, 2.5], [4.8, 1.5]], type="door", id=4),
            feature(square(2, 2, 0.5), type="placeholder", id=5),
        ],
    }
    scene = geojson_to_scene(doc, name="rooms")
    g = scene.motion_geometry
    assert scene.bounds == (-1.0, -1.0, 11.0, 5.0)
    assert g.contains(shapely.Point(5.0, 3.5))  # derived wall on the shared boundary
    assert not g.intersects(shapely.Point(5.0, 2.0))  # the door
    assert not g.intersects(shapely.Point(7.5, 2.0))  # room interiors are free
    assert g.contains(shapely.Point(2.0, 2.0))  # furniture
    assert g.contains(shapely.Point(-0.5, 2.0))  # outside the outline
    assert any(o.id.startswith("derived-wall") for o in scene.obstacles)
    free = geojson_to_scene(doc, outside_blocks=None)
    assert not free.motion_geometry.intersects(shapely.Point(-0.5, 2.0))


def test_crs84_projection_distances():
    doc = {
        "type": "FeatureCollection",
        "features": [
            feature(square(10.0, 60.0, 0.00001), blocks="both", id="a"),
            feature(square(10.0, 60.001, 0.00001), blocks="both", id="b"),
            feature(square(10.002, 60.0, 0.00001), blocks="view", id="c"),
        ],
    }
    scene = geojson_to_scene(doc)
    c = {o.id: o.geometry.centroid for o in scene.obstacles}
    assert c["a"].distance(c["b"]) == pytest.approx(R_EARTH * math.radians(0.001), rel=1e-6)  # 111.195 m
    assert c["a"].distance(c["b"]) == pytest.approx(111.2, abs=0.05)
    east = R_EARTH * math.cos(math.radians(60.0005)) * math.radians(0.002)
    assert c["a"].distance(c["c"]) == pytest.approx(east, rel=1e-6)
    assert c["a"].distance(c["c"]) == pytest.approx(haversine(10.0, 60.0, 10.002, 60.0), rel=1e-4)
    # bounds start at 0, features a 1 m margin in
    xmin, ymin = min(o.geometry.bounds[0] for o in scene.obstacles), min(o.geometry.bounds[1] for o in scene.obstacles)
    assert scene.bounds[:2] == (0.0, 0.0) and (xmin, ymin) == pytest.approx((1.0, 1.0))
    assert {o.id: o.blocks for o in scene.obstacles} == {"a": "both", "b": "both", "c": "view"}


def test_planar_declarations():
    feats = [feature(square(500000.0, 200000.0, 5.0), id="box")]
    legacy = {"type": "FeatureCollection", "crs": {"type": "name", "properties": {"name": "EPSG:27700"}}, "features": feats}
    scene = geojson_to_scene(legacy)
    assert scene.obstacles[0].geometry.bounds == (499995.0, 199995.0, 500005.0, 200005.0)
    assert scene.bounds == (499994.0, 199994.0, 500006.0, 200006.0)
    # the same numbers as CRS84 are out of range
    with pytest.raises(SceneError, match=r"outside \[-180, 180\]") as e:
        geojson_to_scene({"type": "FeatureCollection", "features": [feature([[0, 0], [1, 0], [1, 1]]), *feats]})
    assert e.value.where == "features[1] (id 'box').geometry.coordinates[0][0]"
    crs84 = {"type": "name", "properties": {"name": "urn:ogc:def:crs:OGC:1.3:CRS84"}}
    lonlat = geojson_to_scene({"type": "FeatureCollection", "crs": crs84, "features": [feature(square(1, 1, 0.001))]})
    assert lonlat.width == pytest.approx(2 + R_EARTH * math.radians(0.002) * math.cos(math.radians(1)), rel=1e-6)
    with pytest.raises(SceneError, match="unknown value 'wgs85'"):
        geojson_to_scene({"type": "FeatureCollection", "coordinates": "wgs85", "features": feats})


def test_geojson_round_trip_exact():
    doc = {
        "schema": "camtrack.scene/1",
        "name": "hall",
        "bounds": [-1.5, 0.0, 40.25, 30.0],
        "description": "glass and banners",
        "obstacles": [
            {"id": "press-1", "polygon": [[10, 10], [30, 10], [30, 20], [10, 20]],
             "holes": [[[12, 12], [12, 14], [14, 14], [14, 12]]], "blocks": "both", "height": 3.0, "kind": "machine"},
            {"id": "pane", "polygon": [[0.1, 0.1], [0.30000000000000004, 0.1], [0.2, 1 / 3]], "blocks": "motion"},
            {"id": "banner", "polygon": [[5, 25], [9, 25], [9, 25.5], [5, 25.5]], "blocks": "view", "kind": "banner"},
        ],
        "tour": {"waypoints": [[1, 1], [35, 25]], "heading_deg": 90.0},
    }
    scene = Scene.from_dict(doc)
    gj = scene_to_geojson(scene)
    assert gj["coordinates"] == "planar" and gj["type"] == "FeatureCollection"
    assert gj["features"][0]["geometry"]["coordinates"][0][0] == gj["features"][0]["geometry"]["coordinates"][0][-1]
    back = geojson_to_scene(json.loads(json.dumps(gj)))
    assert back.to_dict() == scene.to_dict()
    assert back.sha256 == scene.sha256
    assert parse_scene_bytes("hall.geojson", json.dumps(gj).encode()).sha256 == scene.sha256


def test_geojson_bad_inputs():
    nan = {"type": "FeatureCollection", "coordinates": "planar",
           "features": [feature(square(0, 0, 1)), feature([[0, 0], [1, 0], [float("nan"), 1], [0, 0]], id="w")]}
    with pytest.raises(SceneError, match="non-finite") as e:
        geojson_to_scene(nan)
    assert e.value.where == "features[1] (id 'w').geometry.coordinates[0][2][0]"
    # NaN as it arrives in JSON text (Python's json accepts the token)
    text = json.dumps(nan).encode()
    assert b"NaN" in text
    with pytest.raises(SceneError, match=r"x\.geojson: features\[1\].*non-finite"):
        parse_scene_bytes("x.geojson", text)
    with pytest.raises(SceneError, match="unknown value 'glass'") as e:
        geojson_to_scene({"type": "FeatureCollection", "features": [feature(square(0, 0, 0.1), blocks="glass", id=7)]})
    assert e.value.where == "features[0] (id '7').properties.blocks"
    bowtie = [[0, 0], [1, 1], [1, 0], [0, 1], [0, 0]]
    with pytest.raises(SceneError, match="invalid polygon: Self-intersection"):
        geojson_to_scene({"type": "FeatureCollection", "coordinates": "planar", "features": [feature(bowtie, blocks="both")]})
    with pytest.raises(SceneError, match="FeatureCollection"):
        geojson_to_scene({"type": "Topology"})
    with pytest.raises(SceneError, match="no Polygon"):
        geojson_to_scene({"type": "FeatureCollection", "features": [
            {"type": "Feature", "properties": {}, "geometry": {"type": "LineString", "coordinates": [[0, 0], [1, 1]]}}]})


# ---------------------------------------------------------------------- loaders
def test_load_scene_dispatch_and_bytes():
    for rel, expect in [
        ("ros_maps/lse_arena/lse_arena.yaml", "lse_arena"),
        ("movingai/maps/arena.map", "arena"),
        ("houseexpo/house_expo_room_0000.json", "0004d52d1aeeb8ae6de39d6bd993e992"),
        ("wrld_westport_house/westport-house-floor-gf.geojson", "westport-house-floor-gf"),
    ]:
        s = load_scene(DATA / rel)
        assert s.name == expect
        s.validate()
    # ROS upload: the YAML names its image, found by basename among the extra files
    y = (DATA / "ros_maps/turtlebot3/map.yaml").read_bytes()
    img = (DATA / "ros_maps/turtlebot3/map.pgm").read_bytes()
    up = parse_scene_bytes("map.yaml", y, extra_files={"uploads/map.pgm": img})
    assert up.to_dict() == load_ros_map(DATA / "ros_maps/turtlebot3/map.yaml").to_dict()
    with pytest.raises(SceneError, match="image 'map.pgm' not among the uploaded files") as e:
        parse_scene_bytes("map.yaml", y, extra_files={"other.pgm": img})
    assert e.value.where.startswith("map.yaml")
    # a camtrack scene, GeoJSON and HouseExpo all come as .json
    scene = Scene.from_dict({"bounds": [0, 0, 10, 10], "obstacles": [{"id": "a", "polygon": [[1, 1], [2, 1], [2, 2]]}]})
    assert parse_scene_bytes("s.json", json.dumps(scene.to_dict()).encode()).sha256 == scene.sha256
    assert parse_scene_bytes("s.json", json.dumps(scene_to_geojson(scene)).encode()).sha256 == scene.sha256
    he = (DATA / "houseexpo/house_expo_room_0000.json").read_bytes()
    assert parse_scene_bytes("plan.json", he).name == "0004d52d1aeeb8ae6de39d6bd993e992"
    # sniffed without a telling extension
    assert parse_scene_bytes("grid.txt", (DATA / "movingai/maps/arena.map").read_bytes()).bounds == (0, 0, 49, 49)


def test_loader_errors_name_the_file():
    with pytest.raises(SceneError, match="not UTF-8 text") as e:
        parse_scene_bytes("plan.json", b'{"verts": "\xff\xfe"}')
    assert e.value.where == "plan.json"
    with pytest.raises(SceneError, match="invalid JSON at line 1") as e:
        parse_scene_bytes("plan.json", b'{"verts": [')
    assert e.value.where == "plan.json"
    with pytest.raises(SceneError, match="unknown JSON scene format") as e:
        parse_scene_bytes("plan.json", b'{"rooms": []}')
    assert e.value.where == "plan.json"
    with pytest.raises(SceneError, match="unknown scene format") as e:
        parse_scene_bytes("notes.txt", b"hello")
    assert e.value.where == "notes.txt"
    with pytest.raises(SceneError, match="upload the ROS map YAML"):
        parse_scene_bytes("map.pgm", b"P5\n1 1\n255\n\x00")
    with pytest.raises(SceneError, match="nested too deeply"):
        parse_scene_bytes("deep.json", b"[" * 100000 + b"]" * 100000)
    with pytest.raises(SceneError, match=r"bad\.json: obstacles\[0\] \(id 'a'\)\.polygon") as e:
        parse_scene_bytes("bad.json", b'{"bounds": [0, 0, 1, 1], "obstacles": [{"id": "a", "polygon": [[0, 0], [1, 1]]}]}')
    with pytest.raises(SceneError, match=r"wrong\.map header: height and width must be integers"):
        parse_scene_bytes("wrong.map", b"type octile\nheight x\nwidth 3\nmap\n...\n")
    with pytest.raises(SceneError, match="cannot read"):
        load_scene(DATA / "does-not-exist.json")
