"""Legality of configurations and of motions (OMPL's validity checker and motion check).

A configuration (k, phi, l) of the relative configuration-time space is legal (paper
section 3) iff

1. its parameters are within bounds and the camera disc is inside the workspace
   (reason ``bounds``);
2. the camera disc (``camera_radius``) is clear of every motion-blocking obstacle
   (``collision``);
3. the visibility cone is clear of every view-blocking obstacle (``occlusion``).

A step between consecutive slices is legal iff the camera's **world-frame** displacement
is at most ``v_max * dt`` (``speed``): the guide's own motion adds to the relative step,
so this is checked explicitly rather than assumed from the grid (:class:`MotionChecker`).

Two checkers answer the same questions with identical codes, behind one interface
(:class:`ValidityChecker`): :class:`ExactChecker` decides each batch of configurations when
the search generates it (section 4's "checked on the fly"), and
:class:`camtrack.tracking.table.TableChecker` tabulates whole time slices (the paper's
future work, section 6).
"""

from __future__ import annotations

import threading
from dataclasses import dataclass, field
from enum import IntEnum
from typing import Protocol

import numpy as np

from camtrack.geometry import EPS, cone_triangles, discs_clear, discs_inside, triangles_clear
from camtrack.kernels.edges import AMBIGUOUS, BOUNDS, COLLISION, LEGAL, OCCLUSION, SPEED, EdgeGrid, classify
from camtrack.kernels.packs import Limits
from camtrack.scene import Scene
from camtrack.tracking.space import TrackingSpace

__all__ = ["REASONS", "CheckCounts", "ExactChecker", "MotionChecker", "Reason", "ValidityChecker", "reason_counts"]


class Reason(IntEnum):
    """Why a candidate configuration was rejected (the first failing check, in order); the
    values are the kernels' codes (:mod:`camtrack.kernels.edges`)."""

    LEGAL = LEGAL
    BOUNDS = BOUNDS
    COLLISION = COLLISION
    OCCLUSION = OCCLUSION
    SPEED = SPEED


#: The rejection reasons of a failure report, in the report's order.
REASONS = ("bounds", "collision", "occlusion", "speed")


def reason_counts(codes: np.ndarray) -> dict[str, int]:
    """Count reason codes into ``{"bounds": .., "collision": .., "occlusion": .., "speed": ..}``."""
    c = np.bincount(np.asarray(codes, dtype=np.int64), minlength=len(Reason))
    return {name: int(c[Reason[name.upper()]]) for name in REASONS}


@dataclass
class CheckCounts:
    """How much legality work a plan did: configurations decided, and those of them that
    were within ``DELTA`` of a decision boundary and went to shapely."""

    evaluated: int = 0
    ambiguous: int = 0
    _lock: threading.Lock = field(default_factory=threading.Lock, repr=False, compare=False)

    def add(self, evaluated: int = 0, ambiguous: int = 0) -> None:
        """Count work done, safely from several threads (the slice tables fill in parallel)."""
        with self._lock:
            self.evaluated += evaluated
            self.ambiguous += ambiguous


class MotionChecker:
    """Answers "is this step legal": the world-frame speed bound between two slices."""

    def __init__(self, space: TrackingSpace) -> None:
        self.limit = space.max_step * (1 - 1e-12) - 1e-12

    def displacement(self, a: np.ndarray, b: np.ndarray) -> np.ndarray:
        d = np.asarray(b) - np.asarray(a)
        return np.hypot(d[..., 0], d[..., 1])

    def ok(self, displacement: np.ndarray) -> np.ndarray:
        return np.asarray(displacement) <= self.limit


class ValidityChecker(Protocol):
    """What a tracking planner asks of a validity checker.

    Attributes
    ----------
    mode : str
        ``"on_the_fly"`` or ``"table"`` (reported in a plan's stats).
    tabulated : bool
        Whether :meth:`slice_tables` is a cheap lookup the search should use.
    motion_grid, view_grid : EdgeGrid
        The scene's motion- and view-blocking edges, for the compiled kernels.
    limits : Limits
        Configuration and step bounds, for the compiled kernels.
    counts : CheckCounts
        The work done so far.
    """

    mode: str
    tabulated: bool
    motion_grid: EdgeGrid
    view_grid: EdgeGrid
    limits: Limits
    counts: CheckCounts

    def compute(self, k: int | np.ndarray, phi: np.ndarray, l: np.ndarray) -> np.ndarray:
        """Reason codes (n,) of configurations, by shapely (the reference)."""

    def codes(self, k: int | np.ndarray, phi: np.ndarray, l: np.ndarray) -> np.ndarray:
        """The same codes as :meth:`compute`, fast."""

    def slice_table(self, k: int) -> np.ndarray:
        """Codes of every node of slice ``k``, shape (n_phi * n_l,)."""

    def slice_tables(self, k0: int, k1: int) -> np.ndarray:
        """Codes of slices ``k0 .. k1 - 1``, shape (k1 - k0, n_phi * n_l)."""


class ExactChecker:
    """Legality decided on the fly: compiled kernels on the exact edges, shapely at boundaries.

    Parameters
    ----------
    scene : Scene
    space : TrackingSpace
    """

    mode = "on_the_fly"
    tabulated = False

    def __init__(self, scene: Scene, space: TrackingSpace) -> None:
        p = space.params
        self.scene = scene
        self.space = space
        self._radius = p.camera_radius
        self._width = p.must_see_width
        self.motion_grid = scene.edge_grid("motion")
        self.view_grid = scene.edge_grid("view")
        self.limits = Limits(np.asarray(scene.bounds, dtype=float), float(p.camera_radius + EPS),
                             float(p.must_see_width), float(p.phi0), float(p.phi_half_range), float(p.l_min),
                             float(p.l_max), float(MotionChecker(space).limit))
        self._reach = p.l_max + p.must_see_width + p.camera_radius + 1.0
        self._local: dict[int, np.ndarray] = {}
        self.counts = CheckCounts()

    def compute(self, k: int | np.ndarray, phi: np.ndarray, l: np.ndarray) -> np.ndarray:
        """Reason codes (n,) uint8 for configurations at slice(s) ``k``, by shapely.

        Parameters
        ----------
        k : int or ndarray, shape (n,)
        phi, l : ndarray, shape (n,)
        """
        phi = np.asarray(phi, dtype=float)
        l = np.asarray(l, dtype=float)
        n = len(phi)
        self.counts.add(evaluated=n)
        codes = np.zeros(n, dtype=np.uint8)
        cam = self.space.camera_xy(k, phi, l)
        ok = self.space.in_range(phi, l) & discs_inside(cam, self._radius, self.scene.bounds, margin=EPS)
        codes[~ok] = Reason.BOUNDS
        idx = np.nonzero(ok)[0]
        # the scene's prepared geometry of the calling thread (tables fill in several)
        scene = self.scene
        if scene.motion_obstacles and len(idx):
            clear = discs_clear(cam[idx], self._radius, scene.motion_geometry, margin=EPS)
            codes[idx[~clear]] = Reason.COLLISION
            idx = idx[clear]
        if scene.view_obstacles and len(idx):
            txy = self.space.trajectory.xy
            target = np.broadcast_to(txy[k], (len(idx), 2)) if np.ndim(k) == 0 else txy[np.asarray(k)[idx]]
            tri = cone_triangles(cam[idx], target, self._width)
            clear = triangles_clear(tri, scene.view_geometry)
            codes[idx[~clear]] = Reason.OCCLUSION
        return codes

    def _view_local(self, k: int | np.ndarray) -> np.ndarray:
        """View edges that cones at slice(s) ``k`` can meet (bounding boxes near the target)."""
        txy = self.space.trajectory.xy
        if np.ndim(k) == 0:
            k = int(k)
            loc = self._local.get(k)
            if loc is None:
                loc = self.view_grid.near(float(txy[k, 0]), float(txy[k, 1]), self._reach)
                if len(self._local) > 4096:
                    self._local.clear()
                self._local[k] = loc
            return loc
        pts = txy[np.asarray(k)]
        lo, hi = pts.min(axis=0), pts.max(axis=0)
        c = (lo + hi) / 2
        return self.view_grid.near(float(c[0]), float(c[1]), self._reach + float(np.hypot(*(hi - lo))) / 2)

    def view_edges_near_many(self, ks: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The view-blocking edges that cones at slices ``ks`` (K,) can meet, as CSR lists
        ``(offs, items)``: slice ``ks[q]``'s are ``items[offs[q]:offs[q + 1]]``, the same
        edges in the same order as the kernels' per-slice lists."""
        txy = self.space.trajectory.xy[np.asarray(ks, dtype=np.int64)]
        return self.view_grid.near_many(txy[:, 0], txy[:, 1], self._reach)

    def codes(self, k: int | np.ndarray, phi: np.ndarray, l: np.ndarray) -> np.ndarray:
        """The same codes as :meth:`compute`, decided by the compiled kernels.

        Configurations within ``DELTA`` of a decision boundary come back ambiguous from the
        kernel and are decided by :meth:`compute`, so the answers are identical.
        """
        phi = np.asarray(phi, dtype=float)
        l = np.asarray(l, dtype=float)
        n = len(phi)
        tr = self.space.trajectory
        if np.ndim(k) == 0:
            kk = int(k)
            tx, ty, th = np.full(n, tr.xy[kk, 0]), np.full(n, tr.xy[kk, 1]), np.full(n, tr.theta[kk])
        else:
            ka = np.asarray(k)
            tx, ty, th = tr.xy[ka, 0], tr.xy[ka, 1], tr.theta[ka]
        codes = classify(tx, ty, th, phi, l, self.space.in_range(phi, l), self.limits, self.motion_grid,
                         self.view_grid, self._view_local(k))
        amb = np.nonzero(codes == AMBIGUOUS)[0]
        if len(amb):
            self.counts.add(ambiguous=len(amb), evaluated=-len(amb))
            kk = k if np.ndim(k) == 0 else np.asarray(k)[amb]
            codes[amb] = self.compute(kk, phi[amb], l[amb])
        self.counts.add(evaluated=n)
        return codes

    def slice_table(self, k: int) -> np.ndarray:
        """Codes of every node of slice ``k``, shape (n_phi * n_l,), computed now."""
        phi, l = self.space.slice_configs()
        return self.codes(int(k), phi, l)

    def slice_tables(self, k0: int, k1: int) -> np.ndarray:
        """Codes of slices ``k0 .. k1 - 1``, shape (k1 - k0, n_phi * n_l), computed now."""
        if k1 <= k0:
            return np.zeros((0, self.space.slice_size), dtype=np.uint8)
        return np.stack([self.slice_table(k) for k in range(k0, k1)])
