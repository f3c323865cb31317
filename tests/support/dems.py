"""DEM files cut for tests: one DEM as neighbouring tiles (terrain.tiles)."""

from __future__ import annotations

from pathlib import Path

import rasterio


def split_dem(path: Path, west: Path, east: Path, gap_cols: int = 0) -> None:
    """``path`` cut into two tiles at its middle column (``gap_cols`` columns dropped there)."""
    with rasterio.open(path) as ds:
        data, profile, t = ds.read(1), ds.profile, ds.transform
    half = data.shape[1] // 2
    for out, cols in ((west, slice(0, half)), (east, slice(half + gap_cols, None))):
        part = data[:, cols]
        start = cols.start or 0
        profile.update(width=part.shape[1], transform=t @ rasterio.Affine.translation(start, 0))
        with rasterio.open(out, "w", **profile) as dst:
            dst.write(part, 1)
