"""Basemaps: an orthophoto GeoTIFF and an MBTiles package uploaded, stored by hash, and warped
into the map window where the local frame puts the waypoints; files that must be refused."""

from __future__ import annotations

import hashlib
import io
import math
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import rasterio
import rasterio.shutil
from fastapi.testclient import TestClient
from PIL import Image
from pyproj import Geod, Transformer
from rasterio.transform import from_origin

from gpso.core.settings import Settings
from gpso.terrain.synthetic import write_synthetic_dem
from tests.support.api import api_client

#: The default geographic origin of a flat map (the paper's P0).
LAT0, LON0 = -33.87645951, 151.1918842
GREEN = (40, 180, 40)
RED = (250, 20, 20)


def _upload(client: TestClient, path: Path, url: str = "/api/basemaps", name: str = "") -> Any:
    with path.open("rb") as f:
        return client.post(url, files={"file": (name or path.name, f, "application/octet-stream")})


def _image(
    path: Path, crs: str, transform: Any, shape: tuple[int, int], red: tuple[slice, slice]
) -> Path:
    """An RGB GeoTIFF: green everywhere, a red block at ``red`` (rows, cols)."""
    data = np.empty((3, *shape), dtype=np.uint8)
    for band, value in enumerate(GREEN):
        data[band] = value
    for band, value in enumerate(RED):
        data[band][red] = value
    with rasterio.open(
        path,
        "w",
        driver="GTiff",
        width=shape[1],
        height=shape[0],
        count=3,
        dtype="uint8",
        crs=crs,
        transform=transform,
    ) as dst:
        dst.write(data)
    return path


def _pixel(png: bytes, col: int, row: int) -> tuple[int, ...]:
    return tuple(int(v) for v in np.asarray(Image.open(io.BytesIO(png)).convert("RGBA"))[row, col])


def _is(colour: tuple[int, ...], rgb: tuple[int, int, int]) -> bool:
    return colour[3] == 255 and all(abs(a - b) <= 12 for a, b in zip(colour, rgb, strict=False))


def _flat(window: float = 800.0) -> dict[str, Any]:
    return {
        "terrain": {"kind": "flat"},
        "window": {"x_min_m": 0, "x_max_m": window, "y_min_m": 0, "y_max_m": window},
        "geo_origin": {"lat_deg": LAT0, "lon_deg": LON0},
    }


def _lonlat(x: float, y: float) -> tuple[float, float]:
    """Where local (x, y) is by a geodesic from the origin (independent of the frame's code;
    within a millimetre of the tangent plane at these distances)."""
    lon, lat, _ = Geod(ellps="WGS84").fwd(
        LON0, LAT0, math.degrees(math.atan2(x, y)), math.hypot(x, y)
    )
    return lon, lat


def test_an_orthophoto_lands_where_the_dem_frame_puts_the_waypoints(
    client: TestClient, settings: Settings, tmp_path: Path
) -> None:
    """Synthetic DEM over E 334000-334800, N 6250000-6250800 (UTM 56S); an orthophoto of 1 m
    pixels with a 20 m red square centred at E 334300, N 6250500, i.e. local (300, 500). At 2 m
    per picture pixel over the 800 m window that is column 150, row (800 - 500) / 2 = 150."""
    hills = write_synthetic_dem(tmp_path / "hills.tif").read_bytes()
    dem = client.post("/api/dems", files={"file": ("hills.tif", hills, "image/tiff")})
    assert dem.status_code == 201, dem.text
    corner = from_origin(334000.0, 6250800.0, 1.0, 1.0)
    photo = _image(
        tmp_path / "ortho.tif", "EPSG:32756", corner, (800, 800), (slice(290, 310), slice(290, 310))
    )
    r = _upload(client, photo, name="../../etc/ortho photo.tif")
    assert r.status_code == 201, r.text
    info = r.json()
    sha = hashlib.sha256(photo.read_bytes()).hexdigest()
    assert info["id"] == sha and info["file_name"] == f"{sha}.tif"
    assert info["original_name"] == "../../etc/ortho photo.tif"  # text, never a path
    assert sorted(p.name for p in settings.basemap_store.iterdir()) == [f"{sha}.tif"]
    assert info["driver"] == "GTiff" and info["bands"] == 3 and info["size"] == [800, 800]
    assert info["resolution_m"] == 1.0
    west, south, east, north = info["bounds_wgs84"]
    assert 151.1 < west < east < 151.3 and -34.0 < south < north < -33.8
    assert client.get("/api/basemaps").json() == [info]
    body = {
        "terrain": {
            "kind": "geotiff",
            "path": dem.json()["file_name"],
            "origin": [334000.0, 6250000.0],
            "units": "crs",
        },
        "window": {"x_min_m": 0, "x_max_m": 800, "y_min_m": 0, "y_max_m": 800},
    }
    png = client.post(f"/api/basemaps/{sha}/window.png?size=400", json=body)
    assert png.status_code == 200, png.text
    assert png.headers["content-type"] == "image/png"
    assert Image.open(io.BytesIO(png.content)).size == (400, 400)
    assert _is(_pixel(png.content, 150, 150), RED)
    for col, row in [(150 + 8, 150), (150, 150 - 8), (10, 390), (390, 10)]:
        assert _is(_pixel(png.content, col, row), GREEN), (col, row)
    # A window reaching past the photo is transparent there, not stretched.
    body["window"] = {"x_min_m": 400, "x_max_m": 1200, "y_min_m": 0, "y_max_m": 800}
    wide = client.post(f"/api/basemaps/{sha}/window.png?size=400", json=body)
    assert wide.status_code == 200, wide.text
    assert _is(_pixel(wide.content, 100, 200), GREEN)
    assert _pixel(wide.content, 300, 200)[3] == 0


def test_geographic_imagery_and_mbtiles_land_on_a_flat_maps_tangent_plane(
    client: TestClient, tmp_path: Path
) -> None:
    """A flat map is placed by its geographic origin: a red square at local (300, 200) (by a
    geodesic from the origin) in a WGS84 GeoTIFF and in an MBTiles package (Web Mercator tiles,
    as GDAL writes them) shows at column 150, row (800 - 200) / 2 = 300."""
    lon, lat = _lonlat(300.0, 200.0)
    step = 1e-5  # degrees: about 0.9 m east, 1.1 m north
    west, north = LON0 - 0.002, LAT0 + 0.009
    col, row = round((lon - west) / step), round((north - lat) / step)
    photo = _image(
        tmp_path / "geo.tif",
        "EPSG:4326",
        from_origin(west, north, step, step),
        (1100, 1100),
        (slice(row - 8, row + 8), slice(col - 10, col + 10)),
    )
    to_merc = Transformer.from_crs("EPSG:4326", "EPSG:3857", always_xy=True)
    mx, my = to_merc.transform(lon, lat)
    x0, y0 = to_merc.transform(west, north)
    merc = _image(
        tmp_path / "merc.tif",
        "EPSG:3857",
        from_origin(x0, y0, 1.0, 1.0),
        (1400, 1400),
        (
            slice(round(y0 - my) - 10, round(y0 - my) + 10),
            slice(round(mx - x0) - 10, round(mx - x0) + 10),
        ),
    )
    tiles = tmp_path / "area.mbtiles"
    rasterio.shutil.copy(merc, tiles, driver="MBTiles")
    for path, driver in [(photo, "GTiff"), (tiles, "MBTiles")]:
        r = _upload(client, path)
        assert r.status_code == 201, r.text
        info = r.json()
        assert info["driver"] == driver
        png = client.post(f"/api/basemaps/{info['id']}/window.png?size=400", json=_flat())
        assert png.status_code == 200, png.text
        assert _is(_pixel(png.content, 150, 300), RED), driver
        for c, rr in [(150 + 10, 300), (150, 300 + 10), (20, 20)]:
            assert _is(_pixel(png.content, c, rr), GREEN), (driver, c, rr)
    assert [b["driver"] for b in client.get("/api/basemaps").json()] == ["GTiff", "MBTiles"]
    assert client.get("/api/basemaps").json()[1]["file_name"].endswith(".mbtiles")


def _uint16(path: Path) -> Path:
    with rasterio.open(
        path,
        "w",
        driver="GTiff",
        width=8,
        height=8,
        count=1,
        dtype="uint16",
        crs="EPSG:32756",
        transform=from_origin(0, 8, 1, 1),
    ) as dst:
        dst.write(np.zeros((1, 8, 8), dtype=np.uint16))
    return path


def _plain_tiff(path: Path) -> Path:
    Image.new("RGB", (8, 8), GREEN).save(path, format="TIFF")
    return path


def _truncated(path: Path, tmp_path: Path) -> Path:
    full = _image(
        tmp_path / "full.tif",
        "EPSG:32756",
        from_origin(0, 400, 1, 1),
        (400, 400),
        (slice(0, 1), slice(0, 1)),
    ).read_bytes()
    path.write_bytes(full[: len(full) // 3])
    return path


@pytest.mark.parametrize(
    ("make", "reason"),
    [
        (lambda p, t: (p.write_text("just text\n"), p)[1], "neither a TIFF nor SQLite"),
        (lambda p, t: _plain_tiff(p), "not georeferenced"),
        (lambda p, t: _uint16(p), "8-bit"),
        (_truncated, "corrupt or truncated"),
    ],
    ids=["text", "no-georeference", "16-bit", "truncated"],
)
def test_refused_files_name_the_reason_and_leave_the_store_as_it_was(
    client: TestClient, settings: Settings, tmp_path: Path, make: Any, reason: str
) -> None:
    r = _upload(client, make(tmp_path / "bad.tif", tmp_path))
    assert r.status_code == 422, r.text
    body = r.json()
    assert body["errors"][0]["loc"] == "file" and reason in body["errors"][0]["message"]
    assert client.get("/api/basemaps").json() == []
    assert not settings.basemap_store.exists() or list(settings.basemap_store.iterdir()) == []


def test_what_a_window_cannot_show_is_a_named_422(client: TestClient, tmp_path: Path) -> None:
    photo = _image(
        tmp_path / "o.tif",
        "EPSG:32756",
        from_origin(334000.0, 6250800.0, 1.0, 1.0),
        (100, 100),
        (slice(0, 1), slice(0, 1)),
    )
    sha = _upload(client, photo).json()["id"]
    far = client.post(f"/api/basemaps/{sha}/window.png", json=_flat())  # Sydney ≠ this photo
    assert far.status_code == 422
    assert far.json()["errors"][0] == {
        "loc": "basemap",
        "message": "the basemap does not cover the map window",
    }
    pixels = {**_flat(), "terrain": {"kind": "geotiff", "path": "hills.tif", "units": "pixels"}}
    r = client.post(f"/api/basemaps/{sha}/window.png", json=pixels)
    assert r.status_code == 422 and r.json()["errors"][0]["loc"] == "terrain.units"
    r = client.post(
        f"/api/basemaps/{sha}/window.png",
        json={**_flat(), "terrain": {"kind": "geotiff", "path": "/etc/passwd"}},
    )
    assert r.status_code == 422 and r.json()["errors"][0]["loc"] == "terrain.path"
    assert client.post(f"/api/basemaps/{'0' * 64}/window.png", json=_flat()).status_code == 404
    nan = '{"terrain": {"kind": "flat"}, "window": {"x_min_m": 0, "x_max_m": NaN}}'
    r = client.post(
        f"/api/basemaps/{sha}/window.png", content=nan, headers={"content-type": "application/json"}
    )
    assert r.status_code == 422 and r.json()["errors"][0]["loc"] == "window.x_max_m"
    huge = client.post(f"/api/basemaps/{sha}/window.png?size=99999", json=_flat())
    assert huge.status_code == 422 and huge.json()["errors"][0]["loc"] == "size"


def test_an_upload_past_the_limit_is_413_and_nothing_is_kept(tmp_path: Path) -> None:
    settings = Settings(data_dir=tmp_path / "d", workers=1, max_request_mb=0.01, viz_port=-1)
    photo = _image(
        tmp_path / "big.tif",
        "EPSG:32756",
        from_origin(0, 400, 1, 1),
        (400, 400),
        (slice(0, 1), slice(0, 1)),
    )
    with api_client(settings, run_jobs=False) as client:
        r = _upload(client, photo)
        assert r.status_code == 413, r.text
        assert "exceeds 0.01 MB" in r.json()["message"]
        assert not settings.basemap_store.exists() or list(settings.basemap_store.iterdir()) == []
