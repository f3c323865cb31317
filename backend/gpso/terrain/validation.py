"""A scenario the planner can plan: the Scenario model's checks plus those that need its DEM file
(exists, is usable, covers the window), every problem reported as (field path, reason).

``load_scenario("triangle")`` reads the file ``gpso.scenario.catalog.scenario_file`` names and
validates it, so a scenario that loads is one the planner can plan.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

from pydantic import ValidationError

from gpso.scenario import Scenario
from gpso.scenario.catalog import scenario_file
from gpso.scenario.problems import Problem, ScenarioError, client_dem_problem, format_loc
from gpso.scenario.wording import in_words
from gpso.terrain.dem import DemFolders, dem_problems

__all__ = ["load_scenario", "require_valid", "validate_scenario"]


def validate_scenario(
    data: Any, base_dir: DemFolders = None, *, trusted: bool = True
) -> tuple[Scenario | None, list[Problem]]:
    """Validate scenario data; returns the model (None if invalid) and the problems.

    ``trusted=False`` (data from a network client): a DEM must be named by a plain file name
    (at most one folder deep, no ``..``, not absolute) that is then looked up only in the DEM
    folders, so no path from a client is ever used on disk as given.
    """
    try:
        scenario = Scenario.model_validate(data)
    except ValidationError as e:
        problems = [Problem(format_loc(err["loc"]), in_words(err, data)) for err in e.errors()]
        return None, problems
    if not trusted and (refused := client_dem_problem(scenario.terrain)):
        return None, [refused]
    problems = [Problem(format_loc(loc), msg) for loc, msg in dem_problems(scenario, base_dir)]
    return (scenario if not problems else None), problems


def require_valid(data: Any, base_dir: DemFolders = None, *, trusted: bool = True) -> Scenario:
    """``validate_scenario``'s model, or a ScenarioError naming every problem."""
    scenario, problems = validate_scenario(data, base_dir, trusted=trusted)
    if scenario is None:
        raise ScenarioError(problems)
    return scenario


def load_scenario(name_or_path: str) -> tuple[Scenario, Path]:
    """The validated scenario and the folder its file is in (where relative DEM names resolve)."""
    path = scenario_file(name_or_path)
    try:
        data = json.loads(path.read_text())
    except json.JSONDecodeError as e:
        raise ScenarioError([Problem("", f"{path.name} is not valid JSON: {e}")]) from None
    return require_valid(data, path.parent), path.parent
