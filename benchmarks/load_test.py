"""Load test on loopback: N concurrent clients mix plan / replan / get against a real
uvicorn (``python -m app`` on a free port, a temporary data dir) for a bounded time.

    python benchmarks/load_test.py [--clients 50] [--duration 60] [--max-requests 20000]

Every client loops: pick plan (POST /api/plans), replan (POST /api/plans/{id}/replan on a
plan it saw) or get (GET /api/plans/{id}, or the list), until the time or the request
budget is spent. A 503 with ``Retry-After`` is back-pressure, not an error: the client
waits as told and retries (counted and reported). Anything else that is not 2xx, or a
transport error, is an error. At the end every plan acknowledged with 201 is fetched
again and must be identical (no lost plans). Prints throughput and p50/p95/p99 latency
and writes them to benchmarks/results/load.json. Traffic goes to 127.0.0.1 only.
"""

from __future__ import annotations

import argparse
import asyncio
import json
import random
import sys
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path

import httpx
import numpy as np
import orjson

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT / "tests"))
from _servers import Server  # noqa: E402

SCENES = ["paper-fig4", "factory", "museum", "paper-fig3"]
MIX = (("plan", 0.2), ("replan", 0.15), ("get", 0.65))
MAX_RETRIES = 60


@dataclass
class Stats:
    latency: dict[str, list[float]] = field(default_factory=lambda: {"plan": [], "replan": [], "get": []})
    attempts: dict[str, list[float]] = field(default_factory=lambda: {"plan": [], "replan": [], "get": []})
    busy: int = 0
    errors: list[str] = field(default_factory=list)
    created: dict[str, bytes] = field(default_factory=dict)
    requests: int = 0


async def _send(c: httpx.AsyncClient, kind: str, stats: Stats, method: str, url: str, **kw) -> httpx.Response | None:
    """One logical request: retried after each 503 as its Retry-After says."""
    t0 = time.perf_counter()
    for _ in range(MAX_RETRIES):
        stats.requests += 1
        a0 = time.perf_counter()
        try:
            r = await c.request(method, url, **kw)
        except httpx.HTTPError as e:
            stats.errors.append(f"{kind} {url}: {type(e).__name__}: {e}")
            return None
        stats.attempts[kind].append(time.perf_counter() - a0)
        if r.status_code == 503 and "retry-after" in r.headers:
            stats.busy += 1
            await asyncio.sleep(float(r.headers["retry-after"]) * random.uniform(0.5, 1.5))
            continue
        if r.status_code >= 300:
            stats.errors.append(f"{kind} {url}: {r.status_code} {r.text[:200]}")
            return None
        stats.latency[kind].append(time.perf_counter() - t0)
        return r
    stats.errors.append(f"{kind} {url}: still busy after {MAX_RETRIES} tries")
    return None


async def _client(k: int, base: str, stats: Stats, end: float, budget: list[int]) -> None:
    rng = random.Random(k)
    mine: list[tuple[str, float]] = []  # (plan id, its duration)
    async with httpx.AsyncClient(base_url=base, timeout=60) as c:
        while time.monotonic() < end and budget[0] > 0:
            budget[0] -= 1
            kind = rng.choices([m for m, _ in MIX], [w for _, w in MIX])[0]
            if kind != "plan" and not mine and not stats.created:
                kind = "plan"
            if kind == "plan":
                body = {"scene_id": rng.choice(SCENES), "weights": {"movement": rng.randint(0, 100)}}
                r = await _send(c, "plan", stats, "POST", "/api/plans", json=body)
                if r is not None:
                    doc = r.json()
                    stats.created[doc["id"]] = r.content
                    mine.append((doc["id"], doc["samples"][-1]["t"]))
            elif kind == "replan":
                pid, dur = rng.choice(mine) if mine else (rng.choice(list(stats.created)), 10.0)
                body = {"from_t": round(rng.uniform(0, dur * 0.8), 1), "weights": {"direction": rng.randint(0, 100)}}
                r = await _send(c, "replan", stats, "POST", f"/api/plans/{pid}/replan", json=body)
                if r is not None:
                    doc = r.json()
                    stats.created[doc["id"]] = r.content
                    mine.append((doc["id"], doc["samples"][-1]["t"]))
            else:
                ids = list(stats.created)
                if ids and rng.random() < 0.85:
                    pid = rng.choice(ids)
                    r = await _send(c, "get", stats, "GET", f"/api/plans/{pid}")
                    if r is not None and orjson.loads(r.content) != orjson.loads(stats.created[pid]):
                        stats.errors.append(f"get {pid}: differs from its 201 answer")
                else:
                    await _send(c, "get", stats, "GET", "/api/plans", params={"limit": 20})


async def _verify(base: str, stats: Stats) -> list[str]:
    lost = []
    async with httpx.AsyncClient(base_url=base, timeout=60) as c:
        sem = asyncio.Semaphore(16)

        async def one(pid: str, body: bytes) -> None:
            async with sem:
                r = await c.get(f"/api/plans/{pid}")
            if r.status_code != 200 or orjson.loads(r.content) != orjson.loads(body):
                lost.append(f"{pid}: {r.status_code}")

        await asyncio.gather(*(one(p, b) for p, b in stats.created.items()))
    return lost


def _pct(xs: list[float]) -> dict[str, float | int]:
    if not xs:
        return {"n": 0}
    a = np.asarray(xs) * 1000.0
    return {"n": len(xs), "p50_ms": round(float(np.percentile(a, 50)), 1), "p95_ms": round(float(np.percentile(a, 95)), 1),
            "p99_ms": round(float(np.percentile(a, 99)), 1), "max_ms": round(float(a.max()), 1)}


def run_load(base: str, *, clients: int = 50, duration: float = 60.0, max_requests: int = 20_000) -> dict:
    """Drive ``clients`` concurrent clients against ``base``; return the report."""
    stats = Stats()
    budget = [max_requests]

    async def main() -> float:
        t0 = time.monotonic()
        end = t0 + duration
        await asyncio.gather(*(_client(k, base, stats, end, budget) for k in range(clients)))
        return time.monotonic() - t0

    elapsed = asyncio.run(main())
    lost = asyncio.run(_verify(base, stats))
    done = sum(len(v) for v in stats.latency.values())
    every = [x for v in stats.latency.values() for x in v]
    return {
        "clients": clients, "duration_s": round(elapsed, 2), "completed": done, "http_requests": stats.requests,
        "throughput_rps": round(done / elapsed, 1), "http_rps": round(stats.requests / elapsed, 1),
        "busy_503_retried": stats.busy, "errors": len(stats.errors), "error_samples": stats.errors[:10],
        "plans_created": len(stats.created), "plans_lost": len(lost), "lost_samples": lost[:10],
        "latency": {"all": _pct(every), **{k: _pct(v) for k, v in stats.latency.items()}},
        "attempt_latency": {k: _pct(v) for k, v in stats.attempts.items()},
    }


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--clients", type=int, default=50)
    ap.add_argument("--duration", type=float, default=60.0)
    ap.add_argument("--max-requests", type=int, default=20_000)
    ap.add_argument("--out", type=Path, default=ROOT / "benchmarks/results/load.json")
    args = ap.parse_args(argv)
    with tempfile.TemporaryDirectory(prefix="camtrack-load-") as tmp:
        with Server(Path(tmp) / "data") as server:
            report = run_load(server.base, clients=args.clients, duration=args.duration, max_requests=args.max_requests)
    lat = report["latency"]
    print(f"load: {report['clients']} clients, {report['duration_s']} s, {report['completed']} requests "
          f"({report['throughput_rps']} req/s; {report['http_rps']} HTTP req/s with retries)")
    for k in ("all", "plan", "replan", "get"):
        v = lat[k]
        if v.get("n"):
            print(f"  {k:7s} n={v['n']:6d}  p50 {v['p50_ms']:8.1f} ms  p95 {v['p95_ms']:8.1f} ms  "
                  f"p99 {v['p99_ms']:8.1f} ms")
    print(f"  503 back-pressure answers (retried): {report['busy_503_retried']}")
    print(f"  errors: {report['errors']}   plans created: {report['plans_created']}   lost: {report['plans_lost']}")
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(report, indent=2) + "\n")
    return 0 if report["errors"] == 0 and report["plans_lost"] == 0 else 1


if __name__ == "__main__":
    sys.exit(main())
