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
    entry of the deepest non-empty bucket. Ties pop in insertion order (a counter)."""

    def __init__(self, n_slices: int) -> None:
        self._buckets: list[list] = [[] for _ in range(n_slices)]
        self._top = -1
        self._counter = itertools.count()
        self._size = 0

    def __len__(self) -> int:
        return self._size

    def push(self, k: int, f: float, node: int) -> None:
        heapq.heappush(self._buckets[k], (f, next(self._counter), node))
        if k > self._top:
            self._top = k
        self._size += 1

    def pop(self) -> tuple[int, float, int]:
        """Remove and return ``(k, f, node)``; raises IndexError when empty."""
        while self._top >= 0 and not self._buckets[self._top]:
            self._top -= 1
        if self._top < 0:
            raise IndexError("pop from an empty queue")
        f, _, node = heapq.heappop(self._buckets[self._top])
        self._size -= 1
        return self._top, f, node


class SingleQueue:
    """One binary heap on the full eq. (1) cost; ties pop in insertion order."""

    def __init__(self, n_slices: int = 0) -> None:
        self._heap: list = []
        self._counter = itertools.count()

    def __len__(self) -> int:
        return len(self._heap)

    def push(self, k: int, f: float, node: int) -> None:
        heapq.heappush(self._heap, (f, next(self._counter), k, node))

    def pop(self) -> tuple[int, float, int]:
        f, _, k, node = heapq.heappop(self._heap)
        return k, f, node


class _Expander:
    """Generates the 9 neighbours of a configuration: candidates, legality, speed, cost.

    The work runs in one compiled call (:func:`camtrack.kernels.expand`); candidates the
    kernels cannot decide within ``DELTA`` of a boundary are decided here by the shapely
    path, so legality is exactly :meth:`ValidityChecker.compute`'s in both modes.
    """

    def __init__(self, space, checker, motion, cost, visited, reasons) -> None:
        from camtrack.kernels import expand

        self._expand = expand
        self.space, self.checker, self.reasons, self.visited = space, checker, reasons, visited
        p = space.params
        m, v, bounds = checker._kernel_args()
        self._geo = (p.phi0, p.phi_half_range, p.l_min, p.l_max, bounds, p.camera_radius + _EPS, p.must_see_width,
                     m.edges, m.start, m.items, m.inside, m.origin[0], m.origin[1], m.cell, m.shape[0], m.shape[1],
                     v.edges, v.bbox, np.arange(len(v.edges), dtype=np.int64), v.start, v.items, v.inside,
                     v.origin[0], v.origin[1], v.cell, v.shape[0], v.shape[1])
        w = cost.weights
        self._cost = (motion.limit, w.time, w.direction, w.distance, w.movement, cost._f2_scale, cost._f3_scale,
                      cost._f4_scale, p.l0)
        self.limit = motion.limit
        self.cost = cost
        self._ids = np.empty(9, np.int64)
        self._f = np.empty(9)
        self._cx = np.empty(9)
        self._cy = np.empty(9)
        self._amb = (np.empty(9, np.int64), np.empty(9), np.empty(9), np.empty(9), np.empty(9))
        self._empty = np.zeros(1, np.uint8)
        self._legal_lists: tuple = ((), (), (), ())

    def expand(self, k: int, i: int, j: int, qx: float, qy: float) -> tuple[int, int, int]:
        sp = self.space
        table = self.checker.slice_table(k + 1) if self.checker.mode == "table" else self._empty
        nl, na, best, n_gen = self._expand(k, i, j, qx, qy, sp.n_t, sp.n_phi, sp.n_l, sp.phi, sp.l, sp.trajectory.xy,
                                    sp.trajectory.theta, self.visited, table, self.checker.mode == "table",
                                    *self._geo, *self._cost, self.reasons, self._ids, self._f, self._cx, self._cy,
                                    *self._amb)
        self.checker.evaluated += nl + na
        ids, fs, cxs, cys = (self._ids[:nl].tolist(), self._f[:nl].tolist(), self._cx[:nl].tolist(),
                             self._cy[:nl].tolist())
        if na:
            nl, best = self._resolve(k + 1, na, ids, fs, cxs, cys, best)
        self._legal_lists = (ids, fs, cxs, cys)
        return nl, n_gen, best

    def legal(self, nl: int) -> tuple[list, list, list, list]:
        return self._legal_lists

    def _resolve(self, kn, na, ids, fs, cxs, cys, best):
        a_ids, a_disp, a_f, a_cx, a_cy = (arr[:na].copy() for arr in self._amb)
        sp = self.space
        _, i, j = sp.unravel(a_ids)
        codes = self.checker.compute(kn, sp.phi[i], sp.l[j])
        for a in range(na):
            code = int(codes[a])
            if code == Reason.LEGAL and a_disp[a] > self.limit:
                self.reasons[kn, Reason.SPEED] += 1
                continue
            self.visited[a_ids[a]] = True
            self.reasons[kn, code] += 1
            if code == Reason.LEGAL:
                ids.append(int(a_ids[a]))
                fs.append(float(a_f[a]))
                cxs.append(float(a_cx[a]))
                cys.append(float(a_cy[a]))
        if ids:
            best = min(range(len(ids)), key=fs.__getitem__)
        return len(ids), best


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
    visited = np.zeros(n_t * ss, dtype=bool)
    # node -> (parent, camera x, camera y); nodes are flat grid ids, a given start is _START
    info: dict[int, tuple[int, float, float]] = {}
    open_list = TwoLevelQueue(n_t) if queue == "two_level" else SingleQueue(n_t)
    if start is not None:
        phi_s, l_s = float(start[0]), float(start[1])
        code = checker.compute(0, np.array([phi_s]), np.array([l_s]))
        if code[0] != Reason.LEGAL:
            return _infeasible(space, 0, reason_counts(code), [], [], 0, 1)
        i_s, j_s = space.nearest_index(phi_s, l_s)
        sxy = space.camera_xy(0, np.array([phi_s]), np.array([l_s]))[0]
        info[_START] = (_ROOT, float(sxy[0]), float(sxy[1]))
        open_list.push(0, 0.0, _START)
        deepest_node = _START
        generated = 1
    else:
        # Section 3 starts from one configuration q_i; without one we take the cheapest
        # legal configuration of the first slice, and keep the others in OPEN so that the
        # search stays complete over the grid if that start leads nowhere.
        phi_s = l_s = float("nan")
        i_s = j_s = 0
        phi0, l0 = space.slice_configs()
        codes = checker.compute(0, phi0, l0)
        legal = np.nonzero(codes == Reason.LEGAL)[0]
        if len(legal) == 0:
            return _infeasible(space, 0, reason_counts(codes), [], [], 0, len(codes))
        visited[:ss] = True
        c0 = cost.node_cost(0, phi0[legal], l0[legal], 0.0)
        xy0 = space.camera_xy(0, phi0[legal], l0[legal])
        for a, node in enumerate(legal.tolist()):
            info[node] = (_ROOT, float(xy0[a, 0]), float(xy0[a, 1]))
            open_list.push(0, float(c0[a]), node)
        deepest_node = int(legal[int(np.argmin(c0))])
        generated = len(codes)
    if n_t == 1:
        phi, l = _trace(space, info, deepest_node, phi_s, l_s)
        return SearchResult("ok", phi, l, 0, generated)
    deepest, deepest_cost = 0, float("inf")
    expanded = 0
    goal: int | None = None

    push = open_list.push
    ex = _Expander(space, checker, motion, cost, visited, reasons)
    while open_list:
        k, _, q = open_list.pop()  # FIRST
        expanded += 1
        if (expanded & 255) == 0:
            if deadline is not None and time.monotonic() > deadline:
                return _partial(space, "timeout", info, deepest_node, deepest, reasons, expanded, generated, phi_s, l_s)
            if progress is not None:
                progress((deepest + 1) / n_t)
        if q == _START:
            i, j = i_s, j_s
        else:
            i, j = divmod(q - k * ss, n_l)
        _, qx, qy = info[q]
        kn = k + 1
        nl, n_gen, best = ex.expand(k, i, j, qx, qy)
        generated += n_gen
        if nl == 0:
            continue
        ids, fs, cxs, cys = ex.legal(nl)
        for node, fa, cx, cy in zip(ids, fs, cxs, cys):
            info[node] = (q, cx, cy)
            push(kn, fa, node)
        fmin = fs[best]
        if kn > deepest or (kn == deepest and fmin < deepest_cost):
            deepest, deepest_cost = kn, fmin
            deepest_node = ids[best]
        if kn == n_t - 1:
            goal = ids[best]
            break
    if goal is None:
        return _partial(space, "infeasible", info, deepest_node, deepest, reasons, expanded, generated, phi_s, l_s)
    phi, l = _trace(space, info, goal, phi_s, l_s)
    if progress is not None:
        progress(1.0)
    return SearchResult("ok", phi, l, expanded, generated)


def _trace(space: TrackingSpace, info: dict, node: int, phi_s: float, l_s: float) -> tuple[np.ndarray, np.ndarray]:
    """Follow parents back to the root; returns (phi, l) arrays from the start on."""
    chain = []
    while node != _ROOT:
        chain.append(node)
        node = info[node][0]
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


def _partial(space, status, info, node, deepest, reasons, expanded, generated, phi_s, l_s) -> SearchResult:
    phi, l = _trace(space, info, node, phi_s, l_s)
    k = min(deepest + 1, space.n_t - 1)
    rc = {name: int(reasons[k, Reason[name.upper()]]) for name in REASONS}
    t = float(space.trajectory.t[k])
    if status == "timeout":
        msg = f"the planning deadline passed with the search at time step {deepest} (t = {space.trajectory.t[deepest]:.2f} s)"
    else:
        msg = failure_message(k, t, rc)
    return SearchResult(status, phi, l, expanded, generated, SearchFailure(k, t, rc, msg))
