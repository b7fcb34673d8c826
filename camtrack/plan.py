"""The plan: ``camtrack.plan/1`` documents, their status, statistics and failure report."""

from __future__ import annotations

import csv
import io
import math
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np

from camtrack.errors import PlanError
from camtrack.params import Params, Weights
from camtrack.tracking.result import STATUSES, SearchFailure

__all__ = ["INTERPOLATIONS", "PLAN_SCHEMA", "STATUSES", "Plan", "PlanError", "PlanStats"]

PLAN_SCHEMA = "camtrack.plan/1"
#: How a plan moves between its samples (see :class:`Plan`).
INTERPOLATIONS = ("linear",)
CSV_COLUMNS = ("t", "target_x", "target_y", "target_theta", "camera_x", "camera_y", "camera_heading",
               "camera_phi", "camera_l", "camera_view_angle")


@dataclass(frozen=True)
class PlanStats:
    """Figures of one planning run (times in milliseconds).

    The motion's quality figures (``accel_max`` .. ``outer_share``) are
    :func:`camtrack.quality.motion_quality`'s; documents without them read as 0.
    """

    planning_ms: float = 0.0
    guide_ms: float = 0.0
    tracking_ms: float = 0.0
    postprocess_ms: float = 0.0
    expanded: int = 0
    generated: int = 0
    cost: float = 0.0
    camera_path_length: float = 0.0
    max_camera_speed: float = 0.0
    legality: str = "on_the_fly"
    legality_evaluated: int = 0
    smoothed_segments: int = 0
    beam_widenings: int = 0
    accel_max: float = 0.0
    accel_p95: float = 0.0
    accel_over_limit: int = 0
    omega_max_deg: float = 0.0
    reversals_per_100: float = 0.0
    outer_share: float = 0.0
    smoothed_samples: int = 0
    framing_limited_steps: int = 0
    proof_rounds: int = 0
    forbidden_moves: int = 0

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)


@dataclass(frozen=True, eq=False)
class Plan:
    """A planned tour: guide and camera samples evenly spaced in time.

    Attributes
    ----------
    status : {"ok", "infeasible", "timeout", "cancelled"}
    planner : {"beam", "bfp", "optimal"}
    scene_name, scene_sha256 : str
    waypoints : ndarray, shape (k, 2)
    weights : Weights
    params : Params
        Resolved (``dt`` and ``dp`` filled in).
    t : ndarray, shape (N,)
    target : ndarray, shape (N, 3)
        Guide x, y, theta.
    camera : ndarray, shape (N, 6)
        Camera x, y, heading, phi, l, view_angle.
    stats : PlanStats
    failure : SearchFailure or None
    interpolation : {"linear"}
        How the tour moves between samples: ``"linear"``, guide and camera positions
        linear in time, headings along the shorter arc.
    fitted : tuple of dict
        The defaulted parameters fitted to the tour (:meth:`camtrack.PlanRequest.run`), each
        ``{"param", "default", "value", "unit", "message"}``; empty when none was.
    """

    status: str
    planner: str
    scene_name: str
    scene_sha256: str
    waypoints: np.ndarray
    weights: Weights
    params: Params
    t: np.ndarray
    target: np.ndarray
    camera: np.ndarray
    stats: PlanStats
    failure: SearchFailure | None = None
    interpolation: str = "linear"
    fitted: tuple[dict[str, Any], ...] = ()

    @property
    def ok(self) -> bool:
        return self.status == "ok"

    @property
    def n(self) -> int:
        return len(self.t)

    # -- documents ---------------------------------------------------------------
    def params_dict(self) -> dict[str, Any]:
        d = self.params.to_dict()
        d["fov_half_angle_deg"] = self.params.fov_half_angle_deg
        return d

    def to_dict(self) -> dict[str, Any]:
        """The ``camtrack.plan/1`` document."""
        t = self.t.tolist()
        tg = self.target.tolist()
        cm = self.camera.tolist()
        samples = [
            {"t": t[k],
             "target": {"x": g[0], "y": g[1], "theta": g[2]},
             "camera": {"x": c[0], "y": c[1], "heading": c[2], "phi": c[3], "l": c[4], "view_angle": c[5]}}
            for k, (g, c) in enumerate(zip(tg, cm))
        ]
        doc = {
            "schema": PLAN_SCHEMA,
            "status": self.status,
            "planner": self.planner,
            "interpolation": self.interpolation,
            "scene": {"name": self.scene_name, "sha256": self.scene_sha256},
            "waypoints": self.waypoints.tolist(),
            "weights": self.weights.to_dict(),
            "params": self.params_dict(),
            "samples": samples,
            "stats": self.stats.to_dict(),
            "failure": None if self.failure is None else self.failure.to_dict(),
        }
        if self.fitted:
            doc["fitted"] = [dict(f) for f in self.fitted]
        return doc

    def to_csv(self) -> str:
        """One row per sample: t, target x/y/theta, camera x/y/heading/phi/l/view_angle."""
        buf = io.StringIO()
        w = csv.writer(buf, lineterminator="\n")
        w.writerow(CSV_COLUMNS)
        rows = np.column_stack([self.t, self.target, self.camera]) if self.n else np.zeros((0, 10))
        for r in rows.tolist():
            w.writerow([repr(v) for v in r])
        return buf.getvalue()

    @classmethod
    def from_dict(cls, doc: Any) -> Plan:
        """Read a ``camtrack.plan/1`` document (as written by :meth:`to_dict`)."""
        if not isinstance(doc, dict):
            raise PlanError("", "a plan document must be a JSON object")
        if doc.get("schema") != PLAN_SCHEMA:
            raise PlanError("schema", f"expected {PLAN_SCHEMA!r}, got {doc.get('schema')!r}")
        status = doc.get("status")
        if status not in STATUSES:
            raise PlanError("status", f"must be one of {', '.join(STATUSES)}, got {status!r}")
        params_doc = dict(doc.get("params") or {})
        params = Params.from_dict(params_doc)
        weights = Weights.from_dict(doc.get("weights"), bounded=False)
        samples = doc.get("samples")
        if not isinstance(samples, list):
            raise PlanError("samples", "must be a list")
        n = len(samples)
        t = np.empty(n)
        target = np.empty((n, 3))
        camera = np.empty((n, 6))
        for k, s in enumerate(samples):
            try:
                t[k] = _num(s["t"])
                g, c = s["target"], s["camera"]
                target[k] = [_num(g["x"]), _num(g["y"]), _num(g["theta"])]
                camera[k] = [_num(c[f]) for f in ("x", "y", "heading", "phi", "l", "view_angle")]
            except (KeyError, TypeError, ValueError) as e:
                raise PlanError(f"samples[{k}]", f"malformed sample ({e})") from None
        sc = doc.get("scene") or {}
        wps = np.asarray(doc.get("waypoints") or [], dtype=float).reshape(-1, 2)
        st = doc.get("stats") or {}
        known = set(PlanStats.__dataclass_fields__)
        stats = PlanStats(**{k: v for k, v in st.items() if k in known})
        f = doc.get("failure")
        failure = None
        if isinstance(f, dict):
            sug = f.get("suggestion")
            failure = SearchFailure(int(f.get("time_index", 0)), float(f.get("t", 0.0)),
                                    dict(f.get("reasons") or {}), str(f.get("message", "")),
                                    dict(sug) if isinstance(sug, dict) else None)
        interpolation = doc.get("interpolation", "linear")
        if interpolation not in INTERPOLATIONS:
            raise PlanError("interpolation", f"must be one of {', '.join(INTERPOLATIONS)}, got {interpolation!r}")
        return cls(status, str(doc.get("planner", "bfp")), str(sc.get("name", "")), str(sc.get("sha256", "")),
                   wps, weights, params, t, target, camera, stats, failure, interpolation,
                   _fitted(doc.get("fitted")))


def _fitted(value: Any) -> tuple[dict[str, Any], ...]:
    """A plan document's ``fitted`` list (absent: none), each entry checked."""
    if value is None:
        return ()
    if not isinstance(value, list):
        raise PlanError("fitted", "must be a list")
    out = []
    for k, f in enumerate(value):
        try:
            unit = f.get("unit")
            if not (isinstance(f["param"], str) and isinstance(f["message"], str) and (unit is None or isinstance(unit, str))):
                raise ValueError("param and message must be strings, unit a string or null")
            out.append({"param": f["param"], "default": _num(f["default"]), "value": _num(f["value"]), "unit": unit,
                        "message": f["message"]})
        except (AttributeError, KeyError, TypeError, ValueError) as e:
            raise PlanError(f"fitted[{k}]", f"malformed entry ({e})") from None
    return tuple(out)


def _num(v: Any) -> float:
    if isinstance(v, bool) or not isinstance(v, (int, float)):
        raise ValueError(f"expected a number, got {v!r}")
    f = float(v)
    if not math.isfinite(f):
        raise ValueError(f"non-finite number {v!r}")
    return f
