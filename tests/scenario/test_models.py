"""Scenario validation: every problem names its field and the reason."""

from __future__ import annotations

import json
from typing import Any

import pytest
from pydantic import ValidationError

from gpso.scenario import Scenario
from gpso.scenario.problems import format_loc
from gpso.terrain.validation import validate_scenario
from tests.support.scenarios import REPO


def _triangle() -> dict[str, Any]:
    data: dict[str, Any] = json.loads((REPO / "scenarios" / "triangle.json").read_text())
    return data


def _errors(data: dict[str, Any]) -> dict[str, str]:
    with pytest.raises(ValidationError) as info:
        Scenario.model_validate(data)
    return {format_loc(e["loc"]): e["msg"] for e in info.value.errors()}


def test_paper_defaults() -> None:
    sc = Scenario.model_validate(_triangle())
    assert sc.role_weights.leader.as_tuple() == (0.01, 10, 100, 1, 1)
    assert sc.role_weights.follower.as_tuple() == (10, 0.01, 100, 1, 1)
    assert (sc.pso.outer.particles, sc.pso.outer.iterations) == (150, 100)
    assert (sc.pso.inner.c1, sc.pso.inner.c2, sc.pso.inner.inertia_damping) == (1.5, 1.5, 0.98)
    assert sc.waypoints == 10
    assert sc.reference_of(sc.uavs[0]) == (85, 88.66, 20)  # default reference: the target
    assert (sc.geo_origin.lat_deg, sc.geo_origin.lon_deg) == (-33.87645951, 151.1918842)


def test_unknown_leader() -> None:
    d = _triangle()
    d["uavs"][1]["leader"] = "ghost"
    assert _errors(d)["uavs[1].leader"] == "there is no UAV 'ghost' to follow"


def test_cycle_in_hierarchy() -> None:
    d = _triangle()
    d["uavs"][1]["leader"] = "f2"
    d["uavs"][2]["leader"] = "f1"
    errs = _errors(d)
    assert "a cycle in the hierarchy: f1 → f2 → f1" in errs["uavs[1].leader"]


def test_duplicate_ids() -> None:
    d = _triangle()
    d["uavs"][2]["id"] = "f1"
    assert "has the same id" in _errors(d)["uavs[2].id"]


def test_weights_length_must_match_edges() -> None:
    d = _triangle()
    d["uavs"][0]["edge_weights"] = [1, 1]
    assert _errors(d)["uavs[0].edge_weights"] == "2 weights for 3 formation edges"


def test_disconnected_formation_graph() -> None:
    d = _triangle()
    d["formation"]["edges"] = [["leader", "f1"]]
    for u in d["uavs"]:
        u["edge_weights"] = [1]
    msg = _errors(d)["formation.edges"]
    assert msg == "the formation graph is disconnected: f1, leader | f2"


def test_start_outside_window_and_inside_obstacle() -> None:
    d = _triangle()
    d["uavs"][2]["start"] = [120, 10, 20]
    d["uavs"][1]["target"] = [60, 21, 20]  # 1 m from c1's centre, radius 4
    errs = _errors(d)
    assert errs["uavs[2].start"] == "(120.0, 10.0) is outside the map window"
    assert errs["uavs[1].target"].startswith("inside obstacle 'c1' (1.00 m from its centre")


def test_empty_altitude_band_and_negative_sizes() -> None:
    d = _triangle()
    d["altitude"] = {"h_min_m": 30, "h_max_m": 30}
    d["obstacles"][0]["radius_m"] = -1
    errs = _errors(d)
    assert errs["altitude"] == "Value error, the floor (30 m) must be below the ceiling (30 m)"
    assert "greater than 0" in errs["obstacles[0].radius_m"]


def test_absurd_budget_is_refused() -> None:
    d = _triangle()
    d["pso"] = {"outer": {"particles": 1_000_000}}
    assert "less than or equal to 2000" in _errors(d)["pso.outer.particles"]


def test_roles_follow_the_hierarchy() -> None:
    d = _triangle()
    d["uavs"][1]["role"] = "leader"
    assert _errors(d)["uavs[1].role"] == "must be 'follower' (it follows leader)"


def test_window_not_covered_by_dem() -> None:
    d = json.loads((REPO / "scenarios" / "demo-terrain.json").read_text())
    d["window"]["x_max_m"] = 5000
    scenario, problems = validate_scenario(d, REPO / "scenarios")
    assert scenario is None
    assert problems[0].loc == "window"
    assert "the DEM covers" in problems[0].message


def test_missing_dem_names_the_file_never_a_server_folder() -> None:
    d = json.loads((REPO / "scenarios" / "demo-terrain.json").read_text())
    d["terrain"]["path"] = "nowhere.tif"
    _, problems = validate_scenario(d, REPO / "scenarios")
    assert problems[0].loc == "terrain.path"
    assert problems[0].message == "no DEM named 'nowhere.tif' in the DEM folders"
    # a file GDAL cannot read is named by its name, not by where the server keeps it
    d["terrain"]["path"] = "triangle.json"
    _, problems = validate_scenario(d, REPO / "scenarios")
    assert "triangle.json" in problems[0].message and str(REPO) not in problems[0].message


def test_json_schema_has_every_field() -> None:
    schema = Scenario.model_json_schema()
    for key in (
        "window",
        "altitude",
        "terrain",
        "obstacles",
        "uavs",
        "formation",
        "pso",
        "safety_clearance_m",
        "nu_ref_mps",
        "seed",
        "trials",
        "waypoints",
    ):
        assert key in schema["properties"]


def test_the_authors_cost_needs_one_uav_and_the_papers_safety_model() -> None:
    d = _triangle()
    d["cost_model"] = "authors"
    with pytest.raises(ValidationError) as info:
        Scenario.model_validate(d)
    messages = [e["msg"] for e in info.value.errors() if format_loc(e["loc"]) == "cost_model"]
    assert messages[0].startswith("the authors' cost plans one UAV (algorithm 'spso')")
    d["uavs"] = d["uavs"][:1]
    d["uavs"][0]["edge_weights"] = []
    d["formation"] = {"edges": []}
    assert "set the safety model to 'paper'" in _errors(d)["cost_model"]
    d["safety"] = {"mode": "paper"}
    assert Scenario.model_validate(d).cost_model == "authors"
