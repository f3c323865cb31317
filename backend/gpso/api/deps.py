"""Shared dependencies of the routes: the store, the runner, the settings, the token check."""

from __future__ import annotations

import hmac
from typing import Annotated, TypeVar

from fastapi import Depends, Request
from sqlalchemy.orm import Session

from gpso.api.errors import ApiError
from gpso.jobs.runner import Runner
from gpso.jobs.store import Store
from gpso.settings import Settings

__all__ = ["RunnerDep", "SettingsDep", "StoreDep", "found", "require_token"]

T = TypeVar("T")


def found(s: Session, model: type[T], key: str, what: str) -> T:
    """The row of ``model`` with primary key ``key``, or a 404 naming it."""
    row = s.get(model, key)
    if row is None:
        raise ApiError(404, f"no {what} {key!r}")
    return row


def _settings(request: Request) -> Settings:
    return request.app.state.settings


def _store(request: Request) -> Store:
    return request.app.state.store


def _runner(request: Request) -> Runner:
    return request.app.state.runner


SettingsDep = Annotated[Settings, Depends(_settings)]
StoreDep = Annotated[Store, Depends(_store)]
RunnerDep = Annotated[Runner, Depends(_runner)]


def require_token(request: Request, settings: SettingsDep) -> None:
    """Mutating requests need ``Authorization: Bearer <GPSO_API_TOKEN>`` when a token is set."""
    if not settings.api_token:
        return
    header = request.headers.get("authorization", "")
    scheme, _, token = header.partition(" ")
    if scheme.lower() != "bearer" or not hmac.compare_digest(token, settings.api_token):
        raise ApiError(401, "this server requires 'Authorization: Bearer <token>'")
