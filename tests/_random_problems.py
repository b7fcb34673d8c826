"""Random small tracking problems shared by the legality-table and optimal-planner tests."""

from __future__ import annotations

import numpy as np

from camtrack.params import Params
from camtrack.scene import Scene
from camtrack.tracking import TargetTrajectory

SMALL = Params(l_min=4.0, l0=8.0, l_max=16.0, dphi_deg=9.0, phi_range_deg=180.0, v_max=4.0, dt=0.5,
               must_see_width=1.0, camera_radius=0.4)


def random_problem(seed: int, *, n_obstacles: int = 6, n_steps: int = 30, blocks_mix: bool = True,
                   size: float = 60.0) -> tuple[Scene, TargetTrajectory]:
    """A scene of random rectangles and triangles and a straight, turning target path."""
    rng = np.random.default_rng(seed)
    obstacles = []
    for q in range(n_obstacles):
        c = rng.uniform(5, size - 5, 2)
        if rng.random() < 0.6:
            w, h = rng.uniform(1, 6, 2)
            poly = [[c[0] - w, c[1] - h], [c[0] + w, c[1] - h], [c[0] + w, c[1] + h], [c[0] - w, c[1] + h]]
        else:
            a = np.sort(rng.uniform(0, 2 * np.pi, 3))
            r = rng.uniform(1, 5, 3)
            poly = np.column_stack([c[0] + r * np.cos(a), c[1] + r * np.sin(a)]).tolist()
        pa = np.clip(np.asarray(poly, dtype=float), 0.0, size)
        x, y = pa[:, 0], pa[:, 1]
        if abs(np.dot(x, np.roll(y, -1)) - np.dot(y, np.roll(x, -1))) < 1.0:  # degenerate after clipping
            continue
        poly = pa.tolist()
        blocks = str(rng.choice(["both", "motion", "view"])) if blocks_mix else "both"
        obstacles.append({"id": f"o{q}", "polygon": poly, "blocks": blocks})
    scene = Scene.from_dict({"schema": "camtrack.scene/1", "name": f"random-{seed}", "bounds": [0, 0, size, size],
                             "obstacles": obstacles})
    p0 = rng.uniform(15, size - 15, 2)
    heading = rng.uniform(-np.pi, np.pi)
    turn = rng.uniform(-0.05, 0.05)
    theta = heading + turn * np.arange(n_steps)
    step = 0.5 * rng.uniform(0.3, 1.0)
    xy = p0 + np.cumsum(np.column_stack([np.cos(theta), np.sin(theta)]) * step, axis=0) - step * np.array(
        [np.cos(theta[0]), np.sin(theta[0])])
    t = 0.5 * np.arange(n_steps)
    return scene, TargetTrajectory(t, xy, theta)
