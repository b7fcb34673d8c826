"""The guide's route: a polyline through the tour's waypoints, in order, whose every segment
keeps the guide's disc clear of every obstacle and inside the bounds.

Each leg (consecutive waypoints ``a``, ``b``) is, in order of cost:

1. **straight**, when the segment ``a b`` is clear (:meth:`RoutePlanner.straight`);
2. **searched** (:class:`camtrack.guide.search.Search`) with nodes inside a *region*, a box
   around ``a`` and ``b`` (half the leg's length, at least four corner radii, beyond them), so
   that a leg inside one room reads only the corners near it. A path of length ``L`` found
   inside the region is the shortest of the whole scene when the region holds every point
   ``x`` with ``|a x| + |x b| <= L`` (an ellipse with foci ``a`` and ``b``: a path that leaves
   it is longer); otherwise the region takes in that ellipse's bounding box and the search
   runs again. When the region has no path, the whole scene is searched from ``a`` and from
   ``b`` in turns until one search ends: a path, or the proof that there is none, at the
   cost of the smaller of the two sides (a waypoint shut in a small room is found out at
   once, whatever the size of the map);
3. **narrowly blocked**: with no path at ``r``, a search at ``r cos(pi / N) - 2 eta`` (whose
   band ends below ``r``) tells whether the leg is within the first search's band
   (:mod:`camtrack.guide.search`); if it is, the leg is searched once more with the finer
   polygon :data:`camtrack.guide.search.SIDES_FINE`;
4. **blocked**: :func:`camtrack.guide.passage.blocked_error` names the narrowest passage on
   the way, its width and the largest radius that passes.

The searched legs are coarsened (:func:`camtrack.guide.search.coarsen`) and the whole
polyline is checked once more, exactly, by :func:`camtrack.guide.index.clear_exact`
(:func:`camtrack.guide.index.segments_clear` against the obstacles near each segment).
"""

from __future__ import annotations

import math

import numpy as np
import shapely

from camtrack.errors import GuideError, fmt_point
from camtrack.guide.index import GuideIndex, clear_exact, ends_inside, guide_index
from camtrack.guide.passage import blocked_error
from camtrack.guide.search import SIDES, SIDES_FINE, Found, Search, SearchTimeout, coarsen, margins
from camtrack.kernels.guide import AMBIGUOUS, CLEAR, RUNNING, segment_codes
from camtrack.params import Params
from camtrack.scene.model import Scene
from camtrack.termination import Termination

__all__ = ["RoutePlanner", "ellipse_box"]

Box = tuple[float, float, float, float]


def ellipse_box(a: np.ndarray, b: np.ndarray, length: float) -> Box:
    """Bounding box of the ellipse ``{x : |a x| + |x b| <= length}`` (foci ``a``, ``b``)."""
    c = (a + b) / 2.0
    f = float(np.hypot(*(b - a))) / 2.0
    major = max(length / 2.0, f)
    minor = math.sqrt(max(major * major - f * f, 0.0))
    ux, uy = ((b - a) / (2.0 * f)) if f > 0 else (1.0, 0.0)
    ex = math.sqrt((major * ux) ** 2 + (minor * uy) ** 2)
    ey = math.sqrt((major * uy) ** 2 + (minor * ux) ** 2)
    return (c[0] - ex, c[1] - ey, c[0] + ex, c[1] + ey)


def _clip(box: Box, bounds: Box) -> Box:
    return (max(box[0], bounds[0]), max(box[1], bounds[1]), min(box[2], bounds[2]), min(box[3], bounds[3]))


def _covers(outer: Box, inner: Box) -> bool:
    return outer[0] <= inner[0] and outer[1] <= inner[1] and outer[2] >= inner[2] and outer[3] >= inner[3]


class RoutePlanner:
    """The route through a tour's waypoints (see the module docstring).

    Attributes
    ----------
    expanded : int
        Nodes expanded by every search so far (the guide's ``grid_expanded``).
    """

    def __init__(self, scene: Scene, wps: np.ndarray, params: Params, deadline: float | Termination | None) -> None:
        self.scene = scene
        self.wps = wps
        self.index: GuideIndex = guide_index(scene)
        self.radius = float(params.guide_radius)
        self.stop = Termination.of(deadline)
        self.expanded = 0

    def check_time(self) -> None:
        if self.stop.done():
            raise SearchTimeout(f"planning the guide's path stopped: {self.stop.reason()}")

    def connect(self, a: np.ndarray, b: np.ndarray, radius: float, sides: int = SIDES) -> np.ndarray | None:
        """Vertices (m, 2) of a clear path from ``a`` to ``b`` for ``radius`` with polygons of
        ``sides`` vertices, or None when the search finds none (step 2 of the module
        docstring)."""
        bounds = self.index.bounds
        eta, _ = margins(self.index)
        rad = (radius + eta) / math.cos(math.pi / sides)
        margin = max(0.5 * float(np.hypot(*(b - a))), 4.0 * rad)
        region = _clip((min(a[0], b[0]) - margin, min(a[1], b[1]) - margin,
                        max(a[0], b[0]) + margin, max(a[1], b[1]) + margin), bounds)
        while True:
            search = Search(self.index, a, b, radius, region, sides)
            search.run(self.stop)
            self.expanded += search.expanded
            found = search.found()
            if found is None:
                break
            need = _clip(ellipse_box(a, b, found.length), bounds)
            if _covers(region, need):
                return coarsen(self.index, found, radius)
            region = (min(region[0], need[0]), min(region[1], need[1]),
                      max(region[2], need[2]), max(region[3], need[3]))
        if _covers(region, bounds):
            return None
        found = self._both_ways(a, b, radius, sides)
        return None if found is None else coarsen(self.index, found, radius)

    def _both_ways(self, a: np.ndarray, b: np.ndarray, radius: float, sides: int) -> Found | None:
        """Search the whole scene from ``a`` and from ``b`` in turns until one ends: a path,
        or the proof that there is none at the cost of the smaller side."""
        ways = (Search(self.index, a, b, radius, self.index.bounds, sides),
                Search(self.index, b, a, radius, self.index.bounds, sides))
        while all(w.status == RUNNING for w in ways):
            for w in ways:
                if w.run(self.stop, chunks=1) != RUNNING:
                    break
        self.expanded += sum(w.expanded for w in ways)
        fwd, bwd = ways[0].found(), ways[1].found()
        if fwd is not None:
            return fwd
        return None if bwd is None else Found(bwd.xy[::-1].copy(), bwd.corner[::-1].copy(), bwd.length)

    def leg(self, i: int) -> np.ndarray:
        """Vertices (m, 2) of a clear path from waypoint ``i`` to ``i + 1``.

        Raises
        ------
        GuideError
            When there is none (:func:`camtrack.guide.passage.blocked_error`).
        """
        a, b = self.wps[i], self.wps[i + 1]
        path = self.connect(a, b, self.radius)
        if path is not None:
            return path
        eta, _ = margins(self.index)
        # the first search's band at this radius ends below r: no path there means none at r
        below = self.radius * math.cos(math.pi / SIDES) - 2.0 * eta
        bracket = (0.0, self.radius)
        if below > 0:
            if self.connect(a, b, below) is None:
                bracket = (0.0, below)
            else:
                path = self.connect(a, b, self.radius, SIDES_FINE)
                bracket = (below, self.radius)
        if path is not None:
            return path
        raise blocked_error(self.index, self.scene.units, self.wps, i, self.radius,
                            lambda rho: self.connect(a, b, rho), self.stop, bracket)

    def clear(self, a: np.ndarray, b: np.ndarray) -> np.ndarray:
        """Whether each segment ``a[i] -> b[i]`` (arrays (n, 2)) keeps the guide's radius from
        every obstacle with both ends that far inside the bounds (n,): decided by the compiled
        test, and by :func:`camtrack.guide.index.clear_exact` where that one leaves it
        undecided (the bounds are convex, so the segment between such ends stays inside)."""
        a = np.ascontiguousarray(a, dtype=float).reshape(-1, 2)
        b = np.ascontiguousarray(b, dtype=float).reshape(-1, 2)
        r = self.radius
        inside = ends_inside(self.index.bounds, r, a, b)
        stamp = np.zeros(max(self.index.n_edges, 1), np.int64)
        codes = segment_codes(a, b, r, margins(self.index)[1], self.index.grid, stamp, 1)
        out = (codes == CLEAR) & inside
        unsure = np.nonzero((codes == AMBIGUOUS) & inside)[0]
        if len(unsure):
            out[unsure] = clear_exact(self.index, r, a[unsure], b[unsure])
        return out

    def room(self, p: np.ndarray) -> np.ndarray:
        """Each point's (n, 2) clearance beyond the radius (n,): its distance to the nearest
        obstacle or edge of the bounds, minus ``radius``."""
        p = np.asarray(p, dtype=float).reshape(-1, 2)
        xmin, ymin, xmax, ymax = self.index.bounds
        out = np.minimum.reduce([p[:, 0] - xmin, xmax - p[:, 0], p[:, 1] - ymin, ymax - p[:, 1]])
        if len(p) and len(self.index.geoms):
            which, dist = self.index.tree.query_nearest(shapely.points(p), return_distance=True, all_matches=False)
            np.minimum.at(out, which[0], dist)
        return out - self.radius

    def straight(self) -> np.ndarray:
        """Whether each leg's straight segment is clear (k - 1,) (:meth:`clear`; the waypoints
        lie ``radius`` inside the bounds)."""
        return self.clear(self.wps[:-1], self.wps[1:])

    def polyline(self) -> tuple[np.ndarray, np.ndarray]:
        """The polyline (m, 2) and the vertex index of every waypoint (k,)."""
        wps = self.wps
        direct = self.straight()
        parts = [wps[:1]]
        vidx = [0]
        count = 1
        for i in range(len(wps) - 1):
            self.check_time()
            leg = wps[i:i + 2] if direct[i] else _drop_near(self.leg(i), 1e-3 * margins(self.index)[0])
            parts.append(leg[1:])
            count += len(leg) - 1
            vidx.append(count - 1)
        poly = np.concatenate(parts)
        bad = np.nonzero(~clear_exact(self.index, self.radius, poly[:-1], poly[1:]))[0]
        if len(bad):  # the search's own test is stricter than this one: a fault, say where
            j = int(bad[0])
            leg_i = int(np.searchsorted(np.asarray(vidx), j, side="right")) - 1
            raise GuideError(f"waypoints[{leg_i + 1}]",
                             f"segment {j} of the planned path ({fmt_point(poly[j])} to {fmt_point(poly[j + 1])}), on "
                             f"the leg from waypoint {leg_i} to {leg_i + 1}, failed the exact clearance check")
        return poly, np.asarray(vidx, dtype=np.int64)


def _drop_near(leg: np.ndarray, tol: float) -> np.ndarray:
    """The leg's vertices (m, 2) without the interior ones within ``tol`` of the vertex kept
    before them or of the leg's end: a corner a search puts a round-off away from a waypoint
    makes a segment too short to sample or to measure (GEOS returns NaN for its distance).
    ``tol`` is a thousandth of the search's clearance margin, so the segments stay clear."""
    keep = [0]
    for j in range(1, len(leg) - 1):
        if math.dist(leg[j], leg[keep[-1]]) > tol and math.dist(leg[j], leg[-1]) > tol:
            keep.append(j)
    keep.append(len(leg) - 1)
    return leg[keep]
