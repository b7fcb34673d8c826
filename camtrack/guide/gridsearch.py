"""A* on an 8-connected occupancy grid (octile moves, no corner cutting).

This is the search underneath the guide's path planner: the seed paper (Li & Yu 1999,
section 4) describes "a path planning module that computes sequences of holonomic
motions for the target"; :mod:`camtrack.guide.route` runs this A* between consecutive tour
waypoints on a workspace grid and then straightens the result with exact geometry.

Moves and costs follow the MovingAI benchmark convention (Sturtevant 2012), so the
``.scen`` optimal lengths are a test oracle:

* 8-connected: orthogonal moves cost 1, diagonal moves cost ``sqrt(2)``;
* no corner cutting: a diagonal move needs both orthogonal neighbours it passes
  between to be passable;
* the heuristic is the octile distance ``max(dx, dy) + (sqrt(2) - 1) * min(dx, dy)``,
  admissible and consistent for these costs, so the first time the goal is popped its
  cost is optimal.

Implementation notes (speed): the grid is padded with a one-cell blocked border and
flattened, so a neighbour is ``n + offset`` with no bounds test. The search loop is a
compiled kernel (:mod:`camtrack.kernels.astar`; ~0.1 us per expansion against ~2 us in
plain Python), while input checks and typed errors stay here. Heap entries are ``(f, counter, node)``; the
counter decreases, so among equal ``f`` the most recently pushed (usually the deepest)
node is expanded first, which keeps the search narrow in open areas. Stale heap entries
(a node pushed again with a better ``g``) are skipped through the closed set. A deadline
becomes an expansion budget at a generous speed bound.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np

from camtrack.kernels.astar import astar_kernel, trace_kernel

__all__ = ["GridPath", "GridSearchError", "NoPathError", "SearchTimeout", "astar_grid"]

SQRT2 = math.sqrt(2.0)


class GridSearchError(ValueError):
    """Bad input to a grid search (grid, start or goal)."""


class NoPathError(GridSearchError):
    """The goal cannot be reached from the start."""


class SearchTimeout(GridSearchError):
    """The search ran past its ``deadline`` (a :func:`time.monotonic` value)."""


@dataclass(frozen=True, eq=False)
class GridPath:
    """An optimal grid path.

    Attributes
    ----------
    cells : ndarray of int, shape (k, 2)
        ``(row, col)`` of every cell from the start to the goal inclusive; consecutive
        cells are 8-neighbours. ``k == 1`` when start and goal coincide.
    length : float
        Path cost: ``n_orthogonal + sqrt(2) * n_diagonal``.
    expanded : int
        Number of nodes expanded (closed) by the search.
    """

    cells: np.ndarray
    length: float
    expanded: int


def _check_grid(passable: object) -> np.ndarray:
    if not isinstance(passable, np.ndarray):
        raise GridSearchError(f"passable must be a numpy array, got {type(passable).__name__}")
    if passable.ndim != 2:
        raise GridSearchError(f"passable must be 2-D (H, W), got shape {passable.shape}")
    if passable.shape[0] < 1 or passable.shape[1] < 1:
        raise GridSearchError(f"passable is empty, shape {passable.shape}")
    if passable.dtype != np.bool_:
        raise GridSearchError(f"passable must be a bool array, got dtype {passable.dtype}")
    return passable


def _check_cell(cell: object, grid: np.ndarray, name: str) -> tuple[int, int]:
    try:
        r, c = cell  # type: ignore[misc]
    except (TypeError, ValueError):
        raise GridSearchError(f"{name} must be a (row, col) pair, got {cell!r}") from None
    for v in (r, c):
        if isinstance(v, (bool, np.bool_)) or not isinstance(v, (int, np.integer)):
            raise GridSearchError(f"{name} must hold integers, got {cell!r}")
    r, c = int(r), int(c)
    h, w = grid.shape
    if not (0 <= r < h and 0 <= c < w):
        raise GridSearchError(f"{name} {(r, c)} lies outside the grid of {h} rows x {w} columns")
    if not grid[r, c]:
        raise GridSearchError(f"{name} {(r, c)} is not passable")
    return r, c


def astar_grid(
    passable: np.ndarray,
    start: tuple[int, int],
    goal: tuple[int, int],
    *,
    deadline: float | None = None,
) -> GridPath:
    """Shortest 8-connected path on a grid, octile costs, no corner cutting.

    Parameters
    ----------
    passable : ndarray of bool, shape (H, W)
        True where a cell may be entered.
    start, goal : (int, int)
        ``(row, col)`` cells; both must be passable.
    deadline : float, optional
        A :func:`time.monotonic` value; the search raises :class:`SearchTimeout` once
        the clock passes it (checked every 1024 expansions).

    Returns
    -------
    GridPath
        The cells from ``start`` to ``goal`` inclusive, the optimal length and the
        number of expansions.

    Raises
    ------
    GridSearchError
        For a grid that is not a 2-D bool array, or a start / goal that is not an
        in-bounds passable cell.
    NoPathError
        When ``goal`` is not reachable from ``start``.
    SearchTimeout
        When ``deadline`` passes.
    """
    grid = _check_grid(passable)
    sr, sc = _check_cell(start, grid, "start")
    gr, gc = _check_cell(goal, grid, "goal")
    if (sr, sc) == (gr, gc):
        return GridPath(np.array([[sr, sc]], dtype=np.int64), 0.0, 0)

    h, w = grid.shape
    w2 = w + 2
    padded = np.zeros((h + 2, w2), dtype=np.uint8)
    padded[1:-1, 1:-1] = grid
    free = padded.tobytes()
    s = (sr + 1) * w2 + sc + 1
    t = (gr + 1) * w2 + gc + 1
    tr, tc = gr + 1, gc + 1

    budget = -1
    if deadline is not None:
        left = deadline - time.monotonic()
        if left <= 0:
            raise SearchTimeout(f"grid search from {(sr, sc)} to {(gr, gc)} started past its deadline")
        budget = max(1024, int(left * _EXPANSIONS_PER_S))
    status, expanded, parent = astar_kernel(np.frombuffer(free, dtype=np.uint8), w2, s, t, tr, tc, budget)
    if status == 2:
        raise SearchTimeout(
            f"grid search from {(sr, sc)} to {(gr, gc)} passed its deadline after {expanded} expansions"
        )
    if status == 0:
        raise NoPathError(f"goal {(gr, gc)} is not reachable from start {(sr, sc)} ({expanded} cells explored)")

    flat = trace_kernel(parent, s, t)
    rows, cols = np.divmod(flat, w2)
    cells = np.stack([rows - 1, cols - 1], axis=1)
    steps = np.abs(np.diff(cells, axis=0)).sum(axis=1)
    n_diag = int(np.count_nonzero(steps == 2))
    length = (len(steps) - n_diag) + SQRT2 * n_diag
    return GridPath(cells, float(length), expanded)


#: A generous bound on the kernel's speed, to turn a deadline into an expansion budget.
_EXPANSIONS_PER_S = 50e6
