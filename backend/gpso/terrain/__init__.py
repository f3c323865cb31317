"""Terrain: DEM files and their checks (``dem``), the planner's height grids (``grid``), the local
metric frame and geodesy (``frame``), the stored DEMs and basemaps (``dem_store``,
``basemap_store``), relief for the client (``relief``) and the scenario checks that need a DEM
(``validation``). The names most callers need are re-exported here."""

from gpso.terrain.dem import (
    DemFolders,
    Sited,
    TerrainError,
    check_dem,
    dem_problems,
    dem_search_path,
    open_dems,
    resolve_dem,
)
from gpso.terrain.grid import HeightGrid, ground_at, load_height_grid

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
    "open_dems",
    "resolve_dem",
]
