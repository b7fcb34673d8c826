"""BFP: the queue's order, the neighbour set, the cost normalisations, start and failure."""

from __future__ import annotations

import heapq
import math

import numpy as np
from helpers import box, scene, straight_trajectory

from camtrack import Params, Weights
from camtrack.bundled import bundled_scene
from camtrack.kernels.bfp import queue_key
from camtrack.planner import plan_tour
from camtrack.tracking import NEIGHBOUR_OFFSETS, CostModel, Reason, TrackingProblem, TrackingSpace, best_first_search


class _Open:
    """OPEN as the compiled search keeps it: a heap on queue_key plus a tie-breaking counter."""

    def __init__(self, two_level: bool) -> None:
        self.two_level, self.heap, self.count = two_level, [], 0

    def push(self, k: int, f: float, node: int) -> None:
        self.count += 1
        heapq.heappush(self.heap, (*queue_key(self.two_level, k, f), self.count, node, k, f))

    def pop(self) -> tuple[int, float, int]:
        *_, node, k, f = heapq.heappop(self.heap)
        return k, f, node


def test_two_level_queue_takes_cheapest_of_deepest_bucket():
    q = _Open(two_level=True)
    q.push(0, 0.5, 1)
    q.push(2, 9.0, 2)
    q.push(2, 3.0, 3)
    q.push(1, 0.1, 4)
    assert q.pop() == (2, 3.0, 3)  # deepest bucket first, cheapest within it
    assert q.pop() == (2, 9.0, 2)
    assert q.pop() == (1, 0.1, 4)  # then back up to the next deepest
    q.push(4, 7.0, 5)
    assert q.pop() == (4, 7.0, 5)
    assert q.pop() == (0, 0.5, 1)
    assert not q.heap


def test_queues_break_ties_in_insertion_order():
    for two_level in (True, False):
        q = _Open(two_level)
        for node in (10, 11, 12):
            q.push(1, 1.0, node)
        assert [q.pop()[2] for _ in range(3)] == [10, 11, 12]


def test_single_queue_orders_on_full_cost_across_slices():
    q = _Open(two_level=False)
    q.push(3, 5.0, 1)
    q.push(1, 2.0, 2)
    assert q.pop() == (1, 2.0, 2)


def test_neighbour_set_is_the_nine_moves():
    moves = {tuple(m) for m in NEIGHBOUR_OFFSETS.tolist()}
    assert moves == {(a, b) for a in (-1, 0, 1) for b in (-1, 0, 1)}


def test_grid_steps_follow_section_4():
    p = Params()
    sp = TrackingSpace(straight_trajectory(10), p)
    # dp = l_max * dphi; l split into ceil((l_max - l_min) / dp) intervals of at most dp
    assert math.isclose(p.step, 60 * math.radians(3))
    assert np.all(np.diff(sp.l) <= p.step + 1e-12)
    assert sp.l[0] == p.l_min and math.isclose(sp.l[-1], p.l_max)
    assert sp.n_l == math.ceil((p.l_max - p.l_min) / p.step) + 1
    # phi over +-110 deg in 3 deg steps, centred behind the target
    assert np.allclose(np.diff(sp.phi), math.radians(3))
    assert math.isclose(sp.phi[len(sp.phi) // 2], 0.0, abs_tol=1e-12)
    assert abs(sp.phi).max() <= math.radians(110) + 1e-12
    # dt follows from the velocity bound when not given
    assert math.isclose(Params(dt=None).time_step, p.step / p.v_max)


def test_cost_normalisations():
    p = Params()
    c = CostModel(Weights(1, 1, 1, 1), p, 11)
    assert c.f1(0) == 1.0 and c.f1(10) == 0.0 and math.isclose(c.f1(5), 0.5)
    assert math.isclose(c.f2(math.radians(110)), 1.0)
    assert math.isclose(c.f2(-math.radians(55)), 0.5)
    # f3 normalised by max(l0 - l_min, l_max - l0) = 40
    assert math.isclose(c.f3(60.0), 1.0) and math.isclose(c.f3(12.0), 8 / 40)
    assert math.isclose(c.f4(p.v_max * p.time_step), 1.0)
    # node cost is the weighted sum; the plan cost omits time and sample 0
    w = Weights(1000, 2, 3, 4)
    cm = CostModel(w, p, 11)
    f = cm.node_cost(5, math.radians(55), 30.0, 0.63)
    assert math.isclose(f, 1000 * 0.5 + 2 * 0.5 + 3 * 0.25 + 4 * 0.63 / 3.15)
    phi = np.array([0.0, math.radians(110), 0.0])
    l = np.array([20.0, 20.0, 60.0])
    cam = np.array([[0.0, 0.0], [3.15, 0.0], [3.15, 0.0]])
    assert math.isclose(cm.path_cost(phi, l, cam), 2 * 1 + 4 * 1 + 3 * 1)


def _setup(sc, traj, weights=Weights(), **kw):
    p = Params(**kw)
    problem = TrackingProblem.build(sc, traj, p, weights)
    return problem.space, problem, problem.validity, p


def test_bfp_open_field_stays_at_preferred_configuration():
    sc = scene([])
    traj = straight_trajectory(60, start=(70.0, 64.0))
    sp, problem, chk, p = _setup(sc, traj, Weights(1000, 10, 100, 0))
    res = best_first_search(problem)
    assert res.status == "ok" and len(res.phi) == sp.n_t
    # cheapest start: phi closest to 0 and l closest to l0; nothing forces it to move
    assert abs(res.phi[0]) < 1e-12 and abs(res.l[0] - 20.0) <= (sp.l[1] - sp.l[0]) / 2 + 1e-9
    assert np.all(res.phi == res.phi[0]) and np.all(res.l == res.l[0])
    assert res.expanded == sp.n_t - 1  # dives straight down, one expansion per slice


def test_bfp_path_moves_one_grid_step_per_slice_and_respects_speed():
    sc = scene([box("w", 40, 40, 44, 60), box("v", 60, 70, 64, 90, "view")])
    traj = straight_trajectory(120, start=(50.0, 64.0))
    sp, problem, chk, p = _setup(sc, traj)
    res = best_first_search(problem)
    assert res.status == "ok"
    di = np.abs(np.diff(np.round((res.phi - sp.phi[0]) / p.dphi)))
    dj = np.abs(np.diff(np.round((res.l - sp.l[0]) / (sp.l[1] - sp.l[0]))))
    assert di.max() <= 1 and dj.max() <= 1
    cam = sp.camera_xy(np.arange(sp.n_t), res.phi, res.l)
    assert np.hypot(*np.diff(cam, axis=0).T).max() <= p.v_max * p.time_step
    codes = chk.compute(np.arange(sp.n_t), res.phi, res.l)
    assert np.all(codes == Reason.LEGAL)


def test_speed_is_checked_in_the_world_frame():
    # A guide moving faster than v_max: even an unchanged relative configuration moves
    # the camera by the guide's own step, which the explicit check must reject.
    sc = scene([], bounds=(0, 0, 1000, 200))
    traj = straight_trajectory(80, start=(80.0, 100.0), speed=8.0)
    sp, problem, chk, p = _setup(sc, traj)
    res = best_first_search(problem)
    assert res.status == "infeasible"
    r = res.failure.reasons
    assert r["speed"] > 0 and r["collision"] == 0 and r["occlusion"] == 0
    cam = sp.camera_xy(np.arange(len(res.phi)), res.phi, res.l)
    assert np.hypot(*np.diff(cam, axis=0).T).max() <= p.v_max * p.time_step


def test_given_start_is_used_exactly_even_off_grid():
    sc = scene([])
    traj = straight_trajectory(30, start=(60.0, 64.0))
    sp, problem, chk, p = _setup(sc, traj)
    start = (math.radians(1.234), 21.7)
    res = best_first_search(problem, start=start)
    assert res.status == "ok" and res.phi[0] == start[0] and res.l[0] == start[1]


def test_illegal_start_fails_at_step_zero_with_reason():
    sc = scene([box("w", 0, 50, 30, 80)])
    traj = straight_trajectory(10, start=(50.0, 64.0))
    sp, problem, chk, p = _setup(sc, traj)
    res = best_first_search(problem, start=(0.0, 30.0))
    assert res.status == "infeasible" and res.failure.time_index == 0
    assert res.failure.reasons["collision"] == 1 and len(res.phi) == 0


def test_trapped_camera_reports_where_and_why():
    # The guide walks into a curtained booth smaller than l_min: no camera spot sees it.
    booth = {"id": "booth", "polygon": [[70, 54], [90, 54], [90, 74], [70, 74]],
             "holes": [[[76, 60], [84, 60], [84, 68], [76, 68]]], "blocks": "view"}
    sc = scene([booth])
    traj = straight_trajectory(120, start=(30.0, 64.0))
    sp, problem, chk, p = _setup(sc, traj)
    res = best_first_search(problem)
    assert res.status == "infeasible"
    f = res.failure
    assert 0 < f.time_index < sp.n_t and len(res.phi) == f.time_index
    assert f.reasons["occlusion"] > 0 and max(f.reasons, key=f.reasons.get) == "occlusion"
    assert f"time step {f.time_index}" in f.message and "hide" in f.message
    # the guide is at the booth's curtain when the search runs out
    gx = traj.xy[f.time_index, 0]
    assert 70 - p.l_max <= gx <= 76
    # the prefix is legal throughout
    codes = chk.compute(np.arange(len(res.phi)), res.phi, res.l)
    assert np.all(codes == Reason.LEGAL)


def test_time_weight_orders_only_the_single_queue():
    sc = bundled_scene("paper-fig3")
    out = {}
    for wt in (1.0, 1e5):
        for queue in ("two_level", "single"):
            plan = plan_tour(sc, weights=Weights(wt, 100, 100, 0), params=Params(queue=queue, smoothing=False),
                             planner="bfp")
            assert plan.status == "ok"
            out[wt, queue] = plan.stats
    # two-level list: the time weight cannot change the order, so nothing changes
    assert out[1.0, "two_level"].expanded == out[1e5, "two_level"].expanded
    assert out[1.0, "two_level"].cost == out[1e5, "two_level"].cost
    # single heap: a light time weight lets the viewing terms win: more search, lower cost
    assert out[1.0, "single"].expanded > 5 * out[1.0, "two_level"].expanded
    assert out[1.0, "single"].cost < out[1.0, "two_level"].cost
    # and a dominant time weight makes it dive like the two-level list
    assert out[1e5, "single"].cost == out[1e5, "two_level"].cost


def test_deadline_stops_the_search_with_timeout():
    sc = scene([])
    traj = straight_trajectory(2000, start=(10.0, 64.0), speed=0.05)
    sp, problem, chk, p = _setup(sc, traj)
    res = best_first_search(problem, deadline=0.0)
    assert res.status == "timeout" and res.failure is not None and len(res.phi) < sp.n_t


def test_cancel_stops_a_running_plan_quickly():
    import threading
    import time

    from camtrack import Termination

    sc = bundled_scene("paper-fig4")
    cancel = threading.Event()
    stop = Termination(deadline=time.monotonic() + 60, cancel=cancel)
    threading.Timer(0.05, cancel.set).start()
    t0 = time.monotonic()
    plan = plan_tour(sc, planner="optimal", params=Params(dphi_deg=0.5), deadline=stop)
    took = time.monotonic() - t0
    assert plan.status == "cancelled" and "cancelled" in plan.failure.message
    assert took < 5.0  # the search polls between chunks of a few milliseconds
    assert Termination(deadline=0.0).reason() == "timeout" and Termination.of(None).reason() is None
