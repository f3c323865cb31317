"""DEM uploads: the real Christmas Island DEM, a synthetic one, and files that must be refused."""

from __future__ import annotations

import hashlib
import io
import json
from pathlib import Path

import httpx
import numpy as np
import pytest
import rasterio
from fastapi.testclient import TestClient
from PIL import Image

from gpso.core.settings import Settings
from gpso.terrain.synthetic import write_synthetic_dem
from tests.support.api import api_client, wait_for
from tests.support.scenarios import REPO, christmas_dem, needs_dem


def _upload(client: TestClient, path: Path, name: str | None = None) -> httpx.Response:
    with path.open("rb") as f:
        r: httpx.Response = client.post(
            "/api/dems", files={"file": (name or path.name, f, "image/tiff")}
        )
    return r


def _store_files(settings: Settings) -> list[str]:
    return (
        sorted(p.name for p in settings.dem_store.glob("*")) if settings.dem_store.exists() else []
    )


def _raster(path: Path, data: np.ndarray, crs: str | None, nodata: float | None = -9999.0) -> Path:
    transform = rasterio.transform.from_origin(334000.0, 6250800.0, 5.0, 5.0)
    if crs == "EPSG:4326":
        transform = rasterio.transform.from_origin(151.19, -33.87, 0.0001, 0.0001)
    with rasterio.open(
        path,
        "w",
        driver="GTiff",
        width=data.shape[1],
        height=data.shape[0],
        count=1,
        dtype="float32",
        crs=crs,
        transform=transform,
        nodata=nodata,
    ) as dst:
        dst.write(data.astype(np.float32), 1)
    return path


def test_synthetic_dem_upload_metadata_preview_heights_and_a_job(
    planner_client: TestClient, settings: Settings, tmp_path: Path
) -> None:
    path = write_synthetic_dem(tmp_path / "hills.tif")
    r = _upload(planner_client, path, "../../etc/evil name.tif")
    assert r.status_code == 201, r.text
    info = r.json()
    sha = hashlib.sha256(path.read_bytes()).hexdigest()
    assert info["id"] == sha and info["file_name"] == f"{sha}.tif"
    assert info["original_name"] == "../../etc/evil name.tif"  # kept as text, never as a path
    assert _store_files(settings) == [f"{sha}.tif"]
    assert info["size"] == [160, 160]
    assert info["resolution_m"] == pytest.approx([5.0, 5.0], rel=1e-3)  # on the ground
    assert info["epsg"] == 32756 and info["nodata_share"] == 0.0
    with rasterio.open(path) as ds:
        assert info["min_m"] == float(ds.read(1).min())
    png = planner_client.get(f"/api/dems/{sha}/preview.png")
    assert png.headers["content-type"] == "image/png"
    assert Image.open(io.BytesIO(png.content)).size == (160, 160)
    bbox = "334100,6250100,334300,6250200"
    grid = planner_client.get(f"/api/dems/{sha}/heights", params={"bbox": bbox, "step": 10}).json()
    assert len(grid["x"]) == 20 and len(grid["y"]) == 10
    assert grid["y"] == sorted(grid["y"])  # rows from south to north
    # A scenario on the uploaded DEM, by its stored name, plans.
    data = json.loads((REPO / "scenarios/demo-terrain.json").read_text())
    data["terrain"]["path"] = info["file_name"]
    s = {"particles": 8, "iterations": 4}
    data["pso"] = {"outer": s, "inner": s}
    job = planner_client.post("/api/jobs", json={"scenario": data}).json()
    assert wait_for(planner_client, job["id"])["status"] == "done"
    # The same file again: the same DEM, stored once.
    assert _upload(planner_client, path).json()["id"] == sha
    assert _store_files(settings) == [f"{sha}.tif"]


@needs_dem
def test_the_christmas_island_dem(client: TestClient) -> None:
    path = christmas_dem()
    assert path is not None
    info = _upload(client, path).json()
    assert info["epsg"] == 28348
    assert info["size"] == [1045, 879]
    assert 48.0 < info["min_m"] < 50.0 and 295.0 < info["max_m"] < 297.0


def test_bad_files_are_refused_and_leave_the_store_unchanged(
    client: TestClient, settings: Settings, tmp_path: Path
) -> None:
    good = write_synthetic_dem(tmp_path / "ok.tif")
    assert _upload(client, good).status_code == 201
    before = _store_files(settings)
    png = tmp_path / "picture.tif"
    Image.new("L", (20, 20), 128).save(png, format="PNG")
    truncated = tmp_path / "cut.tif"
    truncated.write_bytes(good.read_bytes()[: good.stat().st_size // 3])
    nodata = _raster(tmp_path / "empty.tif", np.full((30, 30), -9999.0), "EPSG:32756")
    placeless = _raster(tmp_path / "nowhere.tif", np.ones((30, 30)), None)
    cases = {
        png: "not GeoTIFF",
        truncated: "",
        nodata: "every cell is nodata",
        placeless: "has no CRS",
    }
    for path, words in cases.items():
        r = _upload(client, path)
        assert r.status_code == 422, (path.name, r.text)
        body = r.json()
        assert body["message"] == "the DEM is refused", body
        assert [e["loc"] for e in body["errors"]] == ["file"], body
        assert words in body["errors"][0]["message"], body
    assert _store_files(settings) == before
    assert len(client.get("/api/dems").json()) == 1


def test_a_geographic_dem_is_stored_with_its_cells_in_metres(
    client: TestClient, tmp_path: Path
) -> None:
    """SRTM-like DEMs come in degrees: stored, their cells given in metres on the ground (the
    planner warps them into the local tangent plane)."""
    geographic = _raster(tmp_path / "geo.tif", np.ones((30, 30)), "EPSG:4326")
    r = _upload(client, geographic)
    assert r.status_code == 201, r.text
    info = r.json()
    assert info["crs_units"] == "degree"
    assert info["heights"] == "no vertical datum declared: heights taken as AMSL"
    east, north = info["resolution_m"]  # 0.0001° at 33.87° S
    assert east == pytest.approx(9.26, abs=0.01) and north == pytest.approx(11.09, abs=0.01)
    # The editor is told how the planner places it: warped into metres, heights as AMSL.
    terrain = {"kind": "geotiff", "path": info["file_name"], "origin": [151.1915, -33.8715]}
    window = {"x_min_m": 0, "x_max_m": 100, "y_min_m": 0, "y_max_m": 100}
    placed = client.post("/api/scenarios/placement", json={"terrain": terrain, "window": window})
    assert placed.status_code == 200, placed.text
    assert placed.json()["frame"].startswith("warped from WGS 84 (its coordinates are degrees)")
    assert placed.json()["heights"] == "no vertical datum declared: heights taken as AMSL"
    demo = json.loads((REPO / "scenarios/demo-terrain.json").read_text())
    kept = client.post(
        "/api/scenarios/placement", json={"terrain": demo["terrain"], "window": demo["window"]}
    ).json()
    assert kept["frame"].startswith("planned in WGS 84 / UTM zone 56S itself"), kept
    flat = client.post(
        "/api/scenarios/placement", json={"terrain": {"kind": "flat"}, "window": window}
    )
    assert flat.status_code == 422 and flat.json()["errors"][0]["loc"] == "terrain"


def test_over_the_size_limit(tmp_path: Path) -> None:
    settings = Settings(data_dir=tmp_path / "d", max_request_mb=0.01)
    with api_client(settings, run_jobs=False) as client:
        path = write_synthetic_dem(tmp_path / "big.tif")  # about 85 kB > 10 kB
        r = _upload(client, path)
        assert r.status_code == 413
        assert "exceeds" in r.json()["message"]
        assert _store_files(settings) == []


@needs_dem
def test_rest_client_flow_on_the_christmas_island_dem(planner_client: TestClient) -> None:
    """Upload the real DEM, create a diamond scenario on it, run GPSO and the rigid baseline,
    fetch both plans."""
    path = christmas_dem()
    assert path is not None
    dem = _upload(planner_client, path).json()
    data = json.loads((REPO / "scenarios/diamond-s2.json").read_text())
    data["name"] = "diamond-on-upload"
    data["terrain"]["path"] = dem["file_name"]
    s = {"particles": 10, "iterations": 6}
    data["pso"] = {"outer": s, "inner": s}
    created = planner_client.post("/api/scenarios", json=data)
    assert created.status_code == 201, created.text
    sid = created.json()["id"]
    comparison = planner_client.post(
        "/api/comparisons", json={"scenario_id": sid, "algorithms": ["gpso", "rigid"]}
    ).json()
    plans = {}
    for algorithm, job in comparison["jobs"].items():
        final = wait_for(planner_client, job["id"])
        assert final["status"] == "done", final["error"]
        plans[algorithm] = planner_client.get(f"/api/jobs/{job['id']}/plan").json()
    assert set(plans) == {"gpso", "rigid"}
    for p in plans.values():
        assert len(p["uavs"]) == 4
        assert 48.0 < min(min(u["ground"]) for u in p["uavs"]) < 300.0  # the real terrain
