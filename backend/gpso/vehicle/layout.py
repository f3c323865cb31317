"""Mission items per UAV from a plan, laid out for each autopilot.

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
begins at 1; PX4 has no home item. Commands without a position are in MAV_FRAME_MISSION.

What each autopilot accepts and keeps decides the rest:

- yaw NaN ("keep the heading") only where the autopilot allows it: ArduPilot's
  ``AP_Mission::sanity_check_params`` takes NaN only in param4 of a waypoint, a take-off or a
  landing (a NaN elsewhere refuses the mission: MAV_MISSION_INVALID_PARAM4), so its loiter gets
  0; PX4 keeps NaN as "no heading" everywhere (``parse_mavlink_mission_item``);
- ArduCopter keeps a waypoint's hold in whole seconds (a ``uint16_t``, waited as
  ``loiter_time_max``: ArduCopter/mode_auto.cpp ``do_nav_wp``), so its holds are whole seconds
  and the legs re-timed around them (``gpso.safety.timing.leg_commands``, ``whole_seconds``);
- PX4 has no terrain frame (frames 10/11: MAV_MISSION_UNSUPPORTED_FRAME): refused here;
- the slowest speed is 0.2 m/s: ArduCopter ignores a DO_CHANGE_SPEED below it
  (AC_WPNav ``set_speed_NE_cms``, WPNAV_WP_SPEED_MIN).

The files ground stations read are ``gpso.vehicle.files``; what may leave the ground station is
``gpso.vehicle.release``.
"""

from __future__ import annotations

from collections.abc import Sequence
from datetime import UTC, datetime
from typing import Literal, Self

import numpy as np
from pydantic import BaseModel, Field, model_validator
from pymavlink.dialects.v20 import common as mavlink

from gpso.core.types import AltitudeFrame, Autopilot
from gpso.safety import MAX_SPEED_MPS, MIN_SPEED_MPS, TimedPaths, leg_commands
from gpso.scenario import FlightModel, Plan
from gpso.terrain import DemFolders
from gpso.terrain.frame import altitudes, local_frame

__all__ = [
    "PLAIN_FRAME",
    "POSITIONED",
    "Mission",
    "MissionItem",
    "MissionSettings",
    "build_missions",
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
#: The plain frame of each ``_INT`` frame: what files with float coordinates (WPL, .plan) carry
#: and what ArduPilot stores.
PLAIN_FRAME = {
    mavlink.MAV_FRAME_GLOBAL_INT: mavlink.MAV_FRAME_GLOBAL,
    mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT: mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT,
    mavlink.MAV_FRAME_GLOBAL_TERRAIN_ALT_INT: mavlink.MAV_FRAME_GLOBAL_TERRAIN_ALT,
}
#: Commands with a position (MAVLink's NAV commands but the return to launch, whose place is the
#: vehicle's home, and the delay, which has none); the others go in MAV_FRAME_MISSION, as
#: QGroundControl writes them and PX4 requires (it refuses a return to launch in a global frame:
#: MAV_MISSION_UNSUPPORTED).
POSITIONED = frozenset(range(16, 96)) - {
    mavlink.MAV_CMD_NAV_RETURN_TO_LAUNCH,
    mavlink.MAV_CMD_NAV_DELAY,
}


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
    min_speed_mps: float = Field(MIN_SPEED_MPS, ge=MIN_SPEED_MPS, le=50.0)
    max_speed_mps: float = Field(MAX_SPEED_MPS, gt=0.0, le=100.0)
    start_at: datetime | None = Field(
        None,
        description="A synchronized start at this UTC instant (whole seconds). ArduPilot: "
        "the wait is in the mission (a waypoint on the start, then MAV_CMD_NAV_DELAY to that "
        "second). PX4 has no timed wait (its NAV_DELAY is relative only, mission_block.cpp): "
        "its mission begins on the start, with no take-off, and the ground station takes it "
        "off, puts it on its start and sends MISSION_START at the instant "
        "(gpso.vehicle.flying).",
    )

    @model_validator(mode="after")
    def _px4_has_no_terrain_frame(self) -> Self:
        if self.autopilot == "px4" and self.altitude_frame == "terrain":
            raise ValueError(
                "altitude_frame terrain: PX4 has no terrain altitude frame (its mission manager "
                "refuses frames 10 and 11: MAV_MISSION_UNSUPPORTED_FRAME); use relative or amsl"
            )
        return self

    @model_validator(mode="after")
    def _a_start_time_is_whole_utc_seconds(self) -> Self:
        if self.start_at is None:
            return self
        if self.start_at.tzinfo is None:
            raise ValueError("start_at: give the time zone (UTC)")
        if self.start_at.microsecond:
            raise ValueError("start_at: whole seconds (NAV_DELAY takes hour, minute, second)")
        return self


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
    """One UAV's mission: home, items, warnings, and the autopilot it is laid out for."""

    uav_id: str
    autopilot: Autopilot = "ardupilot"
    home: tuple[float, float, float] = Field(description="Start: lat, lon, alt AMSL.")
    items: list[MissionItem]
    warnings: list[str] = Field(default_factory=list)


def _item(seq: int, frame: int, command: int, *params: float, **pos: float) -> MissionItem:
    p = [*params, 0.0, 0.0, 0.0, 0.0][:4]
    return MissionItem(
        seq=seq,
        frame=frame,
        command=command,
        param1=p[0],
        param2=p[1],
        param3=p[2],
        param4=p[3],
        **pos,
    )


def _timed_start(
    items: list[MissionItem],
    seq: int,
    alt_frame: int,
    at: datetime,
    lat: float,
    lon: float,
    alt: float,
) -> int:
    """Onto the start, then wait there until ``at``: a NAV_WAYPOINT on the start (a take-off
    climbs where the vehicle stands, ModeAuto::takeoff_start; the waypoint puts it on the
    start exactly, and it stops there: ModeAuto::set_next_wp stops before any command but a
    waypoint or a loiter) and a NAV_DELAY with param1 −1 (not a relative delay: do_nav_delay
    takes the UTC hour, minute and second of params 2–4, AP_RTC::get_time_utc). The vehicle
    holds its place during the delay (do_nav_delay leaves the submode as it is) and leaves
    when ``verify_nav_delay`` sees the time pass. Returns the next sequence number."""
    utc = at.astimezone(UTC)
    items.append(
        _item(
            seq,
            alt_frame,
            mavlink.MAV_CMD_NAV_WAYPOINT,
            0.0,
            0.0,
            0.0,
            float("nan"),
            lat_deg=lat,
            lon_deg=lon,
            alt_m=alt,
        )
    )
    items.append(
        _item(
            seq + 1,
            mavlink.MAV_FRAME_MISSION,
            mavlink.MAV_CMD_NAV_DELAY,
            -1.0,
            float(utc.hour),
            float(utc.minute),
            float(utc.second),
        )
    )
    return seq + 2


def build_missions(
    plan: Plan,
    settings: MissionSettings | None = None,
    base_dir: DemFolders = None,
    models: Sequence[FlightModel] | None = None,
) -> list[Mission]:
    """Every UAV's mission from the plan, in its UAV order; ``models``: how each UAV's vehicle
    flies (its parameters; default: the scenario's flight model)."""
    settings = settings or MissionSettings()
    ardupilot = settings.autopilot == "ardupilot"
    frame = local_frame(plan.scenario, base_dir)
    alt_frame = _FRAMES[settings.altitude_frame]
    paths = TimedPaths.of(plan)
    xyz, times = paths.xyz, paths.times
    leg_speeds, holds = leg_commands(
        xyz,
        times,
        models or plan.scenario.safety.flight,
        min_speed_mps=settings.min_speed_mps,
        max_speed_mps=settings.max_speed_mps,
        extra_hold_s=settings.hold_s,
        whole_seconds=ardupilot,
    )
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
        if ardupilot:  # item 0 is home: the ground at the start (AMSL)
            home = _item(
                0,
                mavlink.MAV_FRAME_GLOBAL,
                mavlink.MAV_CMD_NAV_WAYPOINT,
                lat_deg=lat[0],
                lon_deg=lon[0],
                alt_m=ground[0],
            )
            home.current = 1
            items.append(home)
            seq = 1
        # a PX4 started by the ground station is already on its start: no take-off item
        takeoff = settings.takeoff and (ardupilot or settings.start_at is None)
        first = mavlink.MAV_CMD_NAV_TAKEOFF if takeoff else mavlink.MAV_CMD_NAV_WAYPOINT
        # yaw (param4) NaN: "keep the heading" (PX4 reads 0 as "face north")
        items.append(
            _item(
                seq,
                alt_frame,
                first,
                0.0,
                0.0,
                0.0,
                float("nan"),
                lat_deg=lat[0],
                lon_deg=lon[0],
                alt_m=alt[0],
            )
        )
        seq += 1
        if settings.start_at is not None and ardupilot:
            seq = _timed_start(items, seq, alt_frame, settings.start_at, lat[0], lon[0], alt[0])
        for k, speed in enumerate(leg_speeds[n].tolist()):
            if wanted[n, k] > settings.max_speed_mps:
                warnings.append(
                    f"{u.id}: segment {k} needs {wanted[n, k]:.2f} m/s, above the "
                    f"{settings.max_speed_mps:.2f} m/s allowed: it will arrive late"
                )
            hold = round(float(holds[n, k]), 3)
            # A command without a position goes in MAV_FRAME_MISSION (PX4 refuses others).
            items.append(
                _item(
                    seq,
                    mavlink.MAV_FRAME_MISSION,
                    mavlink.MAV_CMD_DO_CHANGE_SPEED,
                    1.0,
                    speed,
                    -1.0,
                )
            )
            items.append(
                _item(
                    seq + 1,
                    alt_frame,
                    mavlink.MAV_CMD_NAV_WAYPOINT,
                    hold,
                    settings.acceptance_radius_m,
                    0.0,
                    float("nan"),
                    lat_deg=lat[k + 1],
                    lon_deg=lon[k + 1],
                    alt_m=alt[k + 1],
                )
            )
            seq += 2
        end = _END[settings.end]
        if end in POSITIONED:
            # ArduPilot refuses a NaN yaw in a loiter (sanity_check_params); it ignores that yaw
            keep_heading = 0.0 if ardupilot and end == _END["hold"] else float("nan")
            items.append(
                _item(
                    seq,
                    alt_frame,
                    end,
                    0.0,
                    0.0,
                    0.0,
                    keep_heading,
                    lat_deg=lat[-1],
                    lon_deg=lon[-1],
                    alt_m=alt[-1],
                )
            )
        else:  # the return to launch: no place of its own
            items.append(_item(seq, mavlink.MAV_FRAME_MISSION, end))
            warnings.append(
                f"{u.id}: the return to launch is not covered by the safety certificate (the "
                "vehicle climbs to its own return altitude, RTL_ALT or RTL_RETURN_ALT, and "
                "flies straight home, over whatever lies between)"
            )
        start = (float(lat[0]), float(lon[0]), float(ground[0]))
        missions.append(
            Mission(
                uav_id=u.id,
                autopilot=settings.autopilot,
                home=start,
                items=items,
                warnings=warnings,
            )
        )
    return missions
