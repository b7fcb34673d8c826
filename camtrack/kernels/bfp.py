"""BFP's main loop (paper figure 2), compiled, over a persistent OPEN heap.

:func:`camtrack.tracking.best_first_search` sets the search up, calls :func:`bfp_kernel`
in chunks (between them it checks the deadline, reports progress and decides configurations
the kernels found ambiguous with shapely) and traces the path back.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from camtrack.kernels.backend import kernel
from camtrack.kernels.edges import AMBIGUOUS, BOUNDS, COLLISION, DELTA, LEGAL, SPEED, classify_one, edges_in_box
from camtrack.kernels.packs import camera_xy, in_range, node_cost
from camtrack.kernels.steps import Forbidden, capsule_hits, distance_dips, forbidden_code, slice_span, step_key

__all__ = ["BFP_EMPTY", "BFP_GOAL", "BFP_NEEDS", "BFP_PAUSED", "Heap", "SearchOutput", "SearchState", "bfp_kernel",
           "heap_fill", "heap_pop", "heap_push", "new_heap", "queue_key"]

#: Status codes of :func:`bfp_kernel`.
BFP_GOAL, BFP_EMPTY, BFP_PAUSED, BFP_NEEDS = 0, 1, 2, 3


class SearchState(NamedTuple):
    """The search's grid-sized state and its start.

    Attributes
    ----------
    visited : ndarray of bool, shape (N * n_phi * n_l,)
    parent : ndarray of int32, same shape
        Each generated node's parent (-1 the given start, -2 none).
    forced : ndarray of uint8, same shape
        Codes decided outside (shapely) for configurations the kernels found ambiguous;
        255 = unset.
    tables : ndarray of uint8, shape (N, n_phi * n_l)
        Slice legality tables when ``use_table`` (else a (1, 1) placeholder).
    use_table : bool
    cam0x, cam0y : ndarray, shape (n_phi * n_l,)
        World positions of slice-0 grid nodes.
    i_s, j_s : int
        Grid index of a given start (node -1).
    sx, sy : float
        World position of a given start.
    forbidden : Forbidden
        Moves proved illegal between samples (:mod:`camtrack.kernels.steps`): skipped.
    """

    visited: np.ndarray
    parent: np.ndarray
    forced: np.ndarray
    tables: np.ndarray
    use_table: bool
    cam0x: np.ndarray
    cam0y: np.ndarray
    i_s: int
    j_s: int
    sx: float
    sy: float
    forbidden: Forbidden


class SearchOutput(NamedTuple):
    """What the kernel reports back.

    Attributes
    ----------
    reasons : ndarray of int64, shape (N, N_REASONS)
        Rejected candidates per slice and reason code.
    counters : ndarray of int64, shape (3,)
        ``[heap counter, expanded, generated]``.
    deepest : ndarray, shape (3,)
        ``[k, node, cost]`` of the cheapest legal configuration of the deepest slice reached.
    need : ndarray of int64, shape (10,)
        ``need[1:need[0] + 1]``: nodes that need an exact code (status BFP_NEEDS).
    """

    reasons: np.ndarray
    counters: np.ndarray
    deepest: np.ndarray
    need: np.ndarray


@kernel(cache=True)
def queue_key(two_level, k, f):
    """OPEN's ordering key of a configuration at slice ``k`` with cost ``f``: ``(-k, f)``
    for section 4's two-level list (deepest bucket first, cheapest within it), ``(f, 0)``
    for the single heap on eq. (1). A counter after the key breaks ties."""
    if two_level:
        return (float(-k), float(f))
    return (float(f), 0.0)


class Heap(NamedTuple):
    """OPEN: a binary min-heap of entries ``(key1, key2, counter, node)`` in arrays.

    Entries compare as tuples (lexicographically); the counter is unique, so the order of
    pops is the order of the entries, whatever heap holds them (it was a typed list under
    ``heapq``). Made in Python by :func:`new_heap`; :func:`heap_push` returns the heap,
    grown (capacity doubled) when it was full.

    Attributes
    ----------
    keys : ndarray, shape (capacity, 2)
        ``key1, key2`` of each entry (:func:`queue_key`).
    ids : ndarray of int64, shape (capacity, 2)
        ``counter, node`` of each entry.
    size : ndarray of int64, shape (1,)
        Entries in the heap (its first ``size[0]`` rows).
    """

    keys: np.ndarray
    ids: np.ndarray
    size: np.ndarray


def new_heap(capacity: int = 1024) -> Heap:
    """An empty OPEN heap with room for ``capacity`` entries (it grows as needed)."""
    return Heap(np.empty((capacity, 2)), np.empty((capacity, 2), np.int64), np.zeros(1, np.int64))


@kernel(cache=True, inline="always")
def _before(a1, a2, ac, an, b1, b2, bc, bn):
    """Whether entry a orders before entry b (as tuples compare)."""
    if a1 != b1:
        return a1 < b1
    if a2 != b2:
        return a2 < b2
    if ac != bc:
        return ac < bc
    return an < bn


@kernel(cache=True)
def _grown(h):
    """``h`` with twice the capacity (same entries, same size array)."""
    cap = h.keys.shape[0]
    keys = np.empty((2 * cap, 2))
    ids = np.empty((2 * cap, 2), np.int64)
    keys[:cap] = h.keys
    ids[:cap] = h.ids
    return Heap(keys, ids, h.size)


@kernel(cache=True)
def heap_push(h, key1, key2, counter, node):
    """Push an entry; returns the heap (a grown one if ``h`` was full)."""
    pos = h.size[0]
    if pos == h.keys.shape[0]:
        h = _grown(h)
    keys, ids = h.keys, h.ids
    while pos > 0:  # move the hole up past every parent the entry orders before
        up = (pos - 1) >> 1
        if not _before(key1, key2, counter, node, keys[up, 0], keys[up, 1], ids[up, 0], ids[up, 1]):
            break
        keys[pos, 0], keys[pos, 1], ids[pos, 0], ids[pos, 1] = keys[up, 0], keys[up, 1], ids[up, 0], ids[up, 1]
        pos = up
    keys[pos, 0], keys[pos, 1], ids[pos, 0], ids[pos, 1] = key1, key2, counter, node
    h.size[0] += 1
    return h


@kernel(cache=True)
def heap_pop(h):
    """Remove and return the first entry ``(key1, key2, counter, node)`` (the heap is not empty)."""
    keys, ids = h.keys, h.ids
    top = (keys[0, 0], keys[0, 1], ids[0, 0], ids[0, 1])
    n = h.size[0] - 1
    h.size[0] = n
    l1, l2, lc, ln = keys[n, 0], keys[n, 1], ids[n, 0], ids[n, 1]
    pos = 0
    while True:  # move the hole down past every child that orders before the last entry
        child = 2 * pos + 1
        if child >= n:
            break
        right = child + 1
        if right < n and _before(keys[right, 0], keys[right, 1], ids[right, 0], ids[right, 1],
                                 keys[child, 0], keys[child, 1], ids[child, 0], ids[child, 1]):
            child = right
        if not _before(keys[child, 0], keys[child, 1], ids[child, 0], ids[child, 1], l1, l2, lc, ln):
            break
        keys[pos, 0], keys[pos, 1], ids[pos, 0], ids[pos, 1] = keys[child, 0], keys[child, 1], ids[child, 0], ids[child, 1]
        pos = child
    if n > 0:
        keys[pos, 0], keys[pos, 1], ids[pos, 0], ids[pos, 1] = l1, l2, lc, ln
    return top


@kernel(cache=True, nogil=True)
def heap_fill(heap, two_level, k, costs, nodes):
    """Push configurations of slice ``k`` (costs, nodes) into an OPEN heap, in order (the
    counter is their index); returns the heap."""
    for a in range(len(nodes)):
        key1, key2 = queue_key(two_level, k, costs[a])
        heap = heap_push(heap, key1, key2, a, nodes[a])
    return heap


@kernel(cache=True)
def _position(q, tr, st):
    """(k, i, j, x, y) of node ``q`` (-1: the given start)."""
    n_l = len(tr.l)
    ss = len(tr.phi) * n_l
    if q == -1:
        return 0, st.i_s, st.j_s, st.sx, st.sy
    k = q // ss
    rem = q - k * ss
    i, j = rem // n_l, rem % n_l
    if k == 0:
        return k, i, j, st.cam0x[rem], st.cam0y[rem]
    x, y = camera_xy(tr.txy[k, 0], tr.txy[k, 1], tr.theta[k], tr.phi[i], tr.l[j])
    return k, i, j, x, y


@kernel(cache=True)
def _candidates(kn, i, j, tr, st, node, ci, cj, cx, cy):
    """The fresh in-grid neighbours of (i, j) in slice ``kn``: fills the arrays, returns
    (count, off-grid count, bounding box of their positions)."""
    n_phi, n_l = len(tr.phi), len(tr.l)
    ss = n_phi * n_l
    tx, ty, th = tr.txy[kn, 0], tr.txy[kn, 1], tr.theta[kn]
    nc = 0
    n_oob = 0
    bx0, by0, bx1, by1 = tx, ty, tx, ty
    for di in range(-1, 2):
        a = i + di
        for dj in range(-1, 2):
            b = j + dj
            if a < 0 or a >= n_phi or b < 0 or b >= n_l:
                n_oob += 1
                continue
            q = kn * ss + a * n_l + b
            if st.visited[q]:
                continue
            x, y = camera_xy(tx, ty, th, tr.phi[a], tr.l[b])
            node[nc], ci[nc], cj[nc], cx[nc], cy[nc] = q, a, b, x, y
            bx0, bx1 = min(bx0, x), max(bx1, x)
            by0, by1 = min(by0, y), max(by1, y)
            nc += 1
    return nc, n_oob, bx0, by0, bx1, by1


@kernel(cache=True)
def _admit(heap, two_level, q, kn, nc, c_node, c_code, c_step, c_f, st, out):
    """Mark the classified candidates of one expansion visited and push the legal ones
    (parent ``q``) into OPEN; return (cheapest legal node or -1, its cost, the heap). A legal
    candidate whose step from ``q`` is not (``c_step`` > 0: speed, the view distance
    between samples, a forbidden move) is counted under that reason and not marked
    visited: another parent may reach it."""
    best = -1
    best_f = np.inf
    for a in range(nc):
        code = c_code[a]
        node = c_node[a]
        if code == LEGAL and c_step[a] > 0:
            out.reasons[kn, c_step[a]] += 1
            continue
        st.visited[node] = True
        out.reasons[kn, code] += 1
        if code != LEGAL:
            continue
        st.parent[node] = q
        out.counters[0] += 1
        key1, key2 = queue_key(two_level, kn, c_f[a])
        heap = heap_push(heap, key1, key2, out.counters[0], node)
        if c_f[a] < best_f:
            best_f = c_f[a]
            best = node
    return best, best_f, heap


@kernel(cache=True)
def _step_code(tr, lim, m, fb, k, qx, qy, cx, cy, disp, legal, lo, hi, key):
    """Why the step from (qx, qy) at slice ``k`` to (cx, cy) is not legal (SPEED, BOUNDS
    for the view distance between samples, COLLISION for the swept disc of a ``legal``
    target, a forbidden move's code), or 0. ``key`` is its move key, ``fb.keys[lo:hi]`` the
    forbidden moves leaving slice ``k``."""
    if disp > lim.max_step:
        return SPEED
    kn = k + 1
    if distance_dips(lim.l_min, tr.txy[k, 0], tr.txy[k, 1], qx, qy, tr.txy[kn, 0], tr.txy[kn, 1], cx, cy):
        return BOUNDS
    if legal and capsule_hits(qx, qy, cx, cy, lim.radius, m):
        return COLLISION
    return forbidden_code(fb, lo, hi, key)


@kernel(cache=True, nogil=True)
def bfp_kernel(heap, two_level, budget, tr, lim, c, m, v, v_all, st, out):
    """BFP's main loop (figure 2) over a persistent OPEN heap, for up to ``budget`` expansions.

    Heap entries are ``(key1, key2, counter, node)`` (:func:`queue_key`); the counter breaks
    ties in insertion order. Node -1 is a given (possibly off-grid) start at grid index
    (``st.i_s``, ``st.j_s``), world position (``st.sx``, ``st.sy``); slice-0 grid nodes take
    their positions from ``st.cam0x / cam0y``.

    Parameters
    ----------
    heap : Heap
        OPEN.
    two_level : bool
    budget : int
        Expansions before pausing.
    tr, lim, c : Track, Limits, Costs
    m, v : EdgeGrid
        Motion- and view-blocking edges; ``v_all`` every view edge index.
    st : SearchState
    out : SearchOutput

    Returns
    -------
    (status, goal, heap)
        The heap is OPEN afterwards (a grown one if it filled up). Status BFP_GOAL with the goal node; BFP_EMPTY when OPEN ran out; BFP_PAUSED after
        ``budget`` expansions; BFP_NEEDS when candidates of the next expansion need exact
        codes: their nodes are in ``out.need[1:need[0] + 1]`` and the popped entry is back
        in OPEN unchanged.
    """
    n_l = len(tr.l)
    n_t = len(tr.theta)
    n1 = n_t - 1
    tri_x = np.empty(3)
    tri_y = np.empty(3)
    local = np.empty(len(v_all), np.int64)
    c_node = np.empty(9, np.int64)
    c_ci = np.empty(9, np.int64)
    c_cj = np.empty(9, np.int64)
    c_code = np.empty(9, np.int64)
    c_cx = np.empty(9)
    c_cy = np.empty(9)
    c_f = np.empty(9)
    c_step = np.empty(9, np.int64)
    ss = len(tr.phi) * n_l
    reasons, counters, deepest, need = out.reasons, out.counters, out.deepest, out.need
    done = 0
    while heap.size[0] > 0:
        if done >= budget:
            return BFP_PAUSED, -1, heap
        entry = heap_pop(heap)
        q = entry[3]
        k, i, j, qx, qy = _position(q, tr, st)
        kn = k + 1
        tx, ty = tr.txy[kn, 0], tr.txy[kn, 1]
        cell = ss if q == -1 else i * n_l + j
        lo, hi = slice_span(st.forbidden, k, ss)
        nc, n_oob, bx0, by0, bx1, by1 = _candidates(kn, i, j, tr, st, c_node, c_ci, c_cj, c_cx, c_cy)
        # the view edges any of their cones can meet (the cones lie in this box)
        n_local = 0
        if not st.use_table and nc:
            pad = lim.width + 4 * DELTA
            n_local = edges_in_box(v, v_all, bx0 - pad, by0 - pad, bx1 + pad, by1 + pad, local)
        # classify them; stop if one needs an exact code
        n_need = 0
        for a in range(nc):
            node, cx, cy = c_node[a], c_cx[a], c_cy[a]
            phi = tr.phi[c_ci[a]]
            l = tr.l[c_cj[a]]
            if st.forced[node] != 255:
                code = st.forced[node]
            elif st.use_table:
                code = st.tables[kn, c_ci[a] * n_l + c_cj[a]]
            else:
                code = classify_one(cx, cy, tx, ty, in_range(lim, phi, l), lim, m, v, local, n_local, tri_x, tri_y)
            if code == AMBIGUOUS:
                n_need += 1
                need[n_need] = node
            disp = math.sqrt((cx - qx) ** 2 + (cy - qy) ** 2)
            c_code[a] = code
            key = step_key(k, cell, (c_ci[a] - i + 1) * 3 + (c_cj[a] - j + 1), ss)
            c_step[a] = _step_code(tr, lim, m, st.forbidden, k, qx, qy, cx, cy, disp, code == LEGAL, lo, hi, key)
            c_f[a] = node_cost(c, kn, n1, phi, l, disp)
        if n_need:
            need[0] = n_need
            heap = heap_push(heap, entry[0], entry[1], entry[2], entry[3])
            return BFP_NEEDS, -1, heap
        done += 1
        counters[1] += 1
        reasons[kn, BOUNDS] += n_oob
        counters[2] += nc
        best, best_f, heap = _admit(heap, two_level, q, kn, nc, c_node, c_code, c_step, c_f, st, out)
        if best < 0:
            continue
        if kn > deepest[0] or (kn == deepest[0] and best_f < deepest[2]):
            deepest[0] = kn
            deepest[1] = best
            deepest[2] = best_f
        if kn == n_t - 1:
            return BFP_GOAL, best, heap
    return BFP_EMPTY, -1, heap
