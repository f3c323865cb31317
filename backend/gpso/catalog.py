"""Scenarios by name or path, with every validation problem reported as (field path, reason).

``load_scenario("triangle")`` reads ``scenarios/triangle.json``; a path to a JSON file works too.
Validation is the Scenario model's plus the checks that need the DEM file (exists, is usable,
covers the window), so a scenario that loads is one the planner can plan.
"""

from __future__ import annotations

import json
import re
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from pydantic import ValidationError

from gpso.scenario import FlatTerrain, GeoTiffTerrain, Scenario
from gpso.settings import Folders
from gpso.terrain import DemFolders, dem_problems

__all__ = [
    "Problem",
    "ScenarioError",
    "bundled_scenarios",
    "client_dem_problem",
    "format_loc",
    "load_scenario",
    "require_valid",
    "scenario_dir",
    "validate_scenario",
]


@dataclass(frozen=True)
class Problem:
    """One validation problem: the field's path (``uavs[2].start``) and the reason."""

    loc: str
    message: str

    def __str__(self) -> str:
        return f"{self.loc or '(scenario)'}: {self.message}"


class ScenarioError(ValueError):
    """A scenario that cannot be planned; ``problems`` lists every reason."""

    def __init__(self, problems: list[Problem]) -> None:
        super().__init__("; ".join(str(p) for p in problems))
        self.problems = problems


def format_loc(loc: tuple[Any, ...]) -> str:
    """("uavs", 2, "start") -> "uavs[2].start"."""
    out = ""
    for part in loc:
        if isinstance(part, int):
            out += f"[{part}]"
        else:
            out += f".{part}" if out else str(part)
    return out


def scenario_dir() -> Path:
    """Where the scenarios planned by name live (``Folders.scenario_dir``: the bundled ones,
    package data, unless $GPSO_SCENARIO_DIR says otherwise)."""
    return Folders().scenario_dir


def bundled_scenarios() -> list[str]:
    """Names of the scenarios in ``scenario_dir()``."""
    return sorted(p.stem for p in scenario_dir().glob("*.json"))


#: A DEM as a network client may name it: a plain file name (no folder, no "..", not absolute).
_DEM_NAME = re.compile(r"^[A-Za-z0-9_-][A-Za-z0-9_.-]{0,127}$")


def client_dem_problem(terrain: FlatTerrain | GeoTiffTerrain) -> Problem | None:
    """Why a network client's terrain may not be used, before any file is touched (None: it may).
    The answer is the same whether or not a file of that name exists anywhere: a client can
    learn nothing about the server's files from it."""
    if not isinstance(terrain, GeoTiffTerrain):
        return None
    if _DEM_NAME.match(terrain.path) and ".." not in terrain.path:
        return None
    return Problem("terrain.path", "must be the file name of a DEM in the DEM store or the "
                   "bundled DEMs (letters, digits, '._-'; no folder)")  # fmt: skip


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
        problems = [Problem(format_loc(err["loc"]), err["msg"]) for err in e.errors()]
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


def _resolve(name_or_path: str) -> Path:
    p = Path(name_or_path)
    if p.suffix == ".json" or p.is_file():
        if not p.is_file():
            raise ScenarioError([Problem("", f"no scenario file {name_or_path!r}")])
        return p
    candidate = scenario_dir() / f"{name_or_path}.json"
    if not candidate.is_file():
        known = ", ".join(bundled_scenarios())
        raise ScenarioError([Problem("", f"unknown scenario {name_or_path!r} (bundled: {known})")])
    return candidate


def load_scenario(name_or_path: str) -> tuple[Scenario, Path]:
    """The validated scenario and the folder its file is in (where relative DEM names resolve)."""
    path = _resolve(name_or_path)
    try:
        data = json.loads(path.read_text())
    except json.JSONDecodeError as e:
        raise ScenarioError([Problem("", f"{path.name} is not valid JSON: {e}")]) from None
    return require_valid(data, path.parent), path.parent
