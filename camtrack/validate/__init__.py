"""The exact plan validator: every check the spec lists for an ``ok`` plan, at the samples
and at every instant between them.

It works on the polygon geometry of each obstacle (shapely, no raster), independently of
the planner's own legality code, and names the sample or interval, the instant, the check
and the obstacle of every violation. The tests, ``camtrack validate`` and the planners'
repair step (:func:`interval_violations`) use it.

Modules: :mod:`~camtrack.validate.report` (the answers), :mod:`~camtrack.validate.samples`
(checks at the samples), :mod:`~camtrack.validate.motion` (the interpolated motion and its
closed-form checks), :mod:`~camtrack.validate.cone` (the visibility cone between samples:
enclosure and bisection, with the proof) and :mod:`~camtrack.validate.core` (the entry
points).
"""

from camtrack.validate.cone import CONE_DEPTH, CONE_PIECES, CONE_TOL
from camtrack.validate.core import interval_violations, limits_violations, validate_plan
from camtrack.validate.report import ValidationReport, Violation

__all__ = ["CONE_DEPTH", "CONE_PIECES", "CONE_TOL", "ValidationReport", "Violation", "interval_violations",
           "limits_violations", "validate_plan"]
