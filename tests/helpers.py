"""Shared builders for the tests: small scenes and target trajectories."""

from __future__ import annotations

import numpy as np

from camtrack import Scene
from camtrack.tracking import TargetTrajectory

PAPER_CASES = {
    "b-distance": {"time": 1000, "direction": 0, "distance": 100, "movement": 0},
    "c-direction": {"time": 1000, "direction": 100, "distance": 0, "movement": 0},
    "d-movement": {"time": 1000, "direction": 0, "distance": 0, "movement": 100},
}


def box(oid: str, x0: float, y0: float, x1: float, y1: float, blocks: str = "both") -> dict:
    return {"id": oid, "polygon": [[x0, y0], [x1, y0], [x1, y1], [x0, y1]], "blocks": blocks}


def scene(obstacles: list[dict], bounds=(0, 0, 128, 128), tour=None) -> Scene:
    doc = {"name": "test", "bounds": list(bounds), "obstacles": obstacles}
    if tour is not None:
        doc["tour"] = {"waypoints": tour}
    return Scene.from_dict(doc)


def straight_trajectory(n: int, *, start=(20.0, 64.0), heading=0.0, speed=1.0, dt=0.5) -> TargetTrajectory:
    t = np.arange(n) * dt
    d = np.array([np.cos(heading), np.sin(heading)])
    xy = np.asarray(start) + np.outer(t * speed, d)
    return TargetTrajectory(t, xy, np.full(n, heading))
