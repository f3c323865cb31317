"""DEM files: where a name is looked up, what makes a raster usable, and whether it covers a
scenario's map window.

DEM rules: one band, north-up; for ``units="crs"`` any CRS PROJ can place on Earth (one that
does not measure metres on the ground is warped into the local tangent plane: ``placement``).
DEMs are named by
file name and looked up in the DEM folders (``dem_search_path``); a client's name never reaches
the disk as given (``gpso.scenario.problems.client_dem_problem``).
"""

from __future__ import annotations

from collections.abc import Iterator, Sequence
from contextlib import ExitStack, contextmanager
from pathlib import Path
from typing import Protocol

import numpy as np
import rasterio
from pyproj import CRS, Transformer
from pyproj.exceptions import CRSError
from rasterio.errors import RasterioIOError
from rasterio.warp import transform_bounds

from gpso.core.settings import Folders
from gpso.scenario import FlatTerrain, GeoTiffTerrain, MapWindow
from gpso.terrain.placement import place_dem

__all__ = [
    "DemFolders",
    "Sited",
    "TerrainError",
    "check_dem",
    "dem_problems",
    "dem_search_path",
    "open_dems",
    "resolve_dem",
]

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
    """The map window in the DEM's own coordinates (its CRS, or 1-based pixels): for a DEM
    warped into the tangent plane, the box of the window's outline there."""
    if terrain.units == "pixels":
        return window.x_min_m, window.y_min_m, window.x_max_m, window.y_max_m
    try:
        placed = place_dem(CRS.from_user_input(ds.crs), terrain.origin, window)
    except ValueError as e:
        raise TerrainError(("terrain", "origin"), str(e)) from None
    ox, oy = placed.offset
    box = (ox + window.x_min_m, oy + window.y_min_m, ox + window.x_max_m, oy + window.y_max_m)
    if placed.native:
        return box
    left, bottom, right, top = transform_bounds(placed.plane, ds.crs, *box, densify_pts=21)
    return left, bottom, right, top


def check_dem(ds: rasterio.DatasetReader, units: str = "crs") -> None:
    """Refuse a raster that is not a usable DEM: GeoTIFF, one band, north-up, and (for
    ``units="crs"``) a projected CRS in metres. Raises TerrainError saying why."""
    loc = ("terrain", "path")
    if ds.driver != "GTiff":
        raise TerrainError(
            loc, f"GDAL reads this file as {ds.driver}, not GeoTIFF: only GeoTIFF is accepted"
        )
    if ds.count != 1:
        raise TerrainError(loc, f"a DEM has one band; this file has {ds.count}")
    t = ds.transform
    if t.b != 0.0 or t.d != 0.0 or t.a <= 0.0 or t.e >= 0.0:
        raise TerrainError(loc, "the raster is rotated or south-up; a north-up grid is required")
    if units == "crs":
        if ds.crs is None:
            raise TerrainError(loc, "the GeoTIFF has no CRS")
        try:
            crs = CRS.from_user_input(ds.crs)
        except CRSError as e:
            raise TerrainError(loc, f"PROJ cannot place the DEM's CRS on Earth: {e}") from None
        if not (crs.is_projected or crs.is_geographic):
            raise TerrainError(
                loc, f"the CRS ({crs.name}) is neither projected nor geographic: no map"
            )


def _pixel_bounds(ds: rasterio.DatasetReader, terrain: GeoTiffTerrain) -> tuple[float, ...]:
    """The DEM's extent, in the same coordinates as ``_window_in_dem``."""
    if terrain.units == "pixels":
        return 1.0, 1.0, float(ds.width), float(ds.height)
    b = ds.bounds
    return b.left, b.bottom, b.right, b.top


def dem_problems(scenario: Sited, base_dir: DemFolders = None) -> list[tuple[tuple[str, ...], str]]:
    """Problems that need the DEM files themselves: missing, unusable, tiles that do not fit
    together, or not covering the window."""
    terrain = scenario.terrain
    if not isinstance(terrain, GeoTiffTerrain):
        return []
    try:
        with open_dems(terrain, base_dir) as datasets:
            for loc, ds in datasets:
                try:
                    check_dem(ds, terrain.units)
                except TerrainError as e:  # named by the file's own field
                    raise TerrainError(loc, e.message) from None
            _one_crs(terrain, datasets)
            box = _window_in_dem(datasets[0][1], terrain, scenario.window)
            if len(datasets) == 1:
                return _single_covers(datasets[0][1], terrain, box)
            return _tiles_cover(datasets, terrain, scenario.window)
    except TerrainError as e:
        return [(e.loc, e.message)]


def _locs(terrain: GeoTiffTerrain) -> list[tuple[str, ...]]:
    return [("terrain", "path")] + [("terrain", "tiles", str(n)) for n in range(len(terrain.tiles))]


@contextmanager
def open_dems(
    terrain: GeoTiffTerrain, base_dir: DemFolders = None
) -> Iterator[list[tuple[tuple[str, ...], rasterio.DatasetReader]]]:
    """Every DEM file of the terrain (``path``, then ``tiles``) open, each with the field that
    names it; TerrainError naming the field of one that is missing or unreadable."""
    with ExitStack() as stack:
        opened = []
        for loc, name in zip(_locs(terrain), terrain.files, strict=True):
            try:
                path = resolve_dem(name, base_dir)
            except TerrainError as e:
                raise TerrainError(loc, e.message) from None
            try:
                ds = stack.enter_context(rasterio.open(path))
            except RasterioIOError as e:  # GDAL's text names the full path: not for clients
                reason = str(e).replace(str(path), path.name)
                raise TerrainError(loc, f"cannot read DEM {name!r}: {reason}") from None
            opened.append((loc, ds))
        yield opened


def _one_crs(
    terrain: GeoTiffTerrain, datasets: list[tuple[tuple[str, ...], rasterio.DatasetReader]]
) -> None:
    """Tiles of one surface share the first file's CRS (horizontal and vertical)."""
    first = CRS.from_user_input(datasets[0][1].crs)
    for (loc, ds), name in zip(datasets[1:], terrain.tiles, strict=True):
        crs = CRS.from_user_input(ds.crs)
        if crs != first:
            raise TerrainError(
                loc,
                f"{name!r} is in {crs.name}, {terrain.path!r} in {first.name}: the tiles of one "
                "surface share one CRS and vertical datum (reproject them alike first)",
            )


def _single_covers(
    ds: rasterio.DatasetReader, terrain: GeoTiffTerrain, box: tuple[float, float, float, float]
) -> list[tuple[tuple[str, ...], str]]:
    left, bottom, right, top = box
    dl, db, dr, dt = _pixel_bounds(ds, terrain)
    if left < dl or bottom < db or right > dr or top > dt:
        return [
            (
                ("window",),
                f"the DEM covers [{dl:.1f}, {dr:.1f}] x [{db:.1f}, {dt:.1f}] but the window needs "
                f"[{left:.1f}, {right:.1f}] x [{bottom:.1f}, {top:.1f}]",
            )
        ]
    return []


#: Points of the window checked against the tiles: its corners, then a grid inside (a gap).
_COVER_STEPS = 9


def _tiles_cover(
    datasets: list[tuple[tuple[str, ...], rasterio.DatasetReader]],
    terrain: GeoTiffTerrain,
    window: MapWindow,
) -> list[tuple[tuple[str, ...], str]]:
    """Whether every corner of the window, and a grid of points inside it, is on some tile."""
    placed = place_dem(CRS.from_user_input(datasets[0][1].crs), terrain.origin, window)
    to_dem = Transformer.from_crs(placed.plane, datasets[0][1].crs, always_xy=True)
    corners = {
        "south-west corner": (window.x_min_m, window.y_min_m),
        "south-east corner": (window.x_max_m, window.y_min_m),
        "north-west corner": (window.x_min_m, window.y_max_m),
        "north-east corner": (window.x_max_m, window.y_max_m),
    }
    fx = np.linspace(window.x_min_m, window.x_max_m, _COVER_STEPS)
    fy = np.linspace(window.y_min_m, window.y_max_m, _COVER_STEPS)
    inside = {f"point ({x:.1f}, {y:.1f})": (x, y) for x in fx for y in fy}
    for what, (x, y) in {**corners, **inside}.items():
        ex, ny = to_dem.transform(x + placed.offset[0], y + placed.offset[1])
        if not any(
            ds.bounds.left <= ex <= ds.bounds.right and ds.bounds.bottom <= ny <= ds.bounds.top
            for _, ds in datasets
        ):
            gap = "" if "corner" in what else ": a gap between the tiles"
            return [
                (
                    ("window",),
                    f"the window's {what} is on none of the DEM's {len(datasets)} tiles{gap}",
                )
            ]
    return []
