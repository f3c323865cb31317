"""Scenarios for the tests: the checkout, test-sized budgets, the bundled triangle as data, and the
real Christmas Island DEM when this machine has it."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import pytest

from gpso.core.settings import Folders
from gpso.scenario import PsoSettings, Scenario, SwarmSettings

__all__ = ["REPO", "christmas_dem", "needs_dem", "small_budget", "small_triangle"]

REPO = Path(__file__).resolve().parents[2]


def small_budget(scenario: Scenario, particles: int = 20, iterations: int = 20) -> Scenario:
    """The scenario with a test-sized PSO budget in both loops (about a second of work)."""
    s = SwarmSettings(particles=particles, iterations=iterations)
    return scenario.model_copy(update={"pso": PsoSettings(outer=s, inner=s)})


def small_triangle(particles: int = 10, iterations: int = 8, **extra: Any) -> dict[str, Any]:
    """The bundled triangle as a network client sends it, with a test-sized budget."""
    data: dict[str, Any] = json.loads((REPO / "scenarios/triangle.json").read_text())
    s = {"particles": particles, "iterations": iterations}
    data["pso"] = {"outer": s, "inner": s}
    data.update(extra)
    return data


def christmas_dem() -> Path | None:
    """The real Christmas Island DEM, if this machine has it (in ``Folders.dem_dir``)."""
    path = Folders().dem_dir / "ChrismasTerrain.tif"
    return path if path.is_file() else None


needs_dem = pytest.mark.skipif(
    christmas_dem() is None,
    reason="the Christmas Island DEM is absent "
    "(neither ../shared/dem/ChrismasTerrain.tif nor $GPSO_DEM_DIR)",
)
