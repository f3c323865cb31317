"""DEM loading, cropping and bilinear sampling; the real Christmas Island DEM when present."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
import rasterio
from hypothesis import given
from hypothesis import strategies as st

from gpso.scenario import GeoTiffTerrain
from gpso.terrain import HeightGrid, TerrainError, load_height_grid
from gpso.terrain.synthetic import write_synthetic_dem
from gpso.terrain.validation import load_scenario, validate_scenario
from tests.support.scenarios import REPO, christmas_dem, needs_dem


def test_bilinear_sampling_hand_computed() -> None:
    grid = HeightGrid(np.array([[0.0, 10.0], [20.0, 30.0]]), 0.0, 0.0, 5.0, 5.0)
    assert grid.sample(0.0, 0.0) == 0.0
    assert grid.sample(5.0, 5.0) == 30.0
    assert grid.sample(2.5, 0.0) == pytest.approx(5.0)
    assert grid.sample(2.5, 2.5) == pytest.approx(15.0)
    assert grid.sample(-100.0, 100.0) == 20.0  # clamped to the edge


@given(st.floats(0, 1), st.floats(0, 1))
def test_bilinear_is_exact_on_planes(u: float, v: float) -> None:
    ys, xs = np.mgrid[0:4, 0:5].astype(float)
    grid = HeightGrid(3.0 + 2.0 * xs * 5 - 0.5 * ys * 5, 0.0, 0.0, 5.0, 5.0)
    x, y = u * 20.0, v * 15.0
    assert grid.sample(x, y) == pytest.approx(3.0 + 2.0 * x - 0.5 * y, abs=1e-9)


def test_synthetic_dem_is_reproducible(tmp_path: Path) -> None:
    fresh = write_synthetic_dem(tmp_path / "hills.tif")
    with rasterio.open(fresh) as a, rasterio.open(REPO / "scenarios/dem/synthetic-hills.tif") as b:
        np.testing.assert_array_equal(a.read(1), b.read(1))
        assert a.crs == b.crs and a.transform == b.transform


def test_synthetic_demo_grid_matches_the_raster() -> None:
    sc, base = load_scenario("demo-terrain")
    grid = load_height_grid(sc, base)
    with rasterio.open(REPO / "scenarios/dem/synthetic-hills.tif") as ds:
        assert isinstance(sc.terrain, GeoTiffTerrain)
        ox, oy = sc.terrain.origin
        # The centre of the raster cell (row 50, col 40), in local coordinates.
        e, n = ds.xy(50, 40)
        expected = float(ds.read(1)[50, 40])
    assert grid.sample(e - ox, n - oy) == pytest.approx(expected, abs=1e-4)


def test_negative_and_nodata_cells_become_sea_level(tmp_path: Path) -> None:
    path = tmp_path / "sea.tif"
    data = np.full((20, 20), 50.0, dtype=np.float32)
    data[0:5, :] = -9999.0  # nodata (north rows)
    data[5:10, :] = -3.0  # below sea level
    with rasterio.open(
        path,
        "w",
        driver="GTiff",
        width=20,
        height=20,
        count=1,
        dtype="float32",
        crs="EPSG:32756",
        transform=rasterio.transform.from_origin(500_000, 6_250_100, 5, 5),
        nodata=-9999.0,
    ) as dst:
        dst.write(data, 1)
    d = json.loads((REPO / "scenarios/demo-terrain.json").read_text())
    d["terrain"] = {"kind": "geotiff", "path": str(path), "origin": [500_000, 6_250_000]}
    d["window"] = {"x_min_m": 0, "x_max_m": 100, "y_min_m": 0, "y_max_m": 100}
    d["obstacles"] = []
    for u, x in zip(d["uavs"], (10, 20, 30), strict=True):
        u["start"], u["target"] = [x, 10, 30], [x, 90, 30]
    sc, problems = validate_scenario(d)
    assert sc is not None, problems
    grid = load_height_grid(sc)
    assert grid.sample(50, 97.5) == 0.0  # nodata
    assert grid.sample(50, 72.5) == 0.0  # negative
    assert grid.sample(50, 12.5) == 50.0


def test_an_origin_the_dems_crs_cannot_place_is_named(tmp_path: Path) -> None:
    """A geographic DEM is planned on (warped into metres: test_placement.py), but its origin
    is in degrees: an origin in UTM metres is no place on Earth in EPSG:4326."""
    path = tmp_path / "geo.tif"
    with rasterio.open(
        path,
        "w",
        driver="GTiff",
        width=4,
        height=4,
        count=1,
        dtype="float32",
        crs="EPSG:4326",
        transform=rasterio.transform.from_origin(151, -33, 0.001, 0.001),
    ) as dst:
        dst.write(np.ones((4, 4), dtype=np.float32), 1)
    d = json.loads((REPO / "scenarios/demo-terrain.json").read_text())
    d["terrain"]["path"] = str(path)
    _, problems = validate_scenario(d)
    assert problems[0].loc == "terrain.origin"
    assert "outside what WGS 84 can place on Earth" in problems[0].message


def test_not_a_geotiff_is_refused(tmp_path: Path) -> None:
    path = tmp_path / "fake.tif"
    path.write_bytes(b"\x89PNG\r\n\x1a\n" + b"0" * 100)
    d = json.loads((REPO / "scenarios/demo-terrain.json").read_text())
    d["terrain"]["path"] = str(path)
    _, problems = validate_scenario(d)
    assert problems[0].loc == "terrain.path"
    assert "cannot read DEM" in problems[0].message


def test_loading_a_bad_window_raises_with_the_field() -> None:
    sc, base = load_scenario("demo-terrain")
    wide = sc.model_copy(update={"window": sc.window.model_copy(update={"x_max_m": 9000.0})})
    with pytest.raises(TerrainError) as info:
        load_height_grid(wide, base)
    assert info.value.loc == ("window",)


@needs_dem
def test_christmas_island_window() -> None:
    sc, base = load_scenario("diamond-s1")
    grid = load_height_grid(sc, base)
    path = christmas_dem()
    assert path is not None
    with rasterio.open(path) as ds:
        raster = ds.read(1)
        assert isinstance(sc.terrain, GeoTiffTerrain)
        ox, oy = sc.terrain.origin
        row, col = ds.index(ox + 500.0, oy + 500.0)
        e, n = ds.xy(row, col)
        assert grid.sample(e - ox, n - oy) == pytest.approx(float(raster[row, col]), abs=1e-3)
    assert grid.heights.min() >= 49.0 and grid.heights.max() <= 297.0
    # The window plus a margin of two 5 m cells on each side.
    assert grid.heights.shape[0] * grid.dy >= 1000.0 and grid.dx == 5.0


@needs_dem
def test_christmas_island_pixel_units_match_the_authors_indexing() -> None:
    sc, base = load_scenario("spso-christmas")
    grid = load_height_grid(sc, base)
    path = christmas_dem()
    assert path is not None
    with rasterio.open(path) as ds:
        raster = ds.read(1)
    # The authors read H(round(y), round(x)) with 1-based indices, y the row from the top.
    assert grid.sample(200.0, 100.0) == pytest.approx(float(raster[99, 199]))
    assert grid.sample(1.0, 1.0) == pytest.approx(float(raster[0, 0]))
