"""The one rule that decides whether a plan's missions may leave the ground station.

A mission file, an upload or a fleet upload goes only if the plan is certified field-safe:
planned in field mode, every check of its certificate passing, and the missions as written
(their DO_CHANGE_SPEED items, which may be clamped to the vehicle's limits) still passing the
flown check. Otherwise the reasons are returned, each naming the constraint and the place, and
the caller refuses unless the operator overrides explicitly (``accept_risk``); an override
keeps the reasons as warnings.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt
from pymavlink.dialects.v20 import common as mavlink

from gpso.safety.certificate import TimedPaths, certify
from gpso.safety.timing import leg_commands
from gpso.scenario import Check, FlightModel, Plan
from gpso.terrain import HeightGrid

__all__ = ["Refusal", "mission_commands", "release_problems"]


@dataclass(frozen=True)
class Refusal:
    """One reason not to fly: what (a constraint, or ``certificate``) and why."""

    what: str
    message: str


def mission_commands(
    items_per_uav: list[list[tuple[int, float, float]]],
) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.float64]]:
    """The horizontal speed and the hold of each leg (each (S, legs)), read from the missions'
    items as (command, param1, param2): a DO_CHANGE_SPEED (param2) holds until the next one,
    and each NAV_WAYPOINT after the first of them ends a leg, holding param1 seconds (the ones
    before, ArduPilot's home or a first waypoint on the start, are where the legs begin)."""
    speeds, holds = [], []
    for items in items_per_uav:
        speed, legs, waits = None, [], []
        for command, param1, param2 in items:
            if command == mavlink.MAV_CMD_DO_CHANGE_SPEED:
                speed = param2
            elif command == mavlink.MAV_CMD_NAV_WAYPOINT and speed is not None:
                legs.append(speed)
                waits.append(param1)
        speeds.append(legs)
        holds.append(waits)
    return np.array(speeds, dtype=np.float64), np.array(holds, dtype=np.float64)


def _refusal(check: Check) -> Refusal:
    return Refusal(check.constraint, check.message)


def release_problems(
    plan: Plan,
    grid: HeightGrid,
    commands: tuple[npt.NDArray[np.float64], npt.NDArray[np.float64]] | None = None,
    models: Sequence[FlightModel] | None = None,
) -> list[Refusal]:
    """Why ``plan`` must not reach a drone; empty when it may.

    ``commands``: the horizontal speed and hold per leg its missions command
    (``mission_commands``); ``models``: how each UAV's vehicle flies (its parameters, read by
    the probe). When either differs from what the certificate assumed, the flight is simulated
    again with them. ``grid``: the plan's terrain, for that simulation.
    """
    cert = plan.certificate
    if cert is None:
        return [
            Refusal(
                "certificate",
                "the plan carries no safety certificate (it was planned "
                "before field checks existed): plan it again",
            )
        ]
    refusals = []
    if bad := [u.id for u in plan.uavs if not u.feasible]:
        refusals.append(
            Refusal("feasible", f"the optimiser found no feasible path for {', '.join(bad)}")
        )
    if cert.mode != "field":
        refusals.append(
            Refusal(
                "certificate",
                "planned in paper mode (collisions checked at "
                "waypoints only, d_s soft): not certified for flight",
            )
        )
    refusals += [_refusal(c) for c in cert.failures()]
    paths = TimedPaths.of(plan)
    assumed = leg_commands(paths.xyz, paths.times, plan.scenario.safety.flight)
    changed = commands is not None and not all(
        np.allclose(a, b, rtol=1e-6, atol=1e-6) for a, b in zip(commands, assumed, strict=True)
    )
    if changed or models is not None:
        flown = certify(plan.scenario, paths, grid, commands=commands or assumed, models=models)
        known = {r.message for r in refusals}
        how = "as the vehicles fly the missions" if models is not None else "as the missions fly"
        for c in flown.failures():
            if c.constraint.startswith("flown_") and c.message not in known:
                refusals.append(Refusal(c.constraint, f"{how}, {c.message}"))
    return refusals
