"""The optimal tracking planner: dynamic programming over BFP's grid (``planner: "optimal"``).

The paper (section 1.1) rejects the dynamic-programming planner of LaValle et al. (1997)
as too slow for interactive use (about 20 s) and trades global optimality for the speed
of its best-first planner (BFP, sections 3-4). This module is that optimal planner, made
fast enough to be camtrack's default (40-200 ms on the bundled tours) and the reference
BFP's and the beam planner's costs are measured against.

The problem
-----------
Same grid, moves and legality as BFP (:mod:`camtrack.tracking.bfp`): nodes ``(k, i, j)`` of
the relative configuration-time space (time slice ``k``, tracking direction ``phi_i``,
view distance ``l_j``); from slice ``k`` a node moves to one of its 9 neighbours
``(i + di, j + dj)``, ``di, dj in {-1, 0, 1}``, in slice ``k + 1``. A transition is legal
iff the target node is a legal configuration (bounds, collision, occlusion; looked up in
the slice tables of the checker, the paper's section 6 lookup) and the camera's
world-frame displacement is at most ``motion.limit`` (the speed bound). The planner
minimises the spec's plan cost

    J = sum_{k=1}^{N-1} w_direction*f2(phi_k) + w_distance*f3(l_k) + w_movement*f4(|p_k - p_{k-1}|)

(:meth:`camtrack.tracking.cost.CostModel.step_cost`) over all feasible paths from the start to any
node of the last slice. The time term ``w_time * f1`` of eq. (1) only steers BFP's
search order; it is the same for every complete path and plays no part here.
Like BFP, the DP adds the cost model's movement tie-break to ``w_movement``
(:meth:`camtrack.tracking.cost.CostModel.search_pack`): of equal-cost paths the one
that moves the camera least wins, and the path's ``J`` is within
:meth:`~camtrack.tracking.cost.CostModel.tie_break_bound` of the minimum.

The dynamic programme
---------------------
Forward, slice by slice, with the cost-to-come ``C_k`` of every node (``inf`` when
unreachable)::

    C_k[i, j] = min over moves m of  C_{k-1}[i - di_m, j - dj_m] + step_cost(phi_i, l_j, d_m)
                subject to legal(k, i, j) and d_m <= limit,

where ``d_m`` is the displacement from the source's camera position to the target's. The
step cost depends only on the source and the target, so Bellman's principle holds and the
recursion is exact over the grid. Each slice is one call of the compiled step
:func:`camtrack.kernels.dp.dp_slice` over the 9 moves into every node; the legality tables
come a block of slices at a time. Backpointers are stored as ``int8`` move codes, shape
``(N, n_phi, n_l)`` (8,000 x 73 x 17 = 10 MB). The path is traced back from the cheapest
node of the last slice. Work and memory are linear in the number of time steps.

Proof rounds
------------
When the path's proof between samples forbids moves and the search runs again
(:func:`camtrack.tracking.proof.proved_search`), the slices before the earliest newly
forbidden move have the same cost-to-come as before: :class:`Resume` keeps the
cost-to-come before every block and the back pointers, and the next search restarts at
the block of that move, with the plan a search from slice 1 would give.

The start
---------
A given start ``(phi, l)`` may be off the grid; its successors are the grid nodes around
``space.nearest_index(phi, l)`` +-1, displacements measured from its true position, as
in BFP. Without one, BFP keeps every legal node of slice 0 in OPEN (cheapest first), so
the DP does the same: ``C_0 = 0`` on every legal node of slice 0 (a plan's cost excludes
sample 0) and optimality is over all paths from any legal start, the set BFP searches,
which keeps the comparison fair.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from camtrack.kernels.dp import dp_block
from camtrack.kernels.steps import Forbidden, no_forbidden
from camtrack.termination import Termination
from camtrack.tracking.problem import TrackingProblem
from camtrack.tracking.result import SearchResult, search_failure
from camtrack.tracking.space import NEIGHBOUR_OFFSETS, TrackingSpace
from camtrack.tracking.validity import REASONS, Reason, ValidityChecker, reason_counts

__all__ = ["Resume", "optimal_search"]

_DI = NEIGHBOUR_OFFSETS[:, 0]
_DJ = NEIGHBOUR_OFFSETS[:, 1]


@dataclass
class Resume:
    """What a search leaves for the next search of the same problem with more forbidden
    moves (the proof rounds of :func:`camtrack.tracking.proof.proved_search`).

    A move forbidden at step ``k`` changes the cost-to-come of slices ``k + 1`` on only, so
    the next search restarts at the block holding slice ``k + 1`` of the earliest newly
    forbidden move, from the cost-to-come saved before it; the slices before keep their
    back pointers. The plan is the one a search from slice 1 gives.

    Attributes
    ----------
    key : tuple
        What the saved state depends on (the start and the block size).
    before : list of ndarray, each shape (n_phi * n_l,)
        ``before[b]``: the cost-to-come of the slice before block ``b``.
    back : ndarray of int8, shape (N, n_phi * n_l)
    keys : ndarray of int64
        The forbidden moves the last search honoured.
    """

    key: tuple = ()
    before: list = field(default_factory=list)
    back: np.ndarray | None = None
    keys: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=np.int64))

    def first_block(self, key: tuple, forbidden: Forbidden, block: int, slice_size: int) -> int:
        """The block to restart at (0: from the start)."""
        if self.key != key or self.back is None or not np.isin(self.keys, forbidden.keys).all():
            return 0
        new = np.setdiff1d(forbidden.keys, self.keys, assume_unique=True)
        if len(new) == 0:
            return len(self.before) - 1
        k = int(new.min() // (9 * (slice_size + 1)))  # the step of the earliest new one (kernels.steps.step_key)
        return min(k // block, len(self.before) - 1)  # the block of slice k + 1: (k + 1 - 1) // block

    def begin(self, key: tuple, c_start: np.ndarray, forbidden: Forbidden, block: int) -> tuple[int, np.ndarray]:
        """Set up a search with ``forbidden`` moves: (the block it starts at, the cost-to-come
        before it). ``key`` = (start phi, start l, block, n_t, slice size); ``c_start`` is
        slice 0's cost-to-come."""
        n_t, n = key[3], key[4]
        b = self.first_block(key, forbidden, block, n)
        if b == 0:
            self.key, self.before, self.back = key, [c_start.copy()], np.zeros((n_t, n), dtype=np.int8)
        else:
            del self.before[b + 1:]
        self.keys = forbidden.keys.copy()
        return b, self.before[b].copy()


def optimal_search(
    problem: TrackingProblem,
    *,
    start: tuple[float, float] | None = None,
    deadline: float | Termination | None = None,
    progress: Callable[[float], None] | None = None,
    block: int | None = None,
    forbidden: Forbidden | None = None,
    resume: Resume | None = None,
) -> SearchResult:
    """Minimum-cost tracking path over BFP's grid, by forward dynamic programming.

    Parameters
    ----------
    problem : TrackingProblem
        Its validity checker's slice tables are used, in either legality mode.
    start : (phi, l) or None
        The initial configuration (any real values). ``None``: any legal configuration
        of slice 0 may start, as in BFP.
    deadline : float, Termination or None
        When to stop (:class:`camtrack.termination.Termination`), checked once per block of
        slices: the search ends with ``status="timeout"`` or ``"cancelled"``.
    progress : callable or None
        Called after every block of slices with the fraction done, and with 1.0 at the end.
    block : int, optional
        Slices whose legality tables are computed and whose DP steps run together (the
        termination is checked between blocks); default: about 50,000 nodes' worth, at
        most 64 slices, so a block takes a few milliseconds.
    forbidden : Forbidden, optional
        Moves not to take (:class:`camtrack.kernels.steps.Forbidden`, from
        :mod:`camtrack.tracking.proof`).
    resume : Resume, optional
        Filled by this search; the next search of the same problem given it (with more
        forbidden moves) recomputes only the blocks from the earliest newly forbidden move
        on. ``expanded`` and ``generated`` then count the work done.

    Returns
    -------
    SearchResult
        ``ok`` with the optimal path ``phi, l`` (shape (N,)); ``infeasible`` with the
        optimal path to the cheapest node of the last reachable slice and a failure at the
        first slice no legal node can be reached in; or ``timeout``. ``expanded`` counts
        reachable nodes processed, ``generated`` transitions evaluated.
    """
    if not isinstance(problem, TrackingProblem):
        raise TypeError("problem must be a TrackingProblem")
    space, checker = problem.space, problem.validity
    if block is None:
        block = max(1, min(64, 50_000 // space.slice_size))
    if block < 1:
        raise ValueError(f"block must be >= 1, got {block}")
    n_t, n_phi, n_l = space.shape
    if n_t < 1:
        raise ValueError("empty trajectory")
    if start is not None and not (np.isfinite(float(start[0])) and np.isfinite(float(start[1]))):
        raise ValueError(f"start must be finite, got {start!r}")

    # ---- the start configuration (exactly as BFP chooses it)
    n = n_phi * n_l
    c_prev, first, sx, sy, stopped = _start(problem, start)
    if stopped is not None:
        return stopped
    if n_t == 1:
        return SearchResult("ok", np.array([first[0]]), np.array([first[1]]), 0, 1)
    phi_s, l_s = (float(start[0]), float(start[1])) if start is not None else (None, None)  # None: the trace finds it

    counts = np.array([0, 1], dtype=np.int64)  # reachable nodes processed, transitions evaluated
    fb = no_forbidden() if forbidden is None else forbidden
    memo = resume if resume is not None else Resume()
    b_first, c_prev = memo.begin((phi_s, l_s, block, n_t, n), c_prev, fb, block)
    back = memo.back
    args = (problem.track, problem.limits, problem.search_costs, start is not None, sx, sy, back, counts, fb)
    stop = Termination.of(deadline)
    starts = list(range(1, n_t, block))
    k_done = starts[b_first] - 1 if b_first < len(starts) else n_t - 1  # last slice whose cost-to-come is known
    for k0 in starts[b_first:]:
        reason = stop.reason()
        if reason is not None:
            return _partial(space, reason, back, c_prev, k_done, phi_s, l_s, None, counts)
        k1 = min(k0 + block, n_t)
        reached = dp_block(k0, k1, c_prev, checker.slice_tables(k0, k1), *args)
        if reached < k1:
            rc = _reasons_at(space, checker, reached, np.isfinite(c_prev))
            return _partial(space, "infeasible", back, c_prev, reached - 1, phi_s, l_s, rc, counts)
        k_done = k1 - 1
        memo.before.append(c_prev.copy())
        if progress is not None:
            progress(k_done / (n_t - 1))
    phi, l = _trace(space, back, int(np.argmin(c_prev)), n_t - 1, phi_s, l_s)
    if progress is not None:
        progress(1.0)
    return SearchResult("ok", phi, l, int(counts[0]), int(counts[1]))


def _start(problem: TrackingProblem, start: tuple[float, float] | None):
    """Slice 0 of the DP: (cost-to-come, the first configuration (phi, l), the start's world
    position (given starts), a result when no legal start exists or None)."""
    space, checker = problem.space, problem.validity
    n_l = space.n_l
    c_prev = np.full(space.slice_size, np.inf)
    if start is not None:
        phi_s, l_s = float(start[0]), float(start[1])
        code = checker.compute(0, np.array([phi_s]), np.array([l_s]))
        if code[0] != Reason.LEGAL:
            return c_prev, None, 0.0, 0.0, _stopped(space, 0, reason_counts(code), 1)
        i_s, j_s = space.nearest_index(phi_s, l_s)
        c_prev[i_s * n_l + j_s] = 0.0
        sx, sy = (float(v) for v in space.camera_xy(0, np.array([phi_s]), np.array([l_s]))[0])
        return c_prev, (phi_s, l_s), sx, sy, None
    phi0, l0 = space.slice_configs()
    codes = checker.codes(0, phi0, l0)  # the compiled kernels (the same codes as compute, as BFP's start)
    legal = np.nonzero(codes == Reason.LEGAL)[0]
    if len(legal) == 0:
        return c_prev, None, 0.0, 0.0, _stopped(space, 0, reason_counts(codes), len(codes))
    best = int(legal[np.argmin(problem.cost.node_cost(0, phi0[legal], l0[legal], 0.0))])
    i_s, j_s = divmod(best, n_l)
    c_prev[legal] = 0.0  # every legal node of slice 0 may start (the plan's cost excludes sample 0)
    return c_prev, (float(space.phi[i_s]), float(space.l[j_s])), 0.0, 0.0, None


def _trace(space: TrackingSpace, back: np.ndarray, node: int, k_end: int, phi_s: float | None, l_s: float | None):
    """Follow the move codes back from node ``node`` of slice ``k_end`` to slice 0.

    Slice 0 is the given start ``(phi_s, l_s)`` (possibly off the grid) or, when those
    are None, the grid node the trace arrives at.
    """
    n_l = space.n_l
    i, j = divmod(node, n_l)
    ii = np.empty(k_end + 1, dtype=np.int64)
    jj = np.empty(k_end + 1, dtype=np.int64)
    for k in range(k_end, 0, -1):
        ii[k], jj[k] = i, j
        m = int(back[k, i * n_l + j])
        i -= int(_DI[m])
        j -= int(_DJ[m])
    ii[0], jj[0] = i, j
    phi = space.phi[ii].astype(float)
    l = space.l[jj].astype(float)
    if phi_s is not None:
        phi[0], l[0] = phi_s, l_s
    return phi, l


def _reasons_at(space: TrackingSpace, checker: ValidityChecker, k: int, reach: np.ndarray) -> dict[str, int]:
    """Rejected candidates at slice ``k``: the grid neighbours of the reachable nodes of
    slice ``k - 1`` (each counted once, under its first failing check; config-legal ones
    that no reachable source can reach within the speed bound count as ``speed``), plus
    neighbour positions off the grid as ``bounds``."""
    n_phi, n_l = space.n_phi, space.n_l
    r = np.zeros((n_phi + 2, n_l + 2), dtype=bool)
    r[1:-1, 1:-1] = reach.reshape(n_phi, n_l)
    dil = np.zeros_like(r)
    for di, dj in zip(_DI, _DJ):
        dil[1 + di : 1 + di + n_phi, 1 + dj : 1 + dj + n_l] |= r[1:-1, 1:-1]
    off_grid = int(dil.sum() - dil[1:-1, 1:-1].sum())
    cand = dil[1:-1, 1:-1].reshape(-1)
    codes = checker.slice_table(k)[cand].astype(np.int64)
    codes[codes == Reason.LEGAL] = Reason.SPEED  # legal configurations only the speed bound keeps out
    rc = reason_counts(codes)
    rc["bounds"] += off_grid
    return rc


def _stopped(space: TrackingSpace, k: int, reasons: dict[str, int], generated: int) -> SearchResult:
    """A search that could not start: no legal start configuration."""
    return SearchResult("infeasible", np.zeros(0), np.zeros(0), 0, generated,
                        search_failure(space, "infeasible", k, reasons))


def _partial(space: TrackingSpace, status: str, back: np.ndarray, c_prev: np.ndarray, k_last: int,
             phi_s: float | None, l_s: float | None, rc: dict[str, int] | None, counts: np.ndarray) -> SearchResult:
    """Optimal path to the cheapest node of slice ``k_last`` and the failure at ``k_last + 1``."""
    phi, l = _trace(space, back, int(np.argmin(c_prev)), k_last, phi_s, l_s)
    k = min(k_last + 1, space.n_t - 1)
    if rc is None:
        rc = {name: 0 for name in REASONS}
    return SearchResult(status, phi, l, int(counts[0]), int(counts[1]), search_failure(space, status, k, rc,
                                                                                     reached=k_last))
