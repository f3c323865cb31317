"""Shared fixtures: scenarios with test-sized budgets, the real DEM when present."""

from __future__ import annotations

from pathlib import Path

import pytest

from gpso.catalog import load_scenario
from gpso.scenario import PsoSettings, Scenario, SwarmSettings
from gpso.settings import Folders

REPO = Path(__file__).resolve().parents[1]

#: The slow tiers by where the tests live (``make check`` leaves them out; ``make test`` runs
#: everything): ``integration`` starts servers, worker processes, the console script, MAVSDK
#: vehicles or GNU Octave; ``browser`` drives Chromium; ``postgres`` starts a PostgreSQL
#: cluster. A planning test of more than ~5 s is marked ``slow`` where it stands.
TIERS = {
    "tests/test_cli.py": ("integration",),
    "tests/api/test_postgres.py": ("integration", "postgres"),
    "tests/api": ("integration",),
    "tests/frontend": ("integration", "browser"),
    "tests/mavlink/test_upload.py": ("integration",),
    "tests/mavlink/test_probe.py": ("integration",),
    "tests/reference": ("integration",),
}


def pytest_collection_modifyitems(items: list[pytest.Item]) -> None:
    for item in items:
        where = Path(str(item.path)).relative_to(REPO).as_posix()
        for prefix, marks in TIERS.items():
            if where.startswith(prefix):
                for mark in marks:
                    item.add_marker(mark)
                break


def small_budget(scenario: Scenario, particles: int = 20, iterations: int = 20) -> Scenario:
    """The scenario with a test-sized PSO budget in both loops (about a second of work)."""
    s = SwarmSettings(particles=particles, iterations=iterations)
    return scenario.model_copy(update={"pso": PsoSettings(outer=s, inner=s)})


@pytest.fixture(scope="session", autouse=True)
def compiled_kernels() -> None:
    """The planner's kernels compiled once, here, before any test: numba caches them beside
    the sources, so the job processes, dask workers and console scripts that tests start load
    them instead of each compiling its own at once (on a fresh clone of a busy machine that
    took longer than a job's timeout in the first dask test)."""
    from gpso.planner import plan

    plan(small_budget(load_scenario("triangle")[0], particles=4, iterations=2))


@pytest.fixture
def triangle() -> Scenario:
    return small_budget(load_scenario("triangle")[0])


def christmas_dem() -> Path | None:
    """The real Christmas Island DEM, if this machine has it (in ``Folders.dem_dir``)."""
    path = Folders().dem_dir / "ChrismasTerrain.tif"
    return path if path.is_file() else None


needs_dem = pytest.mark.skipif(
    christmas_dem() is None,
    reason="the Christmas Island DEM is absent "
    "(neither ../shared/dem/ChrismasTerrain.tif nor $GPSO_DEM_DIR)",
)
