"""The camera's tracking motion: the paper's best-first planner (BFP, sections 3-4).

The search runs in the relative configuration-time space (t, phi, l) with the view angle
locked (it is recovered by :func:`camtrack.tracking.postprocess.view_angles`). From a configuration
at slice k the 9 neighbours at slice k+1 are phi and l each stepped by -1, 0 or +1
(:data:`camtrack.tracking.space.NEIGHBOUR_OFFSETS`). Configurations are marked visited when they
are generated (figure 2); only legal ones enter OPEN, and the first legal configuration
generated in the last time slice ends the search.

One refinement keeps the search complete over the grid: the checks of the step itself
depend on the parent -- the speed bound (the paper sized its grid so that it never fails;
with the guide's own motion added it can), the view distance between the samples (never
below ``l_min``, :func:`camtrack.kernels.steps.distance_dips`) and the moves
:mod:`camtrack.tracking.proof` forbade -- so a candidate rejected *only* for its step is
not marked visited and another parent may still reach it. Every other reason is a property
of the configuration alone.

OPEN is section 4's two-level list by default: one bucket per time index, a binary heap
inside each, and FIRST takes the cheapest configuration of the deepest non-empty bucket.
Under it the time term ``w_time * f1`` is constant within a bucket and so cannot change the
order: the search dives toward the last slice and backs up only when stuck, which is what
makes it fast. ``queue="single"`` orders one heap on the full eq. (1) cost instead, so the
time weight trades depth against the viewing terms, at the price of more expansions. Heap
entries carry a tie-breaking counter so equal costs pop in insertion order. The costs
include the cost model's movement tie-break
(:meth:`camtrack.tracking.cost.CostModel.search_pack`), so that under a weighting that
leaves phi or l free the cheaper of two equal-cost configurations is the one the camera
reaches with less movement.

The loop itself runs compiled (:func:`camtrack.kernels.bfp.bfp_kernel`) over a persistent OPEN
heap; it hands back to Python to decide configurations at a decision boundary exactly
(shapely), and every few thousand expansions for the deadline and progress.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from camtrack.kernels.bfp import (BFP_EMPTY, BFP_NEEDS, BFP_PAUSED, SearchOutput, SearchState, bfp_kernel, heap_fill,
                                  new_heap)
from camtrack.kernels.edges import N_REASONS
from camtrack.kernels.steps import Forbidden, no_forbidden
from camtrack.termination import Termination
from camtrack.tracking.problem import TrackingProblem
from camtrack.tracking.result import SearchResult, search_failure
from camtrack.tracking.space import TrackingSpace
from camtrack.tracking.validity import REASONS, Reason, reason_counts

__all__ = ["QUEUES", "best_first_search"]

#: OPEN lists: section 4's two-level list, or one heap on eq. (1).
QUEUES = ("two_level", "single")
#: Expansions per call into the compiled search, between deadline and progress checks.
CHUNK = 4096

_START = -1  # a given (possibly off-grid) start configuration
_ROOT = -2  # the parent of the first configuration of a path


def best_first_search(
    problem: TrackingProblem,
    *,
    start: tuple[float, float] | None = None,
    queue: str = "two_level",
    deadline: float | Termination | None = None,
    progress: Callable[[float], None] | None = None,
    forbidden: Forbidden | None = None,
    max_expanded: int | None = None,
) -> SearchResult:
    """BFP (figure 2) over the problem's space.

    Parameters
    ----------
    problem : TrackingProblem
    start : (phi, l) or None
        The initial configuration (any real values, on the grid or not). ``None`` starts
        from every legal configuration of the first slice, cheapest first.
    queue : {"two_level", "single"}
    deadline : float, Termination or None
        Past its deadline the search ends ``"timeout"``, once cancelled ``"cancelled"``.
    progress : callable or None
        Called now and then with the fraction of time slices reached.
    forbidden : Forbidden, optional
        Moves not to take (:class:`camtrack.kernels.steps.Forbidden`, :mod:`camtrack.tracking.proof`'s).
    max_expanded : int, optional
        Stop as at a deadline past this many expansions (every :data:`CHUNK`): same answer on any machine.

    Returns
    -------
    SearchResult
    """
    if queue not in QUEUES:
        raise ValueError(f"unknown queue {queue!r}")
    space, checker = problem.space, problem.validity
    n_t = space.n_t
    if n_t < 1:
        raise ValueError("empty trajectory")
    ss = space.slice_size
    heap = new_heap()
    two_level = queue == "two_level"
    visited = np.zeros(n_t * ss, dtype=np.bool_)
    parent = np.full(n_t * ss, _ROOT, dtype=np.int32)
    cam0x = np.zeros(ss)
    cam0y = np.zeros(ss)
    if start is not None:
        phi_s, l_s = float(start[0]), float(start[1])
        code = checker.compute(0, np.array([phi_s]), np.array([l_s]))
        if code[0] != Reason.LEGAL:
            return _stopped(space, "infeasible", 0, reason_counts(code), 0, 1)
        i_s, j_s = space.nearest_index(phi_s, l_s)
        sx, sy = (float(v) for v in space.camera_xy(0, np.array([phi_s]), np.array([l_s]))[0])
        heap = heap_fill(heap, two_level, 0, np.zeros(1), np.array([_START], dtype=np.int64))  # (0, 0, 0, _START)
        first_node = _START
        generated = 1
    else:
        # Section 3 starts from one configuration q_i; without one we take the cheapest
        # legal configuration of the first slice, and keep the others in OPEN so that the
        # search stays complete over the grid if that start leads nowhere.
        phi_s = l_s = float("nan")
        i_s = j_s = 0
        sx = sy = 0.0
        phi0, l0 = space.slice_configs()
        codes = checker.codes(0, phi0, l0)
        legal = np.nonzero(codes == Reason.LEGAL)[0]
        if len(legal) == 0:
            return _stopped(space, "infeasible", 0, reason_counts(codes), 0, len(codes))
        visited[:ss] = True
        c0 = problem.cost.node_cost(0, phi0[legal], l0[legal], 0.0)
        xy0 = space.camera_xy(0, phi0[legal], l0[legal])
        cam0x[legal], cam0y[legal] = xy0[:, 0], xy0[:, 1]
        heap = heap_fill(heap, two_level, 0, c0, legal.astype(np.int64))
        first_node = int(legal[int(np.argmin(c0))])
        generated = len(codes)
    if n_t == 1:
        phi, l = _trace(space, parent, first_node, phi_s, l_s)
        return SearchResult("ok", phi, l, 0, generated)

    tables = checker.slice_tables(0, n_t) if checker.tabulated else np.zeros((1, 1), dtype=np.uint8)
    state = SearchState(visited, parent, np.full(n_t * ss, 255, dtype=np.uint8), tables, bool(checker.tabulated),
                        cam0x, cam0y, int(i_s), int(j_s), float(sx), float(sy),
                        no_forbidden() if forbidden is None else forbidden)
    out = SearchOutput(np.zeros((n_t, N_REASONS), dtype=np.int64), np.array([int(heap.size[0]), 0, generated], dtype=np.int64),
                       np.array([0.0, float(first_node), float("inf")]), np.zeros(10, dtype=np.int64))
    status, goal, stopped = _run(problem, heap, two_level, state, out, Termination.of(deadline), progress,
                                 max_expanded)
    expanded, generated = int(out.counters[1]), int(out.counters[2])
    checker.counts.evaluated += generated
    deepest_k, deepest_node = int(out.deepest[0]), int(out.deepest[1])
    if stopped is not None or status == BFP_EMPTY:
        phi, l = _trace(space, parent, deepest_node, phi_s, l_s)
        k = min(deepest_k + 1, n_t - 1)
        rc = {name: int(out.reasons[k, Reason[name.upper()]]) for name in REASONS}
        status_name = stopped or "infeasible"
        return SearchResult(status_name, phi, l, expanded, generated,
                            search_failure(space, status_name, k, rc, reached=deepest_k))
    phi, l = _trace(space, parent, int(goal), phi_s, l_s)
    if progress is not None:
        progress(1.0)
    return SearchResult("ok", phi, l, expanded, generated)


def _run(problem: TrackingProblem, heap, two_level: bool, state: SearchState, out: SearchOutput,
         stop: Termination, progress: Callable[[float], None] | None, max_expanded: int | None
         ) -> tuple[int, int, str | None]:
    """Drive the compiled loop in chunks: (kernel status, goal node, why it was stopped or None)."""
    space, checker = problem.space, problem.validity
    args = (problem.track, problem.limits, problem.search_costs, problem.motion_grid, problem.view_grid,
            problem.view_all, state, out)
    while True:
        reason = stop.reason()
        if reason is None and max_expanded is not None and out.counters[1] >= max_expanded:
            reason = "timeout"
        if reason is not None:
            return BFP_EMPTY, -1, reason
        status, goal, heap = bfp_kernel(heap, two_level, CHUNK, *args)
        if status == BFP_NEEDS:  # configurations at a decision boundary: decide them exactly
            nodes = out.need[1 : out.need[0] + 1].copy()
            kk, ii, jj = space.unravel(nodes)
            state.forced[nodes] = checker.compute(kk, space.phi[ii], space.l[jj])
            checker.counts.ambiguous += len(nodes)
            continue
        if status == BFP_PAUSED:  # the termination is checked at the top of the loop
            if progress is not None:
                progress((int(out.deepest[0]) + 1) / space.n_t)
            continue
        return status, goal, None


def _trace(space: TrackingSpace, parent: np.ndarray, node: int, phi_s: float, l_s: float) -> tuple[np.ndarray, np.ndarray]:
    """Follow parents back to the first configuration; returns (phi, l) from the start on."""
    chain = []
    while node != _ROOT:
        chain.append(node)
        if node == _START:
            break
        node = int(parent[node])
    chain.reverse()
    head_phi: list[float] = []
    head_l: list[float] = []
    if chain and chain[0] == _START:
        chain = chain[1:]
        head_phi, head_l = [phi_s], [l_s]
    ids = np.asarray(chain, dtype=np.int64)
    _, i, j = space.unravel(ids)
    return np.concatenate([head_phi, space.phi[i]]), np.concatenate([head_l, space.l[j]])


def _stopped(space: TrackingSpace, status: str, k: int, reasons: dict[str, int], expanded: int,
             generated: int) -> SearchResult:
    """A search that could not start: no path at all, the failure at slice ``k``."""
    return SearchResult(status, np.zeros(0), np.zeros(0), expanded, generated, search_failure(space, status, k, reasons))
