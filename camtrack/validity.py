"""Legality of configurations and of motions (OMPL's validity checker / motion check).

A configuration (k, phi, l) of the relative configuration-time space is legal (paper
section 3) iff

1. its parameters are within bounds and the camera disc is inside the workspace
   (reason ``bounds``);
2. the camera disc (``camera_radius``) is clear of every motion-blocking obstacle
   (``collision``);
3. the visibility cone is clear of every view-blocking obstacle (``occlusion``).

A step between consecutive slices is legal iff the camera's **world-frame** displacement
is at most ``v_max * dt`` (``speed``): the guide's own motion adds to the relative step,
so this is checked explicitly rather than assumed from the grid.

Two evaluation modes give identical answers: ``"on_the_fly"`` checks each batch of
candidates when generated (section 4); ``"table"`` computes a whole time slice's forbidden
region the first time the search reaches it and looks configurations up afterwards (the
paper's future work, section 6).
"""

from __future__ import annotations

from enum import IntEnum

import numpy as np

from camtrack.geometry import EPS, cone_triangles, discs_clear, discs_inside, triangles_clear
from camtrack.scene import Scene
from camtrack.space import TrackingSpace

__all__ = ["REASONS", "MotionChecker", "Reason", "ValidityChecker"]


class Reason(IntEnum):
    """Why a candidate configuration was rejected (the first failing check, in order)."""

    LEGAL = 0
    BOUNDS = 1
    COLLISION = 2
    OCCLUSION = 3
    SPEED = 4


REASONS = ("bounds", "collision", "occlusion", "speed")


class ValidityChecker:
    """Answers "is this configuration legal, and if not, why".

    Parameters
    ----------
    scene : Scene
    space : TrackingSpace
    mode : {"on_the_fly", "table"}
    """

    def __init__(self, scene: Scene, space: TrackingSpace, *, mode: str = "on_the_fly") -> None:
        if mode not in ("on_the_fly", "table"):
            raise ValueError(f"unknown legality mode {mode!r}")
        self.scene = scene
        self.space = space
        self.mode = mode
        self._motion = scene.motion_geometry if scene.motion_obstacles else None
        self._view = scene.view_geometry if scene.view_obstacles else None
        self._radius = space.params.camera_radius
        self._width = space.params.must_see_width
        self._tables: dict[int, np.ndarray] = {}
        self._slicer = None
        self._kernel = None
        self._local: dict[int, np.ndarray] = {}
        self.evaluated = 0
        self.ambiguous = 0

    def compute(self, k: int | np.ndarray, phi: np.ndarray, l: np.ndarray) -> np.ndarray:
        """Reason codes (n,) uint8 for configurations at slice(s) ``k``, computed exactly.

        Parameters
        ----------
        k : int or ndarray, shape (n,)
        phi, l : ndarray, shape (n,)
        """
        phi = np.asarray(phi, dtype=float)
        l = np.asarray(l, dtype=float)
        n = len(phi)
        self.evaluated += n
        codes = np.zeros(n, dtype=np.uint8)
        cam = self.space.camera_xy(k, phi, l)
        ok = self.space.in_range(phi, l) & discs_inside(cam, self._radius, self.scene.bounds, margin=EPS)
        codes[~ok] = Reason.BOUNDS
        idx = np.nonzero(ok)[0]
        if self._motion is not None and len(idx):
            clear = discs_clear(cam[idx], self._radius, self._motion, margin=EPS)
            codes[idx[~clear]] = Reason.COLLISION
            idx = idx[clear]
        if self._view is not None and len(idx):
            txy = self.space.trajectory.xy
            target = np.broadcast_to(txy[k], (len(idx), 2)) if np.ndim(k) == 0 else txy[np.asarray(k)[idx]]
            tri = cone_triangles(cam[idx], target, self._width)
            clear = triangles_clear(tri, self._view)
            codes[idx[~clear]] = Reason.OCCLUSION
        return codes

    def kernel_args(self) -> tuple:
        """(motion EdgeGrid, view EdgeGrid, bounds array) for the compiled kernels, built once per scene."""
        if self._kernel is None:
            from camtrack.kernels import EdgeGrid

            grids = self.scene.__dict__.get("_edge_grids")
            if grids is None:  # built at most a few times by racing threads; stored in one step
                grids = (EdgeGrid.build(self._motion, self.scene.bounds), EdgeGrid.build(self._view, self.scene.bounds))
                grids = self.scene.__dict__.setdefault("_edge_grids", grids)
            m, v = grids
            p = self.space.params
            self._reach = p.l_max + p.must_see_width + p.camera_radius + 1.0
            self._kernel = (m, v, np.asarray(self.scene.bounds, dtype=float))
        return self._kernel

    def _view_local(self, k: int | np.ndarray) -> np.ndarray:
        """View edges that cones at slice(s) ``k`` can meet (bounding boxes near the target)."""
        m, v, _ = self.kernel_args()
        txy = self.space.trajectory.xy
        if np.ndim(k) == 0:
            k = int(k)
            loc = self._local.get(k)
            if loc is None:
                loc = v.near(float(txy[k, 0]), float(txy[k, 1]), self._reach)
                if len(self._local) > 4096:
                    self._local.clear()
                self._local[k] = loc
            return loc
        pts = txy[np.asarray(k)]
        lo, hi = pts.min(axis=0), pts.max(axis=0)
        c = (lo + hi) / 2
        return v.near(float(c[0]), float(c[1]), self._reach + float(np.hypot(*(hi - lo))) / 2)

    def fast(self, k: int | np.ndarray, phi: np.ndarray, l: np.ndarray) -> np.ndarray:
        """The same codes as :meth:`compute`, decided by the compiled kernels.

        Configurations within ``DELTA`` of a decision boundary come back ambiguous from the
        kernel and are decided by :meth:`compute`, so the answers are identical.
        """
        from camtrack.kernels import AMBIGUOUS, classify

        phi = np.asarray(phi, dtype=float)
        l = np.asarray(l, dtype=float)
        n = len(phi)
        m, v, bounds = self.kernel_args()
        tr = self.space.trajectory
        if np.ndim(k) == 0:
            kk = int(k)
            tx = np.full(n, tr.xy[kk, 0])
            ty = np.full(n, tr.xy[kk, 1])
            th = np.full(n, tr.theta[kk])
        else:
            ka = np.asarray(k)
            tx, ty, th = tr.xy[ka, 0], tr.xy[ka, 1], tr.theta[ka]
        in_range = self.space.in_range(phi, l)
        codes = classify(tx, ty, th, phi, l, in_range, bounds, self._radius + EPS, self._width,
                         m.edges, m.start, m.items, m.inside, m.origin[0], m.origin[1], m.cell, m.shape[0], m.shape[1],
                         v.edges, v.bbox, self._view_local(k), v.start, v.items, v.inside, v.origin[0], v.origin[1],
                         v.cell, v.shape[0], v.shape[1])
        amb = np.nonzero(codes == AMBIGUOUS)[0]
        if len(amb):
            self.ambiguous += len(amb)
            kk = k if np.ndim(k) == 0 else np.asarray(k)[amb]
            codes[amb] = self.compute(kk, phi[amb], l[amb])
            self.evaluated -= len(amb)
        self.evaluated += n
        return codes

    def fast_many(self, k: np.ndarray, phi: np.ndarray, l: np.ndarray) -> np.ndarray:
        """:meth:`fast` for configurations spread over many slices, one call per slice
        (so each slice's cones are tested against its own nearby view edges)."""
        k = np.asarray(k, dtype=np.int64)
        out = np.zeros(len(k), dtype=np.uint8)
        if len(k) == 0:
            return out
        order = np.argsort(k, kind="stable")
        ks = k[order]
        cuts = np.flatnonzero(np.diff(ks)) + 1
        for grp in np.split(order, cuts):
            out[grp] = self.fast(int(k[grp[0]]), phi[grp], l[grp])
        return out

    def slice_table(self, k: int, *, block: int = 8) -> np.ndarray:
        """All reason codes of slice ``k``, shape (n_phi * n_l,), computed once.

        The first request for a slice computes it and the next ``block - 1`` slices not
        yet known in one vectorised batch (:meth:`slice_tables`); the codes are identical
        to :meth:`compute`'s.
        """
        tab = self._tables.get(k)
        if tab is None:
            k1 = min(k + max(1, block), self.space.n_t)
            ks = [kk for kk in range(k, k1) if kk not in self._tables]
            self._fill_tables(np.asarray(ks, dtype=np.int64))
            tab = self._tables[k]
        return tab

    def slice_tables(self, k0: int, k1: int) -> np.ndarray:
        """Reason codes of slices ``k0 .. k1 - 1``, shape (k1 - k0, n_phi * n_l), uint8."""
        missing = [k for k in range(k0, k1) if k not in self._tables]
        if missing:
            self._fill_tables(np.asarray(missing, dtype=np.int64))
        if k1 <= k0:
            return np.zeros((0, self.space.slice_size), dtype=np.uint8)
        return np.stack([self._tables[k] for k in range(k0, k1)])

    def _fill_tables(self, ks: np.ndarray) -> None:
        """Tabulate slices ``ks`` with :class:`camtrack.legality_table.SliceLegality`."""
        if self._slicer is None:
            from camtrack.legality_table import SliceLegality

            self._slicer = SliceLegality(self.scene, self.space)
        codes = self._slicer.codes(ks)
        self.evaluated += codes.size
        for kk, row in zip(ks.tolist(), codes):
            self._tables[kk] = row

    def grid_reasons(self, k: int, i: np.ndarray, j: np.ndarray) -> np.ndarray:
        """Reason codes of grid nodes (k, i, j); ``i``, ``j`` shape (n,) inside the grid."""
        sp = self.space
        if self.mode == "table":
            return self.slice_table(k)[i * sp.n_l + j]
        return self.fast(k, sp.phi[i], sp.l[j])


class MotionChecker:
    """Answers "is this step legal": the world-frame speed bound between two slices."""

    def __init__(self, space: TrackingSpace) -> None:
        self.limit = space.max_step * (1 - 1e-12) - 1e-12

    def displacement(self, a: np.ndarray, b: np.ndarray) -> np.ndarray:
        d = np.asarray(b) - np.asarray(a)
        return np.hypot(d[..., 0], d[..., 1])

    def ok(self, displacement: np.ndarray) -> np.ndarray:
        return np.asarray(displacement) <= self.limit
