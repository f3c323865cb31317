"""The one release path: (plan, mission settings, accept-risk) → the missions that may leave the
ground station, or a refusal with every reason. ``gpso export``, ``gpso upload`` and the API's
mission routes all call ``release``; nothing else builds missions for a vehicle.

The steps, in order:

1. ``preflight`` (when the missions go to vehicles): a vehicle for every UAV and no other,
   distinct system ids, waypoints inside the altitude band. No override: ``FleetMismatch``.
2. ``build_missions`` lays the missions out for the autopilot (``gpso.vehicle.layout``).
3. ``release_check``: ``gpso.safety.release_rule`` with the speeds the missions really command.
   Its reasons refuse (``NotCertified``) unless the operator accepts the risk explicitly; then
   they travel with the missions as ``Release.accepted``.

Refusals::

    ReleaseRefused
    ├── FleetMismatch   the vehicles do not fit the plan (``problems``)
    └── NotCertified    the plan is not certified field-safe (``refusals``)
"""

from __future__ import annotations

from dataclasses import dataclass

from gpso.safety.release_rule import Refusal, mission_commands, release_problems
from gpso.scenario import Plan
from gpso.terrain import DemFolders, load_height_grid
from gpso.vehicle.layout import Mission, MissionSettings, build_missions
from gpso.vehicle.link import Vehicle

__all__ = [
    "FleetMismatch",
    "NotCertified",
    "Release",
    "ReleaseRefused",
    "preflight",
    "release",
    "release_check",
]


@dataclass(frozen=True)
class Release:
    """Missions that may leave the ground station, in the plan's UAV order, and the reasons the
    operator overrode to let them (empty for a plan certified field-safe)."""

    missions: list[Mission]
    accepted: list[Refusal]

    @property
    def warnings(self) -> list[str]:
        """The overridden reasons, as an upload's warnings."""
        return [f"risk accepted: {r.message}" for r in self.accepted]


class ReleaseRefused(Exception):
    """Nothing may leave the ground station; the subclass says why."""


class FleetMismatch(ReleaseRefused):
    """The vehicles do not fit the plan; ``problems`` lists every reason (no override)."""

    def __init__(self, problems: list[str]) -> None:
        super().__init__("; ".join(problems))
        self.problems = problems


class NotCertified(ReleaseRefused):
    """The plan is not certified field-safe and the risk was not accepted; ``refusals`` names
    each failing constraint and where it fails."""

    def __init__(self, refusals: list[Refusal]) -> None:
        super().__init__("; ".join(r.message for r in refusals))
        self.refusals = refusals


def release(
    plan: Plan,
    settings: MissionSettings,
    *,
    accept_risk: bool = False,
    vehicles: list[Vehicle] | None = None,
    base_dir: DemFolders = None,
) -> Release:
    """The missions of ``plan`` that may leave (see the module's docstring), checked against
    ``vehicles`` when they go to a fleet; FleetMismatch or NotCertified otherwise."""
    if vehicles is not None and (problems := preflight(plan, vehicles)):
        raise FleetMismatch(problems)
    missions = build_missions(plan, settings, base_dir)
    refusals = release_check(plan, missions, base_dir)
    if refusals and not accept_risk:
        raise NotCertified(refusals)
    return Release(missions, refusals)


def release_check(
    plan: Plan, missions: list[Mission], base_dir: DemFolders = None
) -> list[Refusal]:
    """Why these missions of ``plan`` must not leave the ground station (empty: they may):
    ``gpso.safety.release_rule``'s rule, with the speeds the missions really command."""
    by_id = {m.uav_id: m for m in missions}
    commands = mission_commands(
        [[(it.command, it.param1, it.param2) for it in by_id[u.id].items] for u in plan.uavs]
    )
    return release_problems(plan, load_height_grid(plan.scenario, base_dir), commands)


def preflight(plan: Plan, vehicles: list[Vehicle]) -> list[str]:
    """Reasons to refuse an upload that are about the fleet: UAVs without a vehicle (or vehicles
    without a UAV), two UAVs on one system id, waypoints outside the altitude band. Whether the
    plan is safe to fly is ``gpso.vehicle.release.release_check``'s question."""
    problems = []
    ids = {u.id for u in plan.uavs}
    mapped = [v.uav_id for v in vehicles]
    if missing := sorted(ids - set(mapped)):
        problems.append(f"no vehicle given for UAV(s) {', '.join(missing)}")
    if unknown := sorted(set(mapped) - ids):
        problems.append(f"the plan has no UAV(s) {', '.join(unknown)}")
    if len(set(mapped)) != len(mapped):
        problems.append("a UAV is mapped to two vehicles")
    sysids = [(v.connection, v.system_id) for v in vehicles]
    if len({sid for _, sid in sysids}) != len(sysids):
        problems.append("each vehicle needs its own system id")
    band = plan.scenario.altitude
    for u in plan.uavs:
        for k, (_, _, z) in enumerate(u.waypoints):
            if not band.h_min_m - 1e-9 <= z <= band.h_max_m + 1e-9:
                problems.append(
                    f"{u.id} waypoint {k} at {z:.1f} m AGL is outside the band "
                    f"[{band.h_min_m}, {band.h_max_m}]"
                )
                break
    return problems
