"""Pictures and meshes of a scenario's terrain for the views: a regular height grid over the map
window, its hillshade as PNG (the editor's backdrop), and a triangle mesh (the 3-D view).

Frames: local x east, y north (metres, or DEM pixels for ``units="pixels"`` scenarios); heights
AMSL in metres. Row 0 of a grid is the window's southmost row; PNGs put north at the top.
"""

from __future__ import annotations

import io
from dataclasses import dataclass

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt
import numpy as np
import numpy.typing as npt
from matplotlib.colors import LightSource

from gpso.terrain import DemFolders, HeightGrid, Sited, load_height_grid

__all__ = ["WindowHeights", "hillshade_png", "terrain_mesh", "window_heights"]

Array = npt.NDArray[np.float64]


@dataclass(frozen=True)
class WindowHeights:
    """Ground heights ``z[row, col]`` at ``xs[col]``, ``ys[row]`` covering the map window,
    sampled from ``grid`` (the planner's own height grid, for lookups elsewhere)."""

    xs: Array
    ys: Array
    z: Array
    grid: HeightGrid

    @property
    def spacing(self) -> tuple[float, float]:
        return float(self.xs[1] - self.xs[0]), float(self.ys[1] - self.ys[0])


def window_heights(
    scenario: Sited, base_dir: DemFolders = None, max_cells: int = 400
) -> WindowHeights:
    """The terrain sampled (bilinearly, as the planner sees it) on at most ``max_cells`` along
    the window's longer side, edges included."""
    w = scenario.window
    width, height = w.x_max_m - w.x_min_m, w.y_max_m - w.y_min_m
    grid = load_height_grid(scenario, base_dir)  # flat ground: one cell over the window
    cells = int(min(max_cells, max(2, max(width, height) / grid.cell_m)))
    step = max(width, height) / (cells - 1)
    nx, ny = max(2, round(width / step) + 1), max(2, round(height / step) + 1)
    xs, ys = np.linspace(w.x_min_m, w.x_max_m, nx), np.linspace(w.y_min_m, w.y_max_m, ny)
    gx, gy = np.meshgrid(xs, ys)
    z = grid.sample(gx.ravel(), gy.ravel()).reshape(ny, nx)
    return WindowHeights(xs, ys, z, grid)


def hillshade_png(z: Array, dx: float, dy: float, north_up_rows: bool = False) -> bytes:
    """A grey hillshade (light from the north-west, 45° up) of ``z`` as PNG.

    ``z`` rows run south → north unless ``north_up_rows`` (raster order); flat ground comes out
    uniformly grey rather than failing.
    """
    raster = z if north_up_rows else z[::-1]
    shade = LightSource(azdeg=315, altdeg=45).hillshade(raster, vert_exag=2.0, dx=dx, dy=dy)
    buf = io.BytesIO()
    plt.imsave(buf, shade, cmap="gray", vmin=0.0, vmax=1.0, format="png")
    return buf.getvalue()


def terrain_mesh(heights: WindowHeights) -> tuple[Array, npt.NDArray[np.int32]]:
    """Vertices (x, y, z) and triangles (two per cell, counter-clockwise seen from above)."""
    gx, gy = np.meshgrid(heights.xs, heights.ys)
    vertices = np.column_stack([gx.ravel(), gy.ravel(), heights.z.ravel()])
    ny, nx = heights.z.shape
    idx = np.arange(ny * nx, dtype=np.int32).reshape(ny, nx)
    a, b = idx[:-1, :-1].ravel(), idx[:-1, 1:].ravel()
    c, d = idx[1:, :-1].ravel(), idx[1:, 1:].ravel()
    faces = np.concatenate([np.column_stack([a, b, d]), np.column_stack([a, d, c])])
    return vertices, faces
