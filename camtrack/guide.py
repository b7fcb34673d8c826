"""The tour guide's path: a collision-free walk through the tour's waypoints, sampled in time.

The seed paper (Li & Yu 1999, section 4) splits the planner into "a path planning
module that computes sequences of holonomic motions for the target, and a motion
tracking module that computes tracking motions for the viewpoint". This module is the
first part. The guide is a disc of radius ``guide_radius`` moving holonomically; its
path is planned in three stages:

1. **Grid.** The workspace ``scene.bounds`` is divided into ``params.grid = (cols,
   rows)`` cells. A cell is free when its centre lies at least ``guide_radius`` inside
   the bounds and at least ``guide_radius`` from every obstacle. *Every* obstacle blocks
   the guide, including view-only ones (a guide standing inside a curtain could never be
   seen). The free test is exact: ``shapely.contains_xy`` against an outer and an inner
   polygonal approximation of the ``guide_radius`` neighbourhood settles almost every
   cell, and the thin band between the two is decided by exact ``shapely.distance``.
2. **Search.** Each waypoint is attached to the nearest free cell that it reaches by an
   exactly clear straight segment, and :func:`camtrack.gridsearch.astar_grid` (8-connected,
   octile costs, no corner cutting) joins consecutive waypoints. A leg whose straight
   segment is already clear skips the search.
3. **Shortening.** Each leg's cell path (collinear runs merged) is shortened greedily: from
   the current vertex, jump to the furthest later vertex of the same leg whose segment is
   exactly clear. Waypoints always stay polyline vertices, so the guide passes through
   them in order. A segment is *clear* when its distance to the union of all obstacles is
   ``>= guide_radius`` (``> 0`` when the radius is 0) and both of its end points lie
   ``guide_radius`` inside the bounds (the bounds are convex, so the swept disc then stays
   inside). These tests run on exact polygons, vectorised over arrays of LineStrings.

   Segments between adjacent cell centres can clip an obstacle corner (the raster only
   checks the centres). When a leg cannot be shortened into clear segments the leg is
   planned again on a *conservative* grid whose centres keep ``guide_radius + half a cell
   diagonal`` of clearance; there every segment between adjacent centres is clear, so
   only a leg that has no path on that grid fails, with a :class:`GuideError`.

**Time.** Samples are evenly spaced in time, ``t_k = k * dt``. Along the polyline the
guide walks at most ``guide_speed``: each leg between consecutive waypoints of length
``L_i`` gets ``n_i = ceil(L_i / (guide_speed * dt))`` steps of equal arc length
``L_i / n_i <= guide_speed * dt`` (the step is shrunk slightly per leg rather than making
the last step of the tour shorter). Every waypoint is therefore a sample exactly
(``xy[waypoint_index] == waypoints``) and the last sample is the last waypoint.

**Heading.** With ``params.guide_heading_deg`` set, the heading is that constant (the
paper's figures move the guide "sidewise"). Otherwise it follows the direction of the
polyline segment being walked, rate limited to ``max_turn_rate_deg * dt`` per step; the
first sample takes the first segment's direction.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np
import shapely

from camtrack.gridsearch import GridSearchError, NoPathError, SearchTimeout, astar_grid
from camtrack.params import Params
from camtrack.errors import GuideError, SceneError
from camtrack.scene.model import Scene
from camtrack.scene.waypoints import check_waypoints

__all__ = ["GuideError", "GuidePath", "plan_guide", "segments_clear"]



@dataclass(frozen=True, eq=False)
class GuidePath:
    """The guide's motion, sampled evenly in time.

    Attributes
    ----------
    t : ndarray, shape (N,)
        Sample times, ``t[k] = k * dt``.
    xy : ndarray, shape (N, 2)
        Guide positions; consecutive samples are at most ``guide_speed * dt`` apart.
    theta : ndarray, shape (N,)
        Guide heading (radians, in ``[-pi, pi)``).
    polyline : ndarray, shape (m, 2)
        The shortened collision-free path through all waypoints (waypoints are vertices).
    waypoint_index : ndarray of int, shape (k,)
        The sample at each waypoint (``xy[waypoint_index[i]] == waypoints[i]``),
        non-decreasing.
    grid_expanded : int
        Total A* expansions over all legs.
    """

    t: np.ndarray
    xy: np.ndarray
    theta: np.ndarray
    polyline: np.ndarray
    waypoint_index: np.ndarray
    grid_expanded: int

    @property
    def n(self) -> int:
        """Number of samples ``N``."""
        return len(self.t)


# ---------------------------------------------------------------------------- geometry
def _fmt(p: np.ndarray) -> str:
    return f"[{float(p[0]):g}, {float(p[1]):g}]"


def _obstacle_geometry(scene: Scene) -> shapely.Geometry | None:
    """Union of every obstacle (all of them block the guide), or None when there are none."""
    if not scene.obstacles:
        return None
    g = scene.any_geometry
    return None if g.is_empty else g


def segments_clear(
    geom: shapely.Geometry | None,
    bounds: tuple[float, float, float, float],
    radius: float,
    a: np.ndarray,
    b: np.ndarray,
) -> np.ndarray:
    """Exact clearance test of segments for a disc of ``radius`` swept along them.

    Parameters
    ----------
    geom : shapely geometry or None
        The obstacles (None: no obstacles).
    bounds : (xmin, ymin, xmax, ymax)
    radius : float
    a, b : ndarray, shape (n, 2)
        Segment end points (``a[i] == b[i]`` tests a point).

    Returns
    -------
    ndarray of bool, shape (n,)
        True where the segment's distance to ``geom`` is ``>= radius`` (``> 0`` for a
        zero radius) and both end points lie ``radius`` inside ``bounds``.
    """
    a = np.asarray(a, dtype=float).reshape(-1, 2)
    b = np.asarray(b, dtype=float).reshape(-1, 2)
    xmin, ymin, xmax, ymax = bounds
    ends = np.concatenate([a, b], axis=1)  # (n, 4)
    ok = (
        (ends[:, 0::2] >= xmin + radius).all(axis=1)
        & (ends[:, 0::2] <= xmax - radius).all(axis=1)
        & (ends[:, 1::2] >= ymin + radius).all(axis=1)
        & (ends[:, 1::2] <= ymax - radius).all(axis=1)
    )
    if geom is None or not ok.any():
        return ok
    idx = np.nonzero(ok)[0]
    same = np.all(a[idx] == b[idx], axis=1)
    shapes = np.empty(len(idx), dtype=object)
    if same.any():
        shapes[same] = shapely.points(a[idx[same]])
    if (~same).any():
        shapes[~same] = shapely.linestrings(np.stack([a[idx[~same]], b[idx[~same]]], axis=1))
    d = shapely.distance(geom, shapes)
    ok[idx] = d >= radius if radius > 0 else d > 0
    return ok


def _clear_centres(
    geom: shapely.Geometry | None,
    bounds: tuple[float, float, float, float],
    margin: float,
    clearance: float,
    cols: int,
    rows: int,
) -> np.ndarray:
    """Free cells of the workspace grid: centres ``margin`` inside the bounds and
    ``clearance`` from ``geom``.

    Returns
    -------
    ndarray of bool, shape (rows, cols)
        Row 0 is the bottom row (``y = ymin + cell_height / 2``).
    """
    xmin, ymin, xmax, ymax = bounds
    cw, ch = (xmax - xmin) / cols, (ymax - ymin) / rows
    xs = xmin + (np.arange(cols) + 0.5) * cw
    ys = ymin + (np.arange(rows) + 0.5) * ch
    free = (
        ((ys >= ymin + margin) & (ys <= ymax - margin))[:, None]
        & ((xs >= xmin + margin) & (xs <= xmax - margin))[None, :]
    )
    if geom is None or not free.any():
        return free
    # Exact edge geometry in a compiled kernel; centres within DELTA of the decision
    # (distance == clearance, or on a boundary) are decided by shapely.
    from camtrack.kernels import AMBIGUOUS, EdgeGrid, clear_grid, near_cells

    grid = EdgeGrid.build(geom, bounds)
    codes = clear_grid(xs, ys, float(clearance), near_cells(grid, clearance), grid.edges, grid.start, grid.items,
                       grid.inside, grid.origin[0], grid.origin[1], grid.cell, grid.shape[0], grid.shape[1])
    r_amb, c_amb = np.nonzero((codes == AMBIGUOUS) & free)
    if len(r_amb):
        pts = shapely.points(xs[c_amb], ys[r_amb])
        hit = shapely.distance(geom, pts) < clearance if clearance > 0 else shapely.intersects(geom, pts)
        codes[r_amb, c_amb] = hit.astype(np.uint8)
    free &= codes == 0
    return free


# ---------------------------------------------------------------------------- planner
class _Planner:
    """The state of one :func:`plan_guide` call (grids are built lazily and cached)."""

    def __init__(self, scene: Scene, wps: np.ndarray, params: Params, deadline: float | None) -> None:
        self.scene = scene
        self.wps = wps
        self.params = params
        self.deadline = deadline
        self.geom = _obstacle_geometry(scene)
        self.bounds = tuple(float(v) for v in scene.bounds)
        self.radius = float(params.guide_radius)
        self.cols, self.rows = (int(v) for v in params.grid)
        xmin, ymin, xmax, ymax = self.bounds
        self.cw = (xmax - xmin) / self.cols
        self.ch = (ymax - ymin) / self.rows
        self.expanded = 0
        self._grids: dict[bool, np.ndarray] = {}
        self._cells: dict[tuple[bool, int], tuple[int, int] | None] = {}

    # -- grids -----------------------------------------------------------------
    def grid(self, conservative: bool) -> np.ndarray:
        if conservative not in self._grids:
            clearance = self.radius + (0.5 * math.hypot(self.cw, self.ch) if conservative else 0.0)
            self._grids[conservative] = _clear_centres(
                self.geom, self.bounds, self.radius, clearance, self.cols, self.rows
            )
        return self._grids[conservative]

    def centres(self, cells: np.ndarray) -> np.ndarray:
        """Cell ``(row, col)`` array (n, 2) to centre coordinates (n, 2)."""
        xmin, ymin = self.bounds[0], self.bounds[1]
        return np.stack([xmin + (cells[:, 1] + 0.5) * self.cw, ymin + (cells[:, 0] + 0.5) * self.ch], axis=1)

    def clear(self, a: np.ndarray, b: np.ndarray) -> np.ndarray:
        return segments_clear(self.geom, self.bounds, self.radius, a, b)

    def attach(self, i: int, conservative: bool) -> tuple[int, int] | None:
        """The nearest free cell that waypoint ``i`` reaches by a clear straight segment."""
        key = (conservative, i)
        if key in self._cells:
            return self._cells[key]
        grid = self.grid(conservative)
        p = self.wps[i]
        xmin, ymin = self.bounds[0], self.bounds[1]
        c0 = min(max(int(math.floor((p[0] - xmin) / self.cw)), 0), self.cols - 1)
        r0 = min(max(int(math.floor((p[1] - ymin) / self.ch)), 0), self.rows - 1)
        found: tuple[int, int] | None = None
        reach = 1
        step = min(self.cw, self.ch)
        while True:
            rs = slice(max(r0 - reach, 0), min(r0 + reach + 1, self.rows))
            cs = slice(max(c0 - reach, 0), min(c0 + reach + 1, self.cols))
            rr, cc = np.nonzero(grid[rs, cs])
            if len(rr):
                cells = np.stack([rr + rs.start, cc + cs.start], axis=1)
                ctr = self.centres(cells)
                dist = np.hypot(ctr[:, 0] - p[0], ctr[:, 1] - p[1])
                order = np.argsort(dist, kind="stable")
                ok = self.clear(np.broadcast_to(p, ctr.shape), ctr)[order]
                if ok.any():
                    j = order[int(np.argmax(ok))]
                    # cells beyond the window lie >= (reach + 0.5) cells from p
                    if dist[j] <= (reach + 0.5) * step or reach >= max(self.rows, self.cols):
                        found = (int(cells[j, 0]), int(cells[j, 1]))
                        break
            if reach >= max(self.rows, self.cols):
                break
            reach *= 2
        self._cells[key] = found
        return found

    # -- legs ------------------------------------------------------------------
    def leg(self, i: int, conservative: bool) -> np.ndarray | None:
        """Vertices (m, 2) of a clear path from waypoint ``i`` to ``i + 1``, or None
        when the grid path cannot be shortened into clear segments.

        Raises
        ------
        GuideError
            For a waypoint that attaches to no cell, or a leg with no grid path.
        """
        a, b = self.wps[i], self.wps[i + 1]
        ca = self.attach(i, conservative)
        cb = self.attach(i + 1, conservative)
        for j, c in ((i, ca), (i + 1, cb)):
            if c is None:
                raise GuideError(
                    f"waypoints[{j}]",
                    f"waypoint {j} at {_fmt(self.wps[j])} reaches no free cell of the "
                    f"{self.cols} x {self.rows} grid by a straight segment clear by "
                    f"guide_radius {self.radius:g}; the grid may be too coarse for this scene",
                )
        try:
            gp = astar_grid(self.grid(conservative), ca, cb, deadline=self.deadline)
        except NoPathError:
            what = "even on the conservative grid" if conservative else f"on the {self.cols} x {self.rows} grid"
            raise GuideError(
                f"waypoints[{i + 1}]",
                f"waypoint {i + 1} at {_fmt(b)} cannot be reached from waypoint {i} at {_fmt(a)}: "
                f"no collision-free path for a guide of radius {self.radius:g} {what}",
            ) from None
        self.expanded += gp.expanded
        cells = gp.cells
        if len(cells) > 2:  # keep only the cells where the direction changes
            d = np.diff(cells, axis=0)
            turn = np.any(d[1:] != d[:-1], axis=1)
            cells = np.concatenate([cells[:1], cells[1:-1][turn], cells[-1:]])
        verts = np.concatenate([a[None, :], self.centres(cells), b[None, :]])
        return self.shorten(verts)

    def shorten(self, verts: np.ndarray) -> np.ndarray | None:
        """Greedy furthest-visible shortcutting; None if some vertex sees no later one."""
        out = [verts[0]]
        k = 0
        m = len(verts) - 1
        while k < m:
            cand = verts[k + 1 :]
            ok = self.clear(np.broadcast_to(verts[k], cand.shape), cand)
            if not ok.any():
                return None
            k = k + 1 + int(np.nonzero(ok)[0][-1])
            out.append(verts[k])
        return np.asarray(out)

    def check_time(self) -> None:
        if self.deadline is not None and time.monotonic() > self.deadline:
            raise SearchTimeout("planning the guide's path passed its deadline")

    def polyline(self) -> tuple[np.ndarray, np.ndarray]:
        """The polyline (m, 2) and the vertex index of every waypoint (k,)."""
        wps = self.wps
        direct = self.clear(wps[:-1], wps[1:])
        parts = [wps[:1]]
        vidx = [0]
        count = 1
        for i in range(len(wps) - 1):
            self.check_time()
            if direct[i]:
                leg = wps[i : i + 2]
            else:
                leg = self.leg(i, conservative=False)
                if leg is None:
                    leg = self.leg(i, conservative=True)
                if leg is None:  # cannot happen: adjacent conservative centres are clear
                    raise GuideError(
                        f"waypoints[{i + 1}]",
                        f"waypoint {i + 1} at {_fmt(wps[i + 1])} cannot be reached from waypoint {i}: "
                        "no grid path could be made exactly clear of the obstacles",
                    )
            parts.append(leg[1:])
            count += len(leg) - 1
            vidx.append(count - 1)
        poly = np.concatenate(parts)
        # Final exact check of every segment (the legs were built from clear segments).
        bad = np.nonzero(~self.clear(poly[:-1], poly[1:]))[0]
        if len(bad):
            j = int(bad[0])
            leg_i = int(np.searchsorted(np.asarray(vidx), j, side="right")) - 1
            raise GuideError(
                f"waypoints[{leg_i + 1}]",
                f"segment {j} of the leg from waypoint {leg_i} to {leg_i + 1} is not clear of the obstacles",
            )
        return poly, np.asarray(vidx, dtype=np.int64)


# ---------------------------------------------------------------------------- timing
def _sample(poly: np.ndarray, vidx: np.ndarray, step: float, max_steps: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Arc-length samples: returns (s (N,), xy (N, 2), waypoint sample index (k,))."""
    seg = np.hypot(*np.diff(poly, axis=0).T)
    cum = np.concatenate([[0.0], np.cumsum(seg)])
    s_wp = cum[vidx]
    legs = np.diff(s_wp)
    # n_i = ceil(L_i / step) without adding a step for round-off when L_i is a multiple
    n = np.ceil(legs / step * (1.0 - 1e-12)).astype(np.int64)
    n[legs <= 0] = 0
    total = 1 + int(n.sum())
    if total > max_steps:
        raise GuideError(
            "params.max_steps",
            f"the tour is {cum[-1]:.6g} long and needs {total} samples at guide_speed * dt = {step:g} "
            f"per step, more than max_steps = {max_steps}",
        )
    leg_of = np.repeat(np.arange(len(legs)), n)
    start = np.concatenate([[0], np.cumsum(n)[:-1]])
    j = np.arange(total - 1) - start[leg_of]
    frac = j / np.maximum(n[leg_of], 1)
    s = np.concatenate([s_wp[leg_of] + frac * legs[leg_of], [cum[-1]]])
    widx = np.concatenate([[0], np.cumsum(n)])
    xy = np.stack([np.interp(s, cum, poly[:, 0]), np.interp(s, cum, poly[:, 1])], axis=1)
    return s, xy, widx


def _headings(
    poly: np.ndarray, s: np.ndarray, params: Params, dt: float, initial: float | None = None
) -> np.ndarray:
    """Heading per sample (N,): fixed, or the walked segment's direction, rate limited.

    ``initial`` (radians), when given, is the heading of sample 0; the rate limit then
    applies from sample 1 on.
    """
    n = len(s)
    if params.guide_heading_deg is not None:
        return np.full(n, _wrap(math.radians(params.guide_heading_deg)))
    d = np.diff(poly, axis=0)
    seg = np.hypot(d[:, 0], d[:, 1])
    good = np.nonzero(seg > 0)[0]
    if len(good) == 0:
        return np.full(n, _wrap(0.0 if initial is None else initial))
    ang = np.arctan2(d[good, 1], d[good, 0])
    cum_good = np.concatenate([[0.0], np.cumsum(seg)])[good]  # start arc of each real segment
    # the segment being walked at s: the last real segment starting at or before s
    k = np.clip(np.searchsorted(cum_good, s, side="right") - 1, 0, len(good) - 1)
    want = ang[k].tolist()
    lim = math.radians(params.max_turn_rate_deg) * dt
    out = [0.0] * n
    th = want[0] if initial is None else float(initial)
    out[0] = th
    two_pi = 2.0 * math.pi
    for i in range(0 if initial is None else 1, n):
        diff = (want[i] - th + math.pi) % two_pi - math.pi
        if diff > lim:
            diff = lim
        elif diff < -lim:
            diff = -lim
        th += diff
        out[i] = th
    return _wrap(np.asarray(out))


def _wrap(a: float | np.ndarray) -> np.ndarray:
    """Angles (any shape) wrapped to ``[-pi, pi)``."""
    return (np.asarray(a) + math.pi) % (2.0 * math.pi) - math.pi


# ---------------------------------------------------------------------------- public
def plan_guide(
    scene: Scene,
    waypoints: np.ndarray,
    params: Params,
    *,
    deadline: float | None = None,
    initial_heading: float | None = None,
) -> GuidePath:
    """Plan the guide's collision-free, time-sampled path through ``waypoints`` in order.

    See the module docstring for the method (section 4 of Li & Yu 1999: the path
    planning module for the target's holonomic motion).

    Parameters
    ----------
    scene : Scene
        Bounds and obstacles; every obstacle (also view-only ones) blocks the guide.
    waypoints : ndarray, shape (k, 2)
        k >= 2 points, each inside the bounds by ``guide_radius`` and at least
        ``guide_radius`` from every obstacle.
    params : Params
        Uses ``time_step``, ``guide_speed``, ``guide_radius``, ``grid``,
        ``waypoint_tolerance``, ``max_turn_rate_deg``, ``guide_heading_deg`` and
        ``max_steps``.
    deadline : float, optional
        A :func:`time.monotonic` value after which planning stops.
    initial_heading : float, optional
        Heading (radians) of the first sample, e.g. the guide's current heading when a
        tour is replanned mid-way; the heading then turns toward the path direction at
        the rate limit. Ignored when ``params.guide_heading_deg`` fixes the heading.
        Default: the first segment's direction.

    Returns
    -------
    GuidePath

    Raises
    ------
    GuideError
        ``where = "waypoints[i]"`` for a waypoint outside the bounds, inside or too close
        to an obstacle, or unreachable from the previous one; ``"waypoints"`` for fewer
        than 2; ``"params.max_steps"`` for a tour needing more samples than allowed.
    SearchTimeout
        When ``deadline`` passes.
    """
    radius = float(params.guide_radius)
    try:
        wps = check_waypoints(scene, waypoints, radius=radius, min_count=2)
    except SceneError as e:
        raise GuideError(e.where, e.message) from None
    dt = float(params.time_step)
    step = float(params.guide_speed) * dt
    planner = _Planner(scene, wps, params, deadline)
    try:
        poly, vidx = planner.polyline()
    except SearchTimeout:
        raise
    except GridSearchError as exc:  # bad grid input: a bug here, report it with context
        raise GuideError("waypoints", f"grid search failed: {exc}") from exc
    s, xy, widx = _sample(poly, vidx, step, int(params.max_steps))
    xy[widx] = wps  # exact (interp already lands on the vertices)
    gaps = np.hypot(*(xy[widx] - wps).T)
    if np.any(gaps > params.waypoint_tolerance) or np.any(np.diff(widx) < 0):
        i = int(np.argmax(gaps))
        raise GuideError(f"waypoints[{i}]", f"the sampled path misses waypoint {i} by {gaps[i]:.3g}")
    t = np.arange(len(s)) * dt
    if initial_heading is not None and not math.isfinite(initial_heading):
        raise GuideError("initial_heading", f"must be finite, got {initial_heading!r}")
    theta = _headings(poly, s, params, dt, initial_heading)
    return GuidePath(t, xy, theta, poly, widx, planner.expanded)
