"""Every validation problem in the operator's words: the place as the editor names it, what
it must be, and what it is (the issue's examples, and one case per kind of error)."""

from __future__ import annotations

import copy
from collections.abc import Callable
from typing import Any

import pytest

from gpso.scenario.wording import label
from gpso.terrain.validation import validate_scenario
from tests.support.scenarios import small_triangle
from tests.support.wording import not_in_operator_words

Edit = Callable[[dict[str, Any]], None]


def _set(*path: Any) -> Edit:
    *where, key, value = path

    def edit(d: dict[str, Any]) -> None:
        for k in where:
            d = d[k]
        d[key] = value

    return edit


CASES: list[tuple[Edit, str, str]] = [
    (
        _set("obstacles", 1, "radius_m", -5),
        "obstacles[1].radius_m",
        "Obstacle c2: radius must be more than 0 m (it is −5 m)",
    ),
    (
        _set("altitude", {"h_min_m": 60, "h_max_m": 50}),
        "altitude",
        "Altitude band: the floor (60 m) must be below the ceiling (50 m)",
    ),
    (
        _set("window", "x_max_m", float("inf")),
        "window.x_max_m",
        "Map window: x max must be a finite number",
    ),
    (
        _set("uavs", 1, "start", [10, 10, "a"]),
        "uavs[1].start[2]",
        "f1's start: height must be a number (it is 'a')",
    ),
    (_set("waypoints", 2.5), "waypoints", "Waypoints K must be a whole number (it is 2.5)"),
    (
        _set("pso", "outer", "particles", 10**9),
        "pso.outer.particles",
        "Budget: leader (outer loop) particles must be at most 2000 (it is 1e+09)",
    ),
    (
        _set("uavs", 0, "edge_weights", [-1, 0, 0]),
        "uavs[0].edge_weights[0]",
        "leader: weight μ of edge leader–f1 must be at least 0 (it is −1)",
    ),
    (_set("uavs", []), "uavs", "UAVs must have at least 1 (it has 0)"),
    (
        _set("safety_clearance_m", -1),
        "safety_clearance_m",
        "Safety clearance dₛ must be at least 0 m (it is −1 m)",
    ),
    (
        _set("nu_ref_mps", 0),
        "nu_ref_mps",
        "Reference speed ν_ref must be more than 0 m/s (it is 0 m/s)",
    ),
    (_set("name", ""), "name", "Name must not be empty"),
]


@pytest.mark.parametrize(("edit", "loc", "said"), CASES, ids=[c[1] for c in CASES])
def test_a_problem_is_said_as_the_operator_would(edit: Edit, loc: str, said: str) -> None:
    data = copy.deepcopy(small_triangle())
    edit(data)
    _, problems = validate_scenario(data, None, trusted=False)
    assert [(p.loc, p.message) for p in problems if p.loc == loc] == [(loc, said)]
    for p in problems:
        assert not_in_operator_words(p.message) is None, p.message


def test_the_semantic_checks_name_their_place() -> None:
    """The model to follow (a start inside an obstacle) keeps its words, with its place."""
    data = copy.deepcopy(small_triangle())
    data["obstacles"][0].update(x=data["uavs"][2]["start"][0], y=data["uavs"][2]["start"][1])
    _, problems = validate_scenario(data, None, trusted=False)
    (p,) = [p for p in problems if p.loc == "uavs[2].start"]
    assert p.message.startswith("f2's start: inside obstacle 'c1' (0.00 m from its centre")


def test_places_are_named_with_the_scenarios_own_names() -> None:
    data = small_triangle()
    assert label(("uavs", 0, "start"), data) == "leader's start"
    assert label(("uavs", 1, "edge_weights"), data) == "f1: edge weights μ"
    assert label(("uavs", 1), data) == "UAV f1"
    assert label(("obstacles", 1), data) == "Obstacle c2"
    assert label(("formation", "edges", 0), data) == "Formation: edge leader–f1"
    assert label(("terrain", "path"), data) == "Terrain: DEM file"
    assert label(("terrain", "origin", 1), data) == "Terrain: DEM origin N"
    assert label(("scenario", "window", "y_min_m"), {"scenario": data}) == "Map window: y min"
    assert label((), data) == ""
