"""The app with its real store (a SQLite file in a temporary folder): ``client`` in-process without
a runner (the fast tier: routes, validation, refusals, stored resources), ``planner_client`` with
its real worker processes (integration: jobs that plan)."""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path

import pytest
from fastapi.testclient import TestClient

from gpso.core.settings import Settings
from tests.support.api import api_client


@pytest.fixture
def settings(tmp_path: Path) -> Settings:
    return Settings(data_dir=tmp_path / "data", workers=2, viz_port=-1)


@pytest.fixture
def client(settings: Settings) -> Iterator[TestClient]:
    """The app without a runner: submitted jobs stay queued."""
    with api_client(settings, run_jobs=False) as c:
        yield c


@pytest.fixture
def planner_client(settings: Settings) -> Iterator[TestClient]:
    """The app with its runner: jobs plan in worker processes."""
    with api_client(settings) as c:
        yield c
