"""What each planning parameter and cost weight means: unit, description and range (plain
data, read by the pydantic documents of :mod:`camtrack.documents`, the JSON Schemas, the
CLI's ``scenes --defaults`` and the page's controls through :mod:`camtrack.specs`)."""

from __future__ import annotations

from typing import Any

__all__ = ["PARAM_FIELDS", "WEIGHT_FIELDS"]

#: Per :class:`~camtrack.params.Params` field: (unit or None, description, constraints).
PARAM_FIELDS: dict[str, tuple[str | None, str, dict[str, Any]]] = {
    "dt": ("s", "Time between samples; null derives it from the speed bound, dt = dp / v_max.", {"gt": 0}),
    "guide_speed": ("scene units/s", "The guide's walking speed: consecutive guide samples are at most "
                                     "guide_speed * dt apart.", {"gt": 0}),
    "guide_radius": ("scene units", "Radius of the guide's disc: waypoints and the guide's path keep this "
                                    "clearance from every obstacle and from the edge of the bounds.", {"ge": 0}),
    "camera_radius": ("scene units", "Radius of the camera's disc, kept inside the bounds and clear of every "
                                     "motion-blocking obstacle.", {"ge": 0}),
    "v_max": ("scene units/s", "The camera's maximal world-frame speed: it moves at most v_max * dt between "
                               "consecutive samples.", {"gt": 0}),
    "must_see_width": ("scene units", "Width of the visibility cone's base, centred on the guide: the part of "
                                      "the guide that must stay visible.", {"gt": 0}),
    "fov_half_angle_deg": ("deg", "Half the camera's view cone: |view_angle| <= fov_half_angle.",
                           {"gt": 0, "lt": 90}),
    "l_min": ("scene units", "Smallest view distance l (needs l_min <= l0 <= l_max and l_min < l_max).",
              {"ge": 0}),
    "l0": ("scene units", "Preferred view distance: the distance term f3 is 0 there.", {}),
    "l_max": ("scene units", "Largest view distance l.", {"gt": 0}),
    "phi0_deg": ("deg", "Preferred tracking direction (0: right behind the guide): the direction term f2 is 0 "
                        "there.", {"ge": -180, "le": 180}),
    "phi_range_deg": ("deg", "Full range of allowed tracking directions, centred on phi0: |phi - phi0| <= "
                             "phi_range / 2.", {"ge": 0, "le": 360}),
    "dphi_deg": ("deg", "Rotational increment of the search grid in phi.", {"gt": 0, "le": 90}),
    "dp": ("scene units", "Maximal transition increment of the search grid (a grid step in l is at most dp); "
                          "null derives it, dp = l_max * dphi (dphi in radians).", {"gt": 0}),
    "grid": ("cells", "Workspace grid [columns, rows] of the guide's old A* path search; still accepted and "
                      "checked, unused since the guide plans on the exact polygons.", {}),
    "waypoint_tolerance": ("scene units", "The guide must pass within this distance of every waypoint, in order.",
                           {"gt": 0}),
    "max_turn_rate_deg": ("deg/s", "Largest rate of change of the guide's heading when the heading follows its "
                                   "path.", {"gt": 0}),
    "guide_heading_deg": ("deg", "A fixed world heading for the guide (it walks sideways, as in the paper's "
                                 "figures); null lets the heading follow the path.", {}),
    "guide_accel": ("scene units/s^2", "The guide's largest acceleration: it walks as a person does, from rest, "
                                       "rounding the corners within its clearance and slowing for them, at rest at "
                                       "every waypoint; null (the paper's) walks at guide_speed throughout, turning "
                                       "at the route's vertices. Metric maps default to 0.5 m/s^2.", {"gt": 0}),
    "queue": (None, "BFP's OPEN list: two_level (the paper's: one bucket per time step, deepest first; the time "
                    "weight cannot change the order) or single (one heap on the full cost f; the time weight "
                    "trades speed for viewing quality).", {}),
    "smoothing": (None, "Run the smoothing pass on a complete (ok) path.", {}),
    "legality": (None, "How BFP evaluates legality: auto (= on_the_fly), on_the_fly or table; both give the same "
                       "plan. The optimal and beam planners always tabulate.", {}),
    "max_steps": ("steps", "Largest number of time steps of a tour; a longer guide path is refused.",
                  {"ge": 2, "le": 1_000_000}),
    "smooth_motion": (None, "Smooth the camera's position after the search: a Gaussian-filtered trajectory "
                            "within a_max, blended back to the search's path wherever the exact checks at every "
                            "instant need it (false: the search's grid path, as in the paper).", {}),
    "a_max": ("scene units/s^2", "The camera's acceleration bound for smooth_motion; null means v_max / 4 per "
                                 "second. A tight passage may force more (stats.accel_over_limit).", {"gt": 0}),
    "framing": (None, "How the camera turns: centred (holds the guide at frame_offset_deg, with a dead zone and "
                      "damped rotation within omega_max_deg and alpha_max_deg; the view cone always wins) or lazy "
                      "(the paper's: turns only when the guide would leave the view cone).", {}),
    "frame_offset_deg": ("deg", "Where centred framing holds the guide: its angle from the frame's centre, "
                                "counter-clockwise positive (bearing - heading = -view_angle); 0 is the centre. "
                                "Must be within +-fov_half_angle_deg.", {}),
    "dead_zone_deg": ("deg", "Half-width of centred framing's dead zone around frame_offset_deg: the camera does "
                             "not turn while the guide stays inside it (at most half the room the cone leaves beside the "
                             "offset is used).", {"ge": 0, "le": 90}),
    "omega_max_deg": ("deg/s", "The camera's largest angular speed under centred framing (the view cone wins "
                               "where it must: stats.framing_limited_steps).", {"gt": 0}),
    "alpha_max_deg": ("deg/s^2", "The camera's largest angular acceleration under centred framing.", {"gt": 0}),
}
#: Per :class:`~camtrack.params.Weights` field: its description (weights have no unit).
WEIGHT_FIELDS: dict[str, str] = {
    "time": "Weight of f1, the time to go. It orders BFP's search only (not part of a plan's cost); with queue "
            "two_level it cannot change the order, and the beam and optimal planners minimise the cost without it.",
    "direction": "Weight of f2: the tracking direction's distance from phi0.",
    "distance": "Weight of f3: the view distance's distance from l0.",
    "movement": "Weight of f4: the camera's world-frame movement per step.",
}
