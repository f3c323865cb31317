"""The followers' equilibrium: the formation seed, the refining best responses, and a gap that an
optimiser sharing none of the planner's code cannot beat by more than stated."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from scipy.optimize import differential_evolution

from gpso.planner import apply_preset, plan
from gpso.planner.equilibrium import (
    GAP_METHOD,
    NEAR_FACTOR,
    _disturbed,
    _partners,
    _true_paths,
    refine,
    refine_rounds_bound,
)
from gpso.planner.kernels.costs import cost_terms
from gpso.planner.kernels.geometry import formation_seed
from gpso.planner.kernels.nash import score_swarm, scratch
from gpso.planner.problem import Problem, build_problem
from gpso.scenario import Plan, Scenario
from gpso.terrain import load_height_grid
from gpso.terrain.validation import load_scenario
from tests.support.problems import problem, two_uavs

#: Differential evolution's population (the tester's search of the issue, with more of it).
POPULATION = 60
LEADER_PATH = [(0, 0, 20), (5, 2, 22), (10, -1, 25), (15, 1, 21), (20, 0, 20)]


def test_the_formation_seed_flies_the_leaders_path_shifted_by_the_offset() -> None:
    # b's reference is its target, 10 m north of a's: the seed puts b 10 m north of each of
    # a's waypoints, so the edge term of J1 (μ ‖(P_a − P_b) − (ref_a − ref_b)‖²) is 0.
    prob = problem(two_uavs(waypoints=3))
    pts = np.zeros((2, 5, 3))
    gnd = np.zeros((2, 5))
    pts[0] = LEADER_PATH
    x = np.empty(9)
    formation_seed(prob.arrays, 1, 0, pts, x)
    both, ground = prob.decode_all(np.stack([prob.straight[0], x]))
    shifted = np.array(LEADER_PATH[1:4]) + np.array([0.0, 10.0, 0.0])
    np.testing.assert_allclose(both[1, 1:4], shifted, atol=1e-6)
    pts[1] = both[1]
    terms = np.empty(5)
    cost_terms(prob.arrays, 1, pts, gnd, terms)
    assert terms[0] == pytest.approx(0.0, abs=1e-9)
    assert ground[1].tolist() == [0.0] * 5


@given(
    st.lists(
        st.tuples(st.floats(-60, 60), st.floats(-60, 60), st.floats(-10, 80)),
        min_size=3,
        max_size=3,
    )
)
def test_the_formation_seed_stays_inside_the_followers_bounds(
    way: list[tuple[float, float, float]],
) -> None:
    prob = problem(two_uavs(waypoints=3))
    pts = np.zeros((2, 5, 3))
    pts[0, 1:4] = way
    x = np.empty(9)
    formation_seed(prob.arrays, 1, 0, pts, x)
    P = prob.arrays
    assert np.all(x >= P.lo[1] - 1e-12) and np.all(x <= P.hi[1] + 1e-12)


def test_no_rounds_keep_the_games_profile() -> None:
    prob = problem(two_uavs(waypoints=3))
    x, evaluations = refine(prob, prob.straight, 0, seed=1)
    assert evaluations == 0 and np.array_equal(x, prob.straight)


def _straight_triangle() -> tuple[Problem, np.ndarray]:
    """The triangle's problem and its straight lines: followers far from their best replies
    (every first response gains more than 1 %)."""
    sc, base = load_scenario("triangle")
    prob = build_problem(sc, load_height_grid(sc, base))
    return prob, prob.straight.copy()


def test_a_round_that_would_end_field_safety_is_undone() -> None:
    """``keeps_safe`` says the start is field-safe and nothing after it is: the round's
    responses, each cheaper, are all undone and the refinement ends with the start."""
    prob, x0 = _straight_triangle()
    verdicts: list[np.ndarray] = []

    def keeps_safe(x: np.ndarray) -> bool:
        verdicts.append(x.copy())
        return len(verdicts) == 1

    x, evaluations = refine(prob, x0, 10, seed=1, keeps_safe=keeps_safe)
    assert evaluations > 0 and len(verdicts) == 2  # the start, then the first round
    assert not np.array_equal(verdicts[1], x0)  # the round did move the followers ...
    assert np.array_equal(x, x0)  # ... and was undone
    # A start that is not field-safe is no reason to undo anything.
    moved, _ = refine(prob, x0, 1, seed=1, keeps_safe=lambda x: False)
    assert not np.array_equal(moved, x0)


def test_a_route_switch_gets_its_polishing_rounds() -> None:
    """One round asked for, but its responses each gain ≥ 1 % (route switches): the refinement
    plays more rounds after it (as many as asked for after the last switch), never more than
    ``refine_rounds_bound``."""
    prob, x0 = _straight_triangle()
    played: list[int] = []

    def count(x: np.ndarray) -> bool:
        played.append(1)
        return True

    refine(prob, x0, 1, seed=1, keeps_safe=count)
    rounds = len(played) - 1  # the first verdict is the start's
    assert rounds == refine_rounds_bound(1) == 2


def test_a_settled_follower_is_disturbed_only_by_the_uavs_it_is_coupled_to() -> None:
    """v-16 on its straight lines, follower n on the right arm: a move of a UAV on the other
    arm passing 3 × the need from n's path (and its slot) leaves n settled; passing at
    1.5 × the need, or any move of n's partners (the leader and its arm neighbours) or of n
    itself, disturbs it."""
    sc, base = load_scenario("v-16")
    prob = build_problem(sc, load_height_grid(sc, base))
    seen = _true_paths(*prob.decode_all(prob.straight))
    partners = _partners(prob)
    n = prob.ids.index(sc.uavs[5].id)
    root = prob.ids.index(sc.root().id)
    assert root in partners[n] and len(partners[n]) == 3
    far = next(
        m
        for m in range(prob.S)
        if m not in partners[n] | {n, root}
        and np.linalg.norm(seen[m] - seen[n], axis=1).min() > 10 * prob.arrays.separation[n, m]
    )
    need = prob.arrays.separation[n, far]
    # n's path and its slot lie within a few cm of each other on the straight lines
    way = prob.ids.index(sc.uavs[5].leader or "")
    slot = seen[way] + (prob.arrays.ref[n] - prob.arrays.ref[way])
    assert np.abs(slot[1:-1] - seen[n][1:-1]).max() < 0.5
    side = np.array([0.0, 0.0, 1.0])  # straight up: the paths are level

    def moved_to(factor: float) -> np.ndarray:
        now = seen.copy()
        now[far] = seen[n] + factor * need * side
        return now

    assert not _disturbed(prob, n, seen, seen, partners[n])
    assert not _disturbed(prob, n, seen, moved_to(1.5 * NEAR_FACTOR), partners[n])
    assert _disturbed(prob, n, seen, moved_to(0.75 * NEAR_FACTOR), partners[n])
    for m in [*partners[n], n]:
        now = seen.copy()
        now[m, 3, 0] += 0.01
        assert _disturbed(prob, n, seen, now, partners[n])


@pytest.fixture(scope="module")
def quick_triangle() -> tuple[Scenario, Plan]:
    sc, _ = load_scenario("triangle")
    sc = apply_preset(sc, "quick")
    return sc, plan(sc, "gpso", seed=0)


@pytest.mark.slow
def test_no_follower_does_more_than_3_percent_better_by_differential_evolution(
    quick_triangle: tuple[Scenario, Plan],
) -> None:
    """The issue's check, as a tester ran it: each follower's cost re-minimised by SciPy's
    differential evolution over the same bounded strategy space, the incumbent in its first
    population, everyone else fixed at the plan."""
    sc, p = quick_triangle
    prob = problem(sc)
    ids = [u.id for u in p.uavs]
    way = np.array([u.waypoints for u in p.uavs])
    # The plan's decision vectors, from its waypoints (the seed of a UAV shifted by 0 from
    # itself is its own path).
    x = np.empty((prob.S, 3 * sc.waypoints))
    for n in range(prob.S):
        formation_seed(prob.arrays, n, n, way, x[n])
    np.testing.assert_allclose(prob.decode_all(x)[0], way, atol=1e-6)
    P = prob.arrays

    def best_found(n: int, profile: np.ndarray) -> tuple[float, float]:
        """(n's cost at ``profile``, the best differential evolution finds from it)."""

        pts, gnd = prob.decode_all(profile)
        work = scratch(P, POPULATION)

        def cost(v: np.ndarray) -> np.ndarray:
            """n's cost at each column of ``v`` (3K, M), as the planner scores a swarm."""
            out = np.empty(v.shape[1])
            for a in range(0, v.shape[1], POPULATION):
                batch = np.ascontiguousarray(v[:, a : a + POPULATION])
                w = work if batch.shape[1] == POPULATION else scratch(P, batch.shape[1])
                score_swarm(
                    P,
                    n,
                    batch,
                    pts,
                    gnd,
                    np.full(batch.shape[1], np.inf),
                    out[a : a + POPULATION],
                    w,
                )
            return out

        rng = np.random.default_rng(0)
        init = rng.uniform(P.lo[n], P.hi[n], size=(POPULATION, x.shape[1]))
        init[0] = profile[n]
        found = differential_evolution(
            cost,
            list(zip(P.lo[n], P.hi[n], strict=True)),
            init=init,
            maxiter=3000,
            seed=0,
            polish=False,
            tol=0,
            vectorized=True,
            updating="deferred",
        )
        at = float(cost(profile[n][:, None].copy())[0])
        return at, float(found.fun)

    for fid in ("f1", "f2"):
        n = ids.index(fid)
        at_plan, found = best_found(n, x)
        assert at_plan == pytest.approx(p.uavs[n].cost, rel=1e-9)
        assert found >= at_plan * (1 - 0.03), (fid, found, at_plan)
        assert p.equilibrium.relative_gaps[fid] <= 0.03
    # The checker has teeth: with f1 put back on its straight line it finds the way back (from
    # 105 to about 17.5, the plan's f1 being at about 18).
    off = x.copy()
    off[1] = prob.straight[1]
    at_straight, found = best_found(1, off)
    assert found < 0.5 * at_straight


def test_the_gap_is_measured_the_same_way_whatever_the_preset(
    quick_triangle: tuple[Scenario, Plan],
) -> None:
    _, p = quick_triangle
    assert p.equilibrium.method == GAP_METHOD
    assert "4 starts × 150 particles × 100 iterations over the whole bounds" in GAP_METHOD
    assert "as many within ±5% of each variable's range around the plan's strategy" in GAP_METHOD
    assert "whatever the preset" in GAP_METHOD
    assert p.metrics.nash_gap_relative == max(p.equilibrium.relative_gaps.values())
