"""Defaults that fit the map: a scene's scale, its default parameters, and the parameters'
ranges and steps for a user interface.

The rule (also stated in ``docs/formats.md``):

- A scene in **metric units** (``m``, ``cm``, ``mm``, ``km``, ``ft``, ``in``) is planned at
  human scale: a guide of radius 0.3 m walking at 1 m/s (accelerating at most 0.5 m/s^2,
  at rest at each waypoint), a camera disc of 0.2 m that moves
  at up to 2 m/s, 1 to 5 m behind the guide (2.5 m preferred), a 0.5 m must-see width, a
  +-30 degree view cone, 4 degree steps in tracking direction; converted to the scene's unit.
- A **unit-less** scene (``unit``, ``cell``, ``px`` or any other unit) is planned with the
  seed paper's setting (section 5: view distances 12 / 20 / 60, a +-15 degree cone, 3
  degree steps...) scaled by the workspace's size over the paper's 128 units: a 128 x 128
  scene (the paper's figures) gets the paper's numbers exactly, a 32 x 32 MovingAI room a
  quarter of them.
- Either way the time step follows from the speed (section 4: ``dt = dp / v_max``), and
  the scene's own ``tour.params`` override field by field.

Examples
--------
>>> import camtrack
>>> p = scene_defaults(camtrack.bundled_scene("paper-fig4"))
>>> (p.l_min, p.l0, p.l_max, p.dphi_deg)
(12.0, 20.0, 60.0, 3.0)
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from camtrack.errors import ParamsError, SceneError
from camtrack.params import Params
from camtrack.scene import Scene
from camtrack.scene.across import across_waypoints

__all__ = ["METRES_PER_UNIT", "Scale", "across_tour", "effective_params", "no_tour_message", "scene_defaults", "scene_scale"]

#: Metric units camtrack knows, in metres.
METRES_PER_UNIT = {"m": 1.0, "metre": 1.0, "meter": 1.0, "metres": 1.0, "meters": 1.0, "cm": 0.01, "mm": 0.001,
                   "km": 1000.0, "ft": 0.3048, "foot": 0.3048, "feet": 0.3048, "in": 0.0254, "inch": 0.0254}
#: The paper's workspace side (section 5: a 128 x 128 grid).
PAPER_SIDE = 128.0
#: The human-scale set, in metres, seconds and degrees (the paper's set is :class:`Params`' defaults).
HUMAN = {"guide_radius": 0.3, "camera_radius": 0.2, "guide_speed": 1.0, "v_max": 2.0, "must_see_width": 0.5,
         "fov_half_angle_deg": 30.0, "l_min": 1.0, "l0": 2.5, "l_max": 5.0, "dphi_deg": 4.0,
         "waypoint_tolerance": 0.25, "max_turn_rate_deg": 60.0, "guide_accel": 0.5}
#: Fields measured in scene units (lengths) and in scene units per second (speeds).
LENGTHS = ("guide_radius", "camera_radius", "must_see_width", "l_min", "l0", "l_max", "waypoint_tolerance", "dp")
SPEEDS = ("guide_speed", "v_max")
#: Fields in scene units per second squared.
ACCELERATIONS = ("guide_accel",)


@dataclass(frozen=True)
class Scale:
    """How big a scene is and in what.

    Attributes
    ----------
    units : str
    metric : bool
        Whether ``units`` is a length camtrack knows.
    metres_per_unit : float or None
    size : float
        The workspace's longer side, in scene units.
    factor : float
        The factor from the reference set (human, in metres; or the paper's) to scene units.
    """

    units: str
    metric: bool
    metres_per_unit: float | None
    size: float
    factor: float


def scene_scale(scene: Scene) -> Scale:
    """The scene's :class:`Scale` (see the module docstring for the rule)."""
    units = (scene.units or "").strip()
    size = float(max(scene.width, scene.height))
    mpu = METRES_PER_UNIT.get(units.lower())
    if mpu is not None:
        return Scale(units, True, mpu, size, 1.0 / mpu)
    return Scale(units, False, None, size, size / PAPER_SIDE)


def _reference(scale: Scale) -> dict[str, Any]:
    """The reference set in scene units: human scale or the paper's, scaled."""
    if scale.metric:
        ref = dict(HUMAN)
    else:
        paper = Params()
        ref = {name: getattr(paper, name) for name in HUMAN}
    for name in LENGTHS + SPEEDS + ACCELERATIONS:
        if ref.get(name) is not None:
            ref[name] = float(ref[name]) * scale.factor
    return ref


def scene_defaults(scene: Scene) -> Params:
    """The parameters a scene is planned with when a request gives none.

    The reference set for the scene's scale (module docstring), ``dt`` derived from the
    speed, then the scene's ``tour.params`` and ``tour.heading_deg``.

    Parameters
    ----------
    scene : Scene

    Returns
    -------
    Params
    """
    params = replace(Params(), dt=None, **_reference(scene_scale(scene)))
    if scene.tour is not None:
        params = Params.from_dict({**params.to_dict(), **dict(scene.tour.params)}, where="tour.params")
        if params.guide_heading_deg is None and scene.tour.heading_deg is not None:
            params = replace(params, guide_heading_deg=scene.tour.heading_deg)
    return params


def effective_params(scene: Scene, given: Any = None, *, where: str = "params") -> Params:
    """The parameters of a plan of ``scene``: ``given`` (a partial ``params`` object, field by
    field) over :func:`scene_defaults`.

    Parameters
    ----------
    scene : Scene
    given : dict or None
        What a request or the command line states; every field it leaves out comes from the
        scene's defaults (not from the unit-less :class:`Params` defaults).
    where : str
        The field path errors name.

    Returns
    -------
    Params

    Raises
    ------
    ParamsError
        A field of ``given`` that is unknown or invalid, named under ``where``.
    """
    if given is not None and not isinstance(given, dict):
        raise ParamsError(where, f"must be an object, got {type(given).__name__}")
    base = scene_defaults(scene)
    if not given:
        return base
    return Params.from_dict({**base.to_dict(), **given}, where=where)


def across_tour(scene: Scene) -> np.ndarray | None:
    """A tour (2, 2) across the largest open area of a scene without one, with room for the
    camera where there is (clearance ``l_min + camera_radius`` of the scene's defaults, else
    less, down to 1.5 guide radii), or None when no open area is wide enough."""
    d = scene_defaults(scene)
    try:
        return across_waypoints(scene, clearances=(d.l_min + d.camera_radius, 3 * d.guide_radius,
                                                   2 * d.guide_radius, 1.5 * d.guide_radius))
    except SceneError:
        return None


def no_tour_message(scene: Scene) -> str:
    """What to say when a scene without a tour is planned without waypoints: give some, and
    which would cross its largest open area (:func:`across_tour`)."""
    wps = across_tour(scene)
    if wps is None:
        return f"scene {scene.name!r} has no default tour: give waypoints"
    pts = " ".join(f"{x:.6g},{y:.6g}" for x, y in wps)
    return (f"scene {scene.name!r} has no default tour: give waypoints (for one across its largest open area: "
            f"{pts}; the CLI's --waypoints across)")
