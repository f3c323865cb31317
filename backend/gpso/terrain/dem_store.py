"""The DEM store: uploaded GeoTIFFs checked with rasterio and kept by content hash.

A file is accepted only if GDAL reads it as a GeoTIFF with one band, a projected CRS in metres
(a geographic CRS is refused with the command that reprojects it: picking a UTM zone silently
would move the map), north-up, readable to the last row, and not entirely nodata. It is stored
as ``<sha256>.tif``: the client's file name is kept as information only, never used on disk.
Scenarios then name it by that file name (``terrain.path``).
"""

from __future__ import annotations

import hashlib
import math
import shutil
import warnings
from pathlib import Path

import numpy as np
import rasterio
from pydantic import BaseModel, Field
from pyproj import CRS
from rasterio.errors import NotGeoreferencedWarning, RasterioError
from rasterio.windows import from_bounds

from gpso.core.errors import Refused
from gpso.terrain import TerrainError, check_dem
from gpso.terrain.datum import describe as describe_heights
from gpso.terrain.placement import cell_sides_m
from gpso.terrain.relief import hillshade_png

__all__ = [
    "MAX_CELLS",
    "MAX_HEIGHT_CELLS",
    "DemInfo",
    "HeightsGrid",
    "heights",
    "ingest",
    "preview_png",
]

#: The largest DEM accepted, in cells (e.g. 7000 × 7000; ~0.45 GB as float64 with its mask
#: when read whole on upload): refused by its declared size before a cell is read, so that a
#: small file declaring a huge (sparse) raster cannot take the server's memory.
MAX_CELLS = 50_000_000
#: The most cells one ``heights`` answer holds (about 20 MB of JSON).
MAX_HEIGHT_CELLS = 1_000_000


class DemInfo(BaseModel):
    """What a stored DEM is."""

    id: str = Field(description="sha256 of the file; the DEM is stored as <id>.tif.")
    file_name: str = Field(description="The name scenarios use in terrain.path.")
    original_name: str = Field(description="The uploaded file's name (information only).")
    crs: str
    epsg: int | None
    crs_units: str = Field(description="The unit of the CRS's coordinates (metre, degree, …).")
    heights: str = Field(
        description="What the heights are measured from (its vertical datum), and how they are "
        "made AMSL: e.g. 'no vertical datum declared: heights taken as AMSL'."
    )
    bounds: tuple[float, float, float, float] = Field(
        description="left, bottom, right, top, in the CRS's units"
    )
    resolution_m: tuple[float, float] = Field(
        description="A cell's east and north sides in metres on the ground (at the centre)."
    )
    size: tuple[int, int] = Field(description="width, height in cells")
    min_m: float
    max_m: float
    nodata_share: float = Field(ge=0.0, le=1.0)
    bytes: int


class HeightsGrid(BaseModel):
    """Ground heights (m) on a regular grid, rows from south to north, for views and editors."""

    x: list[float] = Field(description="Easting of each column, DEM CRS.")
    y: list[float] = Field(description="Northing of each row, DEM CRS.")
    z: list[list[float | None]] = Field(description="z[row][column]; null where nodata.")


def ingest(upload: Path, store_dir: Path, original_name: str) -> DemInfo:
    """Check ``upload`` and move it into ``store_dir`` as <sha256>.tif; Refused if unusable.

    A rejected upload is deleted and leaves the store as it was.
    """
    try:
        digest = hashlib.sha256()
        with upload.open("rb") as f:
            for chunk in iter(lambda: f.read(1 << 20), b""):
                digest.update(chunk)
        try:
            with warnings.catch_warnings():  # a non-georeferenced file is refused just below
                warnings.simplefilter("ignore", NotGeoreferencedWarning)
                ds = rasterio.open(upload)
            with ds:
                check_dem(ds)
                _check_declared_size(ds)
                data = ds.read(1, masked=True)
                info = _describe(ds, data, digest.hexdigest(), original_name, upload)
        except TerrainError as e:
            raise Refused(e.message) from None
        except RasterioError as e:
            raise Refused(f"not a readable GeoTIFF (corrupt or truncated?): {e}") from None
        target = store_dir / info.file_name
        if not target.exists():
            shutil.move(upload, target)
        return info
    finally:
        upload.unlink(missing_ok=True)


def _check_declared_size(ds: rasterio.DatasetReader) -> None:
    """Refuse a raster by its header alone: more cells than the server reads whole."""
    cells = ds.width * ds.height
    if cells > MAX_CELLS:
        raise Refused(
            f"the raster declares {ds.width} × {ds.height} = {cells:,} cells; the limit is "
            f"{MAX_CELLS:,} (crop it: gdal_translate -projwin)"
        )


def _describe(
    ds: rasterio.DatasetReader, data: np.ma.MaskedArray, sha: str, original: str, path: Path
) -> DemInfo:
    values = np.ma.masked_invalid(data.astype(np.float64))
    total = values.size
    valid = int(values.count())
    if valid == 0:
        raise Refused("every cell is nodata: the DEM holds no heights")
    b = ds.bounds
    crs = CRS.from_user_input(ds.crs)
    units = (crs.axis_info[0].unit_name or "unknown") if crs.axis_info else "unknown"
    t = ds.transform
    centre = ((b.left + b.right) / 2, (b.bottom + b.top) / 2)
    return DemInfo(
        id=sha,
        file_name=f"{sha}.tif",
        original_name=original[:200],
        crs=ds.crs.to_string(),
        epsg=ds.crs.to_epsg(),
        crs_units=units,
        heights=describe_heights(crs),
        bounds=(b.left, b.bottom, b.right, b.top),
        resolution_m=cell_sides_m(crs, t.a, t.e, centre),
        size=(ds.width, ds.height),
        min_m=float(values.min()),
        max_m=float(values.max()),
        nodata_share=1.0 - valid / total,
        bytes=path.stat().st_size,
    )


def preview_png(path: Path, max_px: int = 800) -> bytes:
    """A hillshade of the DEM (PNG), at most ``max_px`` on its longer side."""
    with rasterio.open(path) as ds:
        scale = max(1, math.ceil(max(ds.width, ds.height) / max_px))
        out_shape = (max(1, ds.height // scale), max(1, ds.width // scale))
        data = ds.read(1, masked=True, out_shape=out_shape).astype(np.float64)
        dx, dy = ds.transform.a * scale, -ds.transform.e * scale
    filled = np.ma.filled(data, np.nan)
    filled = np.where(np.isfinite(filled), filled, np.nanmin(filled))
    return hillshade_png(filled, dx, dy, north_up_rows=True)


def heights(
    path: Path, bbox: tuple[float, float, float, float] | None, step_m: float
) -> HeightsGrid:
    """Heights inside ``bbox`` (left, bottom, right, top in the DEM CRS; all if None), sampled
    every ``step_m`` metres (at least one cell)."""
    with rasterio.open(path) as ds:
        b = ds.bounds
        left, bottom, right, top = bbox or (b.left, b.bottom, b.right, b.top)
        left, bottom = max(left, b.left), max(bottom, b.bottom)
        right, top = min(right, b.right), min(top, b.top)
        if not (right > left and top > bottom):
            raise Refused("the bbox does not overlap the DEM", "bbox")
        win = from_bounds(left, bottom, right, top, ds.transform).round_offsets().round_lengths()
        cell = ds.transform.a
        every = max(1, round(step_m / cell))
        rows = max(1, int(win.height) // every)
        cols = max(1, int(win.width) // every)
        if rows * cols > MAX_HEIGHT_CELLS:
            raise Refused(
                f"{cols} × {rows} samples exceed the limit of {MAX_HEIGHT_CELLS:,}: "
                "use a larger step or a smaller bbox",
                "step",
            )
        data = ds.read(1, window=win, masked=True, out_shape=(rows, cols)).astype(np.float64)
        t = ds.window_transform(win)
        xs = [t.c + (j + 0.5) * t.a * win.width / cols for j in range(cols)]
        ys = [t.f + (i + 0.5) * t.e * win.height / rows for i in range(rows)]
    z = np.ma.masked_invalid(data)[::-1].tolist(None)  # rows south → north, nodata as None
    return HeightsGrid(x=xs, y=ys[::-1], z=z)
