"""The app with its real store (a SQLite file in a temporary folder) and real worker processes."""

from __future__ import annotations

import json
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import httpx
import pytest
from fastapi.testclient import TestClient

from gpso.api import create_app
from gpso.scenario import Plan
from gpso.settings import Settings
from tests.conftest import REPO


def small_triangle(particles: int = 10, iterations: int = 8, **extra: Any) -> dict[str, Any]:
    data = json.loads((REPO / "scenarios/triangle.json").read_text())
    s = {"particles": particles, "iterations": iterations}
    data["pso"] = {"outer": s, "inner": s}
    data.update(extra)
    return data


@pytest.fixture
def settings(tmp_path: Path) -> Settings:
    return Settings(data_dir=tmp_path / "data", workers=2, viz_port=-1)


#: What a REST client sends with a mutating request that is not JSON (a multipart upload, an
#: empty-bodied cancel): the service refuses such requests without it (gpso.api.guard).
CLIENT = {"X-GPSO-Client": "tests"}


def api_client(settings: Settings) -> TestClient:
    """The app behind a TestClient addressed as a loopback client addresses it."""
    return TestClient(create_app(settings), base_url="http://127.0.0.1", headers=CLIENT)


@pytest.fixture
def client(settings: Settings) -> Iterator[TestClient]:
    with api_client(settings) as c:
        yield c


def wait_for(client: httpx.Client, job_id: str, timeout: float = 180.0) -> dict[str, Any]:
    """Poll the job (through the app's TestClient or any httpx client with the server's
    base_url) until it is finished; its last state."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        job = client.get(f"/api/jobs/{job_id}").json()
        if job["status"] in ("done", "failed", "cancelled"):
            return job
        time.sleep(0.1)
    raise AssertionError(f"job {job_id} did not finish in {timeout} s")


def without_wall_time(plan: Plan) -> dict[str, Any]:
    """A plan as a dict without its only run-dependent field, for bit-for-bit comparisons."""
    d = plan.model_dump()
    d["metrics"].pop("wall_s")
    return d
