"""Terrain views: the window's height grid, its hillshade (north up) and its mesh."""

from __future__ import annotations

import io

import matplotlib.image as mpimg
import numpy as np
import pytest

from gpso.terrain import load_height_grid
from gpso.terrain.relief import hillshade_png, relief_png, terrain_mesh, window_heights
from gpso.terrain.validation import load_scenario


def test_flat_ground_is_a_plane_over_the_window() -> None:
    sc, _ = load_scenario("triangle")
    h = window_heights(sc)
    assert (h.xs[0], h.xs[-1], h.ys[0], h.ys[-1]) == (0.0, 100.0, 0.0, 100.0)
    assert np.all(h.z == 0.0)


def test_dem_heights_are_the_planners_samples_on_the_window() -> None:
    sc, base = load_scenario("demo-terrain")
    h = window_heights(sc, base, max_cells=50)
    assert len(h.xs) == 50 and h.xs[-1] == pytest.approx(600.0)
    grid = load_height_grid(sc, base)
    for row, col in ((0, 0), (10, 31), (49, 49)):
        assert h.z[row, col] == pytest.approx(float(grid.sample([h.xs[col]], [h.ys[row]])[0]))


def test_hillshade_puts_north_at_the_top() -> None:
    z = np.zeros((40, 30))
    z[30:, :] = np.sin(np.arange(30))[None, :] * 5  # relief only in the northern quarter
    img = mpimg.imread(io.BytesIO(hillshade_png(z, 1.0, 1.0)))
    assert img.shape[:2] == (40, 30)
    grey = img[..., 0]
    assert grey[:8].std() > 0.05  # top rows: the relief
    assert grey[15:].std() < 1e-6  # bottom rows: flat


def test_mesh_covers_the_grid_with_upward_triangles() -> None:
    sc, base = load_scenario("demo-terrain")
    h = window_heights(sc, base, max_cells=12)
    vertices, faces = terrain_mesh(h)
    ny, nx = h.z.shape
    assert vertices.shape == (nx * ny, 3) and faces.shape == (2 * (nx - 1) * (ny - 1), 3)
    a, b, c = (vertices[faces[:, i], :2] for i in range(3))
    cross = (b - a)[:, 0] * (c - a)[:, 1] - (b - a)[:, 1] * (c - a)[:, 0]
    assert np.all(cross > 0)  # counter-clockwise seen from above
    area = np.abs(cross).sum() / 2
    assert area == pytest.approx((h.xs[-1] - h.xs[0]) * (h.ys[-1] - h.ys[0]))


def test_the_relief_is_tinted_by_height_with_contours_where_asked() -> None:
    """A ramp from 0 m (south) to 100 m (north): the low end green, the high end brown-white
    (matplotlib's terrain map), north at the top, the picture's size the grid's; 25 m contours
    darken the rows where the ramp crosses 25, 50 and 75 m, and only there."""
    z = np.repeat(np.linspace(0.0, 100.0, 101)[:, None], 60, axis=1)
    plain = mpimg.imread(io.BytesIO(relief_png(z, 1.0, 1.0)))[..., :3]
    assert plain.shape[:2] == (101, 60)
    south, middle, north = (plain[r].mean(axis=0) for r in (-1, 50, 0))
    assert south[1] > south[0] and south[1] > south[2]  # green lowlands
    assert middle[0] > middle[1] > middle[2]  # brown slopes
    assert north.min() > 0.9  # white tops
    lined = mpimg.imread(io.BytesIO(relief_png(z, 1.0, 1.0, contour_m=25.0)))[..., :3]
    darker = (plain - lined).sum(axis=2).mean(axis=1)  # per row, top (100 m) to bottom (0 m)
    crossed = [100 - h for h in (25, 50, 75)]
    for row in crossed:
        assert darker[row - 1 : row + 2].max() > 0.1, row
    elsewhere = np.ones(101, dtype=bool)
    for row in crossed:
        elsewhere[row - 3 : row + 4] = False
    assert darker[elsewhere].max() < 0.02
    with pytest.raises(ValueError, match="choose a wider interval"):
        relief_png(z, 1.0, 1.0, contour_m=0.1)
