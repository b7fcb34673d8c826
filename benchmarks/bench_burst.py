"""Burst and cancellation benchmark on a real uvicorn (``python -m app``, 2 planning workers).

- **Burst**: ``--clients`` (30) clients post a plan each at the same instant, ``--rounds``
  times: paper-fig4 with the optimal planner, every request with a camera radius of its own
  (``first_plan`` of tests/test_serving_queue.py), so that each does a tour's first plan's
  work (identical requests would share their tables and verdicts: ~40 ms each). Reported: how many were served (201),
  latency p50 / p95 / max, the deepest queue ``/api/health`` showed, and ``/api/health``'s
  own latency while it lasted (polled every 20 ms from a process of its own). Targets: all
  served, health under 100 ms.
- **Cancellation**: ``--cancels`` (5) times, a client posts a long plan (~4 s) on a raw socket
  and closes it mid-search; reported: the server's own measure, from the disconnect seen to
  the worker free (``camtrack_cancel_seconds``, its log's ``freed_ms``); target 50 ms.

Writes ``benchmarks/results/burst.json``. Traffic goes to 127.0.0.1 only.

    python benchmarks/bench_burst.py [--clients 30] [--rounds 3] [--cancels 5]
"""

from __future__ import annotations

import argparse
import concurrent.futures as cf
import json
import math
import os
import platform
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

import httpx

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT / "tests"))
from _servers import Server  # noqa: E402
from test_serving_queue import SLOW, _send_and_hold, first_plan  # noqa: E402

OUT = ROOT / "benchmarks" / "results" / "burst.json"
BURST = {"scene_id": "paper-fig4", "planner": "optimal"}


def pct(xs: list[float], q: float) -> float:
    xs = sorted(xs)
    return xs[min(len(xs) - 1, max(0, math.ceil(q * len(xs)) - 1))] if xs else float("nan")


POLLER = """
import json, sys, time, httpx
base, stop, out = sys.argv[1], sys.argv[2], sys.argv[3]
import os
lat, queued, fails = [], 0, 0
with httpx.Client(base_url=base, timeout=10) as c:
    while not os.path.exists(stop):
        t0 = time.perf_counter()
        try:
            r = c.get("/api/health")
            lat.append(time.perf_counter() - t0)
            queued = max(queued, r.json()["planning_queued"])
        except httpx.HTTPError:
            fails += 1
        time.sleep(0.02)
json.dump({"latencies": lat, "max_queued": queued, "failures": fails}, open(out, "w"))
"""


class ProcessHealthWatch:
    """``/api/health`` polled every 20 ms from a process of its own (the burst's 30 client
    threads would otherwise delay the poller in this process, on this process's GIL)."""

    def __init__(self, base: str, tmp: Path) -> None:
        self.base, self.stop, self.out = base, tmp / "stop", tmp / "health.json"
        self.latencies: list[float] = []
        self.max_queued = 0
        self.failures: list[int] = []

    def __enter__(self) -> ProcessHealthWatch:
        self.stop.unlink(missing_ok=True)
        self.proc = subprocess.Popen([sys.executable, "-c", POLLER, self.base, str(self.stop), str(self.out)])
        time.sleep(0.2)
        return self

    def __exit__(self, *exc: object) -> None:
        self.stop.touch()
        self.proc.wait(30)
        got = json.loads(self.out.read_text())
        self.latencies, self.max_queued = got["latencies"], got["max_queued"]
        self.failures = [1] * got["failures"]


def burst(base: str, clients: int, tmp: Path, first: int = 0) -> dict:
    barrier = threading.Barrier(clients)

    def post(i: int) -> tuple[int, float, float]:
        with httpx.Client(timeout=120) as c:
            barrier.wait(60)
            t0 = time.perf_counter()
            r = c.post(f"{base}/api/plans", json=first_plan(first + i))
            took = time.perf_counter() - t0
            return r.status_code, took, r.json()["stats"]["planning_ms"] if r.status_code == 201 else float("nan")

    with ProcessHealthWatch(base, tmp) as health, cf.ThreadPoolExecutor(clients) as ex:
        results = list(ex.map(post, range(clients)))
    lat = [t * 1e3 for code, t, _ in results if code == 201]
    hl = [x * 1e3 for x in health.latencies]
    return {"clients": clients, "served": sum(code == 201 for code, _, _ in results),
            "codes": sorted({code for code, _, _ in results}),
            "latency_ms": {"p50": pct(lat, .5), "p95": pct(lat, .95), "max": max(lat) if lat else None},
            "planning_ms_p50": pct([p for code, _, p in results if code == 201], .5),
            "max_queue_depth": health.max_queued,
            "health_ms": {"n": len(hl), "p50": pct(hl, .5), "p99": pct(hl, .99), "max": max(hl)},
            "health_failures": len(health.failures)}


def cancels(server: Server, n: int) -> dict:
    freed: list[float] = []
    with httpx.Client(base_url=server.base, timeout=30) as c:
        for _ in range(n):
            s = _send_and_hold(server.port, SLOW)
            end = time.monotonic() + 30
            while c.get("/api/health").json()["planning_busy"] == 0 and time.monotonic() < end:
                time.sleep(0.005)
            time.sleep(0.3)
            s.close()
            end = time.monotonic() + 30
            while c.get("/api/health").json()["planning_busy"] and time.monotonic() < end:
                time.sleep(0.005)
    for line in server.log.read_text().splitlines():
        if '"event": "cancelled"' in line and json.loads(line).get("running"):
            freed.append(json.loads(line)["freed_ms"])
    return {"runs": n, "freed_ms": freed, "p50": pct(freed, .5), "max": max(freed) if freed else None,
            "target_ms": 50}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--clients", type=int, default=30)
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--cancels", type=int, default=5)
    ap.add_argument("--out", type=Path, default=OUT)
    args = ap.parse_args(argv)
    with tempfile.TemporaryDirectory(prefix="camtrack-burst-") as tmp:
        with Server(Path(tmp) / "data", env={"CAMTRACK_LOG_LEVEL": "info"}) as server:
            httpx.post(f"{server.base}/api/plans", json=BURST, timeout=60).raise_for_status()  # the scene prepared
            rounds = [burst(server.base, args.clients, Path(tmp), r * args.clients) for r in range(args.rounds)]
            cancel = cancels(server, args.cancels)
    report = {"benchmark": "burst", "python": platform.python_version(), "cpus": os.cpu_count(),
              "request": {**BURST, "params": "camera_radius 0.5 (1 + i / 1000), i = 1, 2, ...: each its own"},
              "workers": 2, "targets": {"served": "all", "health_max_ms": 100},
              "rounds": rounds, "cancellation": cancel}
    for r in rounds:
        la, h = r["latency_ms"], r["health_ms"]
        print(f"burst of {r['clients']}: {r['served']} served (codes {r['codes']}), latency p50 {la['p50']:.0f} ms "
              f"p95 {la['p95']:.0f} ms max {la['max']:.0f} ms (planning p50 {r['planning_ms_p50']:.0f} ms), queue "
              f"depth up to {r['max_queue_depth']}; /api/health p50 {h['p50']:.1f} p99 {h['p99']:.1f} "
              f"max {h['max']:.1f} ms ({h['n']} polls)")
    print(f"cancellation: disconnect seen -> worker free p50 {cancel['p50']:.1f} ms, max {cancel['max']:.1f} ms "
          f"over {len(cancel['freed_ms'])} runs")
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(report, indent=2) + "\n")
    print(f"wrote {args.out.relative_to(ROOT) if args.out.is_relative_to(ROOT) else args.out}")
    return 0 if all(r["served"] == r["clients"] for r in rounds) else 1


if __name__ == "__main__":
    sys.exit(main())
