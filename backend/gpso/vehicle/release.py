"""The one release path: (plan, mission settings, the fleet as probed, accept-risk) → the
missions that may leave the ground station, or a refusal with every reason. ``gpso export``,
``gpso upload`` and the API's mission routes all call ``release``; nothing else builds missions
for a vehicle.

The steps, in order:

0. ``plan_differences`` (``gpso.terrain.fingerprint``): the plan is still one for the world —
   its terrain reads as it did when it was planned, and the scenario the missions were asked
   for (``planned_for``, the web client's working scenario) is the plan's. Otherwise
   ``OutOfDate`` naming each difference, unless the operator overrides it
   (``accept_outdated``); then the differences travel as ``Release.outdated``.
1. When the missions go to vehicles (a ``Fleet``: the vehicles and what ``gpso.vehicle.probe``
   found on each link): ``preflight`` — a vehicle for every UAV and no other, distinct system
   ids, waypoints inside the altitude band — and ``fleet_problems`` — each vehicle answered as
   an autopilot the layout exists for, the ``autopilot`` override (if any) agrees with its
   heartbeat, its altitude frame exists on it (PX4 has no terrain frame; ArduPilot follows
   terrain only with TERRAIN_ENABLE and terrain data). No override: ``FleetMismatch``. An armed
   vehicle: ``ArmedVehicles`` unless overridden twice (``armed_override`` 2).
2. ``build_missions`` lays each UAV's mission out for its vehicle's autopilot
   (``gpso.vehicle.layout``), timed with its vehicle's own flight parameters.
3. ``release_check``: ``gpso.safety.release_rule`` with the speeds and holds the missions
   really command, flown with each vehicle's parameters; and the vehicles' own limits: a leg
   faster than a vehicle allows, a waypoint radius larger than the plan was certified with, a
   vehicle that did not give its parameters. These reasons refuse (``NotCertified``) unless the
   operator accepts the risk explicitly; then they travel with the missions as
   ``Release.accepted``.

Refusals::

    ReleaseRefused
    ├── FleetMismatch   the vehicles do not fit the plan (``problems``; no override)
    ├── ArmedVehicles   a vehicle is armed (``uavs``; overridden only twice)
    └── NotCertified    the plan is not certified field-safe (``refusals``)
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from gpso.core.types import Autopilot
from gpso.safety.release_rule import Refusal, mission_commands, release_problems
from gpso.scenario import FlightModel, Plan, Scenario
from gpso.terrain import DemFolders, load_height_grid
from gpso.terrain.fingerprint import plan_differences
from gpso.terrain.frame import local_frame
from gpso.vehicle.layout import Mission, MissionSettings, build_missions
from gpso.vehicle.link import Vehicle
from gpso.vehicle.probe import TerrainAsk, VehicleState
from gpso.vehicle.terrain_check import terrain_points
from gpso.vehicle.terrain_data import TerrainSource

__all__ = [
    "ArmedVehicles",
    "Fleet",
    "FleetMismatch",
    "NotCertified",
    "OutOfDate",
    "Release",
    "ReleaseRefused",
    "fleet_problems",
    "preflight",
    "release",
    "release_check",
    "still_current",
    "terrain_asks",
    "terrain_source",
]


@dataclass(frozen=True)
class Fleet:
    """The vehicles the missions go to, what the probe found on each (in the same order), the
    operator's ``autopilot`` override (None: each vehicle's heartbeat decides), how many
    times the operator overrode the armed-vehicle refusal, and whether the operator chose to
    upload to the assigned vehicles only (``incomplete_ok``: a UAV without a vehicle is then
    named in the warnings — the formation is incomplete — instead of refusing)."""

    vehicles: list[Vehicle]
    states: list[VehicleState]
    autopilot: Autopilot | None = None
    armed_override: int = 0
    incomplete_ok: bool = False

    def missing(self, plan: Plan) -> list[str]:
        """The plan's UAVs that no vehicle is assigned to, in the plan's order."""
        mapped = {v.uav_id for v in self.vehicles}
        return [u.id for u in plan.uavs if u.id not in mapped]

    def layout(self, state: VehicleState) -> Autopilot | None:
        """The mission layout for the vehicle of ``state``: the override, else its heartbeat's
        (a vehicle that did not answer gets ArduPilot's: nothing will reach it, its upload ends
        at "no heartbeat")."""
        if not state.heartbeat:
            return self.autopilot or "ardupilot"
        return self.autopilot or state.autopilot


@dataclass(frozen=True)
class Release:
    """Missions that may leave the ground station, in the plan's UAV order, and the reasons the
    operator overrode to let them (empty for a plan certified field-safe)."""

    missions: list[Mission]
    accepted: list[Refusal]
    #: The plan's terrain for the autopilots to ask for, with a terrain-frame mission.
    terrain: TerrainSource | None = None
    #: How the plan is out of date, where the operator sent it anyway.
    outdated: list[str] = field(default_factory=list)
    #: The plan's UAVs that get no mission (the operator uploaded to the assigned vehicles only).
    incomplete: list[str] = field(default_factory=list)

    @property
    def warnings(self) -> list[str]:
        """The overridden reasons, as an upload's warnings."""
        return (
            [
                f"{u} has no vehicle: the formation is incomplete — do not launch"
                for u in self.incomplete
            ]
            + [f"out of date, sent anyway: {d}" for d in self.outdated]
            + [f"risk accepted: {r.message}" for r in self.accepted]
        )


class ReleaseRefused(Exception):
    """Nothing may leave the ground station; the subclass says why."""


class FleetMismatch(ReleaseRefused):
    """The vehicles do not fit the plan; ``problems`` lists every reason (no override)."""

    def __init__(self, problems: list[str]) -> None:
        super().__init__("; ".join(problems))
        self.problems = problems


class ArmedVehicles(ReleaseRefused):
    """Vehicles that are armed: a mission is not replaced on a vehicle that may be flying
    unless the operator overrides that twice."""

    def __init__(self, uavs: list[str]) -> None:
        super().__init__(
            f"{', '.join(uavs)} armed: a mission is not uploaded to an armed, possibly flying "
            "vehicle (override twice to do it anyway)"
        )
        self.uavs = uavs


class NotCertified(ReleaseRefused):
    """The plan is not certified field-safe and the risk was not accepted; ``refusals`` names
    each failing constraint and where it fails."""

    def __init__(self, refusals: list[Refusal]) -> None:
        super().__init__("; ".join(r.message for r in refusals))
        self.refusals = refusals


class OutOfDate(ReleaseRefused):
    """The plan is not one for the world it would fly in: ``differences`` names how (the
    scenario asked for differs from the plan's, or the terrain no longer reads as it did)."""

    def __init__(self, differences: list[str]) -> None:
        super().__init__("the plan is for an earlier scenario: " + "; ".join(differences))
        self.differences = differences


def still_current(
    plan: Plan,
    planned_for: Scenario | None = None,
    base_dir: DemFolders = None,
    accept_outdated: bool = False,
) -> list[str]:
    """Step 0 of ``release``: OutOfDate unless the plan is still one for ``planned_for`` and
    its terrain (or the operator overrode it: then the differences, for the warnings). The
    fleet upload route asks it before it looks at the vehicles, to refuse at once."""
    outdated = plan_differences(plan, planned_for, base_dir)
    if outdated and not accept_outdated:
        raise OutOfDate(outdated)
    return outdated


def release(
    plan: Plan,
    settings: MissionSettings,
    *,
    accept_risk: bool = False,
    fleet: Fleet | None = None,
    base_dir: DemFolders = None,
    planned_for: Scenario | None = None,
    accept_outdated: bool = False,
) -> Release:
    """The missions of ``plan`` that may leave (see the module's docstring): laid out as
    ``settings`` says, or, when they go to a ``fleet``, for each vehicle as it was found;
    OutOfDate, FleetMismatch, ArmedVehicles or NotCertified otherwise."""
    outdated = still_current(plan, planned_for, base_dir, accept_outdated)
    incomplete: list[str] = []
    if fleet is None:
        missions = build_missions(plan, settings, base_dir)
        refusals = release_check(plan, missions, base_dir)
    else:
        incomplete = fleet.missing(plan)
        problems = preflight(plan, fleet.vehicles, fleet.incomplete_ok)
        problems += fleet_problems(fleet, settings)
        if problems:
            raise FleetMismatch(problems)
        if (armed := [s.uav_id for s in fleet.states if s.armed]) and fleet.armed_override < 2:
            raise ArmedVehicles(armed)
        missions, models = _fleet_missions(plan, settings, fleet, base_dir)
        refusals = _vehicle_limits(plan, fleet, missions, models)
        refusals += release_check(plan, missions, base_dir, models)
    if refusals and not accept_risk:
        raise NotCertified(refusals)
    terrain = terrain_source(plan, base_dir) if settings.altitude_frame == "terrain" else None
    return Release(missions, refusals, terrain, outdated, incomplete)


def terrain_source(plan: Plan, base_dir: DemFolders = None) -> TerrainSource:
    """The plan's certified terrain, for the autopilots that ask for theirs."""
    return TerrainSource(
        load_height_grid(plan.scenario, base_dir), local_frame(plan.scenario, base_dir)
    )


def terrain_asks(plan: Plan, base_dir: DemFolders = None) -> dict[str, TerrainAsk]:
    """Per UAV id: the plan's terrain and the waypoints its ArduPilot terrain-frame mission
    flies above the terrain (what the probe checks the vehicle has)."""
    settings = MissionSettings(autopilot="ardupilot", altitude_frame="terrain")
    source = terrain_source(plan, base_dir)
    return {
        m.uav_id: TerrainAsk(source, frozenset(terrain_points(m)))
        for m in build_missions(plan, settings, base_dir)
    }


def fleet_problems(fleet: Fleet, settings: MissionSettings) -> list[str]:
    """Reasons the fleet cannot take these missions at all (no override): a vehicle whose
    autopilot has no layout, an override its heartbeat contradicts, an altitude frame it does
    not have. A vehicle that did not answer is not one of them: nothing reaches it (its upload
    ends at "no heartbeat"), the others' may go (the web client asks the operator first)."""
    problems = []
    for state in fleet.states:
        who = state.uav_id
        if not state.heartbeat:
            continue
        if fleet.autopilot and state.autopilot and fleet.autopilot != state.autopilot:
            problems.append(
                f"{who}: the autopilot was given as {fleet.autopilot}, but its heartbeat says "
                f"{state.autopilot}"
            )
            continue
        layout = fleet.layout(state)
        if layout is None:
            problems.append(
                f"{who}: its autopilot is neither ArduPilot nor PX4: give the autopilot whose "
                "mission layout it takes"
            )
        elif settings.altitude_frame == "terrain" and layout == "px4":
            problems.append(f"{who}: PX4 has no terrain altitude frame; use relative or amsl")
        elif settings.altitude_frame == "terrain" and (
            state.limits is not None and state.limits.terrain_following is False
        ):
            problems.append(
                f"{who}: it does not follow terrain (TERRAIN_ENABLE off, or no terrain data: "
                "AUTOPILOT_VERSION without MAV_PROTOCOL_CAPABILITY_TERRAIN)"
            )
    return problems


def _fleet_missions(
    plan: Plan, settings: MissionSettings, fleet: Fleet, base_dir: DemFolders
) -> tuple[list[Mission], list[FlightModel]]:
    """Each UAV's mission laid out for its vehicle's autopilot and timed with its parameters
    (in the plan's UAV order), and the flight model of each vehicle (a UAV without a vehicle:
    the scenario's model and the override's layout, or ArduPilot's; its mission goes nowhere)."""
    assumed = plan.scenario.safety.flight
    by_uav = {s.uav_id: s for s in fleet.states}
    models = []
    for u in plan.uavs:
        limits = by_uav[u.id].limits if u.id in by_uav else None
        models.append(
            assumed
            if limits is None
            else limits.flight_model(settings.acceptance_radius_m, assumed)
        )
    layouts = {
        u.id: fleet.layout(by_uav[u.id]) if u.id in by_uav else fleet.autopilot or "ardupilot"
        for u in plan.uavs
    }
    missions: dict[str, Mission] = {}
    for autopilot in sorted({a for a in layouts.values() if a is not None}):
        laid_out = build_missions(
            plan, settings.model_copy(update={"autopilot": autopilot}), base_dir, models
        )
        missions |= {m.uav_id: m for m in laid_out if layouts[m.uav_id] == autopilot}
    return [missions[u.id] for u in plan.uavs], models


def _vehicle_limits(
    plan: Plan, fleet: Fleet, missions: list[Mission], models: Sequence[FlightModel]
) -> list[Refusal]:
    """The vehicles' own limits against the missions: a leg faster than a vehicle allows, a
    waypoint radius larger than the plan's certificate assumed, parameters that did not come."""
    assumed = plan.scenario.safety.flight
    by_uav = {s.uav_id: s for s in fleet.states}
    speeds, _ = mission_commands([_commands(m) for m in missions])
    refusals = []
    for n, (u, model) in enumerate(zip(plan.uavs, models, strict=True)):
        if u.id not in by_uav or not by_uav[u.id].heartbeat:
            continue  # nothing will reach it
        limits = by_uav[u.id].limits
        if limits is None or limits.missing:
            names = ", ".join(limits.missing) if limits else "its flight parameters"
            refusals.append(
                Refusal(
                    "vehicle_parameters",
                    f"{u.id} did not give {names}: its flight could not be checked with them",
                )
            )
        if model.waypoint_radius_m > assumed.waypoint_radius_m + 1e-9:
            refusals.append(
                Refusal(
                    "waypoint_radius",
                    f"{u.id} counts a waypoint reached {model.waypoint_radius_m:.2f} m away, more "
                    f"than the {assumed.waypoint_radius_m:.2f} m the plan was certified with",
                )
            )
        if limits is not None and limits.max_speed_mps is not None:
            fast = np.flatnonzero(speeds[n] > limits.max_speed_mps + 1e-9)
            if fast.size:
                k = int(fast[0])
                refusals.append(
                    Refusal(
                        "speed",
                        f"{u.id}: leg {k} asks {speeds[n, k]:.2f} m/s, above the "
                        f"{limits.max_speed_mps:.2f} m/s it allows (MPC_XY_VEL_MAX)",
                    )
                )
    return refusals


def _commands(mission: Mission) -> list[tuple[int, float, float]]:
    return [(it.command, it.param1, it.param2) for it in mission.items]


def release_check(
    plan: Plan,
    missions: list[Mission],
    base_dir: DemFolders = None,
    models: Sequence[FlightModel] | None = None,
) -> list[Refusal]:
    """Why these missions of ``plan`` must not leave the ground station (empty: they may):
    ``gpso.safety.release_rule``'s rule, with the speeds and holds the missions really command,
    flown with ``models`` (each vehicle's parameters; default: the scenario's flight model)."""
    by_id = {m.uav_id: m for m in missions}
    commands = mission_commands([_commands(by_id[u.id]) for u in plan.uavs])
    return release_problems(plan, load_height_grid(plan.scenario, base_dir), commands, models)


def preflight(plan: Plan, vehicles: list[Vehicle], incomplete_ok: bool = False) -> list[str]:
    """Reasons to refuse an upload that are about the fleet: UAVs without a vehicle (unless the
    operator chose the assigned vehicles only) or vehicles without a UAV, two UAVs on one
    system id, waypoints outside the altitude band. Whether the plan is safe to fly is
    ``gpso.vehicle.release.release_check``'s question."""
    problems = []
    ids = {u.id for u in plan.uavs}
    mapped = [v.uav_id for v in vehicles]
    if (missing := sorted(ids - set(mapped))) and not incomplete_ok:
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
