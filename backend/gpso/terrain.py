"""Terrain: DEM loading (rasterio), coverage checks, cropping and bilinear height sampling.

The planner reads terrain as a ``HeightGrid``: a plain float64 array of ground elevations (metres
AMSL) on a regular grid in the local frame, row ``iy`` at ``y = y0 + iy * dy`` (rows run north),
column ``ix`` at ``x = x0 + ix * dx``. ``ground_at`` samples it bilinearly inside numba kernels.

DEM rules: one band; for ``units="crs"`` a projected CRS in metres, north-up; nodata cells are
masked and, like negative elevations (sea), set to 0 m, as the authors' SPSO code does with
``H(H < 0) = 0``.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Protocol

import numpy as np
import numpy.typing as npt
import rasterio
from rasterio.errors import RasterioIOError
from rasterio.windows import Window

from gpso.jit import kernel
from gpso.scenario import FlatTerrain, GeoTiffTerrain, MapWindow
from gpso.settings import Folders

__all__ = [
    "DemFolders",
    "HeightGrid",
    "Sited",
    "TerrainError",
    "check_dem",
    "dem_problems",
    "dem_search_path",
    "ground_at",
    "load_height_grid",
    "resolve_dem",
    "write_synthetic_dem",
]

#: Cells of margin read around the window so that bilinear sampling at its edge is exact.
MARGIN_CELLS = 2


#: Extra folders where DEM file names are looked up (a scenario's folder, the DEM store).
DemFolders = Path | Sequence[Path] | None


class Sited(Protocol):
    """Anything with a terrain and a map window: a Scenario, or the editor's terrain request."""

    @property
    def terrain(self) -> FlatTerrain | GeoTiffTerrain: ...

    @property
    def window(self) -> MapWindow: ...


class TerrainError(ValueError):
    """A DEM that cannot be used: missing, unreadable, wrong kind, or not covering the window."""

    def __init__(self, loc: tuple[str, ...], message: str) -> None:
        super().__init__(message)
        self.loc = loc
        self.message = message


@dataclass(frozen=True)
class HeightGrid:
    """Ground elevation (m AMSL) on a regular local grid; see the module docstring."""

    heights: npt.NDArray[np.float64]
    x0: float
    y0: float
    dx: float
    dy: float

    def sample(self, x: npt.ArrayLike, y: npt.ArrayLike) -> npt.NDArray[np.float64]:
        """Bilinear ground elevation at local (x, y), clamped to the grid's edge."""
        xs = np.asarray(x, dtype=np.float64)
        ys = np.broadcast_to(np.asarray(y, dtype=np.float64), xs.shape)
        out = np.empty(xs.size, dtype=np.float64)
        _sample_many(
            self.heights, self.x0, self.y0, self.dx, self.dy,
            np.ascontiguousarray(xs).reshape(-1), np.ascontiguousarray(ys).reshape(-1), out,
        )  # fmt: skip
        return out.reshape(xs.shape)

    @property
    def cell_m(self) -> float:
        return min(self.dx, self.dy)


@kernel(inline=True)
def ground_at(heights, x0, y0, dx, dy, x, y):  # type: ignore[no-untyped-def]
    """Bilinear interpolation of ``heights`` at local (x, y); outside the grid, its edge."""
    ny, nx = heights.shape
    fx = min(max((x - x0) / dx, 0.0), nx - 1.0)
    fy = min(max((y - y0) / dy, 0.0), ny - 1.0)
    # Unsigned indices: numba then needs no negative-index wraparound, and the loops that call
    # this (one per candidate path) vectorise.
    one = np.uint64(1)
    ix = min(np.uint64(fx), np.uint64(nx - 2))
    iy = min(np.uint64(fy), np.uint64(ny - 2))
    tx = fx - np.float64(ix)
    ty = fy - np.float64(iy)
    h00 = heights[iy, ix]
    h01 = heights[iy, ix + one]
    h10 = heights[iy + one, ix]
    h11 = heights[iy + one, ix + one]
    return (h00 * (1.0 - tx) + h01 * tx) * (1.0 - ty) + (h10 * (1.0 - tx) + h11 * tx) * ty


@kernel
def _sample_many(heights, x0, y0, dx, dy, xs, ys, out):  # type: ignore[no-untyped-def]
    for i in range(xs.shape[0]):
        out[i] = ground_at(heights, x0, y0, dx, dy, xs[i], ys[i])


def dem_search_path(base_dir: DemFolders = None) -> list[Path]:
    """Folders searched for a DEM given by file name, in order: ``Folders.dem_folders`` (the
    read-only DEM folder $GPSO_DEM_DIR, the upload store, the bundled DEMs), then ``base_dir``
    (one folder or several: e.g. a scenario file's own folder)."""
    folders = list(Folders().dem_folders)
    if isinstance(base_dir, Path):
        folders.append(base_dir)
    elif base_dir is not None:
        folders.extend(base_dir)
    return folders


def resolve_dem(path: str, base_dir: DemFolders = None) -> Path:
    """The DEM file named by a scenario: an existing absolute path, or a name in the search path."""
    p = Path(path)
    if p.is_absolute():
        if p.is_file():
            return p
        raise TerrainError(("terrain", "path"), f"DEM file {path!r} does not exist")
    for folder in dem_search_path(base_dir):
        if (folder / p).is_file():
            return folder / p
    # The folders are the server's business: a client is told the name only.
    raise TerrainError(("terrain", "path"), f"no DEM named {path!r} in the DEM folders")


def _window_in_dem(
    ds: rasterio.DatasetReader, terrain: GeoTiffTerrain, window: MapWindow
) -> tuple[float, float, float, float]:
    """The map window in the DEM's own coordinates (CRS metres, or 1-based pixels)."""
    if terrain.units == "pixels":
        return window.x_min_m, window.y_min_m, window.x_max_m, window.y_max_m
    ox, oy = terrain.origin
    return ox + window.x_min_m, oy + window.y_min_m, ox + window.x_max_m, oy + window.y_max_m


def check_dem(ds: rasterio.DatasetReader, units: str = "crs") -> None:
    """Refuse a raster that is not a usable DEM: GeoTIFF, one band, north-up, and (for
    ``units="crs"``) a projected CRS in metres. Raises TerrainError saying why."""
    loc = ("terrain", "path")
    if ds.driver != "GTiff":
        raise TerrainError(loc, f"GDAL reads this file as {ds.driver}, not GeoTIFF: only "
                           "GeoTIFF is accepted")  # fmt: skip
    if ds.count != 1:
        raise TerrainError(loc, f"a DEM has one band; this file has {ds.count}")
    t = ds.transform
    if t.b != 0.0 or t.d != 0.0 or t.a <= 0.0 or t.e >= 0.0:
        raise TerrainError(loc, "the raster is rotated or south-up; a north-up grid is required")
    if units == "crs":
        if ds.crs is None:
            raise TerrainError(loc, "the GeoTIFF has no CRS")
        if not ds.crs.is_projected:
            raise TerrainError(
                loc,
                f"the CRS ({ds.crs.to_string()}) is geographic (degrees); reproject the DEM to "
                "a projected CRS in metres first, e.g. gdalwarp -t_srs EPSG:<its UTM zone>",
            )
        linear = (ds.crs.linear_units or "").lower()
        if linear not in ("metre", "meter", "m", "metres", "meters"):
            raise TerrainError(loc, f"the CRS units are {linear!r}; metres are required")


def _pixel_bounds(ds: rasterio.DatasetReader, terrain: GeoTiffTerrain) -> tuple[float, ...]:
    """The DEM's extent, in the same coordinates as ``_window_in_dem``."""
    if terrain.units == "pixels":
        return 1.0, 1.0, float(ds.width), float(ds.height)
    b = ds.bounds
    return b.left, b.bottom, b.right, b.top


def dem_problems(scenario: Sited, base_dir: DemFolders = None) -> list[tuple[tuple, str]]:
    """Problems that need the DEM file itself: missing, unusable, or not covering the window."""
    terrain = scenario.terrain
    if not isinstance(terrain, GeoTiffTerrain):
        return []
    try:
        path = resolve_dem(terrain.path, base_dir)
        with rasterio.open(path) as ds:
            check_dem(ds, terrain.units)
            left, bottom, right, top = _window_in_dem(ds, terrain, scenario.window)
            dl, db, dr, dt = _pixel_bounds(ds, terrain)
    except TerrainError as e:
        return [(e.loc, e.message)]
    except RasterioIOError as e:  # GDAL's text names the file by its full path: not for clients
        reason = str(e).replace(str(path), path.name)
        return [(("terrain", "path"), f"cannot read DEM {terrain.path!r}: {reason}")]
    if left < dl or bottom < db or right > dr or top > dt:
        return [
            (
                ("window",),
                f"the DEM covers [{dl:.1f}, {dr:.1f}] x [{db:.1f}, {dt:.1f}] but the window needs "
                f"[{left:.1f}, {right:.1f}] x [{bottom:.1f}, {top:.1f}]",
            )
        ]
    return []


def load_height_grid(scenario: Sited, base_dir: DemFolders = None) -> HeightGrid:
    """The scenario's terrain as a HeightGrid covering its window (plus a small margin)."""
    terrain, window = scenario.terrain, scenario.window
    if not isinstance(terrain, GeoTiffTerrain):
        h = np.full((2, 2), terrain.elevation_m, dtype=np.float64)
        return HeightGrid(
            h,
            window.x_min_m,
            window.y_min_m,
            window.x_max_m - window.x_min_m,
            window.y_max_m - window.y_min_m,
        )
    problems = dem_problems(scenario, base_dir)
    if problems:
        loc, message = problems[0]
        raise TerrainError(loc, message)
    with rasterio.open(resolve_dem(terrain.path, base_dir)) as ds:
        if terrain.units == "pixels":
            return _read_pixels(ds, window)
        return _read_crs(ds, terrain, window)


def _clean(a: np.ma.MaskedArray) -> npt.NDArray[np.float64]:
    data = np.ma.filled(a.astype(np.float64), 0.0)
    data[~np.isfinite(data)] = 0.0
    return np.maximum(data, 0.0)


def _read_crs(ds: rasterio.DatasetReader, terrain: GeoTiffTerrain, window: MapWindow) -> HeightGrid:
    ox, oy = terrain.origin
    inv = ~ds.transform
    c0, r0 = inv @ (ox + window.x_min_m, oy + window.y_max_m)
    c1, r1 = inv @ (ox + window.x_max_m, oy + window.y_min_m)
    col0 = max(math.floor(c0 - 0.5) - MARGIN_CELLS, 0)
    row0 = max(math.floor(r0 - 0.5) - MARGIN_CELLS, 0)
    col1 = min(math.ceil(c1 - 0.5) + MARGIN_CELLS, ds.width - 1)
    row1 = min(math.ceil(r1 - 0.5) + MARGIN_CELLS, ds.height - 1)
    win = Window(col0, row0, col1 - col0 + 1, row1 - row0 + 1)
    data = _clean(ds.read(1, window=win, masked=True))[::-1].copy()
    dx, dy = ds.transform.a, -ds.transform.e
    # Cell centres: column c at easting left + (c + 0.5) dx; the flipped row 0 is the window's
    # southmost row.
    x0 = ds.transform.c + (col0 + 0.5) * dx - ox
    y0 = ds.transform.f - (row1 + 0.5) * dy - oy
    return HeightGrid(np.ascontiguousarray(data), x0, y0, dx, dy)


def _read_pixels(ds: rasterio.DatasetReader, window: MapWindow) -> HeightGrid:
    # The authors' convention: x is the 1-based column, y the 1-based row from the top.
    col0 = max(math.floor(window.x_min_m) - 1 - MARGIN_CELLS, 0)
    row0 = max(math.floor(window.y_min_m) - 1 - MARGIN_CELLS, 0)
    col1 = min(math.ceil(window.x_max_m) - 1 + MARGIN_CELLS, ds.width - 1)
    row1 = min(math.ceil(window.y_max_m) - 1 + MARGIN_CELLS, ds.height - 1)
    win = Window(col0, row0, col1 - col0 + 1, row1 - row0 + 1)
    data = _clean(ds.read(1, window=win, masked=True))
    return HeightGrid(np.ascontiguousarray(data), col0 + 1.0, row0 + 1.0, 1.0, 1.0)


def write_synthetic_dem(
    path: Path,
    *,
    size: tuple[int, int] = (160, 160),
    cell_m: float = 5.0,
    origin: tuple[float, float] = (334000.0, 6250000.0),
    epsg: int = 32756,
    seed: int = 7,
) -> Path:
    """Write a deterministic hilly GeoTIFF (sum of Gaussian hills on a gentle slope).

    It gives a fresh clone a terrain demo without the real DEM. Default CRS: WGS 84 / UTM 56S
    (Sydney), default origin near the paper's park.
    """
    ny, nx = size
    rng = np.random.default_rng(seed)
    ys, xs = np.mgrid[0:ny, 0:nx].astype(np.float64)
    h = 40.0 + 0.05 * xs + 0.03 * ys
    for _ in range(9):
        cx, cy = rng.uniform(0, nx), rng.uniform(0, ny)
        s = rng.uniform(8, 30)
        h += rng.uniform(5, 25) * np.exp(-((xs - cx) ** 2 + (ys - cy) ** 2) / (2 * s * s))
    transform = rasterio.transform.from_origin(origin[0], origin[1] + ny * cell_m, cell_m, cell_m)
    path.parent.mkdir(parents=True, exist_ok=True)
    with rasterio.open(
        path,
        "w",
        driver="GTiff",
        width=nx,
        height=ny,
        count=1,
        dtype="float32",
        crs=f"EPSG:{epsg}",
        transform=transform,
        nodata=-9999.0,
        compress="deflate",
    ) as dst:
        dst.write(h[::-1].astype(np.float32), 1)
    return path
