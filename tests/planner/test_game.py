"""The Stackelberg–Nash hierarchy: nesting, determinism, stopping rules, best responses."""

from __future__ import annotations

from itertools import pairwise
from typing import Any

import numpy as np
import pytest

import gpso.planner.game as game
from gpso.planner.game import Cancelled, OuterProgress, best_response, solve_game
from gpso.planner.kernels.costs import BIG, cost_batch, uav_cost, work_size
from gpso.planner.kernels.geometry import decode_batch, through
from gpso.planner.kernels.nash import Game, nash_batch, score_swarm
from gpso.scenario import SafetyMode, Scenario, SwarmSettings
from tests.support.problems import problem, problem_in, two_layer

SMALL = SwarmSettings(particles=12, iterations=8)


def test_a_deep_hierarchy_plays_one_game_below_the_top_leader(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    """Every UAV under the top leader plays in one game per leader candidate (layer by layer),
    not a nested game per candidate of each sub-leader: the work of a flat formation."""
    calls: list[tuple[tuple[int, ...], int]] = []
    real = nash_batch

    def spy(P: Any, Q: Any, game: Game, settings: Any, out: Any) -> None:
        calls.append((tuple(game.players.tolist()), game.parent))
        real(P, Q, game, settings, out)

    monkeypatch.setattr(game, "nash_batch", spy)
    prob = problem(two_layer())
    tiny = SwarmSettings(particles=4, iterations=2)
    result = solve_game(prob, tiny, tiny, seed=3)
    ids = prob.ids
    below = tuple(ids.index(u) for u in ("f1", "f2", "g1", "g2"))
    assert calls and all(call == (below, ids.index("L")) for call in calls)
    assert len(calls) == 3  # one batch of the leader's 4 particles per outer iteration
    # The estimate counts exactly that: per leader strategy one game of four players.
    assert result.evaluations <= 4 * 3 * (1 + 4 * 4 * 3)
    pts, gnd = prob.decode_all(result.x)
    assert result.x.shape == (5, 12)
    assert len(result.leader_history) == 3
    assert set(result.follower_history) == {"f1", "f2", "g1", "g2"}
    for n in range(5):
        assert np.isfinite(uav_cost(prob.arrays, n, pts, gnd))


def test_a_sub_leader_is_scored_with_its_followers_carried() -> None:
    """The anticipating arrays: f1's weights on the edges inside its subtree (f1-g1, f1-g2,
    g1-g2) are dropped and g1, g2 move with it; nobody else's arrays change."""
    prob = problem(two_layer())
    P, Q, ids = prob.arrays, prob.anticipating, prob.ids
    f1, g1, g2 = ids.index("f1"), ids.index("g1"), ids.index("g2")
    np.testing.assert_array_equal(Q.mu[f1], [1, 0, 0, 0, 0])
    np.testing.assert_array_equal(P.mu[f1], [1, 0, 1, 1, 0])
    assert Q.carried[f1, g1] == Q.carried[f1, g2] == 1.0 and Q.carried.sum() == 2 + 4
    for n in (g1, g2, ids.index("f2")):
        np.testing.assert_array_equal(Q.mu[n], P.mu[n])
    assert not P.carried.any()


def test_a_sub_leader_answers_for_what_its_carried_followers_would_hit() -> None:
    """Field mode: f1 swings right of the cylinder (x = 58 at waypoints 2 and 3, clear of it
    itself), which would carry g1 and g2 (offsets (∓5, −10)) into its d_s band. Scored with
    them carried, f1's candidate costs BIG · (1 + their intrusions), hand-computed: g1's segment
    (53, 54) → (35, 72) passes 54/√648 = 2.1213 m from the centre (50, 60), 6.5 − 2.1213 inside
    the 5 + 0.5 + 1 m band; g2's (63, 54) → (45, 72) passes 126/√648 = 4.9497 m from it.
    Scored plainly (g1, g2 staying put) the same candidate is feasible."""
    prob = problem(two_layer())
    ids = prob.ids
    f1, f2 = ids.index("f1"), ids.index("f2")
    x = prob.straight.copy()
    pts, gnd = prob.decode_all(x)
    aside = pts[f2].copy()
    aside[1:5, 0] = 80.0  # f2 out of f1's way
    through(prob.arrays, f2, aside, x[f2])
    pts, gnd = prob.decode_all(x)
    way = pts[f1].copy()
    way[2:4, 0] = 58.0
    x_n = np.empty(x.shape[1])
    through(prob.arrays, f1, way, x_n)
    cand = np.empty((4, 6, 1))
    decode_batch(prob.arrays, f1, x_n[:, None], cand)
    np.testing.assert_allclose(cand[0, :, 0], [40, 40, 58, 58, 40, 40])
    work = np.empty(work_size(4, 1))
    out = np.empty(1)
    cost_batch(prob.arrays, f1, cand, pts, gnd, np.full(1, np.inf), out, work)
    assert out[0] < BIG
    cost_batch(prob.anticipating, f1, cand, pts, gnd, np.full(1, np.inf), out, work)
    g1_in = 6.5 - 54 / np.sqrt(648)
    g2_in = 6.5 - 126 / np.sqrt(648)
    assert out[0] == pytest.approx(BIG * (1 + g1_in + g2_in), rel=1e-12)


def test_a_sub_leaders_best_response_moves_its_followers_with_it() -> None:
    """f1's best response shifts g1 and g2 by f1's own move at every waypoint (to the cm: the
    moved paths are re-encoded within their bounds), so their offsets from f1 are kept."""
    prob = problem(two_layer())
    ids = prob.ids
    f1 = ids.index("f1")
    x = prob.straight.copy()
    x[f1, 2::3] += 0.2  # f1 veers off its place beside L: its best response comes back
    moved, cost, _ = best_response(prob, f1, x, SMALL, seed=2, starts=2)
    before, _ = prob.decode_all(x)
    after, gnd = prob.decode_all(moved)
    assert np.abs(after[f1] - before[f1]).max() > 1.0
    assert cost == pytest.approx(float(uav_cost(prob.arrays, f1, after, gnd)))
    for g in (ids.index("g1"), ids.index("g2")):
        np.testing.assert_allclose(after[g] - after[f1], before[g] - before[f1], atol=0.01)
    assert np.array_equal(moved[ids.index("f2")], x[ids.index("f2")])


def test_same_seed_same_plan_and_other_seed_other_plan(triangle: Scenario) -> None:
    prob = problem(triangle)
    a = solve_game(prob, SMALL, SMALL, seed=11)
    b = solve_game(prob, SMALL, SMALL, seed=11)
    c = solve_game(prob, SMALL, SMALL, seed=12)
    np.testing.assert_array_equal(a.x, b.x)
    assert a.leader_history == b.leader_history
    assert not np.array_equal(a.x, c.x)


def test_progress_after_every_outer_iteration_and_costs_never_rise(triangle: Scenario) -> None:
    events: list[OuterProgress] = []
    solve_game(problem(triangle), SMALL, SMALL, seed=1, progress=events.append)
    # the first iteration is seen midway too (OuterProgress)
    assert [e.iteration for e in events] == [0, *range(SMALL.iterations + 1)]
    assert [e.midway for e in events] == [True] + [False] * (SMALL.iterations + 1)
    costs = [e.leader_cost for e in events]
    assert all(b <= a for a, b in pairwise(costs))
    assert set(events[-1].follower_costs) == {"f1", "f2"}
    assert events[-1].evaluations > events[0].evaluations


def test_cancel_keeps_the_partial_history(triangle: Scenario) -> None:
    with pytest.raises(Cancelled) as info:
        solve_game(problem(triangle), SMALL, SMALL, seed=1, progress=lambda e: e.iteration < 3)
    assert info.value.partial is not None
    assert len(info.value.partial.leader_history) == 4
    assert info.value.partial.x.shape == (3, 30)


def test_patience_stops_without_profit(triangle: Scenario) -> None:
    outer = SwarmSettings(particles=6, iterations=200, patience=3)
    result = solve_game(problem(triangle), outer, SMALL, seed=2)
    assert len(result.leader_history) < 201
    tail = result.leader_history[-4:]
    assert len(set(tail)) == 1  # the last patience+1 values show no profit


def test_tolerance_counts_only_real_improvements(triangle: Scenario) -> None:
    """With a tolerance no improvement can reach (all of the cost), every iteration counts
    toward ``patience``: the loops stop after exactly ``patience`` iterations."""
    prob = problem(triangle)
    creep = SwarmSettings(particles=6, iterations=200, patience=3, tolerance=1.0)
    assert len(solve_game(prob, creep, SMALL, seed=2).leader_history) == 3 + 1
    assert (
        len(
            solve_game(
                prob, creep.model_copy(update={"tolerance": 0.0}), SMALL, seed=2
            ).leader_history
        )
        > 3 + 1
    )
    # The inner kernel (here a best response: one player): particles × (3 + 1) + the incumbent.
    _, _, evaluations = best_response(prob, 1, prob.straight, creep, seed=9)
    assert evaluations == 6 * (3 + 1) + 1


def test_warm_start_runs_the_same_game(triangle: Scenario) -> None:
    prob = problem(triangle)
    inner = SwarmSettings(particles=12, iterations=30, patience=3)
    warm = solve_game(prob, SMALL, inner, seed=4, warm_start=True)
    cold = solve_game(prob, SMALL, inner, seed=4, warm_start=False)
    assert warm.evaluations != cold.evaluations
    assert np.isfinite(warm.leader_history[-1])


def test_best_response_is_never_worse_than_the_incumbent(triangle: Scenario) -> None:
    prob = problem(triangle)
    result = solve_game(prob, SMALL, SMALL, seed=5)
    pts, gnd = prob.decode_all(result.x)
    for n in (1, 2):
        x, cost, evaluations = best_response(prob, n, result.x, SMALL, seed=9)
        assert cost <= uav_cost(prob.arrays, n, pts, gnd)
        assert x.shape == result.x.shape
        others = [m for m in range(prob.S) if m != n]
        assert np.array_equal(x[others], result.x[others])  # followers lead nobody: alone
        assert evaluations == SMALL.particles * (SMALL.iterations + 1) + 1


@pytest.mark.parametrize(
    ("name", "mode"), [("triangle", "paper"), ("triangle", "field"), ("demo-terrain", "field")]
)
def test_the_leader_skips_only_games_that_could_not_change_its_swarm(
    monkeypatch: pytest.MonkeyPatch, name: str, mode: SafetyMode
) -> None:
    """Without warm starts, a leader particle whose own terms (``Problem.solo``) already reach
    its personal best has no game played below it: the outcome is the same, to the bit, as
    with every game played, for fewer evaluations."""
    prob = problem_in(name, mode)
    outer = SwarmSettings(particles=12, iterations=40)  # long enough for small improvements
    pruned = solve_game(prob, outer, SMALL, seed=6)
    real_score = score_swarm

    def every_game(
        P: Any, u: int, pos: Any, pts: Any, gnd: Any, bound: Any, cost: Any, work: Any
    ) -> None:
        real_score(P, u, pos, pts, gnd, bound, cost, work)
        if P is prob.solo:  # no particle ruled out: every game is played
            cost[:] = -np.inf

    monkeypatch.setattr(game, "score_swarm", every_game)
    full = solve_game(prob, outer, SMALL, seed=6)
    assert np.array_equal(pruned.x, full.x)
    assert pruned.leader_history == full.leader_history
    for f in full.follower_history:
        assert np.array_equal(pruned.follower_history[f], full.follower_history[f])
    assert pruned.evaluations < full.evaluations


def test_with_warm_starts_a_skipped_particle_starts_its_next_game_from_its_last_played_one(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    """With warm starts the leader skips games too (where its own terms reach its personal
    best): a played game's equilibria start the particle's next game, and a particle whose game
    was skipped keeps the start it had (the equilibria of its last played game)."""
    prob = problem_in("triangle", "field")
    outer = SwarmSettings(particles=12, iterations=40)
    real_game = game._followers_game
    calls: list[tuple[Any, Any, Any]] = []  # (warm start, play mask, equilibria) per batch

    def recorded(*args: Any) -> Any:
        batch = real_game(*args)
        warm, play = args[5], args[8]
        calls.append((None if warm is None else warm.copy(), play, batch.x))
        return batch

    monkeypatch.setattr(game, "_followers_game", recorded)
    solve_game(prob, outer, SMALL, seed=6, warm_start=True)
    assert len(calls) == outer.iterations + 1
    assert calls[0][1] is None  # the first iteration plays every game
    assert np.array_equal(calls[1][0], calls[0][2])
    for (prev_warm, played, prev_x), (warm, _, _) in pairwise(calls[1:]):
        assert np.array_equal(warm[played], prev_x[played])
        assert np.array_equal(warm[~played], prev_warm[~played])
    assert sum(int((~play).sum()) for _, play, _ in calls[1:]) > 0
