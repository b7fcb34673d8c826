"""API benchmark: POST /api/plans on the 515-step paper case, end to end with JSON.

Starts a real uvicorn (``python -m app``) on a free port with a temporary data dir, then
fires requests from a few concurrent httpx clients and prints p50 / p95 / p99 latency and
throughput: by ``scene_id`` with one client and with ``--concurrency`` clients, and with the
same scene **inline** (one client; the service finds it again by its content hash, target
p50 <= 30 ms, p95 <= 50 ms). Latency is measured from sending the request to having the
whole answer; the client's parsing of its JSON (135 kB for paper-fig4) is reported beside
it, not in it (earlier versions counted it). Also reported: the library's own planning time (``stats.planning_ms``), so
the API's overhead is the difference; a phase of **new weights** on every request (a user
dragging the page's slider: the tour's tables and move verdicts are shared between its
plans, the search and post-processing are not); and

- **in-service against in-process planning**: the same request planned in this process
  (``PlanRequest.run``, the scene prepared, as the service prepares it) against the
  planning time the service reports; target: the service at most 1.2 times the library;
- **the cold first plan** of a fresh service: from its process start to health, and from
  health to the first plan's answer.

Results go to ``benchmarks/results/api.json``.

    python benchmarks/bench_api.py [-n 200] [--concurrency 2] [--scene paper-fig4]
"""

from __future__ import annotations

import argparse
import asyncio
import json
import os
import platform
import socket
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import httpx

ROOT = Path(__file__).resolve().parent.parent
OUT = ROOT / "benchmarks" / "results" / "api.json"
sys.path.insert(0, str(ROOT))


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def pct(xs: list[float], q: float) -> float:
    xs = sorted(xs)
    if not xs:
        return float("nan")
    k = (len(xs) - 1) * q
    lo, hi = int(k), min(int(k) + 1, len(xs) - 1)
    return xs[lo] + (xs[hi] - xs[lo]) * (k - lo)


def tuning(i: int, n: int) -> dict:
    """The ``i``-th of ``n`` requests of a user dragging the page's distance/direction slider:
    the scene's tour, each request with other weights (its tables and proofs are shared)."""
    x = i / max(n - 1, 1)
    return {"time": 1000.0, "direction": round(100.0 * (1 - x), 3), "distance": round(100.0 * x, 3), "movement": 10.0}


async def run_phase(base: str, body: dict, n: int, concurrency: int, vary: bool = False) -> dict:
    """``n`` POSTs of ``body`` (``vary``: with the weights of :func:`tuning` instead, one
    per request) from ``concurrency`` clients."""
    lat: list[float] = []
    planning: list[float] = []
    parse: list[float] = []
    codes: dict[int, int] = {}
    todo = iter(range(n))

    async def worker(client: httpx.AsyncClient) -> None:
        for i in todo:
            doc_in = {**body, "weights": tuning(i, n)} if vary else body
            while True:
                t0 = time.perf_counter()
                r = await client.post("/api/plans", json=doc_in)
                dt = time.perf_counter() - t0  # the answer received in full (the client's parsing is its own)
                t1 = time.perf_counter()
                doc = r.json()
                parse.append((time.perf_counter() - t1) * 1e3)
                codes[r.status_code] = codes.get(r.status_code, 0) + 1
                if r.status_code == 503:  # pool full: back off as told, then retry
                    await asyncio.sleep(min(float(r.headers.get("retry-after", "1")), 0.05))
                    continue
                break
            if r.status_code == 201:
                lat.append(dt * 1e3)
                planning.append(doc["stats"]["planning_ms"])

    clients = [httpx.AsyncClient(base_url=base, timeout=60) for _ in range(concurrency)]
    t0 = time.perf_counter()
    await asyncio.gather(*(worker(c) for c in clients))
    wall = time.perf_counter() - t0
    for c in clients:
        await c.aclose()
    return {"concurrency": concurrency, "requests": n, "ok": len(lat), "status_codes": codes,
            "wall_s": round(wall, 3), "throughput_rps": round(len(lat) / wall, 2),
            "latency_ms": {"p50": pct(lat, .5), "p95": pct(lat, .95), "p99": pct(lat, .99),
                           "mean": statistics.fmean(lat) if lat else None},
            "planning_ms": {"p50": pct(planning, .5), "p95": pct(planning, .95)},
            "client_parse_ms": {"p50": pct(parse, .5)},
            "overhead_ms_p50": pct(lat, .5) - pct(planning, .5)}


def in_process(body: dict, n: int) -> dict:
    """The same request planned here: the library's planning time and the call's wall time."""
    import camtrack
    from app.prepared import prepare
    from camtrack.bundled import bundled_scene
    from camtrack.request import PlanRequest

    camtrack.warm_up()
    req = PlanRequest.from_dict(body, scene_lookup=bundled_scene)
    prepare(req.scene)
    planning, wall = [], []
    for _ in range(n):
        t0 = time.perf_counter()
        plan = req.run()
        wall.append((time.perf_counter() - t0) * 1e3)
        planning.append(plan.stats.planning_ms)
    return {"runs": n, "planning_ms": {"p50": pct(planning, .5), "p95": pct(planning, .95)},
            "wall_ms": {"p50": pct(wall, .5), "p95": pct(wall, .95)}}


def cold_start(scene: str) -> dict:
    """A fresh service: process start to health, then its first plan."""
    with tempfile.TemporaryDirectory() as tmp:
        port = free_port()
        env = {**os.environ, "CAMTRACK_PORT": str(port), "CAMTRACK_DATA_DIR": tmp, "CAMTRACK_LOG_LEVEL": "warning",
               "CAMTRACK_VIEWER_ENABLED": "false"}
        env.pop("CAMTRACK_DATABASE_URL", None)
        t0 = time.perf_counter()
        proc = subprocess.Popen([sys.executable, "-m", "app"], cwd=ROOT, env=env, stdout=subprocess.DEVNULL,
                                stderr=subprocess.DEVNULL)
        base = f"http://127.0.0.1:{port}"
        try:
            wait_up(base, proc)
            t1 = time.perf_counter()
            r = httpx.post(f"{base}/api/plans", json={"scene_id": scene}, timeout=60)
            t2 = time.perf_counter()
            r2 = httpx.post(f"{base}/api/plans", json={"scene_id": scene}, timeout=60)
            t3 = time.perf_counter()
        finally:
            proc.terminate()
            proc.wait(10)
    return {"start_to_health_ms": (t1 - t0) * 1e3, "first_plan_ms": (t2 - t1) * 1e3,
            "first_plan_planning_ms": r.json()["stats"]["planning_ms"], "second_plan_ms": (t3 - t2) * 1e3,
            "second_plan_planning_ms": r2.json()["stats"]["planning_ms"]}


def wait_up(base: str, proc: subprocess.Popen, timeout: float = 60) -> None:
    end = time.monotonic() + timeout
    while True:
        try:
            if httpx.get(f"{base}/api/health", timeout=1).status_code == 200:
                return
        except httpx.TransportError:
            pass
        if time.monotonic() > end or proc.poll() is not None:
            sys.exit("server did not start")
        time.sleep(0.02)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("-n", type=int, default=200, help="requests per phase")
    ap.add_argument("--concurrency", type=int, default=2)
    ap.add_argument("--warmup", type=int, default=5)
    ap.add_argument("--scene", default="paper-fig4")
    ap.add_argument("--out", type=Path, default=OUT)
    args = ap.parse_args()

    port = free_port()
    base = f"http://127.0.0.1:{port}"
    body = {"scene_id": args.scene}
    with tempfile.TemporaryDirectory() as tmp:
        env = {**os.environ, "CAMTRACK_PORT": str(port), "CAMTRACK_DATA_DIR": tmp, "CAMTRACK_LOG_LEVEL": "warning",
               "CAMTRACK_MAX_CONCURRENT_PLANS": str(max(2, args.concurrency)), "CAMTRACK_VIEWER_ENABLED": "false"}
        env.pop("CAMTRACK_DATABASE_URL", None)
        proc = subprocess.Popen([sys.executable, "-m", "app"], cwd=ROOT, env=env, stdout=subprocess.DEVNULL)
        try:
            wait_up(base, proc)
            inline = {"scene": httpx.get(f"{base}/api/scenes/{args.scene}", timeout=30).json()}
            asyncio.run(run_phase(base, body, args.warmup, 1))
            asyncio.run(run_phase(base, inline, args.warmup, 1))
            phases = [asyncio.run(run_phase(base, body, args.n, 1))]
            phases[-1]["body"] = "scene_id"
            phases.append(asyncio.run(run_phase(base, inline, args.n, 1)))
            phases[-1]["body"] = "inline scene"
            if args.concurrency > 1:
                phases.append(asyncio.run(run_phase(base, body, args.n, args.concurrency)))
                phases[-1]["body"] = "scene_id"
            phases.append(asyncio.run(run_phase(base, body, args.n, 1, vary=True)))
            phases[-1]["body"] = "new weights"
        finally:
            proc.terminate()
            proc.wait(10)
    here = in_process(body, max(50, args.n // 2))
    cold = cold_start(args.scene)
    served = phases[0]["planning_ms"]["p50"]
    served_inline = phases[1]["planning_ms"]["p50"]
    lib = here["planning_ms"]["p50"]
    result = {"benchmark": "POST /api/plans", "scene_id": args.scene, "python": platform.python_version(),
              "machine": platform.machine(), "cpus": os.cpu_count(),
              "targets_ms": {"p50": 50, "p95": 100, "inline_p50": 30, "inline_p95": 50},
              "target_service_over_library": 1.2, "phases": phases, "in_process": here,
              "service_over_library": {"scene_id": served / lib, "inline": served_inline / lib},
              "cold_start": cold}
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(result, indent=2) + "\n")
    for p in phases:
        la, pl = p["latency_ms"], p["planning_ms"]
        print(f"{p['body']:12s} concurrency {p['concurrency']}: {p['ok']}/{p['requests']} ok, {p['throughput_rps']} "
              f"req/s | latency p50 {la['p50']:.1f} ms  p95 {la['p95']:.1f} ms  p99 {la['p99']:.1f} ms | "
              f"planning p50 {pl['p50']:.1f} ms -> API overhead p50 {p['overhead_ms_p50']:.1f} ms | "
              f"client's JSON parse p50 {p['client_parse_ms']['p50']:.1f} ms (not in the latency) | "
              f"codes {p['status_codes']}")
    print(f"in process: planning p50 {lib:.2f} ms (call {here['wall_ms']['p50']:.2f} ms); in the service "
          f"{served:.2f} ms by scene_id ({served / lib:.2f}x), {served_inline:.2f} ms inline ({served_inline / lib:.2f}x)")
    print(f"cold start: {cold['start_to_health_ms']:.0f} ms to health, first plan {cold['first_plan_ms']:.1f} ms "
          f"(planning {cold['first_plan_planning_ms']:.1f} ms), second {cold['second_plan_ms']:.1f} ms")
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
