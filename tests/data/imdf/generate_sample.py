"""Write the IMDF sample archive of the tests (a fictional venue, written for camtrack).

    .venv/bin/python tests/data/imdf/generate_sample.py

"Riverside Library" is made up, drawn to look like an IMDF 1.0.0 delivery of a small
public library: two levels (ground, ordinal 0, and first floor, ordinal 1), units of the
usual categories (lobby, walkway, rooms, restrooms, a staff-only area, stairs, an
elevator, a column), openings (LineStrings on the unit boundaries) with door objects,
fixtures (shelves, a desk, display cases, a planter, with a non-standard ``height``), a
kiosk, amenities and an address. Coordinates are WGS 84 longitude / latitude, laid out in
metres about (-1.2578, 51.7520) and converted with an equirectangular projection.
The output is deterministic (fixed ids and zip timestamps). Licence: CC0-1.0.
"""

from __future__ import annotations

import json
import math
import uuid
import zipfile
from pathlib import Path

HERE = Path(__file__).resolve().parent
OUT = HERE / "riverside-library"
LON0, LAT0 = -1.2578, 51.7520
R = 6371008.8
NS = uuid.UUID("6f1c1d0e-3b1a-4c53-9a51-6b7e2f0c9a10")


def ll(x: float, y: float) -> list[float]:
    """Local metres east / north of (LON0, LAT0) to [lon, lat], rounded to 1e-8 degrees."""
    lon = LON0 + math.degrees(x / (R * math.cos(math.radians(LAT0))))
    lat = LAT0 + math.degrees(y / R)
    return [round(lon, 8), round(lat, 8)]


def fid(*parts: str) -> str:
    return str(uuid.uuid5(NS, "/".join(parts)))


def poly(*pts: tuple[float, float]) -> dict:
    ring = [ll(x, y) for x, y in pts] + [ll(*pts[0])]
    return {"type": "Polygon", "coordinates": [ring]}


def rect(x0: float, y0: float, x1: float, y1: float) -> dict:
    return poly((x0, y0), (x1, y0), (x1, y1), (x0, y1))


def feature(ftype: str, key: str, geometry: dict | None, **props) -> dict:
    return {"id": fid(ftype, key), "type": "Feature", "feature_type": ftype, "geometry": geometry, "properties": props}


def collection(features: list[dict]) -> dict:
    return {"type": "FeatureCollection", "features": features}


def name(text: str) -> dict:
    return {"en": text}


LEVELS = {0: ("G", "Ground Floor"), 1: ("1", "First Floor")}
# (key, category, polygon, name) in metres; the building is 40 x 24 m
UNITS = {
    0: [
        ("lobby", "lobby", rect(0, 0, 10, 10), "Entrance Hall"),
        ("corridor", "walkway", rect(0, 10, 40, 14), None),
        ("reading", "room", rect(10, 0, 28, 10), "Reading Room"),
        ("children", "room", rect(28, 0, 40, 10), "Children's Library"),
        ("study-a", "room", rect(0, 14, 8, 24), "Study Room A"),
        ("study-b", "room", rect(8, 14, 16, 24), "Study Room B"),
        ("wc-f", "restroom.female", rect(16, 14, 20, 20), "Women"),
        ("wc-m", "restroom.male", rect(20, 14, 24, 20), "Men"),
        ("staff", "nonpublic", rect(16, 20, 24, 24), "Staff Office"),
        ("stairs", "stairs", rect(24, 14, 28, 24), None),
        ("lift", "elevator", rect(28, 14, 31, 17), None),
        ("exhibition", "room", poly((28, 17), (31, 17), (31, 14), (40, 14), (40, 24), (28, 24)), "Exhibition Hall"),
        ("column-1", "column", rect(4.7, 4.7, 5.3, 5.3), None),
    ],
    1: [
        ("landing", "walkway", rect(0, 10, 40, 14), None),
        ("archive", "storage", rect(0, 0, 20, 10), "Archive"),
        ("lecture", "room", rect(20, 0, 40, 10), "Lecture Room"),
        ("computers", "room", rect(0, 14, 24, 24), "Computer Room"),
        ("stairs", "stairs", rect(24, 14, 28, 24), None),
        ("lift", "elevator", rect(28, 14, 31, 17), None),
        ("void", "opentobelow", poly((28, 17), (31, 17), (31, 14), (40, 14), (40, 24), (28, 24)), None),
    ],
}
# (key, level, (x0, y0), (x1, y1), category, door type)
OPENINGS = [
    ("main-entrance", 0, (4, 0), (6, 0), "pedestrian", "movablepartition"),
    ("lobby-reading", 0, (10, 4), (10, 6), "pedestrian", "open"),
    ("reading-corridor", 0, (18, 10), (19.6, 10), "pedestrian", "hinged"),
    ("children-corridor", 0, (33, 10), (34.6, 10), "pedestrian", "hinged"),
    ("study-a", 0, (3, 14), (4, 14), "pedestrian", "hinged"),
    ("study-b", 0, (11, 14), (12, 14), "pedestrian", "hinged"),
    ("wc-f", 0, (17.5, 14), (18.5, 14), "pedestrian", "hinged"),
    ("wc-m", 0, (21.5, 14), (22.5, 14), "pedestrian", "hinged"),
    ("staff", 0, (24, 21), (24, 22), "service", "hinged"),
    ("stairs", 0, (25, 14), (27, 14), "pedestrian", "open"),
    ("lift", 0, (29, 14), (30.5, 14), "pedestrian", "sliding"),
    ("exhibition", 0, (34, 14), (36, 14), "pedestrian", "open"),
    ("lecture", 1, (30, 10), (31.6, 10), "pedestrian", "hinged"),
    ("computers", 1, (10, 14), (11.6, 14), "pedestrian", "hinged"),
    ("stairs", 1, (25, 14), (27, 14), "pedestrian", "open"),
    ("lift", 1, (29, 14), (30.5, 14), "pedestrian", "sliding"),
]
# (key, level, polygon, category, name, height m)
FIXTURES = [
    *((f"shelf-{k}", 0, rect(12, y, 26, y + 0.6), "furniture", "Bookshelf", 2.2) for k, y in enumerate((2.0, 4.5, 7.0))),
    ("desk", 0, rect(6.5, 7.5, 9.5, 8.5), "furniture", "Circulation Desk", 1.1),
    ("planter", 0, rect(0.5, 8.5, 1.5, 9.5), "vegetation", "Planter", 0.9),
    ("case-1", 0, rect(32, 19, 34, 20), "furniture", "Display Case", 1.2),
    ("case-2", 0, rect(36, 19, 38, 20), "furniture", "Display Case", 1.2),
    ("picture-books", 0, rect(30, 2, 38, 2.6), "furniture", "Picture Books", 1.0),
    ("podium", 1, rect(33, 7.5, 37, 9.5), "stage", "Podium", 0.3),
]


def build() -> dict[str, dict]:
    building_id, address_id = fid("building", "b"), fid("address", "a")
    outline = rect(0, 0, 40, 24)
    files: dict[str, dict] = {
        "address.geojson": collection([{"id": address_id, "type": "Feature", "feature_type": "address",
                                        "geometry": None, "properties": {
                                            "address": "1 River Walk", "unit": None, "locality": "Oxford",
                                            "province": "GB-OXF", "country": "GB", "postal_code": "OX1 0AA",
                                            "postal_code_ext": None, "postal_code_vanity": None}}]),
        "venue.geojson": collection([feature("venue", "v", rect(-5, -5, 45, 29), category="library",
                                             restriction=None, name=name("Riverside Library"), alt_name=None,
                                             hours="Mo-Sa 09:00-18:00", website=None, phone=None,
                                             display_point={"type": "Point", "coordinates": ll(20, 12)},
                                             address_id=address_id)]),
        "building.geojson": collection([feature("building", "b", None, name=name("Riverside Library"),
                                                alt_name=None, category="unspecified", restriction=None,
                                                display_point={"type": "Point", "coordinates": ll(20, 12)},
                                                address_id=address_id)]),
        "footprint.geojson": collection([feature("footprint", "f", outline, category="ground", name=None,
                                                 building_ids=[building_id])]),
    }
    files["level.geojson"] = collection([
        feature("level", str(o), outline, category="unspecified", restriction=None, outdoor=False, ordinal=o,
                name=name(long), short_name=name(short), display_point={"type": "Point", "coordinates": ll(20, 12)},
                address_id=address_id, building_ids=[building_id])
        for o, (short, long) in LEVELS.items()])
    files["unit.geojson"] = collection([
        feature("unit", f"{o}/{key}", geom, category=cat, restriction="employeesonly" if cat == "nonpublic" else None,
                accessibility=None, name=name(label) if label else None, alt_name=None,
                display_point=None, level_id=fid("level", str(o)))
        for o, units in UNITS.items() for key, cat, geom, label in units])
    files["opening.geojson"] = collection([
        feature("opening", f"{o}/{key}", {"type": "LineString", "coordinates": [ll(*a), ll(*b)]}, category=cat,
                accessibility=None, access_control=None, door={"type": door, "automatic": door == "sliding",
                                                               "material": "glass" if door == "sliding" else "wood"},
                name=None, alt_name=None, display_point=None, level_id=fid("level", str(o)))
        for key, o, a, b, cat, door in OPENINGS])
    files["fixture.geojson"] = collection([
        feature("fixture", f"{o}/{key}", geom, category=cat, name=name(label), alt_name=None, anchor_id=None,
                display_point=None, level_id=fid("level", str(o)), height=h)
        for key, o, geom, cat, label, h in FIXTURES])
    files["kiosk.geojson"] = collection([
        feature("kiosk", "self-checkout", rect(2, 6, 3.2, 7), name=name("Self Checkout"), alt_name=None,
                anchor_id=None, display_point=None, level_id=fid("level", "0"))])
    files["amenity.geojson"] = collection([
        feature("amenity", key, {"type": "Point", "coordinates": ll(x, y)}, category=cat, name=None, alt_name=None,
                hours=None, phone=None, website=None, unit_ids=[fid("unit", unit)], address_id=None,
                correlation_id=None, accessibility=None)
        for key, x, y, cat, unit in (("wc-f", 18, 17, "restroom.female", "0/wc-f"),
                                     ("wc-m", 22, 17, "restroom.male", "0/wc-m"),
                                     ("lift", 29.5, 15.5, "elevator", "0/lift"))])
    files["manifest.json"] = {"version": "1.0.0", "created": "2026-12-15T12:00:00Z",
                              "generated_by": "camtrack tests/data/imdf/generate_sample.py", "language": "en",
                              "extensions": None}
    return files


def main() -> None:
    files = build()
    OUT.mkdir(exist_ok=True)
    for fname, doc in sorted(files.items()):
        (OUT / fname).write_text(json.dumps(doc, indent=1) + "\n", encoding="utf-8")
    with zipfile.ZipFile(HERE / "riverside-library.zip", "w", zipfile.ZIP_DEFLATED) as zf:
        for fname in sorted(files):
            info = zipfile.ZipInfo(fname, date_time=(2026, 12, 15, 12, 0, 0))
            info.compress_type = zipfile.ZIP_DEFLATED
            zf.writestr(info, (OUT / fname).read_bytes())
    print("wrote", OUT, "and riverside-library.zip")


if __name__ == "__main__":
    main()
