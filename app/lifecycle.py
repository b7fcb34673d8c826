"""What runs beside the requests, started and stopped by the application's lifespan.

- the event relay between instances (:class:`app.relay.PgRelay`, on PostgreSQL only);
- the purge of expired drafts and of plans past their retention, every
  ``purge_interval_s`` (:meth:`app.service.PlanService.purge`, in a thread);
- the preparation of the bundled scenes (edge grids, prepared geometry: what the first
  plan on each would otherwise pay for), in a thread, before the service answers;
- :func:`warm_routes`: the request models' validators, built by pydantic on their first use
  (~100 ms that the first plan request would otherwise wait), built at start-up instead.
"""

from __future__ import annotations

import asyncio
import contextlib
import logging
from typing import Any

from app.prepared import prepare

__all__ = ["Background", "warm_routes"]

log = logging.getLogger(__name__)


class Background:
    """The background work of one application (see the module docstring)."""

    def __init__(self, settings: Any, service: Any, events: Any, metrics: Any) -> None:
        self.settings, self.service, self.events, self.metrics = settings, service, events, metrics
        self.relay: Any = None
        self._tasks: list[asyncio.Task] = []

    async def start(self) -> None:
        if self.settings.is_postgres:
            from app.relay import PgRelay  # psycopg is only needed on PostgreSQL

            self.relay = PgRelay(str(self.settings.database_url), self.events.deliver_remote,
                                 on_relay=lambda what: self.metrics.events_relayed.labels(what).inc())
            await asyncio.to_thread(self.relay.start)
            self.events.attach_relay(self.relay)
        # before serving: a plan racing this preparation would wait for it on the GIL
        await asyncio.to_thread(self._prepare_bundled)
        self._tasks = [asyncio.create_task(self._purge_forever(), name="camtrack-purge")]

    async def stop(self) -> None:
        for t in self._tasks:
            t.cancel()
        for t in self._tasks:
            with contextlib.suppress(asyncio.CancelledError, Exception):
                await t
        if self.relay is not None:
            self.events.attach_relay(None)
            await asyncio.to_thread(self.relay.stop)

    async def _purge_forever(self) -> None:
        while True:
            try:
                await asyncio.to_thread(self.service.purge)
            except Exception:  # noqa: BLE001 - a database hiccup: try again next time
                log.exception("purging expired plans failed")
            await asyncio.sleep(self.settings.purge_interval_s)

    def _prepare_bundled(self) -> None:
        for scene in self.service.catalog.bundled.values():
            prepare(scene)


def warm_routes(app: Any) -> None:
    """Build, at start-up, what FastAPI and pydantic build on a route's first use: FastAPI
    prepares an included router's routes (their dependencies and validators, ~100 ms) the
    first time a request is matched against them, so match a path no route takes against
    every route once; then validate an empty body against every body model."""
    scope = {"type": "http", "method": "GET", "path": "/__camtrack_warm_up__", "raw_path": b"/__camtrack_warm_up__",
             "root_path": "", "query_string": b"", "headers": [], "app": app}
    for route in getattr(app.router, "routes", ()):
        with contextlib.suppress(Exception):
            route.matches(scope)
    for route in getattr(app, "routes", ()):
        field = getattr(route, "body_field", None)
        if field is not None:
            with contextlib.suppress(Exception):
                field.validate({}, {}, loc=("body",))
