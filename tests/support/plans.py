"""Committed plans for the tests that need a finished plan but not the planner (missions, uploads,
the API's mission routes): a plan of the bundled triangle, field-safe, the same scenario planned
in the paper's model (not certified for flight), and six UAVs for a mixed fleet. Loading one
takes milliseconds; planning it took a second or two in each test that needed one.

They are plans as ``gpso plan`` writes them; ``python -m tests.support.plans`` makes them again
(after a change to the Plan model). tests/safety/test_field_plans.py checks that today's certificate
still calls the first field-safe and refuses the second.
"""

from __future__ import annotations

import sys
from functools import cache
from pathlib import Path

from gpso.scenario import Plan, SafetyMode, Scenario

__all__ = ["HOP", "PAPER_TRIANGLE", "SIX", "TRIANGLE", "load_plan"]

HERE = Path(__file__).resolve().parent / "plans"
#: The triangle at a test-sized budget (10 × 8 in both loops), seed 1, field mode.
TRIANGLE = HERE / "triangle.json"
#: The same, planned in the paper's model.
PAPER_TRIANGLE = HERE / "triangle-paper.json"
#: Six UAVs (tests/support/scenarios.py ``six_uavs``), seed 1, field mode: a mixed fleet's plan.
SIX = HERE / "six.json"
#: Three UAVs hopping 24 m north in a line at 3 m/s (``short_hop``): a flight of seconds, for
#: the tests that fly vehicles in real time.
HOP = HERE / "hop.json"


@cache
def _read(path: Path) -> str:
    return path.read_text()


def load_plan(path: Path = TRIANGLE) -> Plan:
    """A fresh copy of a committed plan (callers may change it)."""
    return Plan.model_validate_json(_read(path))


def _make() -> None:
    from gpso.planner import plan
    from gpso.terrain.validation import require_valid
    from tests.support.scenarios import short_hop, six_uavs, small_triangle

    triangle = require_valid(small_triangle())
    made: tuple[tuple[Path, Scenario, SafetyMode], ...] = (
        (TRIANGLE, triangle, "field"),
        (PAPER_TRIANGLE, triangle, "paper"),
        (SIX, require_valid(six_uavs()), "field"),
        (HOP, require_valid(short_hop()), "field"),
    )
    for path, scenario, mode in made:
        result = plan(scenario.in_safety_mode(mode), "gpso", 1)
        path.write_text(result.model_dump_json(indent=1) + "\n")
        print(f"wrote {path} (feasible {result.feasible})", file=sys.stderr)


if __name__ == "__main__":
    _make()
