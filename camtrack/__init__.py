"""camtrack: plan a tour guide's path and a virtual camera's tracking motion.

The method is Li & Yu, "Planning Tracking Motions for an Intelligent Virtual Camera"
(ICRA 1999). Typical use::

    import camtrack
    scene = camtrack.bundled_scene("museum")
    plan = camtrack.plan_tour(scene, weights=camtrack.Weights(direction=100, distance=0))
    assert camtrack.validate_plan(scene, plan).ok
"""

from camtrack.bundled import bundled_scene, bundled_scenes
from camtrack.errors import FieldError, GuideError, ParamsError, PlanError, ReplanError, RequestError, SceneError
from camtrack.params import Params, Weights
from camtrack.plan import Plan, PlanStats
from camtrack.planner import plan_tour, warm_up
from camtrack.replan import replan
from camtrack.request import PlanRequest
from camtrack.scene import Obstacle, Scene, Tour
from camtrack.scene.loaders import load_scene, parse_scene_bytes
from camtrack.termination import Termination
from camtrack.validate import ValidationReport, Violation, validate_plan

__all__ = [
    "FieldError",
    "GuideError",
    "Obstacle",
    "Params",
    "ParamsError",
    "Plan",
    "PlanError",
    "PlanRequest",
    "PlanStats",
    "ReplanError",
    "RequestError",
    "Scene",
    "SceneError",
    "Termination",
    "Tour",
    "ValidationReport",
    "Violation",
    "Weights",
    "bundled_scene",
    "bundled_scenes",
    "load_scene",
    "parse_scene_bytes",
    "plan_tour",
    "replan",
    "validate_plan",
    "warm_up",
]
__version__ = "0.1.0"
