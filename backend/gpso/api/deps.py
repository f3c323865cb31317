"""Shared dependencies of the routes: the services, the store, the runner, the settings (the
token is checked for every route in gpso.api.guard)."""

from __future__ import annotations

import uuid
from pathlib import Path
from typing import Annotated, TypeVar

from fastapi import Depends, Request, UploadFile
from sqlalchemy.orm import Session

from gpso.api.errors import ApiError
from gpso.core.settings import Settings
from gpso.jobs.runner import Runner
from gpso.jobs.service import Jobs
from gpso.store import Store
from gpso.vehicle.fleet import Uploads
from gpso.vehicle.flights import Flights

__all__ = [
    "FlightsDep",
    "JobsDep",
    "RunnerDep",
    "SettingsDep",
    "StoreDep",
    "UploadsDep",
    "found",
    "received",
]

T = TypeVar("T")


def found(s: Session, model: type[T], key: str, what: str) -> T:
    """The row of ``model`` with primary key ``key``, or a 404 naming it."""
    row = s.get(model, key)
    if row is None:
        raise ApiError(404, f"no {what} {key!r}")
    return row


async def received(file: UploadFile, folder: Path, limit_mb: float, what: str) -> Path:
    """The upload streamed into a new part file in ``folder`` (the caller checks, stores and
    deletes it); a 413 naming the limit once it is passed, with nothing left behind."""
    folder.mkdir(parents=True, exist_ok=True)
    part = folder / f"upload-{uuid.uuid4().hex}.part"
    limit, size = int(limit_mb * 1024 * 1024), 0
    try:
        with part.open("wb") as out:
            while chunk := await file.read(1 << 20):
                size += len(chunk)
                if size > limit:
                    raise ApiError(413, f"the {what} exceeds the upload limit of {limit_mb:g} MB")
                out.write(chunk)
    except BaseException:
        part.unlink(missing_ok=True)
        raise
    return part


def _settings(request: Request) -> Settings:
    value: Settings = request.app.state.settings
    return value


def _store(request: Request) -> Store:
    value: Store = request.app.state.store
    return value


def _runner(request: Request) -> Runner | None:
    value: Runner | None = request.app.state.runner
    return value


def _jobs(request: Request) -> Jobs:
    value: Jobs = request.app.state.jobs
    return value


def _uploads(request: Request) -> Uploads:
    value: Uploads = request.app.state.uploads
    return value


def _flights(request: Request) -> Flights:
    value: Flights = request.app.state.flights
    return value


SettingsDep = Annotated[Settings, Depends(_settings)]
FlightsDep = Annotated[Flights, Depends(_flights)]
JobsDep = Annotated[Jobs, Depends(_jobs)]
UploadsDep = Annotated[Uploads, Depends(_uploads)]
StoreDep = Annotated[Store, Depends(_store)]
RunnerDep = Annotated[Runner | None, Depends(_runner)]
