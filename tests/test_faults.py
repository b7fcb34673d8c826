"""Faults for real: ``kill -9`` the server while plans are being written, restart it on the
same data directory, and check that every plan acknowledged with 201 is there and
intact, and that no row is half-written (SQLite WAL, one transaction per write)."""

from __future__ import annotations

import random
import sqlite3
import threading
import time

import httpx
import orjson

from _servers import Server

ROUNDS = 3
SCENES = ["paper-fig4", "factory", "museum", "paper-fig3"]


def _writer(base: str, acked: dict, lock: threading.Lock, stop: threading.Event, seed: int) -> None:
    rng = random.Random(seed)
    with httpx.Client(base_url=base, timeout=30) as c:
        while not stop.is_set():
            body = {"scene_id": rng.choice(SCENES), "weights": {"movement": rng.randint(0, 50)}}
            try:
                r = c.post("/api/plans", json=body)
            except httpx.TransportError:
                return  # the server died under us: this request was never acknowledged
            if r.status_code == 201:
                with lock:
                    acked[r.json()["id"]] = r.content
            elif r.status_code != 503:
                raise AssertionError(f"{r.status_code}: {r.text[:300]}")


def test_kill_9_mid_write_loses_no_acknowledged_plan(tmp_path):
    data = tmp_path / "data"
    acked: dict[str, bytes] = {}
    lock = threading.Lock()
    rng = random.Random(6)
    kills = 0
    for rnd in range(ROUNDS):
        server = Server(data, env={"CAMTRACK_MAX_CONCURRENT_PLANS": "2"}).start()
        try:
            # everything acknowledged in earlier rounds survived the previous kill
            with httpx.Client(base_url=server.base, timeout=30) as c:
                for pid, body in acked.items():
                    r = c.get(f"/api/plans/{pid}")
                    assert r.status_code == 200, f"round {rnd}: acknowledged plan {pid} lost"
                    assert orjson.loads(r.content) == orjson.loads(body), f"plan {pid} changed"
            stop = threading.Event()
            threads = [threading.Thread(target=_writer, args=(server.base, acked, lock, stop, rnd * 10 + k))
                       for k in range(4)]
            before = len(acked)
            for t in threads:
                t.start()
            # kill once writes are flowing, at a random moment
            end = time.monotonic() + 20
            while len(acked) < before + 3 and time.monotonic() < end:
                time.sleep(0.02)
            time.sleep(rng.uniform(0.0, 0.6))
            server.kill9()
            kills += 1
            stop.set()
            for t in threads:
                t.join(30)
            assert len(acked) > before, "no plan was acknowledged before the kill"
        finally:
            server.kill()
    # the database file itself: intact, every row complete
    db = sqlite3.connect(data / "camtrack.db")
    try:
        assert db.execute("PRAGMA integrity_check").fetchone()[0] == "ok"
        rows = db.execute("SELECT id, doc, n_samples FROM plans").fetchall()
    finally:
        db.close()
    ids = {r[0] for r in rows}
    assert set(acked) <= ids
    for pid, doc, n in rows:
        plan = orjson.loads(doc)  # a half-written document would not parse
        assert plan["schema"] == "camtrack.plan/1" and len(plan["samples"]) == n
    with Server(data) as server, httpx.Client(base_url=server.base, timeout=30) as c:
        for pid, body in acked.items():
            r = c.get(f"/api/plans/{pid}")
            assert r.status_code == 200 and orjson.loads(r.content) == orjson.loads(body)
        assert c.get("/api/plans", params={"limit": 1}).json()["total"] == len(rows)
    print(f"\nfaults: {kills} kill -9 rounds, {len(acked)} acknowledged plans all intact, "
          f"{len(rows) - len(acked)} more were committed but unacknowledged")
