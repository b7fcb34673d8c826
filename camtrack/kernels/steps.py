"""Steps between time slices in the compiled searches: forbidden moves and the view distance
between samples.

A *move* leaves a grid cell of slice ``k`` for one of its 9 neighbours in slice ``k + 1``.
:mod:`camtrack.tracking.proof` proves the moves of a found path exactly between samples
and forbids the ones that fail; the searches (:mod:`camtrack.kernels.bfp`,
:mod:`camtrack.kernels.dp`) then skip them. A move is named by one ``int64`` key,
:func:`step_key`; the forbidden ones are a sorted array of keys (:class:`Forbidden`),
looked up by binary search.

:func:`distance_dips` and :func:`capsule_hits` are checks between samples cheap enough
to make on every move BFP generates: under linear interpolation the camera-guide vector
``D(tau)`` is linear, so the view distance ``|D(tau)|`` has a closed-form minimum (the chord
of a circle passes inside it: two samples at ``l_min`` with a turn between them dip below
``l_min``), and the swept camera disc is a capsule, clear iff its segment keeps the radius
from every motion-blocking edge (its ends being legal).
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from camtrack.kernels.backend import kernel
from camtrack.kernels.edges import segment_segment

__all__ = ["DIP_TOL", "Forbidden", "capsule_hits", "distance_dips", "forbidden_code", "no_forbidden", "slice_span", "step_key",
           "step_keys"]

#: How far below ``l_min`` the searches let the view distance fall between samples: a tenth
#: of the validator's tolerance, so that what they admit the validator accepts.
DIP_TOL = 1e-10


class Forbidden(NamedTuple):
    """Forbidden moves.

    Attributes
    ----------
    keys : ndarray of int64, shape (F,)
        Sorted, unique :func:`step_key` values.
    codes : ndarray of int64, shape (F,)
        The reason code (:mod:`camtrack.kernels.edges`) each move was forbidden for.
    """

    keys: np.ndarray
    codes: np.ndarray


def no_forbidden() -> Forbidden:
    """The empty set of forbidden moves."""
    return Forbidden(np.zeros(0, dtype=np.int64), np.zeros(0, dtype=np.int64))


@kernel(cache=True, inline="always")
def step_key(k, cell, move, ss):
    """The key of the move ``move`` (``(di + 1) * 3 + (dj + 1)``) from cell ``cell``
    (``i * n_l + j``; ``ss`` = cells per slice: a given, possibly off-grid, start) of slice
    ``k``. Keys increase with ``k``, then the cell, then the move."""
    return (k * (ss + 1) + cell) * 9 + move


@kernel(cache=True)
def step_keys(k, cell, move, ss):
    """:func:`step_key` of arrays ``k``, ``cell``, ``move`` (int64)."""
    out = np.empty(len(k), np.int64)
    for a in range(len(k)):
        out[a] = step_key(k[a], cell[a], move[a], ss)
    return out


@kernel(cache=True, inline="always")
def slice_span(fb, k, ss):
    """The index range ``[lo, hi)`` of ``fb.keys`` of moves leaving slice ``k``."""
    lo = np.searchsorted(fb.keys, step_key(k, 0, 0, ss))
    hi = np.searchsorted(fb.keys, step_key(k + 1, 0, 0, ss))
    return lo, hi


@kernel(cache=True, inline="always")
def forbidden_code(fb, lo, hi, key):
    """The reason code of ``key`` if it is among ``fb.keys[lo:hi]``, else 0."""
    if lo >= hi:
        return 0
    a = lo + np.searchsorted(fb.keys[lo:hi], key)
    if a < hi and fb.keys[a] == key:
        return fb.codes[a]
    return 0


@kernel(cache=True, inline="always")
def distance_dips(l_min, gx0, gy0, cx0, cy0, gx1, gy1, cx1, cy1):
    """Whether the view distance falls below ``l_min - DIP_TOL`` at some instant of a step
    from camera (cx0, cy0) / guide (gx0, gy0) to (cx1, cy1) / (gx1, gy1), both linear."""
    dx, dy = cx0 - gx0, cy0 - gy0
    vx, vy = (cx1 - gx1) - dx, (cy1 - gy1) - dy
    qa = vx * vx + vy * vy
    # no branch (the optimal planner's loops vectorise): when qa is 0 so is the numerator
    tau = min(1.0, max(0.0, -(dx * vx + dy * vy) / (qa if qa > 0 else 1.0)))
    ex, ey = dx + tau * vx, dy + tau * vy
    return math.sqrt(ex * ex + ey * ey) < l_min - DIP_TOL


@kernel(cache=True)
def capsule_hits(ax, ay, bx, by, radius, g):
    """Whether the segment from (ax, ay) to (bx, by) comes within ``radius`` of an edge of
    the edge grid ``g`` (:class:`camtrack.kernels.edges.EdgeGrid`): the disc of ``radius``
    swept along it meets the region's boundary. With both end discs clear of the region
    (legal configurations), a miss means the swept disc is clear."""
    ixa = max(0, int((min(ax, bx) - radius - g.x0) // g.cell))
    ixb = min(g.nx - 1, int((max(ax, bx) + radius - g.x0) // g.cell))
    iya = max(0, int((min(ay, by) - radius - g.y0) // g.cell))
    iyb = min(g.ny - 1, int((max(ay, by) + radius - g.y0) // g.cell))
    for iy in range(iya, iyb + 1):
        for ix in range(ixa, ixb + 1):
            c = iy * g.nx + ix
            for k in range(g.start[c], g.start[c + 1]):
                e = g.items[k]
                if segment_segment(ax, ay, bx, by, g.edges[e, 0], g.edges[e, 1], g.edges[e, 2], g.edges[e, 3]) < radius:
                    return True
    return False
