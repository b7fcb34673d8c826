"""Lazy proofs: a found path's steps checked exactly between samples, failing moves forbidden
and the search run again (as in lazy PRM, and OMPL's lazy motion checks: a motion check is
its own step).

The searches (:mod:`camtrack.tracking.bfp`, :mod:`camtrack.tracking.optimal`) decide
configurations at the samples, the speed bound and the view distance between samples
(:func:`camtrack.kernels.steps.distance_dips`), and BFP also the swept camera disc
(:func:`camtrack.kernels.steps.capsule_hits`: without it BFP needed a hundred rounds on the
factory); what they do not see is the rest of the motion between samples. :func:`proved_search` proves each step ``k -> k+1`` of the path a
search returns with the exact continuous validator (:mod:`camtrack.validate.motion`,
:mod:`camtrack.validate.cone`) under the plan's linear interpolation:

- the swept camera disc inside the bounds and clear of every motion-blocking obstacle;
- the visibility cone (camera to the guide's must-see segment) clear of every view-blocking
  obstacle at every instant;
- the view distance and tracking direction within their ranges at every instant;
- the speed bound (the chord).

The view angle is not the search's (the camera's heading is set after it,
:func:`camtrack.tracking.postprocess.view_angles`, which keeps it within the cone between
samples), nor is the guide's own motion.

A step that fails becomes a *forbidden move* (time index, cell, move; one ``int64`` key,
:func:`camtrack.kernels.steps.step_key`) and the search runs again without it, until the
path is proved or the search reports no path. Forbidding only moves proved to fail keeps
the search's answers true: ``infeasible`` then means that no path of the grid is valid
between samples. The feasible prefix of an ``infeasible`` answer is proved the same way (so
it still ends right before the failing time step); a search stopped by its deadline keeps
its path up to the first unprovable step. Each step is proved once (:class:`StepProver`
remembers the answers), and only the returned paths' steps (from round
:data:`AROUND_FROM_ROUND` on, with the moves around a failed one, :meth:`StepProver.around`)
are proved, never every generated move.
"""

from __future__ import annotations

import hashlib
from collections.abc import Callable
from dataclasses import dataclass, replace

import numpy as np

from camtrack.kernels.edges import BOUNDS, COLLISION, OCCLUSION, SPEED
from camtrack.kernels.steps import Forbidden, step_keys
from camtrack.termination import Termination
from camtrack.tracking.problem import TrackingProblem
from camtrack.tracking.result import SearchResult, search_failure
from camtrack.tracking.memo import SharedLRU
from camtrack.tracking.table import legality_key
from camtrack.tracking.validity import REASONS
from camtrack.validate.cone import cone_interval_violations
from camtrack.validate.motion import (Motion, capsule_violations, range_interval_violations,
                                      speed_interval_violations)

__all__ = ["AROUND_FROM_ROUND", "MAX_ROUNDS", "MAX_STEPS", "STEPS", "VERDICTS", "ProofStats", "StepProver",
           "forget_shared_verdicts", "move_codes", "proved_search", "revert_unproved", "shared_verdicts", "step_codes"]

#: Most searches of one plan (the first and its re-runs) before the proof gives up.
MAX_ROUNDS = 256

#: The reason code (:mod:`camtrack.kernels.edges`) of each check of the validator.
_CODE = {"bounds": BOUNDS, "distance": BOUNDS, "direction": BOUNDS, "collision": COLLISION,
         "occlusion": OCCLUSION, "speed": SPEED}

#: Halvings of the cone's bisection when proving a move: what is not proved clear by then
#: is forbidden (sound: the validator, bisecting deeper, proves everything this proves).
PROOF_CONE_DEPTH = 8
#: Unproved sub-intervals of one (move, obstacle) pair at one depth past which the proof
#: forbids the move.
PROOF_CONE_PIECES = 16
#: Moves proved between two looks at the deadline (about 10 ms of proofs; each call of the
#: validators costs about 1.5 ms besides its moves, so smaller chunks cost more).
PROOF_CHUNK = 128
#: The round from which the moves around a failed step are proved with it
#: (:meth:`StepProver.around`). On the bundled scenes every plan needs at most 3 rounds
#: without them, with the same paths, and they cost 81 proofs per failed step (+240 ms on
#: paper-fig4 under the direction weight); they save rounds where failures cluster (BFP on
#: westport: 5 rounds without them, 2 with).
AROUND_FROM_ROUND = 3
#: The verdict of a move whose proof the deadline stopped (not a reason code).
NOT_PROVED = -1


@dataclass
class ProofStats:
    """What proving a search's path took.

    Attributes
    ----------
    rounds : int
        Searches run (1: the first path was proved).
    forbidden : int
        Moves forbidden.
    proved : int
        Distinct steps checked exactly by this search (others' verdicts reused: not counted).
    """

    rounds: int = 0
    forbidden: int = 0
    proved: int = 0


def step_codes(problem: TrackingProblem, phi: np.ndarray, l: np.ndarray, steps: np.ndarray | None = None
               ) -> np.ndarray:
    """Exact verdicts on steps of a path (any values, on the grid or not) between samples.

    Parameters
    ----------
    problem : TrackingProblem
    phi, l : ndarray, shape (M,)
        The path from slice 0.
    steps : ndarray of int, optional
        The steps ``k`` (``k -> k + 1``) to check; default all ``M - 1``.

    Returns
    -------
    ndarray of int64
        Per step: see :func:`move_codes`.
    """
    ks = np.arange(max(len(phi) - 1, 0)) if steps is None else np.asarray(steps, dtype=np.int64)
    if len(ks) == 0:
        return np.zeros(0, dtype=np.int64)
    # verdicts kept for later plans of the problem (the post-processing's shortcuts of one
    # tour come out the same to the bit from plan to plan: :data:`STEPS`)
    store = STEPS.get(_problem_key(problem, None), dict)
    rows = np.ascontiguousarray(np.column_stack([ks, phi[ks], l[ks], phi[ks + 1], l[ks + 1]]), dtype=float)
    keys = [r.tobytes() for r in rows]
    codes = np.array([store.get(q, -1) for q in keys], dtype=np.int64)
    ask = np.nonzero(codes < 0)[0]
    if len(ask):
        a = ks[ask]
        codes[ask] = move_codes(problem, a, phi[a], l[a], phi[a + 1], l[a + 1])
        if len(store) > MAX_STEPS:
            store.clear()
        store.update(zip([keys[i] for i in ask.tolist()], codes[ask].tolist()))
    return codes


def move_codes(problem: TrackingProblem, k: np.ndarray, phi0: np.ndarray, l0: np.ndarray, phi1: np.ndarray,
               l1: np.ndarray) -> np.ndarray:
    """Exact verdicts on moves from ``(k, phi0, l0)`` to ``(k + 1, phi1, l1)`` between samples.

    Returns
    -------
    ndarray of int64
        Per move: 0 when proved, else the reason code of its first failing check (bounds
        for the ranges, collision, occlusion, speed).
    """
    m = len(k)
    if m == 0:
        return np.zeros(0, dtype=np.int64)
    p, tr = problem.params, problem.trajectory
    kk = np.column_stack([k, k + 1]).reshape(-1)  # samples a0, b0, a1, b1, ...: intervals 0, 2, 4, ... are the moves
    phi = np.column_stack([phi0, phi1]).reshape(-1)
    l = np.column_stack([l0, l1]).reshape(-1)
    cam = problem.space.camera_xy(kk, phi, l)
    d = tr.xy[kk] - cam
    heading = np.arctan2(d[:, 1], d[:, 0])  # the view angle is not proved here: keep it 0
    camera = np.column_stack([cam, heading, phi, l, np.zeros(2 * m)])
    target = np.column_stack([tr.xy[kk], tr.theta[kk]])
    mo = Motion.from_arrays(tr.t[kk], target, camera).subset(np.arange(0, 2 * m, 2))
    out: list = []
    capsule_violations(problem.scene, mo, "camera", p.camera_radius, out, quick=True)
    cone_interval_violations(problem.scene, mo, p.must_see_width, out, depth=PROOF_CONE_DEPTH,
                             max_pieces=PROOF_CONE_PIECES, quick=True)
    range_interval_violations(mo, p, out)
    speed_interval_violations(mo, p, out)
    codes = np.zeros(m, dtype=np.int64)
    for v in out:
        code = _CODE.get(v.check)
        if code is not None and codes[v.interval] == 0:
            codes[v.interval] = code
    return codes


class StepProver:
    """Proves moves of the grid, each move once.

    Parameters
    ----------
    problem : TrackingProblem
    start : (phi, l) or None
        The search's given start (its first step leaves from it, cell ``n_phi * n_l`` of a
        key), or None.
    stop : Termination, optional
        Checked between chunks of :data:`PROOF_CHUNK` moves: once it says stop, the moves
        not proved yet get the verdict :data:`NOT_PROVED` (and are not remembered).
    known : dict, optional
        Verdicts so far, by move key, filled as it proves (default: its own;
        :func:`shared_verdicts`: those of every plan of the same problem and start).

    Attributes
    ----------
    checked : int
        Moves this prover checked exactly.
    """

    def __init__(self, problem: TrackingProblem, start: tuple[float, float] | None,
                 stop: Termination | None = None, known: dict[int, int] | None = None) -> None:
        self.problem = problem
        self.start = start
        self.stop = Termination.of(stop)
        self.known: dict[int, int] = {} if known is None else known
        self.checked = 0

    def cells(self, phi: np.ndarray, l: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Grid indices (i, j) of a grid path's samples (sample 0 of a given start: its
        nearest node, as the searches take it)."""
        space = self.problem.space
        dl = space.l[1] - space.l[0] if space.n_l > 1 else 1.0
        i = np.clip(np.rint((phi - space.phi[0]) / space.params.dphi), 0, space.n_phi - 1).astype(np.int64)
        j = np.clip(np.rint((l - space.l[0]) / dl), 0, space.n_l - 1).astype(np.int64)
        if self.start is not None and len(i):
            i[0], j[0] = space.nearest_index(float(self.start[0]), float(self.start[1]))
        return i, j

    def move_keys(self, k: np.ndarray, i0: np.ndarray, j0: np.ndarray, i1: np.ndarray, j1: np.ndarray
                  ) -> np.ndarray:
        """The keys of the moves from (k, i0, j0) to (k + 1, i1, j1) (k = 0 from a given start
        leaves from the start)."""
        space = self.problem.space
        at_start = (k == 0) if self.start is not None else np.zeros(len(k), dtype=bool)
        cell = np.where(at_start, space.slice_size, i0 * space.n_l + j0)
        return step_keys(k, cell, (i1 - i0 + 1) * 3 + (j1 - j0 + 1), space.slice_size)

    def keys(self, phi: np.ndarray, l: np.ndarray) -> np.ndarray:
        """The move key of each step of a grid path."""
        i, j = self.cells(phi, l)
        return self.move_keys(np.arange(max(len(i) - 1, 0), dtype=np.int64), i[:-1], j[:-1], i[1:], j[1:])

    def prove(self, k: np.ndarray, i0: np.ndarray, j0: np.ndarray, i1: np.ndarray, j1: np.ndarray
              ) -> tuple[np.ndarray, np.ndarray]:
        """(keys, verdicts) of the moves from (k, i0, j0) to (k + 1, i1, j1) (k = 0 from a given
        start leaves from the start), proving those not proved before (:func:`move_codes`)."""
        space = self.problem.space
        at_start = (k == 0) if self.start is not None else np.zeros(len(k), dtype=bool)
        keys = self.move_keys(k, i0, j0, i1, j1)
        fresh = np.fromiter((q not in self.known for q in keys.tolist()), dtype=bool, count=len(keys))
        idx = np.nonzero(fresh)[0]
        idx = idx[np.unique(keys[idx], return_index=True)[1]]  # each fresh move once
        if len(idx):
            phi0, l0 = space.phi[i0[idx]], space.l[j0[idx]]
            if self.start is not None:
                phi0 = np.where(at_start[idx], float(self.start[0]), phi0)
                l0 = np.where(at_start[idx], float(self.start[1]), l0)
            for a in range(0, len(idx), PROOF_CHUNK):
                if self.stop.done():
                    break
                c = slice(a, a + PROOF_CHUNK)
                got = move_codes(self.problem, k[idx][c], phi0[c], l0[c], space.phi[i1[idx][c]], space.l[j1[idx][c]])
                self.known.update(zip(keys[idx][c].tolist(), got.tolist()))
                self.checked += len(got)
        return keys, np.fromiter((self.known.get(q, NOT_PROVED) for q in keys.tolist()), dtype=np.int64,
                                 count=len(keys))

    def path(self, phi: np.ndarray, l: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(keys, verdicts) of every step of a grid path."""
        i, j = self.cells(phi, l)
        n = len(i)
        return self.prove(np.arange(max(n - 1, 0), dtype=np.int64), i[:-1], j[:-1], i[1:], j[1:])

    def around(self, phi: np.ndarray, l: np.ndarray, steps: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(keys, verdicts) of every move from the cells around each failed step's first cell
        (its 3 x 3 neighbourhood; a given start: the start's moves): the moves a search
        tries next. Proving them with the failure saves rounds."""
        space = self.problem.space
        i, j = self.cells(phi, l)
        off = np.arange(-1, 2)
        di, dj, ei, ej = (g.reshape(-1) for g in np.meshgrid(off, off, off, off, indexing="ij"))
        k = np.repeat(steps, len(di))
        i0 = np.repeat(i[steps], len(di)) + np.tile(di, len(steps))
        j0 = np.repeat(j[steps], len(di)) + np.tile(dj, len(steps))
        if self.start is not None:  # from the start: only its own moves
            own = (k != 0) | ((np.tile(di, len(steps)) == 0) & (np.tile(dj, len(steps)) == 0))
            k, i0, j0 = k[own], i0[own], j0[own]
            eo = (np.tile(ei, len(steps))[own], np.tile(ej, len(steps))[own])
        else:
            eo = (np.tile(ei, len(steps)), np.tile(ej, len(steps)))
        i1, j1 = i0 + eo[0], j0 + eo[1]
        inside = ((i0 >= 0) & (i0 < space.n_phi) & (j0 >= 0) & (j0 < space.n_l) & (i1 >= 0) & (i1 < space.n_phi)
                  & (j1 >= 0) & (j1 < space.n_l))
        return self.prove(k[inside], i0[inside], j0[inside], i1[inside], j1[inside])


#: Move verdicts kept for later plans, for at most 16 problems (the page's live tuning replans
#: one tour with new weights: a move's verdict does not depend on them).
VERDICTS: SharedLRU[dict[int, int]] = SharedLRU(16)


#: Verdicts of steps between any configurations (:func:`step_codes`: the post-processing's
#: shortcuts), by the step's slice and end values, for at most 4 problems.
STEPS: SharedLRU[dict[bytes, int]] = SharedLRU(4)
#: Most step verdicts kept per problem, about 6 MB (then they are dropped and gathered again).
MAX_STEPS = 50_000


def _problem_key(problem: TrackingProblem, start: tuple[float, float] | None) -> bytes:
    """What a move's verdict depends on besides the move: the legality (:func:`legality_key`),
    the speed bound, the time step and the search's start."""
    p = problem.params
    h = hashlib.blake2b(legality_key(problem.scene, problem.space), digest_size=20)
    h.update(np.array([p.v_max, problem.space.dt, np.nan if start is None else start[0],
                       np.nan if start is None else start[1]]).tobytes())
    return h.digest()


def shared_verdicts(problem: TrackingProblem, start: tuple[float, float] | None) -> dict[int, int]:
    """The move verdicts every plan of this problem's legality (:func:`legality_key`), speed
    bound and start shares (:data:`VERDICTS`). A move's verdict is a fact of the geometry:
    plans that write the same key write the same value."""
    return VERDICTS.get(_problem_key(problem, start), dict)


def forget_shared_verdicts() -> None:
    """Drop every shared move and step verdict (benchmarks measure a plan's whole work with it)."""
    VERDICTS.clear()
    STEPS.clear()


def proved_search(problem: TrackingProblem, search: Callable[[Forbidden | None], SearchResult], *,
                  start: tuple[float, float] | None = None, deadline: Termination | None = None,
                  max_rounds: int = MAX_ROUNDS, seed: bool = False) -> tuple[SearchResult, ProofStats]:
    """Run ``search`` until the path it returns is proved between samples.

    Parameters
    ----------
    problem : TrackingProblem
    search : callable
        ``search(forbidden)`` runs the planner with these forbidden moves (None: none).
    start : (phi, l) or None
        The start given to the search.
    deadline : Termination, optional
        Checked between rounds: then the proved prefix, ``timeout`` or ``cancelled``.
    max_rounds : int
        Searches at most; past them the proved prefix, ``infeasible``, says so.
    seed : bool
        Forbid from the first search the moves earlier plans of the same legality, speed
        bound and start proved invalid (:func:`shared_verdicts`), so the rounds that would
        find them again are saved. Only for an exact search (the optimal planner): its proved
        path is the optimum over every valid move whatever invalid moves it is forbidden, so
        the plan does not depend on which plans came before (every move in ``banned`` is
        invalid, and the final path is proved). A greedy search (BFP, the beam's band) could
        take another path with more moves forbidden: it is not seeded.

    Returns
    -------
    SearchResult
        The proved path (``expanded`` and ``generated`` summed over the rounds); the proved
        prefix of an ``infeasible`` answer; a stopped search's path cut at its first
        unprovable step.
    ProofStats
    """
    stop = Termination.of(deadline)
    prover = StepProver(problem, start, stop, shared_verdicts(problem, start))
    # the moves earlier plans proved invalid (list(): another plan may add some meanwhile)
    banned: dict[int, int] = {q: v for q, v in list(prover.known.items()) if v > 0} if seed else {}
    stats = ProofStats(forbidden=len(banned))
    expanded = generated = 0
    fb = _forbidden(banned) if banned else None
    while True:
        res = search(fb)
        stats.rounds += 1
        expanded += res.expanded
        generated += res.generated
        keys, codes = prover.path(res.phi, res.l)
        bad = np.nonzero(codes)[0]
        res = replace(res, expanded=expanded, generated=generated)
        stats.proved = prover.checked
        if (codes == NOT_PROVED).any():  # stopped while proving: the proved prefix
            return _stopped(problem, res, int(bad[0]), stop.reason() or "timeout"), stats
        if len(bad) == 0:
            return res, stats
        if res.status not in ("ok", "infeasible"):  # stopped: what it has, up to the first unproved step
            return _cut(res, int(bad[0])), stats
        banned.update(zip(keys[bad].tolist(), codes[bad].tolist()))
        if stats.rounds >= AROUND_FROM_ROUND:
            near_keys, near_codes = prover.around(res.phi, res.l, bad)
            fails = near_codes != 0
            banned.update(zip(near_keys[fails].tolist(), near_codes[fails].tolist()))
        stats.proved = prover.checked
        stats.forbidden = len(banned)
        why = stop.reason() or ("rounds" if stats.rounds >= max_rounds else None)
        if why is not None and res.status == "infeasible":
            return _cut(res, int(bad[0])), stats
        if why is not None:
            return _gave_up(problem, res, int(bad[0]), int(codes[bad[0]]), why, stats.rounds), stats
        fb = _forbidden(banned)


def _forbidden(banned: dict[int, int]) -> Forbidden:
    """The search's forbidden moves: the keys of ``banned``, sorted, and their codes."""
    order = sorted(banned)
    return Forbidden(np.asarray(order, dtype=np.int64), np.asarray([banned[k] for k in order], dtype=np.int64))


def _cut(res: SearchResult, k: int) -> SearchResult:
    """``res`` with its path ending at sample ``k`` (step ``k`` could not be proved)."""
    return replace(res, phi=res.phi[: k + 1].copy(), l=res.l[: k + 1].copy())


def _stopped(problem: TrackingProblem, res: SearchResult, k: int, why: str) -> SearchResult:
    """The proved prefix (up to sample ``k``) of a path whose proof the deadline or a
    cancellation stopped."""
    fail = search_failure(problem.space, why, k + 1, {name: 0 for name in REASONS}, reached=k)
    return replace(_cut(res, k), status=why, failure=fail)


def _gave_up(problem: TrackingProblem, res: SearchResult, k: int, code: int, why: str, rounds: int) -> SearchResult:
    """The proved prefix of an ``ok`` path whose step ``k`` failed, when no more rounds run."""
    reasons = {name: 0 for name in REASONS}
    reasons[REASONS[code - 1]] = 1
    status = "infeasible" if why == "rounds" else why
    fail = search_failure(problem.space, status, k + 1, reasons, reached=k)
    if why == "rounds":
        fail = replace(fail, message=f"no path proved valid between samples in {rounds} search rounds: the step "
                                     f"from time step {k} to {k + 1} (t = {fail.t:.2f} s) is not, "
                                     f"{REASONS[code - 1]}")
    return replace(_cut(res, k), status=status, failure=fail)


def revert_unproved(problem: TrackingProblem, raw_phi: np.ndarray, raw_l: np.ndarray, phi: np.ndarray,
                    l: np.ndarray) -> tuple[np.ndarray, np.ndarray, int]:
    """Undo the changes of a proved path that break its proof between samples.

    ``phi, l`` is ``raw_phi, raw_l`` (proved) with some samples changed (smoothing). Every
    step touching a changed sample is proved; each maximal run of changed samples next to a
    failing step goes back to the raw path, whose steps are proved.

    Returns
    -------
    phi, l : ndarray
    reverted : int
        Runs put back.
    """
    changed = (phi != raw_phi) | (l != raw_l)
    n = len(phi)
    if n < 2 or not changed.any():
        return phi, l, 0
    touch = np.nonzero(changed[:-1] | changed[1:])[0]
    bad = touch[step_codes(problem, phi, l, touch) != 0]
    if len(bad) == 0:
        return phi, l, 0
    phi, l = phi.copy(), l.copy()
    edges = np.diff(np.concatenate([[0], changed.astype(np.int8), [0]]))
    runs = list(zip(np.nonzero(edges == 1)[0].tolist(), (np.nonzero(edges == -1)[0] - 1).tolist()))
    reverted = 0
    for a, b in runs:  # samples a..b changed: steps a-1 .. b touch them
        if np.any((bad >= a - 1) & (bad <= b)):
            phi[a : b + 1], l[a : b + 1] = raw_phi[a : b + 1], raw_l[a : b + 1]
            reverted += 1
    return phi, l, reverted
