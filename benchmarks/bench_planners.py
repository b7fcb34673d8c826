"""``make bench``: BFP, the beam planner and the optimal planner against the paper's reported times (issue 3).

Cases: the paper's setting (bundled paper-fig3 / paper-fig4, weighting cases (b) distance,
(c) direction, (d) movement = 100, time = 1000); scaling in tour length (250..8,000 steps,
a looping tour on a larger synthetic workspace), in the guide's workspace grid (128..1,024
on paper-fig4) and in obstacle count (10..1,000 random small obstacles). Per case and
planner: planning time min / median / max over repeated runs, guide time, tracking time,
expanded nodes, cost, BFP's and beam's gaps to the optimal cost, the paper's seconds where it
reports them; and every bundled scene's own tour under the three weightings. Writes benchmarks/results/bench.json and benchmarks/results/scaling.png, prints a
table per series on stdout and a progress line per case on stderr. Peak RSS of the
8,000-step case is measured in a fresh subprocess.

Usage: python benchmarks/bench_planners.py [--quick]
"""

from __future__ import annotations

import argparse
import json
import platform
import statistics
import subprocess
import sys
import time
from dataclasses import replace
from pathlib import Path

import numpy as np

from camtrack.bundled import bundled_scene
from camtrack.params import Params, Weights
from camtrack.planner import forget_shared_work, plan_tour
from camtrack.scene import Scene

OUT = Path(__file__).resolve().parent / "results"
PAPER_S = {("paper-fig3", "b"): 0.56, ("paper-fig3", "c"): 0.39, ("paper-fig3", "d"): 2.59,
           ("paper-fig4", "b"): 1.86, ("paper-fig4", "c"): 2.07, ("paper-fig4", "d"): 5.00}
CASES = {"b": Weights(time=1000, distance=100, direction=0, movement=0),
         "c": Weights(time=1000, distance=0, direction=100, movement=0),
         "d": Weights(time=1000, distance=0, direction=0, movement=100)}


def log(msg: str) -> None:
    print(msg, file=sys.stderr, flush=True)


def loop_scene(n_steps: int, seed: int = 0) -> tuple[Scene, np.ndarray]:
    """A 256 x 256 workspace with scattered pillars and a looping tour of about ``n_steps``
    samples (guide speed 1, dt 0.5: 0.5 units per step)."""
    rng = np.random.default_rng(seed)
    size = 256.0
    obstacles = []
    for q, c in enumerate(rng.uniform(20, size - 20, (40, 2))):
        if np.hypot(*(c - size / 2)) < 25 or abs(np.hypot(*(c - size / 2)) - 80) < 12:
            continue
        w, h = rng.uniform(1.5, 5, 2)
        obstacles.append({"id": f"p{q}", "polygon": [[c[0] - w, c[1] - h], [c[0] + w, c[1] - h],
                                                      [c[0] + w, c[1] + h], [c[0] - w, c[1] + h]]})
    per_loop = 2 * np.pi * 80 / 0.5
    n_wp = max(3, int(round(8 * n_steps / per_loop)))
    a = np.linspace(0, 2 * np.pi * n_steps / per_loop, n_wp)
    wps = np.column_stack([size / 2 + 80 * np.cos(a), size / 2 + 80 * np.sin(a)])
    scene = Scene.from_dict({"name": f"loop-{n_steps}", "bounds": [0, 0, size, size], "obstacles": obstacles})
    return scene, wps


def clutter_scene(n_obstacles: int, seed: int = 1) -> tuple[Scene, np.ndarray]:
    """128 x 128 with ``n_obstacles`` random small squares kept off a corridor tour."""
    rng = np.random.default_rng(seed)
    wps = np.array([[10.0, 64.0], [64.0, 100.0], [118.0, 64.0], [64.0, 28.0]])
    obstacles = []
    side = 0.3 + 3.0 / np.sqrt(max(n_obstacles, 1) / 10)
    while len(obstacles) < n_obstacles:
        c = rng.uniform(2, 126, 2)
        seg = np.vstack([wps, wps[:1]])
        d = min(_seg_dist(c, seg[i], seg[i + 1]) for i in range(len(wps)))
        if d < side + 3:
            continue
        obstacles.append({"id": f"c{len(obstacles)}", "polygon": [[c[0] - side / 2, c[1] - side / 2],
                          [c[0] + side / 2, c[1] - side / 2], [c[0] + side / 2, c[1] + side / 2],
                          [c[0] - side / 2, c[1] + side / 2]]})
    return Scene.from_dict({"name": f"clutter-{n_obstacles}", "bounds": [0, 0, 128, 128], "obstacles": obstacles}), wps


def _seg_dist(p, a, b) -> float:
    ab = b - a
    t = np.clip(np.dot(p - a, ab) / np.dot(ab, ab), 0, 1)
    return float(np.hypot(*(p - a - t * ab)))


PLANNERS = ("bfp", "beam", "optimal")


def run_case(name, scene, wps, params, weights, repeats, paper=None) -> dict:
    """Plan one case ``repeats`` times with every planner: times (min / median / max), cost,
    and BFP's and beam's gaps to the optimal cost."""
    row = {"case": name, "steps": None, "paper_s": paper}
    for planner in PLANNERS:
        plan_tour(scene, waypoints=wps, weights=weights, params=params, planner=planner)  # warm caches
        times, trk, post, guide = [], [], [], []
        for _ in range(repeats):
            forget_shared_work()  # every run does all its work (a new tour's first plan)
            plan = plan_tour(scene, waypoints=wps, weights=weights, params=params, planner=planner)
            s = plan.stats
            times.append(s.planning_ms)
            trk.append(s.tracking_ms)
            post.append(s.postprocess_ms)
            guide.append(s.guide_ms)
        row["steps"] = plan.n
        row[planner] = {"status": plan.status, "ms_min": min(times), "ms_median": statistics.median(times),
                        "ms_max": max(times), "tracking_ms_median": statistics.median(trk),
                        "postprocess_ms_median": statistics.median(post), "guide_ms_median": statistics.median(guide),
                        "expanded": s.expanded, "generated": s.generated, "cost": s.cost, "legality": s.legality,
                        "beam_widenings": s.beam_widenings}
    o = row["optimal"]
    for planner in ("bfp", "beam"):
        r = row[planner]
        both = r["status"] == o["status"] == "ok"
        row[f"{planner}_gap"] = (((r["cost"] - o["cost"]) / o["cost"] if o["cost"] > 0 else
                                  (0.0 if r["cost"] <= 1e-9 else float("inf"))) if both else None)
    log(f"[bench] {name:28s} {row['steps']:5d} steps  " + "  ".join(
        f"{pl} {row[pl]['ms_median']:7.1f} ms" for pl in PLANNERS) + f"  gaps bfp {_gap(row['bfp_gap'])} "
        f"beam {_gap(row['beam_gap'])}")
    return row


def _gap(g) -> str:
    return "n/a" if g is None else ("inf" if g == float("inf") else f"{100 * g:+.1f}%")


def table(title: str, rows: list[dict]) -> str:
    """One line per case: per planner ms min/median/max and cost, and the gaps to optimal."""
    head = (f"{'case':28s} {'steps':>5s} | " + " | ".join(f"{pl.upper() + ' ms min/med/max':>22s} {'cost':>9s}"
                                                          for pl in PLANNERS)
            + f" | {'bfp gap':>8s} {'beam gap':>8s} {'paper s':>7s}")
    lines = [f"\n== {title}", head, "-" * len(head)]
    for r in rows:
        cells = []
        for pl in PLANNERS:
            x = r[pl]
            cost = f"{x['cost']:9.1f}" if x["status"] == "ok" else f"{x['status'][:9]:>9s}"
            cells.append(f"{x['ms_min']:6.1f}/{x['ms_median']:7.1f}/{x['ms_max']:7.1f} {cost}")
        lines.append(f"{r['case']:28s} {r['steps']:5d} | " + " | ".join(cells)
                     + f" | {_gap(r['bfp_gap']):>8s} {_gap(r['beam_gap']):>8s} "
                     f"{r['paper_s'] if r['paper_s'] is not None else '':>7}")
    return "\n".join(lines)


def bundled_rows(repeats: int) -> list[dict]:
    """Every bundled scene's own tour and parameters under the paper's three weightings
    (a scene whose tour cannot be planned is listed with the reason)."""
    from camtrack.bundled import bundled_scenes
    from camtrack.errors import FieldError

    rows = []
    for sid in sorted(bundled_scenes()):
        sc = bundled_scene(sid)
        for c, w in CASES.items():
            try:
                rows.append(run_case(f"{sid} ({c})", sc, None, None, w, repeats))
            except FieldError as e:
                log(f"[bench] {sid}: not planned: {e}")
                break
    return rows


def peak_rss_child(n_steps: int) -> dict:
    code = (f"import resource, sys; sys.path.insert(0, {str(Path(__file__).resolve().parent)!r});"
            f"import bench_planners as b; from camtrack.planner import plan_tour; from camtrack.params import Params;"
            f"sc, w = b.loop_scene({n_steps}); p = Params(max_steps=100000);"
            f"out = [plan_tour(sc, waypoints=w, params=p, planner=pl).n for pl in ('bfp', 'optimal')];"
            f"print(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss, out[0])")
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    kb, n = r.stdout.split()
    return {"steps": int(n), "peak_rss_mb": int(kb) / 1024}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="fewer repeats and a shorter series")
    ap.add_argument("--planners-only", action="store_true",
                    help="only the paper and bundled-scene tables (no scaling series, no plot)")
    args = ap.parse_args()
    small, big = (5, 1) if args.quick else (7, 3)
    t0 = time.perf_counter()
    results: dict = {"machine": {"python": platform.python_version(), "platform": platform.platform(),
                                 "cpus": __import__("os").cpu_count()}, "series": {}}
    base = Params()
    rows = []
    for sid in ("paper-fig3", "paper-fig4"):
        sc = bundled_scene(sid)
        sideways = replace(base, guide_heading_deg=sc.tour.heading_deg)  # the paper's guide walks sideways
        for c, w in CASES.items():
            rows.append(run_case(f"{sid} ({c})", sc, sc.tour.waypoints, sideways, w, small, PAPER_S[(sid, c)]))
    results["series"]["paper"] = rows
    emit(table("paper setting (Pentium II 233 MHz seconds beside)", rows), flush=True)

    rows = bundled_rows(max(small, 5))
    results["series"]["bundled"] = rows
    emit(table("bundled scenes, their own tours and parameters (cases b, c, d)", rows), flush=True)
    if args.planners_only:
        OUT.mkdir(parents=True, exist_ok=True)
        (OUT / "bench_planners_only.json").write_text(json.dumps(results, indent=1))
        (OUT / "bench_planners_only.txt").write_text("\n".join(_EMITTED) + "\n")
        return

    rows = []
    for n in ((250, 1000, 4000) if args.quick else (250, 500, 1000, 2000, 4000, 8000)):
        sc, wps = loop_scene(n)
        rows.append(run_case(f"tour length ~{n}", sc, wps, Params(max_steps=100000), CASES["b"], small if n <= 1000 else big))
    results["series"]["tour_length"] = rows
    emit(table("tour length (looping tour, 256 x 256, case b)", rows), flush=True)

    rows = []
    sc = bundled_scene("paper-fig4")
    for g in (128, 256, 512, 1024):
        rows.append(run_case(f"paper-fig4 grid {g}", sc, sc.tour.waypoints,
                             Params(grid=(g, g), guide_heading_deg=sc.tour.heading_deg), CASES["b"],
                             small if g <= 256 else big))
    results["series"]["grid"] = rows
    emit(table("guide workspace grid (paper-fig4, case b)", rows), flush=True)

    rows = []
    for k in ((10, 100, 1000) if args.quick else (10, 30, 100, 300, 1000)):
        sc, wps = clutter_scene(k)
        rows.append(run_case(f"{k} obstacles", sc, wps, base, CASES["b"], small if k <= 100 else big))
    results["series"]["obstacles"] = rows
    emit(table("obstacle count (128 x 128, case b)", rows), flush=True)

    log("[bench] peak RSS, 8000-step case, fresh process ...")
    results["peak_rss"] = peak_rss_child(4000 if args.quick else 8000)
    emit(f"\npeak RSS: {results['peak_rss']}")
    (OUT / "bench_stdout.txt").write_text("\n".join(_EMITTED) + "\n")
    results["total_s"] = time.perf_counter() - t0
    OUT.mkdir(parents=True, exist_ok=True)
    (OUT / "bench.json").write_text(json.dumps(results, indent=1))
    plot(results, OUT / "scaling.png")
    log(f"[bench] done in {results['total_s']:.0f} s: {OUT / 'bench.json'}, {OUT / 'scaling.png'}")


_EMITTED: list[str] = []


def emit(text: str, **kw) -> None:
    """Print a table to stdout and keep it for ``results/bench_stdout.txt``."""
    print(text, flush=True)
    _EMITTED.append(text)


def plot(results: dict, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import matplotlib.ticker  # noqa: F401  (NullFormatter)

    fig, axes = plt.subplots(1, 2, figsize=(11, 4))
    for ax, key, xlab in ((axes[0], "tour_length", "tour length (time steps)"),
                          (axes[1], "grid", "guide workspace grid side (cells)")):
        rows = results["series"][key]
        x = [r["steps"] for r in rows] if key == "tour_length" else [int(r["case"].split()[-1]) for r in rows]
        for pl, mk in (("bfp", "o-"), ("beam", "^-"), ("optimal", "s-")):
            ax.plot(x, [r[pl]["ms_median"] for r in rows], mk, label=f"{pl} (median planning ms)")
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_xticks(x)
        ax.set_xticklabels([str(v) for v in x])
        ax.xaxis.set_minor_formatter(matplotlib.ticker.NullFormatter())
        ax.set_xlabel(xlab)
        ax.set_ylabel("ms")
        ax.grid(True, which="both", alpha=0.3)
        ax.legend()
    fig.tight_layout()
    fig.savefig(path, dpi=110)


if __name__ == "__main__":
    main()
