"""``make bench``: the quality table of issue 11, per bundled scene and weighting.

For every bundled scene (``scenes/*.json``) and each of the paper's three weightings
((b) distance, (c) direction, (d) movement = 100, time = 1000), the scene's tour is planned
twice: in the default configuration (the default planner, motion smoothing, centred
framing) and in the paper's (BFP, ``smooth_motion=False, framing="lazy"``). Per plan: status, cost,
planning time, continuous-time violations (``validate_plan(..., continuous=True)`` against
the plan's limits), velocity reversals per 100 samples (target <= 1), 95th-percentile
acceleration (target <= 0.25 v_max per second), share of samples with the guide in the
outer fifth of the cone (target <= 10 % centred), largest angular rate. The figures are
:mod:`camtrack.quality`'s, as in the plan's stats.

A scene is planned with its defaults, as ``plan_tour`` does with no params given
(:func:`camtrack.defaults.scene_defaults`: its tour's stated params over its scale's set).

Writes ``benchmarks/results/quality.json`` (with ``--scenes``, ``quality-<names>.json``, so
that a look at a few scenes leaves the full table alone), prints a markdown table on stdout, and draws
the factory tour before and after (``docs/factory-paper.png``, ``docs/factory-default.png``).

Usage: python benchmarks/bench_quality.py [--scenes a,b] [--no-pictures]
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from dataclasses import replace
from pathlib import Path

import numpy as np

import camtrack
from camtrack.bundled import bundled_scene, bundled_scenes
from camtrack.defaults import scene_defaults
from camtrack.params import Params, Weights
from camtrack.planner import DEFAULT_PLANNER, forget_shared_work, plan_tour
from camtrack.scene import Scene
from camtrack.validate import validate_plan

ROOT = Path(__file__).resolve().parent.parent
OUT = ROOT / "benchmarks" / "results"
DOCS = ROOT / "docs"
CASES = {"b-distance": Weights(time=1000, distance=100, direction=0, movement=0),
         "c-direction": Weights(time=1000, distance=0, direction=100, movement=0),
         "d-movement": Weights(time=1000, distance=0, direction=0, movement=100)}
CONFIGS = {"default": {}, "paper": {"smooth_motion": False, "framing": "lazy"}}
#: The planner of each configuration (None: the default planner).
PLANNER = {"default": None, "paper": "bfp"}


def log(msg: str) -> None:
    print(msg, file=sys.stderr, flush=True)


def base_params(scene: Scene) -> tuple[Params, str]:
    """The scene's params, as ``plan_tour`` takes them with none given: its tour's stated
    params over the defaults of its units and scale (:func:`camtrack.defaults.scene_defaults`)."""
    return scene_defaults(scene), "scene defaults"


def row(scene: Scene, case: str, config: str, params: Params, source: str) -> dict:
    p = replace(params, **CONFIGS[config])
    forget_shared_work()  # the planning time of a tour's first plan
    t0 = time.perf_counter()
    plan = plan_tour(scene, weights=CASES[case], params=p, planner=PLANNER[config] or DEFAULT_PLANNER)
    ms = (time.perf_counter() - t0) * 1e3
    report = validate_plan(scene, plan, continuous=True)
    s = plan.stats
    v_max = plan.params.v_max
    return {"scene": scene.name, "case": case, "config": config, "params": source, "status": plan.status,
            "n": plan.n, "cost": s.cost, "planning_ms": ms, "postprocess_ms": s.postprocess_ms,
            "violations": len(report.violations), "reversals_per_100": s.reversals_per_100,
            "accel_p95": s.accel_p95, "accel_p95_over_vmax": s.accel_p95 / v_max, "accel_max": s.accel_max,
            "accel_over_limit": s.accel_over_limit, "outer_share": s.outer_share, "omega_max_deg": s.omega_max_deg,
            "smoothed_samples": s.smoothed_samples, "framing_limited_steps": s.framing_limited_steps}


def table(rows: list[dict]) -> str:
    head = ("| scene | weighting | config | params | status | n | cost | ms | violations | rev/100 | accel p95 "
            "(x v_max) | accel max | outer share | omega max (deg/s) | cone wins |")
    lines = [head, "|" + " --- |" * (head.count("|") - 1)]
    for r in rows:
        lines.append(f"| {r['scene']} | {r['case']} | {r['config']} | {r['params']} | {r['status']} | {r['n']} "
                     f"| {r['cost']:.1f} | {r['planning_ms']:.0f} | {r['violations']} | {r['reversals_per_100']:.2f} "
                     f"| {r['accel_p95']:.2f} ({r['accel_p95_over_vmax']:.2f}) | {r['accel_max']:.2f} "
                     f"| {100 * r['outer_share']:.0f} % | {r['omega_max_deg']:.1f} | {r['framing_limited_steps']} |")
    return "\n".join(lines)


def summary(rows: list[dict]) -> str:
    out = []
    for config in CONFIGS:
        rs = [r for r in rows if r["config"] == config and r["status"] == "ok"]
        if not rs:
            continue
        med = {k: float(np.median([r[k] for r in rs])) for k in ("reversals_per_100", "accel_p95_over_vmax",
                                                                   "outer_share", "planning_ms")}
        out.append(f"- {config}: {len(rs)} ok plans; reversals/100 <= 1 in "
                   f"{sum(r['reversals_per_100'] <= 1 for r in rs)}, accel p95 <= 0.25 v_max in "
                   f"{sum(r['accel_p95_over_vmax'] <= 0.25 for r in rs)}, outer share <= 10 % in "
                   f"{sum(r['outer_share'] <= 0.10 for r in rs)}, no continuous violation in "
                   f"{sum(r['violations'] == 0 for r in rs)}; medians: reversals/100 {med['reversals_per_100']:.2f}, "
                   f"accel p95 {med['accel_p95_over_vmax']:.2f} v_max, outer share {100 * med['outer_share']:.0f} %, "
                   f"planning {med['planning_ms']:.0f} ms")
    return "\n".join(out)


def picture(scene: Scene, plan, path: Path, title: str) -> None:
    """The tour with the camera's path and, every few samples, where it looks."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.patches import Polygon as MPolygon

    from camtrack.render import BLOCK_COLOURS

    xmin, ymin, xmax, ymax = scene.bounds
    fig, ax = plt.subplots(figsize=(9, 9 * (ymax - ymin) / (xmax - xmin) + 0.8), dpi=110)
    for o in scene.obstacles:
        ax.add_patch(MPolygon(o.polygon, closed=True, fc=BLOCK_COLOURS[o.blocks], ec="#222", lw=0.4, alpha=0.8))
    g, c = plan.target, plan.camera
    ax.plot(g[:, 0], g[:, 1], "-", color="#d1495b", lw=1.6, label="guide")
    ax.plot(c[:, 0], c[:, 1], "-", color="#2e86ab", lw=1.2, label="camera")
    every = max(1, plan.n // 60)
    reach = 0.5 * float(np.median(c[:, 4]))
    for k in range(0, plan.n, every):
        hx, hy = math.cos(c[k, 2]), math.sin(c[k, 2])
        ax.plot([c[k, 0], c[k, 0] + reach * hx], [c[k, 1], c[k, 1] + reach * hy], "-", color="#3bb273", lw=0.8)
    ax.plot([], [], "-", color="#3bb273", lw=0.8, label="camera heading")
    ax.set_xlim(xmin, xmax)
    ax.set_ylim(ymin, ymax)
    ax.set_aspect("equal")
    ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.03), ncol=3, fontsize=8, frameon=False)
    s = plan.stats
    ax.set_title(f"{title}\nreversals/100 {s.reversals_per_100:.1f}, accel p95 {s.accel_p95:.2f}, "
                 f"guide in the outer fifth of the frame {100 * s.outer_share:.0f} % of the time", fontsize=9)
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)


def main(argv: list[str]) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenes", default="", help="comma-separated bundled scene names (default: all)")
    ap.add_argument("--no-pictures", action="store_true")
    args = ap.parse_args(argv)
    names = [s for s in args.scenes.split(",") if s] or sorted(bundled_scenes())
    camtrack.warm_up()  # the kernels loaded, so that the first row's time is its plan's
    rows = []
    for name in names:
        scene = bundled_scene(name)
        params, source = base_params(scene)
        for case in CASES:
            for config in CONFIGS:
                rows.append(row(scene, case, config, params, source))
                r = rows[-1]
                log(f"{name} {case} {config}: {r['status']} {r['planning_ms']:.0f} ms, {r['violations']} violations")
    OUT.mkdir(parents=True, exist_ok=True)
    # a few scenes are a look, not the table: they keep out of the full run's file
    out = OUT / ("quality.json" if not args.scenes else f"quality-{'-'.join(names)}.json")
    out.write_text(json.dumps({"rows": rows}, indent=1) + "\n", encoding="utf-8")
    print(table(rows))
    print()
    print(summary(rows))
    if not args.no_pictures:
        scene = bundled_scene("factory")
        params, _ = base_params(scene)
        for config, title in (("paper", "paper configuration (lazy view angle, grid path)"),
                              ("default", "default (smoothed motion, centred framing)")):
            plan = plan_tour(scene, weights=CASES["b-distance"], params=replace(params, **CONFIGS[config]),
                             planner=PLANNER[config] or DEFAULT_PLANNER)
            picture(scene, plan, DOCS / f"factory-{config}.png", f"factory tour, {title}")
        log(f"wrote {DOCS / 'factory-paper.png'} and {DOCS / 'factory-default.png'}")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
