"""The camera's tracking motion: the paper's best-first planner (BFP, sections 3-4).

The search runs in the relative configuration-time space (t, phi, l) with the view angle
locked (it is recovered by :func:`camtrack.postprocess.view_angles`). From a configuration
at slice k the 9 neighbours at slice k+1 are phi and l each stepped by -1, 0 or +1
(:data:`camtrack.space.NEIGHBOUR_OFFSETS`). Configurations are marked visited when they
are generated (figure 2); only legal ones enter OPEN, and the first legal configuration
generated in the last time slice ends the search.

One refinement keeps the search complete over the grid: the speed check depends on the
parent (the paper sized its grid so that it never fails; with the guide's own motion added
it can), so a candidate rejected *only* for speed is not marked visited and another parent
may still reach it. Every other reason is a property of the configuration alone.

OPEN is section 4's two-level list by default: one bucket per time index, a binary heap
inside each, and FIRST takes the cheapest configuration of the deepest non-empty bucket.
Under it the time term ``w_time * f1`` is constant within a bucket and so cannot change the
order: the search dives toward the last slice and backs up only when stuck, which is what
makes it fast. ``queue="single"`` orders one heap on the full eq. (1) cost instead, so the
time weight trades depth against the viewing terms: slower, but the viewing weights win
more often. Heap entries carry a tie-breaking counter so equal costs pop in insertion order.

The loop itself runs compiled (:func:`camtrack.kernels.bfp_kernel`) over a persistent OPEN
heap; it hands back to Python to decide configurations at a decision boundary exactly
(shapely), and every few thousand expansions for the deadline and progress.
"""

from __future__ import annotations

import heapq
import itertools
import time
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from camtrack.cost import CostModel
from camtrack.geometry import EPS as _EPS
from camtrack.space import TrackingSpace
from camtrack.validity import REASONS, MotionChecker, Reason, ValidityChecker

__all__ = ["SearchFailure", "SearchResult", "SingleQueue", "TwoLevelQueue", "best_first_search", "reason_counts"]

_START = -1  # a given (possibly off-grid) start configuration
_ROOT = -2  # the parent of the first configuration of a path


@dataclass(frozen=True)
class SearchFailure:
    """Where and why a search ran out.

    Attributes
    ----------
    time_index : int
        The first time slice that no legal configuration reached.
    t : float
    reasons : dict
        Rejected candidates at that slice per reason (bounds, collision, occlusion, speed),
        each candidate counted once under the first check it failed.
    message : str
    """

    time_index: int
    t: float
    reasons: dict[str, int]
    message: str

    def to_dict(self) -> dict:
        return {"time_index": self.time_index, "t": self.t, "reasons": dict(self.reasons), "message": self.message}


@dataclass(frozen=True)
class SearchResult:
    """Outcome of a tracking search.

    Attributes
    ----------
    status : {"ok", "infeasible", "timeout"}
    phi, l : ndarray, shape (M,)
        The path (M = N when ok) or the longest feasible prefix found.
    expanded, generated : int
    failure : SearchFailure or None
    """

    status: str
    phi: np.ndarray
    l: np.ndarray
    expanded: int
    generated: int
    failure: SearchFailure | None = None
    extra: dict = field(default_factory=dict)


class TwoLevelQueue:
    """Section 4's OPEN list: one binary heap per time index; FIRST takes the cheapest
    entry of the deepest non-empty bucket. Ties pop in insertion order (a counter).

    It is kept as one heap on :func:`camtrack.kernels.queue_key` ``(-k, f)`` plus the
    counter, the same keys the compiled search orders its OPEN heap by.
    """

    two_level = True

    def __init__(self, n_slices: int = 0) -> None:
        self._heap: list = []
        self._counter = itertools.count()

    def __len__(self) -> int:
        return len(self._heap)

    def push(self, k: int, f: float, node: int) -> None:
        from camtrack.kernels import queue_key

        heapq.heappush(self._heap, (*queue_key(self.two_level, k, f), next(self._counter), node, k))

    def pop(self) -> tuple[int, float, int]:
        """Remove and return ``(k, f, node)``; raises IndexError when empty."""
        if not self._heap:
            raise IndexError("pop from an empty queue")
        key1, key2, _, node, k = heapq.heappop(self._heap)
        return k, (key2 if self.two_level else key1), node


class SingleQueue(TwoLevelQueue):
    """One binary heap on the full eq. (1) cost ``(f, 0)``; ties pop in insertion order."""

    two_level = False


def reason_counts(codes: np.ndarray) -> dict[str, int]:
    """Count reason codes into ``{"collision": .., "occlusion": .., "speed": .., "bounds": ..}``."""
    c = np.bincount(np.asarray(codes, dtype=np.int64), minlength=5)
    return {name: int(c[Reason[name.upper()]]) for name in REASONS}


def failure_message(time_index: int, t: float, reasons: dict[str, int]) -> str:
    total = sum(reasons.values())
    if total == 0:
        return f"the search ran out at time step {time_index} (t = {t:.2f} s): no candidate configuration was left"
    parts = [f"{n} {name}" for name, n in sorted(reasons.items(), key=lambda kv: -kv[1]) if n]
    main = max(reasons, key=reasons.get)
    why = {
        "collision": "the camera would hit an obstacle",
        "occlusion": "an obstacle would hide the guide",
        "speed": "the camera would have to move faster than v_max",
        "bounds": "the camera would leave the workspace or its distance/direction range",
    }[main]
    return (f"no legal camera configuration at time step {time_index} (t = {t:.2f} s): mostly because {why} "
            f"({', '.join(parts)} of {total} candidates rejected)")


def best_first_search(
    space: TrackingSpace,
    checker: ValidityChecker,
    motion: MotionChecker,
    cost: CostModel,
    *,
    start: tuple[float, float] | None = None,
    queue: str = "two_level",
    deadline: float | None = None,
    progress: Callable[[float], None] | None = None,
) -> SearchResult:
    """BFP (figure 2) over ``space``.

    Parameters
    ----------
    space, checker, motion, cost
        The grid, the configuration validity checker, the step (speed) check and eq. (1).
    start : (phi, l) or None
        The initial configuration (any real values, on the grid or not). ``None`` takes the
        cheapest legal configuration of the first slice.
    queue : {"two_level", "single"}
    deadline : float or None
        ``time.monotonic()`` value after which the search stops with ``status="timeout"``.
    progress : callable or None
        Called now and then with the fraction of time slices reached.

    Returns
    -------
    SearchResult
    """
    if queue not in ("two_level", "single"):
        raise ValueError(f"unknown queue {queue!r}")
    n_t, n_phi, n_l = space.shape
    if n_t < 1:
        raise ValueError("empty trajectory")
    ss = space.slice_size
    reasons = np.zeros((n_t, 5), dtype=np.int64)

    # ---- the start: a given configuration, or every legal one of the first slice
    from numba import types
    from numba.typed import List

    from camtrack import kernels as K

    heap = List.empty_list(types.Tuple((types.float64, types.float64, types.int64, types.int64)))
    two_level = queue == "two_level"
    visited = np.zeros(n_t * ss, dtype=np.bool_)
    parent = np.full(n_t * ss, _ROOT, dtype=np.int32)
    cam0x = np.zeros(ss)
    cam0y = np.zeros(ss)
    if start is not None:
        phi_s, l_s = float(start[0]), float(start[1])
        code = checker.compute(0, np.array([phi_s]), np.array([l_s]))
        if code[0] != Reason.LEGAL:
            return _infeasible(space, 0, reason_counts(code), [], [], 0, 1)
        i_s, j_s = space.nearest_index(phi_s, l_s)
        sxy = space.camera_xy(0, np.array([phi_s]), np.array([l_s]))[0]
        sx, sy = float(sxy[0]), float(sxy[1])
        heap.append((0.0, 0.0, 0, _START))  # queue_key(., 0, 0.0) for either queue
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
        codes = checker.fast(0, phi0, l0)  # the exact codes (shapely within DELTA of a boundary)
        legal = np.nonzero(codes == Reason.LEGAL)[0]
        if len(legal) == 0:
            return _infeasible(space, 0, reason_counts(codes), [], [], 0, len(codes))
        visited[:ss] = True
        c0 = cost.node_cost(0, phi0[legal], l0[legal], 0.0)
        xy0 = space.camera_xy(0, phi0[legal], l0[legal])
        cam0x[legal], cam0y[legal] = xy0[:, 0], xy0[:, 1]
        K.heap_fill(heap, two_level, 0, c0, legal.astype(np.int64))
        first_node = int(legal[int(np.argmin(c0))])
        generated = len(codes)
    if n_t == 1:
        phi, l = _trace(space, parent, first_node, phi_s, l_s)
        return SearchResult("ok", phi, l, 0, generated)

    p = space.params
    m, v, bounds = checker.kernel_args()
    use_table = checker.mode == "table"
    tables = checker.slice_tables(0, n_t) if use_table else np.zeros((1, 1), dtype=np.uint8)
    w = cost.weights
    forced = np.full(n_t * ss, 255, dtype=np.uint8)
    counters = np.array([len(heap), 0, generated], dtype=np.int64)
    deepest = np.array([0.0, float(first_node), float("inf")])  # [k, node, cost] of the deepest reached
    need = np.zeros(10, dtype=np.int64)
    args = (n_t, n_phi, n_l, space.phi, space.l, space.trajectory.xy, space.trajectory.theta,
            visited, parent, forced, tables, use_table, cam0x, cam0y, i_s, j_s, sx, sy,
            p.phi0, p.phi_half_range, p.l_min, p.l_max, bounds, p.camera_radius + _EPS, p.must_see_width,
            m.edges, m.start, m.items, m.inside, m.origin[0], m.origin[1], m.cell, m.shape[0], m.shape[1],
            v.edges, v.bbox, np.arange(len(v.edges), dtype=np.int64), v.start, v.items, v.inside,
            v.origin[0], v.origin[1], v.cell, v.shape[0], v.shape[1],
            motion.limit, w.time, w.direction, w.distance, w.movement, cost.f2_scale, cost.f3_scale,
            cost.f4_scale, p.l0, reasons, counters, deepest, need)
    while True:
        if deadline is not None and time.monotonic() > deadline:
            status = -1
            break
        status, goal = K.bfp_kernel(heap, two_level, _CHUNK, *args)
        if status == K.BFP_NEEDS:  # configurations at a decision boundary: decide them exactly
            nodes = need[1 : need[0] + 1].copy()
            kk, ii, jj = space.unravel(nodes)
            forced[nodes] = checker.compute(kk, space.phi[ii], space.l[jj])
            checker.ambiguous += len(nodes)
            continue
        if status == K.BFP_PAUSED:  # the deadline is checked at the top of the loop
            if progress is not None:
                progress((int(deepest[0]) + 1) / n_t)
            continue
        break
    expanded, generated = int(counters[1]), int(counters[2])
    checker.evaluated += generated
    deepest_k, deepest_node = int(deepest[0]), int(deepest[1])
    if status == -1:
        return _partial(space, "timeout", parent, deepest_node, deepest_k, reasons, expanded, generated, phi_s, l_s)
    if status == K.BFP_EMPTY:
        return _partial(space, "infeasible", parent, deepest_node, deepest_k, reasons, expanded, generated,
                        phi_s, l_s)
    phi, l = _trace(space, parent, int(goal), phi_s, l_s)
    if progress is not None:
        progress(1.0)
    return SearchResult("ok", phi, l, expanded, generated)


#: Expansions per call into the compiled search, between deadline and progress checks.
_CHUNK = 4096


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


def _infeasible(space, k, rc, phi, l, expanded, generated) -> SearchResult:
    t = float(space.trajectory.t[k])
    fail = SearchFailure(k, t, rc, failure_message(k, t, rc))
    return SearchResult("infeasible", np.asarray(phi, float), np.asarray(l, float), expanded, generated, fail)


def _partial(space, status, parent, node, deepest, reasons, expanded, generated, phi_s, l_s) -> SearchResult:
    phi, l = _trace(space, parent, node, phi_s, l_s)
    k = min(deepest + 1, space.n_t - 1)
    rc = {name: int(reasons[k, Reason[name.upper()]]) for name in REASONS}
    t = float(space.trajectory.t[k])
    if status == "timeout":
        msg = f"the planning deadline passed with the search at time step {deepest} (t = {space.trajectory.t[deepest]:.2f} s)"
    else:
        msg = failure_message(k, t, rc)
    return SearchResult(status, phi, l, expanded, generated, SearchFailure(k, t, rc, msg))
