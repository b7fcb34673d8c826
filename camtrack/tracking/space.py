"""The relative configuration-time space (t, phi, l) and its grid (paper sections 3-4).

The camera's configuration is taken relative to the moving target: tracking direction
``phi`` (0 = right behind) and view distance ``l``; the view angle is locked during the
search and recovered afterwards (section 3). Time is sliced at ``dt``; each slice is a
2D grid over (phi, l).

Grid steps (section 4, its printed formulas read as intended): the maximal transition
increment is ``dp = l_max * dphi`` (a one-step turn at the longest distance moves the
camera by at most ``dp``), the view distance is split into ``n_l = ceil((l_max - l_min) /
dp)`` equal intervals (so a one-step change of ``l`` moves it by at most ``dp``), and the
time step follows from the velocity bound, ``dt = dp / v_max``, unless given.

The space owns the metric: :meth:`TrackingSpace.camera_xy` maps configurations to world
positions (:func:`camtrack.geometry.camera_positions`; the kernels' scalar twin is
:func:`camtrack.kernels.packs.camera_xy`), and a motion's length is the world-frame
displacement between them.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from camtrack.geometry import camera_positions
from camtrack.kernels.packs import Track
from camtrack.params import Params

__all__ = ["NEIGHBOUR_OFFSETS", "TargetTrajectory", "TrackingSpace"]

#: The 9 moves from a configuration into the next slice: phi and l each step -1, 0, +1.
NEIGHBOUR_OFFSETS = np.array([(di, dj) for di in (-1, 0, 1) for dj in (-1, 0, 1)], dtype=np.int64)


@dataclass(frozen=True, eq=False)
class TargetTrajectory:
    """The target's (guide's) sampled motion.

    Attributes
    ----------
    t : ndarray, shape (N,)
    xy : ndarray, shape (N, 2)
    theta : ndarray, shape (N,)
    """

    t: np.ndarray
    xy: np.ndarray
    theta: np.ndarray

    @property
    def n(self) -> int:
        return len(self.t)


class TrackingSpace:
    """The (t, phi, l) grid over a target trajectory.

    Parameters
    ----------
    trajectory : TargetTrajectory
    params : Params

    Attributes
    ----------
    phi : ndarray, shape (n_phi,)
        Grid values of the tracking direction, ``phi0 + k * dphi``, within the range.
    l : ndarray, shape (n_l,)
        Grid values of the view distance, from ``l_min`` to ``l_max``.
    """

    def __init__(self, trajectory: TargetTrajectory, params: Params) -> None:
        self.trajectory = trajectory
        self.params = params
        self.dt = params.time_step
        self.dp = params.step
        dphi = params.dphi
        half = params.phi_half_range
        k = int(math.floor(half / dphi + 1e-9))
        self.phi = params.phi0 + dphi * np.arange(-k, k + 1)
        span = params.l_max - params.l_min
        n_int = max(1, int(math.ceil(span / self.dp - 1e-9)))
        self.l = params.l_min + span * np.arange(n_int + 1) / n_int
        self.n_phi = len(self.phi)
        self.n_l = len(self.l)
        self.n_t = trajectory.n
        self.slice_size = self.n_phi * self.n_l
        # Per-slice (phi, l) of every grid node, flattened as i * n_l + j.
        self._phi_flat = np.repeat(self.phi, self.n_l)
        self._l_flat = np.tile(self.l, self.n_phi)

    @property
    def shape(self) -> tuple[int, int, int]:
        return (self.n_t, self.n_phi, self.n_l)

    @property
    def max_step(self) -> float:
        """The camera's largest legal world displacement per step, ``v_max * dt``."""
        return self.params.v_max * self.dt

    # -- indexing --------------------------------------------------------------
    def node(self, k: int, i: int, j: int) -> int:
        return (k * self.n_phi + i) * self.n_l + j

    def unravel(self, node: np.ndarray | int) -> tuple:
        k, rem = np.divmod(node, self.slice_size)
        i, j = np.divmod(rem, self.n_l)
        return k, i, j

    def nearest_index(self, phi: float, l: float) -> tuple[int, int]:
        """Grid indices nearest a (phi, l) configuration, clipped to the grid."""
        i = int(np.clip(round((phi - self.phi[0]) / self.params.dphi), 0, self.n_phi - 1))
        dl = self.l[1] - self.l[0] if self.n_l > 1 else 1.0
        j = int(np.clip(round((l - self.l[0]) / dl), 0, self.n_l - 1))
        return i, j

    def in_range(self, phi: np.ndarray, l: np.ndarray) -> np.ndarray:
        """Parameter bounds: ``|phi - phi0| <= phi_range / 2`` and ``l_min <= l <= l_max``."""
        p = self.params
        return (np.abs(phi - p.phi0) <= p.phi_half_range + 1e-12) & (l >= p.l_min - 1e-12) & (l <= p.l_max + 1e-12)

    # -- the metric ------------------------------------------------------------
    def camera_xy(self, k: np.ndarray | int, phi: np.ndarray, l: np.ndarray) -> np.ndarray:
        """World positions (n, 2) of configurations (k, phi, l); ``k`` scalar or (n,)."""
        tr = self.trajectory
        return camera_positions(tr.xy[k], tr.theta[k], phi, l)

    def slice_configs(self) -> tuple[np.ndarray, np.ndarray]:
        """(phi, l) of every node of a slice, each shape (n_phi * n_l,)."""
        return self._phi_flat, self._l_flat

    def track(self) -> Track:
        """The trajectory and the grid as the kernels' :class:`~camtrack.kernels.packs.Track`."""
        tr = self.trajectory
        return Track(tr.xy, tr.theta, self.phi, self.l)
