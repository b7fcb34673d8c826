"""The tracking problem: everything a tracking planner needs, built once per plan.

Like OMPL's ``SpaceInformation`` plus its optimisation objective, a
:class:`TrackingProblem` bundles the relative configuration-time space (section 3's
(t, phi, l) grid over the target's trajectory), the validity checker (is a configuration
legal), the motion check (is a step legal), the cost model (eq. (1)) and the compiled
kernels' argument packs built from them. Planners (:func:`~camtrack.tracking.bfp.best_first_search`,
:func:`~camtrack.tracking.optimal.optimal_search`) and post-processing
(:func:`~camtrack.tracking.postprocess.smooth_path`) take the problem and nothing else of
the scene.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from camtrack.kernels.edges import EdgeGrid
from camtrack.kernels.packs import Costs, Limits, Track
from camtrack.params import Params, Weights
from camtrack.scene import Scene
from camtrack.tracking.cost import CostModel
from camtrack.tracking.space import TargetTrajectory, TrackingSpace
from camtrack.tracking.table import TableChecker
from camtrack.tracking.validity import ExactChecker, MotionChecker, ValidityChecker

__all__ = ["LEGALITY_MODES", "TrackingProblem"]

#: How legality is evaluated: on the fly (:class:`ExactChecker`) or from slice tables
#: (:class:`TableChecker`); both give identical codes.
LEGALITY_MODES = ("on_the_fly", "table")


@dataclass(frozen=True, eq=False)
class TrackingProblem:
    """One tracking problem: space, validity, motion check, cost, and the kernels' packs.

    Build it with :meth:`build`.

    Attributes
    ----------
    scene : Scene
    space : TrackingSpace
    validity : ValidityChecker
    motion : MotionChecker
    cost : CostModel
    track : Track
        Trajectory and grid for the kernels.
    search_costs : Costs
        Eq. (1)'s weights and scales for the kernels, with the searches' tie-break
        (:meth:`CostModel.search_pack`): what BFP, the DP and the path smoothing minimise.
    view_all : ndarray of int64
        Every view-blocking edge's index (the kernels narrow it per expansion).
    """

    scene: Scene
    space: TrackingSpace
    validity: ValidityChecker
    motion: MotionChecker
    cost: CostModel
    track: Track
    search_costs: Costs
    view_all: np.ndarray

    @classmethod
    def build(cls, scene: Scene, trajectory: TargetTrajectory, params: Params, weights: Weights, *,
              legality: str = "on_the_fly") -> TrackingProblem:
        """Set up the problem of tracking ``trajectory`` through ``scene``.

        Parameters
        ----------
        scene : Scene
        trajectory : TargetTrajectory
        params : Params
        weights : Weights
        legality : {"on_the_fly", "table"}

        Returns
        -------
        TrackingProblem
        """
        if legality not in LEGALITY_MODES:
            raise ValueError(f"unknown legality mode {legality!r}; use one of {', '.join(LEGALITY_MODES)}")
        space = TrackingSpace(trajectory, params)
        validity = TableChecker(scene, space) if legality == "table" else ExactChecker(scene, space)
        cost = CostModel(weights, params, space.n_t)
        view_all = np.arange(len(validity.view_grid.edges), dtype=np.int64)
        return cls(scene, space, validity, MotionChecker(space), cost, space.track(), cost.search_pack(), view_all)

    @property
    def params(self) -> Params:
        return self.space.params

    @property
    def trajectory(self) -> TargetTrajectory:
        return self.space.trajectory

    @property
    def limits(self) -> Limits:
        return self.validity.limits

    @property
    def motion_grid(self) -> EdgeGrid:
        return self.validity.motion_grid

    @property
    def view_grid(self) -> EdgeGrid:
        return self.validity.view_grid
