"""The motion between samples under linear interpolation, and its exact checks.

Between samples ``k`` and ``k+1`` (times ``t_k``, ``t_(k+1)``), with ``tau`` in [0, 1] the
fraction of the interval, the plan moves as the viewer animates it (``Plan.interpolation
== "linear"``):

- guide ``G(tau) = G_k + tau (G_(k+1) - G_k)`` and camera ``C(tau) = C_k + tau (C_(k+1) - C_k)``
  (world x, y), so the camera-guide vector ``D(tau) = C(tau) - G(tau) = D_k + tau V`` is
  linear too (``V = D_(k+1) - D_k``);
- the guide's heading ``theta`` and the camera's ``heading`` turn along the shorter arc,
  linearly in time: ``theta(tau) = theta_k + tau * wrap(theta_(k+1) - theta_k)``.

Everything the checks need follows in closed form from ``D(tau)``:

- the view distance ``l(tau) = |D(tau)|``, whose square ``q(tau) = |V|^2 tau^2 + 2 (D_k . V) tau
  + |D_k|^2`` is a convex quadratic: its maximum is at an end, its minimum at
  ``tau* = -(D_k . V) / |V|^2`` (clipped to [0, 1]);
- the angle of ``D(tau)`` relative to ``D_k``, ``sigma(tau) = atan2(tau c, |D_k|^2 + tau D_k . V)``
  with ``c = D_k x V`` (a point moving on a line sweeps less than pi as seen from a point
  off the line, so this is the continuous angle); its derivative is ``c / q(tau)``;
- the tracking direction ``phi(tau) = phi_k + sigma(tau) - tau dtheta`` and the view angle
  ``view_angle(tau) = view_angle_k + tau dheading - sigma(tau)``. Each is ``f0 + a tau + b
  sigma(tau)``, whose derivative ``a + b c / q(tau)`` vanishes where ``q(tau) = -b c / a``: a
  quadratic equation with at most two roots. Its extremes over the interval are among
  ``{0, 1}`` and those roots, evaluated exactly.

The swept discs are capsules: the disc of radius ``r`` moving along a segment is clear of
a polygon iff the segment's distance to it is at least ``r`` (with ``r = 0``: the segment
does not meet it), and inside the bounds iff both end discs are (the bounds are convex).
The speed is constant within an interval: the chord over the interval's duration.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields

import numpy as np
import shapely

from camtrack.geometry import wrap_angle
from camtrack.params import Params
from camtrack.scene import Scene
from camtrack.validate.pieces import pieces, surely_clear
from camtrack.validate.report import Violation
from camtrack.validate.samples import TOL

__all__ = ["Motion", "bearing_chord_error", "capsule_violations", "range_interval_violations",
           "speed_interval_violations", "view_angle_interval_violations"]


@dataclass(frozen=True)
class Motion:
    """The linear motion of every interval ``[t_k, t_(k+1)]``, ``k = 0 .. N-2``, as arrays.

    Attributes
    ----------
    t0, dur : ndarray, shape (M,)
        Start and duration (s) of each interval (``M = N - 1``).
    g0, g1, c0, c1 : ndarray, shape (M, 2)
        Guide and camera positions at the interval's ends.
    d0, v : ndarray, shape (M, 2)
        ``D_k = C_k - G_k`` and ``V = D_(k+1) - D_k``.
    dtheta, dheading : ndarray, shape (M,)
        The guide's and the camera's turns over the interval, along the shorter arc.
    phi0, va0 : ndarray, shape (M,)
        Tracking direction (on the branch of the sample's ``phi``) and view angle at the
        start, from the positions and the heading.
    """

    t0: np.ndarray
    dur: np.ndarray
    g0: np.ndarray
    g1: np.ndarray
    c0: np.ndarray
    c1: np.ndarray
    d0: np.ndarray
    v: np.ndarray
    dtheta: np.ndarray
    dheading: np.ndarray
    phi0: np.ndarray
    va0: np.ndarray

    @classmethod
    def from_arrays(cls, t: np.ndarray, target: np.ndarray, camera: np.ndarray) -> Motion:
        """The intervals of samples ``t`` (N,), ``target`` (N, 3) and ``camera`` (N, 6)."""
        g, c = target[:, :2], camera[:, :2]
        d = c - g
        ang = np.arctan2(d[:, 1], d[:, 0])
        phi_geom = wrap_angle(ang[:-1] - target[:-1, 2] - np.pi)
        phi0 = camera[:-1, 3] + wrap_angle(phi_geom - camera[:-1, 3])
        va0 = wrap_angle(camera[:-1, 2] - (ang[:-1] + np.pi))
        return cls(t[:-1].astype(float), np.diff(t).astype(float), g[:-1], g[1:], c[:-1], c[1:], d[:-1],
                   np.diff(d, axis=0), wrap_angle(np.diff(target[:, 2])), wrap_angle(np.diff(camera[:, 2])),
                   np.asarray(phi0, dtype=float), np.asarray(va0, dtype=float))

    @property
    def m(self) -> int:
        return len(self.t0)

    def subset(self, k: np.ndarray) -> Motion:
        """Intervals ``k`` alone, in that order (the checks treat each interval on its own)."""
        return Motion(*(getattr(self, f.name)[k] for f in fields(self)))

    def at(self, k: np.ndarray, tau: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Guide and camera positions (each (n, 2)) of intervals ``k`` at fractions ``tau``."""
        w = np.asarray(tau, dtype=float)[:, None]
        return (self.g0[k] + w * (self.g1[k] - self.g0[k]), self.c0[k] + w * (self.c1[k] - self.c0[k]))

    def time(self, k: np.ndarray | int, tau: np.ndarray | float) -> np.ndarray | float:
        return self.t0[k] + tau * self.dur[k]

    def distance_min(self, k: np.ndarray, a: np.ndarray, b: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Exact minimum of ``|D(tau)|`` over ``[a, b]`` for intervals ``k``, and where."""
        d0, v = self.d0[k], self.v[k]
        qa = np.einsum("ij,ij->i", v, v)
        qb = np.einsum("ij,ij->i", d0, v)
        with np.errstate(divide="ignore", invalid="ignore"):
            star = np.where(qa > 0, -qb / qa, a)
        star = np.clip(star, a, b)
        dm = np.hypot(*(d0 + star[:, None] * v).T)
        return dm, star

    def sweep(self, k: np.ndarray, tau: np.ndarray) -> np.ndarray:
        """``sigma(tau)``: the angle from ``D_k`` to ``D(tau)`` (continuous, |sigma| < pi)."""
        d0, v = self.d0[k], self.v[k]
        c = d0[:, 0] * v[:, 1] - d0[:, 1] * v[:, 0]
        return np.arctan2(tau * c, np.einsum("ij,ij->i", d0, d0) + tau * np.einsum("ij,ij->i", d0, v))


def _extremes(mo: Motion, f0: np.ndarray, a: np.ndarray, b: float) -> tuple[np.ndarray, np.ndarray]:
    """Candidate instants (M, 4) and values of ``f(tau) = f0 + a tau + b sigma(tau)``: the ends
    and the (at most two) roots of ``f'(tau) = a + b c / q(tau)`` inside [0, 1] (NaN if none).
    The extremes of ``f`` over [0, 1] are among them."""
    k = np.arange(mo.m)
    d0, v = mo.d0, mo.v
    c = d0[:, 0] * v[:, 1] - d0[:, 1] * v[:, 0]
    qa, qb, qc = np.einsum("ij,ij->i", v, v), 2 * np.einsum("ij,ij->i", d0, v), np.einsum("ij,ij->i", d0, d0)
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        r = -b * c / a  # f' = 0 where q(tau) = r
        disc = qb * qb - 4 * qa * (qc - r)
        sq = np.sqrt(np.where(disc >= 0, disc, np.nan))
        h = -(qb + np.where(qb >= 0, sq, -sq)) / 2  # the two roots h / qa and (qc - r) / h, without cancellation
        roots = np.stack([h / qa, (qc - r) / h], axis=1)
    roots[~((qa > 0) & (a != 0) & np.isfinite(r))] = np.nan
    roots[(roots < 0) | (roots > 1)] = np.nan
    taus = np.column_stack([np.zeros(mo.m), np.ones(mo.m), roots])
    vals = np.full(taus.shape, np.nan)
    for j in range(4):
        ok = ~np.isnan(taus[:, j])
        vals[ok, j] = f0[ok] + a[ok] * taus[ok, j] + b * mo.sweep(k[ok], taus[ok, j])
    return taus, vals


def bearing_chord_error(d: np.ndarray) -> np.ndarray:
    """How far the direction of ``D(tau)`` strays from linear in time, per interval.

    For camera-guide vectors ``d`` (N, 2) at the samples, interval ``k``'s largest
    ``|sigma(tau) - tau sigma(1)|`` over ``tau`` in [0, 1] (exact, by the extremes of the
    module docstring; radians). A heading that turns linearly in time from ``h_k`` to
    ``h_(k+1)`` keeps the view angle within ``max(|view_angle_k|, |view_angle_(k+1)|)`` plus
    this much. NaN where ``D`` passes through 0 (no direction).

    Returns
    -------
    ndarray, shape (N - 1,)
    """
    d = np.asarray(d, dtype=float).reshape(-1, 2)
    m = max(len(d) - 1, 0)
    z, z2 = np.zeros(m), np.zeros((m, 2))
    mo = Motion(z, np.ones(m), z2, z2, d[:-1], d[1:], d[:-1], np.diff(d, axis=0), z, z, z, z)
    sigma1 = mo.sweep(np.arange(m), np.ones(m))
    _, vals = _extremes(mo, z, -sigma1, 1.0)
    with np.errstate(invalid="ignore"):
        err = np.nanmax(np.abs(vals), axis=1) if m else np.zeros(0)
    dmin, _ = mo.distance_min(np.arange(m), z, np.ones(m))
    return np.where(dmin > TOL, err, np.nan)


def _report(out: list[Violation], mo: Motion, check: str, k: np.ndarray, tau: np.ndarray, messages) -> None:
    for kk, tt, msg in zip(k.tolist(), tau.tolist(), messages):
        out.append(Violation(check, msg, None, float(mo.time(kk, tt)), int(kk), float(tt)))


def range_interval_violations(mo: Motion, p: Params, out: list[Violation]) -> None:
    """View distance, tracking direction and view angle at every instant of every interval
    (exact extremes, see the module docstring), within ``1e-9``."""
    if mo.m == 0:
        return
    k = np.arange(mo.m)
    dmin, tmin = mo.distance_min(k, np.zeros(mo.m), np.ones(mo.m))
    dend = np.column_stack([np.hypot(*mo.d0.T), np.hypot(*(mo.d0 + mo.v).T)])
    dmax, tmax = dend.max(axis=1), dend.argmax(axis=1).astype(float)
    bad = np.nonzero((dmin < p.l_min - TOL) | (dmin <= TOL))[0]
    _report(out, mo, "distance", bad, tmin[bad],
            [f"view distance falls to {dmin[i]:.9g} < l_min = {p.l_min} (by {p.l_min - dmin[i]:.3g})" if dmin[i] > TOL
             else "the camera passes through the guide's centre: the view direction is undefined" for i in bad])
    bad = np.nonzero(dmax > p.l_max + TOL)[0]
    _report(out, mo, "distance", bad, tmax[bad], [f"view distance {dmax[i]:.9g} > l_max = {p.l_max}" for i in bad])
    ok = dmin > TOL  # elsewhere sigma is not continuous: reported above
    taus, phi = _extremes(mo, mo.phi0, -mo.dtheta, 1.0)
    dev = np.abs(phi - p.phi0)
    j = np.nanargmax(dev, axis=1)
    worst = dev[k, j]
    bad = np.nonzero(ok & (worst > p.phi_half_range + TOL))[0]
    _report(out, mo, "direction", bad, taus[bad, j[bad]],
            [f"tracking direction reaches {math.degrees(phi[i, j[i]]):.4f} deg, more than {p.phi_range_deg / 2} deg "
             f"from phi0 (by {math.degrees(worst[i] - p.phi_half_range):.3g} deg)" for i in bad])
    view_angle_interval_violations(mo, p, out, ok)


def view_angle_interval_violations(mo: Motion, p: Params, out: list[Violation], ok: np.ndarray | None = None) -> None:
    """The view angle at every instant of every interval (exact extremes), within ``1e-9``
    of the cone, where the camera keeps away from the guide (``ok``, default: farther than
    ``TOL`` at every instant; elsewhere the view direction is not continuous, and
    :func:`range_interval_violations` reports the distance)."""
    if mo.m == 0:
        return
    k = np.arange(mo.m)
    if ok is None:
        ok = mo.distance_min(k, np.zeros(mo.m), np.ones(mo.m))[0] > TOL
    taus, va = _extremes(mo, mo.va0, mo.dheading, -1.0)
    j = np.nanargmax(np.abs(va), axis=1)
    worst = np.abs(va[k, j])
    bad = np.nonzero(ok & (worst > p.fov_half_angle + TOL))[0]
    _report(out, mo, "view_angle", bad, taus[bad, j[bad]],
            [f"|view_angle| reaches {math.degrees(worst[i]):.4f} deg > {p.fov_half_angle_deg} deg (by "
             f"{math.degrees(worst[i] - p.fov_half_angle):.3g} deg): the guide leaves the view" for i in bad])


def speed_interval_violations(mo: Motion, p: Params, out: list[Violation]) -> None:
    """The camera's speed, constant within an interval (the chord over the duration), is
    at most ``v_max`` (relative 1e-9 plus 1e-9 on the chord)."""
    chord = np.hypot(*(mo.c1 - mo.c0).T)
    lim = p.v_max * np.maximum(mo.dur, 0.0)
    for k in np.nonzero(chord > lim * (1 + 1e-9) + TOL)[0]:
        out.append(Violation("speed", f"camera moves {chord[k]:.6g} in {mo.dur[k]:.6g} s over the whole interval, "
                                      f"faster than v_max = {p.v_max}", None, None, int(k)))


def capsule_violations(scene: Scene, mo: Motion, which: str, radius: float, out: list[Violation], *,
                       quick: bool = False) -> None:
    """The ``which`` ("guide" or "camera") disc swept along each interval: inside the bounds
    (both end discs inside) and at distance >= ``radius`` from every motion-blocking obstacle
    (with ``radius`` 0, not meeting it); the instant named is the segment's point nearest the
    obstacle, or the middle of the longest piece of the segment inside it. ``quick`` (the
    planners' proofs): segments the compiled test proves farther than ``radius`` from the
    whole motion-blocking region (:func:`camtrack.validate.pieces.surely_clear`, with a
    margin) skip the exact query; the validator keeps to shapely alone."""
    p0, p1 = (mo.g0, mo.g1) if which == "guide" else (mo.c0, mo.c1)
    xmin, ymin, xmax, ymax = scene.bounds
    for end, xy in ((0.0, p0), (1.0, p1)):
        out_b = ((xy[:, 0] - radius < xmin - TOL) | (xy[:, 0] + radius > xmax + TOL)
                 | (xy[:, 1] - radius < ymin - TOL) | (xy[:, 1] + radius > ymax + TOL))
        bad = np.nonzero(out_b)[0]
        _report(out, mo, "bounds", bad, np.full(len(bad), end),
                [f"{which} disc (radius {radius}) leaves the bounds {list(scene.bounds)}"] * len(bad))
    index = pieces(scene, "motion")
    obstacles, geoms = index.obstacles, index.geoms
    if not obstacles or mo.m == 0:
        return
    length = np.hypot(*(p1 - p0).T)
    segs = shapely.linestrings(np.stack([p0, p1], axis=1))
    still = length == 0  # a zero-length segment is its end point (a LineString would be invalid)
    segs[still] = shapely.points(p0[still])
    ask = np.nonzero(~surely_clear(scene, "motion", np.stack([p0, p1], axis=1), radius))[0] if quick \
        else np.arange(mo.m)
    si, oi = index.query(segs[ask], "dwithin", radius) if radius > 0 else index.query(segs[ask], "intersects")
    si = ask[si]
    if len(si) == 0:
        return
    d = shapely.distance(segs[si], geoms[oi])
    bad = (d < radius) | shapely.intersects(segs[si], geoms[oi]) if radius > 0 else np.ones(len(si), dtype=bool)
    si, oi, d = si[bad], oi[bad], d[bad]
    if len(si) == 0:
        return
    near = shapely.get_coordinates(shapely.get_point(shapely.shortest_line(segs[si], geoms[oi]), 0))
    for i in np.nonzero(d == 0)[0]:  # crossing it: name the middle of the longest piece inside
        parts = shapely.get_parts(shapely.intersection(segs[si[i]], geoms[oi[i]]))
        longest = parts[int(np.argmax(shapely.length(parts)))] if len(parts) else None
        if longest is not None and shapely.length(longest) > 0:
            near[i] = shapely.get_coordinates(shapely.line_interpolate_point(longest, 0.5, normalized=True))[0]
    with np.errstate(divide="ignore", invalid="ignore"):
        tau = np.where(length[si] > 0, np.hypot(*(near - p0[si]).T) / length[si], 0.0)
    tau = np.clip(tau, 0.0, 1.0)
    for k, o, dist, tt in zip(si.tolist(), oi.tolist(), d.tolist(), tau.tolist()):
        out.append(Violation("collision", f"{which} disc sweeps into obstacle {obstacles[o].id!r} (distance "
                                          f"{dist:.6g} < radius {radius})", None, float(mo.time(k, tt)), int(k),
                             float(tt), obstacles[o].id))
