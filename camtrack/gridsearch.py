"""A* on an 8-connected occupancy grid (octile moves, no corner cutting).

This is the search underneath the guide's path planner: the seed paper (Li & Yu 1999,
section 4) describes "a path planning module that computes sequences of holonomic
motions for the target"; :mod:`camtrack.guide` runs this A* between consecutive tour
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
flattened, so a neighbour is ``n + offset`` with no bounds test; passability is a
``bytes`` object (indexing gives an ``int``), ``g`` and parents are Python lists, the
closed set a ``bytearray``. Heap entries are ``(f, counter, node)``; the counter
decreases, so among equal ``f`` the most recently pushed (usually the deepest) node is
expanded first, which keeps the search narrow in open areas. Stale heap entries (a node
pushed again with a better ``g``) are skipped through the closed set.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from heapq import heappop, heappush

import numpy as np

__all__ = ["GridPath", "GridSearchError", "NoPathError", "SearchTimeout", "astar_grid"]

SQRT2 = math.sqrt(2.0)
_DEADLINE_EVERY = 1024  # expansions between two clock reads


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
    n_cells = len(free)
    s = (sr + 1) * w2 + sc + 1
    t = (gr + 1) * w2 + gc + 1
    tr, tc = gr + 1, gc + 1

    inf = math.inf
    g = [inf] * n_cells
    parent = [-1] * n_cells
    closed = bytearray(n_cells)
    k2 = SQRT2 - 1.0
    sq2 = SQRT2
    # (offset, cost, index of first / second orthogonal flag that must be free)
    # flags: 0 east (+1), 1 west (-1), 2 down (+w2), 3 up (-w2)
    nbrs = (
        (1, 1.0, 0, 0),
        (-1, 1.0, 1, 1),
        (w2, 1.0, 2, 2),
        (-w2, 1.0, 3, 3),
        (w2 + 1, sq2, 0, 2),
        (w2 - 1, sq2, 1, 2),
        (-w2 + 1, sq2, 0, 3),
        (-w2 - 1, sq2, 1, 3),
    )

    def h_of(n: int) -> float:
        r, c = divmod(n, w2)
        dx = c - tc if c > tc else tc - c
        dy = r - tr if r > tr else tr - r
        return dx + k2 * dy if dx > dy else dy + k2 * dx

    g[s] = 0.0
    counter = 0
    heap: list[tuple[float, int, int]] = [(h_of(s), 0, s)]
    expanded = 0
    found = False
    monotonic = time.monotonic
    while heap:
        _, _, n = heappop(heap)
        if closed[n]:
            continue  # stale entry: n was already expanded with a better g
        if n == t:
            found = True
            break
        closed[n] = 1
        expanded += 1
        if deadline is not None and not expanded % _DEADLINE_EVERY and monotonic() > deadline:
            raise SearchTimeout(
                f"grid search from {(sr, sc)} to {(gr, gc)} passed its deadline after {expanded} expansions"
            )
        gn = g[n]
        fl = (free[n + 1], free[n - 1], free[n + w2], free[n - w2])
        for d, cost, a, b in nbrs:
            if fl[a] and fl[b]:
                m = n + d
                if free[m] and not closed[m]:
                    ng = gn + cost
                    if ng < g[m]:
                        g[m] = ng
                        parent[m] = n
                        counter -= 1
                        r, c = divmod(m, w2)
                        dx = c - tc if c > tc else tc - c
                        dy = r - tr if r > tr else tr - r
                        heappush(heap, (ng + (dx + k2 * dy if dx > dy else dy + k2 * dx), counter, m))
    if not found:
        raise NoPathError(f"goal {(gr, gc)} is not reachable from start {(sr, sc)} ({expanded} cells explored)")

    path = [t]
    n = t
    while n != s:
        n = parent[n]
        path.append(n)
    path.reverse()
    flat = np.asarray(path, dtype=np.int64)
    rows, cols = np.divmod(flat, w2)
    cells = np.stack([rows - 1, cols - 1], axis=1)
    steps = np.abs(np.diff(cells, axis=0)).sum(axis=1)
    n_diag = int(np.count_nonzero(steps == 2))
    length = (len(steps) - n_diag) + SQRT2 * n_diag
    return GridPath(cells, float(length), expanded)
