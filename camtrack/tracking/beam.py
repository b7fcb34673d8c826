"""The banded tracking planner: the optimal planner's dynamic programme inside a band
(``planner: "beam"``). It tabulates only its band; it was faster than the full programme on
long tours until the full programme's tables and DP got faster, and is no faster now
(``make bench``: 7,813 steps in 1.19 s against 1.16 s).

BFP (:mod:`camtrack.tracking.bfp`, the paper's planner) is fast but greedy: under the
direction weight it can drift to one side of a moving shadow and stay there (on paper-fig3
its cost is eleven times the optimum). The optimal planner
(:mod:`camtrack.tracking.optimal`) finds the optimum but tabulates the legality of every
node of the grid first, which is most of its time. The beam planner runs the same
recursion over a band of the grid instead:

1. **The band.** At every time slice ``k`` the tracking directions within
   ``half_width`` of either of two references, every view distance: the direction
   ``phi0`` the cost prefers (ramping to it from a given start at one grid step a slice,
   the fastest the camera may turn), and BFP's path. Legality is tabulated only there
   (:meth:`camtrack.tracking.table.TableChecker.band_tables`); the rest of the grid reads
   :data:`~camtrack.tracking.table.OUTSIDE_BAND`, an illegal code, so the DP never enters it.
2. **Refinement.** The band is re-centred on the DP's own path (kept as a third
   reference) and the DP run again, while the cost improves by more than ``refine_tol``,
   at most ``refine_rounds`` times. Each band holds the previous path, so the cost never
   rises; tables already computed are reused.
3. **Widening, so that "infeasible" is the truth.** When the band holds no path to the
   last slice, the band's half width doubles (``widenings`` times); after that the full
   optimal DP runs. Only the full DP may report ``infeasible``, so the beam planner finds
   a plan whenever the optimal planner does; ``widened`` says how often it widened.

The result is the optimum over the band: a feasible path of the grid, never cheaper than
the optimal planner's, at most as expensive as the best path within the band. The time
term ``w_time * f1`` of eq. (1) is the same for every complete path (see
:mod:`camtrack.tracking.optimal`), so it changes nothing here either.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field, replace

import numpy as np

from camtrack.kernels.steps import Forbidden
from camtrack.termination import Termination
from camtrack.tracking.bfp import best_first_search
from camtrack.tracking.optimal import optimal_search
from camtrack.tracking.problem import TrackingProblem
from camtrack.tracking.result import SearchResult
from camtrack.tracking.space import TrackingSpace
from camtrack.tracking.table import TableChecker

__all__ = ["BeamOptions", "BeamResult", "beam_search", "band_columns"]


@dataclass(frozen=True)
class BeamOptions:
    """How wide the beam planner's band is and how it adapts.

    Attributes
    ----------
    half_width_deg : float
        Tracking directions within this many degrees of a reference are in the band.
    refine_rounds : int
        Times the band is re-centred on the DP's path at most.
    refine_tol : float
        Re-centre again only while the cost drops by more than this fraction.
    widenings : int
        Times the half width doubles after a band without a path, before the full DP.
    use_bfp : bool
        Whether BFP's path is a reference of the first band.
    bfp_max_expanded : int
        Most nodes BFP may expand for that reference; a BFP stopped by it gives the prefix
        it reached (a reference shorter than the tour holds its last value). A count, not a
        time, so that plans are the same on every machine.
    """

    half_width_deg: float = 40.0
    refine_rounds: int = 3
    refine_tol: float = 0.005
    widenings: int = 1
    use_bfp: bool = True
    bfp_max_expanded: int = 8192

    def check(self) -> None:
        """Raise ``ValueError`` on an option out of range."""
        if not (self.half_width_deg >= 0 and math.isfinite(self.half_width_deg)):
            raise ValueError(f"half_width_deg must be finite and >= 0, got {self.half_width_deg}")
        if self.refine_rounds < 0 or self.widenings < 0 or not self.refine_tol >= 0:
            raise ValueError("refine_rounds, widenings and refine_tol must be >= 0")


@dataclass(frozen=True)
class BeamResult:
    """The beam planner's answer: the search result and how it got there.

    Attributes
    ----------
    result : SearchResult
    widened : int
        Times the band was widened (``widenings + 1`` means the full DP ran).
    rounds : int
        Banded DP runs (the full DP not counted).
    columns : int
        (slice, direction) columns tabulated, of ``n_t * n_phi``.
    references : list of ndarray
        The references a later search of the same problem may start from (pass them back as
        ``references``): BFP's tracking directions per slice and this search's path.
    """

    result: SearchResult
    widened: int
    rounds: int
    columns: int
    references: list = field(default_factory=list)


class _BandView:
    """A :class:`TableChecker` seen through a band: the slice tables read ``OUTSIDE_BAND``
    off the band; everything else is the table checker's."""

    def __init__(self, table: TableChecker, columns: np.ndarray) -> None:
        self._table = table
        self._columns = columns

    def __getattr__(self, name):
        return getattr(self._table, name)

    def slice_tables(self, k0: int, k1: int) -> np.ndarray:
        return self._table.band_tables(k0, k1, self._columns[k0:k1])

    def slice_table(self, k: int) -> np.ndarray:
        return self._table.band_tables(k, k + 1, self._columns[k:k + 1])[0]


def band_columns(space: TrackingSpace, references: list[np.ndarray], half_width: float) -> np.ndarray:
    """The band: grid directions within ``half_width`` (radians) of any reference.

    Parameters
    ----------
    space : TrackingSpace
    references : list of ndarray, each shape (n_t,)
        Reference tracking directions per slice (radians; a shorter one holds its last
        value to the end).
    half_width : float

    Returns
    -------
    ndarray of bool, shape (n_t, n_phi)
    """
    n_t = space.n_t
    out = np.zeros((n_t, space.n_phi), dtype=bool)
    tol = half_width + 1e-9
    for ref in references:
        ref = np.asarray(ref, dtype=float)
        if len(ref) == 0:
            continue
        if len(ref) < n_t:
            ref = np.concatenate([ref, np.full(n_t - len(ref), ref[-1])])
        out |= np.abs(space.phi[None, :] - ref[:n_t, None]) <= tol
    return out


def _preferred(space: TrackingSpace, start: tuple[float, float] | None) -> np.ndarray:
    """``phi0`` at every slice, reached from the start's direction at one grid step a slice."""
    p = space.params
    phi0 = p.phi0
    if start is None:
        return np.full(space.n_t, phi0)
    d = float(start[0]) - phi0
    return phi0 + np.sign(d) * np.maximum(0.0, abs(d) - p.dphi * np.arange(space.n_t))


def beam_search(
    problem: TrackingProblem,
    *,
    start: tuple[float, float] | None = None,
    deadline: float | Termination | None = None,
    progress: Callable[[float], None] | None = None,
    options: BeamOptions | None = None,
    forbidden: Forbidden | None = None,
    references: list[np.ndarray] | None = None,
) -> BeamResult:
    """The optimal planner's DP over a band of the grid, widened until it finds a path.

    Parameters
    ----------
    problem : TrackingProblem
        Built with ``legality="table"`` (its checker must be a :class:`TableChecker`).
    start : (phi, l) or None
        As for :func:`~camtrack.tracking.optimal.optimal_search`.
    deadline : float, Termination or None
        Checked between blocks of slices by every DP run.
    progress : callable or None
        Called with the fraction of slices done of the current DP run.
    options : BeamOptions, optional
    forbidden : Forbidden, optional
        Moves every DP run must skip (the proof's, :mod:`camtrack.tracking.proof`).
    references : list of ndarray, optional
        An earlier search's references of this problem (``BeamResult.references``): BFP
        is not run again and the band starts around that search's path, refined no more
        (the proof's later rounds, which differ from the first by a few forbidden moves).

    Returns
    -------
    BeamResult
        Its ``result`` is ``ok`` with the band's optimal path, or whatever the full optimal
        DP answers (``infeasible`` only there), or ``timeout`` / ``cancelled``.
    """
    opts = options or BeamOptions()
    opts.check()
    table = problem.validity
    if not isinstance(table, TableChecker):
        raise TypeError("the beam planner needs a problem built with legality='table'")
    space = problem.space
    stop = Termination.of(deadline)
    refs = [_preferred(space, start)]
    expanded = generated = 0
    if references:
        refs += [r for r in references if len(r)]
        opts = replace(opts, refine_rounds=0)
    elif opts.use_bfp:
        reference, expanded, generated = _bfp_reference(problem, table, start, stop, opts.bfp_max_expanded)
        if stop.done():
            return BeamResult(SearchResult(stop.reason() or "timeout", np.zeros(0), np.zeros(0), expanded, generated),
                              0, 0, int(table.columns_known()))
        if reference is not None:
            refs.append(reference)
    half = math.radians(opts.half_width_deg)
    rounds = 0
    for widened in range(opts.widenings + 1):
        band = band_columns(space, refs, half * 2 ** widened)
        res = optimal_search(replace(problem, validity=_BandView(table, band)), start=start, deadline=stop,
                             progress=progress, forbidden=forbidden)
        rounds += 1
        expanded, generated = expanded + res.expanded, generated + res.generated
        if res.status in ("timeout", "cancelled"):
            return BeamResult(_counted(res, expanded, generated), widened, rounds, table.columns_known())
        if res.status == "ok":
            res, extra = _refine(problem, table, res, refs, half * 2 ** widened, start, stop, progress, opts,
                                 forbidden)
            rounds += extra[0]
            return BeamResult(_counted(res, expanded + extra[1], generated + extra[2]), widened, rounds,
                              table.columns_known(), [*refs[1:], res.phi])
    res = optimal_search(problem, start=start, deadline=stop, progress=progress, forbidden=forbidden)
    return BeamResult(_counted(res, expanded + res.expanded, generated + res.generated), opts.widenings + 1,
                      rounds, table.columns_known(), [*refs[1:], res.phi])


def _bfp_reference(problem: TrackingProblem, table: TableChecker, start, stop: Termination,
                   max_expanded: int) -> tuple[np.ndarray | None, int, int]:
    """BFP's path (or the prefix it reached within ``max_expanded`` expansions) as a band
    reference, and its expanded / generated counts. BFP touches a thin tube of the space:
    on the fly, not from the tables."""
    bfp = best_first_search(replace(problem, validity=table.exact), start=start, queue="two_level", deadline=stop,
                            max_expanded=max_expanded)
    return (bfp.phi if len(bfp.phi) else None), bfp.expanded, bfp.generated


def _refine(problem: TrackingProblem, table: TableChecker, res: SearchResult, refs: list[np.ndarray], half: float,
            start, stop: Termination, progress, opts: BeamOptions, forbidden: Forbidden | None
            ) -> tuple[SearchResult, tuple[int, int, int]]:
    """Re-centre the band on the DP's path while the cost improves: (best result, (runs,
    expanded, generated) spent)."""
    space = problem.space
    best, best_cost = res, _cost(problem, res)
    runs = expanded = generated = 0
    band = band_columns(space, refs, half)
    for _ in range(opts.refine_rounds):
        if not _touches_edge(space, band, best.phi):
            break  # the band constrained the path nowhere
        band = band_columns(space, [*refs, best.phi], half)
        nxt = optimal_search(replace(problem, validity=_BandView(table, band)), start=start, deadline=stop,
                             progress=progress, forbidden=forbidden)
        runs += 1
        expanded, generated = expanded + nxt.expanded, generated + nxt.generated
        if nxt.status != "ok":  # a timeout: keep the path found so far
            break
        cost = _cost(problem, nxt)
        improved = cost < best_cost - opts.refine_tol * abs(best_cost)
        if cost <= best_cost:
            best, best_cost = nxt, cost
        if not improved:
            break
    return best, (runs, expanded, generated)


def _touches_edge(space: TrackingSpace, band: np.ndarray, phi: np.ndarray) -> bool:
    """Whether the path runs along the band's edge somewhere: a grid direction next to its
    own at some slice (after the first) is out of the band but within the range."""
    i, _ = np.divmod(np.rint((np.asarray(phi) - space.phi[0]) / space.params.dphi).astype(np.int64), 1)
    i = np.clip(i, 0, space.n_phi - 1)[1:]
    ks = np.arange(1, len(phi))
    lo, hi = i - 1, i + 1
    out_lo = (lo >= 0) & ~band[ks, np.maximum(lo, 0)]
    out_hi = (hi < space.n_phi) & ~band[ks, np.minimum(hi, space.n_phi - 1)]
    return bool(np.any(out_lo | out_hi))


def _cost(problem: TrackingProblem, res: SearchResult) -> float:
    """The plan cost of a search result's path (before smoothing)."""
    xy = problem.space.camera_xy(np.arange(len(res.phi)), res.phi, res.l)
    return float(problem.cost.path_cost(res.phi, res.l, xy))


def _counted(res: SearchResult, expanded: int, generated: int) -> SearchResult:
    """``res`` with the work of every run summed."""
    return replace(res, expanded=int(expanded), generated=int(generated))
