"""The 3-D view's routes and the editor's terrain backdrop."""

from __future__ import annotations

import io
from collections.abc import Iterator
from pathlib import Path

import matplotlib.image as mpimg
import pytest
from fastapi.testclient import TestClient

from gpso.core.settings import Settings
from tests.support.api import api_client, finished_job
from tests.support.plans import load_plan
from tests.support.scenarios import small_triangle


@pytest.fixture
def viz_client(tmp_path: Path) -> Iterator[TestClient]:
    settings = Settings(data_dir=tmp_path / "data", viz_port=0)
    with api_client(settings, run_jobs=False) as c:
        yield c


def test_show_a_plan_then_a_scenario(viz_client: TestClient) -> None:
    state = viz_client.get("/api/viz").json()
    assert state["url"] == "/api/viz/scene/" and state["nodes"] == []
    job_id = finished_job(viz_client, load_plan())
    shown = viz_client.post("/api/viz/show", json={"job_id": job_id}).json()
    assert shown["job_id"] == job_id and "/uav/leader/path" in shown["nodes"]
    assert shown["duration_s"] > 0
    edited = small_triangle(name="edited")
    shown = viz_client.post("/api/viz/show", json={"scenario": edited}).json()
    assert shown["scenario_name"] == "edited" and "/uav/leader/path" not in shown["nodes"]


def test_show_refusals(viz_client: TestClient, client: TestClient) -> None:
    r = viz_client.post("/api/viz/show", json={"job_id": "nope"})
    assert r.status_code == 404 and "nope" in r.json()["message"]
    r = viz_client.post("/api/viz/show", json={})
    assert r.status_code == 422
    r = client.get("/api/viz")  # the suite's default app runs without the 3-D view
    assert r.status_code == 503 and "GPSO_VIZ_PORT" in r.json()["message"]


def test_terrain_backdrop(client: TestClient) -> None:
    window = {"x_min_m": 0, "x_max_m": 600, "y_min_m": 0, "y_max_m": 300}
    dem = {"kind": "geotiff", "path": "synthetic-hills.tif", "origin": [334100.0, 6250100.0]}
    r = client.post("/api/scenarios/terrain.png", json={"terrain": dem, "window": window})
    assert r.status_code == 200 and r.headers["content-type"] == "image/png"
    img = mpimg.imread(io.BytesIO(r.content))
    assert img.shape[1] - 1 == pytest.approx(2 * (img.shape[0] - 1), abs=1)  # grid intervals
    flat = client.post(
        "/api/scenarios/terrain.png", json={"terrain": {"kind": "flat"}, "window": window}
    )
    assert flat.status_code == 200
    missing = {**dem, "path": "nowhere.tif"}
    r = client.post("/api/scenarios/terrain.png", json={"terrain": missing, "window": window})
    assert r.status_code == 422
    assert r.json()["errors"][0]["loc"] == "terrain.path"
    far = {**window, "x_max_m": 90_000}
    r = client.post("/api/scenarios/terrain.png", json={"terrain": dem, "window": far})
    assert r.status_code == 422 and r.json()["errors"][0]["loc"] == "window"
