"""Shortest paths for the guide's disc: a visibility graph of the grown obstacles' corners,
searched by a lazy A*, every segment tested on the exact polygons.

**The graph.** The guide is a disc of radius ``r``; its centre must stay out of every
obstacle ``O`` grown by the disc (the configuration-space obstacle ``O + disc(r)``,
Lozano-Perez, *Spatial planning: a configuration space approach*, IEEE Trans. Computers 1983)
and ``r`` inside the bounds. Grow instead by the regular polygon ``K`` with ``N`` vertices at
the fixed angles ``2 pi j / N`` whose *inscribed* circle has radius ``r' = r + eta``: then
``O + disc(r') <= O + K <= O + disc(R)`` with the circumradius ``R = r' / cos(pi / N)``. In
the polygonal free space (bounds shrunk by ``r`` minus ``O + K``) a shortest path is a
polyline that bends only at reflex vertices of the free space, tangentially (de Berg et al.,
*Computational Geometry*, 3rd ed., Lemma 15.1; the "tangent graph" of Liu & Arimoto, IJRR
1992). Those vertices are points ``v + R k_j`` of a convex obstacle corner ``v`` whose
direction ``j`` lies in the corner's outward normal cone, widened by ``pi / N`` on each side
for the vertices that carry the grown edges: they, inside the search's region and ``r``
inside the bounds, and the leg's two waypoints are the nodes. A segment between nodes is
an edge when it keeps ``r`` from every obstacle edge
(:func:`camtrack.kernels.guide.segment_code`; a distance within ``delta`` of ``r`` counts as
blocked). Every segment of the polygonal free space keeps ``r' = r + eta``, so it is an edge.

**What that gives.** Every path found keeps the disc clear (the route checks it once more
with shapely). A path is found whenever the disc of radius ``R`` can pass, i.e. whenever the
narrowest passage on the way is wider than ``2 R = 2 (r + eta) / cos(pi / N)``: a band of
relative width ``1 / cos(pi / N) - 1`` above ``2 r`` (1.2e-3 at ``N`` = :data:`SIDES` = 64,
4.7e-6 at :data:`SIDES_FINE` = 1024, plus ``eta`` = 1e-7 scene units) where the answer may be
no although a path exists. :mod:`camtrack.guide.route` searches a second time with
``SIDES_FINE`` when the leg might lie in the first band. The path is no longer than the
shortest path of the polygonal free space, itself no longer than the exact one for ``R``.

**Search.** :class:`Search` wraps :func:`camtrack.kernels.guide.astar_run` (lazy A*,
tangent successors only, taut bends) and runs it in chunks of :data:`CHUNK` pops, so that
the caller's deadline or cancellation is seen within milliseconds.

**Wraps.** Around a corner the shortest path follows ``K``: ``N / 4`` short segments per
right angle, and every vertex becomes a sample of the guide. :func:`coarsen` replaces each
run of vertices around one corner by the fewest segments (each turning at most 90 degrees,
on lines tangent to the circle of radius ``r'`` about the corner, so still ``r'`` from it)
that are clear: a right-angled corner in one to three segments instead of sixteen, for at
most ``(2 k tan(theta / 2k) - theta) r'`` of extra length per turn of ``theta`` in ``k``
segments.

**Why this method** (measured on this repository's scenes and maps, CPU time): the grid A*
it replaces answered according to the grid's phase and resolution (on walls whose gap is
within 5% of the guide's diameter it found 1 of 131 feasible legs; at radius 0.45 it called
119 of 127 MovingAI problems of ``room-32-32-4`` unreachable, at 0.3 it called 8 of 30
far-apart connected pairs of the Westport floor unreachable) and cost 3-8 ms median per
leg on the real maps. Exact free-space polygons (bounds minus the obstacles buffered by
GEOS) cost 25-480 ms per radius on the AWS warehouse map (6566 vertices) before any search,
and a constrained Delaunay triangulation of them about 5 us per vertex (10-30 ms on the
paper's clutter). This search reads only the corners near the leg and decides visibility
only for the segments it pops: 0.3-9 ms per bundled tour, 0.4-6.5 ms median per far-apart
pair on the real maps, 2-5 ms for a tour through four rooms of a 4000 x 4000 px map (12 ms
with 4321 obstacles, 8.6 of them in :func:`~camtrack.scene.waypoints.check_waypoints`), and
never longer than the MovingAI octile optimum.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from camtrack.guide.index import GuideIndex
from camtrack.kernels.edges import DELTA
from camtrack.kernels.guide import CLEAR, FOUND, GROW, RUNNING, astar_run, corner_nodes, segment_codes
from camtrack.termination import Termination

__all__ = ["CHUNK", "SIDES", "SIDES_FINE", "Found", "Search", "SearchTimeout", "coarsen", "margins"]

#: Vertices of the polygon K grown around each corner (first search, and the second one);
#: powers of two (the kernels reduce indices with a bit mask).
SIDES = 64
SIDES_FINE = 1024
#: Pops per call of the compiled search between two looks at the deadline.
CHUNK = 512


class SearchTimeout(ValueError):
    """Planning the guide's path passed its deadline or was cancelled (a ValueError, as the
    grid search's timeout was)."""


def margins(index: GuideIndex) -> tuple[float, float]:
    """``(eta, delta)``: the nodes' margin beyond the radius and the band of clearance
    distances the compiled test leaves undecided, both scaled to the coordinates."""
    return max(1e-7, 1e-10 * index.scale), max(DELTA, 1e-12 * index.scale)


@dataclass(frozen=True, eq=False)
class Found:
    """A path from the search.

    Attributes
    ----------
    xy : ndarray, shape (m, 2)
        Vertices from the start waypoint to the goal waypoint.
    corner : ndarray of int, shape (m,)
        Index (into ``index.corner_xy``) of the corner each vertex wraps, -1 for waypoints.
    length : float
    """

    xy: np.ndarray
    corner: np.ndarray
    length: float


def _nodes(index: GuideIndex, region: tuple[float, float, float, float], radius: float, sides: int,
           a: np.ndarray, b: np.ndarray) -> tuple[tuple, tuple, tuple, np.ndarray]:
    """Node and corner arrays for the kernel, the polygon geometry, and each corner's index."""
    eta, _ = margins(index)
    step = 2.0 * math.pi / sides
    rad = (radius + eta) / math.cos(math.pi / sides)
    x0, y0, x1, y1 = region
    cxy = index.corner_xy
    cid = np.nonzero((cxy[:, 0] >= x0 - rad) & (cxy[:, 0] <= x1 + rad)
                     & (cxy[:, 1] >= y0 - rad) & (cxy[:, 1] <= y1 + rad))[0]
    lo = np.ceil((index.corner_normal[cid] - math.pi / sides) / step - 1e-9).astype(np.int64)
    hi = np.floor((index.corner_normal[cid] + index.corner_turn[cid] + math.pi / sides) / step + 1e-9)
    count = hi.astype(np.int64) - lo + 1
    start = 2 + np.concatenate([[0], np.cumsum(count)[:-1]]).astype(np.int64)
    kc, ks = np.cos(np.arange(sides) * step), np.sin(np.arange(sides) * step)
    xmin, ymin, xmax, ymax = index.bounds
    box = np.array([max(x0, xmin + radius), max(y0, ymin + radius), min(x1, xmax - radius), min(y1, ymax - radius)])
    cx, cy = np.ascontiguousarray(cxy[cid, 0]), np.ascontiguousarray(cxy[cid, 1])
    nodes = corner_nodes(np.asarray(a, float), np.asarray(b, float), cx, cy, lo, count, kc, ks, float(rad), box)
    return nodes, (cx, cy, lo, start, count), (kc, ks, float(rad), int(sides)), cid


class Search:
    """One lazy A* from ``a`` to ``b`` over the nodes inside ``region`` (see the module
    docstring), run in chunks by :meth:`run`.

    Attributes
    ----------
    status : int
        :data:`~camtrack.kernels.guide.RUNNING` until :data:`~camtrack.kernels.guide.FOUND` or
        :data:`~camtrack.kernels.guide.NO_PATH`.
    """

    def __init__(self, index: GuideIndex, a: np.ndarray, b: np.ndarray, radius: float,
                 region: tuple[float, float, float, float], sides: int) -> None:
        self.index = index
        self.radius = float(radius)
        self.nodes, self.corners, self.geo, self.cid = _nodes(index, region, radius, sides, a, b)
        self.delta = margins(index)[1]
        n = len(self.nodes[0])
        self.state = (np.full(n, np.inf), np.zeros(n, np.bool_), np.full(n, -1, np.int64), np.zeros(n, np.int8))
        cap = n + (1 << 12)  # the kernel wants room for n + 2 pushes before it expands a node
        self.heap = (np.empty(cap), np.empty(cap), np.empty(cap, np.int64), np.empty(cap, np.int64),
                     np.empty(cap, np.int8))
        self.counters = np.zeros(3, np.int64)
        self.stamp = np.zeros(max(index.n_edges, 1), np.int64)
        self.size = 0
        self.status = RUNNING

    @property
    def expanded(self) -> int:
        """Nodes expanded so far."""
        return int(self.counters[0])

    def run(self, stop: Termination, chunks: int | None = None) -> int:
        """Search on, for at most ``chunks`` chunks of :data:`CHUNK` pops (None: to the
        end); returns :attr:`status`.

        Raises
        ------
        SearchTimeout
            When ``stop`` says so (polled after every chunk).
        """
        done = 0
        while self.status == RUNNING and (chunks is None or done < chunks):
            status, self.size = astar_run(self.nodes, self.corners, self.geo, self.index.grid, self.radius,
                                          self.delta, self.state, self.heap, self.size, self.counters, self.stamp,
                                          CHUNK)
            if status == GROW:
                self.heap = tuple(np.concatenate([h, np.empty_like(h)]) for h in self.heap)
                continue
            self.status = status
            if status == RUNNING:
                done += 1
                if stop.done():
                    raise SearchTimeout(f"planning the guide's path stopped: {stop.reason()}")
        return self.status

    def found(self) -> Found | None:
        """The path found (None unless :attr:`status` is FOUND)."""
        if self.status != FOUND:
            return None
        parent = self.state[2]
        chain = [1]
        while chain[-1] != 0:
            chain.append(int(parent[chain[-1]]))
        chain = np.asarray(chain[::-1], np.int64)
        ncor = self.nodes[2][chain]
        corner = np.where(ncor >= 0, self.cid[np.maximum(ncor, 0)], -1)
        return Found(np.column_stack([self.nodes[0][chain], self.nodes[1][chain]]), corner, float(self.state[0][1]))


def _meet(p: np.ndarray, d: np.ndarray, q: np.ndarray, e: np.ndarray) -> np.ndarray | None:
    """Intersection of the lines p + t d and q + s e (None when parallel)."""
    den = d[0] * e[1] - d[1] * e[0]
    if abs(den) <= 1e-12 * math.hypot(*d) * math.hypot(*e):
        return None
    t = ((q[0] - p[0]) * e[1] - (q[1] - p[1]) * e[0]) / den
    return p + t * d


def _wrap(p_in: np.ndarray, d_in: np.ndarray, p_out: np.ndarray, d_out: np.ndarray, v: np.ndarray,
          r_in: float, k: int) -> np.ndarray | None:
    """k vertices turning from the line (p_in, d_in) to (p_out, d_out) around v along lines
    tangent to the circle of radius ``r_in`` (None when a pair of lines is parallel)."""
    theta = math.atan2(d_in[0] * d_out[1] - d_in[1] * d_out[0], float(d_in @ d_out))
    sgn = 1.0 if theta > 0 else -1.0
    u_in = d_in / math.hypot(*d_in)
    lines = [(p_in, d_in)]
    for i in range(1, k):
        c, s = math.cos(theta * i / k), math.sin(theta * i / k)
        d = np.array([c * u_in[0] - s * u_in[1], s * u_in[0] + c * u_in[1]])
        lines.append((v - sgn * r_in * np.array([-d[1], d[0]]), d))
    lines.append((p_out, d_out))
    out = []
    for (p, d), (q, e) in zip(lines[:-1], lines[1:]):
        x = _meet(p, d, q, e)
        if x is None:
            return None
        out.append(x)
    return np.asarray(out)


def coarsen(index: GuideIndex, found: Found, radius: float) -> np.ndarray:
    """The path with each run of vertices around one corner replaced by the fewest
    segments that are clear and ``radius`` inside the bounds (see the module docstring);
    returns the vertices (m', 2)."""
    xy, corner = found.xy, found.corner
    eta, delta = margins(index)
    xmin, ymin, xmax, ymax = index.bounds
    lo, hi = np.array([xmin + radius, ymin + radius]), np.array([xmax - radius, ymax - radius])
    stamp = np.zeros(max(index.n_edges, 1), np.int64)
    tag = 1
    out = [xy[0]]
    i = 1
    while i < len(xy) - 1:
        e = i
        while e + 1 < len(xy) - 1 and corner[e + 1] == corner[i]:
            e += 1
        run = xy[i:e + 1]
        d_in, d_out = xy[i] - xy[i - 1], xy[e + 1] - xy[e]
        theta = abs(math.atan2(d_in[0] * d_out[1] - d_in[1] * d_out[0], float(d_in @ d_out)))
        k0 = max(1, math.ceil(theta / (math.pi / 2) - 1e-9))
        best = run
        for k in range(k0, len(run)):  # fewest segments first
            verts = _wrap(xy[i], d_in, xy[e], d_out, index.corner_xy[corner[i]], radius + eta, k)
            if (verts is None or (verts[0] - out[-1]) @ d_in < 0 or (xy[e + 1] - verts[-1]) @ d_out < 0
                    or np.any(verts < lo) or np.any(verts > hi)):
                continue
            chain = np.vstack([out[-1], verts, xy[e + 1]])
            codes = segment_codes(chain[:-1], chain[1:], float(radius), delta, index.grid, stamp, tag)
            tag += len(codes)
            if np.all(codes == CLEAR):
                best = verts
                break
            if k >= k0 + 5:
                break
        out.extend(best)
        i = e + 1
    out.append(xy[-1])
    return np.asarray(out)
