"""How watchable a camera motion is: the quality figures of a plan, vectorised.

Each formula lives here only; :func:`camtrack.planner.track` (the plan's stats) and the
quality benchmark (``benchmarks/bench_quality.py``) both call :func:`motion_quality`.

For camera positions ``C_k`` (x, y) sampled every ``dt`` seconds:

- acceleration at inner sample ``k``: ``|C_(k+1) - 2 C_k + C_(k-1)| / dt^2`` (units/s^2);
  ``accel_max`` is its maximum, ``accel_p95`` its 95th percentile (linear interpolation
  between order statistics, numpy's default);
- a velocity reversal at inner sample ``k``: the displacements ``C_k - C_(k-1)`` and
  ``C_(k+1) - C_k`` have a negative dot product, both longer than
  :data:`TINY_MOVE` times ``v_max * dt`` (tiny jitter is no reversal); ``reversals_per_100``
  is their count per 100 samples;
- angular rate of the heading between samples: ``|wrap(h_(k+1) - h_k)| / dt`` (deg/s),
  ``omega_max_deg`` its maximum (the heading turns along the shorter arc);
- ``outer_share``: the share of samples with the guide in the outer fifth of the view cone,
  ``|view_angle| > OUTER_FRACTION * fov_half_angle``.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np

from camtrack.geometry import wrap_angle

__all__ = ["OUTER_FRACTION", "TINY_MOVE", "MotionQuality", "accelerations", "motion_quality", "reversals"]

#: Displacements shorter than this fraction of ``v_max * dt`` do not count for reversals.
TINY_MOVE = 0.05
#: The guide is "on the edge of the picture" beyond this fraction of the half view cone.
OUTER_FRACTION = 0.8


@dataclass(frozen=True)
class MotionQuality:
    """The quality figures of one camera motion (see the module docstring for formulas).

    Attributes
    ----------
    accel_max, accel_p95 : float
        Units/s^2, from second differences of camera positions (0 with fewer than 3 samples).
    accel_over_limit : int
        Inner samples whose acceleration exceeds ``a_max`` (0 when no limit is given).
    omega_max_deg : float
        Largest angular rate of the camera's heading, deg/s.
    reversals_per_100 : float
        Velocity reversals per 100 samples.
    outer_share : float
        Share (0..1) of samples with the guide in the outer fifth of the cone.
    """

    accel_max: float = 0.0
    accel_p95: float = 0.0
    accel_over_limit: int = 0
    omega_max_deg: float = 0.0
    reversals_per_100: float = 0.0
    outer_share: float = 0.0

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)


def accelerations(xy: np.ndarray, dt: float) -> np.ndarray:
    """Acceleration magnitudes (N-2,) at the inner samples of positions ``xy`` (N, 2)."""
    xy = np.asarray(xy, dtype=float)
    if len(xy) < 3:
        return np.zeros(0)
    return np.hypot(*(xy[2:] - 2 * xy[1:-1] + xy[:-2]).T) / (dt * dt)


def reversals(xy: np.ndarray, min_move: float) -> np.ndarray:
    """Whether each inner sample (N-2,) of ``xy`` (N, 2) is a velocity reversal: consecutive
    displacements with a negative dot product, both longer than ``min_move``."""
    xy = np.asarray(xy, dtype=float)
    if len(xy) < 3:
        return np.zeros(0, dtype=bool)
    d = np.diff(xy, axis=0)
    n = np.hypot(*d.T)
    dot = np.einsum("ij,ij->i", d[:-1], d[1:])
    return (dot < 0) & (n[:-1] > min_move) & (n[1:] > min_move)


def motion_quality(camera: np.ndarray, dt: float, v_max: float, fov_half_angle: float,
                   a_max: float | None = None) -> MotionQuality:
    """The :class:`MotionQuality` of camera samples.

    Parameters
    ----------
    camera : ndarray, shape (N, >= 6)
        x, y, heading, phi, l, view_angle per sample (a plan's camera array).
    dt : float
        Time between samples (s).
    v_max : float
        The camera's speed bound (units/s): scales what counts as a tiny move.
    fov_half_angle : float
        Radians.
    a_max : float, optional
        The acceleration bound (units/s^2) for ``accel_over_limit``.

    Returns
    -------
    MotionQuality
    """
    camera = np.asarray(camera, dtype=float)
    n = len(camera)
    if n == 0:
        return MotionQuality()
    acc = accelerations(camera[:, :2], dt)
    rev = reversals(camera[:, :2], TINY_MOVE * v_max * dt)
    omega = np.abs(wrap_angle(np.diff(camera[:, 2]))) / dt if n > 1 else np.zeros(0)
    outer = np.abs(camera[:, 5]) > OUTER_FRACTION * fov_half_angle
    return MotionQuality(
        accel_max=float(acc.max()) if len(acc) else 0.0,
        accel_p95=float(np.percentile(acc, 95)) if len(acc) else 0.0,
        accel_over_limit=int(np.count_nonzero(acc > a_max * (1 + 1e-9))) if a_max is not None and len(acc) else 0,
        omega_max_deg=math.degrees(float(omega.max())) if len(omega) else 0.0,
        reversals_per_100=100.0 * float(np.count_nonzero(rev)) / n,
        outer_share=float(np.count_nonzero(outer)) / n,
    )
