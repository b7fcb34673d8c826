"""Whole-slice legality of the configuration-time space, fast and exact (paper section 6).

The paper's future work (section 6) is to "compute the forbidden regions in the
configuration-time space in a pre-processing step and check for legality of a
configuration in a lookup table". :class:`SliceLegality` does this lazily, a block of time
slices at a time, and returns exactly the reason codes that
:meth:`camtrack.tracking.ExactChecker.compute` returns, configuration for configuration;
:class:`TableChecker` is the validity checker built on it.

How it stays exact while avoiding most polygon tests
----------------------------------------------------
A per-scene *conservative raster* (:class:`ClearanceRaster`) stores, at the centre ``c``
of every cell of side ``s``, the signed distance ``F(c)`` to the obstacle geometry
(negative inside), computed exactly with shapely and clipped to ``[-cap, cap]``. For any
point ``p`` of the cell, ``|p - c| <= s / sqrt(2) =: hd`` so ``F(c) - hd <= F(p) <=
F(c) + hd``. That turns into three verdicts per cell and test radius ``R``:

- *surely clear*: ``F(c) - hd > R + tol`` (every point of the cell is further than ``R``);
- *surely hit*: ``F(c) + hd < R - tol`` (``R > 0``), resp. ``< -tol`` (inside, ``R = 0``);
- *ambiguous*: anything else.

1. **Collision** (camera disc of radius ``r``, tested as ``dwithin(r + EPS)``): the cell
   under the camera centre decides; ambiguous cameras get the exact shapely test.
2. **Occlusion** (the visibility cone, spec "visibility cone"): the cone of a
   configuration ``(phi, l)`` is the triangle with apex ``C = T + l u`` (``u`` the unit
   vector of bearing ``theta + pi + phi``) and base of half-width ``h`` centred on the
   target ``T``. Sample its axis at ``a_m = T + m delta u``. Every point of the triangle
   projects onto the axis at some ``s`` in ``[0, l]`` and lies within ``h`` of it, so it
   is within ``rho = sqrt(delta^2 / 4 + h^2)`` of the sample ``m = round(s / delta)``.
   Hence the cone is *surely clear* if every sample ``m <= round(l / delta)`` lies in a
   cell that is surely clear at radius ``rho``; it is *surely blocked* if some sample
   with ``m delta <= l`` lies in a cell surely inside an obstacle (the axis is part of the
   closed triangle). All configurations of one ``phi`` share the ray, so one pass of
   first-index searches over the ray decides every ``l`` at once. Ambiguous cones get
   the exact shapely test.

The raster never decides a borderline case: those go to the same shapely predicates
:meth:`~camtrack.tracking.ExactChecker.compute` uses, so the table's reason codes are
identical to the exact ones (tested on every node of many slices of every bundled scene
and of random scenes), and every plan is still checked exactly by
:func:`camtrack.validate.validate_plan`.

Rasters are cached per scene (by content hash) and raster parameters, so interactive
replanning on one scene pays the preprocessing once.
"""

from __future__ import annotations

import hashlib
import math
import threading
from dataclasses import dataclass

import numpy as np
import shapely

from camtrack.geometry import EPS
from camtrack.kernels.packs import Limits
from camtrack.kernels.raster import bisect_cones, column_prechecks, distance_field, lattice_parity, ray_pass
from camtrack.scene import Scene
from camtrack.tracking.space import TrackingSpace
from camtrack.tracking.memo import SharedLRU
from camtrack.tracking.validity import ExactChecker, Reason
from camtrack.tracking.workers import columns_in_parallel

__all__ = ["OUTSIDE_BAND", "RASTERS", "TABLES", "ClearanceRaster", "SliceLegality", "TableChecker", "clearance_raster",
           "default_cell", "forget_shared_tables", "legality_key", "shared_tables"]

# Codes of the per-cell verdict rasters.
_AMBIGUOUS = np.uint8(0)
_CLEAR = np.uint8(1)
_HIT = np.uint8(2)

#: The code of a configuration outside the band a banded search asked for
#: (:meth:`TableChecker.band_tables`): not tabulated, so not a legal node of that search.
#: Distinct from every :class:`~camtrack.tracking.validity.Reason`; never in a failure report.
OUTSIDE_BAND = np.uint8(255)

#: Absolute tolerance (scene units) kept between a raster bound and a decision threshold:
#: far above the rounding error of the distances and positions involved.
TOL = 1e-7
#: Relative to the largest coordinate: raster cell centres nearer an edge than this get their
#: sign from shapely, not from the crossing parity (whose crossings round by a few ulps).
SIGN_TOL = 1e-11


#: Clearance rasters by scene and raster parameters (planning runs in several worker threads).
RASTERS: SharedLRU[ClearanceRaster] = SharedLRU(16)


@dataclass(frozen=True, eq=False)
class ClearanceRaster:
    """Signed, clipped distance to a geometry at the cell centres of a regular grid.

    Attributes
    ----------
    x0, y0 : float
        World position of the lower-left corner of cell (0, 0).
    cell : float
        Side ``s`` of a cell.
    field : ndarray, shape (ny, nx), float64
        ``F(c)``: distance from the cell centre to the geometry, negated inside it,
        clipped to ``[-cap, cap]`` (exact inside that range).
    cap : float
    """

    x0: float
    y0: float
    cell: float
    field: np.ndarray
    cap: float

    @property
    def half_diagonal(self) -> float:
        return self.cell * math.sqrt(0.5) * (1 + 1e-12)

    @property
    def shape(self) -> tuple[int, int]:
        return self.field.shape

    def verdicts(self, radius: float) -> np.ndarray:
        """Per-cell verdict for "is every point of the cell within ``radius`` of the geometry".

        Returns
        -------
        ndarray, shape (ny, nx), uint8
            ``1`` surely clear (distance > radius everywhere in the cell), ``2`` surely hit
            (distance < radius, resp. strictly inside for ``radius == 0``, everywhere),
            ``0`` ambiguous.
        """
        hd = self.half_diagonal
        if radius + hd + TOL >= self.cap:
            raise ValueError(f"radius {radius} too large for a raster clipped at {self.cap}")
        out = np.zeros(self.field.shape, dtype=np.uint8)
        out[self.field - hd > radius + TOL] = _CLEAR
        out[self.field + hd < radius - TOL] = _HIT
        return out

    def cell_index(self, x: np.ndarray, y: np.ndarray) -> np.ndarray:
        """Flat cell index of points (any shape), clipped to the raster."""
        ny, nx = self.field.shape
        inv = 1.0 / self.cell
        ix = np.clip(((x - self.x0) * inv).astype(np.int64), 0, nx - 1)
        iy = np.clip(((y - self.y0) * inv).astype(np.int64), 0, ny - 1)
        return iy * nx + ix


def _build_raster(geometry: shapely.Geometry, bounds: tuple[float, float, float, float], cell: float,
                  cap: float) -> ClearanceRaster:
    xmin, ymin, xmax, ymax = bounds
    pad = 2 * cell
    x0, y0 = xmin - pad, ymin - pad
    nx = int(math.ceil((xmax - xmin + 2 * pad) / cell))
    ny = int(math.ceil((ymax - ymin + 2 * pad) / cell))
    xs = x0 + cell * (np.arange(nx) + 0.5)
    ys = y0 + cell * (np.arange(ny) + 0.5)
    field = np.full((ny, nx), cap)
    if geometry is not None and not geometry.is_empty:
        edges = _boundary_edges(geometry)
        d = distance_field(edges, xs, ys, cap)
        # the sign: the rings' crossing parity (0.3 ms on paper-fig4's 516 x 516 cells, shapely's
        # contains_xy 20 ms), and contains_xy itself for the centres too near an edge for the
        # parity's rounding (the same answer as contains_xy for every cell)
        inside = lattice_parity(edges, xs, ys)
        unsure = d <= SIGN_TOL * max(1.0, float(np.abs(edges).max(initial=0.0)))
        if unsure.any():
            shapely.prepare(geometry)
            iy, ix = np.nonzero(unsure)
            inside[iy, ix] = shapely.contains_xy(geometry, xs[ix], ys[iy])
        field = np.where(inside, -d, d)
    return ClearanceRaster(float(x0), float(y0), float(cell), field, float(cap))


def _boundary_edges(geometry: shapely.Geometry) -> np.ndarray:
    """The edges (E, 4) of the boundary of ``geometry``: (ax, ay, bx, by), every ring's
    consecutive vertices (:func:`camtrack.kernels.raster.distance_field` measures the
    raster's exact distances to them; an STR tree of them took 0.3 s on paper-fig4, and
    one distance to the whole boundary per cell 10 s on a scene of 648 pillars)."""
    parts = shapely.get_parts(shapely.boundary(geometry))
    coords, part = shapely.get_coordinates(parts, return_index=True)
    same = part[1:] == part[:-1]
    return np.ascontiguousarray(np.column_stack([coords[:-1][same], coords[1:][same]]))


def clearance_raster(scene: Scene, kind: str, cell: float, cap: float) -> ClearanceRaster | None:
    """The (cached) clearance raster of a scene's ``kind`` geometry ("motion" or "view").

    Returns None when the scene has no obstacle of that kind.
    """
    if not scene.obstacles_of(kind):
        return None
    # kinds with the same obstacles share one raster
    key = (scene.sha256, scene.shared_kind(kind), round(cell, 12), round(cap, 12), tuple(scene.bounds))
    geom = scene.motion_geometry if kind == "motion" else scene.view_geometry
    return RASTERS.get(key, lambda: _build_raster(geom, scene.bounds, cell, cap))


def default_cell(params, bounds) -> float:
    """Raster cell side: a quarter of the smaller of the camera disc diameter and the
    must-see width, but no more than 1024 cells along the longer side of the workspace."""
    w = max(bounds[2] - bounds[0], bounds[3] - bounds[1])
    feature = min(x for x in (2 * params.camera_radius, params.must_see_width) if x > 0) \
        if (params.camera_radius > 0 or params.must_see_width > 0) else w / 256
    return max(feature / 4, w / 1024)


class SliceLegality:
    """Reason codes of whole time slices, identical to :meth:`ExactChecker.compute`.

    Parameters
    ----------
    scene : Scene
    space : TrackingSpace
    exact : ExactChecker, optional
        Decides what the raster leaves open (default: a new one).
    cell : float, optional
        Raster cell side (default :func:`default_cell`).
    ray_step : float, optional
        Spacing ``delta`` of the samples along a cone's axis (default ``4 * cell``).

    The work it does is counted in the exact checker's ``counts``.
    """

    def __init__(self, scene: Scene, space: TrackingSpace, *, exact: ExactChecker | None = None,
                 cell: float | None = None, ray_step: float | None = None) -> None:
        p = space.params
        self.scene = scene
        self.space = space
        self.cell = float(cell) if cell is not None else default_cell(p, scene.bounds)
        if not self.cell > 0:
            raise ValueError(f"cell must be > 0, got {cell}")
        self.delta = float(ray_step) if ray_step is not None else 4 * self.cell
        self._radius = p.camera_radius
        self._width = p.must_see_width
        self._half = p.must_see_width / 2
        self._rho = math.hypot(self.delta / 2, self._half)
        hd = self.cell * math.sqrt(0.5)
        cap = max(self._radius + EPS, self._rho) + 3 * hd + 1e-3
        self._exact = exact if exact is not None else ExactChecker(scene, space)  # what the raster leaves open
        mr = clearance_raster(scene, "motion", self.cell, cap)
        vr = clearance_raster(scene, "view", self.cell, cap)
        self._mr, self._vr = mr, vr
        # Collision uses dwithin(r + EPS): "hit" = distance <= r + EPS.
        self._mcode = mr.verdicts(self._radius + EPS).ravel() if mr is not None else np.zeros(0, dtype=np.uint8)
        self._mgrid = (float(mr.x0), float(mr.y0), 1.0 / mr.cell, int(mr.field.shape[1]), int(mr.field.shape[0])) \
            if mr is not None else (0.0, 0.0, 1.0, 1, 1)
        self._box = (*map(float, scene.bounds), float(self._radius + EPS))
        # No legal cone is longer than the bounds' diagonal (its camera would be outside them),
        # so the axis samples stop there whatever l_max says (a huge l_max once asked for
        # tables of millions of samples per view distance: tens of GB).
        b = scene.bounds
        reach = min(p.l_max, math.hypot(b[2] - b[0], b[3] - b[1]))
        n_samples = int(math.floor(reach / self.delta + 0.5)) + 1
        s = self.delta * np.arange(n_samples)
        self._s = s
        lg = space.l
        # A cone of length l is covered by samples m <= round(l / delta) and its axis holds
        # the samples m <= floor(l / delta).
        self._m_cover = np.minimum(np.floor(lg / self.delta + 0.5).astype(np.int64), n_samples - 1)
        self._m_axis = np.minimum(np.floor(lg / self.delta * (1 - 1e-12)).astype(np.int64), n_samples - 1)
        if vr is not None:
            hd = vr.half_diagonal
            self._vfield = vr.field.ravel()
            vr.verdicts(self._rho)  # checks that the cap covers rho
            # ray pass: a sample's cell is surely clear at rho iff F > rho + hd + TOL, surely
            # inside iff F < -hd - TOL.
            self._thr_clear = self._rho + hd + TOL
            self._thr_deep = -hd - TOL
            # tapered pass (per view distance j and sample m), see the module docstring:
            # clear iff F > sqrt(delta^2/4 + w_m^2) + hd + TOL at every covering sample;
            # blocked iff F < r_in,m - hd - TOL at some axis sample.
            # A view distance of 0 (l_min = 0) divides 0 by 0: its entries are NaN, which no
            # comparison passes, so its nodes go to the exact test.
            h, d2 = self._half, self.delta / 2
            lc = lg[:, None]
            with np.errstate(divide="ignore", invalid="ignore"):
                w = h * np.clip(1 - np.maximum(0.0, s[None, :] - d2) / lc, 0.0, 1.0)
                r_in = np.minimum(s[None, :], np.maximum(0.0, 1 - s[None, :] / lc) * lc * h / np.sqrt(lc * lc + h * h))
            need = np.sqrt(d2 * d2 + w * w) + hd + TOL
            cover = np.arange(n_samples)[None, :] <= self._m_cover[:, None]
            self._need_tab = np.where(cover, need, -np.inf)
            axis = np.arange(n_samples)[None, :] <= self._m_axis[:, None]
            self._rin_tab = np.where(axis, r_in - hd - TOL, -np.inf)
        phi_f, l_f = space.slice_configs()
        self._phi_f, self._l_f = phi_f, l_f
        self._in_range = space.in_range(phi_f, l_f)
        self._in_range_grid = self._in_range.reshape(space.n_phi, space.n_l)

    def codes(self, ks: np.ndarray) -> np.ndarray:
        """Reason codes of every node of slices ``ks``.

        Parameters
        ----------
        ks : ndarray, shape (B,), int
            Time indices.

        Returns
        -------
        ndarray, shape (B, n_phi * n_l), uint8
            Flattened as ``i * n_l + j``, the same codes (bounds, collision, occlusion) as
            ``ExactChecker.compute(k, phi, l)`` gives for each node.
        """
        sp = self.space
        ks = np.asarray(ks, dtype=np.int64).reshape(-1)
        B = len(ks)
        rays = self.ray_codes(np.repeat(ks, sp.n_phi), np.tile(np.arange(sp.n_phi), B))
        return rays.reshape(B, sp.n_phi * sp.n_l)

    def ray_codes(self, ks: np.ndarray, iis: np.ndarray) -> np.ndarray:
        """Reason codes of the grid columns ``(ks[p], iis[p])``: every view distance of one
        tracking direction in one slice (a band of the grid needs only some of them).

        Parameters
        ----------
        ks, iis : ndarray, shape (P,), int
            Time indices and tracking-direction indices.

        Returns
        -------
        ndarray, shape (P, n_l), uint8
            The codes of ``ExactChecker.compute(ks[p], phi[iis[p]], l)``, column for column.
        """
        sp = self.space
        ks = np.asarray(ks, dtype=np.int64).reshape(-1)
        iis = np.asarray(iis, dtype=np.int64).reshape(-1)
        if len(ks) and (ks.min() < 0 or ks.max() >= sp.n_t):
            raise IndexError("time index out of range")
        P, n_l = len(ks), sp.n_l
        out = np.zeros((P, n_l), dtype=np.uint8)
        if P == 0:
            return out
        phi_p = sp.phi[iis]
        tr = sp.trajectory
        # ---- bounds and collision, compiled (the motion raster, the edges where it is unsure)
        n_tested = np.zeros(1, dtype=np.int64)
        ok, unsure = column_prechecks(tr.xy[ks, 0], tr.xy[ks, 1], tr.theta[ks], phi_p, iis, sp.l, self._in_range_grid,
                                      self._box, self._mgrid, self._mcode, self._exact.motion_grid, out, n_tested)
        bi, bj = np.nonzero(unsure)
        n_unsure = len(bi)
        if n_unsure:  # shapely, as ExactChecker.compute decides
            hit = self._exact.compute(ks[bi], phi_p[bi], sp.l[bj]) == Reason.COLLISION
            out[bi[hit], bj[hit]] = Reason.COLLISION
            ok[bi[~hit], bj[~hit]] = True
        self._exact.counts.add(evaluated=int(n_tested[0]) - n_unsure, ambiguous=n_unsure)
        if self._vr is not None and ok.any():
            self._occlusion(ks, phi_p, ok, out)
        return out

    def _occlusion(self, ks: np.ndarray, phi_p: np.ndarray, ok: np.ndarray, out: np.ndarray) -> None:
        """Mark the occluded configurations among ``ok`` of the columns (ks, phi_p) in ``out``:
        the raster pass along each column's axis (compiled, :func:`camtrack.kernels.raster.ray_pass`),
        then the exact test for what it leaves open."""
        sp = self.space
        tr = sp.trajectory
        vr = self._vr
        ny, nx = vr.field.shape
        bear = tr.theta[ks] + np.pi + phi_p
        open_ = ray_pass(tr.xy[ks, 0], tr.xy[ks, 1], bear, self._s, self._vfield,
                         (float(vr.x0), float(vr.y0), 1.0 / vr.cell, int(nx), int(ny)),
                         (float(self._thr_clear), float(self._thr_deep)), self._m_cover, self._m_axis, self._need_tab,
                         self._rin_tab, ok, out)
        if not open_.any():
            return
        # the exact test (the compiled kernel) by bisection along each column, shapely where
        # it is within DELTA of a decision
        uk, kidx = np.unique(ks, return_inverse=True)
        offs, items = self._exact.view_edges_near_many(uk)
        n_tested = np.zeros(1, dtype=np.int64)
        amb = bisect_cones(open_, ok, out, tr.xy[ks, 0], tr.xy[ks, 1], tr.theta[ks], phi_p, sp.l, self._width,
                           self._exact.view_grid, kidx.astype(np.int64), offs, items, n_tested)
        bi, bj = np.nonzero(amb)
        if len(bi):
            self._exact.counts.add(ambiguous=len(bi), evaluated=-len(bi))
            codes = self._exact.compute(ks[bi], phi_p[bi], sp.l[bj])
            occ = codes == Reason.OCCLUSION
            out[bi[occ], bj[occ]] = Reason.OCCLUSION


@dataclass(frozen=True, eq=False)
class _Tables:
    """The slice tables of one legality: codes (n_t, n_phi, n_l), tabulated columns
    (n_t, n_phi), and the lock their readers and writers take."""

    codes: np.ndarray
    known: np.ndarray
    lock: threading.Lock

    @classmethod
    def empty(cls, space: TrackingSpace) -> _Tables:
        return cls(np.full((space.n_t, space.n_phi, space.n_l), OUTSIDE_BAND, dtype=np.uint8),
                   np.zeros((space.n_t, space.n_phi), dtype=bool), threading.Lock())


#: Slice tables kept for later plans of the same legality, at most 64 MB (the page's live
#: tuning replans one tour with new weights: its tables do not change).
TABLES: SharedLRU[_Tables] = SharedLRU(64 * 2**20, size=lambda t: t.codes.nbytes + t.known.nbytes)


def legality_key(scene: Scene, space: TrackingSpace) -> bytes:
    """What a slice table's codes depend on: the scene, the guide's poses, the grid and the
    parameters of the legality checks (the camera radius, the must-see width, the ranges)."""
    p, tr = space.params, space.trajectory
    h = hashlib.blake2b(scene.sha256.encode(), digest_size=20)
    for a in (tr.xy, tr.theta, space.phi, space.l):
        h.update(np.ascontiguousarray(a, dtype=float).tobytes())
    h.update(np.array([p.camera_radius, p.must_see_width, p.phi0, p.phi_half_range, p.l_min, p.l_max]).tobytes())
    return h.digest()


def shared_tables(scene: Scene, space: TrackingSpace) -> _Tables:
    """The slice tables of this legality, shared by every plan that has it (:data:`TABLES`)."""
    return TABLES.get(legality_key(scene, space), lambda: _Tables.empty(space))


def forget_shared_tables() -> None:
    """Drop every shared slice table (benchmarks measure a plan's whole work with it)."""
    TABLES.clear()


class TableChecker:
    """Legality looked up in slice tables, computed lazily a block of slices at a time.

    The paper's future work (section 6): the forbidden regions of the configuration-time
    space computed in a pre-processing step and looked up during the search. Same
    interface and identical codes as :class:`~camtrack.tracking.validity.ExactChecker`,
    which it uses for configurations off the grid and for what the raster leaves open.

    Parameters
    ----------
    scene : Scene
    space : TrackingSpace
    block : int
        Slices tabulated together when a missing slice is asked for.
    share : bool
        Use (and fill) the tables every plan of the same legality shares
        (:func:`shared_tables`); False: tables of this checker's own.
    """

    mode = "table"
    tabulated = True

    def __init__(self, scene: Scene, space: TrackingSpace, *, block: int = 8, share: bool = True) -> None:
        self.exact = ExactChecker(scene, space)
        self.space = space
        self.block = max(1, int(block))
        self._slicer: SliceLegality | None = None
        # codes of all slices (OUTSIDE_BAND where a column is not tabulated yet) and the
        # tabulated columns: shared by the plans of the same legality (shared_tables)
        tables = shared_tables(scene, space) if share else _Tables.empty(space)
        self._codes, self._known, self._lock = tables.codes, tables.known, tables.lock
        self.counts = self.exact.counts

    # the interface, delegated to the exact checker for configurations off the tables
    @property
    def motion_grid(self):
        return self.exact.motion_grid

    @property
    def view_grid(self):
        return self.exact.view_grid

    @property
    def limits(self) -> Limits:
        return self.exact.limits

    def compute(self, k: int | np.ndarray, phi: np.ndarray, l: np.ndarray) -> np.ndarray:
        """Reason codes by shapely (see :meth:`ExactChecker.compute`)."""
        return self.exact.compute(k, phi, l)

    def codes(self, k: int | np.ndarray, phi: np.ndarray, l: np.ndarray) -> np.ndarray:
        """Reason codes of any configurations (see :meth:`ExactChecker.codes`)."""
        return self.exact.codes(k, phi, l)

    def slice_table(self, k: int) -> np.ndarray:
        """All reason codes of slice ``k``, shape (n_phi * n_l,), computed once.

        The first request for a slice computes it and the next ``block - 1`` slices not
        yet known in one vectorised batch.
        """
        with self._lock:
            done = bool(self._known[k].all())
        if not done:
            k1 = min(k + self.block, self.space.n_t)
            self._fill(k, k1, None)
        with self._lock:
            return self._codes[k].reshape(-1).copy()

    def slices_known(self) -> list[int]:
        """The slices tabulated in full so far, in order."""
        with self._lock:
            return [int(k) for k in np.nonzero(self._known.all(axis=1))[0]]

    def columns_known(self) -> int:
        """How many (slice, direction) columns are tabulated so far."""
        with self._lock:
            return int(self._known.sum())

    def slice_tables(self, k0: int, k1: int) -> np.ndarray:
        """Reason codes of slices ``k0 .. k1 - 1``, shape (k1 - k0, n_phi * n_l), uint8."""
        if k1 <= k0:
            return np.zeros((0, self.space.slice_size), dtype=np.uint8)
        self._fill(k0, k1, None)
        with self._lock:
            return self._codes[k0:k1].reshape(k1 - k0, -1).copy()

    def band_tables(self, k0: int, k1: int, columns: np.ndarray) -> np.ndarray:
        """Slice tables restricted to a band: codes of the columns ``columns`` (computed
        only there), :data:`OUTSIDE_BAND` everywhere else.

        Parameters
        ----------
        k0, k1 : int
            Slices ``k0 .. k1 - 1``.
        columns : ndarray of bool, shape (k1 - k0, n_phi)
            The tracking directions of each slice inside the band (all view distances).

        Returns
        -------
        ndarray of uint8, shape (k1 - k0, n_phi * n_l)
        """
        if k1 <= k0:
            return np.zeros((0, self.space.slice_size), dtype=np.uint8)
        columns = np.asarray(columns, dtype=bool)
        self._fill(k0, k1, columns)
        with self._lock:
            out = np.where(columns[:, :, None], self._codes[k0:k1], OUTSIDE_BAND)
        return out.reshape(k1 - k0, -1)

    def _fill(self, k0: int, k1: int, columns: np.ndarray | None) -> None:
        """Tabulate the columns of slices ``k0 .. k1 - 1`` not known yet (all, or those in ``columns``)."""
        with self._lock:
            need = ~self._known[k0:k1]
        if columns is not None:
            need &= columns
        bk, bi = np.nonzero(need)
        if len(bk) == 0:
            return
        if self._slicer is None:
            self._slicer = SliceLegality(self.exact.scene, self.space, exact=self.exact)
        ks = bk + k0
        codes = columns_in_parallel(self._slicer.ray_codes, ks, bi)
        self.counts.add(evaluated=codes.size)
        with self._lock:  # another plan of the same legality may have written them meanwhile: the same codes
            self._codes[ks, bi] = codes
            self._known[ks, bi] = True
