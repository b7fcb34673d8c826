"""Persistent storage: SQLAlchemy 2 engine and the ``scenes`` and ``plans`` tables.

SQLite by default (WAL journal, foreign keys on, a busy timeout); any SQLAlchemy URL
works, and several instances may share one PostgreSQL database
(``postgresql+psycopg://...``; tables are created, and older tables given their new
columns, under an advisory lock). Documents are stored as orjson text next to indexed
summary columns. Every write is one transaction: a crash leaves either the whole row or
nothing.

Plans may expire: a draft (``X-Camtrack-Draft: 1``) has ``expires_at`` set; an expired
plan is invisible at once (:meth:`Store.get_plan`, :meth:`Store.list_plans`) and deleted
by :meth:`Store.purge`, which also applies the optional retention of the other plans.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

import orjson
from sqlalchemy import (DateTime, Float, Integer, String, Text, create_engine, delete, event, func, inspect, or_,
                        select, text)
from sqlalchemy.engine import Engine
from sqlalchemy.exc import IntegrityError, OperationalError, ProgrammingError
from sqlalchemy.orm import DeclarativeBase, Mapped, Session, mapped_column, sessionmaker

__all__ = ["PlanMeta", "PlanRow", "SceneRow", "Store", "as_utc", "dumps", "utcnow"]


def utcnow() -> datetime:
    """Now in UTC, naive (what every database column stores)."""
    return datetime.now(UTC).replace(tzinfo=None)


def as_utc(dt: datetime | None) -> datetime | None:
    """A stored (naive UTC) time as an aware one, so it serialises with its zone."""
    return None if dt is None else dt.replace(tzinfo=UTC)


class Base(DeclarativeBase):
    pass


class SceneRow(Base):
    __tablename__ = "scenes"

    id: Mapped[str] = mapped_column(String(120), primary_key=True)
    name: Mapped[str] = mapped_column(String(500))
    created_at: Mapped[datetime] = mapped_column(DateTime, index=True)
    source_format: Mapped[str] = mapped_column(String(40))
    sha256: Mapped[str] = mapped_column(String(64), index=True)
    obstacle_count: Mapped[int] = mapped_column(Integer)
    has_tour: Mapped[bool] = mapped_column()
    bounds: Mapped[str] = mapped_column(Text)  # JSON [xmin, ymin, xmax, ymax]
    doc: Mapped[str] = mapped_column(Text)  # the camtrack.scene/1 document


class PlanRow(Base):
    __tablename__ = "plans"

    seq: Mapped[int] = mapped_column(Integer, primary_key=True, autoincrement=True)
    id: Mapped[str] = mapped_column(String(32), unique=True, index=True)
    scene_id: Mapped[str | None] = mapped_column(String(120), index=True)
    created_at: Mapped[datetime] = mapped_column(DateTime, index=True)
    status: Mapped[str] = mapped_column(String(20), index=True)
    planner: Mapped[str] = mapped_column(String(20), index=True)
    cost: Mapped[float] = mapped_column(Float, index=True)
    planning_ms: Mapped[float] = mapped_column(Float, index=True)
    n_samples: Mapped[int] = mapped_column(Integer)
    parent_id: Mapped[str | None] = mapped_column(String(32), index=True)
    doc: Mapped[str] = mapped_column(Text)  # the camtrack.plan/1 document
    scene_doc: Mapped[str | None] = mapped_column(Text)  # inline scenes only
    expires_at: Mapped[datetime | None] = mapped_column(DateTime, index=True, default=None)  # drafts only


@dataclass(frozen=True)
class PlanMeta:
    """A plan row without its documents."""

    id: str
    scene_id: str | None
    created_at: datetime
    status: str
    planner: str
    cost: float
    planning_ms: float
    n_samples: int
    parent_id: str | None


def _sqlite_pragmas(dbapi_conn: Any, _record: Any) -> None:
    cur = dbapi_conn.cursor()
    cur.execute("PRAGMA journal_mode=WAL")
    cur.execute("PRAGMA synchronous=NORMAL")
    cur.execute("PRAGMA foreign_keys=ON")
    cur.execute("PRAGMA busy_timeout=5000")
    cur.close()


#: Columns added since the first release: (table, column, SQL type), added to older databases.
_ADDED_COLUMNS = (("plans", "expires_at", "TIMESTAMP"),)


def _migrate(conn: Any) -> None:
    """Give tables made by an older camtrack the columns (and indexes) added since."""
    insp = inspect(conn)
    for table, column, sql_type in _ADDED_COLUMNS:
        if column not in {c["name"] for c in insp.get_columns(table)}:
            conn.execute(text(f"ALTER TABLE {table} ADD COLUMN {column} {sql_type}"))
            conn.execute(text(f"CREATE INDEX IF NOT EXISTS ix_{table}_{column} ON {table} ({column})"))


def _create_tables(engine: Engine, attempts: int = 5) -> None:
    """``create_all`` and :func:`_migrate`, safe when several instances start at once on one
    database.

    On PostgreSQL the DDL runs under a transaction-scoped advisory lock, so two
    processes cannot both try to create the same table; other backends retry a
    failed attempt (the other process won the race: the tables now exist).
    """
    for attempt in range(attempts):
        try:
            with engine.begin() as conn:
                if engine.dialect.name == "postgresql":
                    conn.execute(text("SELECT pg_advisory_xact_lock(724215)"))
                Base.metadata.create_all(conn)
                _migrate(conn)
            return
        except (OperationalError, ProgrammingError, IntegrityError):
            if attempt == attempts - 1:
                raise
            time.sleep(0.2 * (attempt + 1))


class Store:
    """The database: create it with :meth:`open`, close it with :meth:`close`."""

    def __init__(self, engine: Engine) -> None:
        self.engine = engine
        self._session = sessionmaker(engine, expire_on_commit=False)

    @classmethod
    def open(cls, url: str) -> Store:
        kwargs: dict[str, Any] = {}
        if url.startswith("sqlite"):
            path = url.split("///", 1)[1] if "///" in url else ""
            if path and path != ":memory:":
                Path(path).parent.mkdir(parents=True, exist_ok=True)
            kwargs["connect_args"] = {"check_same_thread": False, "timeout": 5}
        engine = create_engine(url, pool_pre_ping=not url.startswith("sqlite"), **kwargs)
        if url.startswith("sqlite"):
            event.listen(engine, "connect", _sqlite_pragmas)
        _create_tables(engine)
        return cls(engine)

    def close(self) -> None:
        self.engine.dispose()

    def session(self) -> Session:
        return self._session()

    # -- scenes -------------------------------------------------------------------
    def add_scene(self, row: SceneRow) -> None:
        with self._session.begin() as s:
            s.add(row)

    def get_scene(self, scene_id: str) -> SceneRow | None:
        with self.session() as s:
            return s.get(SceneRow, scene_id)

    def list_scenes(self) -> list[SceneRow]:
        with self.session() as s:
            q = select(SceneRow).order_by(SceneRow.created_at.desc(), SceneRow.id)
            return list(s.scalars(q))

    def delete_scene(self, scene_id: str) -> bool:
        with self._session.begin() as s:
            return s.execute(delete(SceneRow).where(SceneRow.id == scene_id)).rowcount > 0

    # -- plans --------------------------------------------------------------------
    def add_plan(self, row: PlanRow) -> None:
        with self._session.begin() as s:
            s.add(row)

    def get_plan(self, plan_id: str) -> PlanRow | None:
        """The plan, unless there is none or it has expired."""
        with self.session() as s:
            return s.scalars(select(PlanRow).where(PlanRow.id == plan_id, _live(utcnow()))).first()

    def list_plans(self, *, scene_id: str | None, limit: int, offset: int) -> tuple[list[PlanMeta], int]:
        """Live plans, newest first, and how many there are (``scene_id``: only its plans)."""
        cols = (PlanRow.id, PlanRow.scene_id, PlanRow.created_at, PlanRow.status, PlanRow.planner, PlanRow.cost,
                PlanRow.planning_ms, PlanRow.n_samples, PlanRow.parent_id)
        live = _live(utcnow())
        q = select(*cols).where(live)
        cq = select(func.count()).select_from(PlanRow).where(live)
        if scene_id is not None:
            q = q.where(PlanRow.scene_id == scene_id)
            cq = cq.where(PlanRow.scene_id == scene_id)
        q = q.order_by(PlanRow.created_at.desc(), PlanRow.seq.desc()).limit(limit).offset(offset)
        with self.session() as s:
            rows = [PlanMeta(*r) for r in s.execute(q)]
            total = int(s.execute(cq).scalar_one())
        return rows, total

    def delete_plan(self, plan_id: str) -> bool:
        with self._session.begin() as s:
            return s.execute(delete(PlanRow).where(PlanRow.id == plan_id)).rowcount > 0

    def count_plans(self) -> int:
        """Every stored row, expired drafts not yet purged included."""
        with self.session() as s:
            return int(s.execute(select(func.count()).select_from(PlanRow)).scalar_one())

    def purge(self, now: datetime, *, older_than: datetime | None = None) -> tuple[int, int]:
        """Delete expired drafts and, with ``older_than``, permanent plans created before it.

        Safe to run on several instances at once. Returns ``(drafts, retained)`` deleted.
        """
        with self._session.begin() as s:
            drafts = s.execute(delete(PlanRow).where(PlanRow.expires_at <= now)).rowcount
            old = 0
            if older_than is not None:
                old = s.execute(delete(PlanRow).where(PlanRow.expires_at.is_(None),
                                                      PlanRow.created_at < older_than)).rowcount
        return int(drafts or 0), int(old or 0)


def _live(now: datetime) -> Any:
    """The condition of a plan that has not expired."""
    return or_(PlanRow.expires_at.is_(None), PlanRow.expires_at > now)


def dumps(doc: Any) -> str:
    return orjson.dumps(doc).decode()
