"""The plan service: what the routes and the viewer do with plans, without HTTP.

:class:`PlanService` is the one place that

- loads a stored plan and its scene (:meth:`~PlanService.load`: replanning, the tour
  export and the viewer all read stored plans through it);
- plans a new tour from a raw request document (:meth:`~PlanService.create`) and replans a
  stored one mid-tour (:meth:`~PlanService.replan`), in stages, each timed
  (``camtrack_stage_seconds``): *parse* the request (an inline scene found by its content
  in the :class:`~app.prepared.SceneCache`, else parsed, validated and its names checked),
  apply the service's limits and estimate the search (``app/limits.py``: refused at once,
  before queueing); *queue* for a worker of the bounded pool; *prepare* the scene (once per
  scene: edge grids, prepared geometry), *search* under the deadline and the caller's
  cancellation, *store*; then publish ``plan_created`` on the event bus;
- saves plans (:meth:`~PlanService.save`), drafts with an expiry.

It raises the library's errors (:class:`camtrack.errors.FieldError` and its subclasses)
and the service's own (``app/errors.py``), never ``HTTPException``: the exception handlers
alone turn them into HTTP answers.
"""

from __future__ import annotations

import asyncio
import logging
import math
import secrets
import threading
import time
from dataclasses import dataclass
from dataclasses import replace as dc_replace
from datetime import datetime, timedelta
from typing import Any

import orjson

from app.catalog import SceneCatalog
from app.errors import ClientGone, PlanNotFound, PlanTimeout, SceneConflict, ServiceBusy
from app.events import EventBus
from app.limits import check_inline_scene, check_search_size, limit_params, scene_limits, size_limits
from app.logs import set_plan_id
from app.metrics import Metrics
from app.planning import PlanningPool
from app.prepared import CachedScene, SceneCache, content_key, prepare
from app.store import PlanRow, Store, dumps, utcnow
from app.text import check_scene_text
from camtrack.errors import FieldError, RequestError, prefixed
from camtrack.params import Params, Weights
from camtrack.plan import Plan
from camtrack.replan import replan
from camtrack.request import PlanRequest
from camtrack.scene import Scene, SceneError
from camtrack.scene.waypoints import parse_waypoints
from camtrack.termination import Termination

__all__ = ["PLAN_ID_PATTERN", "PlanService", "PlanOptions", "SavedPlan", "StoredPlan", "new_plan_id"]

log = logging.getLogger(__name__)
_INLINE = "\x00inline"  # the lookup key of an already parsed inline scene (never a real scene id)

#: A plan id: 12 url-safe characters (:func:`new_plan_id`).
PLAN_ID_PATTERN = r"^[A-Za-z0-9_-]{12}$"


def new_plan_id() -> str:
    return secrets.token_urlsafe(9)


@dataclass(frozen=True)
class StoredPlan:
    """A stored plan with its scene; ``scene`` is None when the plan names a catalogue
    scene that no longer exists."""

    row: PlanRow
    plan: Plan
    scene: Scene | None

    @property
    def id(self) -> str:
        return self.row.id

    @property
    def scene_id(self) -> str | None:
        return self.row.scene_id

    def require_scene(self) -> Scene:
        """The plan's scene, the very one it was planned on (replanning, the tour export).

        Raises :class:`SceneConflict` when the scene is gone or has changed since.
        """
        if self.scene is None:
            raise SceneConflict(f"the plan's scene {self.row.scene_id!r} no longer exists: cannot replan")
        if self.plan.scene_sha256 and self.scene.sha256 != self.plan.scene_sha256:
            raise SceneConflict(f"scene {self.row.scene_id!r} has changed since the plan was made: cannot replan")
        return self.scene


@dataclass(frozen=True)
class SavedPlan:
    """A plan just stored: its row's identity and its ``camtrack.plan/1`` document (JSON)."""

    id: str
    scene_id: str | None
    created_at: datetime
    parent_id: str | None
    doc: bytes
    expires_at: datetime | None = None


@dataclass(frozen=True)
class PlanOptions:
    """How a plan request is to be handled, besides its document.

    Attributes
    ----------
    source : str
        Who asked: the page's tab id, ``"api"`` or ``"viewer"`` (the event's ``source``).
    session : str or None
        The client's ``X-Camtrack-Session`` (the event's ``session``).
    draft : bool
        ``X-Camtrack-Draft: 1``: store the plan with an expiry (``draft_ttl_s``).
    cancel : threading.Event or None
        Set when the client has gone: the search stops and nothing is stored.
    started, finished : threading.Event or None
        Set by the service when the plan's worker starts it and when that worker is free
        again (the cancellation waits for it).
    """

    source: str = "api"
    session: str | None = None
    draft: bool = False
    cancel: threading.Event | None = None
    started: threading.Event | None = None
    finished: threading.Event | None = None


def _merged_params(plan: Plan, given: dict | None) -> Params:
    """The plan's params with ``given`` over them (a derived ``dp`` is derived again)."""
    base = plan.params_dict()
    if given:
        derived_dp = plan.params.dp is not None and math.isclose(plan.params.dp, plan.params.l_max * plan.params.dphi)
        if derived_dp and "dp" not in given and ({"l_max", "dphi_deg"} & set(given)):
            base["dp"] = None  # it was derived from l_max * dphi: derive it again
    return Params.from_dict({**base, **(given or {})})


def _merged_weights(plan: Plan, given: dict | None) -> Weights:
    """The plan's weights with ``given`` over them (checked by ``Weights.from_dict``)."""
    return Weights.from_dict({**plan.weights.to_dict(), **(given or {})})


def _timeout(plan: Plan) -> PlanTimeout:
    msg = plan.failure.message if plan.failure is not None else "the planning deadline passed"
    return PlanTimeout(f"{msg} (deadline {plan.stats.planning_ms:.0f} ms into planning)")


def _unfinished(plan: Plan) -> Exception | None:
    """The error for a plan that must not be stored: timed out or cancelled."""
    if plan.status == "timeout":
        return _timeout(plan)
    if plan.status == "cancelled":
        return ClientGone("the client disconnected: its plan was cancelled and not stored")
    return None


class PlanService:
    """Plans: load, create, replan, save; shared by the routes and the viewer.

    ``bus`` (optional) gets a ``plan_created`` event for every plan :meth:`create` and
    :meth:`replan` store; ``metrics`` (optional, else a private one) counts and times them.
    """

    def __init__(self, settings: Any, store: Store, catalog: SceneCatalog, pool: PlanningPool,
                 bus: EventBus | None = None, metrics: Metrics | None = None) -> None:
        self.settings, self.store, self.catalog, self.pool, self.bus = settings, store, catalog, pool, bus
        self.metrics = metrics or Metrics()
        self.scenes = SceneCache(settings.scene_cache_size,
                                 on_lookup=lambda result: self.metrics.scene_cache.labels(result).inc())

    # -- stored plans ------------------------------------------------------------------
    def row(self, plan_id: str) -> PlanRow:
        """The stored row (documents as JSON text); :class:`PlanNotFound` if there is none."""
        row = self.store.get_plan(plan_id)
        if row is None:
            raise PlanNotFound(plan_id)
        return row

    def load(self, plan_id: str) -> StoredPlan:
        """A stored plan, parsed, with its scene: the inline one it was made with (parsed once
        per content), or the catalogue's scene of its ``scene_id`` (None when that is gone)."""
        row = self.row(plan_id)
        plan = Plan.from_dict(orjson.loads(row.doc))
        if row.scene_doc is not None:
            scene = self.scenes.scene_of_doc(row.scene_doc)
        else:
            scene = self.catalog.get(row.scene_id) if row.scene_id else None
        return StoredPlan(row, plan, scene)

    def newest_plan_id(self) -> str | None:
        rows, _ = self.store.list_plans(scene_id=None, limit=1, offset=0)
        return rows[0].id if rows else None

    def delete(self, plan_id: str) -> None:
        if not self.store.delete_plan(plan_id):
            raise PlanNotFound(plan_id)

    def save(self, plan: Plan, *, scene_id: str | None, scene_json: str | None = None, parent_id: str | None = None,
             from_t: float | None = None, expires_at: datetime | None = None) -> SavedPlan:
        """Store ``plan`` under a new id in one transaction.

        ``scene_json``: the inline scene's document (JSON text) for plans not made on a
        catalogue scene; ``parent_id`` and ``from_t``: the plan it was replanned from, also
        recorded in the document as ``replanned_from``; ``expires_at``: a draft's expiry.
        """
        doc = plan.to_dict()
        if parent_id is not None:
            doc["replanned_from"] = {"plan_id": parent_id, "from_t": from_t}
        body = orjson.dumps(doc)
        row = PlanRow(id=new_plan_id(), scene_id=scene_id, created_at=utcnow(), status=plan.status,
                      planner=plan.planner, cost=float(plan.stats.cost), planning_ms=float(plan.stats.planning_ms),
                      n_samples=plan.n, parent_id=parent_id, doc=body.decode(), scene_doc=scene_json,
                      expires_at=expires_at)
        self.store.add_plan(row)
        return SavedPlan(row.id, scene_id, row.created_at, parent_id, body, expires_at)

    def publish(self, saved: SavedPlan, options: PlanOptions | str) -> None:
        """Announce a stored plan: ``plan_created`` ``{id, scene_id, source, session, draft, parent_id}``."""
        opts = options if isinstance(options, PlanOptions) else PlanOptions(source=options)
        if self.bus is not None:
            self.bus.publish("plan_created", id=saved.id, scene_id=saved.scene_id, source=opts.source[:64],
                             session=opts.session, draft=saved.expires_at is not None, parent_id=saved.parent_id)

    def purge(self) -> tuple[int, int]:
        """Delete expired drafts and plans past ``plan_retention_s``; ``(drafts, retained)``."""
        now = utcnow()
        keep = self.settings.plan_retention_s
        drafts, old = self.store.purge(now, older_than=None if keep is None else now - timedelta(seconds=keep))
        if drafts or old:
            self.metrics.plans_purged.labels("draft").inc(drafts)
            self.metrics.plans_purged.labels("retention").inc(old)
            log.info("purged %d expired drafts and %d plans past their retention", drafts, old,
                     extra={"event": "purge", "drafts": drafts, "retained": old})
        return drafts, old

    # -- stages ------------------------------------------------------------------------
    def _stage(self, name: str, since: float) -> None:
        self.metrics.stage_seconds.labels(name).observe(time.perf_counter() - since)

    def _inline(self, raw_scene: dict) -> CachedScene:
        """An inline scene: from the content cache, else parsed, validated, its names checked."""
        key = content_key(raw_scene)
        hit = self.scenes.get(key)
        if hit is not None:
            return hit
        try:
            scene = Scene.from_dict(raw_scene, limits=scene_limits(self.settings))
        except SceneError as e:
            raise RequestError(prefixed("scene", e.where), e.message) from None
        check_scene_text(scene, self.settings.max_name_chars, "scene")
        return self.scenes.put(key, CachedScene(scene, dumps(scene.to_dict())))

    def parse(self, raw: Any) -> tuple[PlanRequest, str | None]:
        """A raw plan request, parsed and within every limit (the search size estimated).

        Returns the request and, for an inline scene, its document (JSON text) to store
        with the plan. Raises the library's field errors and :class:`LimitError` (422).
        """
        check_inline_scene(raw, self.settings)
        inline = raw.get("scene") if isinstance(raw, dict) else None
        scene_json = None
        if isinstance(inline, dict) and raw.get("scene_id") is None:
            cached = self._inline(inline)
            doc = {k: v for k, v in raw.items() if k != "scene"} | {"scene_id": _INLINE}
            req = PlanRequest.from_dict(doc, scene_lookup=lambda sid: cached.scene if sid == _INLINE else None)
            req, scene_json = dc_replace(req, scene_id=None), cached.doc_json
        else:
            req = PlanRequest.from_dict(raw, scene_lookup=self.catalog.get)
        req = dc_replace(req, params=self._limited(req.params, raw.get("params")))
        self._estimate(req.scene, req.waypoints, req.params)
        return req, scene_json

    def _limited(self, params: Params, given: Any) -> Params:
        try:
            return limit_params(params, given, self.settings)
        except FieldError:
            self.metrics.rejections.labels("limit").inc()
            raise

    def _estimate(self, scene: Scene, waypoints: Any, params: Params) -> None:
        try:
            size = check_search_size(scene, waypoints, params, self.settings)
        except FieldError:
            self.metrics.rejections.labels("search_size").inc()
            raise
        self.metrics.search_nodes.observe(size.nodes)

    def _prepare(self, scene: Scene) -> None:
        t0 = time.perf_counter()
        prepare(scene)
        self._stage("prepare", t0)

    def _search(self, planner: str, run: Any) -> Plan:
        t0 = time.perf_counter()
        plan = run()
        self._stage("search", t0)
        self.metrics.plan_seconds.labels(planner, plan.status).observe(plan.stats.planning_ms / 1e3)
        err = _unfinished(plan)
        if err is not None:
            raise err
        return plan

    def _store(self, plan: Plan, options: PlanOptions, **where: Any) -> SavedPlan:
        t0 = time.perf_counter()
        expires = utcnow() + timedelta(seconds=self.settings.draft_ttl_s) if options.draft else None
        saved = self.save(plan, expires_at=expires, **where)
        self._stage("store", t0)
        self.metrics.plans.labels(plan.planner, plan.status, str(options.draft).lower()).inc()
        self.metrics.plan_samples.observe(plan.n)
        set_plan_id(saved.id)
        log.info("plan stored: %s, %d samples, %.1f ms", plan.status, plan.n, plan.stats.planning_ms,
                 extra={"event": "plan_stored", "status": plan.status, "planner": plan.planner,
                        "samples": plan.n, "planning_ms": round(plan.stats.planning_ms, 2), "draft": options.draft,
                        "parent_id": where.get("parent_id")})
        return saved

    async def _run(self, work: Any, options: PlanOptions) -> SavedPlan:
        queued = time.perf_counter()

        def on_start() -> None:
            self._stage("queue", queued)
            if options.started is not None:
                options.started.set()

        try:
            return await self.pool.run(work, cancel=options.cancel, on_start=on_start, finished=options.finished)
        except ServiceBusy as e:
            self.metrics.rejections.labels(e.reason).inc()
            raise
        except PlanTimeout:
            self.metrics.rejections.labels("timeout").inc()
            raise

    # -- planning ----------------------------------------------------------------------
    async def create(self, raw: Any, *, source: str = "api", options: PlanOptions | None = None) -> SavedPlan:
        """Plan the tour of a raw request document (the spec's plan request) and store it.

        An infeasible tour is stored too (it is a plan); a timed-out one is not
        (:class:`PlanTimeout`), nor a cancelled one (:class:`ClientGone`). A full pool raises
        :class:`ServiceBusy`; a request past a limit the library's field errors or
        :class:`LimitError`.
        """
        opts = options or PlanOptions(source=source)
        t0 = time.perf_counter()
        req, scene_json = await asyncio.to_thread(self.parse, raw)
        self._stage("parse", t0)

        def work(stop: Termination) -> SavedPlan:
            self._prepare(req.scene)
            plan = self._search(req.planner, lambda: req.run(deadline=stop, limits=size_limits(self.settings)))
            return self._store(plan, opts, scene_id=req.scene_id, scene_json=scene_json)

        saved = await self._run(work, opts)
        self.publish(saved, opts)
        return saved

    async def replan(self, plan_id: str, from_t: float, *, weights: dict | None = None, params: dict | None = None,
                     waypoints: Any = None, source: str = "api", options: PlanOptions | None = None) -> SavedPlan:
        """Replan a stored plan from ``from_t`` on and store the new plan (its child).

        ``weights`` and ``params`` (raw objects) merge over the plan's own and pass the
        same limits as a new plan's; ``waypoints`` (``[[x, y], ...]``), the waypoints still
        to visit. Raises :class:`PlanNotFound`, :class:`SceneConflict`, the library's field
        errors, :class:`LimitError`, :class:`ServiceBusy`, :class:`PlanTimeout` or
        :class:`ClientGone`.
        """
        opts = options or PlanOptions(source=source)
        t0 = time.perf_counter()
        stored = await asyncio.to_thread(self.load, plan_id)
        scene, plan, row = stored.require_scene(), stored.plan, stored.row
        new_weights = _merged_weights(plan, weights)
        new_params = self._limited(_merged_params(plan, params), params)
        wps = None if waypoints is None else parse_waypoints(waypoints, where="waypoints", min_count=1)
        self._estimate(scene, plan.waypoints if wps is None else wps, new_params)
        self._stage("parse", t0)

        def work(stop: Termination) -> SavedPlan:
            self._prepare(scene)
            new = self._search(plan.planner, lambda: replan(scene, plan, from_t, weights=new_weights,
                                                            params=new_params, waypoints=wps, deadline=stop))
            return self._store(new, opts, scene_id=row.scene_id, scene_json=row.scene_doc, parent_id=row.id,
                               from_t=from_t)

        saved = await self._run(work, opts)
        self.publish(saved, opts)
        return saved
