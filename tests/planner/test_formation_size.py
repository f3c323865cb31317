"""Large and deep formations: the shared inner budget, the work estimate at any depth, the V
formations of the size benchmark, and a three-layer plan's per-layer gaps."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from gpso.planner import plan
from gpso.planner.budget import evaluations_estimate
from gpso.planner.presets import PRESETS, apply_preset
from gpso.scenario import Scenario, SwarmSettings
from gpso.scenario.formations import grid_formation, v_formation
from tests.support.problems import two_layer

SCENARIOS = Path(__file__).resolve().parents[2] / "scenarios"


def _bundled(name: str) -> Scenario:
    return Scenario.model_validate(json.loads((SCENARIOS / f"{name}.json").read_text()))


@pytest.mark.parametrize(
    ("players", "iterations"),
    [(1, 60), (2, 60), (3, 60), (4, 34), (6, 15), (7, 12), (8, 9), (15, 4), (31, 4), (200, 4)],
)
def test_the_quick_inner_budget_is_shared_among_the_players(players: int, iterations: int) -> None:
    """540 = F² × iterations: ⌈540 / F²⌉ iterations, at least 4, at most the 60 of the swarm
    (so the triangle's and the diamonds' games are what they were before the work was shared)."""
    inner = PRESETS["quick"].inner
    assert inner.for_players(players).iterations == iterations
    assert inner.for_players(players).particles == inner.particles


def test_without_a_shared_budget_every_game_runs_its_iterations() -> None:
    paper = PRESETS["paper"].inner
    assert paper.shared_work is None
    assert paper.for_players(31) == paper


def test_the_work_estimate_counts_one_game_below_the_leader_at_any_depth() -> None:
    """tree-7 on quick: 150 × 68 leader strategies, each one game of the six UAVs under the
    leader at 40 particles × (⌈540 / 6²⌉ + 1) iterations, the leader's own terms scored for
    its 150 particles at each of the 67 iterations after the first (the games it may skip),
    then at most 20 refinement rounds (10 after a late route switch) and the gap search, each
    a strong response of 8 starts of 150 × 101, per UAV under the leader."""
    tree = apply_preset(_bundled("tree-7"), "quick")
    assert [tree.layer(u.id) for u in tree.uavs] == [0, 1, 1, 2, 2, 2, 2]
    games = 150 * 68 * (1 + 6 * 40 * 16) + 150 * 67
    assert evaluations_estimate(tree, "gpso") == games + 15150 * 6 * 8 * 21


def test_the_v_of_sixteen_is_the_bundled_v_16() -> None:
    """The benchmark's V builder and the client's V preset (which made v-16) agree exactly."""
    v16 = _bundled("v-16")
    assert v_formation(v16, 16, 8.0) == v16
    v5 = v_formation(v16, 5, 8.0)
    assert [u.id for u in v5.uavs] == ["leader", "f1", "f2", "f3", "f4"]
    # leader to all, then the neighbours at the spacing: f1-f2, f1-f3, f2-f4
    assert [tuple(e) for e in v5.formation.edges][4:] == [("f1", "f2"), ("f1", "f3"), ("f2", "f4")]


def test_the_grids_are_the_clients_grid_preset() -> None:
    """The benchmark's grid builder and the client's grid preset (which made grid-32) agree
    exactly; grid-16-christmas is diamond-s1's flight over Christmas Island flown by a grid of
    16 at 15 m."""
    grid32 = _bundled("grid-32")
    assert grid_formation(grid32, 32, 8.0) == grid32
    # 5 in rows of 3: the leader mid front, f1 left of it, f2 right, f3 behind it, f4 behind f1
    five = grid_formation(grid32, 5, 8.0)
    assert [tuple(e) for e in five.formation.edges][4:] == [("f1", "f4"), ("f3", "f4")]
    christmas = _bundled("grid-16-christmas")
    diamond = _bundled("diamond-s1")
    made = grid_formation(diamond, 16, 15.0).model_copy(
        update={"name": christmas.name, "description": christmas.description}
    )
    assert made == christmas
    assert christmas.terrain == diamond.terrain and len(christmas.uavs) == 16


def test_a_three_layer_plan_reports_a_gap_per_layer() -> None:
    tiny = SwarmSettings(particles=6, iterations=3)
    sc = two_layer().model_copy(
        update={"pso": PRESETS["quick"].model_copy(update={"outer": tiny, "inner": tiny})}
    )
    p = plan(sc, seed=1)
    assert set(p.equilibrium.layer_gaps) == {1, 2}
    by_layer = {1: ("f1", "f2"), 2: ("g1", "g2")}
    for layer, ids in by_layer.items():
        assert p.equilibrium.layer_gaps[layer] == max(p.equilibrium.relative_gaps[u] for u in ids)
    assert set(p.history.followers) == {"f1", "f2", "g1", "g2"}
