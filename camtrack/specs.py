"""Every planning parameter as a user interface shows it: the scene's default, the unit, a
slider's range and step, and a group (:func:`param_specs`).

Defaults come from :func:`camtrack.defaults.scene_defaults`; units and descriptions from the
documents' field table (:data:`camtrack.documents.PARAM_FIELDS`).
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, fields
from typing import Any

from camtrack.defaults import LENGTHS, SPEEDS, Scale, scene_defaults, scene_scale
from camtrack.fields import PARAM_FIELDS, WEIGHT_FIELDS
from camtrack.params import Params, Weights
from camtrack.scene import Scene

__all__ = ["ParamSpec", "param_specs"]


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
                     "guide_accel", "grid"),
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
        if f.name == "grid":  # read and checked for old requests, but the exact guide uses no grid
            continue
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
        elif name in ("a_max", "guide_accel"):  # accelerations: up to 5 times the default (or v_max / 4 per second)
            kind = "optional_number"
            ref = float(value if value is not None else defaults.acceleration_bound)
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

