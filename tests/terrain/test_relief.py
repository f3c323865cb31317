"""Terrain views: the window's height grid, its hillshade (north up) and its mesh."""

from __future__ import annotations

import io

import matplotlib.image as mpimg
import numpy as np
import pytest

from gpso.terrain import load_height_grid
from gpso.terrain.relief import hillshade_png, terrain_mesh, window_heights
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
