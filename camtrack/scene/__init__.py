"""Scene model, document loaders and layout-map importers."""

from camtrack.scene.model import BLOCKS, SCENE_SCHEMA, Obstacle, Scene, SceneError, Tour

__all__ = ["BLOCKS", "SCENE_SCHEMA", "Obstacle", "Scene", "SceneError", "Tour"]
