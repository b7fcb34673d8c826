"""The kernels' argument packs and the formulas they share, each written once.

A pack is a :class:`typing.NamedTuple` of arrays and scalars; numba passes it into compiled
code as one struct, so a kernel takes a handful of packs instead of dozens of scalars.
:class:`camtrack.tracking.TrackingProblem` builds them once per plan.

The inline helpers below are the compiled (scalar) form of formulas that the Python side
states once in numpy: :func:`camera_xy` is :func:`camtrack.geometry.camera_positions`,
:func:`in_range` is :meth:`camtrack.tracking.TrackingSpace.in_range`, and
:func:`step_cost` / :func:`node_cost` are :class:`camtrack.tracking.CostModel`'s
``step_cost`` / ``node_cost`` (eq. (1) of the paper, section 3).
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from camtrack.kernels.backend import kernel

__all__ = ["Costs", "Limits", "Track", "bearing", "camera_xy", "in_range", "move_cost", "node_cost", "step_cost",
           "view_cost"]


class Track(NamedTuple):
    """The target's sampled trajectory and the (phi, l) grid of the search.

    Attributes
    ----------
    txy : ndarray, shape (N, 2)
        Target positions per time slice.
    theta : ndarray, shape (N,)
        Target headings.
    phi : ndarray, shape (n_phi,)
        Grid tracking directions.
    l : ndarray, shape (n_l,)
        Grid view distances.
    """

    txy: np.ndarray
    theta: np.ndarray
    phi: np.ndarray
    l: np.ndarray


class Limits(NamedTuple):
    """What makes a camera configuration and a step legal (paper section 3).

    Attributes
    ----------
    bounds : ndarray, shape (4,)
        Workspace ``xmin, ymin, xmax, ymax``.
    radius : float
        Camera disc radius plus the planner's margin ``EPS``.
    width : float
        Must-see width ``s`` (figure 1).
    phi0, half : float
        Preferred tracking direction and half the allowed range (radians).
    l_min, l_max : float
        View-distance bounds.
    max_step : float
        Largest legal world-frame camera displacement per step (``v_max * dt``, less a hair).
    """

    bounds: np.ndarray
    radius: float
    width: float
    phi0: float
    half: float
    l_min: float
    l_max: float
    max_step: float


class Costs(NamedTuple):
    """Weights and normalisations of eq. (1).

    Attributes
    ----------
    w_time, w_dir, w_dist, w_mov : float
        The four weights.
    f2s, f3s, f4s : float
        Per-unit scales of f2 (per radian), f3 (per distance unit), f4 (per displacement).
    phi0, l0 : float
        Preferred tracking direction and view distance.
    """

    w_time: float
    w_dir: float
    w_dist: float
    w_mov: float
    f2s: float
    f3s: float
    f4s: float
    phi0: float
    l0: float


@kernel(cache=True, inline="always")
def bearing(theta, phi):
    """World bearing from a target heading ``theta`` to a camera at direction ``phi``
    (phi = 0 is right behind)."""
    return theta + math.pi + phi


@kernel(cache=True, inline="always")
def camera_xy(tx, ty, theta, phi, l):
    """World position of a camera at (phi, l) from a target at (tx, ty) heading ``theta``:
    :func:`bearing` ``theta + pi + phi``, distance ``l``."""
    b = bearing(theta, phi)
    return tx + l * math.cos(b), ty + l * math.sin(b)


@kernel(cache=True, inline="always")
def in_range(lim, phi, l):
    """The parameter bounds: ``|phi - phi0| <= half`` and ``l_min <= l <= l_max``."""
    return (abs(phi - lim.phi0) <= lim.half + 1e-12) and (l >= lim.l_min - 1e-12) and (l <= lim.l_max + 1e-12)


@kernel(cache=True, inline="always")
def view_cost(c, phi, l):
    """``w_direction * f2 + w_distance * f3`` of a configuration."""
    return c.w_dir * (abs(phi - c.phi0) * c.f2s) + c.w_dist * (abs(l - c.l0) * c.f3s)


@kernel(cache=True, inline="always")
def move_cost(c, disp):
    """``w_movement * f4`` of a step of world displacement ``disp``."""
    return c.w_mov * (disp * c.f4s)


@kernel(cache=True, inline="always")
def step_cost(c, phi, l, disp):
    """A sample's share of a plan's cost: ``w2*f2 + w3*f3 + w4*f4``."""
    return view_cost(c, phi, l) + move_cost(c, disp)


@kernel(cache=True, inline="always")
def node_cost(c, k, n1, phi, l, disp):
    """Eq. (1) at slice ``k`` of ``0 .. n1``: ``w1*f1 + w2*f2 + w3*f3 + w4*f4``."""
    return c.w_time * ((n1 - k) / n1) + step_cost(c, phi, l, disp)
