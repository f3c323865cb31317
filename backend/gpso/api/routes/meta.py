"""Health and version."""

from __future__ import annotations

import platform

import numba
import numpy as np
from fastapi import APIRouter

from gpso import __version__
from gpso.api.deps import JobsDep, RunnerDep
from gpso.api.schemas import Health, Version

router = APIRouter(tags=["meta"])


@router.get("/health")
def health(runner: RunnerDep, jobs: JobsDep) -> Health:
    """Liveness, and how busy the workers are."""
    return Health(status="ok", workers=runner.workers, running=runner.running(),
                  queued=jobs.count("queued"))  # fmt: skip


@router.get("/version")
def version() -> Version:
    return Version(version=__version__, python=platform.python_version(), numpy=np.__version__,
                   numba=numba.__version__)  # fmt: skip
