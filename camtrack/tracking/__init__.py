"""The camera's tracking motion (paper sections 2-4): the relative configuration-time space,
legality, cost, the problem bundle, the planners and post-processing.

- :mod:`~camtrack.tracking.space`: the (t, phi, l) grid and its metric;
- :mod:`~camtrack.tracking.validity`: is a configuration legal (:class:`ExactChecker`), is
  a step legal (:class:`MotionChecker`); :mod:`~camtrack.tracking.table`: the same from slice
  tables (:class:`TableChecker`);
- :mod:`~camtrack.tracking.cost`: eq. (1);
- :mod:`~camtrack.tracking.problem`: :class:`TrackingProblem`, all of it built once per plan;
- :mod:`~camtrack.tracking.bfp` (the paper's best-first planner),
  :mod:`~camtrack.tracking.optimal` (the dynamic-programming optimum) and
  :mod:`~camtrack.tracking.beam` (that DP in a band, the default), all returning a
  :class:`SearchResult` (:mod:`~camtrack.tracking.result`);
- :mod:`~camtrack.tracking.proof`: the lazy proof of a found path between samples (failing
  moves forbidden, the search run again; :func:`camtrack.planner.track` runs it);
- :mod:`~camtrack.tracking.postprocess`: smoothing and the view-angle pass (section 3).
"""

from camtrack.tracking.beam import BeamOptions, BeamResult, beam_search
from camtrack.tracking.bfp import QUEUES, best_first_search
from camtrack.tracking.cost import CostModel
from camtrack.tracking.optimal import Resume, optimal_search
from camtrack.tracking.postprocess import smooth_path, view_angles
from camtrack.tracking.problem import LEGALITY_MODES, TrackingProblem
from camtrack.tracking.result import SearchFailure, SearchResult, failure_message
from camtrack.tracking.space import NEIGHBOUR_OFFSETS, TargetTrajectory, TrackingSpace
from camtrack.tracking.table import SliceLegality, TableChecker
from camtrack.tracking.validity import REASONS, ExactChecker, MotionChecker, Reason, ValidityChecker, reason_counts

__all__ = [
    "LEGALITY_MODES",
    "NEIGHBOUR_OFFSETS",
    "QUEUES",
    "REASONS",
    "BeamOptions",
    "BeamResult",
    "CostModel",
    "ExactChecker",
    "MotionChecker",
    "Reason",
    "Resume",
    "SearchFailure",
    "SearchResult",
    "SliceLegality",
    "TableChecker",
    "TargetTrajectory",
    "TrackingProblem",
    "TrackingSpace",
    "ValidityChecker",
    "beam_search",
    "best_first_search",
    "failure_message",
    "optimal_search",
    "reason_counts",
    "smooth_path",
    "view_angles",
]
