"""Hypothesis over every importer: bad files are refused with a :class:`SceneError` naming
the problem, nothing else escapes, and nothing runs long.

Inputs: truncated and bit-flipped sample files of every format (IMDF zips, USC scenes and
GeoJSON with a ``crs`` included), wrong headers, huge declared dimensions, NaN / inf,
self-intersecting and zero-area polygons, polygons of 10^6 vertices, text that is not
UTF-8, random bytes under every extension, any ``crs`` name, broken IMDF features, WKT
and ``.scen`` lines.
``CAMTRACK_FUZZ_EXAMPLES`` scales the budget (``make fuzz``).
"""

from __future__ import annotations

import json
import math
import os
import time
from pathlib import Path

import pytest
from hypothesis import HealthCheck, example, given, settings
from hypothesis import strategies as st

from camtrack.scene import Scene, SceneError, geojson_to_scene, houseexpo_to_scene, parse_scene_bytes
from camtrack.scene.imdf import imdf_to_scene, read_imdf_archive
from camtrack.scene.movingai import movingai_to_scene
from camtrack.scene.ros import read_pgm, ros_map_to_scene
from camtrack.scene.usc import usc_to_scene

DATA = Path(__file__).resolve().parent / "data"
N = max(10, int(os.environ.get("CAMTRACK_FUZZ_EXAMPLES", "25")) * 2)
BOUND_S = 5.0  # generous per-input bound
FUZZ = settings(max_examples=N, deadline=None, derandomize=os.environ.get("CAMTRACK_FUZZ_RANDOM", "") == "",
                database=None, suppress_health_check=list(HealthCheck))

ROS_YAML = (DATA / "ros_maps/turtlebot3/map.yaml").read_text()
ROS_PGM = (DATA / "ros_maps/turtlebot3/map.pgm").read_bytes()
SAMPLES: dict[str, bytes] = {
    "arena.map": (DATA / "movingai/maps/arena.map").read_bytes(),
    "house.json": (DATA / "houseexpo/house_expo_room_0000.json").read_bytes(),
    "westport.geojson": (DATA / "wrld_westport_house/westport-house-floor-gf.geojson").read_bytes(),
    "map.yaml": ROS_YAML.encode(),
    "factory.json": (Path(__file__).resolve().parent.parent / "scenes/factory.json").read_bytes(),
    "library.zip": (DATA / "imdf/riverside-library.zip").read_bytes(),
    "usc.json": (DATA / "usc_coverage_benchmark/scenes/dynamic5.json").read_bytes(),
    "mercator.geojson": json.dumps({
        "type": "FeatureCollection", "crs": {"type": "name", "properties": {"name": "EPSG:3857"}},
        "features": [{"type": "Feature", "properties": {"type": "floor"}, "geometry": {"type": "Polygon", "coordinates": [
            [[1113194.9, 7558415.7], [1113214.9, 7558415.7], [1113214.9, 7558431.7], [1113194.9, 7558415.7]]]}}]}
    ).encode(),
}
EXTS = [".json", ".geojson", ".yaml", ".yml", ".map", ".pgm", ".png", "", ".txt", ".zip"]
TRIED = {"n": 0}


def check(fn, *args, **kwargs) -> Scene | SceneError:
    """Run an importer: it must return a Scene or raise SceneError with a message, in time."""
    TRIED["n"] += 1
    t0 = time.monotonic()
    try:
        out = fn(*args, **kwargs)
    except SceneError as e:
        out = e
        assert e.message and len(e.message) > 5, f"SceneError without a message: {e!r}"
    elapsed = time.monotonic() - t0
    assert elapsed < BOUND_S, f"{fn.__name__} took {elapsed:.1f} s"
    if isinstance(out, Scene):
        out.validate()
    return out


def upload(name: str, data: bytes, extra: dict[str, bytes] | None = None) -> Scene | SceneError:
    return check(parse_scene_bytes, name, data, extra_files=extra)


def refused(out, *words: str) -> SceneError:
    assert isinstance(out, SceneError), f"accepted: {out!r}"
    text = str(out).lower()
    assert any(w.lower() in text for w in words), f"message does not name the problem ({words}): {out}"
    return out


# ---------------------------------------------------------------------- truncation / corruption
@FUZZ
@given(name=st.sampled_from(sorted(SAMPLES)), frac=st.floats(0, 1, exclude_max=True))
def test_truncated_files(name, frac):
    data = SAMPLES[name]
    extra = {"map.pgm": ROS_PGM} if name == "map.yaml" else None
    upload(name, data[: int(len(data) * frac)], extra)


@FUZZ
@given(frac=st.floats(0, 1, exclude_max=True))
def test_truncated_ros_image(frac):
    refused(upload("map.yaml", SAMPLES["map.yaml"], {"map.pgm": ROS_PGM[: int(len(ROS_PGM) * frac)]}),
            "pgm", "truncated", "header", "image")


@FUZZ
@given(name=st.sampled_from(sorted(SAMPLES)), data=st.data())
def test_bit_flipped_files(name, data):
    raw = bytearray(SAMPLES[name])
    for _ in range(data.draw(st.integers(1, 8))):
        i = data.draw(st.integers(0, len(raw) - 1))
        raw[i] = data.draw(st.integers(0, 255))
    extra = {"map.pgm": ROS_PGM} if name == "map.yaml" else None
    upload(name, bytes(raw), extra)


@FUZZ
@given(ext=st.sampled_from(EXTS), data=st.binary(max_size=2000))
def test_random_bytes_under_every_extension(ext, data):
    upload(f"f{ext}", data, {"map.pgm": data})


@FUZZ
@given(ext=st.sampled_from([".json", ".geojson", ".yaml", ".map", ""]),
       prefix=st.binary(max_size=50), bad=st.sampled_from([b"\xff", b"\xc3\x28", b"\xed\xa0\x80", b"\x80abc"]))
def test_non_utf8_text(ext, prefix, bad):
    refused(upload(f"scene{ext}", prefix.decode("utf-8", "ignore").encode() + bad + b"{}"), "utf-8")


# ---------------------------------------------------------------------- headers and dimensions
@FUZZ
@given(magic=st.sampled_from([b"P5", b"P2"]), w=st.integers(-5, 10**12), h=st.integers(-5, 10**12),
       maxval=st.integers(-1, 70000), body=st.binary(max_size=64))
@example(magic=b"P5", w=100000, h=100000, maxval=255, body=b"\x00" * 16)
@example(magic=b"P2", w=100000, h=100000, maxval=255, body=b"0 0 0")
def test_pgm_headers_and_huge_dimensions(magic, w, h, maxval, body):
    pgm = magic + f"\n{w} {h}\n{maxval}\n".encode() + body
    out = check(read_pgm, pgm)
    if w * h > 64 * 1024 * 1024 and w > 0 and h > 0:
        refused(out, "exceeds the limit")
    out = check(ros_map_to_scene, ROS_YAML, pgm, name="m")
    assert isinstance(out, (Scene, SceneError))


@pytest.mark.parametrize("header", [b"P6\n2 2\n255\n", b"P5 2", b"P5\n# only a comment", b"P5\nx y\n255\n",
                                    b"GIF89a\x00\x00", b"\x89PNG\r\n\x1a\n\x00\x00\x00\rIHDR", b""])
def test_wrong_image_headers(header):
    refused(upload("map.yaml", SAMPLES["map.yaml"], {"map.pgm": header + b"\x00" * 8}),
            "pgm", "image", "header", "truncated")


@FUZZ
@given(h=st.integers(-3, 10**10), w=st.integers(-3, 10**10), rows=st.integers(0, 4),
       typ=st.sampled_from(["octile", "x"]))
@example(h=10**9, w=10**9, rows=2, typ="octile")
@example(h=10**9, w=1, rows=2, typ="octile")
def test_movingai_headers_and_huge_dimensions(h, w, rows, typ):
    text = f"type {typ}\nheight {h}\nwidth {w}\nmap\n" + ("." * 8 + "\n") * rows
    out = check(movingai_to_scene, text, name="m")
    if h * w > 16_000_000:
        refused(out, "out of range")


@pytest.mark.parametrize("text", ["", "map\n", "type octile\nheight 2\nmap\n..\n..\n", "type octile\nheight two\nwidth 2\nmap\n",
                                  "type octile\nheight 2\nwidth 2\n..\n..\n", "height 2 3\nwidth 2\nmap\n",
                                  "type octile\nheight 2\nwidth 2\nmap\n.\n..\n", "type octile\nheight 2\nwidth 2\nmap\n.?\n..\n"])
def test_movingai_malformed(text):
    refused(check(movingai_to_scene, text, name="m"), "map", "header", "row", "truncated", "integer", "character")


# ---------------------------------------------------------------------- numbers and polygons
NUM = st.one_of(st.floats(allow_nan=True, allow_infinity=True), st.integers(-10**6, 10**6))
POINT = st.lists(NUM, min_size=0, max_size=3)


@FUZZ
@given(bounds=st.lists(NUM, min_size=0, max_size=5), polygon=st.lists(POINT, max_size=12),
       holes=st.lists(st.lists(POINT, max_size=6), max_size=2))
def test_camtrack_documents_with_any_numbers(bounds, polygon, holes):
    doc = {"schema": "camtrack.scene/1", "bounds": bounds, "obstacles": [{"polygon": polygon, "holes": holes}]}
    check(Scene.from_dict, doc)
    # the same through the JSON upload path (Python's json writes NaN / Infinity literals)
    check(parse_scene_bytes, "s.json", json.dumps(doc).encode())


@pytest.mark.parametrize("bad", [math.nan, math.inf, -math.inf])
@pytest.mark.parametrize("where", ["bounds", "polygon", "hole", "tour"])
def test_nan_and_inf_are_named(bad, where):
    doc = {"bounds": [0, 0, 10, 10], "obstacles": [{"polygon": [[1, 1], [2, 1], [2, 2]],
                                                    "holes": []}], "tour": {"waypoints": [[5, 5], [8, 8]]}}
    if where == "bounds":
        doc["bounds"][2] = bad
    elif where == "polygon":
        doc["obstacles"][0]["polygon"][1][0] = bad
    elif where == "hole":
        doc["obstacles"][0]["polygon"] = [[1, 1], [6, 1], [6, 6], [1, 6]]
        doc["obstacles"][0]["holes"] = [[[2, 2], [3, bad], [3, 3]]]
    else:
        doc["tour"]["waypoints"][1][1] = bad
    for out in (check(Scene.from_dict, doc), upload("s.json", json.dumps(doc).encode())):
        refused(out, "non-finite", "finite")
    gj = {"type": "FeatureCollection", "coordinates": "planar", "features": [
        {"type": "Feature", "properties": {"blocks": "both"},
         "geometry": {"type": "Polygon", "coordinates": [[[0, 0], [4, 0], [4, bad], [0, 0]]]}}]}
    refused(check(geojson_to_scene, gj), "non-finite", "finite")
    refused(check(houseexpo_to_scene, {"verts": [[0, 0], [4, 0], [bad, 4]]}), "non-finite", "finite")


def _star(n: int, r: float = 40.0) -> list[list[float]]:
    """A self-intersecting star polygon {n/2} (n odd): every edge crosses others."""
    k = n // 2
    return [[50 + r * math.cos(2 * math.pi * i * k / n), 50 + r * math.sin(2 * math.pi * i * k / n)] for i in range(n)]


SELF_INTERSECTING = [
    [[0, 0], [10, 10], [10, 0], [0, 10]],  # bow-tie
    [[0, 0], [10, 0], [10, 10], [5, -5], [0, 10]],
    _star(5),
    _star(20_001),
]
ZERO_AREA = [[[0, 0], [5, 5], [10, 10]], [[1, 1], [1, 1], [1, 1], [2, 2]], [[0, 0], [10, 0], [0, 0]],
             [[0, 0], [10, 0], [5, 0], [20, 0]]]


@pytest.mark.parametrize("ring", SELF_INTERSECTING + ZERO_AREA, ids=lambda r: f"{len(r)}pts")
def test_self_intersecting_and_zero_area_polygons(ring):
    doc = {"bounds": [-100, -100, 200, 200], "obstacles": [{"id": "p", "polygon": ring}]}
    refused(check(Scene.from_dict, doc), "self-intersect", "zero area", "distinct", "invalid polygon", "collinear")
    gj = {"type": "FeatureCollection", "coordinates": "planar", "bbox": [-100, -100, 200, 200], "features": [
        {"type": "Feature", "properties": {"blocks": "both", "id": "p"},
         "geometry": {"type": "Polygon", "coordinates": [ring + [ring[0]]]}}]}
    refused(check(geojson_to_scene, gj), "self-intersect", "zero area", "distinct", "invalid polygon", "collinear",
            "ring")


@FUZZ
@given(ring=st.lists(st.tuples(st.integers(0, 6), st.integers(0, 6)), min_size=3, max_size=10))
def test_random_integer_rings(ring):
    ring = [list(p) for p in ring]
    for out in (check(Scene.from_dict, {"bounds": [0, 0, 6, 6], "obstacles": [{"polygon": ring}]}),
                check(houseexpo_to_scene, {"verts": ring}),
                check(geojson_to_scene, {"type": "FeatureCollection", "coordinates": "planar", "bbox": [0, 0, 6, 6],
                                         "features": [{"type": "Feature", "properties": {"type": "wall"},
                                                       "geometry": {"type": "Polygon", "coordinates": [ring]}}]})):
        assert isinstance(out, (Scene, SceneError))


MILLION = [[float(i % 1000), float(i // 1000)] for i in range(1_000_000)]


@pytest.mark.parametrize("fmt", ["camtrack", "geojson", "houseexpo", "upload"])
def test_a_million_vertices_is_refused_quickly_by_the_limit(fmt):
    t0 = time.monotonic()
    if fmt == "camtrack":
        out = check(Scene.from_dict, {"bounds": [0, 0, 1000, 1000], "obstacles": [{"polygon": MILLION}]})
    elif fmt == "geojson":
        out = check(geojson_to_scene, {"type": "FeatureCollection", "coordinates": "planar", "features": [
            {"type": "Feature", "properties": {}, "geometry": {"type": "Polygon", "coordinates": [MILLION]}}]})
    elif fmt == "houseexpo":
        out = check(houseexpo_to_scene, {"verts": MILLION})
    else:
        out = upload("big.json", json.dumps({"bounds": [0, 0, 1000, 1000], "obstacles": [{"polygon": MILLION}]}).encode())
    refused(out, "limit")
    # the refusal is the point; the bound only catches a hang or a quadratic pass, generous for a
    # loaded 2-core machine (0.6 s and 2.5 s there for geojson and the upload, whose ~20 MB of
    # JSON is written and parsed; a 2 s bound failed there while another suite ran)
    assert time.monotonic() - t0 < 8.0 + (6.0 if fmt == "upload" else 0.0)


def test_many_obstacles_are_refused_by_the_limit():
    obs = [{"polygon": [[0, 0], [1, 0], [1, 1]]} for _ in range(60_000)]
    refused(check(Scene.from_dict, {"bounds": [0, 0, 10, 10], "obstacles": obs}), "obstacles exceed")


def test_noisy_raster_is_refused_before_the_union():
    """A 4000 x 4000 checkerboard is 8 million one-cell boxes: refused by the vertex limit."""
    row = "@." * 2000
    text = "type octile\nheight 4000\nwidth 4000\nmap\n" + "\n".join(row if r % 2 else row[1:] + "@"
                                                                      for r in range(4000)) + "\n"
    refused(check(movingai_to_scene, text, name="noise"), "too detailed", "limit")


@FUZZ
@given(yaml_text=st.one_of(
    st.text(max_size=200),
    st.fixed_dictionaries({"image": st.one_of(st.just("map.pgm"), st.text(max_size=10), st.integers()),
                           "resolution": NUM, "origin": st.lists(NUM, max_size=4),
                           "negate": st.one_of(st.integers(-1, 2), st.text(max_size=3)),
                           "occupied_thresh": NUM, "free_thresh": NUM,
                           "mode": st.sampled_from(["trinary", "scale", "raw", "x"])}).map(json.dumps)))
def test_ros_yaml_fields(yaml_text):
    upload("m.yaml", yaml_text.encode(), {"map.pgm": ROS_PGM})


def test_yaml_is_parsed_safely():
    """A YAML tag that would build a Python object is refused, not executed."""
    evil = "image: !!python/object/apply:os.system ['echo pwned > /tmp/camtrack-pwned']\nresolution: 1\norigin: [0, 0, 0]\n"
    refused(upload("m.yaml", evil.encode(), {"map.pgm": ROS_PGM}), "yaml")
    assert not Path("/tmp/camtrack-pwned").exists()


# ---------------------------------------------------------------------- new formats
CRS_NAMES = st.one_of(st.text(max_size=30), st.sampled_from(
    ["EPSG:3857", "EPSG:27700", "EPSG:4258", "EPSG:2263", "EPSG:5703", "EPSG:0", "EPSG:", "urn:ogc:def:crs:EPSG::",
     "+proj=merc", "+proj=longlat +ellps=clrk66", "IAU_2015:30100", "ESRI:102100", "EPSG:4326", "CRS84"]))


@FUZZ
@given(name=CRS_NAMES, x=st.floats(-1e7, 1e7), y=st.floats(-1e7, 1e7))
@example(name="EPSG:3857", x=1e7, y=1e7)
def test_any_crs_is_read_or_refused_at_crs(name, x, y):
    ring = [[x, y], [x + 10, y], [x + 10, y + 8], [x, y]]
    doc = {"type": "FeatureCollection", "crs": {"type": "name", "properties": {"name": name}},
           "features": [{"type": "Feature", "properties": {"type": "floor"},
                         "geometry": {"type": "Polygon", "coordinates": [ring]}}]}
    out = check(geojson_to_scene, doc)
    if isinstance(out, SceneError):
        assert out.where in ("crs", "bbox") or out.where.startswith("features[0]"), out


IMDF_FILES = read_imdf_archive(DATA / "imdf/riverside-library.zip")
BAD_VALUES = [None, 7, "x", [], {}, [[1, 2]], float("nan"), [[[0, 0], [1, 0]]], {"type": "Point"}, True, -1.5]


@FUZZ
@given(name=st.sampled_from(["level.geojson", "unit.geojson", "opening.geojson", "fixture.geojson",
                             "kiosk.geojson"]), data=st.data())
def test_broken_imdf_features(name, data):
    files = json.loads(json.dumps(IMDF_FILES))
    feats = files[name]["features"]
    f = feats[data.draw(st.integers(0, len(feats) - 1))]
    where = data.draw(st.sampled_from(["geometry", "coordinates", "properties", "ordinal", "level_id", "height",
                                       "category", "whole"]))
    value = data.draw(st.sampled_from(BAD_VALUES))
    if where == "geometry":
        f["geometry"] = value
    elif where == "coordinates" and isinstance(f.get("geometry"), dict):
        f["geometry"]["coordinates"] = value
    elif where == "properties":
        f["properties"] = value
    elif where == "whole":
        feats[feats.index(f)] = value
    else:
        f["properties"][where] = value
    out = check(imdf_to_scene, files, level=data.draw(st.sampled_from([None, 0, 1, "1", "x"])))
    if isinstance(out, SceneError):
        assert out.where, out


@FUZZ
@given(member=st.sampled_from(["boundary", "obstacles", "targets", "cameras", "cameraFoV"]),
       value=st.one_of(st.text(max_size=40), st.sampled_from(BAD_VALUES),
                       st.lists(st.fixed_dictionaries({"shape": st.text(max_size=30), "path": st.text(max_size=30)}),
                                max_size=2),
                       st.sampled_from(["POLYGON((0 0, 1 0))", "POLYGON((0 0))", "POLYGON((nan 0, 1 1, 2 0))",
                                        "POLYGON((0 0, 1e400 0, 1 1))", "POINT(1)", "POLYGON(((0 0, 1 0, 1 1)))"])))
def test_usc_members_with_anything(member, value):
    doc = json.loads(SAMPLES["usc.json"])
    doc[member] = value
    check(usc_to_scene, doc)
    upload("scene.json", json.dumps(doc).encode())


@FUZZ
@given(lines=st.lists(st.one_of(st.text(max_size=40), st.lists(st.one_of(st.integers(-5, 60), st.text(max_size=4)),
                                                                min_size=0, max_size=10).map(
    lambda v: "\t".join(map(str, v)))), max_size=6), header=st.sampled_from(["version 1", "version 1.0", "", "v"]))
def test_scen_lines(lines, header):
    text = (DATA / "movingai/maps/room-32-32-4.map").read_text()
    out = check(movingai_to_scene, text, name="r", scen="\n".join([header, *lines]) + "\n")
    if isinstance(out, SceneError):
        assert out.where.startswith("r scen"), out


def test_imdf_zip_bombs_and_non_zips_are_refused():
    import io
    import zipfile

    buf = io.BytesIO()
    with zipfile.ZipFile(buf, "w", zipfile.ZIP_DEFLATED) as zf:
        zf.writestr("level.geojson", b" " * (300 * 1024 * 1024))  # 300 MiB of spaces, ~300 kB zipped
    t0 = time.monotonic()
    refused(upload("bomb.zip", buf.getvalue()), "unpack to", "limit")
    assert time.monotonic() - t0 < BOUND_S
    refused(upload("venue.zip", b"PK\x03\x04 not really"), "zip")
    refused(upload("venue.zip", b"hello"), "zip")
    empty = io.BytesIO()
    with zipfile.ZipFile(empty, "w") as zf:
        zf.writestr("readme.txt", "no IMDF here")
    refused(upload("venue.zip", empty.getvalue()), "level.geojson")


def test_inputs_tried_report():
    """Not a check of its own: prints how many importer inputs this module ran (with -s)."""
    print(f"\nimporter fuzzing: {TRIED['n']} inputs tried")
    assert TRIED["n"] > 0
