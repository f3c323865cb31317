"""Terrain as the planner reads it: a ``HeightGrid`` of ground elevations cropped from a DEM
(rasterio), sampled bilinearly inside numba kernels.

A ``HeightGrid`` is a plain float64 array of ground elevations (metres AMSL) on a regular grid in
the local frame, row ``iy`` at ``y = y0 + iy * dy`` (rows run north), column ``ix`` at
``x = x0 + ix * dx``. ``ground_at`` samples it bilinearly inside numba kernels.

Nodata cells are masked and, like negative elevations (sea), set to 0 m, as the authors' SPSO
code does with ``H(H < 0) = 0``.

A DEM whose CRS does not measure metres on the ground over the window (``placement``) is warped
by GDAL (rasterio.warp.reproject, bilinear) into the local tangent plane, on square cells of
the DEM's own cell size in metres; the few margin cells past the DEM's edge take the nearest
edge cell's height, as ``ground_at`` holds the grid's edge. Heights on the ellipsoid become
heights above the geoid (``datum``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt
import rasterio
from affine import Affine
from pyproj import CRS, Transformer
from rasterio.merge import merge
from rasterio.transform import from_origin
from rasterio.warp import Resampling, reproject, transform_bounds
from rasterio.windows import Window, from_bounds

from gpso.core.jit import kernel
from gpso.scenario import GeoTiffTerrain, MapWindow
from gpso.terrain.datum import ellipsoidal_to_amsl, vertical_datum
from gpso.terrain.dem import DemFolders, Sited, TerrainError, dem_problems, open_dems
from gpso.terrain.placement import Placement, cell_size_m, place_dem

__all__ = ["HeightGrid", "ground_at", "load_height_grid"]

#: Cells of margin read around the window so that bilinear sampling at its edge is exact.
MARGIN_CELLS = 2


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
            self.heights,
            self.x0,
            self.y0,
            self.dx,
            self.dy,
            np.ascontiguousarray(xs).reshape(-1),
            np.ascontiguousarray(ys).reshape(-1),
            out,
        )
        return out.reshape(xs.shape)

    @property
    def cell_m(self) -> float:
        return min(self.dx, self.dy)


@kernel(inline=True)
def ground_at(heights, x0, y0, dx, dy, x, y):  # type: ignore[no-untyped-def]
    """Bilinear interpolation of ``heights`` at local (x, y); outside the grid, its edge.

    Parameters: ``heights`` (ny, nx) the grid's elevations (m AMSL); ``x0``, ``y0`` its first node
    and ``dx``, ``dy`` its spacing (local metres); ``x``, ``y`` the point.
    """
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
    """``ground_at`` at many points (``HeightGrid.sample``).

    Parameters: ``heights``, ``x0``, ``y0``, ``dx``, ``dy`` as ``ground_at``'s; ``xs``, ``ys``
    (M,) the points; ``out`` (M,) their ground elevations."""
    for i in range(xs.shape[0]):
        out[i] = ground_at(heights, x0, y0, dx, dy, xs[i], ys[i])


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
    with open_dems(terrain, base_dir) as opened:
        datasets = [ds for _, ds in opened]
        first = datasets[0]
        if terrain.units == "pixels":
            return _read_pixels(first, window)
        crs = CRS.from_user_input(first.crs)
        placed = place_dem(crs, terrain.origin, window)
        if not placed.native:
            grid = _read_warped(datasets, terrain, placed, window)
        elif len(datasets) == 1:
            grid = _read_crs(first, terrain, window)
        else:
            grid = _read_mosaic(datasets, terrain, window)
    if vertical_datum(crs) == "ellipsoidal":
        return _above_the_geoid(grid, placed)
    return grid


def _above_the_geoid(grid: HeightGrid, placed: Placement) -> HeightGrid:
    """Ellipsoidal heights turned into AMSL ones (``datum``); land only: cells at 0 m are sea
    or nodata already."""
    ny, nx = grid.heights.shape
    xs = grid.x0 + grid.dx * np.arange(nx) + placed.offset[0]
    ys = grid.y0 + grid.dy * np.arange(ny) + placed.offset[1]
    gx, gy = np.meshgrid(xs, ys)
    lon, lat = Transformer.from_crs(placed.plane, "EPSG:4326", always_xy=True).transform(gx, gy)
    try:
        amsl = ellipsoidal_to_amsl(np.asarray(lon), np.asarray(lat), grid.heights)
    except ValueError as e:
        raise TerrainError(("terrain", "path"), str(e)) from None
    heights = np.where(grid.heights > 0.0, np.maximum(amsl, 0.0), 0.0)
    return HeightGrid(np.ascontiguousarray(heights), grid.x0, grid.y0, grid.dx, grid.dy)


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


def _read_box(
    datasets: list[rasterio.DatasetReader], box: tuple[float, float, float, float]
) -> tuple[npt.NDArray[np.float64], Affine]:
    """The heights inside ``box`` (DEM CRS, clipped to the files), NaN where there are none,
    and their transform: one file's window, or the tiles mosaicked (rasterio.merge, on the
    first tile's cells)."""
    first = datasets[0]
    if len(datasets) == 1:
        win = (
            from_bounds(*box, transform=first.transform)
            .round_offsets(op="floor")
            .round_lengths(op="ceil")
            .intersection(Window(0, 0, first.width, first.height))
        )
        data = first.read(1, window=win, masked=True).astype(np.float64)
        return np.ma.filled(data, np.nan), first.window_transform(win)
    union = (
        min(ds.bounds.left for ds in datasets),
        min(ds.bounds.bottom for ds in datasets),
        max(ds.bounds.right for ds in datasets),
        max(ds.bounds.top for ds in datasets),
    )
    # On the first tile's cell edges, so that the mosaic's cells are its cells (no resampling).
    t = first.transform
    left = t.c + math.floor((max(box[0], union[0]) - t.c) / t.a) * t.a
    right = t.c + math.ceil((min(box[2], union[2]) - t.c) / t.a) * t.a
    top = t.f + math.floor((min(box[3], union[3]) - t.f) / t.e) * t.e
    bottom = t.f + math.ceil((max(box[1], union[1]) - t.f) / t.e) * t.e
    mosaic, transform = merge(
        datasets, bounds=(left, bottom, right, top), res=first.res, dtype="float64", masked=True
    )
    return np.ma.filled(mosaic[0], np.nan), transform


def _read_mosaic(
    datasets: list[rasterio.DatasetReader], terrain: GeoTiffTerrain, window: MapWindow
) -> HeightGrid:
    """The window (plus the margin) of tiles in a CRS planned in as it is."""
    ox, oy = terrain.origin
    rx, ry = datasets[0].res
    box = (
        ox + window.x_min_m - (MARGIN_CELLS + 1) * rx,
        oy + window.y_min_m - (MARGIN_CELLS + 1) * ry,
        ox + window.x_max_m + (MARGIN_CELLS + 1) * rx,
        oy + window.y_max_m + (MARGIN_CELLS + 1) * ry,
    )
    heights, t = _read_box(datasets, box)
    data = _clean(np.ma.masked_invalid(heights))[::-1].copy()
    rows = data.shape[0]
    # Cell centres: column c at t.c + (c + 0.5) dx; the flipped row 0 is the southmost.
    x0 = t.c + 0.5 * t.a - ox
    y0 = t.f + (rows - 0.5) * t.e - oy
    return HeightGrid(np.ascontiguousarray(data), x0, y0, t.a, -t.e)


def _read_warped(
    datasets: list[rasterio.DatasetReader],
    terrain: GeoTiffTerrain,
    placed: Placement,
    window: MapWindow,
) -> HeightGrid:
    """The window (plus the margin) of a DEM (one file or tiles) warped into the tangent plane
    of ``placed``."""
    first = datasets[0]
    t = first.transform
    cell = cell_size_m(placed.dem_crs, t.a, t.e, terrain.origin)
    pad = MARGIN_CELLS * cell
    x0, y0 = window.x_min_m - pad, window.y_min_m - pad
    nx = math.ceil((window.x_max_m + pad - x0) / cell) + 1
    ny = math.ceil((window.y_max_m + pad - y0) / cell) + 1
    top = y0 + (ny - 1) * cell  # nodes at cell centres; row 0 of the warp is the north one
    box = (x0 - cell, y0 - cell, x0 + nx * cell, top + cell)
    src, src_transform = _read_box(
        datasets, transform_bounds(placed.plane, first.crs, *box, densify_pts=21)
    )
    heights = np.full((ny, nx), np.nan)
    reproject(
        src,
        heights,
        src_transform=src_transform,
        src_crs=first.crs,
        dst_transform=from_origin(x0 - cell / 2, top + cell / 2, cell, cell),
        dst_crs=placed.plane,
        src_nodata=np.nan,
        dst_nodata=np.nan,
        resampling=Resampling.bilinear,
    )
    # Which nodes are on a file (row 0 north, as the warp's): the rest is the margin past the
    # DEM's edge.
    gx, gy = np.meshgrid(x0 + cell * np.arange(nx), top - cell * np.arange(ny))
    ex, ny_ = Transformer.from_crs(placed.plane, first.crs, always_xy=True).transform(gx, gy)
    inside = np.zeros(gx.shape, dtype=bool)
    for ds in datasets:
        b = ds.bounds
        inside |= (ex >= b.left) & (ex <= b.right) & (ny_ >= b.bottom) & (ny_ <= b.top)
    held = _held_at_edge(heights, inside)
    data = _clean(np.ma.masked_invalid(held))[::-1].copy()
    return HeightGrid(np.ascontiguousarray(data), x0, y0, cell, cell)


def _held_at_edge(
    h: npt.NDArray[np.float64], inside: npt.NDArray[np.bool_]
) -> npt.NDArray[np.float64]:
    """Cells outside the DEM's footprint (the margin past its edge) take the mean of their
    known 4-neighbours, ring by ring; nodata inside the footprint stays nodata."""
    out = np.where(inside, h, np.nan)
    known = inside.copy()
    rows, cols = out.shape
    for _ in range(MARGIN_CELLS + 2):
        if known.all():
            break
        values = np.pad(np.nan_to_num(out), 1)
        have = np.pad(known, 1)
        total, count = np.zeros_like(out), np.zeros_like(out)
        for dy, dx in ((0, 1), (2, 1), (1, 0), (1, 2)):
            near = have[dy : dy + rows, dx : dx + cols]
            total += np.where(near, values[dy : dy + rows, dx : dx + cols], 0.0)
            count += near
        grown = ~known & (count > 0)
        out[grown] = total[grown] / count[grown]
        known |= grown
    return out


def _read_pixels(ds: rasterio.DatasetReader, window: MapWindow) -> HeightGrid:
    # The authors' convention: x is the 1-based column, y the 1-based row from the top.
    col0 = max(math.floor(window.x_min_m) - 1 - MARGIN_CELLS, 0)
    row0 = max(math.floor(window.y_min_m) - 1 - MARGIN_CELLS, 0)
    col1 = min(math.ceil(window.x_max_m) - 1 + MARGIN_CELLS, ds.width - 1)
    row1 = min(math.ceil(window.y_max_m) - 1 + MARGIN_CELLS, ds.height - 1)
    win = Window(col0, row0, col1 - col0 + 1, row1 - row0 + 1)
    data = _clean(ds.read(1, window=win, masked=True))
    return HeightGrid(np.ascontiguousarray(data), col0 + 1.0, row0 + 1.0, 1.0, 1.0)
