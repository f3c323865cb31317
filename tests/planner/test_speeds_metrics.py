"""Algorithm 4 and the plan metrics against hand-computed values."""

from __future__ import annotations

import numpy as np
import pytest

from gpso.planner.metrics import ffi, min_agl_along_segments, min_obstacle_clearance, min_separation
from gpso.planner.speeds import segment_lengths, speed_profiles
from gpso.terrain import HeightGrid
from tests.planner.helpers import paths, two_uavs


def test_speed_profiles_share_segment_times() -> None:
    lengths = np.array([[3.0, 4.0, 0.0], [6.0, 2.0, 0.0]])
    times, speeds = speed_profiles(lengths, nu_ref_mps=2.0)
    np.testing.assert_allclose(times, [3.0, 2.0, 0.0])
    np.testing.assert_allclose(speeds, [[1.0, 2.0, 0.0], [2.0, 1.0, 0.0]])


def test_segment_lengths_use_true_altitude() -> None:
    pts, _ = paths([(0, 0, 20), (3, 4, 20), (3, 4, 20)])
    gnd = np.array([[0.0, 12.0, 0.0]])
    np.testing.assert_allclose(segment_lengths(pts, gnd), [[13.0, 12.0]])


def test_min_separation_is_continuous_in_time() -> None:
    # Two UAVs swap sides; at the waypoints they are √101 m apart, halfway only 1 m.
    pts, gnd = paths([(0, 0, 20), (10, 0, 20)], [(10, 1, 20), (0, 1, 20)])
    assert min_separation(pts, gnd) == pytest.approx(1.0)
    assert min_separation(pts[:1], gnd[:1]) is None


def test_min_obstacle_clearance() -> None:
    sc = two_uavs(obstacles=[{"name": "o", "x": 10, "y": -3, "radius_m": 1}])
    pts, _ = paths([(0, 0, 20), (10, 0, 20), (20, 0, 20)], [(0, 10, 20)] * 3)
    assert min_obstacle_clearance(sc, pts) == pytest.approx(3.0 - 1.0 - 0.5)
    assert min_obstacle_clearance(two_uavs(), pts) is None


def test_min_agl_sees_a_ridge_between_waypoints() -> None:
    xs = np.arange(0.0, 21.0)
    ridge = np.where(np.abs(xs - 10) < 1e-9, 15.0, 0.0)  # a 15 m spike at x = 10
    grid = HeightGrid(np.tile(ridge, (3, 1)), 0.0, -1.0, 1.0, 1.0)
    pts, gnd = paths([(0, 0, 20), (20, 0, 20)])
    assert min_agl_along_segments(pts, gnd, grid) == pytest.approx(5.0)


def test_ffi_hand_computed() -> None:
    sc = two_uavs()  # reference edge a - b = (0, -10, 0); μ_a = 2, μ_b = 1
    pts, _ = paths(
        [(0, 0, 20), (10, 0, 20), (20, 0, 20)], [(0, 10, 20), (10, 15, 20), (20, 10, 20)]
    )
    values = ffi(sc, pts)
    # At waypoint 1 the edge is (0, -15, 0): error 25 over a reference of 100, for both UAVs.
    assert values["a"] == pytest.approx([0.0, 0.25, 0.0])
    assert values["b"] == pytest.approx([0.0, 0.25, 0.0])
