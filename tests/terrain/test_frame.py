"""Local frame ↔ WGS84 (pyproj) and altitude frames."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from pyproj import Geod, Transformer

from gpso.scenario import GeoTiffTerrain
from gpso.terrain.frame import altitudes, local_frame
from gpso.terrain.validation import load_scenario
from tests.support.scenarios import needs_dem

GEOD = Geod(ellps="WGS84")


@pytest.fixture(scope="module")
def park():  # type: ignore[no-untyped-def]
    return local_frame(load_scenario("triangle")[0])


@given(st.floats(-2500, 2500), st.floats(-2500, 2500))
def test_round_trip_within_a_centimetre_over_5_km(x: float, y: float) -> None:
    frame = local_frame(load_scenario("triangle")[0])
    lat, lon = frame.geodetic(x, y)
    back_x, back_y = frame.local(lat, lon)
    assert math.hypot(float(back_x) - x, float(back_y) - y) < 0.01


@pytest.mark.parametrize(("x", "y", "azimuth"), [(1000, 0, 90), (0, 1000, 0), (-1000, 0, -90)])
def test_tangent_plane_agrees_with_geodesics_at_1_km(park, x: float, y: float, azimuth: float):  # type: ignore[no-untyped-def]
    lat0, lon0 = -33.87645951, 151.1918842
    lat, lon = park.geodetic(x, y)
    az, _, dist = GEOD.inv(lon0, lat0, float(lon), float(lat))
    assert dist == pytest.approx(1000.0, abs=0.01)
    assert az == pytest.approx(azimuth, abs=1e-4)


def test_origin_is_the_papers_p0(park) -> None:  # type: ignore[no-untyped-def]
    lat, lon = park.geodetic(0.0, 0.0)
    assert float(lat) == pytest.approx(-33.87645951, abs=1e-9)
    assert float(lon) == pytest.approx(151.1918842, abs=1e-9)


@needs_dem
def test_dem_frame_is_the_dem_crs_offset_by_the_origin() -> None:
    sc, base = load_scenario("diamond-s1")
    frame = local_frame(sc, base)
    lat, lon = frame.geodetic(100.0, 150.0)
    assert isinstance(sc.terrain, GeoTiffTerrain)
    e, n = sc.terrain.origin
    ref_lon, ref_lat = Transformer.from_crs("EPSG:28348", "EPSG:4326", always_xy=True).transform(
        e + 100.0, n + 150.0
    )
    assert float(lat) == pytest.approx(ref_lat, abs=1e-9)
    assert float(lon) == pytest.approx(ref_lon, abs=1e-9)
    assert -10.6 < float(lat) < -10.4 and 105.5 < float(lon) < 105.8  # Christmas Island
    x, y = frame.local(lat, lon)
    assert math.hypot(float(x) - 100.0, float(y) - 150.0) < 0.01


def test_altitude_frames() -> None:
    z, ground = np.array([20.0, 25.0]), np.array([50.0, 58.0])
    np.testing.assert_allclose(altitudes(z, ground, 50.0, "amsl"), [70.0, 83.0])
    np.testing.assert_allclose(altitudes(z, ground, 50.0, "terrain"), [20.0, 25.0])
    np.testing.assert_allclose(altitudes(z, ground, 50.0, "relative"), [20.0, 33.0])
    flat = np.zeros(2)
    np.testing.assert_allclose(altitudes(z, flat, 0.0, "relative"), z)  # flat: the AGL height


@given(st.floats(-5000, 5000), st.floats(-5000, 5000), st.floats(-80, 80), st.floats(0, 3000))
def test_the_frames_crs_is_its_tangent_plane(x: float, y: float, lat0: float, alt: float) -> None:
    """GDAL warps basemaps into ``frame.crs``: a local point must land where the frame (and so
    every export and upload) puts it, within 1 cm over 5 km, at any latitude and origin height."""
    sc = load_scenario("triangle")[0]
    sc = sc.model_copy(
        update={"geo_origin": sc.geo_origin.model_copy(update={"lat_deg": lat0, "alt_m": alt})}
    )
    frame = local_frame(sc)
    lat, lon = frame.geodetic(x, y)
    e, n = Transformer.from_crs("EPSG:4326", frame.crs, always_xy=True).transform(lon, lat)
    assert math.hypot(float(e) - x, float(n) - y) < 0.01


@needs_dem
def test_a_dem_frames_crs_is_the_dems() -> None:
    sc, base = load_scenario("diamond-s1")
    assert local_frame(sc, base).crs.to_epsg() == 28348
