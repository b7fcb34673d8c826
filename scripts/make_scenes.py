"""Write the bundled scenes in ``scenes/`` (deterministic; run from the project root).

    .venv/bin/python scripts/make_scenes.py

The two paper scenes reproduce the setting of Li & Yu's figures 3 and 4: a 128 x 128
workspace cluttered with obstacles, the guide moving sideways (a fixed heading across its
direction of travel), tours of 257 and 515 time steps at the default parameters
(dt = 0.5 s, guide speed 1 unit/s). Clutter is random (seeded) outside a corridor around
the guide's path, and a seed is kept only if all three of the paper's weighting cases plan
``ok`` and pass the exact validator.
"""

from __future__ import annotations

import json
import math
import sys
from pathlib import Path

import numpy as np
import shapely

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from camtrack import Params, Scene, Weights  # noqa: E402
from camtrack.planner import plan_tour  # noqa: E402
from camtrack.validate import validate_plan  # noqa: E402

CASES = {"b": Weights(1000, 0, 100, 0), "c": Weights(1000, 100, 0, 0), "d": Weights(1000, 0, 0, 100)}


def _fit_length(wps: list[list[float]], length: float, step: float = 0.5) -> list[list[float]]:
    """Move waypoints along their legs so every leg is a whole number of guide steps and
    the polyline is exactly ``length`` long (so the tour has ``length / step + 1`` samples)."""
    p = np.asarray(wps, float)
    for i in range(1, len(p)):
        d = p[i] - p[i - 1]
        leg = math.hypot(*d)
        done = float(np.hypot(*np.diff(p[: i], axis=0).T).sum()) if i > 1 else 0.0
        want = length - done if i == len(p) - 1 else round(leg / step) * step
        p[i] = p[i - 1] + d / leg * want
    return p.tolist()


def _clutter(rng, path: shapely.LineString, n: int, corridor: float, bounds=(0, 0, 128, 128)):
    keep_out = path.buffer(corridor)
    obs = []
    tries = 0
    while len(obs) < n and tries < 20000:
        tries += 1
        x, y = rng.uniform(bounds[0] + 2, bounds[2] - 2), rng.uniform(bounds[1] + 2, bounds[3] - 2)
        kind = rng.integers(3)
        if kind == 0:
            w, h = rng.uniform(2, 7, 2)
            g = shapely.box(x - w / 2, y - h / 2, x + w / 2, y + h / 2)
        elif kind == 1:
            r = rng.uniform(1.5, 4)
            m = int(rng.integers(5, 9))
            a = np.sort(rng.uniform(0, 2 * math.pi, m))
            rr = r * rng.uniform(0.6, 1.0, m)
            g = shapely.Polygon(np.column_stack([x + rr * np.cos(a), y + rr * np.sin(a)]))
        else:
            ang = rng.uniform(0, math.pi)
            L, W = rng.uniform(5, 12), rng.uniform(0.8, 1.6)
            c, s = math.cos(ang), math.sin(ang)
            pts = [(-L / 2, -W / 2), (L / 2, -W / 2), (L / 2, W / 2), (-L / 2, W / 2)]
            g = shapely.Polygon([(x + c * u - s * v, y + s * u + c * v) for u, v in pts])
        if not g.is_valid or g.intersects(keep_out) or not shapely.box(*bounds).buffer(-1).contains(g):
            continue
        if any(g.distance(o) < 1.5 for o in obs):
            continue
        obs.append(g)
    return obs


def _poly(g: shapely.Polygon) -> list[list[float]]:
    return np.asarray(g.exterior.coords)[:-1].round(4).tolist()


def _check(doc: dict) -> bool:
    scene = Scene.from_dict(doc)
    for name, w in CASES.items():
        plan = plan_tour(scene, weights=w)
        rep = validate_plan(scene, plan)
        if plan.status != "ok" or not rep.ok:
            print(f"  case {name}: {plan.status} {plan.failure.message if plan.failure else rep.summary()[:200]}")
            return False
    return True


def paper_scene(name: str, desc: str, wps: list[list[float]], length: float, n_obs: int, seed0: int) -> dict:
    wps = _fit_length(wps, length)
    path = shapely.LineString(wps)
    for seed in range(seed0, seed0 + 50):
        rng = np.random.default_rng(seed)
        obs = _clutter(rng, path, n_obs, corridor=9.0)
        doc = {
            "schema": "camtrack.scene/1", "name": name, "units": "unit", "description": desc,
            "bounds": [0, 0, 128, 128],
            "obstacles": [{"id": f"o{i + 1}", "polygon": _poly(g), "blocks": "both", "height": 2.5}
                          for i, g in enumerate(obs)],
            "tour": {"waypoints": wps, "heading_deg": 90.0},
        }
        print(f"{name}: seed {seed}, {len(obs)} obstacles")
        if _check(doc):
            return doc
    raise SystemExit(f"no feasible seed for {name}")


def main() -> None:
    out = ROOT / "scenes"
    out.mkdir(exist_ok=True)
    docs = {
        "paper-fig3": paper_scene(
            "Paper figure 3", "The setting of Li & Yu's figure 3: 128 x 128 clutter, the guide walks sideways, 257 steps.",
            [[4, 78], [40, 66], [80, 80], [124, 70]], 128.0, 60, 300),
        "paper-fig4": paper_scene(
            "Paper figure 4", "The setting of Li & Yu's figure 4: 128 x 128 clutter, a longer sideways tour, 515 steps.",
            [[6, 104], [64, 114], [118, 100], [96, 70], [30, 80], [12, 110]], 257.0, 70, 400),
    }
    for sid, doc in docs.items():
        (out / f"{sid}.json").write_text(json.dumps(doc, indent=1) + "\n")
        print("wrote", sid)


if __name__ == "__main__":
    main()
