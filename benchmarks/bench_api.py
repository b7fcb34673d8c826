"""API benchmark: POST /api/plans on the 515-step paper case, end to end with JSON.

Starts a real uvicorn (``python -m app``) on a free port with a temporary data dir, then
fires requests from a few concurrent httpx clients and prints p50 / p95 / p99 latency and
throughput, for one client and for ``--concurrency`` clients. Latency is measured from
sending the request to having parsed the JSON answer. Also reported: the library's own
planning time (``stats.planning_ms``), so the API's overhead is the difference.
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


async def run_phase(base: str, body: dict, n: int, concurrency: int) -> dict:
    lat: list[float] = []
    planning: list[float] = []
    codes: dict[int, int] = {}
    todo = iter(range(n))

    async def worker(client: httpx.AsyncClient) -> None:
        for _ in todo:
            while True:
                t0 = time.perf_counter()
                r = await client.post("/api/plans", json=body)
                doc = r.json()
                dt = time.perf_counter() - t0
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
            "overhead_ms_p50": pct(lat, .5) - pct(planning, .5)}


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
    with tempfile.TemporaryDirectory() as tmp:
        env = {**os.environ, "CAMTRACK_PORT": str(port), "CAMTRACK_DATA_DIR": tmp, "CAMTRACK_LOG_LEVEL": "warning",
               "CAMTRACK_MAX_CONCURRENT_PLANS": str(max(2, args.concurrency))}
        env.pop("CAMTRACK_DATABASE_URL", None)
        proc = subprocess.Popen([sys.executable, "-m", "app"], cwd=ROOT, env=env, stdout=subprocess.DEVNULL)
        try:
            end = time.monotonic() + 30
            while True:
                try:
                    if httpx.get(f"{base}/api/health", timeout=1).status_code == 200:
                        break
                except httpx.TransportError:
                    pass
                if time.monotonic() > end or proc.poll() is not None:
                    sys.exit("server did not start")
                time.sleep(0.1)
            body = {"scene_id": args.scene}
            asyncio.run(run_phase(base, body, args.warmup, 1))
            phases = [asyncio.run(run_phase(base, body, args.n, 1))]
            if args.concurrency > 1:
                phases.append(asyncio.run(run_phase(base, body, args.n, args.concurrency)))
        finally:
            proc.terminate()
            proc.wait(10)

    result = {"benchmark": "POST /api/plans", "scene_id": args.scene, "python": platform.python_version(),
              "machine": platform.machine(), "cpus": os.cpu_count(),
              "targets_ms": {"p50": 50, "p95": 100}, "phases": phases}
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(result, indent=2) + "\n")
    for p in phases:
        la, pl = p["latency_ms"], p["planning_ms"]
        print(f"concurrency {p['concurrency']}: {p['ok']}/{p['requests']} ok, {p['throughput_rps']} req/s | "
              f"latency p50 {la['p50']:.1f} ms  p95 {la['p95']:.1f} ms  p99 {la['p99']:.1f} ms | "
              f"library planning p50 {pl['p50']:.1f} ms -> API overhead p50 {p['overhead_ms_p50']:.1f} ms | "
              f"codes {p['status_codes']}")
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
