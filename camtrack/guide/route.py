"""The guide's route: a collision-free polyline through the tour's waypoints, in order.

Stages 1-3 of :mod:`camtrack.guide.plan`: free cells of a workspace grid (exact clearance),
A* between consecutive waypoints (:func:`camtrack.guide.gridsearch.astar_grid`), and
exact shortcutting (:func:`segments_clear`).
"""

from __future__ import annotations

import math

import numpy as np
import shapely

from camtrack.errors import GuideError, fmt_point
from camtrack.guide.gridsearch import NoPathError, SearchTimeout, astar_grid
from camtrack.kernels.edges import AMBIGUOUS, EdgeGrid, clear_grid, near_cells
from camtrack.params import Params
from camtrack.scene.model import Scene
from camtrack.termination import Termination

__all__ = ["RoutePlanner", "clear_centres", "segments_clear"]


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


def clear_centres(
    geom: shapely.Geometry | None,
    grid: EdgeGrid,
    bounds: tuple[float, float, float, float],
    margin: float,
    clearance: float,
    cols: int,
    rows: int,
) -> np.ndarray:
    """Free cells of the workspace grid: centres ``margin`` inside the bounds and
    ``clearance`` from ``geom``, whose edges ``grid`` holds.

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
    codes = clear_grid(xs, ys, float(clearance), near_cells(grid, clearance), grid)
    r_amb, c_amb = np.nonzero((codes == AMBIGUOUS) & free)
    if len(r_amb):
        pts = shapely.points(xs[c_amb], ys[r_amb])
        hit = shapely.distance(geom, pts) < clearance if clearance > 0 else shapely.intersects(geom, pts)
        codes[r_amb, c_amb] = hit.astype(np.uint8)
    free &= codes == 0
    return free


class RoutePlanner:
    """The collision-free polyline through a tour's waypoints (stages 1-3 of
    :mod:`camtrack.guide.plan`); grids are built lazily and cached."""

    def __init__(self, scene: Scene, wps: np.ndarray, params: Params, deadline: float | Termination | None) -> None:
        self.scene = scene
        self.wps = wps
        self.params = params
        self.stop = Termination.of(deadline)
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
            self._grids[conservative] = clear_centres(
                self.geom, self.scene.edge_grid("any"), self.bounds, self.radius, clearance, self.cols, self.rows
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
                    f"waypoint {j} at {fmt_point(self.wps[j])} reaches no free cell of the "
                    f"{self.cols} x {self.rows} grid by a straight segment clear by "
                    f"guide_radius {self.radius:g}; the grid may be too coarse for this scene",
                )
        try:
            gp = astar_grid(self.grid(conservative), ca, cb, deadline=self.stop.deadline)
        except NoPathError:
            what = "even on the conservative grid" if conservative else f"on the {self.cols} x {self.rows} grid"
            raise GuideError(
                f"waypoints[{i + 1}]",
                f"waypoint {i + 1} at {fmt_point(b)} cannot be reached from waypoint {i} at {fmt_point(a)}: "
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
        if self.stop.done():
            raise SearchTimeout(f"planning the guide's path stopped: {self.stop.reason()}")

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
                        f"waypoint {i + 1} at {fmt_point(wps[i + 1])} cannot be reached from waypoint {i}: "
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
