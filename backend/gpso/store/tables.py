"""Every table of the store (SQLAlchemy 2 declarative rows): stored scenarios, DEMs and basemaps,
plan jobs with their progress events, finish requests and the queue row, fleet uploads and
flights.

Which service writes each: the jobs' rows only ``gpso.jobs.service`` (its status transitions),
the uploads ``gpso.vehicle.fleet``, the flights ``gpso.vehicle.flights``, scenarios, DEMs and
basemaps the API's resource routes.
"""

from __future__ import annotations

import uuid
from datetime import UTC, datetime
from typing import Any, ClassVar

from sqlalchemy import (
    JSON,
    DateTime,
    Enum,
    Float,
    ForeignKey,
    Integer,
    String,
    Text,
    TypeDecorator,
)
from sqlalchemy.orm import DeclarativeBase, Mapped, mapped_column, relationship

from gpso.core.types import Algorithm, JobStatus, Preset, values

__all__ = [
    "Base",
    "BasemapRow",
    "DemRow",
    "EventRow",
    "FinishRow",
    "FlightRow",
    "JobRow",
    "QueueRow",
    "ScenarioRow",
    "UploadRow",
    "VerdictRow",
    "new_id",
    "now",
]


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


def _choice(kind: Any, name: str) -> Enum:
    """A column holding one value of the ``Literal`` type ``kind``: a VARCHAR on every database
    (no native enum type to migrate), checked by SQLAlchemy on every write."""
    return Enum(*values(kind), name=name, native_enum=False, length=16, validate_strings=True)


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
    data: Mapped[dict[str, Any]]  # gpso.terrain.dem_store.DemInfo
    created_at: Mapped[datetime] = mapped_column(UtcDateTime, default=now)


class BasemapRow(Base):
    __tablename__ = "basemaps"

    id: Mapped[str] = mapped_column(String(64), primary_key=True)  # sha256 of the file
    data: Mapped[dict[str, Any]]  # gpso.terrain.basemap_store.BasemapInfo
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
    algorithm: Mapped[Algorithm] = mapped_column(_choice(Algorithm, "algorithm"))
    seed: Mapped[int] = mapped_column(Integer)
    trials: Mapped[int] = mapped_column(Integer, default=1)
    preset: Mapped[Preset | None] = mapped_column(_choice(Preset, "preset"), nullable=True)
    #: Written only by gpso.jobs.service's transitions.
    status: Mapped[JobStatus] = mapped_column(
        _choice(JobStatus, "job_status"), default="queued", index=True
    )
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
    #: What a finished plan's certificate says (loaded with the job).
    verdict: Mapped[VerdictRow | None] = relationship(
        lazy="joined", uselist=False, cascade="all, delete-orphan", passive_deletes=True
    )


class VerdictRow(Base):
    """A done job's safety verdict, as its plan's certificate says it (written with the plan by
    ``gpso.jobs.service``): the job list shows "NOT field-safe" without reading each plan. A
    table of its own: ``create_all`` adds it to an existing store (a job done before it has
    none)."""

    __tablename__ = "plan_verdicts"

    job_id: Mapped[str] = mapped_column(ForeignKey("jobs.id", ondelete="CASCADE"), primary_key=True)
    field_safe: Mapped[bool] = mapped_column()
    mode: Mapped[str] = mapped_column(String(16))


class FinishRow(Base):
    """A running job the operator asked to finish now, keeping its best plan so far. A table of
    its own rather than a column of ``jobs``: ``create_all`` adds a new table to an existing
    store, never a new column."""

    __tablename__ = "job_finish_requests"

    job_id: Mapped[str] = mapped_column(ForeignKey("jobs.id", ondelete="CASCADE"), primary_key=True)
    requested_at: Mapped[datetime] = mapped_column(UtcDateTime, default=now)


class EventRow(Base):
    __tablename__ = "job_events"

    id: Mapped[int] = mapped_column(Integer, primary_key=True, autoincrement=True)
    job_id: Mapped[str] = mapped_column(ForeignKey("jobs.id", ondelete="CASCADE"), index=True)
    kind: Mapped[str] = mapped_column(String(16))
    data: Mapped[dict[str, Any]]


class QueueRow(Base):
    """The queue's one row: the last job number handed out. Submissions lock it, so numbers are
    distinct and in commit order, and the queue limit is counted under the same lock."""

    __tablename__ = "job_queue"

    id: Mapped[int] = mapped_column(Integer, primary_key=True)
    last_number: Mapped[int] = mapped_column(Integer, default=0)


class UploadRow(Base):
    """A fleet upload (gpso.vehicle.fleet): its job, each drone's progress, what the operator
    accepted."""

    __tablename__ = "uploads"

    id: Mapped[str] = mapped_column(String(32), primary_key=True, default=new_id)
    job_id: Mapped[str] = mapped_column(String(32), index=True)
    done: Mapped[bool] = mapped_column(default=False)
    drones: Mapped[list[Any]]  # gpso.vehicle.fleet.DroneProgress, in the vehicles' order
    warnings: Mapped[list[Any]]
    created_at: Mapped[datetime] = mapped_column(UtcDateTime, default=now, index=True)


class FlightRow(Base):
    """A formation flight (gpso.vehicle.flights): its job, vehicles, status, start instant,
    events and the folder of its telemetry logs."""

    __tablename__ = "flights"

    id: Mapped[str] = mapped_column(String(32), primary_key=True, default=new_id)
    job_id: Mapped[str] = mapped_column(String(32), index=True)
    status: Mapped[str] = mapped_column(String(16))
    vehicles: Mapped[list[Any]]  # [{uav_id, connection, system_id}]
    settings: Mapped[dict[str, Any]]  # gpso.vehicle.flying.FlightSettings
    start_at: Mapped[float | None] = mapped_column(Float, nullable=True)
    problems: Mapped[list[Any]]
    events: Mapped[list[Any]]  # gpso.vehicle.flying.FlightEvent
    created_at: Mapped[datetime] = mapped_column(UtcDateTime, default=now, index=True)
