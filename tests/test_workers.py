"""The threads a plan spreads its compiled work over (camtrack.tracking.workers): the same
rows as one call, the pool used only while a core would be idle, no deadlock when the
pool is busy."""

from __future__ import annotations

import threading
import time

import numpy as np

import camtrack.tracking.workers as W


def _rows(seen: set):
    def fn(ks, iis):
        seen.add(threading.get_ident())
        time.sleep(0.01)  # long enough for the other part to run meanwhile
        return np.column_stack([ks * 10, iis])
    return fn


def test_parts_come_back_in_order_and_use_an_idle_core(monkeypatch):
    monkeypatch.setattr(W, "TABLE_THREADS", 2)
    monkeypatch.setattr(W, "MIN_COLUMNS", 4)
    ks, iis = np.arange(40), np.arange(40)[::-1].copy()
    seen: set = set()
    with W.planning():  # one plan: the pool's thread is a core left idle
        out = W.columns_in_parallel(_rows(seen), ks, iis)
    np.testing.assert_array_equal(out, np.column_stack([ks * 10, iis]))
    assert len(seen) == 2


def test_plans_that_fill_the_cores_plan_in_their_own_threads(monkeypatch):
    """Two plans at once on two cores (a loaded service): no part goes to the pool, whose
    thread would only contend with the other plan's."""
    monkeypatch.setattr(W, "TABLE_THREADS", 2)
    monkeypatch.setattr(W, "MIN_COLUMNS", 4)
    ks, iis = np.arange(40), np.arange(40)
    seen: set = set()
    with W.planning(), W.planning():
        out = W.columns_in_parallel(_rows(seen), ks, iis)
    np.testing.assert_array_equal(out[:, 0], ks * 10)
    assert seen == {threading.get_ident()}


def test_a_busy_pool_never_makes_a_plan_wait(monkeypatch):
    """While the pool's only thread is held by a long task, a plan's parts run in the
    calling thread at once instead of queueing behind it."""
    monkeypatch.setattr(W, "TABLE_THREADS", 2)
    monkeypatch.setattr(W, "MIN_COLUMNS", 4)
    release = threading.Event()
    held = W._submit_if_idle(release.wait, 5.0)  # noqa: SLF001 - the pool's one thread, held
    assert held is not None
    try:
        seen: set = set()
        t0 = time.perf_counter()
        out = W.columns_in_parallel(_rows(seen), np.arange(40), np.arange(40))
        assert time.perf_counter() - t0 < 2.0  # far from the 5 s the held task could take
        assert seen == {threading.get_ident()} and len(out) == 40
    finally:
        release.set()
    assert held.result() is True
