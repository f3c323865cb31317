"""The field-mode kernels against the certificate's independent NumPy geometry.

The planner's kernels decide feasibility during the search; ``gpso.safety`` measures the plan
afterwards. Both are exact, so they must agree on every candidate: random legs over synthetic
hilly terrain, random pairs of moving UAVs.
"""

from __future__ import annotations

from functools import cache

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from gpso.planner.kernels.field import (
    TERRAIN_SCRATCH,
    _apart,
    _segment_boxes,
    separation_scratch,
    separation_violation,
    terrain_violations,
)
from gpso.planner.problem import Problem, build_problem, ceiling_bounds, terrain_bounds
from gpso.safety.geometry import closest_approach, highest_above_terrain, lowest_above_terrain
from gpso.terrain import HeightGrid, load_height_grid
from gpso.terrain.validation import load_scenario
from tests.support.problems import paths, problem, two_uavs

H_MIN = 5.0
H_MAX = 35.0


def hills(seed: int, cells: int = 40, cell_m: float = 5.0) -> HeightGrid:
    """A synthetic hilly DEM: Gaussian hills (some steep) on a slope, with 1 m noise."""
    rng = np.random.default_rng(seed)
    ys, xs = np.mgrid[0:cells, 0:cells].astype(np.float64)
    h = 100.0 + 0.3 * xs + rng.uniform(-0.5, 0.5, xs.shape)
    for _ in range(6):
        cx, cy, w = rng.uniform(0, cells), rng.uniform(0, cells), rng.uniform(1.5, 8)
        h += rng.uniform(5, 30) * np.exp(-((xs - cx) ** 2 + (ys - cy) ** 2) / (2 * w * w))
    return HeightGrid(h, -10.0, -10.0, cell_m, cell_m)


def kernel_violation(grid: HeightGrid, legs: np.ndarray, ceiling: bool = False) -> np.ndarray:
    """The kernel's terrain violation (h_min; with ``ceiling``, H_MAX) of each one-leg
    candidate in ``legs`` (N, 2, 3) given as x, y, z AGL."""
    _, _, log2 = terrain_bounds(grid, H_MIN, 300.0)
    if ceiling:
        heights, limits, highest = ceiling_bounds(grid, H_MAX, 300.0)
    else:
        heights, (limits, highest, _) = grid.heights, terrain_bounds(grid, H_MIN, 300.0)
    N = legs.shape[0]
    cand = np.empty((4, 2, N))
    cand[:3] = legs.transpose(2, 1, 0)
    cand[3] = grid.sample(cand[0], cand[1])
    out = np.zeros(N)
    terrain_violations(
        heights,
        np.array([grid.x0, grid.y0, grid.dx, grid.dy]),
        limits,
        highest,
        log2,
        cand,
        np.full(N, np.inf),
        out,
        np.empty(TERRAIN_SCRATCH),
        -1.0 if ceiling else 1.0,
    )
    return out


def random_legs(seed: int, held_at: float, n: int = 64) -> tuple[HeightGrid, np.ndarray]:
    """Hills and ``n`` one-leg candidates over them, (n, 2, 3) x, y, z AGL in the band.

    Legs up to ~100 m (20 cells): within the PIECES halvings the kernel's answer is exact; a
    longer leg grazing the limit over a long stretch may end on the conservative bound
    (kernels.field), which an equality cannot allow. A quarter of the legs start or end at a
    waypoint held at ``held_at``, as the decoder clamps many (the kernel walks down to that
    end without bounds)."""
    rng = np.random.default_rng(seed)
    legs = np.empty((n, 2, 3))
    legs[:, 0, :2] = rng.uniform(-20.0, 200.0, (n, 2))
    legs[:, 1, :2] = np.clip(legs[:, 0, :2] + rng.uniform(-70.0, 70.0, (n, 2)), -20.0, 200.0)
    legs[:, :, 2] = rng.uniform(H_MIN, H_MAX, (n, 2))
    legs[: n // 8, 0, 2] = held_at
    legs[n // 8 : n // 4, 1, 2] = held_at
    return hills(seed % 17), legs


@given(seed=st.integers(0, 100_000))
def test_terrain_kernel_agrees_with_the_exact_lowest_point(seed: int) -> None:
    grid, legs = random_legs(seed, held_at=H_MIN)
    got = kernel_violation(grid, legs)
    for i in range(legs.shape[0]):
        p, q = (legs[i, j] + (0.0, 0.0, grid.sample(*legs[i, j, :2])[()]) for j in (0, 1))
        low, _ = lowest_above_terrain(grid, p, q)
        if low >= H_MIN - 1e-12:
            # Clear (a leg held at h_min at one end reads h_min there to the rounding).
            assert got[i] == 0.0, (i, low, got[i])
        elif low < H_MIN - 1e-9:
            # Short of h_min: the kernel says so, by no more than the deepest shortfall.
            assert 0.0 < got[i] <= H_MIN - low + 1e-9, (i, low, got[i])


@given(seed=st.integers(0, 100_000))
def test_ceiling_kernel_agrees_with_the_exact_highest_point(seed: int) -> None:
    """The band's ceiling between waypoints: the same walk over the terrain turned upside down
    finds every leg that gets more than h_max above the ground (over a valley, or off a
    ridge), and by no more than the highest excess."""
    grid, legs = random_legs(seed, held_at=H_MAX)
    got = kernel_violation(grid, legs, ceiling=True)
    for i in range(legs.shape[0]):
        p, q = (legs[i, j] + (0.0, 0.0, grid.sample(*legs[i, j, :2])[()]) for j in (0, 1))
        high, _ = highest_above_terrain(grid, p, q)
        if high <= H_MAX + 1e-12:
            assert got[i] == 0.0, (i, high, got[i])
        elif high > H_MAX + 1e-9:
            assert 0.0 < got[i] <= high - H_MAX + 1e-9, (i, high, got[i])
    assert np.all(got >= 0.0)


@given(seed=st.integers(0, 100_000))
def test_a_legs_terrain_violation_does_not_depend_on_the_rest_of_its_batch(seed: int) -> None:
    """The kernel clears a batch's legs at once where each stays above the highest terrain under
    all of them (a swarm that has gathered): a leg's answer must be the same, to the bit, in a
    gathered swarm, alone (its own bounds are the walk's first pieces) and beside a leg across
    the whole grid (the shared bounds far looser)."""
    rng = np.random.default_rng(seed)
    grid = hills(seed % 17)
    N = 96  # enough for the quarters' shared bounds (kernels.field.QUARTER_CROWD)
    centre = rng.uniform(0.0, 180.0, (2, 2))
    legs = np.empty((N, 2, 3))
    legs[:, :, :2] = centre + rng.normal(0.0, rng.uniform(0.1, 4.0), (N, 2, 2))
    legs[:, :, 2] = np.clip(rng.uniform(H_MIN, 35.0, 2) + rng.normal(0.0, 1.0, (N, 2)), H_MIN, 35.0)
    gathered = kernel_violation(grid, legs)
    across = np.array([(-20.0, -20.0, 30.0), (200.0, 200.0, 30.0)])
    for i in range(N):
        alone = kernel_violation(grid, legs[i : i + 1])[0]
        beside = kernel_violation(grid, np.stack([legs[i], across]))[0]
        assert alone == beside == gathered[i], (i, alone, beside, gathered[i])


def test_terrain_kernel_finds_a_spike_between_waypoints() -> None:
    xs = np.arange(0.0, 41.0)
    grid = HeightGrid(
        np.tile(np.where(np.abs(xs - 17) < 1e-9, 18.0, 0.0), (5, 1)), 0.0, -2.0, 1.0, 1.0
    )
    legs = np.array([[(0.0, 0.0, 20.0), (40.0, 0.0, 20.0)]])
    assert kernel_violation(grid, legs)[0] == pytest.approx(H_MIN - 2.0)


def test_ceiling_kernel_finds_a_trench_between_waypoints() -> None:
    """Both ends 30 m above flat ground, a 12 m deep trench one cell wide between them: the
    leg is 42 m above its floor, 7 m over H_MAX (the waypoints alone say 30 m). The kernel
    stops at the first point it finds over (the optimiser needs how far off, not the worst)."""
    xs = np.arange(0.0, 41.0)
    grid = HeightGrid(
        np.tile(np.where(np.abs(xs - 23) < 1e-9, -12.0, 0.0), (5, 1)), 0.0, -2.0, 1.0, 1.0
    )
    legs = np.array([[(0.0, 0.0, 30.0), (40.0, 0.0, 30.0)]])
    assert kernel_violation(grid, legs)[0] == 0.0
    assert 0.0 < kernel_violation(grid, legs, ceiling=True)[0] <= 42.0 - H_MAX


@given(st.lists(st.floats(-30.0, 30.0), min_size=12, max_size=12))
def test_separation_kernel_is_the_closed_form_closest_approach(v: list[float]) -> None:
    a = [(v[0], v[1], 20.0 + v[2] / 10), (v[3], v[4], 20.0 + v[5] / 10), (20, 0, 20)]
    b = [(v[6], v[7], 20.0 + v[8] / 10), (v[9], v[10], 20.0 + v[11] / 10), (20, 10, 20)]
    pts, gnd = paths(a, b)
    prob = problem(two_uavs(safety={"separation_buffer_m": 0.0}))
    cand = np.empty((4, 3, 1))
    cand[:3, :, 0] = pts[0].T
    cand[3] = 0.0
    out = np.empty(1)
    separation_violation(prob.arrays, 0, 0, cand, pts, gnd, out, _scratch(cand))
    dist, _ = closest_approach(pts[0], pts[1])
    need = 0.5 + 0.5 + 1.0
    assert out[0] == pytest.approx(np.maximum(need - dist, 0.0).sum(), abs=1e-9)


@given(seed=st.integers(0, 100_000))
def test_separation_kernel_finds_every_close_pass_of_a_swarm(seed: int) -> None:
    """A batch of candidates passing the other UAV from far off and fast: every one that passes
    closer than the need (2 m) is found, by how much, and none that keeps it, down to passes
    that graze the need within 10⁻⁶ m."""
    rng = np.random.default_rng(seed)
    N = 96
    other = [(0.0, 0.0, 20.0), (rng.uniform(-40, 40), rng.uniform(-40, 40), 20.0), (20, 0, 20)]
    pts, gnd = paths(other, other)
    prob = problem(two_uavs(safety={"separation_buffer_m": 0.0}))
    need = 0.5 + 0.5 + 1.0
    # Candidates whose first leg passes the other UAV's at a chosen distance: from far off, on
    # a line whose closest approach to the other's relative motion is `miss` at s*.
    miss = need * (1.0 + rng.choice([-1.0, 1.0], N) * rng.choice([0.5, 1e-3, 1e-6], N))
    s_star = rng.uniform(-0.2, 1.2, N)  # some closest at an end of the leg
    u = rng.normal(size=(N, 3))
    u /= np.linalg.norm(u, axis=1, keepdims=True)
    side = np.cross(u, rng.normal(size=(N, 3)))
    side /= np.linalg.norm(side, axis=1, keepdims=True)
    speed = rng.uniform(5.0, 400.0, N)
    closest = side * miss[:, None]
    r0, dr = closest - s_star[:, None] * speed[:, None] * u, speed[:, None] * u
    other_leg = pts[1, :2]
    cand = np.empty((4, 3, N))
    cand[:3, 0] = (other_leg[0] + r0).T
    cand[:3, 1] = (other_leg[1] + r0 + dr).T
    cand[:3, 2] = np.array(other[2])[:, None] + (cand[:3, 1] - other_leg[1][:, None])
    cand[3] = 0.0
    out = np.empty(N)
    separation_violation(prob.arrays, 0, 0, cand, pts, gnd, out, _scratch(cand))
    for i in range(N):
        dist, _ = closest_approach(cand[:3, :, i].T, pts[1])
        if 0.0 < s_star[i] < 1.0:
            assert dist[0] == pytest.approx(miss[i], rel=1e-9)
        want = np.maximum(need - dist, 0.0).sum()
        assert (out[i] > 0.0) == (want > 0.0), (i, miss[i], out[i])
        assert out[i] == pytest.approx(want, abs=1e-9)


def test_a_leader_path_through_an_obstacle_skips_its_followers_game() -> None:
    """Field mode: no followers' equilibrium can make a leader path that hits an obstacle
    feasible, so their game is not played for it (the search is spared, the verdict the same)."""
    from gpso.planner.game import _followers_game
    from gpso.planner.kernels.costs import BIG
    from gpso.scenario import SwarmSettings

    sc = two_uavs(obstacles=[{"name": "o", "x": 10, "y": 0, "radius_m": 2}], waypoints=1)
    prob = problem(sc)
    through = prob.straight[0].copy()  # straight through the cylinder at (10, 0)
    around = through.copy()
    around[2] += 0.7  # heading north-east first: waypoint 1 well clear of it
    batch = _followers_game(
        prob,
        0,
        np.array([through, around]),
        prob.straight.copy(),
        SwarmSettings(particles=8, iterations=5),
        None,
        1,
    )
    assert batch.leader_cost[0] >= BIG  # infeasible, graded
    np.testing.assert_array_equal(batch.x[0, 1], prob.straight[1])  # the follower not played
    assert batch.evaluations < 2 * 8 * 6  # one candidate's game only


def _scratch(cand: np.ndarray) -> np.ndarray:
    """The separation kernel's scratch for ``cand``, filled with NaN: nothing may be read
    from it before it is written."""
    return np.full(separation_scratch(cand.shape[1] - 2), np.nan)


@cache
def _grid32() -> Problem:
    sc, base = load_scenario("grid-32")
    return build_problem(sc, load_height_grid(sc, base))


@given(seed=st.integers(0, 100_000), spread=st.sampled_from([0.5, 3.0, 12.0, 60.0]))
def test_the_separation_kernel_skips_only_pairs_whose_terms_are_zero(
    seed: int, spread: float
) -> None:
    """A batch of candidates of one UAV of grid-32 around its straight path, among 31 others
    8 m apart: the kernel skips the (UAV, leg) pairs whose boxes are apart, and each
    candidate's sum is bit for bit what it is alone in a batch (its own box, the most pairs
    skipped) and what an independent closest approach gives."""
    prob = _grid32()
    P = prob.arrays
    pts, gnd = prob.decode_all(prob.straight)
    rng = np.random.default_rng(seed)
    n = int(rng.integers(prob.S))
    N = 16  # each checked alone and against an independent closest approach to every UAV
    cand = np.empty((4, pts.shape[1], N))
    cand[:3] = pts[n].T[:, :, None] + rng.uniform(-spread, spread, (3, pts.shape[1], N))
    cand[:3, 0], cand[:3, -1] = pts[n, 0][:, None], pts[n, -1][:, None]
    cand[3] = 0.0
    batch = np.empty(N)
    separation_violation(P, n, n, cand, pts, gnd, batch, _scratch(cand))
    for i in range(N):
        alone = np.empty(1)
        one = np.ascontiguousarray(cand[:, :, i : i + 1])
        separation_violation(P, n, n, one, pts, gnd, alone, _scratch(one))
        assert alone[0] == batch[i]
        want = 0.0
        for m in range(prob.S):
            if m != n:
                dist, _ = closest_approach(cand[:3, :, i].T, pts[m])
                want += float(np.maximum(P.separation[n, m] - dist, 0.0).sum())
        assert batch[i] == pytest.approx(want, abs=1e-9)
    if spread == 12.0:  # among its neighbours: some candidates too close, far UAVs skipped
        assert (batch > 0).any()
        boxes = np.empty((cand.shape[1], 6))
        _segment_boxes(cand, boxes)
        skipped = [
            _apart(boxes, k, *pts[m, k], *pts[m, k + 1], P.separation[n, m] ** 2)
            for m in range(prob.S)
            if m != n
            for k in range(pts.shape[1] - 1)
        ]
        assert 0 < sum(skipped) < len(skipped)
