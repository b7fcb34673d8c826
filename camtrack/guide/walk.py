"""The guide's walk when ``params.guide_accel`` is set: at rest at the ends and at every
waypoint, corners rounded, the acceleration within ``guide_accel`` (see
:mod:`camtrack.guide.plan`, "Time").

The route's polyline turns sharply at its vertices; a disc walking it at constant speed
changes velocity within one sample, and a camera that keeps it in view must do the same.
A person slows down at a corner, cuts it a little and stops where the tour stops. So:

1. **Legs.** The guide stops (speed 0) at every waypoint; each leg between two waypoints
   is walked on its own. It starts from rest too, unless a replanned tour goes on from a
   guide in motion (``Gait.start_speed``: its speed along the new route).
2. **Fillets.** Every interior vertex of a leg turning by ``theta`` is replaced by a circular
   arc tangent to its two segments at distance ``e`` from the vertex (radius
   ``R = e / tan(theta / 2)``). ``e`` starts at the most that helps, ``min(L_in / 2,
   L_out / 2, R_full tan(theta / 2))`` with ``R_full`` the radius taken at full speed.
3. **Speed.** ``v(s) <= min(guide_speed, sqrt(LATERAL * guide_accel / kappa(s)))`` on the
   arcs, 0 at the stops; a forward and a backward pass bound the change of ``v^2`` by
   ``2 ALONG guide_accel`` per unit of length (the time-optimal profile of a path under an
   acceleration bound, e.g. Bobrow, Dubowsky & Gibson, IJRR 1985; with ``LATERAL^2 +
   ALONG^2 = 1`` the two parts together stay within ``guide_accel``). The passes are
   cumulative minima: ``w_i = min(cap_i^2, w_(i-1) + 2 a ds_i)`` is
   ``2 a s_i + min_(j <= i) (cap_j^2 - 2 a s_j)``.
4. **Samples.** The time between two stops is stretched to a whole number of steps ``dt``
   (speeds scale down by at most that ratio, accelerations by its square), so every stop,
   every waypoint among them, is a sample and the samples stay evenly spaced in time.
5. **Proof.** The guide moves linearly between consecutive samples. Every such segment is
   tested for ``guide_radius`` clearance on the exact polygons
   (:func:`camtrack.guide.index.clear_exact`); the fillets a failing segment crosses shrink
   (``e *= SHRINK``) and the leg is sampled again, up to ``ROUNDS`` times; a corner still
   failing then, or whose ``e`` has shrunk to nothing, becomes a stop at the vertex itself,
   and so at once does a corner where even the segment cutting it a quarter point
   (``guide_speed * dt / (4 DENSITY)``) from the vertex is not clear (a route along a wall
   turning at its end has no room inside the turn).
   A leg whose every turning vertex is a stop walks the route's own segments, which are
   clear; should even that fail the exact test, the leg falls back to the constant-speed
   samples (:func:`camtrack.guide.timing.sample_polyline`). So every segment between samples
   is proved clear, as the route is.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import Callable

import numpy as np

from camtrack.errors import GuideError

__all__ = ["ALONG", "ARC_STEP", "DENSITY", "Gait", "LATERAL", "ROUNDS", "SHRINK", "leg_time", "walk"]

#: Shares of ``guide_accel`` for the turn (centripetal) and along the path (squares sum to 1).
LATERAL = 0.8
ALONG = 0.6
#: Points of the dense curve per guide step ``guide_speed * dt``, and the largest angle
#: (radians) between two points of an arc (a sample between them is off the arc by at most
#: ``R (1 - cos(ARC_STEP / 2))``, 3e-4 R).
DENSITY = 4
ARC_STEP = math.pi / 64
#: Factor on a failing fillet's tangent length, and the rounds before it becomes a stop.
SHRINK = 0.6
ROUNDS = 6


@dataclass(frozen=True)
class Gait:
    """How the guide may walk.

    Attributes
    ----------
    speed : float
        ``guide_speed`` (units/s).
    accel : float
        ``guide_accel`` (units/s^2).
    dt : float
        The time step (s).
    max_steps : int
        The most samples of the tour.
    start_speed : float
        The speed at the first sample, along the route (0: from rest; a replanned tour goes
        on at the speed it had).
    """

    speed: float
    accel: float
    dt: float
    max_steps: int
    start_speed: float = 0.0


#: ``clear(a, b)``: whether each segment ``a[i] -> b[i]`` keeps the guide's clearance.
Clear = Callable[[np.ndarray, np.ndarray], np.ndarray]
#: ``room(p)``: each point's clearance beyond the guide's (distance to the nearest obstacle
#: or edge of the bounds, minus ``guide_radius``), (n, 2) -> (n,).
Room = Callable[[np.ndarray], np.ndarray]


def leg_time(length: np.ndarray | float, v: float, a: float) -> np.ndarray:
    """The least time (s) of a walk from rest to rest along a straight line of ``length``
    at most ``v`` and accelerating at most ``ALONG * a`` along it: a lower bound for any leg
    of that length, which may only be longer and bend (shape of ``length``).

    Examples
    --------
    >>> float(leg_time(10.0, 1.0, 1.0 / ALONG))  # 1 s up to speed, 8 s at it, 1 s down
    10.0
    """
    length = np.asarray(length, dtype=float)
    along = ALONG * a
    with np.errstate(divide="ignore", over="ignore"):  # a subnormal guide_accel: forever (inf)
        ramp = v * v / along  # the length of the ramps up to v and down again
        return np.where(length >= ramp, length / v + v / along, 2.0 * np.sqrt(length / along))


def _too_many(count: int, length: float, gait: Gait) -> GuideError:
    return GuideError("params.max_steps",
                      f"the tour is {length:.6g} long and needs more than max_steps = {gait.max_steps} samples at "
                      f"guide_speed {gait.speed:g} and guide_accel {gait.accel:g}, at rest at every waypoint (dt = "
                      f"{gait.dt:g}; at least {count} so far)")


def _turns(poly: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Segment lengths (m-1,), unit directions (m-1, 2) and each vertex's turn (m,) in
    ``[0, pi]`` (0 at the ends and next to zero-length segments)."""
    d = np.diff(poly, axis=0)
    length = np.hypot(d[:, 0], d[:, 1])
    u = np.divide(d, length[:, None], out=np.zeros_like(d), where=length[:, None] > 0)
    turn = np.zeros(len(poly))
    if len(poly) > 2:
        dot = np.clip((u[:-1] * u[1:]).sum(axis=1), -1.0, 1.0)
        ok = (length[:-1] > 0) & (length[1:] > 0)
        turn[1:-1] = np.where(ok, np.arccos(dot), 0.0)
    return length, u, turn


def _initial_tangents(length: np.ndarray, turn: np.ndarray, r_full: float) -> np.ndarray:
    """The largest useful fillet tangent length at every vertex (m,): half of each
    neighbouring segment, and no more than full speed needs (radius ``r_full``)."""
    e = np.zeros(len(turn))
    if len(turn) > 2:
        half = 0.5 * np.minimum(length[:-1], length[1:])
        e[1:-1] = np.minimum(half, r_full * np.tan(np.minimum(turn[1:-1], math.pi - 1e-9) / 2.0))
    e[turn <= 0] = 0.0
    return e


def _curve(poly: np.ndarray, turns: tuple[np.ndarray, np.ndarray], e: np.ndarray, ds: float
           ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The leg as a dense curve: points (M, 2), curvature (M,), the vertex whose fillet each
    point lies on (-1 on straight parts) and the stops (M,) (both ends, and every turning
    vertex without a fillet). ``turns`` is ``(u, turn)`` of :func:`_turns`."""
    u, turn = turns
    pts, kap, own, stop = [poly[:1]], [0.0], [-1], [True]
    cur = poly[0]
    m = len(poly)
    for j in range(1, m):
        end = poly[j] - u[j - 1] * e[j]
        n = int(math.ceil(float(np.hypot(*(end - cur))) / ds))
        if n:
            line = cur + (end - cur) * (np.arange(1, n + 1)[:, None] / n)
            line[-1] = end
            pts.append(line)
            kap += [0.0] * n
            own += [-1] * n
            stop += [False] * n
        cur = end
        if j == m - 1:
            break
        if e[j] > 0:
            u1, u2 = u[j - 1], u[j]
            radius = e[j] / math.tan(turn[j] / 2.0)
            side = 1.0 if u1[0] * u2[1] - u1[1] * u2[0] > 0 else -1.0
            centre = end + side * radius * np.array([-u1[1], u1[0]])
            a0 = math.atan2(end[1] - centre[1], end[0] - centre[0])
            k = max(2, int(math.ceil(radius * turn[j] / ds)), int(math.ceil(turn[j] / ARC_STEP)))
            ang = a0 + side * turn[j] * np.arange(1, k + 1) / k
            arc = centre + radius * np.stack([np.cos(ang), np.sin(ang)], axis=1)
            arc[-1] = poly[j] + u2 * e[j]
            pts.append(arc)
            kap += [1.0 / radius] * k
            own += [j] * k
            stop += [False] * k
            cur = arc[-1]
        elif turn[j] > 0:
            stop[-1] = True
    stop[-1] = True
    return np.concatenate(pts), np.asarray(kap), np.asarray(own), np.asarray(stop)


def _profile(xy: np.ndarray, kappa: np.ndarray, stop: np.ndarray, v: float, a: float, start: float = 0.0
             ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Arc length, speed and time (each (M,)) at every point of the dense curve on the
    fastest profile (module step 3), at most ``start`` at the first point; between two
    points the acceleration is constant."""
    ds = np.hypot(*np.diff(xy, axis=0).T)
    s = np.concatenate([[0.0], np.cumsum(ds)])
    cap = np.full(len(s), v * v)
    bend = kappa > 0
    cap[bend] = np.minimum(cap[bend], LATERAL * a / kappa[bend])
    cap[stop] = 0.0
    cap[0] = min(start, v) ** 2
    a2 = 2.0 * ALONG * a
    fwd = a2 * s + np.minimum.accumulate(cap - a2 * s)
    back = s[-1] - s
    bwd = a2 * back + np.minimum.accumulate((cap - a2 * back)[::-1])[::-1]
    vel = np.sqrt(np.maximum(np.minimum(cap, np.minimum(fwd, bwd)), 0.0))
    mean = vel[:-1] + vel[1:]
    dt = np.where(mean > 0, 2.0 * ds / np.where(mean > 0, mean, 1.0), 2.0 * np.sqrt(ds / (ALONG * a)))
    return s, vel, np.concatenate([[0.0], np.cumsum(dt)])


def _at(s: np.ndarray, vel: np.ndarray, time: np.ndarray, t: np.ndarray) -> np.ndarray:
    """Arc length (n,) reached at profile times ``t`` (n,): within each interval of the dense
    curve the speed changes at the constant rate that takes ``vel[i]`` to ``vel[i + 1]``."""
    i = np.clip(np.searchsorted(time, t, side="right") - 1, 0, len(s) - 2)
    ds = s[i + 1] - s[i]
    rate = np.divide(vel[i + 1] ** 2 - vel[i] ** 2, 2.0 * ds, out=np.zeros_like(ds), where=ds > 0)
    tau = t - time[i]
    return np.clip(s[i] + vel[i] * tau + 0.5 * rate * tau * tau, s[i], s[i + 1])


def _sample(xy: np.ndarray, profile: tuple[np.ndarray, np.ndarray, np.ndarray], stop: np.ndarray,
            dt: float) -> tuple[np.ndarray, np.ndarray]:
    """Samples (n, 2) evenly ``dt`` apart, every stop one of them (module step 4), and each
    sample's fractional index into the dense curve (n,)."""
    s, vel, time = profile
    idx = np.nonzero(stop)[0]
    out, stops, taken = [np.zeros(1)], [0], [0]
    for p, q in zip(idx[:-1], idx[1:]):
        span = time[q] - time[p]
        m = int(math.ceil(span / dt - 1e-9)) if span > 0 else 0
        if m:
            out.append(_at(s, vel, time, time[p] + span * np.arange(1, m + 1) / m))
            taken.append(taken[-1] + m)
            stops.append(q)
    at = np.concatenate(out)
    where = np.interp(at, s, np.arange(len(s), dtype=float))
    samples = np.stack([np.interp(at, s, xy[:, 0]), np.interp(at, s, xy[:, 1])], axis=1)
    samples[taken] = xy[stops]  # the stops themselves, bit for bit
    where[taken] = stops
    return samples, where


def _culprits(own: np.ndarray, where: np.ndarray, bad: np.ndarray) -> np.ndarray:
    """The vertices whose fillets the failing segments ``bad`` (indices of samples) cross."""
    hit = set()
    for k in bad:
        lo, hi = int(math.floor(where[k])), int(math.ceil(where[k + 1]))
        hit.update(int(j) for j in own[lo:hi + 1] if j >= 0)
    return np.fromiter(hit, dtype=np.int64, count=len(hit))


def _walk_leg(poly: np.ndarray, gait: Gait, clear: Clear, room: Room) -> np.ndarray | None:
    """Samples (n, 2) of one leg from ``gait.start_speed`` to rest, every segment between
    them clear; None when even the route's own segments fail the exact test.

    Raises
    ------
    GuideError
        When the leg alone takes more than ``gait.max_steps`` samples.
    """
    v, a, dt = gait.speed, gait.accel, gait.dt
    length, u, turn = _turns(poly)
    e = _initial_tangents(length, turn, v * v / (LATERAL * a))
    ds = v * dt / DENSITY
    cut = np.nonzero(e > 0)[0]
    if len(cut):
        # the arc's middle lies e tan(theta / 4) inside the corner: start within the vertex's room
        e[cut] = np.minimum(e[cut], np.maximum(room(poly[cut]), 0.0) / np.tan(turn[cut] / 4.0))
        tiny = np.minimum(0.25 * ds, e[cut])[:, None]  # no room for the smallest cut: a stop at once
        e[cut[~clear(poly[cut] - u[cut - 1] * tiny, poly[cut] + u[cut] * tiny)]] = 0.0
    for attempt in range(ROUNDS + 2):
        xy, kappa, own, stop = _curve(poly, (u, turn), e, ds)
        profile = _profile(xy, kappa, stop, v, a, gait.start_speed)
        s, _, time = profile
        if time[-1] > gait.max_steps * dt:  # before sampling: a tiny guide_accel would take forever
            raise _too_many(int(min(time[-1] / dt, 1e15)), float(s[-1]), gait)
        samples, where = _sample(xy, profile, stop, dt)
        bad = np.nonzero(~clear(samples[:-1], samples[1:]))[0]
        if len(bad) == 0:
            return samples
        hit = _culprits(own, where, bad)
        if len(hit) and attempt < ROUNDS - 1:
            e[hit] *= SHRINK
            e[e < 1e-3 * ds] = 0.0
        elif len(hit) and attempt == ROUNDS - 1:
            e[hit] = 0.0  # the failing corners become stops
        else:
            e[:] = 0.0  # every turning vertex a stop: the route's own segments
    return None


def walk(poly: np.ndarray, vidx: np.ndarray, gait: Gait, tests: tuple[Clear, Room],
         fallback: Callable[[np.ndarray], np.ndarray]) -> tuple[np.ndarray, np.ndarray]:
    """The guide's samples along ``poly`` at rest at every waypoint (module docstring).

    Parameters
    ----------
    poly : ndarray, shape (m, 2)
        The route; its segments are clear.
    vidx : ndarray of int, shape (k,)
        The vertex of each waypoint (non-decreasing, first 0, last m - 1).
    gait : Gait
    tests : (clear, room)
        ``clear(a, b)`` (n,) bool: the exact clearance test of segments; ``room(p)`` (n,):
        the points' clearance beyond the guide's.
    fallback : callable
        Constant-speed samples (n, 2) of a leg's polyline, for a leg whose own segments
        fail ``clear`` (both ends included).

    Returns
    -------
    xy : ndarray, shape (N, 2)
        Samples ``gait.dt`` apart; consecutive ones at most ``gait.speed * gait.dt`` apart.
    widx : ndarray of int, shape (k,)
        The sample of each waypoint (``xy[widx[i]] == poly[vidx[i]]``).

    Raises
    ------
    GuideError
        ``params.max_steps`` when more than ``gait.max_steps`` samples are needed.

    Examples
    --------
    >>> import numpy as np
    >>> poly = np.array([[0.0, 0.0], [4.0, 0.0], [4.0, 4.0]])
    >>> everywhere = lambda a, b: np.ones(len(a), bool)
    >>> far = lambda p: np.full(len(p), 10.0)
    >>> xy, widx = walk(poly, np.array([0, 2]), Gait(1.0, 0.5, 0.2, 1000), (everywhere, far), None)
    >>> bool(np.all(xy[widx] == poly[[0, 2]]))
    True
    >>> bool(np.hypot(*np.diff(xy, axis=0).T).max() <= 0.2)
    True
    """
    parts, widx, count = [poly[:1]], [0], 1
    for w0, w1 in zip(vidx[:-1], vidx[1:]):
        leg = poly[w0:w1 + 1]
        leg = leg[np.concatenate([[True], np.any(leg[1:] != leg[:-1], axis=1)])]  # no zero-length segment
        got = _walk_leg(leg, gait, *tests) if len(leg) > 1 else leg
        if got is None:
            got = fallback(leg)
        gait = replace(gait, start_speed=0.0)  # at rest at every waypoint
        parts.append(got[1:])
        count += len(got) - 1
        widx.append(count - 1)
        if count > gait.max_steps:
            raise _too_many(count, float(np.hypot(*np.diff(poly, axis=0).T).sum()), gait)
    return np.concatenate(parts), np.asarray(widx, dtype=np.int64)
