"""The paper's field test (section V) flown by simulated vehicles: the park-triangle plan of
docs/examples flown by three scripted ArduCopters (tests/support/vehicles/copter_flight.py) on a
simulated clock, through gpso.vehicle.flying exactly as a real flight is flown (or by three
scripted PX4s, tests/support/vehicles/px4_flight.py). The tests use
``simulated_formation``; ``python -m tests.support.field_test`` writes the report's picture and
numbers for docs/reproduction.md, labelled as simulated."""

from __future__ import annotations

import sys
from datetime import datetime
from pathlib import Path
from typing import TypeVar

import numpy as np

from gpso.core.types import Autopilot
from gpso.scenario import Plan
from gpso.terrain.frame import local_frame
from gpso.vehicle.flying import FormationFlight
from gpso.vehicle.layout import Mission, MissionSettings
from gpso.vehicle.link import Link, MemoryLink, Vehicle
from gpso.vehicle.mission_protocol import Timeouts
from gpso.vehicle.release import release
from tests.support.plans import load_plan
from tests.support.scenarios import REPO
from tests.support.vehicles.autopilot import State
from tests.support.vehicles.copter_flight import FlyingArduCopter, SimClock, SimWorld
from tests.support.vehicles.kinematics import Flying

__all__ = ["FAST", "PARK_TRIANGLE", "missions_for", "simulated_formation"]

F = TypeVar("F", bound=Flying)

#: The paper's field test as planned (docs/examples/park-triangle).
PARK_TRIANGLE = REPO / "docs/examples/park-triangle/plan.json"
#: Quick to re-ask over the in-memory links.
FAST = Timeouts(heartbeat_s=3.0, reply_s=0.4, retries=3)
#: How far each vehicle's clock (its GPS time) is off UTC, ms: a few tens apart.
CLOCK_ERRORS_MS = (0, 30, -40, 15, -25, 5)


def simulated_formation(
    plan: Plan, folder: Path | None, kind: type[F], **state: object
) -> tuple[dict[str, F], FormationFlight]:
    """One flying vehicle of ``kind`` (ArduCopter or PX4) per UAV, on the ground at its planned
    start, on one simulated clock with the ground station's flight (its logs in ``folder``)."""
    world = SimWorld()
    frame = local_frame(plan.scenario)
    copters: dict[str, F] = {}
    links: dict[str, Link] = {}
    for n, u in enumerate(plan.uavs, 1):
        lat, lon = frame.geodetic(np.array([u.waypoints[0][0]]), np.array([u.waypoints[0][1]]))
        vehicle = Vehicle(u.id, "memory", n)
        home = (float(lat[0]), float(lon[0]), float(u.ground[0]))
        copter = kind(
            vehicle,
            State(home=home, **state),  # type: ignore[arg-type]
            clock_error_ms=CLOCK_ERRORS_MS[(n - 1) % len(CLOCK_ERRORS_MS)],
        )
        copters[u.id] = world.add(copter)
        links[u.id] = MemoryLink(vehicle, copter)
    return copters, FormationFlight(plan, links, SimClock(world), folder=folder)


def missions_for(plan: Plan, autopilot: Autopilot = "ardupilot"):  # type: ignore[no-untyped-def]
    """The release path's missions with the start instant, laid out for ``autopilot`` (what
    ``FormationFlight.start`` asks for)."""

    def prepare(at: datetime) -> list[Mission]:
        ms = MissionSettings(start_at=at, end="land", autopilot=autopilot)
        return release(plan, ms).missions

    return prepare


def _write(folder: Path) -> None:
    from gpso.viz.flight_plots import plot_flight

    plan = load_plan(PARK_TRIANGLE)
    _, flight = simulated_formation(plan, None, FlyingArduCopter)
    at = flight.start(missions_for(plan), FAST)
    flight.run_for(at - flight.clock.now() + flight.motion.duration_s + 30.0)
    report = flight.report()
    png = plot_flight(plan, report, folder / "field-test-simulated.png", simulated=True)
    rms = ", ".join(f"{r.uav} {r.rms_error_m:.2f} m" for r in report.uavs if r.rms_error_m)
    spread = max(s for s in report.arrival_spread_s if s is not None)
    print(
        f"wrote {png}: start skew {report.start_skew_s:.3f} s; RMS error {rms}; largest "
        f"arrival spread {spread:.2f} s; smallest separation {report.min_separation_m:.2f} m "
        f"(margin {report.min_separation_margin_m:.2f} m)",
        file=sys.stderr,
    )


if __name__ == "__main__":
    _write(REPO / "docs" / "figures")
