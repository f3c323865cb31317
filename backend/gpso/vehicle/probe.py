"""Which vehicles are there, what they are and how they will fly: a look at each link before an
upload.

For each configured vehicle, over its own link (``gpso.vehicle.link``): its autopilot's heartbeat
and AUTOPILOT_VERSION (``gpso.vehicle.identity``; or the system ids and components that *are*
heard on that link), then, asked again every half second until each comes or ``listen_s`` passes:
its home position (MAV_CMD_REQUEST_MESSAGE, HOME_POSITION) and the parameters that shape its
flight (PARAM_REQUEST_READ, ``gpso.vehicle.parameters``); meanwhile its GPS fix and satellites
(GPS_RAW_INT), battery (SYS_STATUS) and current mission item (MISSION_CURRENT). A vehicle is
*ready* for a mission upload when it answers as a known autopilot, is disarmed, has a 3-D fix and
a home, and gave every parameter the certificate's flown check needs.

Before a terrain-frame upload to ArduPilot the probe is given the plan's terrain and the
mission's terrain-frame waypoints (``TerrainAsk``): the link answers the vehicle's terrain
requests while it looks (so the terrain loads while the operator checks the fleet), asks
TERRAIN_CHECK at the waypoints, and the vehicle is ready only once it has terrain at all of
them and nothing pending (``terrain_check``).
"""

from __future__ import annotations

import time
from collections.abc import Callable
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass

from pydantic import BaseModel, Field
from pymavlink.dialects.v20 import common as mavlink

from gpso.core.types import Autopilot
from gpso.vehicle.identity import ASK_AGAIN_S, identify, request_message
from gpso.vehicle.link import Link, MavlinkLink, TerrainServer, Vehicle, heard_note
from gpso.vehicle.parameters import NAMES, VehicleLimits, decode, limits_of
from gpso.vehicle.terrain_check import TerrainProgress

__all__ = ["TerrainAsk", "VehicleState", "probe", "probe_all"]


@dataclass(frozen=True)
class TerrainAsk:
    """The terrain to serve a vehicle and the points (1e-7°) it must have it at."""

    source: TerrainServer
    points: frozenset[tuple[int, int]]


_TYPES = {
    v: k.removeprefix("MAV_TYPE_").lower().replace("_", " ")
    for k, v in vars(mavlink).items()
    if k.startswith("MAV_TYPE_") and isinstance(v, int)
}
_3D_FIX = mavlink.GPS_FIX_TYPE_3D_FIX


class VehicleState(BaseModel):
    """What one link shows; None where the vehicle did not say."""

    uav_id: str
    connection: str
    system_id: int
    component_id: int = mavlink.MAV_COMP_ID_AUTOPILOT1
    heartbeat: bool = Field(description="A heartbeat from this system's autopilot was heard.")
    heard_systems: list[int] = Field(description="Every system id heard on the link.")
    autopilot: Autopilot | None = None
    vehicle_type: str | None = None
    armed: bool | None = None
    mission_int: bool | None = Field(
        None, description="It takes MISSION_ITEM_INT (AUTOPILOT_VERSION's capabilities)."
    )
    capabilities: int | None = Field(None, description="AUTOPILOT_VERSION's bitmask.")
    gps_fix: int | None = Field(None, description="GPS_FIX_TYPE: 3 is a 3-D fix.")
    satellites: int | None = None
    home_set: bool | None = None
    battery_percent: int | None = None
    battery_v: float | None = None
    mission_item: int | None = Field(None, description="MISSION_CURRENT: the item it is at.")
    mission_items: int | None = Field(
        None, description="MISSION_CURRENT: how many items it holds (0: none; null: not said)."
    )
    limits: VehicleLimits | None = Field(
        None, description="How it will fly a mission, from its parameters."
    )
    terrain: str | None = Field(
        None,
        description="For a terrain-frame mission: the terrain the vehicle has of it, e.g. "
        "'terrain at 12 of the mission's 12 terrain-frame waypoints (0 4x4 grids pending)'.",
    )
    ready: bool = False
    problems: list[str] = Field(default_factory=list, description="Why it is not ready.")


def probe(
    vehicle: Vehicle,
    listen_s: float = 3.0,
    connect: Callable[[Vehicle], Link] = MavlinkLink,
    terrain: TerrainAsk | None = None,
) -> VehicleState:
    """Look at one vehicle's link: up to ``listen_s`` seconds for its heartbeat, then up to
    as long for its answers (never raises)."""
    state = VehicleState(
        uav_id=vehicle.uav_id,
        connection=vehicle.connection,
        system_id=vehicle.system_id,
        component_id=vehicle.component_id,
        heartbeat=False,
        heard_systems=[],
    )
    try:
        link = connect(vehicle)
    except Exception as e:  # a bad connection string, a missing serial port
        state.problems.append(f"cannot open {vehicle.connection}: {e}")
        return state
    progress = None
    try:
        progress = _look(link, listen_s, state, terrain)
    finally:
        link.close()
    state.heard_systems = sorted({s for s, _ in link.heard})
    _judge(state, heard_note(vehicle, link.heard), progress)
    return state


def _look(
    link: Link, listen_s: float, state: VehicleState, terrain: TerrainAsk | None
) -> TerrainProgress | None:
    """Fill ``state`` from the link; the terrain's progress if it was asked about. The
    vehicle has ``listen_s`` to be heard, then as long again to answer what it is asked (on a
    slow, lossy radio the heartbeat and AUTOPILOT_VERSION can take most of the first)."""
    who = identify(link, heartbeat_s=listen_s, version_s=min(2.0, listen_s))
    if who is None:
        return None
    end = time.monotonic() + listen_s
    progress = None
    if terrain is not None and who.autopilot == "ardupilot" and terrain.points:
        link.terrain = terrain.source
        progress = TerrainProgress(set(terrain.points))
    state.heartbeat = True
    state.autopilot, state.armed = who.autopilot, who.armed
    state.vehicle_type = _TYPES.get(who.vehicle_type, str(who.vehicle_type))
    state.capabilities, state.mission_int = who.capabilities, who.mission_int
    wanted = list(NAMES[who.autopilot]) if who.autopilot else []
    read: dict[str, float] = {}
    kinds = ["HOME_POSITION", "PARAM_VALUE", "GPS_RAW_INT", "SYS_STATUS", "MISSION_CURRENT"]
    kinds += ["TERRAIN_REPORT"] if progress is not None else []
    asked_at = -1.0
    while (left := end - time.monotonic()) > 0:
        missing = [n for n in wanted if n not in read]
        terrain_due = progress is not None and not progress.loaded
        if not state.home_set or missing or terrain_due:
            if time.monotonic() - asked_at >= ASK_AGAIN_S:  # ask again for what has not come
                asked_at = time.monotonic()
                if not state.home_set:
                    request_message(link, mavlink.MAVLINK_MSG_ID_HOME_POSITION)
                for name in missing:
                    _request_param(link, name)
                if progress is not None and terrain_due:
                    progress.ask(link)
        elif None not in (state.gps_fix, state.battery_percent):
            break  # everything it will tell
        msg = link.recv(kinds, min(left, ASK_AGAIN_S))
        if msg is None:
            continue
        kind = msg.get_type()
        if kind == "HOME_POSITION":
            state.home_set = True
        elif kind == "PARAM_VALUE":
            name = msg.param_id.rstrip("\x00") if isinstance(msg.param_id, str) else ""
            if name in wanted:
                read[name] = decode(msg.param_value, msg.param_type, who.bytewise_params)
        elif kind == "GPS_RAW_INT":
            state.gps_fix, state.satellites = msg.fix_type, msg.satellites_visible
        elif kind == "SYS_STATUS":
            state.battery_percent = None if msg.battery_remaining < 0 else msg.battery_remaining
            state.battery_v = None if msg.voltage_battery == 65535 else msg.voltage_battery / 1000
        elif kind == "TERRAIN_REPORT" and progress is not None:
            progress.note(msg)
        elif kind == "MISSION_CURRENT":
            state.mission_item = msg.seq
            # common.xml: total 0 means "not supported", UINT16_MAX "no mission on the vehicle"
            state.mission_items = {0: None, 65535: 0}.get(msg.total, msg.total)
    if who.autopilot:
        state.limits = limits_of(who.autopilot, read, who.terrain)
    if progress is not None:
        state.terrain = progress.summary()
    return progress


def _request_param(link: Link, name: str) -> None:
    v = link.vehicle
    link.send(
        mavlink.MAVLink_param_request_read_message(v.system_id, v.component_id, name.encode(), -1)
    )


def _judge(state: VehicleState, heard: str, terrain: TerrainProgress | None) -> None:
    if not state.heartbeat:
        state.problems.append(f"no heartbeat from system {state.system_id}{heard}")
        return
    if state.autopilot is None:
        state.problems.append("its autopilot is neither ArduPilot nor PX4: no mission layout")
    if state.armed:
        state.problems.append("armed: a mission is uploaded to a disarmed vehicle")
    if state.gps_fix is None or state.gps_fix < _3D_FIX:
        state.problems.append("no 3-D GPS fix" if state.gps_fix is not None else "no GPS report")
    if not state.home_set:
        state.problems.append("no home position")
    if terrain is not None and not terrain.loaded:
        state.problems.append(
            f"its terrain is still loading from this link: {terrain.summary()}; a "
            "terrain-frame mission flies on it"
        )
    if state.limits is not None and state.limits.missing:
        state.problems.append(
            f"did not give {', '.join(state.limits.missing)}: the flown check needs them"
        )
    state.ready = not state.problems


def probe_all(
    vehicles: list[Vehicle],
    listen_s: float = 3.0,
    connect: Callable[[Vehicle], Link] = MavlinkLink,
    terrain: dict[str, TerrainAsk] | None = None,
) -> list[VehicleState]:
    """Every vehicle at once; in the vehicles' order (``terrain`` by UAV id)."""
    asks = terrain or {}
    with ThreadPoolExecutor(max(1, len(vehicles))) as pool:
        return list(pool.map(lambda v: probe(v, listen_s, connect, asks.get(v.uav_id)), vehicles))
