"""The plan service: what the routes and the viewer do with plans, without HTTP.

:class:`PlanService` is the one place that

- loads a stored plan and its scene (:meth:`~PlanService.load`: replanning, the tour
  export and the viewer all read stored plans through it);
- plans a new tour from a raw request document (:meth:`~PlanService.create`) and replans a
  stored one mid-tour (:meth:`~PlanService.replan`): parse, apply the service's limits
  (``app/limits.py``), run in the bounded planning pool under its deadline, save, publish
  ``plan_created`` on the event bus;
- saves plans (:meth:`~PlanService.save`).

It raises the library's errors (:class:`camtrack.errors.FieldError` and its subclasses)
and the service's own (``app/errors.py``), never ``HTTPException``: the exception handlers
alone turn them into HTTP answers.
"""

from __future__ import annotations

import math
import secrets
from dataclasses import dataclass
from dataclasses import replace as dc_replace
from datetime import datetime
from typing import Any

import orjson

from app.catalog import SceneCatalog
from app.errors import PlanNotFound, PlanTimeout, SceneConflict
from app.events import EventBus
from app.limits import check_inline_scene, limit_params
from app.planning import PlanningPool
from app.store import PlanRow, Store, dumps, utcnow
from camtrack.params import Params, Weights
from camtrack.plan import Plan
from camtrack.replan import replan
from camtrack.request import PlanRequest
from camtrack.scene import Scene
from camtrack.scene.waypoints import parse_waypoints

__all__ = ["PLAN_ID_PATTERN", "PlanService", "SavedPlan", "StoredPlan", "new_plan_id"]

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


class PlanService:
    """Plans: load, create, replan, save; shared by the routes and the viewer.

    ``bus`` (optional) gets a ``plan_created`` event for every plan :meth:`create` and
    :meth:`replan` store, with the caller's ``source``.
    """

    def __init__(self, settings: Any, store: Store, catalog: SceneCatalog, pool: PlanningPool,
                 bus: EventBus | None = None) -> None:
        self.settings, self.store, self.catalog, self.pool, self.bus = settings, store, catalog, pool, bus

    # -- stored plans ------------------------------------------------------------------
    def row(self, plan_id: str) -> PlanRow:
        """The stored row (documents as JSON text); :class:`PlanNotFound` if there is none."""
        row = self.store.get_plan(plan_id)
        if row is None:
            raise PlanNotFound(plan_id)
        return row

    def load(self, plan_id: str) -> StoredPlan:
        """A stored plan, parsed, with its scene: the inline one it was made with, or the
        catalogue's scene of its ``scene_id`` (None when that is gone)."""
        row = self.row(plan_id)
        plan = Plan.from_dict(orjson.loads(row.doc))
        if row.scene_doc is not None:
            scene = Scene.from_dict(orjson.loads(row.scene_doc))
        else:
            scene = self.catalog.get(row.scene_id) if row.scene_id else None
        return StoredPlan(row, plan, scene)

    def newest_plan_id(self) -> str | None:
        rows, _ = self.store.list_plans(scene_id=None, limit=1, offset=0)
        return rows[0].id if rows else None

    def delete(self, plan_id: str) -> None:
        if not self.store.delete_plan(plan_id):
            raise PlanNotFound(plan_id)

    def save(self, plan: Plan, *, scene_id: str | None, scene_json: str | None = None,
             parent_id: str | None = None, from_t: float | None = None) -> SavedPlan:
        """Store ``plan`` under a new id in one transaction.

        ``scene_json``: the inline scene's document (JSON text) for plans not made on a
        catalogue scene; ``parent_id`` and ``from_t``: the plan it was replanned from, also
        recorded in the document as ``replanned_from``.
        """
        doc = plan.to_dict()
        if parent_id is not None:
            doc["replanned_from"] = {"plan_id": parent_id, "from_t": from_t}
        body = orjson.dumps(doc)
        row = PlanRow(id=new_plan_id(), scene_id=scene_id, created_at=utcnow(), status=plan.status,
                      planner=plan.planner, cost=float(plan.stats.cost), planning_ms=float(plan.stats.planning_ms),
                      n_samples=plan.n, parent_id=parent_id, doc=body.decode(), scene_doc=scene_json)
        self.store.add_plan(row)
        return SavedPlan(row.id, scene_id, row.created_at, parent_id, body)

    def publish(self, saved: SavedPlan, source: str) -> None:
        """Announce a stored plan: ``plan_created`` ``{id, scene_id, source, parent_id}``."""
        if self.bus is not None:
            self.bus.publish("plan_created", id=saved.id, scene_id=saved.scene_id, source=source[:64],
                             parent_id=saved.parent_id)

    # -- planning ----------------------------------------------------------------------
    async def create(self, raw: Any, *, source: str = "api") -> SavedPlan:
        """Plan the tour of a raw request document (the spec's plan request) and store it.

        An infeasible tour is stored too (it is a plan); a timed-out one is not
        (:class:`PlanTimeout`). A full pool raises :class:`ServiceBusy`.
        """
        check_inline_scene(raw, self.settings)
        req = PlanRequest.from_dict(raw, scene_lookup=self.catalog.get)
        req = dc_replace(req, params=limit_params(req.params, raw.get("params"), self.settings))
        scene_doc = None if req.scene_id is not None else req.scene.to_dict()

        def work(deadline: float) -> SavedPlan:
            plan = req.run(deadline=deadline)
            if plan.status == "timeout":
                raise _timeout(plan)
            return self.save(plan, scene_id=req.scene_id, scene_json=None if scene_doc is None else dumps(scene_doc))

        saved = await self.pool.run(work)
        self.publish(saved, source)
        return saved

    async def replan(self, plan_id: str, from_t: float, *, weights: dict | None = None, params: dict | None = None,
                     waypoints: Any = None, source: str = "api") -> SavedPlan:
        """Replan a stored plan from ``from_t`` on and store the new plan (its child).

        ``weights`` and ``params`` (raw objects) merge over the plan's own and pass the
        same limits as a new plan's; ``waypoints`` (``[[x, y], ...]``), the waypoints still
        to visit. Raises :class:`PlanNotFound`, :class:`SceneConflict`, the library's field
        errors, :class:`LimitError`, :class:`ServiceBusy` or :class:`PlanTimeout`.
        """
        stored = self.load(plan_id)
        scene, plan, row = stored.require_scene(), stored.plan, stored.row
        new_weights = _merged_weights(plan, weights)
        new_params = limit_params(_merged_params(plan, params), params, self.settings)
        wps = None if waypoints is None else parse_waypoints(waypoints, where="waypoints", min_count=1)

        def work(deadline: float) -> SavedPlan:
            new = replan(scene, plan, from_t, weights=new_weights, params=new_params, waypoints=wps,
                         deadline=deadline)
            if new.status == "timeout":
                raise _timeout(new)
            return self.save(new, scene_id=row.scene_id, scene_json=row.scene_doc, parent_id=row.id, from_t=from_t)

        saved = await self.pool.run(work)
        self.publish(saved, source)
        return saved
