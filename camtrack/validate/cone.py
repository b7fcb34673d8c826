"""The visibility cone at every instant of an interval: a sound proof by convex hulls and
bisection.

**The cone.** At ``tau`` it is the triangle ``T(tau)`` with apex ``C(tau)`` and base the segment
of length ``s`` (``must_see_width``) centred on ``G(tau)``, perpendicular to the camera-guide
line: base ends ``E+-(tau) = G(tau) +- (s/2) n(tau)``, ``n(tau)`` the unit normal of
``D(tau) = C(tau) - G(tau)``. ``C``, ``G`` and ``D`` are linear in ``tau`` (see
:mod:`camtrack.validate.motion`); only ``n`` is not.

**The enclosure.** Split the triangle at ``G`` into its halves ``T+-(tau)``, each the
triangle ``C(tau), G(tau), E+-(tau)``. For a sub-interval ``[a, b]`` let

    H+- = conv{C(a), C(b), G(a), G(b), E+-(a), E+-(b)},
    eps = (s/2) * (b - a)^2 / 8 * M,   M >= max over [a, b] of |n''(tau)|.

*Claim:* ``T+-(tau)`` lies in ``H+- (+) disc(eps)`` for every ``tau`` in ``[a, b]``, so if
``distance(H+-, O) > eps`` for both halves, no cone of ``[a, b]`` meets the obstacle ``O``.

*Proof.* Write ``lam = (tau - a) / (b - a)`` and, for any function ``f``, ``f~(tau) = (1 - lam)
f(a) + lam f(b)`` (the chord). A point of ``T+(tau)`` is ``P = (1 - x) C + x (G + y (s/2) n)``
with ``x, y`` in [0, 1], all at ``tau``. Since ``C`` and ``G`` are linear, ``C = C~`` and ``G = G~``,
so ``P = P~ + x y (s/2) (n - n~)`` where ``P~ = (1 - lam) P(a) + lam P(b)`` is the chord of the
points with the same ``x, y`` at ``a`` and ``b``: those lie in ``T+(a)`` and ``T+(b)``, so ``P~``
lies in ``H+``. The chord error of a twice differentiable vector function is at most
``(b - a)^2 / 8 * max |f''|`` (apply the scalar bound ``(tau - a)(b - tau) / 2 * max|g''|`` to
``e . (f - f~)`` for every unit ``e``), so ``|P - P~| <= (s/2) (b - a)^2 / 8 * M = eps``.
Likewise for ``T-``. *Bound on* ``M``: ``n`` turns with ``D``; with ``psi`` the angle of ``D``,
``psi' = c / q`` and ``psi'' = -2 c (D . V) / q^2`` (``c = D_k x V``, ``q = |D|^2``), and ``|n''|^2 =
psi''^2 + psi'^4 <= (2 |c| |V| / d^3)^2 + (c^2 / d^4)^2`` with ``d`` the exact minimum of ``|D|``
over ``[a, b]``. (The chord error, unlike a single hull of whole cones, shrinks with the square
of the sub-interval, so the bisection converges fast.)

**The method** (``cone_interval_violations``), per interval ``k`` and view-blocking obstacle:

1. the exact cones at the interval's ends (its samples): a hit is a violation at that end;
2. otherwise the enclosure of ``[0, 1]``; clear (distance > ``eps + CONE_TOL``) proves it;
3. otherwise bisect: at the midpoint the interpolated poses are exact and the exact cone
   (shapely, touching counts) is checked; a hit is a violation at that instant; each half
   is tried again by its own enclosure, down to ``CONE_DEPTH`` halvings (sub-intervals of
   ``2**-CONE_DEPTH`` of the interval). A pair still unproved there, or with more than
   ``CONE_PIECES`` unproved sub-intervals at one depth, is reported *not proved*
   (``Violation.unproved``): conservative, an ``ok`` plan must be proved.

``CONE_TOL`` (1e-9 scene units) is added to ``eps`` so that rounding in the distances can
only make the proof fail, never pass wrongly. A camera within 1e-9 of the guide's centre
has no cone direction: such an interval is never proved (the distance check names it).
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import shapely

from camtrack.geometry import cone_triangles
from camtrack.scene import Scene
from camtrack.validate.motion import Motion
from camtrack.validate.pieces import Pieces, pieces, surely_clear
from camtrack.validate.report import Violation
from camtrack.validate.samples import TOL

__all__ = ["CONE_DEPTH", "CONE_PIECES", "CONE_TOL", "cone_interval_violations"]

#: Halvings of an interval before an unproved cone is reported as not proved.
CONE_DEPTH = 16
#: Most unproved sub-intervals of one (interval, obstacle) pair at one depth.
CONE_PIECES = 256
#: Margin (scene units) the enclosure must keep beyond ``eps`` to prove an interval.
CONE_TOL = 1e-9


def _enclosure_points(mo: Motion, k: np.ndarray, a: np.ndarray, b: np.ndarray, width: float):
    """The points (n, 6, 2) whose hulls are the two half-cone enclosures, and ``eps``, of
    sub-intervals ``[a, b]`` of intervals ``k``."""
    ga, ca = mo.at(k, a)
    gb, cb = mo.at(k, b)
    ta, tb = cone_triangles(ca, ga, width), cone_triangles(cb, gb, width)
    # base end E+ (vertex 1) and E- (vertex 2)
    p1, p2 = (np.stack([ca, cb, ga, gb, ta[:, e], tb[:, e]], axis=1) for e in (1, 2))
    return p1, p2, _eps(mo, k, a, b, width)


def _hulls(pts: np.ndarray) -> np.ndarray:
    """The convex hulls of point sets (n, 6, 2): the hull of a line through the points is
    theirs, the same geometry as a multipoint's hull, and four times faster to build."""
    return shapely.convex_hull(shapely.linestrings(pts))


def _near(scene: Scene, mo: Motion, index: Pieces, width: float, quick: bool) -> np.ndarray:
    """The intervals whose cones may come near a view-blocking obstacle: those whose box
    around both enclosures (grown by ``eps + CONE_TOL``) meets one. Every other interval is
    proved clear (its enclosures lie in the box). ``quick``: the box not grown, but proved
    farther than that from the whole region by the compiled test (:func:`_near_pairs`)."""
    k = np.arange(mo.m)
    z, o = np.zeros(mo.m), np.ones(mo.m)
    tri = np.concatenate([cone_triangles(mo.c0, mo.g0, width), cone_triangles(mo.c1, mo.g1, width)], axis=1)
    grow = np.where(np.isfinite(eps := _eps(mo, k, z, o, width)), eps, np.inf) + CONE_TOL
    finite = np.isfinite(grow)
    if quick:  # the boxes the compiled test proves farther than grow from the whole region
        lo, hi = tri.min(axis=1)[finite], tri.max(axis=1)[finite]
        corners = np.stack([lo, np.column_stack([hi[:, 0], lo[:, 1]]), hi, np.column_stack([lo[:, 0], hi[:, 1]])],
                           axis=1)
        hit = np.nonzero(~surely_clear(scene, "view", corners, grow[finite]))[0]
    else:
        lo, hi = tri.min(axis=1) - grow[:, None], tri.max(axis=1) + grow[:, None]
        boxes = shapely.box(lo[finite, 0], lo[finite, 1], hi[finite, 0], hi[finite, 1])
        hit = np.unique(index.query(boxes, "intersects")[0])
    return np.union1d(k[finite][hit], k[~finite])


def _eps(mo: Motion, k: np.ndarray, a: np.ndarray, b: np.ndarray, width: float) -> np.ndarray:
    """``eps`` of sub-intervals ``[a, b]`` of intervals ``k`` (the module docstring)."""
    d, _ = mo.distance_min(k, a, b)
    v = mo.v[k]
    c = np.abs(mo.d0[k, 0] * v[:, 1] - mo.d0[k, 1] * v[:, 0])
    vn = np.hypot(v[:, 0], v[:, 1])
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        m = np.hypot(2 * c * vn / d ** 3, (c / d ** 2) ** 2)
        m = np.where(c == 0, 0.0, m)  # D keeps its direction: n is constant
    m = np.where(d > TOL, m, np.inf)
    return (width / 2) * (b - a) ** 2 / 8 * m


def _unproved(scene: Scene, mo: Motion, k: np.ndarray, a: np.ndarray, b: np.ndarray, j: np.ndarray,
              geoms: np.ndarray, width: float, quick: bool) -> tuple[np.ndarray, np.ndarray]:
    """Which sub-intervals' enclosures come within ``eps + CONE_TOL`` of their obstacle ``j``,
    and which of them never can be proved: ``eps`` is infinite where the camera comes
    within ``TOL`` of the guide, and stays so in the half holding that instant. ``quick``:
    enclosures the compiled test proves clear of the whole view-blocking region are not
    measured against their obstacle (:func:`_near_pairs`)."""
    p1, p2, eps = _enclosure_points(mo, k, a, b, width)
    lim = eps + CONE_TOL
    hopeless = ~np.isfinite(eps)
    still = hopeless.copy()
    ask = np.arange(len(k))
    if quick:
        ask = np.nonzero(~(surely_clear(scene, "view", p1, lim) & surely_clear(scene, "view", p2, lim)))[0]
    near = (shapely.distance(_hulls(p1[ask]), geoms[j[ask]]) <= lim[ask]) | \
        (shapely.distance(_hulls(p2[ask]), geoms[j[ask]]) <= lim[ask])
    still[ask] |= near
    return still, hopeless


def _end_hits(scene: Scene, mo: Motion, index: Pieces, width: float, quick: bool) -> list[tuple[int, float, int]]:
    """(interval, tau, obstacle) of the exact cones at the intervals' ends (tau 0 and 1) that
    meet an obstacle. Each interval's own ends, so the intervals need not be consecutive; an
    end shared by consecutive intervals (the same camera and guide positions) is one cone,
    tested once. ``quick``: as in :func:`_near_pairs`."""
    ends = np.concatenate([np.column_stack([mo.g0, mo.c0]), np.column_stack([mo.g1, mo.c1])])
    uniq, inverse = np.unique(ends, axis=0, return_inverse=True)
    tri = cone_triangles(uniq[:, 2:], uniq[:, :2], width)
    ask = np.arange(len(uniq))
    if quick:  # the cones the compiled test proves clear of the region: no query
        ask = np.nonzero(~surely_clear(scene, "view", tri, 0.0))[0]
    u, j = index.query(shapely.polygons(np.concatenate([tri[ask], tri[ask, :1]], axis=1)), "intersects")
    # the pairs come sorted by cone, then obstacle
    u = ask[u]
    count = np.bincount(u, minlength=len(uniq))
    first = np.cumsum(count) - count  # each cone's first pair
    out = []
    for half, tau in ((0, 0.0), (1, 1.0)):  # every interval's start, then its end, as one query per end gave
        cone = inverse.reshape(-1)[half * mo.m:(half + 1) * mo.m]
        n = count[cone]
        k = np.repeat(np.arange(mo.m), n)
        pick = np.repeat(first[cone] - (np.cumsum(n) - n), n) + np.arange(int(n.sum()))
        out += [(kk, tau, jj) for kk, jj in zip(k.tolist(), j[pick].tolist())]
    return out


def cone_interval_violations(scene: Scene, mo: Motion, width: float, out: list[Violation], *,
                             depth: int = CONE_DEPTH, max_pieces: int = CONE_PIECES, quick: bool = False) -> None:
    """The visibility cone clear of every view-blocking obstacle at every instant of every
    interval, by the method of the module docstring; one violation per (interval, obstacle).
    Intervals whose cones all stay in a box clear of every obstacle are proved first, at once.
    ``depth`` and ``max_pieces`` bound the bisection (the planners' proofs ask for less than
    the validator: what they cannot prove they forbid). ``quick`` (the planners' proofs)
    skips the exact distance query of whole intervals the compiled hull test proves clear;
    the validator keeps to shapely alone."""
    view = scene.view_obstacles
    if not view or mo.m == 0:
        return
    index = pieces(scene, "view")
    near = _near(scene, mo, index, width, quick)
    found: list[Violation] = []
    if len(near):
        _near_violations(scene, mo.subset(near), index, width, found, depth, max_pieces, quick)
    out += [replace(v, interval=int(near[v.interval])) for v in found]


def _near_violations(scene: Scene, mo: Motion, index: Pieces, width: float, out: list[Violation],
                     depth: int, max_pieces: int, quick: bool) -> None:
    """:func:`cone_interval_violations` of the intervals ``mo`` (each on its own)."""
    view = scene.view_obstacles
    nv = len(view)
    geoms = index.geoms
    found: dict[int, tuple[float, str]] = {}  # k * nv + j -> (tau, "hit" | "depth" | "pieces")
    for k, tau, j in _end_hits(scene, mo, index, width, quick):
        if k * nv + j not in found or found[k * nv + j][0] > tau:
            found[k * nv + j] = (tau, "hit")
    # level 0: the enclosures of whole intervals, queried against every obstacle at once
    ks = np.arange(mo.m)
    p1, p2, eps = _enclosure_points(mo, ks, np.zeros(mo.m), np.ones(mo.m), width)
    reach = np.where(np.isfinite(eps), eps, np.hypot(scene.width, scene.height)) + CONE_TOL
    key = np.unique(np.concatenate([_near_pairs(scene, index, pts, reach, quick) for pts in (p1, p2)]))
    key = key[~np.isin(key, list(found))]
    a, b = np.zeros(len(key)), np.ones(len(key))
    for _ in range(depth):
        if len(key) == 0:
            break
        uniq, counts = np.unique(key, return_counts=True)
        for kj in uniq[counts > max_pieces].tolist():  # too many pieces: give up on the pair
            i = int(np.argmax(key == kj))
            found[kj] = ((a[i] + b[i]) / 2, "pieces")
        key, a, b = _drop_found(found, key, a, b)
        mid = (a + b) / 2
        g, c = mo.at(key // nv, mid)
        tri = cone_triangles(c, g, width)
        hit = shapely.intersects(shapely.polygons(np.concatenate([tri, tri[:, :1]], axis=1)), geoms[key % nv])
        for i in np.nonzero(hit)[0][np.argsort(mid[hit], kind="stable")].tolist():
            found.setdefault(int(key[i]), (float(mid[i]), "hit"))
        key, a, b, mid = _drop_found(found, key, a, b, mid)
        key = np.concatenate([key, key])
        a, b = np.concatenate([a, mid]), np.concatenate([mid, b])
        still, hopeless = _unproved(scene, mo, key // nv, a, b, key % nv, geoms, width, quick)
        for i in np.nonzero(hopeless)[0].tolist():  # the pair stays unproved whatever the depth: stop now
            found.setdefault(int(key[i]), ((a[i] + b[i]) / 2, "depth"))
        key, a, b = key[still], a[still], b[still]
        key, a, b = _drop_found(found, key, a, b)
    for kj, aa, bb in zip(key.tolist(), a.tolist(), b.tolist()):
        found.setdefault(kj, ((aa + bb) / 2, "depth"))
    for kj in sorted(found):
        kk, jj = divmod(kj, nv)
        tau, how = found[kj]
        oid = view[jj].id
        what = {"hit": f"view-blocking obstacle {oid!r} cuts the visibility cone",
                "depth": f"not proved clear of view-blocking obstacle {oid!r}: the cone's enclosure still comes "
                         f"within eps + {CONE_TOL:g} of it after {depth} halvings",
                "pieces": f"not proved clear of view-blocking obstacle {oid!r}: more than {max_pieces} "
                          f"sub-intervals stay unproved at one depth"}[how]
        out.append(Violation("occlusion", what, None, float(mo.time(kk, tau)), kk, float(tau), oid, how != "hit"))


def _near_pairs(scene: Scene, index: Pieces, pts: np.ndarray, reach: np.ndarray, quick: bool) -> np.ndarray:
    """Keys ``interval * n_obstacles + obstacle`` of the hulls of the point sets ``pts``
    (H, 6, 2) within ``reach`` (H,) of an obstacle. ``quick``: the hulls the compiled test
    proves clear of every view-blocking obstacle (:func:`camtrack.validate.pieces.surely_clear`,
    with a margin) are neither built nor queried."""
    nv = len(scene.view_obstacles)
    ask = np.nonzero(~surely_clear(scene, "view", pts, reach))[0] if quick else np.arange(len(pts))
    q, j = index.query(_hulls(pts[ask]), "dwithin", reach[ask])
    return ask[q] * nv + j


def _drop_found(found: dict[int, tuple[float, str]], key: np.ndarray, *arrays: np.ndarray) -> tuple[np.ndarray, ...]:
    """The items whose (interval, obstacle) pair has no answer yet."""
    live = ~np.isin(key, np.fromiter(found, dtype=np.int64, count=len(found)))
    return (key[live],) + tuple(x[live] for x in arrays)
