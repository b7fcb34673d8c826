"""camtrack: plan a tour guide's path and a virtual camera's tracking motion."""

from camtrack.params import Params, ParamsError, Weights
from camtrack.scene import Obstacle, Scene, SceneError, Tour

__all__ = ["Obstacle", "Params", "ParamsError", "Scene", "SceneError", "Tour", "Weights"]
__version__ = "0.1.0"
