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
from camtrack.space import NEIGHBOUR_OFFSETS, TrackingSpace
from camtrack.validity import REASONS, MotionChecker, Reason, ValidityChecker

__all__ = ["SearchFailure", "SearchResult", "SingleQueue", "TwoLevelQueue", "best_first_search", "reason_counts"]

_DI = NEIGHBOUR_OFFSETS[:, 0]
_DJ = NEIGHBOUR_OFFSETS[:, 1]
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
    t_arr = space.trajectory.t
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
    phi_grid, l_grid = space.phi, space.l
    limit = motion.limit
    goal: int | None = None

    push = open_list.push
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
            rem = q - k * ss
            i, j = divmod(rem, n_l)
        _, qx, qy = info[q]
        kn = k + 1
        ci = i + _DI
        cj = j + _DJ
        inside = (ci >= 0) & (ci < n_phi) & (cj >= 0) & (cj < n_l)
        if not inside.all():
            reasons[kn, Reason.BOUNDS] += int((~inside).sum())
            ci = ci[inside]
            cj = cj[inside]
        ids = kn * ss + ci * n_l + cj
        fresh = ~visited[ids]
        if not fresh.all():
            ids, ci, cj = ids[fresh], ci[fresh], cj[fresh]
        if len(ids) == 0:
            continue
        generated += len(ids)
        codes = checker.grid_reasons(kn, ci, cj)
        phis = phi_grid[ci]
        ls = l_grid[cj]
        cam = space.camera_xy(kn, phis, ls)
        disp = np.hypot(cam[:, 0] - qx, cam[:, 1] - qy)
        too_fast = (codes == Reason.LEGAL) & (disp > limit)
        if too_fast.any():
            codes = np.where(too_fast, np.uint8(Reason.SPEED), codes)
            visited[ids[~too_fast]] = True
        else:
            visited[ids] = True
        reasons[kn] += np.bincount(codes, minlength=5)
        legal = np.nonzero(codes == Reason.LEGAL)[0]
        if len(legal) == 0:
            continue
        f = cost.node_cost(kn, phis[legal], ls[legal], disp[legal])
        for a, fa in zip(legal.tolist(), f.tolist()):
            node = int(ids[a])
            info[node] = (q, float(cam[a, 0]), float(cam[a, 1]))
            push(kn, fa, node)
        fmin = float(np.min(f))
        if kn > deepest or (kn == deepest and fmin < deepest_cost):
            deepest, deepest_cost = kn, fmin
            deepest_node = int(ids[legal[int(np.argmin(f))]])
        if kn == n_t - 1:
            goal = int(ids[legal[int(np.argmin(f))]])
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
