"""The cost terms of eq. (1), normalised as the spec defines them (each in [0, 1]).

``f = w_time*f1 + w_direction*f2 + w_distance*f3 + w_movement*f4`` with

- ``f1 = (t_end - t) / (t_end - t_start)``: time to go (the paper's ``te - t``);
- ``f2 = |phi - phi0| / (phi_range / 2)``: tracking direction away from "behind";
- ``f3 = |l - l0| / max(l0 - l_min, l_max - l0)``: view distance away from preferred;
- ``f4 = |p_k - p_{k-1}| / (v_max * dt)``: world-frame camera movement in the step.

A plan's reported cost is the sum over samples 1..N-1 of the last three terms, the figure
any two planners are compared on.

The searches minimise that cost plus a tie-break: a movement weight of
:data:`TIE_BREAK` times the largest viewing weight (:meth:`CostModel.search_pack`). Under a
weighting that leaves a coordinate free (the paper's (b) ignores the direction, (c) the
distance), many paths cost exactly the same, and without it the search picks among them
by the order of its moves: a camera that jitters between equal-cost directions, which no
smoothing can prove away in a small room. With it, of equal-cost paths the one that moves
the camera least wins, and a plan's cost exceeds the minimum by at most
:meth:`CostModel.tie_break_bound` (``TIE_BREAK * max weight * (N - 1)``, f4 being at most 1
on a legal step).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from camtrack.kernels.packs import Costs
from camtrack.params import Params, Weights

__all__ = ["TIE_BREAK", "CostModel"]

#: The searches' movement weight, as a fraction of the largest viewing weight.
TIE_BREAK = 1e-6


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

    @property
    def tie_movement(self) -> float:
        """The searches' extra movement weight: :data:`TIE_BREAK` times the largest of the
        direction, distance and movement weights."""
        w = self.weights
        return TIE_BREAK * max(float(w.direction), float(w.distance), float(w.movement))

    def tie_break_bound(self) -> float:
        """How much more than the minimum a search's path may cost because of the tie-break:
        ``tie_movement * (N - 1)``."""
        return self.tie_movement * max(self.n_steps - 1, 0)

    def search_pack(self) -> Costs:
        """The weights and scales as the kernels' :class:`~camtrack.kernels.packs.Costs`
        (where eq. (1) is written for compiled code), the tie-break's movement weight
        added: what the searches minimise."""
        w, p = self.weights, self.params
        return Costs(float(w.time), float(w.direction), float(w.distance), float(w.movement) + self.tie_movement,
                     float(self.f2_scale), float(self.f3_scale), float(self.f4_scale), float(p.phi0), float(p.l0))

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

    def search_step_cost(self, phi: np.ndarray, l: np.ndarray, displacement: np.ndarray) -> np.ndarray:
        """:meth:`step_cost` with the tie-break's movement term: what the searches and the
        path smoothing compare (as :meth:`search_pack` does in compiled code)."""
        return self.step_cost(phi, l, displacement) + self.tie_movement * self.f4(displacement)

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
