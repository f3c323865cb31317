"""Which vehicles are there, and are they ready: a look at each link before an upload.

For each configured vehicle, over its own link (``mavlink.Link``): wait for its heartbeat (or
name the system ids that *are* heard on that link), ask for its home position
(MAV_CMD_REQUEST_MESSAGE, HOME_POSITION), and listen for its status for a few seconds:
autopilot and vehicle type and armed state (HEARTBEAT), GPS fix and satellites (GPS_RAW_INT),
battery (SYS_STATUS), home (HOME_POSITION). A vehicle is *ready* for a mission upload when it
answers, is disarmed, has a 3-D fix and a home.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from concurrent.futures import ThreadPoolExecutor

from pydantic import BaseModel, Field
from pymavlink.dialects.v20 import common as mavlink

from gpso.vehicle.link import Link, MavlinkLink, Vehicle, heard_note
from gpso.vehicle.readback import autopilot_of

__all__ = ["VehicleState", "probe", "probe_all"]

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
    heartbeat: bool = Field(description="A heartbeat from this system id was heard.")
    heard_systems: list[int] = Field(description="Every system id heard on the link.")
    autopilot: str | None = None
    vehicle_type: str | None = None
    armed: bool | None = None
    gps_fix: int | None = Field(None, description="GPS_FIX_TYPE: 3 is a 3-D fix.")
    satellites: int | None = None
    home_set: bool | None = None
    battery_percent: int | None = None
    battery_v: float | None = None
    ready: bool = False
    problems: list[str] = Field(default_factory=list, description="Why it is not ready.")


def probe(
    vehicle: Vehicle, listen_s: float = 3.0, connect: Callable[[Vehicle], Link] = MavlinkLink
) -> VehicleState:
    """Look at one vehicle's link for up to about ``listen_s`` seconds (never raises)."""
    state = VehicleState(
        uav_id=vehicle.uav_id,
        connection=vehicle.connection,
        system_id=vehicle.system_id,
        heartbeat=False,
        heard_systems=[],
    )
    try:
        link = connect(vehicle)
    except Exception as e:  # a bad connection string, a missing serial port
        state.problems.append(f"cannot open {vehicle.connection}: {e}")
        return state
    try:
        _listen(link, vehicle, listen_s, state)
    finally:
        link.close()
    state.heard_systems = sorted(link.heard)
    _judge(state)
    return state


def _listen(link: Link, vehicle: Vehicle, listen_s: float, state: VehicleState) -> None:
    end = time.monotonic() + listen_s
    asked = False
    kinds = ["HEARTBEAT", "GPS_RAW_INT", "SYS_STATUS", "HOME_POSITION"]
    while (left := end - time.monotonic()) > 0:
        msg = link.recv(kinds, min(left, 0.5))
        if msg is None:
            continue
        kind = msg.get_type()
        if kind == "HEARTBEAT":
            state.heartbeat = True
            state.autopilot = autopilot_of(msg)
            state.vehicle_type = _TYPES.get(msg.type, str(msg.type))
            state.armed = bool(msg.base_mode & mavlink.MAV_MODE_FLAG_SAFETY_ARMED)
            if not asked:  # now that it answers: its home
                link.send(
                    mavlink.MAVLink_command_long_message(
                        vehicle.system_id,
                        vehicle.component_id,
                        mavlink.MAV_CMD_REQUEST_MESSAGE,
                        confirmation=0,
                        param1=mavlink.MAVLINK_MSG_ID_HOME_POSITION,
                        param2=0,
                        param3=0,
                        param4=0,
                        param5=0,
                        param6=0,
                        param7=0,
                    )
                )
                asked = True
        elif kind == "GPS_RAW_INT":
            state.gps_fix, state.satellites = msg.fix_type, msg.satellites_visible
        elif kind == "SYS_STATUS":
            state.battery_percent = None if msg.battery_remaining < 0 else msg.battery_remaining
            state.battery_v = None if msg.voltage_battery == 65535 else msg.voltage_battery / 1000
        elif kind == "HOME_POSITION":
            state.home_set = True
        if state.heartbeat and None not in (state.gps_fix, state.battery_percent, state.home_set):
            return  # everything it will tell


def _judge(state: VehicleState) -> None:
    if not state.heartbeat:
        heard = heard_note(state.system_id, state.heard_systems)
        state.problems.append(f"no heartbeat from system {state.system_id}{heard}")
        return
    if state.armed:
        state.problems.append("armed: a mission is uploaded to a disarmed vehicle")
    if state.gps_fix is None or state.gps_fix < _3D_FIX:
        state.problems.append("no 3-D GPS fix" if state.gps_fix is not None else "no GPS report")
    if not state.home_set:
        state.problems.append("no home position")
    state.ready = not state.problems


def probe_all(
    vehicles: list[Vehicle], listen_s: float = 3.0, connect: Callable[[Vehicle], Link] = MavlinkLink
) -> list[VehicleState]:
    """Every vehicle at once; in the vehicles' order."""
    with ThreadPoolExecutor(max(1, len(vehicles))) as pool:
        return list(pool.map(lambda v: probe(v, listen_s, connect), vehicles))
