"""Defaults that fit the map: a scene's scale, its default parameters, and the parameters'
ranges and steps for a user interface.

The rule (also stated in ``docs/formats.md``):

- A scene in **metric units** (``m``, ``cm``, ``mm``, ``km``, ``ft``, ``in``) is planned at
  human scale: a guide of radius 0.3 m walking at 1 m/s, a camera disc of 0.2 m that moves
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

from dataclasses import asdict, dataclass, fields, replace
from typing import Any

from camtrack.documents import PARAM_FIELDS, WEIGHT_FIELDS
from camtrack.params import Params, Weights
from camtrack.scene import Scene

__all__ = ["METRES_PER_UNIT", "ParamSpec", "Scale", "param_specs", "scene_defaults", "scene_scale"]

#: Metric units camtrack knows, in metres.
METRES_PER_UNIT = {"m": 1.0, "metre": 1.0, "meter": 1.0, "metres": 1.0, "meters": 1.0, "cm": 0.01, "mm": 0.001,
                   "km": 1000.0, "ft": 0.3048, "foot": 0.3048, "feet": 0.3048, "in": 0.0254, "inch": 0.0254}
#: The paper's workspace side (section 5: a 128 x 128 grid).
PAPER_SIDE = 128.0
#: The human-scale set, in metres, seconds and degrees (the paper's set is :class:`Params`' defaults).
HUMAN = {"guide_radius": 0.3, "camera_radius": 0.2, "guide_speed": 1.0, "v_max": 2.0, "must_see_width": 0.5,
         "fov_half_angle_deg": 30.0, "l_min": 1.0, "l0": 2.5, "l_max": 5.0, "dphi_deg": 4.0,
         "waypoint_tolerance": 0.25, "max_turn_rate_deg": 60.0}
#: Fields measured in scene units (lengths) and in scene units per second (speeds).
LENGTHS = ("guide_radius", "camera_radius", "must_see_width", "l_min", "l0", "l_max", "waypoint_tolerance", "dp")
SPEEDS = ("guide_speed", "v_max")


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
    for name in LENGTHS + SPEEDS:
        if name in ref:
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


@dataclass(frozen=True)
class ParamSpec:
    """One parameter as a user interface shows it.

    Attributes
    ----------
    name : str
    kind : {"number", "integer", "choice", "bool", "optional_number", "pair"}
    default : Any
        The scene's default (:func:`scene_defaults`).
    unit : str or None
        ``m``, ``m/s``, ``deg``, ``s``... (the scene's unit for lengths).
    minimum, maximum, step : float or None
        A slider's range and step, from the scene's scale.
    choices : tuple of str
        For ``choice`` parameters.
    description : str
    group : str
        ``camera``, ``guide``, ``view``, ``search`` or ``weights``.
    """

    name: str
    kind: str
    default: Any
    unit: str | None
    minimum: float | None
    maximum: float | None
    step: float | None
    choices: tuple[str, ...]
    description: str
    group: str

    def to_dict(self) -> dict[str, Any]:
        d = asdict(self)
        d["choices"] = list(self.choices)
        return d


_GROUPS = {"guide": ("guide_speed", "guide_radius", "waypoint_tolerance", "max_turn_rate_deg", "guide_heading_deg",
                     "grid"),
           "camera": ("camera_radius", "v_max", "l_min", "l0", "l_max", "phi0_deg", "phi_range_deg", "smooth_motion",
                      "a_max"),
           "view": ("must_see_width", "fov_half_angle_deg", "framing", "frame_offset_deg", "dead_zone_deg",
                    "omega_max_deg", "alpha_max_deg")}
_CHOICES = {"queue": ("two_level", "single"), "legality": ("auto", "on_the_fly", "table"),
            "framing": ("centred", "lazy")}
_ANGLES = {"fov_half_angle_deg": (1.0, 89.0, 0.5), "phi0_deg": (-180.0, 180.0, 1.0), "phi_range_deg": (0.0, 360.0, 1.0),
           "dphi_deg": (0.5, 15.0, 0.5), "max_turn_rate_deg": (5.0, 360.0, 5.0), "guide_heading_deg": (-180.0, 180.0, 1.0),
           "frame_offset_deg": (-89.0, 89.0, 0.5), "dead_zone_deg": (0.0, 30.0, 0.5),
           "omega_max_deg": (5.0, 720.0, 5.0), "alpha_max_deg": (10.0, 3600.0, 10.0)}


def _unit(name: str, scale: Scale) -> str | None:
    unit = PARAM_FIELDS[name][0]
    if unit is None:
        return None
    return unit.replace("scene units", scale.units or "units")


def _length_range(name: str, default: float, scale: Scale) -> tuple[float, float, float]:
    """A slider's range for a length: from 0 to a few times the default (at most the
    workspace), in steps of 1 cm on metric maps (else a hundredth of the reference unit)."""
    step = 0.01 / scale.metres_per_unit if scale.metric else 0.01 * scale.factor
    top = max(4.0 * default, 10 * step) if name != "l_max" else max(4.0 * default, step)
    return 0.0, float(min(top, scale.size)), float(step)


def param_specs(scene: Scene) -> list[ParamSpec]:
    """Every planning parameter and weight with the scene's default, unit, range and step.

    Parameters
    ----------
    scene : Scene

    Returns
    -------
    list of ParamSpec
    """
    scale = scene_scale(scene)
    defaults = scene_defaults(scene)
    out = []
    for f in fields(Params):
        name, value = f.name, getattr(defaults, f.name)
        unit, text, _ = PARAM_FIELDS[name]
        group = next((g for g, names in _GROUPS.items() if name in names), "search")
        lo = hi = step = None
        choices: tuple[str, ...] = ()
        if name in _CHOICES:
            kind, choices = "choice", _CHOICES[name]
        elif isinstance(value, bool):
            kind = "bool"
        elif name == "grid":
            kind = "pair"
        elif name == "max_steps":
            kind, lo, hi, step = "integer", 2.0, 1_000_000.0, 1.0
        elif name in _ANGLES:
            kind = "optional_number" if f.default is None else "number"
            lo, hi, step = _ANGLES[name]
        elif name in LENGTHS:
            kind = "optional_number" if f.default is None else "number"
            lo, hi, step = _length_range(name, float(value if value is not None else defaults.step), scale)
        elif name == "a_max":  # an acceleration: up to 5 times the default v_max / 4 per second
            kind, ref = "optional_number", float(defaults.acceleration_bound)
            lo, hi, step = 0.0, 5.0 * ref, (0.01 / scale.metres_per_unit if scale.metric else 0.01 * scale.factor)
        elif name in SPEEDS:
            kind = "number"
            ref = float(value)
            lo, hi, step = 0.0, 5.0 * ref, (0.01 / scale.metres_per_unit if scale.metric else 0.01 * scale.factor)
        else:  # dt
            kind = "optional_number"
            lo, hi, step = 0.01, 2.0, 0.01
        out.append(ParamSpec(name, kind, list(value) if name == "grid" else value, _unit(name, scale), lo, hi, step,
                             choices, text, group))
    for f in fields(Weights):
        out.append(ParamSpec(f.name, "number", getattr(Weights(), f.name), None, 0.0, 10_000.0 if f.name == "time"
                             else 1000.0, 1.0, (), WEIGHT_FIELDS[f.name], "weights"))
    return out

