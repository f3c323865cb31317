"""Shared fixtures: scenarios with test-sized budgets, the real DEM when present."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

from gpso.catalog import load_scenario
from gpso.scenario import PsoSettings, Scenario, SwarmSettings

REPO = Path(__file__).resolve().parents[1]


def small_budget(scenario: Scenario, particles: int = 20, iterations: int = 20) -> Scenario:
    """The scenario with a test-sized PSO budget in both loops (about a second of work)."""
    s = SwarmSettings(particles=particles, iterations=iterations)
    return scenario.model_copy(update={"pso": PsoSettings(outer=s, inner=s)})


@pytest.fixture
def triangle() -> Scenario:
    return small_budget(load_scenario("triangle")[0])


def christmas_dem() -> Path | None:
    """The real Christmas Island DEM, if this machine has it."""
    for folder in (os.environ.get("GPSO_DEM_DIR"), REPO.parent / "shared" / "dem"):
        if folder and (Path(folder) / "ChrismasTerrain.tif").is_file():
            return Path(folder) / "ChrismasTerrain.tif"
    return None


needs_dem = pytest.mark.skipif(
    christmas_dem() is None,
    reason="the Christmas Island DEM is absent "
    "(neither ../shared/dem/ChrismasTerrain.tif nor $GPSO_DEM_DIR)",
)
