"""The plan as CSV for spreadsheets: units in the header, degree columns beside radians."""

from __future__ import annotations

import csv
import io
import math

import numpy as np

from camtrack.plan import Plan

__all__ = ["csv_header", "plan_csv"]

#: (column, unit) in order; ``None`` marks a scene-unit length; ``_deg`` columns are derived.
_COLUMNS = (("t", "s"), ("target_x", None), ("target_y", None), ("target_theta", "rad"), ("target_theta_deg", "deg"),
            ("camera_x", None), ("camera_y", None), ("camera_heading", "rad"), ("camera_heading_deg", "deg"),
            ("camera_phi", "rad"), ("camera_phi_deg", "deg"), ("camera_l", None),
            ("camera_view_angle", "rad"), ("camera_view_angle_deg", "deg"))


def csv_header(units: str) -> list[str]:
    """``["t [s]", "target_x [m]", ..., "target_theta [rad]", "target_theta_deg [deg]", ...]``."""
    unit = (units or "units").strip() or "units"
    return [f"{name} [{u or unit}]" for name, u in _COLUMNS]


def plan_csv(plan: Plan, units: str) -> str:
    """One header row (with units), then one row per sample; numbers in full precision."""
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(csv_header(units))
    if plan.n:
        g, c = plan.target, plan.camera
        deg = np.degrees
        cols = [plan.t, g[:, 0], g[:, 1], g[:, 2], deg(g[:, 2]), c[:, 0], c[:, 1], c[:, 2], deg(c[:, 2]),
                c[:, 3], deg(c[:, 3]), c[:, 4], c[:, 5], deg(c[:, 5])]
        for row in np.column_stack(cols).tolist():
            w.writerow([repr(v) if math.isfinite(v) else "" for v in row])
    return buf.getvalue()
