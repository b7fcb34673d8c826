"""Saved tours: a name, a scene, waypoints, weights, params and a planner, kept so that a
tour can be opened again (``/?tour=<id>``), renamed, shared and deleted.

Its own table (``tours``) on the shared :class:`app.store.Base` and its own CRUD through
:meth:`app.store.Store.session`. Names are printable text of at most :data:`NAME_MAX`
characters (:func:`clean_name`); documents are stored as JSON text.
"""

from __future__ import annotations

import secrets
import unicodedata
from dataclasses import dataclass
from datetime import datetime
from typing import Any

import orjson
from sqlalchemy import DateTime, String, Text, delete, func, select
from sqlalchemy.orm import Mapped, mapped_column

from app.store import Base, Store, as_utc, utcnow
from camtrack.planner import DEFAULT_PLANNER

__all__ = ["NAME_MAX", "TOUR_ID_PATTERN", "Tour", "TourRow", "TourStore", "clean_name", "new_tour_id"]

NAME_MAX = 120
TOUR_ID_PATTERN = r"^[A-Za-z0-9_-]{12}$"


def new_tour_id() -> str:
    return secrets.token_urlsafe(9)


def clean_name(name: str) -> str:
    """``name`` stripped; ValueError unless it is 1 to :data:`NAME_MAX` printable characters
    (no control, format or unassigned code points: no bidi overrides, no zero-width tricks)."""
    if not isinstance(name, str):
        raise ValueError("must be a string")
    name = unicodedata.normalize("NFC", name).strip()
    if not name:
        raise ValueError("must not be empty")
    if len(name) > NAME_MAX:
        raise ValueError(f"at most {NAME_MAX} characters, got {len(name)}")
    bad = next((c for c in name if unicodedata.category(c) in ("Cc", "Cf", "Cs", "Co", "Cn", "Zl", "Zp")), None)
    if bad is not None:
        raise ValueError(f"must be printable text (found U+{ord(bad):04X})")
    return name


class TourRow(Base):
    __tablename__ = "tours"

    id: Mapped[str] = mapped_column(String(32), primary_key=True)
    name: Mapped[str] = mapped_column(String(NAME_MAX * 4))
    scene_id: Mapped[str] = mapped_column(String(120), index=True)
    created_at: Mapped[datetime] = mapped_column(DateTime, index=True)
    updated_at: Mapped[datetime] = mapped_column(DateTime, index=True)
    doc: Mapped[str] = mapped_column(Text)  # {"waypoints", "weights", "params", "planner"}


@dataclass(frozen=True)
class Tour:
    """A saved tour as the API answers it."""

    id: str
    name: str
    scene_id: str
    created_at: datetime
    updated_at: datetime
    waypoints: list
    weights: dict
    params: dict
    planner: str

    @classmethod
    def of(cls, row: TourRow) -> Tour:
        d = orjson.loads(row.doc)
        return cls(row.id, row.name, row.scene_id, row.created_at, row.updated_at, d.get("waypoints") or [],
                   d.get("weights") or {}, d.get("params") or {}, d.get("planner") or DEFAULT_PLANNER)

    def to_dict(self) -> dict[str, Any]:
        return {"id": self.id, "name": self.name, "scene_id": self.scene_id,
                "created_at": as_utc(self.created_at), "updated_at": as_utc(self.updated_at),
                "waypoints": self.waypoints, "weights": self.weights, "params": self.params, "planner": self.planner}

    def request(self) -> dict[str, Any]:
        """The tour as a ``camtrack.request/1`` document."""
        return {"scene_id": self.scene_id, "waypoints": self.waypoints, "weights": self.weights,
                "params": self.params, "planner": self.planner}


def _doc(fields: dict[str, Any]) -> str:
    return orjson.dumps({k: fields.get(k) for k in ("waypoints", "weights", "params", "planner")}).decode()


class TourStore:
    """CRUD of tours in the service's database (the table is created on first use)."""

    def __init__(self, store: Store) -> None:
        self.store = store
        Base.metadata.create_all(store.engine, tables=[TourRow.__table__])

    def add(self, *, name: str, scene_id: str, fields: dict[str, Any]) -> Tour:
        now = utcnow()
        row = TourRow(id=new_tour_id(), name=name, scene_id=scene_id, created_at=now, updated_at=now,
                      doc=_doc(fields))
        with self.store.session() as s, s.begin():
            s.add(row)
        return Tour.of(row)

    def get(self, tour_id: str) -> Tour | None:
        with self.store.session() as s:
            row = s.get(TourRow, tour_id)
            return None if row is None else Tour.of(row)

    def page(self, *, scene_id: str | None = None, limit: int = 100, offset: int = 0) -> tuple[list[Tour], int]:
        q = select(TourRow).order_by(TourRow.updated_at.desc(), TourRow.id)
        cq = select(func.count()).select_from(TourRow)
        if scene_id is not None:
            q, cq = q.where(TourRow.scene_id == scene_id), cq.where(TourRow.scene_id == scene_id)
        with self.store.session() as s:
            rows = list(s.scalars(q.limit(limit).offset(offset)))
            total = int(s.execute(cq).scalar_one())
        return [Tour.of(r) for r in rows], total

    def update(self, tour_id: str, *, name: str, scene_id: str, fields: dict[str, Any]) -> Tour | None:
        with self.store.session() as s, s.begin():
            row = s.get(TourRow, tour_id)
            if row is None:
                return None
            row.name, row.scene_id, row.doc, row.updated_at = name, scene_id, _doc(fields), utcnow()
        return Tour.of(row)

    def delete(self, tour_id: str) -> bool:
        with self.store.session() as s, s.begin():
            return s.execute(delete(TourRow).where(TourRow.id == tour_id)).rowcount > 0
