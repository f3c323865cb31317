"""The job store: scenarios, plan jobs and their progress events, in SQLAlchemy 2.

SQLite (a file in the data dir, WAL journal so that worker processes write while the server
reads) by default; any SQLAlchemy URL works, PostgreSQL included. Worker processes open their own
engine on the same URL and write their job's progress and result themselves, so the server never
carries plan data through pipes and a crashed worker loses nothing already written.
"""

from __future__ import annotations

import uuid
from collections.abc import Iterator
from contextlib import contextmanager
from datetime import UTC, datetime
from typing import Any, ClassVar, Literal

from sqlalchemy import (
    JSON,
    DateTime,
    Engine,
    Float,
    ForeignKey,
    Integer,
    String,
    Text,
    TypeDecorator,
    create_engine,
    event,
    select,
)
from sqlalchemy.orm import DeclarativeBase, Mapped, Session, mapped_column, sessionmaker

__all__ = [
    "ACTIVE",
    "FINISHED",
    "DemRow",
    "EventRow",
    "JobRow",
    "JobStatus",
    "ScenarioRow",
    "Store",
    "new_id",
    "now",
]

JobStatus = Literal["queued", "running", "done", "failed", "cancelled"]
FINISHED = ("done", "failed", "cancelled")
ACTIVE = ("queued", "running")


def now() -> datetime:
    return datetime.now(UTC)


def new_id() -> str:
    return uuid.uuid4().hex[:16]


class UtcDateTime(TypeDecorator[datetime]):
    """Timestamps in UTC that come back timezone-aware on every database (SQLite drops the
    offset; without it, clients get a time that is not RFC 3339)."""

    impl = DateTime(timezone=True)
    cache_ok = True

    def process_bind_param(self, value: datetime | None, dialect: Any) -> datetime | None:
        return value.astimezone(UTC) if value is not None else None

    def process_result_value(self, value: datetime | None, dialect: Any) -> datetime | None:
        if value is None:
            return None
        return value.replace(tzinfo=UTC) if value.tzinfo is None else value.astimezone(UTC)


class Base(DeclarativeBase):
    type_annotation_map: ClassVar[dict[Any, Any]] = {dict[str, Any]: JSON, list[Any]: JSON}


class ScenarioRow(Base):
    __tablename__ = "scenarios"

    id: Mapped[str] = mapped_column(String(64), primary_key=True)
    name: Mapped[str] = mapped_column(String(64))
    data: Mapped[dict[str, Any]]
    created_at: Mapped[datetime] = mapped_column(UtcDateTime, default=now)
    updated_at: Mapped[datetime] = mapped_column(UtcDateTime, default=now)


class DemRow(Base):
    __tablename__ = "dems"

    id: Mapped[str] = mapped_column(String(64), primary_key=True)  # sha256 of the file
    data: Mapped[dict[str, Any]]  # gpso.dems.DemInfo
    created_at: Mapped[datetime] = mapped_column(UtcDateTime, default=now)


class JobRow(Base):
    __tablename__ = "jobs"

    id: Mapped[str] = mapped_column(String(32), primary_key=True, default=new_id)
    #: Submission order; FIFO dispatch follows it.
    number: Mapped[int] = mapped_column(Integer, index=True)
    scenario: Mapped[dict[str, Any]]
    scenario_id: Mapped[str | None] = mapped_column(String(64), nullable=True)
    #: Jobs submitted together to compare algorithms on one scenario share this id.
    comparison_id: Mapped[str | None] = mapped_column(String(32), nullable=True, index=True)
    algorithm: Mapped[str] = mapped_column(String(16))
    seed: Mapped[int] = mapped_column(Integer)
    trials: Mapped[int] = mapped_column(Integer, default=1)
    preset: Mapped[str | None] = mapped_column(String(16), nullable=True)
    status: Mapped[str] = mapped_column(String(16), default="queued", index=True)
    progress: Mapped[float] = mapped_column(Float, default=0.0)
    iteration: Mapped[int] = mapped_column(Integer, default=0)
    iterations: Mapped[int] = mapped_column(Integer, default=0)
    best_costs: Mapped[dict[str, Any]] = mapped_column(JSON, default=dict)
    error: Mapped[str | None] = mapped_column(Text, nullable=True)
    attempts: Mapped[int] = mapped_column(Integer, default=0)
    cancel_requested: Mapped[bool] = mapped_column(default=False)
    created_at: Mapped[datetime] = mapped_column(UtcDateTime, default=now)
    started_at: Mapped[datetime | None] = mapped_column(UtcDateTime, nullable=True)
    finished_at: Mapped[datetime | None] = mapped_column(UtcDateTime, nullable=True)
    #: The leader's (and followers') best cost per outer iteration so far; kept on cancel.
    history: Mapped[dict[str, Any]] = mapped_column(JSON, default=dict)
    plan: Mapped[str | None] = mapped_column(Text, nullable=True)  # plan.json, verbatim


class EventRow(Base):
    __tablename__ = "job_events"

    id: Mapped[int] = mapped_column(Integer, primary_key=True, autoincrement=True)
    job_id: Mapped[str] = mapped_column(ForeignKey("jobs.id", ondelete="CASCADE"), index=True)
    kind: Mapped[str] = mapped_column(String(16))
    data: Mapped[dict[str, Any]]


def _sqlite_pragmas(dbapi_conn: Any, _record: Any) -> None:
    cur = dbapi_conn.cursor()
    cur.execute("PRAGMA journal_mode=WAL")
    cur.execute("PRAGMA busy_timeout=10000")
    cur.execute("PRAGMA foreign_keys=ON")
    cur.close()


class Store:
    """One engine and its sessions; ``Store(url)`` creates the tables if they are missing."""

    def __init__(self, url: str) -> None:
        self.url = url
        self.engine: Engine = create_engine(url, future=True)
        if self.engine.dialect.name == "sqlite":
            event.listen(self.engine, "connect", _sqlite_pragmas)
        Base.metadata.create_all(self.engine)
        self._sessions = sessionmaker(self.engine, expire_on_commit=False)

    @contextmanager
    def session(self) -> Iterator[Session]:
        """A transaction: committed on success, rolled back on error."""
        with self._sessions.begin() as s:
            yield s

    def next_number(self, s: Session) -> int:
        last = s.scalar(select(JobRow.number).order_by(JobRow.number.desc()).limit(1))
        return (last or 0) + 1

    def add_event(self, s: Session, job_id: str, kind: str, data: dict[str, Any]) -> None:
        s.add(EventRow(job_id=job_id, kind=kind, data=data))

    def dispose(self) -> None:
        self.engine.dispose()
