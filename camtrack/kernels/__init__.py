"""Compiled (numba) kernels: legality of configurations on exact edge geometry, BFP's search
loop, the optimal planner's DP step, section 3's smoothing step and the guide's A*.

Modules by purpose: :mod:`~camtrack.kernels.packs` (argument packs and the shared inline
formulas), :mod:`~camtrack.kernels.edges` (edge grids, reason codes, classification),
:mod:`~camtrack.kernels.bfp`, :mod:`~camtrack.kernels.dp`, :mod:`~camtrack.kernels.smooth`,
:mod:`~camtrack.kernels.astar`. The kernels release the GIL (``nogil``), so the service keeps
answering while a plan runs; numba caches them on disk (``cache=True``).
"""

from camtrack.kernels.edges import AMBIGUOUS, DELTA, N_REASONS, REASON_NAMES, EdgeGrid
from camtrack.kernels.packs import Costs, Limits, Track

__all__ = ["AMBIGUOUS", "DELTA", "N_REASONS", "REASON_NAMES", "Costs", "EdgeGrid", "Limits", "Track"]
