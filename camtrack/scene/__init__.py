"""Scene model, document loaders and layout-map importers."""

from camtrack.scene.geojson import geojson_to_scene, scene_to_geojson
from camtrack.scene.houseexpo import houseexpo_to_scene
from camtrack.scene.loaders import load_scene, parse_scene_bytes
from camtrack.scene.model import BLOCKS, SCENE_SCHEMA, Obstacle, Scene, SceneError, SceneLimits, Tour, count_points
from camtrack.scene.movingai import movingai_to_scene, read_movingai_map
from camtrack.scene.raster import occupancy_to_obstacles
from camtrack.scene.ros import load_ros_map, ros_map_to_scene

__all__ = [
    "BLOCKS",
    "SCENE_SCHEMA",
    "Obstacle",
    "Scene",
    "SceneError",
    "SceneLimits",
    "Tour",
    "count_points",
    "geojson_to_scene",
    "houseexpo_to_scene",
    "load_ros_map",
    "load_scene",
    "movingai_to_scene",
    "occupancy_to_obstacles",
    "parse_scene_bytes",
    "read_movingai_map",
    "ros_map_to_scene",
    "scene_to_geojson",
]
