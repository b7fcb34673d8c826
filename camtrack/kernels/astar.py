"""A* on a padded, flattened 8-connected grid (octile costs, no corner cutting), compiled.

:func:`camtrack.guide.gridsearch.astar_grid` checks the inputs, pads the grid with a
blocked border (so a neighbour is ``n + offset`` with no bounds test) and calls
:func:`astar_kernel`; :func:`trace_kernel` follows the parents back.
"""

from __future__ import annotations

import heapq
import math

import numba as nb
import numpy as np

__all__ = ["astar_kernel", "trace_kernel"]


@nb.njit(cache=True, nogil=True)
def astar_kernel(free, w2, s, t, tr, tc, budget):
    """A* over the padded flat grid ``free`` (uint8); returns (status, expanded, parent).

    status 1: found, 0: no path, 2: more than ``budget`` expansions (budget < 0: none).
    Heap entries are (f, counter, node) with a decreasing counter, so among equal f the
    most recently pushed node pops first; stale entries (closed nodes) are skipped.
    """
    n_cells = len(free)
    g = np.full(n_cells, np.inf)
    parent = np.full(n_cells, -1, np.int64)
    closed = np.zeros(n_cells, np.uint8)
    k2 = math.sqrt(2.0) - 1.0
    sq2 = math.sqrt(2.0)
    offs = np.array([1, -1, w2, -w2, w2 + 1, w2 - 1, -w2 + 1, -w2 - 1], np.int64)
    costs = np.array([1.0, 1.0, 1.0, 1.0, sq2, sq2, sq2, sq2])
    fa = np.array([0, 1, 2, 3, 0, 1, 0, 1], np.int64)
    fb = np.array([0, 1, 2, 3, 2, 2, 3, 3], np.int64)
    g[s] = 0.0
    r0, c0 = s // w2, s % w2
    dx, dy = abs(c0 - tc), abs(r0 - tr)
    heap = [(dx + k2 * dy if dx > dy else dy + k2 * dx, 0, s)]
    counter = 0
    expanded = 0
    fl = np.zeros(4, np.uint8)
    while len(heap) > 0:
        _, _, n = heapq.heappop(heap)
        if closed[n]:
            continue
        if n == t:
            return 1, expanded, parent
        closed[n] = 1
        expanded += 1
        if budget >= 0 and expanded > budget:
            return 2, expanded, parent
        gn = g[n]
        fl[0], fl[1], fl[2], fl[3] = free[n + 1], free[n - 1], free[n + w2], free[n - w2]
        for q in range(8):
            if fl[fa[q]] and fl[fb[q]]:
                m = n + offs[q]
                if free[m] and not closed[m]:
                    ng = gn + costs[q]
                    if ng < g[m]:
                        g[m] = ng
                        parent[m] = n
                        counter -= 1
                        r, c = m // w2, m % w2
                        dx, dy = abs(c - tc), abs(r - tr)
                        heapq.heappush(heap, (ng + (dx + k2 * dy if dx > dy else dy + k2 * dx), counter, m))
    return 0, expanded, parent


@nb.njit(cache=True)
def trace_kernel(parent, s, t):
    n, count = t, 1
    while n != s:
        n = parent[n]
        count += 1
    out = np.empty(count, np.int64)
    n = t
    for i in range(count - 1, -1, -1):
        out[i] = n
        n = parent[n]
    return out
