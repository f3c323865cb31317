"""Who is at the other end of a link: the autopilot's heartbeat, then its AUTOPILOT_VERSION.

Both the probe (``gpso.vehicle.probe``) and every upload (``gpso.vehicle.mission_protocol``)
start here, so what decides how a mission is sent is looked at on the link it is sent over,
just before it goes:

- the heartbeat of the vehicle's autopilot component (``link._ours``) names the autopilot and
  says whether it is armed;
- AUTOPILOT_VERSION, asked with MAV_CMD_REQUEST_MESSAGE (and asked again until it comes or
  ``version_s`` passes), says whether it takes MISSION_ITEM_INT
  (MAV_PROTOCOL_CAPABILITY_MISSION_INT) and how it encodes integer parameters. A vehicle that
  does not answer is taken to take MISSION_ITEM_INT: MAVLink requires that of every vehicle
  with missions; only one that says it does not gets the float MISSION_ITEM.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from pymavlink.dialects.v20 import common as mavlink

from gpso.core.types import Autopilot
from gpso.vehicle.link import Link, Message

__all__ = ["Identity", "autopilot_of", "identify", "request_message"]

#: How long one request waits for its answer before it is sent again (s).
ASK_AGAIN_S = 0.5


@dataclass(frozen=True)
class Identity:
    """What a vehicle said of itself: its heartbeat's autopilot and armed state, and its
    capabilities (None: no AUTOPILOT_VERSION came)."""

    autopilot: Autopilot | None
    armed: bool
    vehicle_type: int
    capabilities: int | None

    @property
    def mission_int(self) -> bool:
        """Whether missions go as MISSION_ITEM_INT (see the module's docstring)."""
        return self.capabilities is None or bool(
            self.capabilities & mavlink.MAV_PROTOCOL_CAPABILITY_MISSION_INT
        )

    @property
    def bytewise_params(self) -> bool:
        """Whether integer parameters come as their bytes in PARAM_VALUE's float (PX4) rather
        than cast to a float (ArduPilot)."""
        return bool(
            self.capabilities
            and self.capabilities & mavlink.MAV_PROTOCOL_CAPABILITY_PARAM_ENCODE_BYTEWISE
        )

    @property
    def terrain(self) -> bool:
        """Whether it says it follows terrain (MAV_PROTOCOL_CAPABILITY_TERRAIN)."""
        return bool(
            self.capabilities and self.capabilities & mavlink.MAV_PROTOCOL_CAPABILITY_TERRAIN
        )


_AUTOPILOTS: dict[int, Autopilot] = {
    mavlink.MAV_AUTOPILOT_ARDUPILOTMEGA: "ardupilot",
    mavlink.MAV_AUTOPILOT_PX4: "px4",
}


def autopilot_of(heartbeat: Message) -> Autopilot | None:
    """``ardupilot`` or ``px4`` from a HEARTBEAT's autopilot field; None for any other."""
    return _AUTOPILOTS.get(heartbeat.autopilot)


def is_armed(heartbeat: Message) -> bool:
    return bool(heartbeat.base_mode & mavlink.MAV_MODE_FLAG_SAFETY_ARMED)


def request_message(link: Link, message_id: int) -> None:
    """MAV_CMD_REQUEST_MESSAGE for ``message_id`` to the link's autopilot."""
    v = link.vehicle
    link.send(
        mavlink.MAVLink_command_long_message(
            v.system_id,
            v.component_id,
            mavlink.MAV_CMD_REQUEST_MESSAGE,
            confirmation=0,
            param1=message_id,
            param2=0,
            param3=0,
            param4=0,
            param5=0,
            param6=0,
            param7=0,
        )
    )


def identify(link: Link, heartbeat_s: float, version_s: float = 2.0) -> Identity | None:
    """The vehicle's identity on ``link``: None if its autopilot's heartbeat does not come
    within ``heartbeat_s``; the capabilities None if AUTOPILOT_VERSION does not come within
    ``version_s`` after it."""
    heartbeat = link.recv(["HEARTBEAT"], heartbeat_s)
    if heartbeat is None:
        return None
    capabilities = None
    for _ in range(max(1, math.ceil(version_s / ASK_AGAIN_S))):
        request_message(link, mavlink.MAVLINK_MSG_ID_AUTOPILOT_VERSION)
        answer = link.recv(["AUTOPILOT_VERSION"], ASK_AGAIN_S)
        if answer is not None:
            capabilities = int(answer.capabilities)
            break
    return Identity(
        autopilot=autopilot_of(heartbeat),
        armed=is_armed(heartbeat),
        vehicle_type=heartbeat.type,
        capabilities=capabilities,
    )
