"""Soundness of the continuous-time validator, on random scenes and random plans: dense
sampling of each interval (exact shapely checks at 201 instants) against
``interval_violations``. Whenever the validator passes an interval, dense sampling finds
nothing wrong in it; whenever dense sampling finds a violation, the validator reports one
for that interval; and every violating instant the validator names is one."""

from __future__ import annotations

import numpy as np
import shapely
from hypothesis import HealthCheck, event, given, settings, strategies as st

from camtrack import Params, Scene
from camtrack.geometry import cone_triangles, wrap_angle
from camtrack.validate import interval_violations

DENSE = np.linspace(0.0, 1.0, 201)
TOL = 1e-9


@st.composite
def cases(draw):
    """A 40 x 40 scene with a few boxes and thin pillars (each blocking motion, view or both)
    and a 6-sample plan: the guide on a random walk, the camera at a random walk of (phi, l)
    behind it, looking at it with a random view-angle error, so that limits are crossed
    sometimes at samples, sometimes only between them, often not at all."""
    rng = np.random.default_rng(draw(st.integers(0, 2**32 - 1)))
    obstacles = []
    for i in range(int(rng.integers(2, 11))):
        x, y = rng.uniform(6, 30, 2)
        w, h = (rng.uniform(0.05, 0.6), rng.uniform(0.5, 4)) if rng.random() < 0.5 else rng.uniform(0.5, 5, 2)
        obstacles.append({"id": f"o{i}", "polygon": [[x, y], [x + w, y], [x + w, y + h], [x, y + h]],
                          "blocks": ["both", "motion", "view"][int(rng.integers(3))]})
    scene = Scene.from_dict({"name": "random", "bounds": [0, 0, 40, 40], "obstacles": obstacles})
    n = 6
    params = Params(l_min=float(rng.uniform(0.5, 3)), l0=5.0, l_max=float(rng.uniform(6, 12)), v_max=8.0,
                    guide_radius=float(rng.choice([0.0, 0.3])), camera_radius=float(rng.choice([0.0, 0.4])),
                    must_see_width=float(rng.uniform(0.2, 2)), fov_half_angle_deg=float(rng.uniform(5, 30)),
                    phi_range_deg=float(rng.uniform(60, 300)), dt=0.5)
    g = np.cumsum(np.vstack([rng.uniform(12, 28, 2), rng.normal(0, 0.6, (n - 1, 2))]), axis=0)
    theta = np.cumsum(rng.normal(0, 0.2, n)) + rng.uniform(-np.pi, np.pi)
    phi = np.cumsum(rng.normal(0, 0.15, n))
    l = np.clip(rng.uniform(2, 8) + np.cumsum(rng.normal(0, 0.6, n)), 0.3, 14)
    b = theta + np.pi + phi
    c = g + l[:, None] * np.column_stack([np.cos(b), np.sin(b)])
    bearing = np.arctan2(g[:, 1] - c[:, 1], g[:, 0] - c[:, 0])
    heading = wrap_angle(bearing + rng.normal(0, np.radians(params.fov_half_angle_deg) / 2.5, n))
    camera = np.column_stack([c, heading, phi, l, wrap_angle(heading - bearing)])
    target = np.column_stack([g, wrap_angle(theta)])
    return scene, np.arange(n) * 0.5, target, camera, params


def _dense(scene: Scene, t, target, camera, p: Params, k: int) -> dict[str, np.ndarray]:
    """Per check, which of the DENSE instants of interval k violate it (exact shapely tests)."""
    tau = DENSE[:, None]
    g = target[k, :2] + tau * (target[k + 1, :2] - target[k, :2])
    c = camera[k, :2] + tau * (camera[k + 1, :2] - camera[k, :2])
    theta = target[k, 2] + DENSE * wrap_angle(target[k + 1, 2] - target[k, 2])
    heading = camera[k, 2] + DENSE * wrap_angle(camera[k + 1, 2] - camera[k, 2])
    out = {}
    xmin, ymin, xmax, ymax = scene.bounds
    bad = np.zeros(len(DENSE), dtype=bool)
    collide = np.zeros(len(DENSE), dtype=bool)
    for xy, r in ((g, p.guide_radius), (c, p.camera_radius)):
        bad |= ((xy[:, 0] - r < xmin - TOL) | (xy[:, 0] + r > xmax + TOL) | (xy[:, 1] - r < ymin - TOL)
                | (xy[:, 1] + r > ymax + TOL))
        pts = shapely.points(xy)
        for o in scene.motion_obstacles:
            inside = shapely.intersects(pts, o.geometry)
            collide |= inside | (shapely.distance(pts, o.geometry) < r) if r > 0 else inside
    out["bounds"], out["collision"] = bad, collide
    tri = cone_triangles(c, g, p.must_see_width)
    polys = shapely.polygons(np.concatenate([tri, tri[:, :1]], axis=1))
    occ = np.zeros(len(DENSE), dtype=bool)
    for o in scene.view_obstacles:
        occ |= shapely.intersects(polys, o.geometry)
    out["occlusion"] = occ
    d = c - g
    dist = np.hypot(d[:, 0], d[:, 1])
    out["distance"] = (dist < p.l_min - TOL) | (dist > p.l_max + TOL) | (dist <= TOL)
    bearing = np.arctan2(-d[:, 1], -d[:, 0])
    out["view_angle"] = np.abs(wrap_angle(heading - bearing)) > p.fov_half_angle + TOL
    phi_geom = wrap_angle(np.arctan2(d[:, 1], d[:, 0]) - theta - np.pi)
    phi = camera[k, 3] + np.unwrap(wrap_angle(phi_geom - camera[k, 3]))  # continuous from the sample's branch
    out["direction"] = np.abs(phi - p.phi0) > p.phi_half_range + TOL
    chord = np.hypot(*(camera[k + 1, :2] - camera[k, :2]))
    out["speed"] = np.full(len(DENSE), chord > p.v_max * (t[k + 1] - t[k]) * (1 + 1e-9) + TOL)
    return out


def _at(scene, t, target, camera, p, k, tau) -> dict[str, bool]:
    """The dense checks at one instant (the same code, at tau)."""
    global DENSE
    saved, DENSE = DENSE, np.array([tau])
    try:
        return {name: bool(v[0]) for name, v in _dense(scene, t, target, camera, p, k).items()}
    finally:
        DENSE = saved


@settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(cases())
def test_passed_intervals_are_clear_at_every_dense_instant(case):
    scene, t, target, camera, p = case
    found = interval_violations(scene, t, target, camera, p)
    for k in range(len(t) - 1):
        dense = _dense(scene, t, target, camera, p, k)
        mine = [v for v in found if v.interval == k]
        named = {v.check for v in mine}
        for check, bad in dense.items():
            if bad.any():
                event(f"dense finds {check}")
                assert check in named, (k, check, DENSE[bad][:5], [str(v) for v in mine])
            if bad[1:-1].any() and not bad[0] and not bad[-1]:
                event(f"{check} only between samples")
        for v in mine:  # every concrete instant named is a violation there
            if v.unproved:
                event("unproved")
                continue
            if v.tau is None:
                assert v.check == "speed" and dense["speed"].all()
                continue
            assert _at(scene, t, target, camera, p, k, v.tau)[v.check], str(v)



@st.composite
def cone_cases(draw):
    """One interval of a camera and guide moving (and turning) by random steps, and a small
    view-blocking square placed on the cone of a random instant ``tau*``, or just beside it."""
    rng = np.random.default_rng(draw(st.integers(0, 2**32 - 1)))
    g0 = rng.uniform(15, 25, 2)
    g1 = g0 + rng.normal(0, 0.8, 2)
    l0, l1 = rng.uniform(2, 8, 2)
    b0 = rng.uniform(-np.pi, np.pi)
    b1 = b0 + rng.normal(0, 0.4)
    c0 = g0 + l0 * np.array([np.cos(b0), np.sin(b0)])
    c1 = g1 + l1 * np.array([np.cos(b1), np.sin(b1)])
    width = float(rng.uniform(0.2, 3))
    tau = float(rng.uniform(0, 1))
    gt, ct = g0 + tau * (g1 - g0), c0 + tau * (c1 - c0)
    tri = cone_triangles(ct[None], gt[None], width)[0]
    w = rng.dirichlet([1, 1, 1])
    point = w @ tri
    if rng.random() < 0.5:  # just outside the cone at tau*, beside one of its long sides
        side = tri[1] - tri[0] if rng.random() < 0.5 else tri[2] - tri[0]
        normal = np.array([-side[1], side[0]]) / np.hypot(*side)
        inward = np.sign(normal @ (tri.mean(axis=0) - tri[0]))
        point = tri[0] + rng.uniform(0.2, 0.9) * side - inward * normal * rng.uniform(1e-6, 0.05)
    half = float(10 ** rng.uniform(-4, -0.5))
    x, y = point
    obstacle = {"id": "speck", "polygon": [[x - half, y - half], [x + half, y - half], [x + half, y + half],
                                           [x - half, y + half]], "blocks": "view"}
    scene = Scene.from_dict({"name": "speck", "bounds": [0, 0, 40, 40], "obstacles": [obstacle]})
    bearing = [np.arctan2(*(g0 - c0)[::-1]), np.arctan2(*(g1 - c1)[::-1])]
    target = np.array([[*g0, 0.0], [*g1, 0.0]])
    camera = np.array([[*c0, bearing[0], b0 - np.pi, l0, 0.0], [*c1, bearing[1], b1 - np.pi, l1, 0.0]])
    hit = bool(shapely.intersects(shapely.Polygon(tri), scene.obstacles[0].geometry))
    return scene, target, camera, width, tau, hit


@settings(max_examples=300, deadline=None)
@given(cone_cases())
def test_an_obstacle_on_the_cone_of_any_instant_is_reported(case):
    scene, target, camera, width, tau, hit = case
    p = Params(l_min=0.1, l0=5, l_max=20, must_see_width=width, fov_half_angle_deg=89, phi_range_deg=360, v_max=1e3)
    found = [v for v in interval_violations(scene, np.array([0.0, 0.5]), target, camera, p) if v.check == "occlusion"]
    event("speck on the cone" if hit else "speck beside the cone")
    if hit:  # the cone at tau* meets it: reported, as a hit or as not proved
        assert found, (tau, width)
        event("not proved" if found[0].unproved else "hit found")
    dense = _dense(scene, np.array([0.0, 0.5]), target, camera, p, 0)["occlusion"]
    if dense.any():
        assert found
    for v in found:
        if not v.unproved:
            assert _at(scene, np.array([0.0, 0.5]), target, camera, p, 0, v.tau)["occlusion"]


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(cases())
def test_quick_proofs_report_what_the_validator_reports(case):
    """The planners' proofs switch on compiled quick tests of clear space
    (camtrack/kernels/hulls.py) before the exact queries; they must find exactly the
    violations the validator's shapely-only path finds, interval for interval."""
    from camtrack.validate.cone import cone_interval_violations
    from camtrack.validate.motion import Motion, capsule_violations

    scene, t, target, camera, p = case
    mo = Motion.from_arrays(t, target, camera)
    for quick in (False, True):
        cone, disc = [], []
        cone_interval_violations(scene, mo, p.must_see_width, cone, quick=quick)
        capsule_violations(scene, mo, "camera", p.camera_radius, disc, quick=quick)
        got = [(v.check, v.message, v.interval, v.tau, v.obstacle, v.unproved) for v in cone + disc]
        if not quick:
            want = got
    assert got == want
    event(f"violations: {len(want) > 0}")
