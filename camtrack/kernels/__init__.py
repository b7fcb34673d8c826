"""Compiled kernels: legality of configurations on exact edge geometry, BFP's search loop,
the optimal planner's DP step, section 3's smoothing step and the guide's A*.

Modules by purpose: :mod:`~camtrack.kernels.packs` (argument packs and the shared inline
formulas), :mod:`~camtrack.kernels.edges` (edge grids, reason codes, classification),
:mod:`~camtrack.kernels.bfp`, :mod:`~camtrack.kernels.dp`, :mod:`~camtrack.kernels.smooth`,
:mod:`~camtrack.kernels.guide`, :mod:`~camtrack.kernels.raster`, :mod:`~camtrack.kernels.steps`,
:mod:`~camtrack.kernels.hulls`, :mod:`~camtrack.kernels.relax`. They are numba's nopython
Python; :mod:`~camtrack.kernels.backend` runs them compiled ahead of time
(:mod:`~camtrack.build_kernels`, ``make kernels``) or under numba's JIT. The long ones
release the GIL (``nogil``), so the service keeps answering while a plan runs.
"""

from camtrack.kernels.edges import AMBIGUOUS, DELTA, N_REASONS, REASON_NAMES, EdgeGrid
from camtrack.kernels.packs import Costs, Limits, Track

__all__ = ["AMBIGUOUS", "DELTA", "N_REASONS", "REASON_NAMES", "Costs", "EdgeGrid", "Limits", "Track"]
