"""The basemap store: offline imagery the operator brings (an orthophoto GeoTIFF or an MBTiles
package, what QGroundControl and Mission Planner users already carry), warped by GDAL into the
editor's map window.

Why GDAL (through rasterio) and no tile code of our own: it reads both formats natively (an
MBTiles package is a GDAL raster in Web Mercator with one overview per zoom level), picks the
overview that matches the requested resolution, and its warper reprojects into any CRS, so the
picture lands where the local frame (``gpso.terrain.frame.local_frame``: the DEM's CRS, or the
tangent plane at the geographic origin) puts the waypoints that are uploaded.

A file is accepted if GDAL reads it as a georeferenced GeoTIFF or MBTiles raster of 8-bit
grey (palette allowed), RGB or RGBA, within ``MAX_PIXELS``, and decodes. It is stored by content
hash, ``<sha256>.tif`` or ``<sha256>.mbtiles``: the client's file name is information only, never
used on disk.
"""

from __future__ import annotations

import hashlib
import io
import math
import shutil
import warnings
from pathlib import Path

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt
import numpy as np
import numpy.typing as npt
import rasterio
from pydantic import BaseModel, Field
from rasterio.enums import ColorInterp, Resampling
from rasterio.errors import NotGeoreferencedWarning, RasterioError
from rasterio.transform import Affine
from rasterio.transform import from_bounds as transform_from_bounds
from rasterio.warp import reproject, transform_bounds
from rasterio.windows import Window, from_bounds

from gpso.core.errors import Refused
from gpso.scenario import MapWindow
from gpso.terrain.frame import LocalFrame

__all__ = ["MAX_PIXELS", "BasemapInfo", "ingest", "window_png"]

#: The largest raster accepted, by its declared size (a 40 000 × 25 000 orthophoto): only
#: windows of it are ever read, but a header declaring more is refused before a pixel is read.
MAX_PIXELS = 1_000_000_000
#: The longest side of a rendered window (px); the source is read at most twice as fine.
MAX_RENDER_PX = 2048
#: What each format's file starts with: (suffix stored, the magic numbers).
_FORMATS = {
    ".tif": (b"II*\x00", b"MM\x00*", b"II+\x00", b"MM\x00+"),  # TIFF and BigTIFF
    ".mbtiles": (b"SQLite format 3\x00",),
}


class BasemapInfo(BaseModel):
    """What a stored basemap is."""

    id: str = Field(description="sha256 of the file.")
    file_name: str = Field(description="Stored as <id>.tif or <id>.mbtiles.")
    original_name: str = Field(description="The uploaded file's name (information only).")
    driver: str = Field(description="GDAL's driver: GTiff or MBTiles.")
    crs: str
    bounds_wgs84: tuple[float, float, float, float] = Field(
        description="west, south, east, north (degrees)"
    )
    resolution_m: float = Field(description="Ground size of a pixel at full resolution (m).")
    size: tuple[int, int] = Field(description="width, height in pixels")
    bands: int
    bytes: int


def _suffix(upload: Path) -> str:
    with upload.open("rb") as f:
        head = f.read(16)
    for suffix, magics in _FORMATS.items():
        if any(head.startswith(m) for m in magics):
            return suffix
    raise Refused("not a GeoTIFF or an MBTiles package (neither a TIFF nor SQLite file)")


def ingest(upload: Path, store_dir: Path, original_name: str) -> BasemapInfo:
    """Check ``upload`` and move it into ``store_dir`` by its hash; Refused if unusable.

    A rejected upload is deleted and leaves the store as it was.
    """
    typed = upload
    try:
        typed = upload.rename(upload.with_suffix(_suffix(upload)))  # GDAL tells MBTiles by it
        digest = hashlib.sha256()
        with typed.open("rb") as f:
            for chunk in iter(lambda: f.read(1 << 20), b""):
                digest.update(chunk)
        try:
            with warnings.catch_warnings():  # a non-georeferenced file is refused just below
                warnings.simplefilter("ignore", NotGeoreferencedWarning)
                ds = rasterio.open(typed)
            with ds:
                info = _describe(ds, digest.hexdigest(), original_name, typed)
                _check_decodes(ds)
        except RasterioError as e:
            raise Refused(f"not readable imagery (corrupt or truncated?): {e}") from None
        target = store_dir / info.file_name
        if not target.exists():
            shutil.move(typed, target)
        return info
    finally:
        upload.unlink(missing_ok=True)
        typed.unlink(missing_ok=True)


def _describe(ds: rasterio.DatasetReader, sha: str, original: str, path: Path) -> BasemapInfo:
    if ds.driver not in ("GTiff", "MBTiles"):
        raise Refused(f"GDAL reads it as {ds.driver}; a GeoTIFF or MBTiles is expected")
    if ds.crs is None or ds.transform.is_identity:
        raise Refused(
            "the image is not georeferenced (no CRS or geotransform): "
            "georeference it first (QGIS Georeferencer, gdal_translate -a_srs "
            "-a_ullr)"
        )
    pixels = ds.width * ds.height
    if pixels > MAX_PIXELS:
        raise Refused(
            f"the raster declares {ds.width} × {ds.height} = {pixels:,} "
            f"pixels; the limit is {MAX_PIXELS:,} (crop it: gdal_translate "
            "-projwin)"
        )
    if ds.count not in (1, 3, 4) or any(t != "uint8" for t in ds.dtypes):
        raise Refused(
            f"{ds.count} band(s) of {', '.join(sorted(set(ds.dtypes)))}: 8-bit "
            "grey, RGB or RGBA imagery is expected (gdal_translate -ot Byte "
            "-scale)"
        )
    west, south, east, north = transform_bounds(ds.crs, "EPSG:4326", *ds.bounds, densify_pts=21)
    centre_lat = math.radians(0.5 * (south + north))
    pixel = abs(ds.transform.a)
    if ds.crs.is_geographic:  # degrees → metres on the ground
        pixel *= 111_320.0 * math.cos(centre_lat)
    elif ds.crs.to_epsg() == 3857:  # Web Mercator's scale at the image's latitude
        pixel *= math.cos(centre_lat)
    return BasemapInfo(
        id=sha,
        file_name=f"{sha}{path.suffix}",
        original_name=original[:200],
        driver=ds.driver,
        crs=ds.crs.to_string(),
        bounds_wgs84=(west, south, east, north),
        resolution_m=pixel,
        size=(ds.width, ds.height),
        bands=ds.count,
        bytes=path.stat().st_size,
    )


def _check_decodes(ds: rasterio.DatasetReader) -> None:
    """Read the whole image at low resolution (its coarsest overview where it has them): a
    truncated or corrupt file fails here, not later in the editor."""
    scale = max(1, math.ceil(max(ds.width, ds.height) / 256))
    ds.read(1, out_shape=(max(1, ds.height // scale), max(1, ds.width // scale)))


def _rgba(
    ds: rasterio.DatasetReader, window: Window, shape: tuple[int, int]
) -> npt.NDArray[np.uint8]:
    """The window as RGBA (4, rows, cols): palette expanded, grey replicated, alpha from the
    alpha band or GDAL's mask (nodata, MBTiles' empty tiles)."""
    kwargs = {
        "window": window,
        "out_shape": shape,
        "resampling": Resampling.average,
        "boundless": False,
    }
    out = np.empty((4, *shape), dtype=np.uint8)
    if ds.count == 1:
        band = ds.read(1, **kwargs)
        if ds.colorinterp[0] == ColorInterp.palette:
            table = np.zeros((256, 4), dtype=np.uint8)
            for k, rgba in ds.colormap(1).items():
                table[k] = rgba
            out[:] = np.moveaxis(table[band], -1, 0)
        else:
            out[:3] = band
            out[3] = 255
    else:
        out[:3] = ds.read([1, 2, 3], **kwargs)
        out[3] = 255
    if ds.count == 4 and ds.colorinterp[3] == ColorInterp.alpha:
        out[3] = ds.read(4, **kwargs)
    else:
        out[3] = np.minimum(out[3], ds.read_masks(1, **kwargs))
    return out


def window_png(path: Path, frame: LocalFrame, window: MapWindow, max_px: int = 1024) -> bytes:
    """The basemap over exactly the map window, north up, ``max_px`` on the longer side (PNG,
    transparent where the imagery has no data or does not reach)."""
    max_px = max(16, min(max_px, MAX_RENDER_PX))
    ox, oy = frame.offset
    dst_bounds = (
        window.x_min_m + ox,
        window.y_min_m + oy,
        window.x_max_m + ox,
        window.y_max_m + oy,
    )
    width_m, height_m = window.x_max_m - window.x_min_m, window.y_max_m - window.y_min_m
    scale = max(width_m, height_m) / max_px
    cols, rows = max(1, round(width_m / scale)), max(1, round(height_m / scale))
    dst_transform = transform_from_bounds(*dst_bounds, cols, rows)
    dst = np.zeros((4, rows, cols), dtype=np.uint8)
    with rasterio.open(path) as ds:
        left, bottom, right, top = transform_bounds(frame.crs, ds.crs, *dst_bounds, densify_pts=21)
        b = ds.bounds
        left, bottom = max(left, min(b.left, b.right)), max(bottom, min(b.bottom, b.top))
        right, top = min(right, max(b.left, b.right)), min(top, max(b.bottom, b.top))
        if not (right > left and top > bottom):
            raise Refused("the basemap does not cover the map window", "basemap")
        win = from_bounds(left, bottom, right, top, ds.transform)
        win = win.round_offsets().round_lengths()
        win = win.intersection(Window(0, 0, ds.width, ds.height))
        # Read at most twice as fine as the picture (GDAL takes the matching overview).
        fine = 2 * max(cols, rows) / max(win.width, win.height)
        shape = (
            max(1, min(int(win.height), math.ceil(win.height * fine))),
            max(1, min(int(win.width), math.ceil(win.width * fine))),
        )
        src = _rgba(ds, win, shape)
        src_transform = ds.window_transform(win) @ Affine.scale(
            win.width / shape[1], win.height / shape[0]
        )
        reproject(
            src,
            dst,
            src_transform=src_transform,
            src_crs=ds.crs,
            dst_transform=dst_transform,
            dst_crs=frame.crs,
            resampling=Resampling.bilinear,
        )
    buf = io.BytesIO()
    plt.imsave(buf, np.moveaxis(dst, 0, -1), format="png")
    return buf.getvalue()
