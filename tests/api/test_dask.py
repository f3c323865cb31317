"""Jobs on a dask.distributed cluster (a LocalCluster of 2 worker processes on loopback)."""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path

import pytest
from distributed import LocalCluster
from fastapi.testclient import TestClient

from gpso.core.settings import Settings
from gpso.planner import plan
from gpso.scenario import Plan, Scenario
from tests.support.api import api_client, wait_for, without_wall_time
from tests.support.scenarios import small_triangle
from tests.support.waiting import wait_until


@pytest.fixture(scope="module")
def cluster() -> Iterator[LocalCluster]:
    with LocalCluster(
        n_workers=2, threads_per_worker=1, processes=True, host="127.0.0.1", dashboard_address=None
    ) as c:
        yield c


@pytest.fixture
def dask_client(cluster: LocalCluster, tmp_path: Path) -> Iterator[TestClient]:
    settings = Settings(data_dir=tmp_path / "data", dask_scheduler=cluster.scheduler_address)
    with api_client(settings) as c:
        yield c


def test_same_plan_on_the_cluster_as_here(dask_client: TestClient) -> None:
    data = small_triangle()
    job = dask_client.post("/api/jobs", json={"scenario": data, "seed": 4}).json()
    done = wait_for(dask_client, job["id"])
    assert done["status"] == "done", done["error"]
    assert len(done["history"]["leader"]) == 9  # progress arrived from the cluster
    served = Plan.model_validate_json(dask_client.get(f"/api/jobs/{job['id']}/plan").content)
    assert without_wall_time(served) == without_wall_time(
        plan(Scenario.model_validate(data), seed=4)
    )
    assert dask_client.get("/api/health").json()["workers"] == 2


def test_trials_spread_over_the_cluster_and_cancel_works(dask_client: TestClient) -> None:
    job = dask_client.post("/api/jobs", json={"scenario": small_triangle(), "trials": 4}).json()
    done = wait_for(dask_client, job["id"])
    assert done["status"] == "done", done["error"]
    trials = Plan.model_validate_json(dask_client.get(f"/api/jobs/{job['id']}/plan").content).trials
    assert [t.seed for t in trials or []] == [0, 1, 2, 3]
    slow = small_triangle(particles=60, iterations=1000)
    job = dask_client.post("/api/jobs", json={"scenario": slow}).json()
    wait_until(
        lambda: dask_client.get(f"/api/jobs/{job['id']}").json()["iteration"] >= 1,
        30,
        "the first outer iteration",
    )
    dask_client.post(f"/api/jobs/{job['id']}/cancel")
    assert wait_for(dask_client, job["id"])["status"] == "cancelled"
