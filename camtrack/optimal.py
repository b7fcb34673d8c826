"""The optimal tracking planner: dynamic programming over BFP's grid (``planner: "optimal"``).

The paper (section 1.1) rejects the dynamic-programming planner of LaValle et al. (1997)
as too slow for interactive use (about 20 s) and trades global optimality for the speed
of its best-first planner (BFP, sections 3-4). This module is that optimal reference, made
fast enough to run beside BFP, so that BFP's cost can be measured against the optimum.

The problem
-----------
Same grid, moves and legality as BFP (:mod:`camtrack.tracking`): nodes ``(k, i, j)`` of
the relative configuration-time space (time slice ``k``, tracking direction ``phi_i``,
view distance ``l_j``); from slice ``k`` a node moves to one of its 9 neighbours
``(i + di, j + dj)``, ``di, dj in {-1, 0, 1}``, in slice ``k + 1``. A transition is legal
iff the target node is a legal configuration (bounds, collision, occlusion; looked up in
the slice tables of the checker, the paper's section 6 lookup) and the camera's
world-frame displacement is at most ``motion.limit`` (the speed bound). The planner
minimises the spec's plan cost

    J = sum_{k=1}^{N-1} w_direction*f2(phi_k) + w_distance*f3(l_k) + w_movement*f4(|p_k - p_{k-1}|)

(:meth:`camtrack.cost.CostModel.step_cost`) over all feasible paths from the start to any
node of the last slice. The time term ``w_time * f1`` of eq. (1) only steers BFP's
search order; it is the same for every complete path and plays no part here.

The dynamic programme
---------------------
Forward, slice by slice, with the cost-to-come ``C_k`` of every node (``inf`` when
unreachable)::

    C_k[i, j] = min over moves m of  C_{k-1}[i - di_m, j - dj_m] + step_cost(phi_i, l_j, d_m)
                subject to legal(k, i, j) and d_m <= limit,

where ``d_m`` is the displacement from the source's camera position to the target's. The
step cost depends only on the source and the target, so Bellman's principle holds and the
recursion is exact over the grid. Each slice is one vectorised numpy step over the whole
``(9, n_phi, n_l)`` stack of candidates; transition costs and speed masks are computed a
block of slices at a time. Backpointers are stored as ``int8`` move codes, shape
``(N, n_phi, n_l)`` (8,000 x 73 x 17 = 10 MB). The path is traced back from the cheapest
node of the last slice. Work and memory are linear in the number of time steps.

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

import time
from collections.abc import Callable

import numpy as np

from camtrack.cost import CostModel
from camtrack.space import NEIGHBOUR_OFFSETS, TrackingSpace
from camtrack.tracking import SearchFailure, SearchResult, failure_message, reason_counts
from camtrack.validity import REASONS, MotionChecker, Reason, ValidityChecker

__all__ = ["optimal_search"]

_DI = NEIGHBOUR_OFFSETS[:, 0]
_DJ = NEIGHBOUR_OFFSETS[:, 1]
_PROGRESS_EVERY = 32


def optimal_search(
    space: TrackingSpace,
    checker: ValidityChecker,
    motion: MotionChecker,
    cost: CostModel,
    *,
    start: tuple[float, float] | None = None,
    deadline: float | None = None,
    progress: Callable[[float], None] | None = None,
    block: int = 64,
) -> SearchResult:
    """Minimum-cost tracking path over BFP's grid, by forward dynamic programming.

    Parameters
    ----------
    space, checker, motion, cost
        The grid, the configuration validity checker (its slice tables are used, in
        either legality mode), the step (speed) check and the cost terms.
    start : (phi, l) or None
        The initial configuration (any real values). ``None``: any legal configuration
        of slice 0 may start, as in BFP.
    deadline : float or None
        ``time.monotonic()`` value; checked once per slice, past it the search stops
        with ``status="timeout"``.
    progress : callable or None
        Called every 32 slices with the fraction of slices done, and with 1.0 at the end.
    block : int
        Slices whose legality tables and transition costs are computed together.

    Returns
    -------
    SearchResult
        ``ok`` with the optimal path ``phi, l`` (shape (N,)); ``infeasible`` with the
        optimal path to the cheapest node of the last reachable slice and a failure at the
        first slice no legal node can be reached in; or ``timeout``. ``expanded`` counts
        reachable nodes processed, ``generated`` transitions evaluated.
    """
    if not isinstance(space, TrackingSpace):
        raise TypeError("space must be a TrackingSpace")
    if block < 1:
        raise ValueError(f"block must be >= 1, got {block}")
    n_t, n_phi, n_l = space.shape
    if n_t < 1:
        raise ValueError("empty trajectory")
    if start is not None:
        phi_s, l_s = float(start[0]), float(start[1])
        if not (np.isfinite(phi_s) and np.isfinite(l_s)):
            raise ValueError(f"start must be finite, got {start!r}")

    # ---- the start configuration (exactly as BFP chooses it)
    if start is not None:
        code = checker.compute(0, np.array([phi_s]), np.array([l_s]))
        if code[0] != Reason.LEGAL:
            return _failed(space, "infeasible", 0, reason_counts(code), np.zeros(0), np.zeros(0), 0, 1)
        i_s, j_s = space.nearest_index(phi_s, l_s)
    else:
        phi0, l0 = space.slice_configs()
        codes = checker.compute(0, phi0, l0)
        legal = np.nonzero(codes == Reason.LEGAL)[0]
        if len(legal) == 0:
            return _failed(space, "infeasible", 0, reason_counts(codes), np.zeros(0), np.zeros(0), 0, len(codes))
        c0 = cost.node_cost(0, phi0[legal], l0[legal], 0.0)
        best = int(legal[np.argmin(c0)])
        i_s, j_s = divmod(best, n_l)
        phi_s, l_s = float(space.phi[i_s]), float(space.l[j_s])
    start_xy = space.camera_xy(0, np.array([phi_s]), np.array([l_s]))[0] if start is not None else None
    if n_t == 1:
        return SearchResult("ok", np.array([phi_s]), np.array([l_s]), 0, 1)
    if start is None:
        phi_s = l_s = None  # the trace recovers the start node chosen by the DP

    n = n_phi * n_l
    limit = motion.limit
    c_prev = np.full(n, np.inf)
    if start is not None:
        c_prev[i_s * n_l + j_s] = 0.0
    else:  # every legal node of slice 0 may start (the plan's cost excludes sample 0)
        c_prev[legal] = 0.0
    back = np.zeros((n_t, n), dtype=np.int8)
    expanded = 0
    generated = 1
    k_done = 0  # last slice whose cost-to-come is known
    from camtrack.kernels import dp_slice

    w = cost.weights
    p = space.params
    cargs = (limit, w.direction, w.distance, w.movement, cost.f2_scale, cost.f3_scale, cost.f4_scale, p.phi0, p.l0)
    txy, theta = space.trajectory.xy, space.trajectory.theta
    sx, sy = (float(start_xy[0]), float(start_xy[1])) if start_xy is not None else (0.0, 0.0)
    c_new = np.empty(n)
    back_row = np.empty(n, dtype=np.int8)
    for k0 in range(1, n_t, block):
        k1 = min(k0 + block, n_t)
        tables = checker.slice_tables(k0, k1)  # (B, n) reason codes
        for b in range(k1 - k0):
            k = k0 + b
            if deadline is not None and time.monotonic() > deadline:
                return _partial(space, "timeout", back, c_prev, k_done, phi_s, l_s, None, expanded, generated)
            n_reach, n_trans = dp_slice(k, c_prev, tables[b], n_phi, n_l, space.phi, space.l, txy, theta,
                                        k == 1 and start_xy is not None, sx, sy, *cargs, c_new, back_row)
            expanded += n_reach
            generated += n_trans
            if not np.isfinite(c_new).any():
                rc = _reasons_at(space, checker, k, np.isfinite(c_prev))
                return _partial(space, "infeasible", back, c_prev, k - 1, phi_s, l_s, rc, expanded, generated)
            back[k] = back_row
            c_prev = c_new.copy()
            k_done = k
            if progress is not None and k % _PROGRESS_EVERY == 0:
                progress(k / (n_t - 1))
    phi, l = _trace(space, back, int(np.argmin(c_prev)), n_t - 1, phi_s, l_s)
    if progress is not None:
        progress(1.0)
    return SearchResult("ok", phi, l, expanded, generated, extra={"optimal_cost": float(np.min(c_prev))})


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


def _reasons_at(space, checker, k, reach) -> dict[str, int]:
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


def _failed(space, status, k, rc, phi, l, expanded, generated) -> SearchResult:
    t = float(space.trajectory.t[k])
    fail = SearchFailure(k, t, rc, failure_message(k, t, rc))
    return SearchResult(status, np.asarray(phi, float), np.asarray(l, float), expanded, generated, fail)


def _partial(space, status, back, c_prev, k_last, phi_s, l_s, rc, expanded, generated) -> SearchResult:
    """Optimal path to the cheapest node of slice ``k_last`` and the failure at ``k_last + 1``."""
    phi, l = _trace(space, back, int(np.argmin(c_prev)), k_last, phi_s, l_s)
    k = min(k_last + 1, space.n_t - 1)
    t = float(space.trajectory.t[k])
    if status == "timeout":
        rc = {name: 0 for name in REASONS}
        msg = (f"the planning deadline passed with the search at time step {k_last} "
               f"(t = {space.trajectory.t[k_last]:.2f} s)")
    else:
        msg = failure_message(k, t, rc)
    return SearchResult(status, phi, l, expanded, generated, SearchFailure(k, t, rc, msg))
