"""The cost terms of eq. (1), normalised as the spec defines them (each in [0, 1]).

``f = w_time*f1 + w_direction*f2 + w_distance*f3 + w_movement*f4`` with

- ``f1 = (t_end - t) / (t_end - t_start)``: time to go (the paper's ``te - t``);
- ``f2 = |phi - phi0| / (phi_range / 2)``: tracking direction away from "behind";
- ``f3 = |l - l0| / max(l0 - l_min, l_max - l0)``: view distance away from preferred;
- ``f4 = |p_k - p_{k-1}| / (v_max * dt)``: world-frame camera movement in the step.

A plan's reported cost is the sum over samples 1..N-1 of the last three terms, the figure
any two planners are compared on.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from camtrack.kernels.packs import Costs
from camtrack.params import Params, Weights

__all__ = ["CostModel"]


@dataclass(frozen=True)
class CostModel:
    """Normalised cost terms for one problem.

    Parameters
    ----------
    weights : Weights
    params : Params
    n_steps : int
        Number of samples N of the tour.
    """

    weights: Weights
    params: Params
    n_steps: int

    @property
    def f2_scale(self) -> float:
        """``1 / (phi_range / 2)``: f2 per radian (0 for a zero range)."""
        h = self.params.phi_half_range
        return 1.0 / h if h > 0 else 0.0

    @property
    def f3_scale(self) -> float:
        """``1 / max(l0 - l_min, l_max - l0)``: f3 per unit of distance."""
        p = self.params
        m = max(p.l0 - p.l_min, p.l_max - p.l0)
        return 1.0 / m if m > 0 else 0.0

    @property
    def f4_scale(self) -> float:
        """``1 / (v_max * dt)``: f4 per unit of displacement."""
        p = self.params
        return 1.0 / (p.v_max * p.time_step)

    def pack(self) -> Costs:
        """The weights and scales as the kernels' :class:`~camtrack.kernels.packs.Costs`
        (where eq. (1) is written for compiled code)."""
        w, p = self.weights, self.params
        return Costs(float(w.time), float(w.direction), float(w.distance), float(w.movement), float(self.f2_scale),
                     float(self.f3_scale), float(self.f4_scale), float(p.phi0), float(p.l0))

    def f1(self, k: np.ndarray | int) -> np.ndarray:
        n = self.n_steps - 1
        return (n - np.asarray(k, dtype=float)) / n if n > 0 else np.zeros_like(np.asarray(k, dtype=float))

    def f2(self, phi: np.ndarray) -> np.ndarray:
        return np.abs(np.asarray(phi) - self.params.phi0) * self.f2_scale

    def f3(self, l: np.ndarray) -> np.ndarray:
        return np.abs(np.asarray(l) - self.params.l0) * self.f3_scale

    def f4(self, displacement: np.ndarray) -> np.ndarray:
        return np.asarray(displacement) * self.f4_scale

    def step_cost(self, phi: np.ndarray, l: np.ndarray, displacement: np.ndarray) -> np.ndarray:
        """``w2*f2 + w3*f3 + w4*f4`` of samples: the per-sample part of a plan's cost."""
        w = self.weights
        return w.direction * self.f2(phi) + w.distance * self.f3(l) + w.movement * self.f4(displacement)

    def node_cost(self, k: np.ndarray | int, phi: np.ndarray, l: np.ndarray, displacement: np.ndarray) -> np.ndarray:
        """Eq. (1): ``w1*f1 + w2*f2 + w3*f3 + w4*f4``."""
        return self.weights.time * self.f1(k) + self.step_cost(phi, l, displacement)

    def path_cost(self, phi: np.ndarray, l: np.ndarray, cam_xy: np.ndarray) -> float:
        """The plan's cost: sum over samples 1..N-1 of :meth:`step_cost`.

        Parameters
        ----------
        phi, l : ndarray, shape (N,)
        cam_xy : ndarray, shape (N, 2)
        """
        if len(phi) < 2:
            return 0.0
        disp = np.hypot(*(np.diff(cam_xy, axis=0).T))
        return float(np.sum(self.step_cost(phi[1:], l[1:], disp)))
