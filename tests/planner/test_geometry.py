"""Spherical decoding (properties) and the PSO update."""

from __future__ import annotations

import math

import numpy as np
from hypothesis import given
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from gpso.planner.kernels.geometry import decode
from gpso.planner.kernels.rng import stream_seed, uniform
from gpso.planner.kernels.swarm import swarm_init, swarm_init_near, swarm_step
from gpso.planner.problem import ANGLE_RANGE
from tests.support.problems import problem, two_uavs

PROB = problem(two_uavs(waypoints=6))
K = 6


def _decode(x: np.ndarray) -> np.ndarray:
    pts, gnd = np.zeros((2, K + 2, 3)), np.zeros((2, K + 2))
    decode(PROB.arrays, 0, x, pts, gnd)
    first: np.ndarray = pts[0]
    return first


def test_decode_hand_computed() -> None:
    x = np.zeros(3 * K)
    x[0:3] = (10.0, 0.0, math.pi / 2)  # 10 m north
    x[3:6] = (math.sqrt(2) * 5, math.pi / 4, 0.0)  # 5 m east and 5 m up
    pts = _decode(x)
    np.testing.assert_allclose(pts[1], (0, 10, 20), atol=1e-12)
    np.testing.assert_allclose(pts[2], (5, 10, 25), atol=1e-12)
    np.testing.assert_allclose(pts[-1], (20, 0, 20))  # the target closes the path


def test_decode_clamps_to_window_and_band() -> None:
    x = np.zeros(3 * K)
    x[0:3] = (500.0, math.pi / 4, 0.0)
    pts = _decode(x)
    np.testing.assert_allclose(pts[1], (50, 0, 35))


@given(arrays(np.float64, 3 * K, elements=st.floats(0, 1)))
def test_decoded_paths_stay_inside_and_never_step_further_than_r(u: np.ndarray) -> None:
    lo, hi = PROB.arrays.lo[0], PROB.arrays.hi[0]
    x = lo + u * (hi - lo)
    pts = _decode(x)
    b = PROB.arrays.bounds
    assert (pts[:, 0] >= b[0]).all() and (pts[:, 0] <= b[1]).all()
    assert (pts[:, 1] >= b[2]).all() and (pts[:, 1] <= b[3]).all()
    assert (pts[1:-1, 2] >= b[4]).all() and (pts[1:-1, 2] <= b[5]).all()
    steps = np.linalg.norm(np.diff(pts[:-1], axis=0), axis=1)
    assert (steps <= x[0::3] + 1e-9).all()


def test_bounds_follow_the_authors_code() -> None:
    lo, hi = PROB.arrays.lo[0], PROB.arrays.hi[0]
    np.testing.assert_allclose(lo[0::3], 0.0)
    np.testing.assert_allclose(hi[0::3], 2 * 20.0 / K)  # r ≤ 2‖target − start‖ / K
    np.testing.assert_allclose(hi[1::3], ANGLE_RANGE)
    np.testing.assert_allclose(lo[2::3], -ANGLE_RANGE)  # φ0 = atan2(0, 20) = 0


def test_swarm_step_clamps_velocity_and_mirrors_at_the_bounds() -> None:
    lo, hi, vmax = np.zeros(1), np.ones(1), np.full(1, 0.5)
    pos = np.array([[0.9]])
    vel = np.array([[0.4]])
    # Pull far to the right: the velocity is capped at 0.5 and the particle, leaving [0, 1], is
    # clamped to 1 with its velocity reversed.
    key = stream_seed(1, 2, 3)
    swarm_step(pos, vel, np.array([[10.0]]), np.array([10.0]), lo, hi, vmax, 1.0, 1.5, 1.5, key)
    assert pos[0, 0] == 1.0
    assert vel[0, 0] == -0.5


def test_a_warm_swarm_starts_inside_its_spread_of_the_warm_strategy() -> None:
    """``swarm_init_near``: uniform in [max(lo, c − s·range), min(hi, c + s·range)] per
    coordinate, with swarm_init's random numbers (spread ½ around the middle is its draw)."""
    lo, hi = np.array([0.0, -1.0, 10.0]), np.array([10.0, 1.0, 20.0])
    key = stream_seed(3, 1, 4)
    pos, vel = np.empty((3, 500)), np.ones((3, 500))
    swarm_init_near(pos, vel, lo, hi, np.array([1.0, 0.5, 15.0]), 0.2, key)
    # Coordinate 0: centre 1, half-width 2 → [0, 3] (clipped at lo); 1: 0.5 ± 0.4 → [0.1, 0.9];
    # 2: 15 ± 2 → [13, 17].
    for d, (a, b) in enumerate([(0.0, 3.0), (0.1, 0.9), (13.0, 17.0)]):
        assert a <= pos[d].min() and pos[d].max() <= b
        assert pos[d].min() < a + 0.05 * (b - a) and pos[d].max() > b - 0.05 * (b - a)
    assert not vel.any()
    uniform_pos, _ = np.empty((3, 500)), np.empty((3, 500))
    swarm_init(uniform_pos, _, lo, hi, key)
    swarm_init_near(pos, vel, lo, hi, 0.5 * (lo + hi), 0.5, key)
    np.testing.assert_array_equal(pos, uniform_pos)


def test_random_streams_are_uniform_and_reproducible() -> None:
    def draw(seed: int) -> np.ndarray:
        key = stream_seed(seed, 0, 0)
        return np.array([uniform(key, np.uint64(i)) for i in range(20000)])

    a, b, c = draw(5), draw(5), draw(6)
    np.testing.assert_array_equal(a, b)
    assert not np.array_equal(a, c)
    assert a.min() >= 0.0 and a.max() < 1.0
    assert abs(a.mean() - 0.5) < 0.01
    hist, _ = np.histogram(a, bins=10, range=(0, 1))
    assert hist.min() > 1800
