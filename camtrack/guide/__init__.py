"""The tour guide's path (the paper's "path planning module ... for the target", section 4):
a collision-free route through the waypoints (:mod:`~camtrack.guide.route`, on the A* of
:mod:`~camtrack.guide.gridsearch`), sampled in time with headings
(:mod:`~camtrack.guide.timing`), by :func:`plan_guide` (:mod:`~camtrack.guide.plan`)."""

from camtrack.errors import GuideError
from camtrack.guide.gridsearch import GridPath, GridSearchError, NoPathError, SearchTimeout, astar_grid
from camtrack.guide.plan import GuidePath, plan_guide
from camtrack.guide.route import segments_clear

__all__ = ["GridPath", "GridSearchError", "GuideError", "GuidePath", "NoPathError", "SearchTimeout", "astar_grid",
           "plan_guide", "segments_clear"]
