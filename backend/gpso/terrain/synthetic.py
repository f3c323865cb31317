"""A deterministic synthetic DEM, so that a fresh clone has a terrain demo without the real one."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import rasterio

__all__ = ["write_synthetic_dem"]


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
