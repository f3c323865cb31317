"""Algorithm 4 and the FFI against hand-computed values (clearances: tests/safety)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from gpso.planner.metrics import ffi, settled_iteration
from gpso.planner.speeds import segment_lengths, speed_profiles
from tests.support.problems import paths, two_uavs


def test_speed_profiles_share_segment_times() -> None:
    lengths = np.array([[3.0, 4.0, 0.0], [6.0, 2.0, 0.0]])
    times, speeds = speed_profiles(lengths, nu_ref_mps=2.0)
    np.testing.assert_allclose(times, [3.0, 2.0, 0.0])
    np.testing.assert_allclose(speeds, [[1.0, 2.0, 0.0], [2.0, 1.0, 0.0]])


def test_segment_lengths_use_true_altitude() -> None:
    pts, _ = paths([(0, 0, 20), (3, 4, 20), (3, 4, 20)])
    gnd = np.array([[0.0, 12.0, 0.0]])
    np.testing.assert_allclose(segment_lengths(pts, gnd), [[13.0, 12.0]])


def test_ffi_hand_computed() -> None:
    sc = two_uavs()  # reference edge a - b = (0, -10, 0); μ_a = 2, μ_b = 1
    pts, _ = paths(
        [(0, 0, 20), (10, 0, 20), (20, 0, 20)], [(0, 10, 20), (10, 15, 20), (20, 10, 20)]
    )
    values = ffi(sc, pts)
    # At waypoint 1 the edge is (0, -15, 0): error 25 over a reference of 100, for both UAVs.
    assert values["a"] == pytest.approx([0.0, 0.25, 0.0])
    assert values["b"] == pytest.approx([0.0, 0.25, 0.0])


def test_the_papers_convergence_measure_is_where_the_cost_settles() -> None:
    # Final 100; within 0.1 % (0.1) from index 3 on, though index 4 still improves a little.
    assert settled_iteration([500.0, 200.0, 101.0, 100.08, 100.01, 100.0]) == 3
    assert settled_iteration([7.0]) == 0
    assert settled_iteration([math.inf, 5.0, 5.0]) == 1
    assert settled_iteration([math.inf, math.inf]) is None and settled_iteration([]) is None
    assert settled_iteration([10.0, 9.0, 8.0], tolerance=0.2) == 1
