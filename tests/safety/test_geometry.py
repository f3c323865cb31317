"""The certificate's exact geometry against hand-computed values and dense sampling."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from gpso.safety.geometry import (
    bilinear,
    closest_approach,
    cylinder_distance,
    lowest_above_terrain,
)
from gpso.terrain import HeightGrid


def test_two_uavs_swapping_sides_meet_halfway() -> None:
    # At the waypoints √101 m apart; halfway, both at x = 5, only the 1 m in y between them.
    a = np.array([(0.0, 0.0, 20.0), (10.0, 0.0, 20.0)])
    b = np.array([(10.0, 1.0, 20.0), (0.0, 1.0, 20.0)])
    dist, s = closest_approach(a, b)
    assert dist[0] == pytest.approx(1.0)
    assert s[0] == pytest.approx(0.5)


def test_parallel_motion_keeps_its_distance() -> None:
    a = np.array([(0.0, 0.0, 20.0), (10.0, 0.0, 20.0)])
    dist, s = closest_approach(a, a + np.array([0.0, 3.0, 4.0]))
    assert dist[0] == pytest.approx(5.0) and s[0] == 0.0


def test_a_segment_grazing_a_cylinder() -> None:
    # The leg y = 0 passes 3 m from the axis at x = 10: r_τ 1 + body 0.5 + d_s 1.5 exactly.
    dist, s = cylinder_distance(np.array([(0.0, 0.0), (20.0, 0.0)]), np.array([10.0, -3.0]))
    assert dist[0] == pytest.approx(3.0) and s[0] == pytest.approx(0.5)
    # Beyond the leg's end the nearer end counts.
    dist, s = cylinder_distance(np.array([(0.0, 0.0), (20.0, 0.0)]), np.array([23.0, 4.0]))
    assert dist[0] == pytest.approx(5.0) and s[0] == 1.0


def test_a_segment_over_a_ridge_between_two_safe_waypoints() -> None:
    xs = np.arange(0.0, 21.0)
    ridge = np.where(np.abs(xs - 10) < 1e-9, 15.0, 0.0)  # a 15 m spike at x = 10
    grid = HeightGrid(np.tile(ridge, (3, 1)), 0.0, -1.0, 1.0, 1.0)
    low, s = lowest_above_terrain(grid, np.array([0.0, 0.0, 20.0]), np.array([20.0, 0.0, 20.0]))
    assert low == pytest.approx(5.0) and s == pytest.approx(0.5)


def test_the_lowest_point_inside_a_cell_is_the_quadratics_vertex() -> None:
    # g = x + y − 2xy on the unit cell; along x = y = s the terrain is 2s − 2s², highest at
    # s = ½ (0.5 m). Flying level at 1 m, the lowest clearance is 0.5 m there, not at a node.
    grid = HeightGrid(np.array([[0.0, 1.0], [1.0, 0.0]]), 0.0, 0.0, 1.0, 1.0)
    low, s = lowest_above_terrain(grid, np.array([0.0, 0.0, 1.0]), np.array([1.0, 1.0, 1.0]))
    assert low == pytest.approx(0.5) and s == pytest.approx(0.5)


def test_bilinear_is_the_terrain_model_of_the_grid() -> None:
    h = np.random.default_rng(3).uniform(0, 50, (9, 11))
    grid = HeightGrid(h, 100.0, 200.0, 5.0, 4.0)
    xs = np.random.default_rng(4).uniform(80, 170, 500)
    ys = np.random.default_rng(5).uniform(180, 250, 500)
    np.testing.assert_allclose(bilinear(grid, xs, ys), grid.sample(xs, ys), atol=1e-9)


@given(
    seed=st.integers(0, 10_000),
    ends=st.lists(st.floats(-10.0, 60.0), min_size=4, max_size=4),
    heights=st.tuples(st.floats(5.0, 40.0), st.floats(5.0, 40.0)),
)
def test_the_exact_lowest_point_is_below_every_dense_sample(
    seed: int, ends: list[float], heights: tuple[float, float]
) -> None:
    rng = np.random.default_rng(seed)
    grid = HeightGrid(rng.uniform(0.0, 30.0, (12, 12)), 0.0, 0.0, 5.0, 5.0)
    p = np.array([ends[0], ends[1], 20.0 + heights[0]])
    q = np.array([ends[2], ends[3], 20.0 + heights[1]])
    low, s = lowest_above_terrain(grid, p, q)
    t = np.linspace(0.0, 1.0, 4001)
    line = p[None] + t[:, None] * (q - p)[None]
    sampled = line[:, 2] - bilinear(grid, line[:, 0], line[:, 1])
    assert low <= sampled.min() + 1e-9
    # ... and it is a point of the leg: its value is what the terrain says there.
    at = p + s * (q - p)
    assert low == pytest.approx(at[2] - float(bilinear(grid, at[0], at[1])), abs=1e-9)
    # Between samples 1/4000 apart the height above ground changes by at most this much.
    step = math.hypot(*(q - p)[:2]) / 4000
    assert low >= sampled.min() - step * (30.0 / 5.0 * 2 + abs(q[2] - p[2])) - 1e-9
