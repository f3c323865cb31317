"""Fixtures every test may use, and the test tiers by location. Helpers live in tests/support."""

from __future__ import annotations

import os
from pathlib import Path

import pytest
from hypothesis import settings

from gpso.scenario import Scenario
from gpso.terrain.validation import load_scenario
from tests.support.scenarios import REPO, small_budget

#: Hypothesis profiles: ``dev`` (the default, and ``make check``) for a quick answer while
#: working, ``ci`` (``make test``, so CI) five times as thorough. A test that sets its own
#: ``max_examples`` does so only because each example is costly (a plan), and says so.
settings.register_profile("dev", max_examples=40, deadline=None)
settings.register_profile("ci", max_examples=200, deadline=None, print_blob=True)
settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "dev"))

#: The slow tiers (``make check`` leaves them out; ``make test`` runs everything):
#: ``integration`` starts servers, worker processes, the console script, MAVSDK vehicles or GNU
#: Octave; ``browser`` drives Chromium; ``postgres`` starts a PostgreSQL cluster. By where the
#: tests live (a whole file), by the fixtures a test uses, or marked where the test stands; a
#: planning test of more than ~5 s is marked ``slow`` where it stands.
TIERS = {
    "tests/cli/": ("integration",),
    "tests/api/test_postgres.py": ("integration", "postgres"),
    "tests/api/test_server.py": ("integration",),
    "tests/api/test_fuzz.py": ("integration",),
    "tests/api/test_viz_relay.py": ("integration",),
    "tests/api/test_dask.py": ("integration",),
    "tests/frontend": ("integration", "browser"),
    "tests/vehicle/test_upload.py": ("integration",),
    "tests/vehicle/test_probe.py": ("integration",),
    "tests/planner/test_authors_cost.py": ("integration",),
}
#: Fixtures that start worker processes (tests/api/conftest.py).
INTEGRATION_FIXTURES = frozenset({"planner_client"})


def pytest_collection_modifyitems(items: list[pytest.Item]) -> None:
    for item in items:
        where = Path(str(item.path)).relative_to(REPO).as_posix()
        for prefix, marks in TIERS.items():
            if where.startswith(prefix):
                for mark in marks:
                    item.add_marker(mark)
                break
        if INTEGRATION_FIXTURES & set(getattr(item, "fixturenames", ())):
            item.add_marker("integration")


def pytest_configure(config: pytest.Config) -> None:
    """The planner's kernels compiled once, before any test and before pytest-xdist starts its
    workers (this runs in the controller, or in the only process): numba caches them beside
    the sources, so the workers, job processes, dask workers and console scripts that tests
    start load them instead of each compiling its own at once (on a fresh clone both xdist
    workers compiled side by side for 90 s, and a busy machine once took longer than a job's
    timeout in the first dask test)."""
    if hasattr(config, "workerinput"):  # an xdist worker: the controller has compiled them
        return
    from gpso.planner import plan

    plan(small_budget(load_scenario("triangle")[0], particles=4, iterations=2))


@pytest.fixture
def triangle() -> Scenario:
    return small_budget(load_scenario("triangle")[0])
