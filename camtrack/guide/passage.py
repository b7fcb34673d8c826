"""The passage that blocks a leg: where it is, how wide it is, and the largest guide radius
that passes it.

For a leg from ``a`` to ``b`` let ``rho*`` be the largest radius whose disc can move from
``a`` to ``b``: the maximin clearance over all paths, its *bottleneck*. The disc of radius
``rho*`` jammed in the bottleneck touches two obstacle features (edges, or a side of the
bounds) at diametrically opposite points, so the bottleneck is a *passage*: a pair of
features at distance ``2 rho*``, the segment between their closest points (the passage's
*gap*) crossed by every path (the two features and the gap separate ``a`` from ``b`` once
the radius passes ``rho*``).

:func:`blocked_error` finds it in two steps:

1. bisection on the radius with the planner's own search (``solve``, see
   :mod:`camtrack.guide.route`) to a bracket ``lo <= rho* < hi`` a few thousandths wide,
   keeping the path found at ``lo``; the search finds a path whenever the disc of radius
   ``(rho + eta) / cos(pi / N)`` passes (:mod:`camtrack.guide.search`), so a failure at ``hi``
   bounds ``rho*`` by that;
2. among the pairs of edges (and sides of the bounds) at a distance in ``[2 lo, 2 hi (1 +
   band)]``, the narrowest one whose gap the path at ``lo`` crosses (both edges of such a
   pair lie within that distance of the path: those are found first, then the pairs among
   them by an STRtree query). A path with clearance ``lo`` crosses the gap of every passage
   on its way, and every such gap is at least ``2 lo`` long, so the pair found is a passage
   as narrow as the bottleneck, within the bracket.

The message gives its width (the pair's exact distance, to three significant digits), the
middle of its gap (to a fortieth of the width), and ``lo`` rounded down to three significant
digits as the radius that passes (checked by planning the leg with it). When not even a
point guide (radius 0) can go, no passage joins the two waypoints, and the message says so.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np
import shapely

from camtrack.errors import GuideError, fmt_point
from camtrack.guide.index import GuideIndex
from camtrack.guide.search import SIDES, SearchTimeout, margins
from camtrack.termination import Termination

__all__ = ["BRACKET", "blocked_error", "narrowest_passage"]

#: Relative width of the bisection's final bracket.
BRACKET = 2e-3

Solve = Callable[[float], "np.ndarray | None"]


def _floor3(x: float) -> float:
    """``x`` rounded down to three significant digits (0 for x <= 0)."""
    if x <= 0:
        return 0.0
    q = 10.0 ** (math.floor(math.log10(x)) - 2)
    return math.floor(x / q) * q


def narrowest_passage(index: GuideIndex, path: np.ndarray, lo: float, hi: float) -> tuple[float, np.ndarray]:
    """``(width, middle)`` of the narrowest passage that ``path`` (vertices (m, 2), clear by
    ``lo``) crosses, among the pairs of edges or sides of the bounds at a distance below
    what a failed search at ``hi`` allows (see the module docstring)."""
    eta, _ = margins(index)
    xmin, ymin, xmax, ymax = index.bounds
    sides = np.array([[xmin, ymin, xmax, ymin], [xmax, ymin, xmax, ymax], [xmax, ymax, xmin, ymax],
                      [xmin, ymax, xmin, ymin]], dtype=float)
    lines = shapely.linestrings(np.vstack([index.grid.edges, sides]).reshape(-1, 2, 2))
    top = 2.0 * (hi + eta) / math.cos(math.pi / SIDES) * (1.0 + 1e-6)
    route = shapely.linestrings(path)
    lines = lines[shapely.dwithin(lines, route, top)]  # both sides of a crossed passage are this near
    i, j = shapely.STRtree(lines).query(lines, predicate="dwithin", distance=top)
    keep = i < j
    i, j = i[keep], j[keep]
    d = shapely.distance(lines[i], lines[j])
    keep = (d >= 2.0 * lo * (1.0 - 1e-9)) & (d <= top)
    i, j, d = i[keep], j[keep], d[keep]
    if len(d) == 0:  # cannot happen (the bottleneck is such a pair): say where the path is tightest
        mid = path[len(path) // 2]
        return 2.0 * lo, mid
    gaps = shapely.shortest_line(lines[i], lines[j])
    off = shapely.distance(gaps, route)
    crossed = off <= 1e-9 * index.scale
    k = int(np.argmin(np.where(crossed, d, np.inf))) if crossed.any() else int(np.argmin(off))
    return float(d[k]), shapely.get_coordinates(gaps[k]).mean(axis=0)


def blocked_error(index: GuideIndex, units: str, wps: np.ndarray, i: int, radius: float, solve: Solve,
                  stop: Termination, bracket: tuple[float, float] | None = None) -> GuideError:
    """The :class:`GuideError` for the leg from waypoint ``i`` to ``i + 1``, which has no path
    for ``radius``: the passage that blocks it, its width and a radius that passes, or that
    no passage joins the two waypoints.

    Parameters
    ----------
    index : GuideIndex
    units : str
        The scene's unit of length, for the message.
    wps : ndarray, shape (k, 2)
    i : int
    radius : float
    solve : callable
        ``solve(rho)``: the leg's path (vertices (m, 2)) for a guide of radius ``rho``, or None.
    stop : Termination
    bracket : (float, float), optional
        ``(lo, hi)`` already known: a path exists at ``lo`` (or ``lo == 0``), none at ``hi``.

    Raises
    ------
    SearchTimeout
        When ``stop`` says so.
    """
    a, b = wps[i], wps[i + 1]
    head = (f"waypoint {i + 1} at {fmt_point(b)} cannot be reached from waypoint {i} at {fmt_point(a)} "
            f"by a guide of radius {radius:g}")
    lo, hi = bracket if bracket is not None else (0.0, radius)
    path = solve(lo)
    if path is None:
        return GuideError(f"waypoints[{i + 1}]", f"{head}: no passage joins them, whatever the guide's radius "
                                                 "(they lie in separate parts of the free space)")
    while hi - lo > BRACKET * hi:
        if stop.done():
            raise SearchTimeout(f"planning the guide's path stopped: {stop.reason()}")
        mid = 0.5 * (lo + hi)
        got = solve(mid)
        if got is None:
            hi = mid
        else:
            lo, path = mid, got
    width, x = narrowest_passage(index, path, lo, hi)
    fit = _floor3(lo)
    tail = f"; feasible with guide_radius <= {fit:g}" if fit == lo or solve(fit) is not None else ""
    dec = max(0, -math.floor(math.log10(width / 20.0))) if width > 0 else 6  # to a fortieth of the width
    return GuideError(f"waypoints[{i + 1}]", f"{head}: blocked by a passage {width:.3g} {units} wide at "
                                             f"[{x[0]:.{dec}f}, {x[1]:.{dec}f}]{tail}")
