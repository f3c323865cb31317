"""The app and its clients for the API tests: a TestClient addressed as a loopback client (with
the app's real runner, or none: ``run_jobs=False``), a finished job made from a committed plan,
polling a job until it finishes, plans compared without their wall time."""

from __future__ import annotations

from typing import Any

import httpx
from fastapi import FastAPI
from fastapi.testclient import TestClient

from gpso.api import create_app
from gpso.core.settings import Settings
from gpso.core.types import FINISHED
from gpso.jobs.service import Jobs
from gpso.scenario import Plan
from tests.support.waiting import wait_until

__all__ = ["CLIENT", "api_client", "app_of", "finished_job", "wait_for", "without_wall_time"]

#: What a REST client sends with a mutating request that is not JSON (a multipart upload, an
#: empty-bodied cancel): the service refuses such requests without it (gpso.api.guard).
CLIENT = {"X-GPSO-Client": "tests"}


def api_client(settings: Settings, *, run_jobs: bool = True) -> TestClient:
    """The app behind a TestClient addressed as a loopback client addresses it; with
    ``run_jobs=False`` it has no runner (jobs stay queued; nothing starts a process)."""
    app = create_app(settings, run_jobs=run_jobs)
    return TestClient(app, base_url="http://127.0.0.1", headers=CLIENT)


def app_of(client: TestClient) -> FastAPI:
    """The FastAPI app behind a TestClient (its services are in ``app.state``)."""
    app = client.app
    assert isinstance(app, FastAPI)
    return app


def finished_job(client: TestClient, plan: Plan) -> str:
    """A done job whose plan is ``plan``, made through the service's own transitions (submit,
    claim, finish) as a worker would, without planning: for the routes that read a finished
    job (missions, profiles, the 3-D view)."""
    jobs: Jobs = app_of(client).state.jobs
    (row,) = jobs.submit(plan.scenario, None, [plan.algorithm], seed=plan.seed)
    assert jobs.claim_next() == row.id
    jobs.finish(row.id, "done", plan.model_dump_json(), None)
    return row.id


def wait_for(client: httpx.Client, job_id: str, timeout: float = 180.0) -> dict[str, Any]:
    """Poll the job (through the app's TestClient or any httpx client with the server's
    base_url) until it is finished; its last state."""

    def finished() -> dict[str, Any] | None:
        job: dict[str, Any] = client.get(f"/api/jobs/{job_id}").json()
        return job if job["status"] in FINISHED else None

    return wait_until(finished, timeout, f"job {job_id} finishing", every=0.1)


def without_wall_time(plan: Plan) -> dict[str, Any]:
    """A plan as a dict without its only run-dependent field, for bit-for-bit comparisons."""
    d = plan.model_dump()
    d["metrics"].pop("wall_s")
    return d
