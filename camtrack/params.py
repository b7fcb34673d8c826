"""Planning options: the cost weights and the parameters, each one documented dataclass.

Defaults reproduce the seed paper's setting (Li & Yu 1999, section 5): a 128 x 128
workspace grid, a 3 degree rotational increment, view distances 12 / 20 / 60, a view cone
of +-15 degrees and tracking directions over 220 degrees centred behind the target.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, fields, replace
from typing import Any

from camtrack.errors import ParamsError

__all__ = ["MAX_WEIGHT", "Params", "ParamsError", "Weights"]


#: The largest weight: a plan's cost (weights times squared angles, distances and movements,
#: summed over up to 100,000 steps) stays a finite double; scaling every weight by one factor
#: does not change a plan, so no tour needs more (1e300 made the cost infinite).
MAX_WEIGHT = 1e9


@dataclass(frozen=True)
class Weights:
    """Weights of eq. (1): ``f = time*f1 + direction*f2 + distance*f3 + movement*f4``.

    The paper makes the time weight dominant so that the best-first search dives toward
    the last time slice; the other three are the user's viewing preferences.
    """

    time: float = 1000.0
    direction: float = 0.0
    distance: float = 100.0
    movement: float = 0.0

    @classmethod
    def from_dict(cls, d: Any, *, where: str = "weights", bounded: bool = True) -> Weights:
        """Read ``{"time": .., "direction": .., ...}`` (omitted fields keep their defaults);
        ``bounded=False`` (a plan document read back) skips :data:`MAX_WEIGHT`, which plans
        written before it existed may pass."""
        w = _from_dict(cls, d, where)
        w.check(where=where, bounded=bounded)
        return w

    def check(self, *, where: str = "weights", bounded: bool = True) -> None:
        """Raise :class:`ParamsError` for a weight below 0 or (``bounded``) above :data:`MAX_WEIGHT`."""
        for f in fields(self):
            v = getattr(self, f.name)
            if v < 0:
                raise ParamsError(f"{where}.{f.name}", f"must be >= 0, got {v}")
            if bounded and not v <= MAX_WEIGHT:
                raise ParamsError(f"{where}.{f.name}", f"must be <= {MAX_WEIGHT:g}, got {v:g}: only the weights' "
                                                       "ratios matter, so divide them all by the same number")

    def to_dict(self) -> dict[str, float]:
        return asdict(self)


@dataclass(frozen=True)
class Params:
    """Every parameter of a plan.

    Attributes
    ----------
    dt : float or None
        Time between samples (s). ``None`` derives it from the maximal velocity as
        section 4 does: ``dt = dp / v_max``.
    guide_speed : float
        The guide's walking speed (units/s).
    guide_radius, camera_radius : float
        Radii of the guide's and the camera's enclosing discs. The camera is a disc so
        that its orientation never matters for collision (section 3).
    v_max : float
        The camera's maximal world-frame speed (units/s).
    must_see_width : float
        The width ``s`` centred on the target that must stay visible (figure 1).
    fov_half_angle_deg : float
        Half the view cone; the target must stay within it.
    l_min, l0, l_max : float
        Minimal, preferred and maximal view distance.
    phi0_deg, phi_range_deg : float
        Preferred tracking direction (0 = right behind) and the full allowed range.
    dphi_deg : float
        Rotational increment of the search grid.
    dp : float or None
        Maximal transition increment ``dp = l_max * dphi`` (derived when ``None``).
    grid : (int, int)
        Workspace grid (columns, rows) for the guide's A*.
    waypoint_tolerance : float
        The guide must pass this close to every waypoint.
    max_turn_rate_deg : float
        Limit on the guide's heading change, degrees per second.
    guide_heading_deg : float or None
        Fixed world heading of the guide (moving "sidewise" as in the paper's figures);
        ``None`` follows the path direction.
    queue : {"two_level", "single"}
        BFP's OPEN list. ``"two_level"`` is section 4's list: one bucket per time index,
        the deepest non-empty bucket first, so the search dives to the last slice and the
        time weight cannot change the order. ``"single"`` is one heap on the full ``f``:
        the time weight then trades depth against the viewing terms, slower but the
        other weights get more say.
    smoothing : bool
        Run section 3's smoothing pass.
    guide_accel : float or None
        The guide's largest acceleration (units/s^2): it then walks as a person does, from
        rest, slowing to round the corners, at rest at every waypoint
        (:mod:`camtrack.guide.walk`). ``None`` (the paper's) walks at ``guide_speed``
        throughout, turning at the route's vertices.
    legality : {"auto", "on_the_fly", "table"}
        How BFP evaluates configuration legality (both give identical plans; ``auto`` is
        ``on_the_fly``, the faster for BFP). The optimal planner always tabulates slices.
    max_steps : int
        Cap on the number of time steps of a tour.
    smooth_motion : bool
        Smooth the camera's position after the search (:mod:`camtrack.tracking.smoothing`):
        a Gaussian-filtered trajectory within ``a_max``, blended back to the search's path
        wherever the exact checks need it. ``False`` keeps the search's grid path (the
        paper's).
    a_max : float or None
        The camera's acceleration bound for the smoothing (units/s^2); ``None`` means
        ``v_max / 4`` per second. A tight passage may force more (counted in the stats).
    framing : {"centred", "lazy"}
        How the camera turns (:mod:`camtrack.tracking.framing`). ``"centred"`` keeps the
        guide at ``frame_offset_deg`` in the frame, with a dead zone and damped rotation
        within ``omega_max_deg`` and ``alpha_max_deg``; ``"lazy"`` is the paper's view-angle
        pass (turn only when the guide would leave the cone).
    frame_offset_deg : float
        Where ``centred`` framing holds the guide: its angle from the frame's centre,
        counter-clockwise positive (``bearing - heading``); 0 is the centre.
    dead_zone_deg : float
        Half-width of the dead zone around ``frame_offset_deg``: the camera does not turn
        while the guide stays inside it (at most half of what the cone leaves beside the
        offset is used).
    omega_max_deg : float
        The camera's largest angular speed when framing (deg/s).
    alpha_max_deg : float
        The camera's largest angular acceleration when framing (deg/s^2).
    """

    dt: float | None = 0.5
    guide_speed: float = 1.0
    guide_radius: float = 0.5
    camera_radius: float = 0.5
    v_max: float = 6.3
    must_see_width: float = 2.0
    fov_half_angle_deg: float = 15.0
    l_min: float = 12.0
    l0: float = 20.0
    l_max: float = 60.0
    phi0_deg: float = 0.0
    phi_range_deg: float = 220.0
    dphi_deg: float = 3.0
    dp: float | None = None
    grid: tuple[int, int] = (128, 128)
    waypoint_tolerance: float = 1.0
    max_turn_rate_deg: float = 20.0
    guide_heading_deg: float | None = None
    guide_accel: float | None = None
    queue: str = "two_level"
    smoothing: bool = True
    legality: str = "auto"
    max_steps: int = 100_000
    smooth_motion: bool = True
    a_max: float | None = None
    framing: str = "centred"
    frame_offset_deg: float = 0.0
    dead_zone_deg: float = 1.0
    omega_max_deg: float = 90.0
    alpha_max_deg: float = 360.0

    # -- derived -----------------------------------------------------------------
    @property
    def dphi(self) -> float:
        return math.radians(self.dphi_deg)

    @property
    def phi0(self) -> float:
        return math.radians(self.phi0_deg)

    @property
    def phi_half_range(self) -> float:
        return math.radians(self.phi_range_deg) / 2.0

    @property
    def fov_half_angle(self) -> float:
        return math.radians(self.fov_half_angle_deg)

    @property
    def step(self) -> float:
        """``dp``: the maximal transition increment, ``l_max * dphi`` unless given."""
        return self.dp if self.dp is not None else self.l_max * self.dphi

    @property
    def time_step(self) -> float:
        """``dt``, derived from the velocity bound when not given (section 4)."""
        return self.dt if self.dt is not None else self.step / self.v_max

    @property
    def acceleration_bound(self) -> float:
        """``a_max``, or ``v_max / 4`` per second when not given (units/s^2)."""
        return self.a_max if self.a_max is not None else self.v_max / 4.0

    def resolved(self) -> Params:
        """A copy with ``dt`` and ``dp`` filled in, as reported in a plan."""
        return replace(self, dt=self.time_step, dp=self.step)

    # -- documents ---------------------------------------------------------------
    @classmethod
    def from_dict(cls, d: Any, *, where: str = "params") -> Params:
        p = _from_dict(cls, d, where)
        p.check(where=where)
        return p

    def to_dict(self) -> dict[str, Any]:
        d = asdict(self)
        d["grid"] = list(self.grid)
        return d

    def check(self, *, where: str = "params") -> None:
        """Raise :class:`ParamsError` naming the first inconsistent parameter."""

        def pos(name: str, allow_zero: bool = False) -> None:
            v = getattr(self, name)
            if v is None:
                return
            if not math.isfinite(v) or (v < 0 if allow_zero else v <= 0):
                raise ParamsError(f"{where}.{name}", f"must be {'>= 0' if allow_zero else '> 0'}, got {v}")

        for n in ("dt", "guide_speed", "v_max", "must_see_width", "l_max", "dphi_deg", "dp",
                  "waypoint_tolerance", "max_turn_rate_deg", "guide_accel", "a_max", "omega_max_deg", "alpha_max_deg"):
            pos(n)
        for n in ("guide_radius", "camera_radius", "l_min"):
            pos(n, allow_zero=True)
        if not (self.l_min <= self.l0 <= self.l_max) or self.l_min >= self.l_max:
            raise ParamsError(f"{where}.l0", f"need l_min <= l0 <= l_max and l_min < l_max, got "
                              f"{self.l_min} / {self.l0} / {self.l_max}")
        if not (0 < self.fov_half_angle_deg < 90):
            raise ParamsError(f"{where}.fov_half_angle_deg", f"must be in (0, 90), got {self.fov_half_angle_deg}")
        if not (0 <= self.phi_range_deg <= 360):
            raise ParamsError(f"{where}.phi_range_deg", f"must be in [0, 360], got {self.phi_range_deg}")
        if not math.isfinite(self.phi0_deg) or abs(self.phi0_deg) > 180:
            raise ParamsError(f"{where}.phi0_deg", f"must be in [-180, 180], got {self.phi0_deg}")
        if self.dphi_deg > 90:
            raise ParamsError(f"{where}.dphi_deg", f"must be <= 90, got {self.dphi_deg}")
        if self.guide_heading_deg is not None and not math.isfinite(self.guide_heading_deg):
            raise ParamsError(f"{where}.guide_heading_deg", "must be finite")
        gx, gy = self.grid
        if not (2 <= gx <= 4096 and 2 <= gy <= 4096):
            raise ParamsError(f"{where}.grid", f"each side must be in [2, 4096], got {list(self.grid)}")
        if self.queue not in ("two_level", "single"):
            raise ParamsError(f"{where}.queue", f"unknown queue {self.queue!r}; use 'two_level' or 'single'")
        if self.legality not in ("auto", "on_the_fly", "table"):
            raise ParamsError(f"{where}.legality", f"unknown mode {self.legality!r}; use 'auto', 'on_the_fly' or 'table'")
        self._check_framing(where)
        if not (2 <= self.max_steps <= 1_000_000):
            raise ParamsError(f"{where}.max_steps", f"must be in [2, 1000000], got {self.max_steps}")

    def _check_framing(self, where: str) -> None:
        if self.framing not in ("centred", "lazy"):
            raise ParamsError(f"{where}.framing", f"unknown framing {self.framing!r}; use 'centred' or 'lazy'")
        if not (math.isfinite(self.frame_offset_deg) and abs(self.frame_offset_deg) < self.fov_half_angle_deg):
            raise ParamsError(f"{where}.frame_offset_deg", f"must be within +-fov_half_angle_deg "
                              f"({self.fov_half_angle_deg}), got {self.frame_offset_deg}")
        if not (math.isfinite(self.dead_zone_deg) and 0 <= self.dead_zone_deg <= 90):
            raise ParamsError(f"{where}.dead_zone_deg", f"must be in [0, 90], got {self.dead_zone_deg}")


def _from_dict(cls: type, d: Any, where: str) -> Any:
    if d is None:
        return cls()
    if not isinstance(d, dict):
        raise ParamsError(where, f"must be an object, got {type(d).__name__}")
    known = {f.name: f for f in fields(cls)}
    kwargs: dict[str, Any] = {}
    for key, value in d.items():
        if key not in known:
            raise ParamsError(f"{where}.{key}", f"unknown field; known: {', '.join(known)}")
        default = known[key].default
        kwargs[key] = _coerce(value, default, f"{where}.{key}", key)
    return cls(**kwargs)


def _coerce(value: Any, default: Any, where: str, key: str) -> Any:
    if key == "grid":
        if (not isinstance(value, (list, tuple)) or len(value) != 2
                or not all(isinstance(v, int) and not isinstance(v, bool) for v in value)):
            raise ParamsError(where, f"must be [columns, rows] of integers, got {value!r}")
        return (int(value[0]), int(value[1]))
    if isinstance(default, bool):
        if not isinstance(value, bool):
            raise ParamsError(where, f"must be true or false, got {value!r}")
        return value
    if isinstance(default, str):
        if not isinstance(value, str):
            raise ParamsError(where, f"must be a string, got {value!r}")
        return value
    if isinstance(default, int) and not isinstance(default, bool):
        if isinstance(value, bool) or not isinstance(value, int):
            raise ParamsError(where, f"must be an integer, got {value!r}")
        return value
    # float or optional float
    if value is None and (default is None or key in ("dt", "dp", "guide_heading_deg")):
        return None
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ParamsError(where, f"must be a number, got {value!r}")
    if not math.isfinite(float(value)):
        raise ParamsError(where, f"must be finite, got {value!r}")
    return float(value)

