"""The service's numbers, in Prometheus' text format at ``GET /metrics`` (prometheus-client).

One :class:`Metrics` per application (its own registry, so several apps in one process,
as in the tests, do not collide). Names (all prefixed ``camtrack_``):

- ``plan_seconds{planner,status}``: the library's planning time of each plan (histogram);
- ``stage_seconds{stage}``: where a plan request's time goes: ``parse`` (request and
  scene, or the content-hash cache), ``queue`` (waiting for a worker), ``prepare`` (the
  scene's prepared geometry and edge grids, once per scene), ``search`` (the library's
  plan), ``store`` (the database write);
- ``plan_samples`` and ``search_nodes``: plan sizes (samples) and estimated search sizes;
- ``plans_total{planner,status,draft}``, ``rejections_total{reason}``
  (``queue_full``, ``queue_wait``, ``search_size``, ``limit``, ``timeout``),
  ``cancellations_total`` and ``cancel_seconds`` (a client's disconnect seen to its worker
  free again);
- ``queue_depth``, ``planning_busy``, ``planning_workers`` (gauges read at scrape time);
- ``http_requests_total{method,route,status}`` and ``http_request_seconds{method,route}``;
- ``events_published_total{type}``, ``events_relayed_total{direction}`` (PostgreSQL
  ``NOTIFY``), ``scene_cache_total{result}`` (``hit`` / ``miss``), ``plans_purged_total{why}``.
"""

from __future__ import annotations

from collections.abc import Callable

from prometheus_client import CONTENT_TYPE_LATEST, CollectorRegistry, Counter, Gauge, Histogram, generate_latest

__all__ = ["CONTENT_TYPE", "Metrics"]

CONTENT_TYPE = CONTENT_TYPE_LATEST
_SECONDS = (0.001, 0.0025, 0.005, 0.01, 0.025, 0.05, 0.1, 0.25, 0.5, 1.0, 2.5, 5.0, 10.0, 30.0)
_SIZES = (10, 30, 100, 300, 1_000, 3_000, 10_000, 30_000, 100_000)
_NODES = (1e4, 1e5, 1e6, 3e6, 1e7, 3e7, 1e8)


class Metrics:
    """The application's metrics and their registry."""

    def __init__(self) -> None:
        r = self.registry = CollectorRegistry(auto_describe=True)
        p = "camtrack_"
        self.plan_seconds = Histogram(p + "plan_seconds", "Planning time of a plan (library), seconds",
                                      ["planner", "status"], buckets=_SECONDS, registry=r)
        self.stage_seconds = Histogram(p + "stage_seconds", "Time of one stage of a plan request, seconds",
                                       ["stage"], buckets=_SECONDS, registry=r)
        self.plan_samples = Histogram(p + "plan_samples", "Samples of a stored plan", buckets=_SIZES, registry=r)
        self.search_nodes = Histogram(p + "search_nodes", "Estimated (t, phi, l) configurations of a search",
                                      buckets=_NODES, registry=r)
        self.plans = Counter(p + "plans", "Plans stored", ["planner", "status", "draft"], registry=r)
        self.rejections = Counter(p + "rejections", "Plan requests refused, by reason", ["reason"], registry=r)
        self.cancellations = Counter(p + "cancellations", "Plans cancelled by a client's disconnect", registry=r)
        self.cancel_seconds = Histogram(p + "cancel_seconds", "From a client's disconnect seen to its worker free",
                                        buckets=(0.001, 0.0025, 0.005, 0.01, 0.025, 0.05, 0.1, 0.25, 1.0),
                                        registry=r)
        self.queue_depth = Gauge(p + "queue_depth", "Plans waiting for a worker", registry=r)
        self.planning_busy = Gauge(p + "planning_busy", "Planning workers at work", registry=r)
        self.planning_workers = Gauge(p + "planning_workers", "Planning workers", registry=r)
        self.http_requests = Counter(p + "http_requests", "HTTP requests answered", ["method", "route", "status"],
                                     registry=r)
        self.http_seconds = Histogram(p + "http_request_seconds", "HTTP request latency, seconds",
                                      ["method", "route"], buckets=_SECONDS, registry=r)
        self.events_published = Counter(p + "events_published", "Events published on the bus", ["type"], registry=r)
        self.events_relayed = Counter(p + "events_relayed", "Events sent to / received from other instances",
                                      ["direction"], registry=r)
        self.scene_cache = Counter(p + "scene_cache", "Inline scene look-ups by content hash", ["result"], registry=r)
        self.plans_purged = Counter(p + "plans_purged", "Plans deleted by the purge", ["why"], registry=r)

    def watch_pool(self, queued: Callable[[], int], busy: Callable[[], int], workers: int) -> None:
        """Read the pool's queue depth and busy workers at every scrape."""
        self.queue_depth.set_function(queued)
        self.planning_busy.set_function(busy)
        self.planning_workers.set(workers)

    def render(self) -> bytes:
        """The registry in Prometheus' text exposition format."""
        return generate_latest(self.registry)
