"""Health, version, and the web client's session (the token as a same-site cookie)."""

from __future__ import annotations

import platform

import numba
import numpy as np
from fastapi import APIRouter, Response
from pydantic import BaseModel, Field

from gpso import __version__
from gpso.api.deps import JobsDep, RunnerDep, SettingsDep
from gpso.api.errors import ApiError
from gpso.api.guard import SESSION_COOKIE, token_matches
from gpso.api.schemas import Health, Version

router = APIRouter(tags=["meta"])


@router.get("/health")
def health(runner: RunnerDep, jobs: JobsDep) -> Health:
    """Liveness, and how busy the workers are (none in an app built without a runner)."""
    workers, running = (0, 0) if runner is None else (runner.workers, runner.running())
    return Health(status="ok", workers=workers, running=running, queued=jobs.count("queued"))


@router.get("/version")
def version() -> Version:
    return Version(
        version=__version__,
        python=platform.python_version(),
        numpy=np.__version__,
        numba=numba.__version__,
    )


class SessionCreate(BaseModel):
    token: str = Field(max_length=512)


@router.post("/session", status_code=204)
def open_session(body: SessionCreate, settings: SettingsDep) -> Response:
    """Exchange the API token for the ``gpso_session`` cookie (HttpOnly, SameSite=Strict, path
    /api), which the web client's EventSource streams and download links carry. 401 for a wrong
    token; nothing to do when the server has none."""
    response = Response(status_code=204)
    if settings.api_token:
        if not token_matches(body.token, settings.api_token):
            raise ApiError(401, "wrong token")
        response.set_cookie(
            SESSION_COOKIE, body.token, httponly=True, samesite="strict", path="/api"
        )
    return response
