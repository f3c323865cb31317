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

__all__ = ["WindowHeights", "hillshade_png", "relief_png", "terrain_mesh", "window_heights"]

#: The hypsometric tint: the land part of matplotlib's "terrain" colour map (its sea blues
#: left out), from the lowest ground in the window (green) to the highest (brown, white),
#: under the hillshade's light.
TINT = matplotlib.colors.LinearSegmentedColormap.from_list(
    "land", matplotlib.colormaps["terrain"](np.linspace(0.25, 1.0, 256))
)
#: Contour lines a picture may hold at most (a finer interval over high relief is refused).
MAX_CONTOURS = 400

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


def relief_png(z: Array, dx: float, dy: float, contour_m: float | None = None) -> bytes:
    """The map's terrain backdrop: heights tinted from the lowest (green) to the highest
    (brown) under the hillshade's light, with contour lines every ``contour_m`` metres (None:
    none), PNG, north up, one pixel per sample of ``z`` (rows south → north). Flat ground
    gives ``hillshade_png``'s uniform grey."""
    lo, hi = float(z.min()), float(z.max())
    if not hi > lo:
        return hillshade_png(z, dx, dy)
    raster = z[::-1]
    rgb = LightSource(azdeg=315, altdeg=45).shade(
        raster,
        cmap=TINT,
        norm=matplotlib.colors.Normalize(vmin=lo, vmax=hi),
        blend_mode="soft",
        vert_exag=2.0,
        dx=dx,
        dy=dy,
    )
    ny, nx = raster.shape
    fig = plt.figure(figsize=(nx / 100.0, ny / 100.0), dpi=100)
    try:
        ax = fig.add_axes((0.0, 0.0, 1.0, 1.0))
        ax.imshow(rgb, interpolation="nearest", aspect="auto")
        if contour_m is not None:
            levels = np.arange(np.ceil(lo / contour_m) * contour_m, hi, contour_m)
            if levels.size > MAX_CONTOURS:
                raise ValueError(
                    f"contours every {contour_m:g} m over {hi - lo:.0f} m of relief would be "
                    f"{levels.size} lines (at most {MAX_CONTOURS}): choose a wider interval"
                )
            if levels.size:
                ax.contour(raster, levels=levels, colors="#3a2a1a", linewidths=0.6, alpha=0.7)
        ax.set_axis_off()
        buf = io.BytesIO()
        fig.savefig(buf, format="png", dpi=100)
    finally:
        plt.close(fig)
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
