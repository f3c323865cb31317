"""Scenarios by name: where the ones planned by name live, which there are, and the file of one.

``scenario_file("triangle")`` is ``scenario_dir() / "triangle.json"``; a path to a JSON file
works too. Reading and validating it (the model and its DEM) is
``gpso.terrain.validation.load_scenario``.
"""

from __future__ import annotations

from pathlib import Path

from gpso.core.settings import Folders
from gpso.scenario.problems import Problem, ScenarioError

__all__ = ["bundled_scenarios", "scenario_dir", "scenario_file"]


def scenario_dir() -> Path:
    """Where the scenarios planned by name live (``Folders.scenario_dir``: the bundled ones,
    package data, unless $GPSO_SCENARIO_DIR says otherwise)."""
    return Folders().scenario_dir


def bundled_scenarios() -> list[str]:
    """Names of the scenarios in ``scenario_dir()``."""
    return sorted(p.stem for p in scenario_dir().glob("*.json"))


def scenario_file(name_or_path: str) -> Path:
    """The file of a scenario given by name or path; a ScenarioError if there is none."""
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
