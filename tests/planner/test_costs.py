"""The five cost terms against hand-computed values (docs/interpretation.md)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from gpso.planner.kernels.costs import (
    BIG,
    cost_batch,
    cost_terms,
    segment_distance,
    uav_cost,
    work_size,
)
from gpso.planner.kernels.geometry import ProblemArrays, as_candidates, decode
from gpso.planner.kernels.nash import score_swarm, scratch
from gpso.scenario import SafetyMode
from gpso.terrain import HeightGrid
from tests.support.problems import paths, problem, problem_in, two_uavs


def _term(j: int, P: ProblemArrays, n: int, pts: np.ndarray, gnd: np.ndarray) -> float:
    out = np.empty(5)
    cost_terms(P, n, pts, gnd, out)
    return float(out[j])


def j1_formation(P: ProblemArrays, n: int, pts: np.ndarray, gnd: np.ndarray) -> float:
    return _term(0, P, n, pts, gnd)


def j2_length(P: ProblemArrays, n: int, pts: np.ndarray, gnd: np.ndarray) -> float:
    return _term(1, P, n, pts, gnd)


def j3_threat(P: ProblemArrays, n: int, pts: np.ndarray, gnd: np.ndarray) -> float:
    return _term(2, P, n, pts, gnd)


def j4_altitude(P: ProblemArrays, n: int, pts: np.ndarray, gnd: np.ndarray) -> float:
    return _term(3, P, n, pts, gnd)


def j5_smoothness(P: ProblemArrays, n: int, pts: np.ndarray, gnd: np.ndarray) -> float:
    return _term(4, P, n, pts, gnd)


def point_segment_distance(
    cx: float, cy: float, ax: float, ay: float, bx: float, by: float
) -> float:
    """Eq. 8 through the batch kernel: one cylinder, one segment, one candidate."""
    with np.errstate(divide="ignore", over="ignore"):  # a degenerate segment: ∞, as the kernel's
        inv_seg2 = np.float64(1.0) / np.float64((bx - ax) ** 2 + (by - ay) ** 2)
    return float(segment_distance(cx, cy, ax, ay, bx, by, inv_seg2))


A = [(0, 0, 20), (10, 0, 20), (20, 0, 20)]
B = [(0, 10, 20), (10, 10, 20), (20, 10, 20)]
#: The paper's safety model: collisions at waypoints only, d_s a penalty band.
PAPER = {"safety": {"mode": "paper"}}
#: Field mode with separation exactly r_i + r_j + d_s (no buffer for the flight's drift).
NO_BUFFER = {"safety": {"separation_buffer_m": 0.0}}


class TestPointSegmentDistance:
    def test_foot_inside_the_segment_is_the_perpendicular(self) -> None:
        assert point_segment_distance(5.0, 3.0, 0.0, 0.0, 10.0, 0.0) == pytest.approx(3.0)

    def test_beyond_an_end_is_the_nearer_end_point(self) -> None:
        assert point_segment_distance(13.0, 4.0, 0.0, 0.0, 10.0, 0.0) == pytest.approx(5.0)
        assert point_segment_distance(-3.0, -4.0, 0.0, 0.0, 10.0, 0.0) == pytest.approx(5.0)

    def test_degenerate_segment_is_the_distance_to_the_point(self) -> None:
        assert point_segment_distance(3.0, 4.0, 0.0, 0.0, 0.0, 0.0) == pytest.approx(5.0)

    @given(st.lists(st.floats(-100, 100), min_size=6, max_size=6))
    def test_is_the_minimum_over_the_segment(self, v: list[float]) -> None:
        cx, cy, ax, ay, bx, by = v
        d = point_segment_distance(cx, cy, ax, ay, bx, by)
        t = np.linspace(0.0, 1.0, 2001)
        sampled = np.hypot(ax + t * (bx - ax) - cx, ay + t * (by - ay) - cy).min()
        assert d <= sampled + 1e-9
        assert d >= sampled - math.hypot(bx - ax, by - ay) / 2000 - 1e-9


class TestFormation:
    def test_zero_when_the_shape_is_the_reference(self) -> None:
        prob = problem(two_uavs())
        pts, gnd = paths(A, B)
        assert j1_formation(prob.arrays, 0, pts, gnd) == 0.0

    def test_weighted_squared_edge_error(self) -> None:
        prob = problem(two_uavs())
        b = [B[0], (10, 12, 20), B[2]]  # edge vector (0, -12, 0), reference (0, -10, 0)
        pts, gnd = paths(A, b)
        assert j1_formation(prob.arrays, 0, pts, gnd) == pytest.approx(2.0 * 4.0)  # μ_a = 2
        assert j1_formation(prob.arrays, 1, pts, gnd) == pytest.approx(1.0 * 4.0)  # μ_b = 1

    def test_infinite_when_the_nearest_neighbour_is_within_ds_plus_2rn(self) -> None:
        prob = problem(two_uavs(**PAPER))
        pts, gnd = paths(A, [B[0], (10, 2.0, 20), B[2]])  # 2.0 m = d_s + 2 r_n
        assert j1_formation(prob.arrays, 0, pts, gnd) == math.inf
        pts, gnd = paths(A, [B[0], (10, 2.01, 20), B[2]])
        assert math.isfinite(j1_formation(prob.arrays, 0, pts, gnd))

    @pytest.mark.parametrize("seed", [0, 1, 2, 3])
    def test_equals_the_dense_laplacian_quadratic_form(self, seed: int) -> None:
        rng = np.random.default_rng(seed)
        S, K = 4, 3
        edges = [(0, 1), (0, 2), (0, 3), (1, 2), (1, 3), (2, 3)]
        mu = rng.uniform(0, 2, (S, len(edges)))
        ids = ["l", "f1", "f2", "f3"]
        sc = two_uavs(
            uavs=[
                {
                    "id": ids[n],
                    "role": "leader" if n == 0 else "follower",
                    "leader": None if n == 0 else "l",
                    "start": [n * 10.0, 0, 20],
                    "target": [n * 10.0, 40, 20],
                    "edge_weights": mu[n].tolist(),
                }
                for n in range(S)
            ],
            formation={"edges": [[ids[a], ids[b]] for a, b in edges]},
            waypoints=K,
        )
        prob = problem(sc)
        pts = np.zeros((S, K + 2, 3))
        for n in range(S):  # well apart: no collision
            pts[n] = (
                [(n * 10.0, 0, 20)]
                + [
                    (
                        n * 10.0 + rng.uniform(-3, 3),
                        10.0 * k + rng.uniform(-3, 3),
                        rng.uniform(5, 35),
                    )
                    for k in range(1, K + 1)
                ]
                + [(n * 10.0, 40, 20)]
            )
        gnd = np.zeros((S, K + 2))
        D = np.zeros((S, len(edges)))
        for e, (a, b) in enumerate(edges):
            D[a, e], D[b, e] = 1.0, -1.0
        ref = prob.arrays.ref.reshape(-1)
        for n in range(S):
            L = np.kron(D @ np.diag(mu[n]) @ D.T, np.eye(3))
            dense = sum(
                (pts[:, k].reshape(-1) - ref) @ L @ (pts[:, k].reshape(-1) - ref)
                for k in range(1, K + 1)
            )
            assert j1_formation(prob.arrays, n, pts, gnd) == pytest.approx(dense, rel=1e-12)


class TestLength:
    def test_sum_of_squared_segment_lengths(self) -> None:
        prob = problem(two_uavs())
        pts, gnd = paths([(0, 0, 20), (3, 4, 20), (3, 4, 32)], B)
        assert j2_length(prob.arrays, 0, pts, gnd) == pytest.approx(25.0 + 144.0)

    def test_uses_the_true_altitude_over_terrain(self) -> None:
        # Ground rises 0.5 m per metre east: each 10 m leg climbs 5 m at constant AGL.
        sc = two_uavs()
        xs = np.arange(-50.0, 51.0)
        grid = HeightGrid(np.tile(0.5 * (xs + 50.0), (101, 1)), -50.0, -50.0, 1.0, 1.0)
        prob = problem(sc, grid)
        pts, _ = paths(A, B)
        gnd = np.array([[grid.sample(x, y)[()] for x, y, _ in p] for p in (A, B)])
        assert j2_length(prob.arrays, 0, pts, gnd) == pytest.approx(2 * (100.0 + 25.0))


class TestThreat:
    def test_three_bands(self) -> None:
        # r_n = 0.5, d_s = 1, r_τ = 1: ∞ within 1.5, linear intrusion up to 2.5, 0 beyond.
        def j3(cy: float) -> float:
            sc = two_uavs(**PAPER, obstacles=[{"name": "o", "x": 10, "y": cy, "radius_m": 1}])
            pts, gnd = paths(A, B)
            return j3_threat(problem(sc).arrays, 0, pts, gnd)

        assert j3(-3.0) == 0.0
        # Both segments end at (10, 0): the foot of the perpendicular is an end point.
        assert j3(-2.0) == pytest.approx(2 * 0.5)
        assert j3(-1.6) == pytest.approx(2 * 0.9)
        assert j3(-1.5) == math.inf

    def test_nearer_end_point_when_the_foot_is_outside(self) -> None:
        sc = two_uavs(**PAPER, obstacles=[{"name": "o", "x": 22, "y": 0, "radius_m": 0.1}])
        pts, gnd = paths(A, B)
        # d = 2 from the end point (20, 0) of segment 2, 12 from segment 1; bands: ∞ within
        # 0.6, penalty up to 1.6: both 0. At x = 21 segment 2 is 1 m away: 1.6 − 1.
        assert j3_threat(problem(sc).arrays, 0, pts, gnd) == 0.0
        sc = two_uavs(**PAPER, obstacles=[{"name": "o", "x": 21, "y": 0, "radius_m": 0.1}])
        assert j3_threat(problem(sc).arrays, 0, pts, gnd) == pytest.approx(1.6 - 1.0)


class TestAltitude:
    def test_distance_from_the_middle_of_the_band(self) -> None:
        prob = problem(two_uavs())  # band [5, 35], h̄ = 20
        pts, gnd = paths([(0, 0, 20), (10, 0, 30), (20, 0, 20)], B)
        assert j4_altitude(prob.arrays, 0, pts, gnd) == pytest.approx(10.0)

    def test_infinite_outside_the_band(self) -> None:
        prob = problem(two_uavs())
        pts, gnd = paths([(0, 0, 20), (10, 0, 35.5), (20, 0, 20)], B)
        assert j4_altitude(prob.arrays, 0, pts, gnd) == math.inf
        pts, gnd = paths([(0, 0, 20), (10, 0, 4.9), (20, 0, 20)], B)
        assert j4_altitude(prob.arrays, 0, pts, gnd) == math.inf


class TestSmoothness:
    def test_right_angle_turn(self) -> None:
        prob = problem(two_uavs())
        pts, gnd = paths([(0, 0, 20), (10, 0, 20), (10, 10, 20)], B)
        assert j5_smoothness(prob.arrays, 0, pts, gnd) == pytest.approx(math.pi / 2)

    def test_climb_change(self) -> None:
        prob = problem(two_uavs(smoothness={"beta1": 1.0, "beta2": 3.0}))
        pts, gnd = paths([(0, 0, 20), (10, 0, 30), (20, 0, 30)], B)
        assert j5_smoothness(prob.arrays, 0, pts, gnd) == pytest.approx(3.0 * math.pi / 4)

    def test_zero_length_projection_takes_its_neighbours_direction(self) -> None:
        prob = problem(two_uavs(waypoints=2))
        pts = np.array([[(0, 0, 20), (10, 0, 20), (10, 0, 20), (10, 10, 20)]] * 2, dtype=float)
        gnd = np.zeros((2, 4))
        # θ(s0, s1→s2) = π/2 and θ(s1→s0, s2) = π/2; climbs all 0.
        assert j5_smoothness(prob.arrays, 0, pts, gnd) == pytest.approx(math.pi)

    def test_vertical_segment_climbs_at_right_angle(self) -> None:
        prob = problem(two_uavs())
        pts, gnd = paths([(0, 0, 20), (0, 0, 25), (10, 0, 25)], B)
        assert j5_smoothness(prob.arrays, 0, pts, gnd) == pytest.approx(math.pi / 2)


class TestTotal:
    def test_weighted_sum_of_terms(self) -> None:
        sc = two_uavs(**PAPER, obstacles=[{"name": "o", "x": 10, "y": -2, "radius_m": 1}])
        prob = problem(sc)
        pts, gnd = paths([(0, 0, 20), (10, 0, 30), (20, 0, 20)], [B[0], (10, 12, 20), B[2]])
        terms = np.empty(5)
        cost_terms(prob.arrays, 0, pts, gnd, terms)
        w = np.array(sc.role_weights.leader.as_tuple())
        assert uav_cost(prob.arrays, 0, pts, gnd) == pytest.approx(float(w @ terms))
        assert terms[0] == pytest.approx(2.0 * (2.0**2 + 10.0**2))  # edge error (0, -2, 10)
        assert terms[3] == pytest.approx(10.0)

    def test_any_infinite_term_makes_the_path_infeasible(self) -> None:
        prob = problem(
            two_uavs(**PAPER, obstacles=[{"name": "o", "x": 10, "y": -1, "radius_m": 1}])
        )
        pts, gnd = paths(A, B)
        assert uav_cost(prob.arrays, 0, pts, gnd) == math.inf

    def test_zero_weight_drops_the_term_and_its_infinity(self) -> None:
        w = {"formation": 0, "length": 1, "threat": 1, "altitude": 1, "smoothness": 1}
        sc = two_uavs()
        uavs = [u.model_dump() for u in sc.uavs]
        uavs[0]["weights"] = w
        prob = problem(two_uavs(**PAPER, uavs=uavs))
        pts, gnd = paths(A, [B[0], (10, 1.0, 20), B[2]])  # a collision at waypoint 1
        assert j1_formation(prob.arrays, 0, pts, gnd) == math.inf
        assert uav_cost(prob.arrays, 0, pts, gnd) == pytest.approx(200.0)


def field_cost(P: ProblemArrays, n: int, pts: np.ndarray, gnd: np.ndarray) -> float:
    """The field-mode cost, and that it is BIG · (1 + violation) when infeasible."""
    return float(uav_cost(P, n, pts, gnd))


def violation(cost: float) -> float:
    """The violation in metres an infeasible field-mode cost carries (0 when feasible)."""
    return cost / BIG - 1.0 if cost >= BIG else 0.0


class TestFieldMode:
    """The field model: d_s hard, separation and terrain clearance along whole segments."""

    def test_uavs_crossing_between_waypoints_break_the_separation(self) -> None:
        # At the waypoints the UAVs are 10 m apart; halfway along both segments they meet.
        a = [(0, 0, 20), (10, 10, 20), (20, 0, 20)]
        b = [(0, 10, 20), (10, 0, 20), (20, 10, 20)]
        pts, gnd = paths(a, b)
        assert math.isfinite(uav_cost(problem(two_uavs(**PAPER)).arrays, 0, pts, gnd))
        cost = field_cost(problem(two_uavs(**NO_BUFFER)).arrays, 0, pts, gnd)
        # Two segments, each closest approach 0 against r_a + r_b + d_s = 2 m.
        assert violation(cost) == pytest.approx(4.0)
        # The default 1 m buffer for the flight's drift: 3 m needed on each.
        assert violation(field_cost(problem(two_uavs()).arrays, 0, pts, gnd)) == pytest.approx(6.0)

    def test_the_buffer_is_no_larger_than_the_room_at_the_starts(self) -> None:
        # Starts 2.5 m apart: r_a + r_b + d_s = 2 m leaves 0.5 m of buffer for this pair.
        sc = two_uavs(b_start=(0, 2.5, 20))
        assert problem(sc).arrays.separation[0, 1] == pytest.approx(2.5)
        assert problem(two_uavs()).arrays.separation[0, 1] == pytest.approx(3.0)

    def test_separation_is_the_closed_form_minimum_of_linear_motion(self) -> None:
        # a flies (0,0) → (10,0), b (10, 1.5) → (0, 1.5): halfway they are 1.5 m apart.
        sc = two_uavs(**NO_BUFFER)
        pts, gnd = paths(
            [(0, 0, 20), (10, 0, 20), (20, 0, 20)], [(0, 10, 20), (10, 10, 20), (20, 10, 20)]
        )
        pts[1, 1] = (0.0, 1.5, 20.0)
        pts[1, 0] = (10.0, 1.5, 20.0)  # start moved for the hand computation only
        cost = field_cost(problem(sc).arrays, 0, pts, gnd)
        # Segment 0: relative motion (−10, −1.5) → (10, −1.5): closest 1.5 at s = ½ → 0.5 short.
        # Segment 1: from (10, −1.5) to (0, −10): closest at the start, √102.25 > 2.
        assert violation(cost) == pytest.approx(0.5)

    def test_the_clearance_band_is_hard(self) -> None:
        def cost(cy: float) -> float:
            sc = two_uavs(obstacles=[{"name": "o", "x": 10, "y": cy, "radius_m": 1}])
            pts, gnd = paths(A, B)
            return field_cost(problem(sc).arrays, 0, pts, gnd)

        assert cost(-2.5) < BIG  # exactly r_τ + r_n + d_s from both segments' shared end
        # 0.5 m inside the band on both segments: infeasible by 2 × 0.5 m, not a penalty.
        assert violation(cost(-2.0)) == pytest.approx(1.0)
        assert violation(cost(-1.5)) == pytest.approx(2.0)  # touching: still graded, finite

    def test_a_ridge_between_two_safe_waypoints(self) -> None:
        xs = np.arange(-50.0, 51.0)

        def over(spike_m: float) -> float:
            ridge = np.where(np.abs(xs - 5.0) < 1e-9, spike_m, 0.0)
            grid = HeightGrid(np.tile(ridge, (101, 1)), -50.0, -50.0, 1.0, 1.0)
            pts, _ = paths(A, B)
            gnd = np.zeros((2, 3))
            return field_cost(problem(two_uavs(), grid).arrays, 0, pts, gnd)

        assert over(15.0) < BIG  # 20 m over a 15 m spike: exactly h_min = 5 m
        assert violation(over(16.5)) == pytest.approx(1.5)  # 3.5 m above it: 1.5 m short

    def test_a_costly_candidate_skips_the_terrain_check_only_above_its_bound(self) -> None:
        xs = np.arange(-50.0, 51.0)
        grid = HeightGrid(
            np.tile(np.where(np.abs(xs - 5) < 1e-9, 18.0, 0.0), (101, 1)), -50.0, -50.0, 1.0, 1.0
        )
        P = problem(two_uavs(), grid).arrays
        pts, _ = paths(A, B)
        gnd = np.zeros((2, 3))
        cand = as_candidates(pts, gnd, 0)
        work = np.empty(work_size(1, 1))
        out = np.empty(1)
        cost_batch(P, 0, cand, pts, gnd, np.full(1, np.inf), out, work)
        exact = out[0]
        assert violation(exact) == pytest.approx(3.0)  # 2 m over an 18 m spike
        cost_batch(P, 0, cand, pts, gnd, np.full(1, 1.0), out, work)  # bound below the cost
        assert out[0] < BIG and out[0] <= exact  # the lower bound, terrain unchecked
        cost_batch(P, 0, cand, pts, gnd, np.full(1, BIG * 3.0), out, work)  # feasible bound
        assert out[0] >= BIG  # checked: infeasible, and its cost reaches the bound or more


def follower_batch(
    name: str, mode: SafetyMode, seed: int, spread: float, N: int = 24
) -> tuple[ProblemArrays, np.ndarray, np.ndarray, np.ndarray, np.random.Generator]:
    """f1 of the scenario ``name`` in safety ``mode``: the problem's arrays, N candidates
    around its straight line (``spread`` × each variable's range, clipped to the bounds), and
    everyone's straight paths; the random generator, for more draws."""
    prob = problem_in(name, mode)
    P, u = prob.arrays, 1
    rng = np.random.default_rng(seed)
    width = (P.hi[u] - P.lo[u])[:, None]
    around = prob.straight[u][:, None] + spread * width * rng.standard_normal((width.size, N))
    pos = np.clip(around, P.lo[u][:, None], P.hi[u][:, None])
    pts, gnd = prob.decode_all(prob.straight)
    return P, pos, pts, gnd, rng


@pytest.mark.parametrize("name", ["triangle", "demo-terrain"])
@pytest.mark.parametrize("mode", ["field", "paper"])
# Each example scores a whole swarm of a bundled scenario, path by path: a few, not the profile's.
@settings(max_examples=15)
@given(seed=st.integers(0, 2**31), spread=st.sampled_from([0.0, 0.01, 0.1, 1.0]))
def test_a_batch_costs_what_each_path_costs_alone(
    name: str, mode: SafetyMode, seed: int, spread: float
) -> None:
    """Bit for bit: the checks a batch skips for segments that every candidate keeps far from
    an obstacle or another UAV (``geometry.far_apart``) change nothing, whether the batch's
    candidates are close together or spread over the bounds (its boxes wide) or alone."""
    P, pos, pts, gnd, _ = follower_batch(name, mode, seed, spread)
    u, N = 1, pos.shape[1]
    batch = np.empty(N)
    score_swarm(P, u, pos, pts, gnd, np.full(N, np.inf), batch, scratch(P, N))
    for i in range(N):
        alone_pts, alone_gnd = pts.copy(), gnd.copy()
        decode(P, u, pos[:, i].copy(), alone_pts, alone_gnd)
        assert uav_cost(P, u, alone_pts, alone_gnd) == batch[i]


@pytest.mark.parametrize("name", ["triangle", "demo-terrain", "tree-7"])
@pytest.mark.parametrize("mode", ["field", "paper"])
# Each example scores a whole swarm of a bundled scenario, path by path: a few, not the profile's.
@settings(max_examples=15)
@given(seed=st.integers(0, 2**31), spread=st.sampled_from([0.0, 0.01, 0.1, 1.0]))
def test_scoring_against_personal_bests_decides_as_exact_costs_do(
    name: str, mode: SafetyMode, seed: int, spread: float
) -> None:
    """A swarm's scores against its personal bests (``cost_batch``'s ``bound``): a candidate
    below its bound gets its exact cost, bit for bit; one at or above it gets a lower bound of
    its cost that is still at or above the bound, so it is not kept either way. Bounds just
    below, at and above the exact costs (feasible and infeasible ones), and ∞."""
    P, pos, pts, gnd, rng = follower_batch(name, mode, seed, spread)
    u, N = 1, pos.shape[1]
    work = scratch(P, N)
    exact, scored = np.empty(N), np.empty(N)
    score_swarm(P, u, pos, pts, gnd, np.full(N, np.inf), exact, work)
    factor = rng.choice([0.5, 1 - 1e-9, 1.0, 1 + 1e-9, 2.0, np.inf], N)
    bound = np.where(np.isfinite(exact), exact * factor, np.where(factor > 1.5, np.inf, BIG))
    score_swarm(P, u, pos, pts, gnd, bound, scored, work)
    below = exact < bound
    assert np.array_equal(scored[below], exact[below])
    assert np.all(scored[~below] <= exact[~below])
    assert np.all(scored[~below] >= bound[~below] * (1 - 1e-12))


@pytest.mark.parametrize("name", ["triangle", "demo-terrain", "tree-7"])
@pytest.mark.parametrize("mode", ["field", "paper"])
# Each example scores a whole swarm of a bundled scenario, path by path: a few, not the profile's.
@settings(max_examples=15)
@given(seed=st.integers(0, 2**31), spread=st.sampled_from([0.0, 0.01, 0.1, 1.0]))
def test_a_uavs_own_terms_bound_its_cost_from_below_whatever_the_others_fly(
    name: str, mode: SafetyMode, seed: int, spread: float
) -> None:
    """``Problem.solo`` (the terms that involve no other UAV): the top leader's candidates
    scored there cost at most what they cost with the others flying anywhere (here all around
    their straight lines, up to ``spread`` × the bounds), and scored against a bound they reach
    it only where their cost does; so a leader particle whose game ``game._TopLevel`` skips could
    not have beaten its personal best."""
    prob = problem_in(name, mode)
    P, N = prob.arrays, 24
    rng = np.random.default_rng(seed)
    width = P.hi - P.lo
    x = np.clip(prob.straight + spread * width * rng.standard_normal(width.shape), P.lo, P.hi)
    pts, gnd = prob.decode_all(x)
    around = x[0][:, None] + spread * width[0][:, None] * rng.standard_normal((width.shape[1], N))
    pos = np.clip(around, P.lo[0][:, None], P.hi[0][:, None])
    work = scratch(P, N)
    cost, solo, against = np.empty(N), np.empty(N), np.empty(N)
    score_swarm(P, 0, pos, pts, gnd, np.full(N, np.inf), cost, work)
    score_swarm(prob.solo, 0, pos, pts, gnd, np.full(N, np.inf), solo, work)
    assert np.all(solo <= cost)
    bound = cost * rng.choice([0.5, 1 - 1e-9, 1.0, 1 + 1e-9, 2.0], N)
    score_swarm(prob.solo, 0, pos, pts, gnd, bound, against, work)
    assert np.all(cost[against >= bound] >= bound[against >= bound])
