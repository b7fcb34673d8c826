"""The real layout maps of ``tests/data`` (see ``tests/data/NOTICE.md``), as a new user
imports them, and the tour each is planned on: the importer's own tour (a MovingAI
``.scen`` pair, a USC target's path) or, where the map has none, one across its largest
open area (:func:`camtrack.scene.across.across_waypoints`).

Used by ``tests/test_real_maps.py`` and ``benchmarks/bench_maps.py``.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from camtrack.defaults import scene_defaults
from camtrack.scene import Scene
from camtrack.scene.across import across_waypoints
from camtrack.scene.loaders import load_scene

DATA = Path(__file__).resolve().parent / "data"

#: name -> (map file, .scen file or None, the answer with no parameters). ``fitted`` marks
#: a tour the scene's defaults cannot follow that plans ok with a defaulted view preference
#: fitted to it (the plan's ``fitted`` says which); ``infeasible`` one that no fitting saves
#: (the failure then carries a suggestion that works, or says that no single change does).
MAPS: dict[str, tuple[str, str | None, str]] = {
    "ros/turtlebot3": ("ros_maps/turtlebot3/map.yaml", None, "ok"),
    "ros/lse_arena": ("ros_maps/lse_arena/lse_arena.yaml", None, "fitted"),
    "ros/aws_small_house": ("ros_maps/aws_small_house/map.yaml", None, "ok"),
    "ros/aws_small_warehouse": ("ros_maps/aws_small_warehouse/map.yaml", None, "ok"),
    "ros/aws_bookstore": ("ros_maps/aws_bookstore/map.yaml", None, "ok"),
    "movingai/arena": ("movingai/maps/arena.map", "movingai/scen/arena.map.scen", "ok"),
    "movingai/room-32-32-4": ("movingai/maps/room-32-32-4.map", "movingai/scen/room-32-32-4-even-1.scen",
                              "infeasible"),
    "movingai/maze-32-32-2": ("movingai/maps/maze-32-32-2.map", None, "infeasible"),
    "houseexpo/room_0000": ("houseexpo/house_expo_room_0000.json", None, "ok"),
    "geojson/westport": ("wrld_westport_house/westport-house-floor-gf.geojson", None, "ok"),
    "imdf/riverside-library": ("imdf/riverside-library.zip", None, "ok"),
    **{f"usc/{kind}{i}": (f"usc_coverage_benchmark/scenes/{kind}{i}.json", None, "ok")
       for kind in ("static", "dynamic") for i in range(1, 9)},
}


def load(name: str) -> Scene:
    """Import map ``name`` (with its ``.scen`` tour where it has one)."""
    path, scen, _ = MAPS[name]
    return load_scene(str(DATA / path), scen=(DATA / scen).read_text(encoding="utf-8") if scen else None)


def tour(scene: Scene) -> np.ndarray:
    """The scene's own tour, else one across it with room for the camera where there is."""
    if scene.tour is not None:
        return np.asarray(scene.tour.waypoints, dtype=float)
    d = scene_defaults(scene)
    return across_waypoints(scene, clearances=(d.l_min + d.camera_radius, 3 * d.guide_radius, 2 * d.guide_radius,
                                               1.5 * d.guide_radius))
