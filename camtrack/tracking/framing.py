"""Framing like a camera operator: where the camera points, sample by sample.

Two framings (``Params.framing``):

- ``"lazy"``: the paper's view-angle pass (:func:`camtrack.tracking.postprocess.view_angles`):
  the camera turns only when the guide would leave the view cone, and then just enough to
  keep it on the cone's edge. The guide sits on the edge of the picture most of the time.
- ``"centred"`` (:func:`centred_headings`): what a camera operator (or Unity Cinemachine's
  composer: a dead zone, damping, and a hard limit at the frame's edge) does. The camera
  aims to hold the guide at ``frame_offset_deg`` from the frame's centre:

  1. **Dead zone.** The aim moves only when the guide leaves ``+-dead_zone_deg`` around
     that position (at most half the room the cone leaves beside it), and then just
     enough to bring it back to the zone's edge.
  2. **Damping.** The aim is filtered with a Gaussian of :data:`DAMPING_S` seconds, so the
     camera starts and stops turning gently and anticipates the guide's turns a little.
  3. **Limits.** The heading follows the damped aim with an angular speed of at most
     ``omega_max_deg`` and an angular acceleration of at most ``alpha_max_deg`` (braking in
     time to stop on the aim).
  4. **The cone wins.** At every sample the heading is clamped into the view cone around
     the guide's bearing (``fov_half_angle``, a little inside); where that overrides the
     limits the step is counted (``limited_steps``). Between samples the heading turns
     linearly along the shorter arc while the bearing does not, so every interval is
     checked exactly (:func:`camtrack.validate.motion.view_angle_interval_violations`) and a
     failing one narrows the cone used at its ends, up to :data:`CONE_ROUNDS` times; what
     still fails then gets the heading straight on the guide at both ends.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from camtrack.geometry import wrap_angle
from camtrack.params import Params
from camtrack.tracking.postprocess import view_angles
from camtrack.tracking.smoothing import gaussian
from camtrack.validate.motion import Motion, view_angle_interval_violations

__all__ = ["CONE_ROUNDS", "DAMPING_S", "Framing", "centred_headings", "frame"]

#: Width (s) of the Gaussian that damps the aim.
DAMPING_S = 0.5
#: Rounds of narrowing the cone around intervals whose view angle fails between samples.
CONE_ROUNDS = 6
#: The cone used at first, as a fraction of ``fov_half_angle``.
CONE_START = 0.98


@dataclass(frozen=True)
class Framing:
    """Headings and view angles of a camera motion, and how often the cone had to win.

    Attributes
    ----------
    heading, view_angle : ndarray, shape (N,)
        World headings (wrapped to (-pi, pi]) and ``heading - bearing(camera -> guide)``.
    limited_steps : int
        Samples where keeping the guide in the cone overrode the angular limits (0 for
        ``lazy``).
    """

    heading: np.ndarray
    view_angle: np.ndarray
    limited_steps: int = 0


def _follow(aim: np.ndarray, bearing: np.ndarray, cone: np.ndarray, h0: float, dt: float, omega: float,
            alpha: float) -> tuple[np.ndarray, int]:
    """Headings (unwrapped) following ``aim`` within ``omega`` and ``alpha``, clamped into
    ``bearing +- cone`` at every sample; and the samples where the clamp overrode the limits."""
    n = len(aim)
    h = np.empty(n)
    h[0] = min(max(h0, bearing[0] - cone[0]), bearing[0] + cone[0])
    w = 0.0
    limited = 0
    for k in range(1, n):
        e = aim[k] - h[k - 1]
        want = e / dt
        brake = math.sqrt(2.0 * alpha * abs(e))  # the speed from which we can still stop on the aim
        want = max(-omega, min(omega, want, brake), -brake)
        w_new = max(w - alpha * dt, min(w + alpha * dt, want))
        hk = h[k - 1] + w_new * dt
        lo, hi = bearing[k] - cone[k], bearing[k] + cone[k]
        if hk < lo or hk > hi:
            hk = lo if hk < lo else hi
            limited += 1
        h[k] = hk
        w = (hk - h[k - 1]) / dt
    return h, limited


def _aim(bearing: np.ndarray, p: Params, dt: float, h0: float) -> np.ndarray:
    """The damped aim: the heading that holds the guide at the frame offset, moved only when
    the guide leaves the dead zone, then filtered."""
    centre = bearing - math.radians(p.frame_offset_deg)
    room = p.fov_half_angle - abs(math.radians(p.frame_offset_deg))
    dz = min(math.radians(p.dead_zone_deg), 0.5 * room)
    lazy = np.empty(len(centre))
    h = h0
    for k, c in enumerate(centre.tolist()):
        h = min(max(h, c - dz), c + dz)
        lazy[k] = h
    return gaussian(lazy, DAMPING_S / dt)


def _interval_failures(t: np.ndarray, target: np.ndarray, cam_xy: np.ndarray, heading: np.ndarray,
                       p: Params) -> np.ndarray:
    """Intervals whose view angle leaves the cone between samples (exact)."""
    d = cam_xy - target[:, :2]
    phi = wrap_angle(np.arctan2(d[:, 1], d[:, 0]) - target[:, 2] - np.pi)
    camera = np.column_stack([cam_xy, heading, phi, np.hypot(d[:, 0], d[:, 1]), np.zeros(len(t))])
    out: list = []
    view_angle_interval_violations(Motion.from_arrays(t, target, camera), p, out)
    return np.unique(np.asarray([v.interval for v in out], dtype=np.int64))


def centred_headings(t: np.ndarray, target: np.ndarray, cam_xy: np.ndarray, params: Params, *,
                     initial_heading: float | None = None) -> Framing:
    """Centred framing (see the module docstring).

    Parameters
    ----------
    t : ndarray, shape (N,)
        Sample times (s).
    target : ndarray, shape (N, 3)
        Guide x, y, theta.
    cam_xy : ndarray, shape (N, 2)
        Camera positions.
    params : Params
        ``fov_half_angle_deg``, ``frame_offset_deg``, ``dead_zone_deg``, ``omega_max_deg``,
        ``alpha_max_deg`` and ``time_step``.
    initial_heading : float, optional
        The heading at the first sample (radians; e.g. a replan's), clamped into the cone.

    Returns
    -------
    Framing
    """
    n = len(cam_xy)
    if n == 0:
        return Framing(np.zeros(0), np.zeros(0))
    d = target[:, :2] - cam_xy
    bearing = np.unwrap(np.arctan2(d[:, 1], d[:, 0]))
    fov = params.fov_half_angle
    centre0 = float(bearing[0]) - math.radians(params.frame_offset_deg)
    h0 = centre0 if initial_heading is None else float(bearing[0] + wrap_angle(initial_heading - bearing[0]))
    dt = params.time_step
    aim = _aim(bearing, params, dt, h0)
    cone = np.full(n, CONE_START * fov)
    omega, alpha = math.radians(params.omega_max_deg), math.radians(params.alpha_max_deg)
    heading, limited = _follow(aim, bearing, cone, h0, dt, omega, alpha)
    for r in range(1, CONE_ROUNDS + 1):
        bad = _interval_failures(t, target, cam_xy, heading, params) if n > 1 else np.zeros(0, dtype=np.int64)
        if len(bad) == 0:
            break
        if r == CONE_ROUNDS:  # the last resort: straight on the guide at both ends
            heading[bad] = bearing[bad]
            heading[bad + 1] = bearing[bad + 1]
            limited += len(np.union1d(bad, bad + 1))
            break
        cone[bad] *= 0.5
        cone[bad + 1] *= 0.5
        heading, limited = _follow(aim, bearing, cone, h0, dt, omega, alpha)
    heading = wrap_angle(heading)
    return Framing(heading, wrap_angle(heading - bearing), int(limited))


def frame(t: np.ndarray, target: np.ndarray, cam_xy: np.ndarray, params: Params, *,
          initial_heading: float | None = None) -> Framing:
    """Headings and view angles by ``params.framing``: ``centred`` or ``lazy`` (the paper's).

    Parameters
    ----------
    t : ndarray, shape (N,)
    target : ndarray, shape (N, 3)
        Guide x, y, theta.
    cam_xy : ndarray, shape (N, 2)
    params : Params
    initial_heading : float, optional
        Radians.

    Returns
    -------
    Framing
    """
    if params.framing == "lazy":
        if len(cam_xy) == 0:
            return Framing(np.zeros(0), np.zeros(0))
        heading, va = view_angles(cam_xy, target[:, :2], params.fov_half_angle, initial_heading=initial_heading)
        return Framing(heading, va)
    return centred_headings(t, target, cam_xy, params, initial_heading=initial_heading)
