"""Mission items per UAV from a plan, and the files ground stations read (.plan, QGC WPL 110).

Per UAV: (optionally) a take-off to the start's altitude, then for every leg the
``MAV_CMD_DO_CHANGE_SPEED`` of that leg followed by the ``MAV_CMD_NAV_WAYPOINT`` it flies to.
A DO item acts from where it stands in the mission, so the speed set after reaching waypoint
k−1 holds on the leg to waypoint k. The speeds and holds keep Algorithm 4's shared leg times
(``gpso.safety.timing``): the speed is the *horizontal* speed that covers the leg in T_k
(ArduCopter and PX4 hold the horizontal speed a DO_CHANGE_SPEED asks for and climb as they
must, so a 3-D speed would reach climbing waypoints early), and a leg slower than the minimum
speed is flown at it and ends in a hold (NAV_WAYPOINT param1) for the rest of its T_k: an
autopilot does not wait for the others, so without it a UAV meant to hover would run ahead of
the formation. A leg that needs more than the maximum speed gets a warning naming the UAV and
the segment. The mission ends with a hold, a landing or a return to launch. ArduPilot reads item
0 as home: the ground at the start is written there (the vehicle keeps its own) and the mission
begins at 1; PX4 has no home item. Commands without a position are in MAV_FRAME_MISSION, and
take-off and landing keep the heading (yaw NaN).

A .plan is written as QGroundControl writes one: positioned items in frame 3 (relative), 0
(AMSL) or 10 (terrain) with ``Altitude``, ``AltitudeMode`` and ``AMSLAltAboveTerrain``, the
others in frame 2, and the planned home at the ground of the start, so that QGC computes each
waypoint's altitude as the plan means it.
"""

from __future__ import annotations

import io
import json
import zipfile
from typing import Any, Literal

import numpy as np
from pydantic import BaseModel, Field
from pymavlink.dialects.v20 import common as mavlink

from gpso.geo import altitudes, local_frame
from gpso.safety import MAX_SPEED_MPS, MIN_SPEED_MPS, TimedPaths, leg_commands
from gpso.safety.release import Refusal, mission_commands, release_problems
from gpso.scenario import Plan
from gpso.terrain import DemFolders, load_height_grid
from gpso.types import AltitudeFrame, Autopilot

__all__ = [
    "PLAIN_FRAME",
    "POSITIONED",
    "Mission",
    "MissionItem",
    "MissionSettings",
    "build_missions",
    "release_check",
    "to_qgc_plan",
    "to_wpl",
    "zip_missions",
]

_FRAMES = {
    "relative": mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT,
    "terrain": mavlink.MAV_FRAME_GLOBAL_TERRAIN_ALT_INT,
    "amsl": mavlink.MAV_FRAME_GLOBAL_INT,
}
_END = {
    "hold": mavlink.MAV_CMD_NAV_LOITER_UNLIM,
    "land": mavlink.MAV_CMD_NAV_LAND,
    "rtl": mavlink.MAV_CMD_NAV_RETURN_TO_LAUNCH,
}
#: How QGroundControl writes each altitude frame in a .plan: the frame of a positioned item and
#: its ``AltitudeMode`` (QGC's AltMode: 1 relative to home, 2 AMSL, 4 the terrain frame).
_QGC_FRAME = {"relative": (mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT, 1),
              "amsl": (mavlink.MAV_FRAME_GLOBAL, 2),
              "terrain": (mavlink.MAV_FRAME_GLOBAL_TERRAIN_ALT, 4)}  # fmt: skip
#: The plain frame of each ``_INT`` frame: what files with float coordinates (WPL, .plan) carry
#: and what ArduPilot stores.
PLAIN_FRAME = {
    mavlink.MAV_FRAME_GLOBAL_INT: mavlink.MAV_FRAME_GLOBAL,
    mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT: mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT,
    mavlink.MAV_FRAME_GLOBAL_TERRAIN_ALT_INT: mavlink.MAV_FRAME_GLOBAL_TERRAIN_ALT,
}
#: Commands with a position (MAVLink's NAV commands but the return to launch, whose place is the
#: vehicle's home); the others go in MAV_FRAME_MISSION, as QGroundControl writes them and PX4
#: requires (it refuses a return to launch in a global frame: MAV_MISSION_UNSUPPORTED).
POSITIONED = frozenset(range(16, 96)) - {mavlink.MAV_CMD_NAV_RETURN_TO_LAUNCH}
#: QGroundControl's firmwareType values (MAV_AUTOPILOT).
_FIRMWARE = {"ardupilot": mavlink.MAV_AUTOPILOT_ARDUPILOTMEGA, "px4": mavlink.MAV_AUTOPILOT_PX4}


class MissionSettings(BaseModel):
    """How plans become missions; the defaults suit ArduCopter as in the paper's experiment."""

    autopilot: Autopilot = "ardupilot"
    altitude_frame: AltitudeFrame = Field(
        "relative", description="relative: above the UAV's start; terrain: AGL; amsl."
    )
    takeoff: bool = True
    acceptance_radius_m: float = Field(1.0, gt=0.0, le=100.0)
    hold_s: float = Field(0.0, ge=0.0, le=3600.0)
    end: Literal["hold", "land", "rtl"] = "land"
    min_speed_mps: float = Field(MIN_SPEED_MPS, gt=0.0, le=50.0)
    max_speed_mps: float = Field(MAX_SPEED_MPS, gt=0.0, le=100.0)


class MissionItem(BaseModel):
    """One MAVLink mission item (MISSION_ITEM_INT semantics, degrees before scaling)."""

    seq: int
    frame: int
    command: int
    current: int = 0
    autocontinue: int = 1
    param1: float = 0.0
    param2: float = 0.0
    param3: float = 0.0
    param4: float = 0.0
    lat_deg: float = 0.0
    lon_deg: float = 0.0
    alt_m: float = 0.0


class Mission(BaseModel):
    """One UAV's mission: home, items, warnings."""

    uav_id: str
    home: tuple[float, float, float] = Field(description="Start: lat, lon, alt AMSL.")
    items: list[MissionItem]
    warnings: list[str] = Field(default_factory=list)


def _item(seq: int, frame: int, command: int, *params: float, **pos: float) -> MissionItem:
    p = [*params, 0.0, 0.0, 0.0, 0.0][:4]
    return MissionItem(seq=seq, frame=frame, command=command, param1=p[0], param2=p[1],
                       param3=p[2], param4=p[3], **pos)  # fmt: skip


def build_missions(
    plan: Plan, settings: MissionSettings | None = None, base_dir: DemFolders = None
) -> list[Mission]:
    """Every UAV's mission from the plan, in its UAV order."""
    settings = settings or MissionSettings()
    frame = local_frame(plan.scenario, base_dir)
    alt_frame = _FRAMES[settings.altitude_frame]
    paths = TimedPaths.of(plan)
    xyz, times = paths.xyz, paths.times
    leg_speeds, holds = leg_commands(
        xyz, times, plan.scenario.safety.flight, min_speed_mps=settings.min_speed_mps,
        max_speed_mps=settings.max_speed_mps, extra_hold_s=settings.hold_s,
    )  # fmt: skip
    wanted = np.linalg.norm(np.diff(xyz[..., :2], axis=1), axis=2) / np.where(times > 0, times, 1)
    missions = []
    for n, u in enumerate(plan.uavs):
        pts = np.asarray(u.waypoints, dtype=np.float64)
        ground = np.asarray(u.ground, dtype=np.float64)
        lat, lon = frame.geodetic(pts[:, 0], pts[:, 1])
        alt = altitudes(pts[:, 2], ground, float(ground[0]), settings.altitude_frame)
        warnings: list[str] = []
        items: list[MissionItem] = []
        seq = 0
        if settings.autopilot == "ardupilot":  # item 0 is home: the ground at the start (AMSL)
            home = _item(0, mavlink.MAV_FRAME_GLOBAL, mavlink.MAV_CMD_NAV_WAYPOINT,
                         lat_deg=lat[0], lon_deg=lon[0], alt_m=ground[0])  # fmt: skip
            home.current = 1
            items.append(home)
            seq = 1
        first = mavlink.MAV_CMD_NAV_TAKEOFF if settings.takeoff else mavlink.MAV_CMD_NAV_WAYPOINT
        # yaw (param4) NaN: "keep the heading" (PX4 reads 0 as "face north")
        items.append(_item(seq, alt_frame, first, 0.0, 0.0, 0.0, float("nan"), lat_deg=lat[0],
                           lon_deg=lon[0], alt_m=alt[0]))  # fmt: skip
        seq += 1
        for k, speed in enumerate(leg_speeds[n].tolist()):
            if wanted[n, k] > settings.max_speed_mps:
                warnings.append(
                    f"{u.id}: segment {k} needs {wanted[n, k]:.2f} m/s, above the "
                    f"{settings.max_speed_mps:.2f} m/s allowed: it will arrive late"
                )
            hold = round(float(holds[n, k]), 3)
            # A command without a position goes in MAV_FRAME_MISSION (PX4 refuses others).
            items.append(_item(seq, mavlink.MAV_FRAME_MISSION, mavlink.MAV_CMD_DO_CHANGE_SPEED,
                               1.0, speed, -1.0))  # fmt: skip
            items.append(
                _item(seq + 1, alt_frame, mavlink.MAV_CMD_NAV_WAYPOINT, hold,
                      settings.acceptance_radius_m, 0.0, float("nan"), lat_deg=lat[k + 1],
                      lon_deg=lon[k + 1], alt_m=alt[k + 1])
            )  # fmt: skip
            seq += 2
        end = _END[settings.end]
        if end in POSITIONED:
            items.append(_item(seq, alt_frame, end, 0.0, 0.0, 0.0, float("nan"),
                               lat_deg=lat[-1], lon_deg=lon[-1], alt_m=alt[-1]))  # fmt: skip
        else:  # the return to launch: no place of its own
            items.append(_item(seq, mavlink.MAV_FRAME_MISSION, end))
        start = (float(lat[0]), float(lon[0]), float(ground[0]))
        missions.append(Mission(uav_id=u.id, home=start, items=items, warnings=warnings))
    return missions


def release_check(
    plan: Plan, missions: list[Mission], base_dir: DemFolders = None
) -> list[Refusal]:
    """Why these missions of ``plan`` must not leave the ground station (empty: they may):
    ``gpso.safety.release``'s rule, with the speeds the missions really command."""
    by_id = {m.uav_id: m for m in missions}
    commands = mission_commands(
        [[(it.command, it.param1, it.param2) for it in by_id[u.id].items] for u in plan.uavs]
    )
    return release_problems(plan, load_height_grid(plan.scenario, base_dir), commands)


def _mission_items(mission: Mission, settings: MissionSettings) -> list[MissionItem]:
    """The items without ArduPilot's home item (a .plan carries home separately)."""
    return mission.items[1:] if settings.autopilot == "ardupilot" else mission.items


def to_qgc_plan(mission: Mission, settings: MissionSettings | None = None) -> dict[str, Any]:
    """A QGroundControl ``.plan`` document (JSON) for one UAV."""
    settings = settings or MissionSettings()
    frame, mode = _QGC_FRAME[settings.altitude_frame]
    items = []
    for n, it in enumerate(_mission_items(mission, settings), start=1):
        params = [it.param1, it.param2, it.param3, it.param4, it.lat_deg, it.lon_deg, it.alt_m]
        item: dict[str, Any] = {"type": "SimpleItem", "autoContinue": bool(it.autocontinue),
                                "command": it.command, "doJumpId": n}  # fmt: skip
        if it.command in POSITIONED:
            item |= {"frame": frame, "AltitudeMode": mode, "Altitude": it.alt_m,
                     "AMSLAltAboveTerrain": None}  # fmt: skip
        else:
            item["frame"] = mavlink.MAV_FRAME_MISSION
            params[4:] = [0.0, 0.0, 0.0]
        item["params"] = [None if p != p else p for p in params]  # NaN (keep yaw) → null
        items.append(item)
    return {
        "fileType": "Plan",
        "version": 1,
        "groundStation": "gpso-gcs",
        "mission": {
            "version": 2,
            "firmwareType": _FIRMWARE[settings.autopilot],
            "vehicleType": mavlink.MAV_TYPE_QUADROTOR,
            "cruiseSpeed": settings.max_speed_mps,
            "hoverSpeed": settings.max_speed_mps,
            "plannedHomePosition": list(mission.home),
            "items": items,
        },
        "geoFence": {"circles": [], "polygons": [], "version": 2},
        "rallyPoints": {"points": [], "version": 2},
    }


def to_wpl(mission: Mission) -> str:
    """The mission as ``QGC WPL 110`` text (the format of ArduPilot's ground stations): float
    coordinates, so the plain frames (3 relative, 0 AMSL, 10 terrain), as Mission Planner writes
    them."""
    lines = ["QGC WPL 110"]
    for it in mission.items:
        p4 = 0.0 if it.param4 != it.param4 else it.param4  # NaN is not a valid WPL number
        lines.append("\t".join([
            str(it.seq), str(it.current), str(PLAIN_FRAME.get(it.frame, it.frame)),
            str(it.command),
            *(f"{v:.8f}" for v in (it.param1, it.param2, it.param3, p4)),
            f"{it.lat_deg:.8f}", f"{it.lon_deg:.8f}", f"{it.alt_m:.6f}", str(it.autocontinue),
        ]))  # fmt: skip
    return "\n".join(lines) + "\n"


def zip_missions(missions: list[Mission], settings: MissionSettings | None = None) -> bytes:
    """All drones' missions, as ``<uav>.plan`` and ``<uav>.waypoints`` in one zip."""
    buf = io.BytesIO()
    with zipfile.ZipFile(buf, "w", zipfile.ZIP_DEFLATED) as z:
        for m in missions:
            z.writestr(f"{m.uav_id}.plan", json.dumps(to_qgc_plan(m, settings), indent=2))
            z.writestr(f"{m.uav_id}.waypoints", to_wpl(m))
    return buf.getvalue()
