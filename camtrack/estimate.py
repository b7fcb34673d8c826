"""The size of a plan's search, estimated from the request alone, before any search.

A tour's guide path is at least as long as the straight lines between its waypoints, so
the number of time steps is at least ``L / (guide_speed * dt)``, and with ``guide_accel``,
at rest at every waypoint, at least each leg's least time from rest to rest
(:func:`camtrack.guide.walk.leg_time`) over ``dt``; every step holds one
(phi, l) slice of ``n_phi * n_l`` configurations; the planners keep about
:data:`BYTES_PER_NODE` bytes per configuration (visited / parent / legality tables / DP
back-pointers). :func:`check_size` refuses what passes the limits, naming the parameter to
change and by how much. :func:`check_speed` refuses a grid that caps the camera below the
guide's speed (:func:`speed_caps`).

Examples
--------
>>> import camtrack
>>> from camtrack.defaults import scene_defaults
>>> scene = camtrack.bundled_scene("paper-fig4")
>>> size = estimate(scene, scene.tour.waypoints, scene_defaults(scene))
>>> size.slice_nodes
1241
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from camtrack.errors import ParamsError
from camtrack.guide.walk import leg_time
from camtrack.params import Params
from camtrack.scene import Scene

__all__ = ["BYTES_PER_NODE", "SearchSize", "SizeLimits", "SpeedCaps", "check_size", "check_speed", "estimate",
           "speed_caps"]

#: Bytes the planners keep per configuration of the (t, phi, l) grid.
BYTES_PER_NODE = 8


@dataclass(frozen=True)
class SearchSize:
    """A search's size.

    Attributes
    ----------
    steps : int
        Time steps, at least (straight lines between the waypoints, walked as the guide does).
    n_phi, n_l : int
        The (phi, l) grid of one time slice.
    slice_nodes, nodes : int
        Configurations per slice and in all.
    memory_bytes : int
        What the planners' arrays take, about.
    constant_steps : int
        Time steps at least at constant ``guide_speed`` (``steps`` without the walk's
        stops; the same when ``guide_accel`` is null).
    """

    steps: int
    n_phi: int
    n_l: int
    slice_nodes: int
    nodes: int
    memory_bytes: int
    constant_steps: int


@dataclass(frozen=True)
class SizeLimits:
    """Caps on a search (the service's settings; the command line's defaults)."""

    max_nodes: int = 50_000_000
    max_memory_bytes: int = 1 << 30
    max_steps: int = 100_000


def grid_shape(params: Params) -> tuple[int, int]:
    """``(n_phi, n_l)`` exactly as :class:`camtrack.tracking.TrackingSpace` builds them."""
    k = int(math.floor(params.phi_half_range / params.dphi + 1e-9))
    n_int = max(1, int(math.ceil((params.l_max - params.l_min) / params.step - 1e-9)))
    return 2 * k + 1, n_int + 1


def estimate(scene: Scene, waypoints: np.ndarray, params: Params) -> SearchSize:
    """The search size of touring ``waypoints`` in ``scene`` with ``params``.

    Parameters
    ----------
    scene : Scene
    waypoints : ndarray, shape (k, 2)
    params : Params

    Returns
    -------
    SearchSize
    """
    wps = np.asarray(waypoints, dtype=float).reshape(-1, 2)
    legs = np.hypot(*np.diff(wps, axis=0).T) if len(wps) > 1 else np.zeros(0)
    dt = params.time_step
    steps = constant = 1 + int(math.ceil(float(legs.sum()) / (params.guide_speed * dt) - 1e-9))
    if params.guide_accel is not None and len(legs):  # at rest at every waypoint: each leg ramps up and down
        walked = leg_time(legs[legs > 0], float(params.guide_speed), float(params.guide_accel)) / dt
        steps = max(steps, 1 + int(min(float(np.ceil(walked - 1e-9).sum()), 1e15)))  # 1e15: at least, not inf
    n_phi, n_l = grid_shape(params)
    nodes = steps * n_phi * n_l
    return SearchSize(steps, n_phi, n_l, n_phi * n_l, nodes, nodes * BYTES_PER_NODE, constant)


def check_size(size: SearchSize, params: Params, limits: SizeLimits = SizeLimits()) -> None:
    """Refuse a search past ``limits``, naming the parameter to change.

    Raises
    ------
    ParamsError
        ``params.max_steps`` / ``params.dt`` when the tour has too many steps,
        ``params.dphi_deg`` when one slice holds too many configurations, each saying
        what the estimate is, what the limit is, and the value that would fit.
    """
    cap = min(limits.max_steps, params.max_steps)
    if size.steps > cap:
        if params.guide_accel is not None and size.constant_steps <= cap:
            raise ParamsError("params.guide_accel", f"the tour needs at least {size.steps} time steps walking from rest "
                                                    f"at every waypoint with guide_accel = {params.guide_accel:g} "
                                                    f"(dt = {params.time_step:.4g} s), more than the limit of {cap} "
                                                    f"({size.constant_steps} at constant speed): raise guide_accel, "
                                                    "or give fewer waypoints")
        if params.dt is None:  # dt = dp / v_max follows from the grid
            raise ParamsError("params.dphi_deg", f"the tour needs at least {size.steps} time steps at dt = dp / v_max "
                                                 f"= {params.time_step:.4g} s (from dphi_deg = {params.dphi_deg:g} and "
                                                 f"l_max = {params.l_max:g}), more than the limit of {cap}: raise "
                                                 "dphi_deg, or give dt")
        raise ParamsError("params.dt", f"the tour needs at least {size.steps} time steps at dt = "
                                       f"{params.time_step:.4g} s, more than the limit of {cap}: raise dt (or "
                                       f"shorten the tour)")
    if size.nodes <= limits.max_nodes and size.memory_bytes <= limits.max_memory_bytes:
        return
    allowed = min(limits.max_nodes, limits.max_memory_bytes // BYTES_PER_NODE)
    per_slice = max(1, allowed // max(size.steps, 1))
    # the smallest dphi whose slice fits (n_phi * n_l shrinks as dphi grows: double, then bisect)
    lo, hi = params.dphi_deg, params.dphi_deg
    while hi < 90 and _slice_nodes(params, hi) > per_slice:
        lo, hi = hi, min(90.0, hi * 2)
    for _ in range(40):
        mid = (lo + hi) / 2
        lo, hi = (mid, hi) if _slice_nodes(params, mid) > per_slice else (lo, mid)
    raise ParamsError("params.dphi_deg",
                      f"the search would hold {size.nodes:.3g} configurations ({size.steps} steps x {size.n_phi} x "
                      f"{size.n_l} per step, about {size.memory_bytes / 2**20:.0f} MiB), over the limit of "
                      f"{allowed:.3g}: raise dphi_deg (now {params.dphi_deg:g}) to at least {hi:.3g}")


def _slice_nodes(params: Params, dphi_deg: float) -> int:
    n_phi, n_l = grid_shape(replace(params, dphi_deg=dphi_deg))
    return n_phi * n_l


@dataclass(frozen=True)
class SpeedCaps:
    """How fast the search's grid lets the camera move relative to the guide.

    The search moves phi and l by at most one grid step per time step, so the camera's
    motion around the guide is capped at ``l * dphi / dt`` (largest at ``l_max``) and its
    motion toward or away from the guide at ``dl / dt``, whatever ``v_max`` allows.

    Attributes
    ----------
    dt : float
        The time step (s).
    dl : float
        The view-distance grid step (scene units).
    turn : float
        ``l_max * dphi / dt``, the fastest motion around the guide (scene units/s).
    radial : float
        ``dl / dt``, the fastest motion toward or away from the guide (scene units/s).
    """

    dt: float
    dl: float
    turn: float
    radial: float

    @property
    def cap(self) -> float:
        """The smaller of :attr:`turn` and :attr:`radial`."""
        return min(self.turn, self.radial)


def speed_caps(params: Params) -> SpeedCaps:
    """The :class:`SpeedCaps` of ``params``' grid and time step."""
    _, n_l = grid_shape(params)
    dt = params.time_step
    dl = (params.l_max - params.l_min) / max(n_l - 1, 1)
    return SpeedCaps(dt, dl, params.l_max * params.dphi / dt, dl / dt)


def check_speed(params: Params, units: str = "units") -> None:
    """Refuse a given time step with which the grid caps the camera's motion relative to the
    guide below the guide's speed, where ``v_max`` alone would allow that speed (the camera
    could not keep up with a guide walking past it). A derived ``dt`` (``dp / v_max``,
    section 4) is never refused: with it the grid moves the camera as fast as ``v_max``.

    Raises
    ------
    ParamsError
        ``params.dt``, with the caps, the guide's speed, the derived ``dt`` and the largest
        ``dt`` that passes, in ``units``.
    """
    if params.dt is None:
        return
    caps = speed_caps(params)
    need = params.guide_speed
    if caps.cap >= min(need, params.v_max) * (1 - 1e-9):
        return
    what = (f"around the guide at most l_max * dphi / dt = {caps.turn:.3g} {units}/s" if caps.turn <= caps.radial
            else f"toward or away from the guide at most dl / dt = {caps.radial:.3g} {units}/s")
    exact = min(params.l_max * params.dphi, caps.dl) / min(need, params.v_max)
    q = 10 ** (math.floor(math.log10(exact)) - 2)
    fits = math.floor(exact / q) * q  # 3 digits, rounded down so that it passes
    raise ParamsError("params.dt",
                      f"the search moves phi and l by one grid step per time step (dt = {caps.dt:.4g} s, dphi_deg = "
                      f"{params.dphi_deg:g}, dl = {caps.dl:.3g} {units}), so the camera moves {what}, slower than "
                      f"the guide's {need:g} {units}/s: leave dt unset to derive it from v_max (dt = dp / v_max = "
                      f"{params.step / params.v_max:.3g} s, so that the grid never caps the camera below v_max), or "
                      f"lower dt to at most {fits:.3g} s")
