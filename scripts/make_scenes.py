"""Write the bundled scenes in ``scenes/`` (deterministic; run from the project root).

    .venv/bin/python scripts/make_scenes.py

The two paper scenes reproduce the setting of Li & Yu's figures 3 and 4: a 128 x 128
workspace cluttered with obstacles, the guide moving sideways (a fixed heading across its
direction of travel), tours of 257 and 515 time steps at the default parameters
(dt = 0.5 s, guide speed 1 unit/s). Clutter is random (seeded) outside a corridor around
the guide's path, and a seed is kept only if all three of the paper's weighting cases plan
``ok`` and pass the exact validator.
"""

from __future__ import annotations

import json
import math
import sys
from pathlib import Path

import numpy as np
import shapely

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from camtrack import Scene, Weights  # noqa: E402
from camtrack.planner import plan_tour  # noqa: E402
from camtrack.validate import validate_plan  # noqa: E402

CASES = {"b": Weights(1000, 0, 100, 0), "c": Weights(1000, 100, 0, 0), "d": Weights(1000, 0, 0, 100)}


def _fit_length(wps: list[list[float]], length: float, step: float = 0.5) -> list[list[float]]:
    """Move waypoints along their legs so every leg is a whole number of guide steps and
    the polyline is exactly ``length`` long (so the tour has ``length / step + 1`` samples)."""
    p = np.asarray(wps, float)
    for i in range(1, len(p)):
        d = p[i] - p[i - 1]
        leg = math.hypot(*d)
        done = float(np.hypot(*np.diff(p[: i], axis=0).T).sum()) if i > 1 else 0.0
        want = length - done if i == len(p) - 1 else round(leg / step) * step
        p[i] = p[i - 1] + d / leg * want
    return p.tolist()


def _clutter(rng, path: shapely.LineString, n: int, corridor: float, bounds=(0, 0, 128, 128)):
    keep_out = path.buffer(corridor)
    obs = []
    tries = 0
    while len(obs) < n and tries < 20000:
        tries += 1
        x, y = rng.uniform(bounds[0] + 2, bounds[2] - 2), rng.uniform(bounds[1] + 2, bounds[3] - 2)
        kind = rng.integers(3)
        if kind == 0:
            w, h = rng.uniform(2, 7, 2)
            g = shapely.box(x - w / 2, y - h / 2, x + w / 2, y + h / 2)
        elif kind == 1:
            r = rng.uniform(1.5, 4)
            m = int(rng.integers(5, 9))
            a = np.sort(rng.uniform(0, 2 * math.pi, m))
            rr = r * rng.uniform(0.6, 1.0, m)
            g = shapely.Polygon(np.column_stack([x + rr * np.cos(a), y + rr * np.sin(a)]))
        else:
            ang = rng.uniform(0, math.pi)
            L, W = rng.uniform(5, 12), rng.uniform(0.8, 1.6)
            c, s = math.cos(ang), math.sin(ang)
            pts = [(-L / 2, -W / 2), (L / 2, -W / 2), (L / 2, W / 2), (-L / 2, W / 2)]
            g = shapely.Polygon([(x + c * u - s * v, y + s * u + c * v) for u, v in pts])
        if not g.is_valid or g.intersects(keep_out) or not shapely.box(*bounds).buffer(-1).contains(g):
            continue
        if any(g.distance(o) < 1.5 for o in obs):
            continue
        obs.append(g)
    return obs


def _poly(g: shapely.Polygon) -> list[list[float]]:
    return np.asarray(g.exterior.coords)[:-1].round(4).tolist()


def _check(doc: dict) -> bool:
    scene = Scene.from_dict(doc)
    for name, w in CASES.items():
        plan = plan_tour(scene, weights=w)
        rep = validate_plan(scene, plan)
        if plan.status != "ok" or not rep.ok:
            print(f"  case {name}: {plan.status} {plan.failure.message if plan.failure else rep.summary()[:200]}")
            return False
    return True


#: The paper's stated setting (section 5), so the paper scenes plan with it and not with the
#: scale-derived defaults (whose dt would follow from v_max): a fixed dt of 0.5 s.
PAPER_PARAMS = {"dt": 0.5, "guide_speed": 1.0, "v_max": 6.3, "l_min": 12.0, "l0": 20.0, "l_max": 60.0,
                "dphi_deg": 3.0, "fov_half_angle_deg": 15.0, "phi_range_deg": 220.0, "grid": [128, 128]}


def paper_scene(name: str, desc: str, wps: list[list[float]], length: float, n_obs: int, seed0: int) -> dict:
    wps = _fit_length(wps, length)
    path = shapely.LineString(wps)
    for seed in range(seed0, seed0 + 50):
        rng = np.random.default_rng(seed)
        obs = _clutter(rng, path, n_obs, corridor=9.0)
        doc = {
            "schema": "camtrack.scene/1", "name": name, "units": "unit", "description": desc,
            "bounds": [0, 0, 128, 128],
            "obstacles": [{"id": f"o{i + 1}", "polygon": _poly(g), "blocks": "both", "height": 2.5}
                          for i, g in enumerate(obs)],
            "tour": {"waypoints": wps, "heading_deg": 90.0, "params": dict(PAPER_PARAMS)},
        }
        print(f"{name}: seed {seed}, {len(obs)} obstacles")
        if _check(doc):
            return doc
    raise SystemExit(f"no feasible seed for {name}")


def _box(oid, x0, y0, x1, y1, blocks="both", height=3.0, kind=None):
    d = {"id": oid, "polygon": [[x0, y0], [x1, y0], [x1, y1], [x0, y1]], "blocks": blocks, "height": height}
    if kind:
        d["kind"] = kind
    return d


def factory_scene() -> dict:
    """A virtual factory hall, the paper's motivating application (section 1)."""
    obs = []
    # machine rows (presses, CNC cells): block motion and view
    for i, x in enumerate(range(14, 90, 16)):
        obs.append(_box(f"press-{i + 1}", x, 52, x + 8, 60, height=4.0, kind="machine"))
        obs.append(_box(f"cnc-{i + 1}", x + 2, 20, x + 8, 26, height=3.0, kind="machine"))
    # conveyor lines: low, block motion only (one sees over them)
    obs.append(_box("conveyor-north", 10, 44, 74, 45.5, blocks="motion", height=1.0, kind="conveyor"))
    obs.append(_box("conveyor-south", 40, 33, 104, 34.5, blocks="motion", height=1.0, kind="conveyor"))
    # glass-walled control room (motion only), door gap on its south side
    x0, y0, x1, y1, t = 86, 62, 112, 76, 0.3
    obs += [
        _box("control-glass-n", x0, y1 - t, x1, y1, blocks="motion", height=3.0, kind="glass"),
        _box("control-glass-w", x0, y0, x0 + t, y1 - t, blocks="motion", height=3.0, kind="glass"),
        _box("control-glass-e", x1 - t, y0, x1, y1 - t, blocks="motion", height=3.0, kind="glass"),
        _box("control-glass-s1", x0 + t, y0, 100, y0 + t, blocks="motion", height=3.0, kind="glass"),
        _box("control-glass-s2", 108, y0, x1 - t, y0 + t, blocks="motion", height=3.0, kind="glass"),
        _box("control-desk", 90, 70, 100, 72, blocks="motion", height=1.0, kind="desk"),
    ]
    # tall storage racks along the west wall
    for i, y in enumerate(range(8, 70, 14)):
        obs.append(_box(f"rack-{i + 1}", 2, y, 5, y + 9, height=6.0, kind="rack"))
    # support pillars
    for i, (x, y) in enumerate([(30, 48.5), (62, 48.5), (94, 29), (46, 76), (70, 8)]):
        obs.append(_box(f"pillar-{i + 1}", x - 0.6, y - 0.6, x + 0.6, y + 0.6, height=8.0, kind="pillar"))
    return {
        "schema": "camtrack.scene/1", "name": "Virtual factory", "units": "m",
        "description": "A factory hall: machine rows, conveyor lines one sees over, and a glass-walled control room "
                       "that blocks motion only.",
        "bounds": [0, 0, 120, 80],
        "obstacles": obs,
        "tour": {"waypoints": [[12, 38], [58, 39], [104, 39], [104, 56], [104, 69], [70, 68], [20, 68]]},
    }


def museum_scene() -> dict:
    """A museum: three rooms joined by wide doorways, pillars, and hanging banners that
    block only the view."""
    obs = []
    t = 0.6
    # interior walls with doorways (x = 44 and x = 86), and a north-south split in room 3
    obs += [
        _box("wall-a-south", 44, 0, 44 + t, 30, height=5.0, kind="wall"),
        _box("wall-a-north", 44, 44, 44 + t, 96, height=5.0, kind="wall"),
        _box("wall-b-south", 86, 0, 86 + t, 52, height=5.0, kind="wall"),
        _box("wall-b-north", 86, 66, 86 + t, 96, height=5.0, kind="wall"),
    ]
    # pillars in the great hall
    for i, (x, y) in enumerate([(20, 24), (20, 72), (64, 20), (64, 76)]):
        obs.append(_box(f"pillar-{i + 1}", x - 1, y - 1, x + 1, y + 1, height=5.0, kind="pillar"))
    # hanging banners: block the view only (one walks under them)
    obs += [
        _box("banner-1", 10, 86, 30, 86.4, blocks="view", height=4.5, kind="banner"),
        _box("banner-2", 56, 8, 72, 8.4, blocks="view", height=4.5, kind="banner"),
        _box("banner-3", 100, 88, 118, 88.4, blocks="view", height=4.5, kind="banner"),
    ]
    # glass display cases: block motion only
    obs += [
        _box("vitrine-1", 58, 44, 70, 50, blocks="motion", height=1.2, kind="vitrine"),
        _box("vitrine-2", 100, 20, 112, 26, blocks="motion", height=1.2, kind="vitrine"),
        _box("vitrine-3", 104, 70, 116, 76, blocks="motion", height=1.2, kind="vitrine"),
    ]
    # statues on plinths
    obs += [_box("statue-1", 24, 46, 28, 50, height=2.5, kind="statue"),
            _box("statue-2", 108, 46, 112, 50, height=2.5, kind="statue")]
    return {
        "schema": "camtrack.scene/1", "name": "Museum", "units": "m",
        "description": "Three galleries joined by doorways, with pillars, glass display cases, and hanging banners "
                       "that block only the view.",
        "bounds": [0, 0, 128, 96],
        "obstacles": obs,
        "tour": {"waypoints": [[8, 40], [34, 38], [56, 37], [76, 56], [96, 59], [120, 58], [112, 36]]},
    }


def westport_scene() -> dict:
    """A real floor plan: WRLD's Westport House ground floor (CC-BY-4.0), imported from
    GeoJSON (CRS84, projected to metres). Its scale wants view distances of metres, so the
    tour carries parameter overrides."""
    from camtrack.scene.loaders import load_scene

    src = ROOT / "tests" / "data" / "wrld_westport_house" / "westport-house-floor-gf.geojson"
    scene = load_scene(src)
    doc = scene.to_dict()
    doc.pop("import", None)  # the scene as bundled before imports kept a summary: unchanged
    doc["name"] = "Westport House (imported)"
    doc["description"] = ("A real floor plan imported from GeoJSON: WRLD's Westport House ground floor "
                          "(wrld3d/wrld-indoor-maps-api, CC-BY-4.0), a tour of the great hall.")
    doc["source"] = "wrld3d/wrld-indoor-maps-api @ fbe91a09bac4, examples/westport-house (CC-BY-4.0)"
    doc["tour"] = {
        "waypoints": [[24.0, 34.0], [50.0, 38.5], [51.0, 45.0], [28.0, 46.0], [30.0, 40.0]],
        "params": {"l_min": 2.0, "l0": 4.0, "l_max": 8.0, "v_max": 2.0, "camera_radius": 0.25,
                   "guide_radius": 0.3, "must_see_width": 0.6, "waypoint_tolerance": 0.5,
                   "max_turn_rate_deg": 30.0},
    }
    return doc


# ---------------------------------------------------------------------- imported real maps
#: Imported real maps: id -> (source file under tests/data, name, description, source and licence, tour).
#: Tours: 5-8 waypoints in open floor, each at least 1 m from every obstacle, through the
#: doors and corridors a visitor would take; no camera parameter overrides (the camera's
#: defaults follow the scene's scale).
REAL_MAPS = {
    "aws-house": (
        "ros_maps/aws_small_house/map.yaml", "Small house (imported)",
        "A real house floor: the ROS occupancy map of AWS RoboMaker's small house world (a living room, "
        "kitchen and bedrooms with their furniture), imported from map_server YAML + PGM at 0.05 m/px. The "
        "tour goes from the west room through the hall to the east room.",
        "aws-robotics/aws-robomaker-small-house-world @ dd44be6205b2, maps/turtlebot3_waffle_pi (MIT-0)",
        [[-4.5, -4.0], [-6.0, 0.0], [-2.5, -1.0], [0.0, 2.0], [1.5, 4.0], [3.5, 0.0], [6.5, -2.0]]),
    "aws-warehouse": (
        "ros_maps/aws_small_warehouse/map.yaml", "Small warehouse (imported)",
        "A real warehouse: the ROS occupancy map of AWS RoboMaker's small warehouse world (shelving rows, "
        "loading bays along the south wall, pallets and offices), imported at 0.02 m/px. The tour visits "
        "two loading bays and crosses the open floor to the shelving rows.",
        "aws-robotics/aws-robomaker-small-warehouse-world @ 3c23a698bf0b, maps/002 (MIT-0)",
        [[-6.5, -6.0], [-3.5, -8.5], [1.0, -8.5], [4.0, -4.0], [8.0, 0.5]]),
    "aws-bookstore": (
        "ros_maps/aws_bookstore/map.yaml", "Bookstore (imported)",
        "A real public building: the ROS occupancy map of AWS RoboMaker's bookstore world (bookshelves, "
        "tables, a round reading corner), imported at 0.05 m/px. The tour walks the aisles between the "
        "shelves from the reading tables to the till.",
        "aws-robotics/aws-robomaker-bookstore-world @ ed542eb41809, maps/turtlebot3_waffle_pi (MIT-0)",
        [[-3.0, 5.5], [0.5, 2.5], [5.5, 1.0], [3.0, -3.0], [-0.75, -0.75], [-4.5, -3.0]]),
    "houseexpo-home": (
        "houseexpo/house_expo_room_0000.json", "HouseExpo home (imported)",
        "A real home floor plan from the HouseExpo set (plan 0004d52d1aeeb8ae6de39d6bd993e992: storage, "
        "bedroom and rooms), imported from its HouseExpo JSON. The tour walks through the doors from the "
        "south-west room to the north room and into the south-east room.",
        "ExistentialRobotics/erl_geometry @ 2c10438596c9, data/ (TeaganLi/HouseExpo; MIT)",
        [[1.5, 1.5], [4.0, 3.0], [6.5, 4.5], [6.5, 7.0], [9.0, 4.5], [8.0, 1.5], [6.5, 2.0]]),
}


def real_scene(sid: str) -> dict:
    """An imported real map (:data:`REAL_MAPS`) with its default tour, checked: every
    waypoint at least 1 m from every obstacle and the guide able to walk the tour."""
    from camtrack import Params
    from camtrack.guide import plan_guide
    from camtrack.scene.loaders import load_scene
    from camtrack.scene.waypoints import check_waypoints

    rel, name, desc, source, wps = REAL_MAPS[sid]
    doc = load_scene(ROOT / "tests" / "data" / rel).to_dict()
    doc.update(name=name, description=desc, source=source, tour={"waypoints": wps})
    scene = Scene.from_dict(doc)
    check_waypoints(scene, scene.tour.waypoints, radius=1.0, where=f"{sid} tour.waypoints")
    plan_guide(scene, scene.tour.waypoints, Params(guide_radius=0.3, dt=0.2))
    return doc


def main() -> None:
    out = ROOT / "scenes"
    out.mkdir(exist_ok=True)
    docs = {
        "paper-fig3": paper_scene(
            "Paper figure 3", "The setting of Li & Yu's figure 3: 128 x 128 clutter, the guide walks sideways, 257 steps.",
            [[4, 78], [40, 66], [80, 80], [124, 70]], 128.0, 60, 300),
        "paper-fig4": paper_scene(
            "Paper figure 4", "The setting of Li & Yu's figure 4: 128 x 128 clutter, a longer sideways tour, 515 steps.",
            [[6, 104], [64, 114], [118, 100], [96, 70], [30, 80], [12, 110]], 257.0, 70, 400),
    }
    for sid, doc in (("factory", factory_scene()), ("museum", museum_scene()), ("westport", westport_scene())):
        if not _check(doc):
            raise SystemExit(f"{sid} does not plan ok under every weighting case")
        docs[sid] = doc
    for sid in REAL_MAPS:
        docs[sid] = real_scene(sid)
    for sid, doc in docs.items():
        (out / f"{sid}.json").write_text(json.dumps(doc, indent=1) + "\n")
        print("wrote", sid)


if __name__ == "__main__":
    main()
