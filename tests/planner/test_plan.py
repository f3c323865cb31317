"""plan(): the plan.json contract, the baselines, trials and (loose) plan quality."""

from __future__ import annotations

import math
from itertools import pairwise
from pathlib import Path
from typing import Any

import numpy as np
import pytest

import gpso.planner.baselines as baselines
from gpso.planner import OuterProgress, apply_preset, plan
from gpso.planner.baselines import formation_offsets
from gpso.planner.game import Cancelled, StopSignal
from gpso.planner.kernels.nash import Game, nash_batch
from gpso.scenario import Plan, Scenario
from gpso.terrain.validation import load_scenario
from tests.support.scenarios import needs_dem, small_budget


def test_gpso_plan_contract(triangle: Scenario) -> None:
    p = plan(triangle, "gpso", seed=0)
    K = triangle.waypoints
    assert p.algorithm == "gpso" and p.seed == 0
    assert [u.id for u in p.uavs] == ["leader", "f1", "f2"]
    for u, spec in zip(p.uavs, triangle.uavs, strict=True):
        assert len(u.waypoints) == K + 2 and len(u.segment_speeds) == K + 1
        assert u.waypoints[0] == spec.start and u.waypoints[-1] == spec.target
        assert max(u.segment_speeds) <= triangle.nu_ref_mps + 1e-12
        assert len(u.ffi) == K + 2
    # Algorithm 4: on every segment the UAV with the longest leg flies at ν_ref.
    speeds = np.array([u.segment_speeds for u in p.uavs])
    np.testing.assert_allclose(speeds.max(axis=0), triangle.nu_ref_mps)
    assert len(p.segment_times) == K + 1
    assert p.metrics.total_length_m == pytest.approx(sum(u.length_m for u in p.uavs))
    assert p.metrics.nash_gap == max(p.equilibrium.follower_gaps.values())
    assert p.metrics.nash_gap >= 0.0
    assert len(p.history.leader) == triangle.pso.outer.iterations + 1
    assert len(p.equilibrium.leader_profit) == len(p.history.leader)
    assert p.feasible == all(math.isfinite(u.cost) for u in p.uavs)


def test_plan_json_round_trip_keeps_infinity(triangle: Scenario) -> None:
    p = plan(triangle, "independent", seed=0)
    p = p.model_copy(update={"history": p.history.model_copy(update={"leader": [math.inf, 1.0]})})
    again = Plan.model_validate_json(p.model_dump_json())
    assert again.history.leader == [math.inf, 1.0]
    assert again == p


def test_same_seed_gives_the_same_plan_bit_for_bit(triangle: Scenario) -> None:
    a = plan(triangle, seed=7).model_dump()
    b = plan(triangle, seed=7).model_dump()
    for d in (a, b):
        d["metrics"].pop("wall_s")
    assert a == b


def test_the_first_iteration_is_seen_midway_without_changing_the_plan(triangle: Scenario) -> None:
    """A progress callback sees the first outer iteration twice: after half of the leader's
    candidates (the best of them, with its paths, fewer evaluations, a cost no better than the
    whole iteration's) and at its end; the plan is the one planned without a callback, bit for
    bit. A stop asked for at the first sight ends the game with what it showed."""
    events: list[OuterProgress] = []

    def record(e: OuterProgress) -> bool:
        events.append(e)
        return True

    watched = plan(triangle, seed=3, progress=record).model_dump()
    alone = plan(triangle, seed=3).model_dump()
    for d in (watched, alone):
        d["metrics"].pop("wall_s")
    assert watched == alone
    midway, first, second = events[:3]
    assert (midway.iteration, first.iteration, second.iteration) == (0, 0, 1)
    assert midway.midway and not first.midway and not second.midway
    assert midway.paths is not None and set(midway.paths) == {"leader", "f1", "f2"}
    assert 0 < midway.evaluations < first.evaluations
    assert midway.leader_cost >= first.leader_cost == alone["history"]["leader"][0]
    # the end of the first iteration sends paths only if they are better than the look's
    assert (first.paths is not None) == (first.leader_cost < midway.leader_cost)
    assert len(events) == triangle.pso.outer.iterations + 2

    def stop_at_first_sight(e: OuterProgress) -> bool:
        events.append(e)
        return False

    events.clear()
    with pytest.raises(Cancelled) as stopped:
        plan(triangle, seed=3, progress=stop_at_first_sight)
    partial = stopped.value.partial  # what the look showed, as after any iteration
    assert len(events) == 1 and partial is not None
    assert partial.leader_history == [events[0].leader_cost]


def test_finished_after_the_midway_look_the_plan_is_the_one_shown(triangle: Scenario) -> None:
    """The operator's "finish now" right after the first look: the plan is done with the paths
    that look showed, certified like any plan, stopped at iteration 0."""
    signal = StopSignal()
    shown: list[OuterProgress] = []

    def finish_at_first_sight(e: OuterProgress) -> bool:
        shown.append(e)
        signal.set("finish now", keep=True)
        return True

    p = plan(triangle, seed=3, progress=finish_at_first_sight, stop=signal)
    assert len(shown) == 1 and shown[0].midway and shown[0].paths is not None
    assert p.metrics.stopped_early_at == 0 and p.certificate is not None
    for u in p.uavs:
        np.testing.assert_allclose(u.waypoints, shown[0].paths[u.id], atol=0.006)


def test_rigid_keeps_the_shape(triangle: Scenario) -> None:
    p = plan(triangle, "rigid", seed=0)
    pts = np.array([u.waypoints for u in p.uavs])
    offsets = formation_offsets(triangle)
    centroid = pts[:, 1:-1].mean(axis=0)
    np.testing.assert_allclose(
        pts[:, 1:-1] - centroid, np.repeat(offsets[:, None], 10, 1), atol=1e-9
    )
    for u in p.uavs:
        np.testing.assert_allclose(u.ffi[1:-1], 0.0, atol=1e-12)


def test_independent_ignores_the_formation(triangle: Scenario) -> None:
    p = plan(triangle, "independent", seed=0)
    assert set(p.history.followers) == {"leader", "f1", "f2"}
    assert p.metrics.nash_gap is None


def test_stag_hunt_is_one_simultaneous_game_of_every_uav(
    triangle: Scenario, monkeypatch: pytest.MonkeyPatch
) -> None:
    """The Stag Hunt baseline: a single Nash game of all three UAVs with no parent (the leader is
    one more player), each on a swarm of the outer settings: 3 × particles × (iterations run + 1)
    evaluations and the three final costs; every UAV's best cost never rises; same seed, same
    plan."""
    calls: list[tuple[list[int], int, int]] = []
    real = nash_batch

    def spy(P: Any, Q: Any, game: Game, settings: Any, out: Any) -> None:
        calls.append((game.players.tolist(), game.parent, len(game.seeds)))  # one per candidate
        real(P, Q, game, settings, out)

    monkeypatch.setattr(baselines, "nash_batch", spy)
    p = plan(triangle, "stag-hunt", seed=0)
    assert calls == [([0, 1, 2], -1, 1)]
    ran = len(p.history.leader) - 1
    assert 1 <= ran <= triangle.pso.outer.iterations
    assert p.metrics.evaluations == 3 * triangle.pso.outer.particles * (ran + 1) + 3
    assert set(p.history.followers) == {"leader", "f1", "f2"}
    for h in p.history.followers.values():
        assert len(h) == ran + 1 and all(b <= a for a, b in pairwise(h))
    assert p.metrics.nash_gap is None
    again = plan(triangle, "stag-hunt", seed=0)
    assert [u.waypoints for u in again.uavs] == [u.waypoints for u in p.uavs]


def test_spso_needs_one_uav(triangle: Scenario) -> None:
    with pytest.raises(ValueError, match="plans one UAV; this scenario has 3"):
        plan(triangle, "spso")


def test_trials_run_every_seed(triangle: Scenario) -> None:
    sc = small_budget(triangle, 8, 5).model_copy(update={"trials": 3})
    p = plan(sc, seed=4)
    assert [t.seed for t in p.trials or []] == [4, 5, 6]
    assert p.seed == 4
    single = plan(small_budget(triangle, 8, 5), seed=4)
    assert p.uavs == single.uavs  # trial 0 in a worker process == the same seed here


@pytest.mark.slow
@pytest.mark.parametrize("seed", [0, 1])
def test_quick_preset_plans_the_triangle_feasibly(seed: int) -> None:
    sc = apply_preset(load_scenario("triangle")[0], "quick")
    p = plan(sc, seed=seed)
    assert p.feasible
    assert p.metrics.min_obstacle_clearance_m is not None
    assert p.metrics.min_obstacle_clearance_m > 0.0
    assert p.metrics.total_length_m < 1.2 * 3 * 70 * math.sqrt(2)


@needs_dem
@pytest.mark.slow
def test_diamond_s2_gpso_squeezes_through_where_the_rigid_body_goes_around() -> None:
    # Field mode (d_s = 5 m hard) on the quick budget, in trials as an operator would run them
    # (the quick budget's outer swarm can settle on the way round); two seeds, one per core.
    sc = apply_preset(load_scenario("diamond-s2")[0], "quick").model_copy(update={"trials": 2})
    g = plan(sc, "gpso", seed=0)
    r = plan(sc.model_copy(update={"trials": 1}), "rigid", seed=0)
    assert r.feasible and r.certificate is not None and r.certificate.field_safe
    best = min(t.total_length_m for t in g.trials or [] if t.feasible)
    assert best < 0.9 * r.metrics.total_length_m
    assert best < 1.06 * 4 * 1060.66  # within 6 % of the four straight lines


@pytest.mark.slow
def test_the_root_uav_listed_last_works_everywhere(triangle: Scenario, tmp_path: Path) -> None:
    """The model lets the root UAV sit anywhere in the list: with the leader listed last the
    plan, its trials, its root and its picture all treat it as the leader."""
    from gpso.terrain import load_height_grid
    from gpso.viz.plots import plot_plan

    reordered = triangle.model_copy(
        update={"uavs": [*triangle.uavs[1:], triangle.uavs[0]], "trials": 3}
    )
    events: list[OuterProgress] = []

    def record(e: OuterProgress) -> bool:
        events.append(e)
        return True

    p = plan(reordered, "gpso", seed=0, progress=record)
    assert [u.id for u in p.uavs] == ["f1", "f2", "leader"]
    assert p.root.id == "leader" and p.root.role == "leader" and p.root.leader is None
    assert {u.leader for u in p.uavs if u.id != "leader"} == {"leader"}
    assert p.trials is not None and len(p.trials) == 3
    # trial progress reports the leader's cost, not the first-listed UAV's
    costs = {t.seed: t.costs["leader"] for t in p.trials}
    assert [e.leader_cost for e in events] and all(e.leader_cost in costs.values() for e in events)
    # followers follow the leader's path with their offsets, as with the leader first
    first = plan(triangle.model_copy(update={"trials": 1}), "gpso", seed=0)
    assert p.feasible == first.feasible
    out = plot_plan(p, load_height_grid(reordered), tmp_path / "plan.png")
    assert out.stat().st_size > 10_000
