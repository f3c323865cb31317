"""DEMs in any CRS are planned in metres on the ground: lengths, clearances and separations of a
plan over a Web Mercator DEM at 60° N and over a 1-arc-second geographic DEM, measured on the
WGS84 ellipsoid (pyproj.Geod) from the exported latitudes and longitudes, independently of the
project's frame."""

from __future__ import annotations

import math
from itertools import combinations
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import rasterio
from pyproj import CRS, Geod, Transformer
from rasterio.transform import from_origin

from gpso.planner import plan
from gpso.scenario import GeoTiffTerrain, Plan, Scenario
from gpso.terrain import dem_problems, load_height_grid, resolve_dem
from gpso.terrain.frame import local_frame, plan_to_geo
from gpso.terrain.placement import place_dem
from gpso.terrain.validation import load_scenario
from tests.support.dems import split_dem
from tests.support.scenarios import needs_dem

GEOD = Geod(ellps="WGS84")


def ground(e: np.ndarray, n: np.ndarray) -> np.ndarray:
    """Heights as a smooth function of metres east and north of the scenario's origin."""
    return np.asarray(80.0 + 6.0 * np.sin(e / 90.0) * np.cos(n / 70.0) + 0.01 * e)


def write_dem(path: Path, crs: str, lat0: float, lon0: float, cells: int, step: float) -> None:
    """A DEM in ``crs``, ``cells`` × ``cells`` of ``step`` CRS units, centred on lat0, lon0,
    whose heights are ``ground`` of the point's east/north metres from there."""
    to_crs = Transformer.from_crs("EPSG:4326", crs, always_xy=True)
    cx, cy = to_crs.transform(lon0, lat0)
    left, top = cx - cells * step / 2, cy + cells * step / 2
    cols = left + (np.arange(cells) + 0.5) * step
    rows = top - (np.arange(cells) + 0.5) * step
    gx, gy = np.meshgrid(cols, rows)
    lon, lat = Transformer.from_crs(crs, "EPSG:4326", always_xy=True).transform(gx, gy)
    az, _, dist = GEOD.inv(np.full(lon.shape, lon0), np.full(lat.shape, lat0), lon, lat)
    e, n = dist * np.sin(np.radians(az)), dist * np.cos(np.radians(az))
    with rasterio.open(
        path, "w", driver="GTiff", width=cells, height=cells, count=1, dtype="float32",
        crs=crs, transform=from_origin(left, top, step, step),
    ) as dst:  # fmt: skip
        dst.write(ground(e, n).astype(np.float32), 1)


def scenario(dem: str, origin: tuple[float, float]) -> Scenario:
    """Two UAVs 300 m across the window past a cylinder, 12 m apart."""
    data: dict[str, Any] = {
        "name": "metres",
        "window": {"x_min_m": -200, "x_max_m": 200, "y_min_m": -150, "y_max_m": 150},
        "terrain": {"kind": "geotiff", "path": dem, "origin": list(origin)},
        "altitude": {"h_min_m": 5, "h_max_m": 40},
        "obstacles": [{"name": "mast", "x": 0.0, "y": 8.0, "radius_m": 10.0}],
        "uavs": [
            {
                "id": u,
                "role": "leader" if u == "leader" else "follower",
                "leader": None if u == "leader" else "leader",
                "start": [-150.0, y, 20.0],
                "target": [150.0, y, 20.0],
                "edge_weights": [1.0],
            }
            for u, y in (("leader", 30.0), ("f1", 18.0))
        ],
        "formation": {"edges": [("leader", "f1")]},
        "waypoints": 5,
        "pso": {
            "outer": {"particles": 12, "iterations": 8},
            "inner": {"particles": 12, "iterations": 8},
        },
    }
    return Scenario.model_validate(data)


def _dense(plan_: Plan, per_leg: int = 200) -> np.ndarray:
    """The timed paths (S, samples, 3): local x, y and true altitude, same instants for all."""
    xyz = np.array([u.waypoints for u in plan_.uavs])
    xyz[..., 2] += np.array([u.ground for u in plan_.uavs])
    t = np.linspace(0.0, 1.0, per_leg + 1)
    track = xyz[:, :-1, None] + t[None, None, :, None] * np.diff(xyz, axis=1)[:, :, None]
    return np.asarray(track.reshape(len(plan_.uavs), -1, 3))


def _geodesic_lengths(geo: Plan) -> list[float]:
    """Each UAV's horizontal path length on the ellipsoid, from its exported lat/lon."""
    out = []
    for u in geo.uavs:
        lat, lon = np.array(u.geo)[:, 0], np.array(u.geo)[:, 1]
        _, _, d = GEOD.inv(lon[:-1], lat[:-1], lon[1:], lat[1:])
        out.append(float(np.sum(d)))
    return out


CASES = {
    # Web Mercator at 60° N: a "metre" of the projection is half a metre on the ground.
    "webmercator-60N": ("EPSG:3857", 60.0, 10.0, 160, 10.0),
    # SRTM-like: 1 arc-second cells in degrees.
    "geographic-1s": ("EPSG:4326", -10.45, 105.62, 160, 1.0 / 3600.0),
}


@pytest.mark.parametrize("case", list(CASES))
def test_a_plan_over_any_crs_is_true_on_the_ellipsoid(tmp_path: Path, case: str) -> None:
    crs, lat0, lon0, cells, step = CASES[case]
    write_dem(tmp_path / "dem.tif", crs, lat0, lon0, cells, step)
    origin = Transformer.from_crs("EPSG:4326", crs, always_xy=True).transform(lon0, lat0)
    sc = scenario("dem.tif", origin)
    placed = place_dem(CRS.from_user_input(crs), origin, sc.window)
    assert not placed.native and "warped" in placed.describe()
    grid = load_height_grid(sc, tmp_path)
    # The warped grid is the surface the DEM describes, in metres east/north of the origin, to
    # two bilinear interpolations' error (cell² / 8 × the surface's curvature, twice).
    xs, ys = np.meshgrid(np.linspace(-190, 190, 9), np.linspace(-140, 140, 9))
    curvature = 6.0 / 70.0**2
    tolerance = 2 * 2 * grid.cell_m**2 / 8 * curvature
    np.testing.assert_allclose(grid.sample(xs, ys), ground(xs, ys), atol=tolerance)
    assert grid.cell_m == pytest.approx(
        30.87 * math.cos(math.radians(lat0)) if crs == "EPSG:4326" else 10.0 * 0.5, rel=0.01
    )

    p = plan(sc, base_dir=tmp_path)
    assert p.certificate is not None
    geo = plan_to_geo(p, tmp_path)
    planned = [
        float(np.linalg.norm(np.diff(np.array(u.waypoints)[:, :2], axis=0), axis=1).sum())
        for u in p.uavs
    ]
    for flat, on_earth in zip(planned, _geodesic_lengths(geo), strict=True):
        assert on_earth == pytest.approx(flat, rel=1e-3)

    frame = local_frame(sc, tmp_path)
    track = _dense(p)
    lat, lon = frame.geodetic(track[..., 0], track[..., 1])
    checks = {c.constraint: c for c in p.certificate.checks}
    mast = sc.obstacles[0]
    mlat, mlon = frame.geodetic(mast.x, mast.y)
    for n, u in enumerate(sc.uavs):
        _, _, d = GEOD.inv(
            np.full(lon[n].shape, float(mlon)), np.full(lat[n].shape, float(mlat)), lon[n], lat[n]
        )
        gap = float(d.min()) - mast.radius_m - u.body_radius_m
        assert gap >= checks["obstacle_clearance"].value_m - 0.01  # type: ignore[operator]
    for a, b in combinations(range(len(sc.uavs)), 2):
        _, _, horizontal = GEOD.inv(lon[a], lat[a], lon[b], lat[b])
        dist = np.hypot(horizontal, track[a, :, 2] - track[b, :, 2])
        assert float(dist.min()) >= checks["separation"].value_m - 0.01  # type: ignore[operator]


@needs_dem
def test_the_christmas_island_grid_is_planned_as_it_is() -> None:
    """MGA zone 48's scale over the diamonds' window is within 1e-3 of 1: their frame, and so
    their plans, are as before."""
    for name in ("diamond-s1", "diamond-s2"):
        sc, base = load_scenario(name)
        assert isinstance(sc.terrain, GeoTiffTerrain)
        with rasterio.open(resolve_dem(sc.terrain.path, base)) as ds:
            placed = place_dem(CRS.from_user_input(ds.crs), sc.terrain.origin, sc.window)
        assert placed.native, placed.describe()
        assert placed.scale is not None and all(abs(k - 1.0) < 1e-3 for k in placed.scale)


def test_a_window_across_two_geographic_tiles_plans_field_safe(tmp_path: Path) -> None:
    """Two 1-arc-second tiles side by side are one surface: the same heights as the whole DEM,
    and a plan across their border is field-safe. A gap between them, or a window past their
    edge, is named; so is a tile in another CRS."""
    crs, lat0, lon0, cells, step = CASES["geographic-1s"]
    write_dem(tmp_path / "whole.tif", crs, lat0, lon0, cells, step)
    split_dem(tmp_path / "whole.tif", tmp_path / "west.tif", tmp_path / "east.tif")
    origin = Transformer.from_crs("EPSG:4326", crs, always_xy=True).transform(lon0, lat0)
    whole = scenario("whole.tif", origin)
    tiled = whole.model_copy(
        update={
            "terrain": whole.terrain.model_copy(update={"path": "west.tif", "tiles": ["east.tif"]})
        }
    )
    xs, ys = np.meshgrid(np.linspace(-190, 190, 13), np.linspace(-140, 140, 13))
    np.testing.assert_allclose(
        load_height_grid(tiled, tmp_path).sample(xs, ys),
        load_height_grid(whole, tmp_path).sample(xs, ys),
        atol=1e-9,
    )
    p = plan(tiled, base_dir=tmp_path)
    assert p.feasible and p.certificate is not None and p.certificate.field_safe

    split_dem(tmp_path / "whole.tif", tmp_path / "west.tif", tmp_path / "east.tif", gap_cols=4)
    problems = dem_problems(tiled, tmp_path)
    assert problems and problems[0][0] == ("window",)
    assert "on none of the DEM's 2 tiles: a gap between the tiles" in problems[0][1]
    wide = tiled.model_copy(update={"window": tiled.window.model_copy(update={"x_max_m": 5000.0})})
    assert "south-east corner is on none" in dem_problems(wide, tmp_path)[0][1]
    write_dem(tmp_path / "mercator.tif", "EPSG:3857", lat0, lon0, 40, 30.0)
    mixed = tiled.model_copy(
        update={"terrain": tiled.terrain.model_copy(update={"tiles": ["mercator.tif"]})}
    )
    loc, message = dem_problems(mixed, tmp_path)[0]
    assert loc == ("terrain", "tiles", "0") and "share one CRS" in message
