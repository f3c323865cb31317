"""The DEM's vertical datum: heights on the ellipsoid land at AMSL through PROJ's geoid model;
heights above a geoid, or undeclared, are kept."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import rasterio
from pyproj import Transformer
from rasterio.crs import CRS
from rasterio.transform import from_origin

from gpso.scenario import Scenario
from gpso.terrain import load_height_grid
from gpso.terrain.datum import GEOID_GRID
from gpso.terrain.frame import local_frame

#: Near Oslo, where the geoid is 40 m above the ellipsoid.
LAT0, LON0 = 60.0, 10.0


def _dem(path: Path, crs: str, height: float) -> tuple[float, float]:
    """A flat 0.01° × 0.01° DEM of ``height`` around LAT0, LON0 in ``crs`` (degrees); its
    origin."""
    transform = from_origin(LON0 - 0.005, LAT0 + 0.005, 2.5e-4, 2.5e-4)
    with rasterio.open(
        path, "w", driver="GTiff", width=40, height=40, count=1, dtype="float32",
        crs=CRS.from_user_input(crs), transform=transform,
    ) as dst:  # fmt: skip
        dst.write(np.full((40, 40), height, dtype=np.float32), 1)
    return LON0, LAT0


def _scenario(origin: tuple[float, float]) -> Scenario:
    return Scenario.model_validate(
        {
            "name": "datum",
            "window": {"x_min_m": -200, "x_max_m": 200, "y_min_m": -200, "y_max_m": 200},
            "terrain": {"kind": "geotiff", "path": "dem.tif", "origin": list(origin)},
            "uavs": [
                {"id": "leader", "role": "leader", "start": [-100, 0, 20], "target": [100, 0, 20]}
            ],
        }
    )


def test_ellipsoidal_heights_land_at_the_geoid_models_amsl(tmp_path: Path) -> None:
    """A LiDAR-style DEM in EPSG:4979, 150 m above the ellipsoid everywhere: at three points
    the planner's ground is what PROJ itself makes of 150 m there (EPSG:4979 → EGM96 heights),
    within 0.5 m; about 40 m lower near Oslo."""
    sc = _scenario(_dem(tmp_path / "dem.tif", "EPSG:4979", 150.0))
    grid = load_height_grid(sc, tmp_path)
    frame = local_frame(sc, tmp_path)
    direct = Transformer.from_crs("EPSG:4979", "EPSG:9707", always_xy=True)
    for x, y in ((-150.0, -150.0), (0.0, 0.0), (150.0, 120.0)):
        lat, lon = frame.geodetic(x, y)
        _, _, amsl = direct.transform(float(lon), float(lat), 150.0)
        assert np.isfinite(amsl) and amsl != 150.0, f"PROJ has no {GEOID_GRID}"
        assert float(grid.sample(x, y)) == pytest.approx(amsl, abs=0.5)
        assert 105.0 < float(grid.sample(x, y)) < 115.0


@pytest.mark.parametrize("crs", ["EPSG:4326+5773", "EPSG:4326"])
def test_geoid_heights_and_undeclared_ones_are_kept(tmp_path: Path, crs: str) -> None:
    sc = _scenario(_dem(tmp_path / "dem.tif", crs, 150.0))
    assert float(load_height_grid(sc, tmp_path).sample(0.0, 0.0)) == pytest.approx(150.0)
