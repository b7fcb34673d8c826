"""The tour guide's path (the paper's "path planning module ... for the target", section 4):
a collision-free route through the waypoints (:mod:`~camtrack.guide.route`: straight legs,
shortest paths on a visibility graph of the grown obstacles' corners in
:mod:`~camtrack.guide.search`, the blocking passage named by :mod:`~camtrack.guide.passage`,
on the per-scene index of :mod:`~camtrack.guide.index`), sampled in time with headings, at
constant speed (:mod:`~camtrack.guide.timing`) or walked from stop to stop within
``guide_accel`` (:mod:`~camtrack.guide.walk`), by :func:`plan_guide` (:mod:`~camtrack.guide.plan`)."""

from camtrack.errors import GuideError
from camtrack.guide.index import segments_clear
from camtrack.guide.plan import GuidePath, plan_guide
from camtrack.guide.search import SearchTimeout

__all__ = ["GuideError", "GuidePath", "SearchTimeout", "plan_guide", "segments_clear"]
