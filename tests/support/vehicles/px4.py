"""A scripted PX4 multicopter: its mission manager written function by function from PX4's
source (PX4/PX4-Autopilot src/modules/mavlink/mavlink_mission.cpp and mavlink_mission.h),
each behaviour naming what it follows:

- ``handle_mission_count``, ``handle_mission_item_both`` (with ``handle_mission_item`` /
  ``handle_mission_item_int`` switching ``_int_mode``), ``handle_mission_request_list``,
  ``handle_mission_request_both`` (only the next item or the one before), ``handle_mission_ack``,
  ``handle_mission_clear_all``, ``send`` (the 250 ms re-request and the 5 s protocol timeout of
  mavlink_mission.h), ``send_mission_request``, ``send_mission_item``, ``send_mission_current``;
- ``parse_mavlink_mission_item`` and ``format_mavlink_mission_item``: what is kept of an item;
- ``CHECK_SYSID_COMPID_MISSION``: what is addressed to it;
- an upload is written to the inactive store and becomes the mission only when complete (the
  two dataman ids), so a refused upload leaves the previous mission;
- mavlink_main.cpp ``send_autopilot_capabilities`` and its bytewise parameter encoding.

Only the commands a gpso mission uses are modelled among the global ones (waypoint, loiter,
land, take-off) and the MAV_FRAME_MISSION ones (speed change, return to launch, delay, jump,
set home); the rest are refused as PX4 refuses an unknown command (MAV_MISSION_UNSUPPORTED).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from pymavlink.dialects.v20 import common as mavlink

from gpso.vehicle.link import Message, Vehicle
from tests.support.vehicles.autopilot import (
    MISSION,
    Param,
    ScriptedAutopilot,
    State,
    bytewise,
)

IDLE, SENDLIST, GETLIST = "idle", "sendlist", "getlist"
#: mavlink_mission.h: re-request after 250 ms, give a transfer up after 5 s of silence.
RETRY_TIMEOUT_MS = 250
PROTOCOL_TIMEOUT_MS = 5000
#: MAX_COUNT[MAV_MISSION_TYPE_MISSION] (DM_KEY_WAYPOINTS_OFFBOARD's size).
MAX_COUNT = 2000
_GLOBAL = (mavlink.MAV_FRAME_GLOBAL, mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT)
_GLOBAL_INT = (mavlink.MAV_FRAME_GLOBAL_INT, mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT)
_RELATIVE = (mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT, mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT)
#: parse_mavlink_mission_item's MAV_FRAME_MISSION commands (those a gpso mission may use).
_MISSION_FRAME_COMMANDS = frozenset(
    {
        mavlink.MAV_CMD_DO_JUMP,
        mavlink.MAV_CMD_DO_CHANGE_SPEED,
        mavlink.MAV_CMD_DO_SET_HOME,
        mavlink.MAV_CMD_NAV_DELAY,
        mavlink.MAV_CMD_NAV_RETURN_TO_LAUNCH,
    }
)


def _f32(x: float | np.floating[Any]) -> float:
    return float(np.float32(x))


def _wrap_2pi(x: float) -> float:
    """matrix::wrap_2pi in float32 (a non-finite angle is returned as it is)."""
    if not math.isfinite(x):
        return x
    two_pi = np.float32(2 * math.pi)
    v = np.float32(x)
    if 0 <= v < two_pi:
        return float(v)
    return float(v - two_pi * np.floor(v / two_pi))


def _radians(x: float) -> float:
    return _f32(np.float32(x) * np.float32(math.pi / 180))


def _degrees(x: float) -> float:
    return _f32(np.float32(x) * np.float32(180 / math.pi))


@dataclass
class MissionItemS:
    """mission_item_s: what PX4 keeps of one item (float32 fields, lat/lon double)."""

    nav_cmd: int
    frame: int
    autocontinue: int
    lat: float = 0.0
    lon: float = 0.0
    altitude: float = 0.0
    altitude_is_relative: bool = False
    time_inside: float = 0.0
    acceptance_radius: float = 0.0
    yaw: float = 0.0
    loiter_radius: float = 0.0
    land_precision: float = 0.0
    params: list[float] = field(default_factory=lambda: [0.0] * 7)


class Px4(ScriptedAutopilot):
    """One PX4 multicopter (a ``Peer``). ``mission`` is its active mission (mission_item_s)."""

    AUTOPILOT = mavlink.MAV_AUTOPILOT_PX4
    #: mavlink_main.cpp Mavlink::send_autopilot_capabilities.
    CAPABILITIES = (
        mavlink.MAV_PROTOCOL_CAPABILITY_MISSION_FLOAT
        | mavlink.MAV_PROTOCOL_CAPABILITY_MISSION_INT
        | mavlink.MAV_PROTOCOL_CAPABILITY_PARAM_FLOAT
        | mavlink.MAV_PROTOCOL_CAPABILITY_COMMAND_INT
        | mavlink.MAV_PROTOCOL_CAPABILITY_PARAM_ENCODE_BYTEWISE
        | mavlink.MAV_PROTOCOL_CAPABILITY_FTP
        | mavlink.MAV_PROTOCOL_CAPABILITY_SET_ATTITUDE_TARGET
        | mavlink.MAV_PROTOCOL_CAPABILITY_SET_POSITION_TARGET_LOCAL_NED
        | mavlink.MAV_PROTOCOL_CAPABILITY_RESERVED3  # SET_ACTUATOR_TARGET (bit 10, now reserved)
        | mavlink.MAV_PROTOCOL_CAPABILITY_FLIGHT_TERMINATION
        | mavlink.MAV_PROTOCOL_CAPABILITY_MAVLINK2
        | mavlink.MAV_PROTOCOL_CAPABILITY_MISSION_FENCE
        | mavlink.MAV_PROTOCOL_CAPABILITY_MISSION_RALLY
    )

    def __init__(self, vehicle: Vehicle, state: State | None = None) -> None:
        super().__init__(vehicle, state)
        self.mission: list[MissionItemS] = []
        self.current_seq = 0
        self.transfer: dict[int, MissionItemS] = {}
        self.wpm = IDLE
        self.int_mode = False  # mavlink_mission.h: _int_mode{false}
        self.partner: tuple[int, int] = (0, 0)
        self.transfer_seq = self.transfer_count = 0
        self.transfer_in_progress = False
        self.transfer_mission_type = MISSION
        self.time_last_recv: int | None = None
        self.time_last_sent: int | None = None
        #: Every MISSION_ACK it sent: (result, to system, to component); STATUSTEXTs it logged.
        self.acks: list[tuple[int, int, int]] = []
        self.texts: list[str] = []

    def default_params(self) -> dict[str, Param]:
        """PX4's defaults for what shapes a mission flight (m, m/s, m/s²)."""
        return {
            "MPC_XY_CRUISE": Param(5.0),
            "MPC_XY_VEL_MAX": Param(12.0),
            "MPC_ACC_HOR": Param(3.0),
            "NAV_ACC_RAD": Param(10.0),
            "MPC_Z_V_AUTO_UP": Param(3.0),
            "MPC_Z_V_AUTO_DN": Param(1.5),
            "RTL_RETURN_ALT": Param(60.0),
        }

    def param_value(self, name: str, p: Param) -> float:
        return bytewise(p.value, p.kind)

    # ---------------------------------------------------------------- addressing
    def for_me(self, msg: Message) -> bool:
        return True  # each handler checks its target (CHECK_SYSID_COMPID_MISSION)

    def _checked(self, msg: Message) -> bool:
        """CHECK_SYSID_COMPID_MISSION: our system, and our component, the mission planner's
        or all."""
        return bool(
            msg.target_system == self.sysid
            and msg.target_component
            in (self.COMPONENT, mavlink.MAV_COMP_ID_MISSIONPLANNER, mavlink.MAV_COMP_ID_ALL)
        )

    @staticmethod
    def _sender(msg: Message) -> tuple[int, int]:
        return msg.get_srcSystem(), msg.get_srcComponent()

    def _text(self, text: str) -> None:
        self.texts.append(text)
        self.send(mavlink.MAVLink_statustext_message(mavlink.MAV_SEVERITY_CRITICAL, text.encode()))

    # ---------------------------------------------------------------- commands and parameters
    def handle_command_long(self, msg: Message) -> None:
        """mavlink_receiver.cpp: MAV_CMD_REQUEST_MESSAGE sends the message once and ACKs."""
        if (
            msg.target_system not in (0, self.sysid)
            or msg.command != mavlink.MAV_CMD_REQUEST_MESSAGE
        ):
            return
        wanted = int(msg.param1)
        result = mavlink.MAV_RESULT_ACCEPTED
        if wanted == mavlink.MAVLINK_MSG_ID_AUTOPILOT_VERSION:
            self.send(self.autopilot_version())
        elif wanted == mavlink.MAVLINK_MSG_ID_HOME_POSITION and self.home_set:
            self.send(self.home_position())
        else:
            result = mavlink.MAV_RESULT_FAILED
        self.send(
            mavlink.MAVLink_command_ack_message(msg.command, result, 0, 0, *self._sender(msg))
        )

    def handle_param_request_read(self, msg: Message) -> None:
        """mavlink_parameters.cpp: a known name answered (integers bytewise), an unknown one
        not."""
        name = msg.param_id if isinstance(msg.param_id, str) else msg.param_id.decode()
        if (reply := self.param_reply(name.rstrip("\x00"))) is not None:
            self.send(reply)

    # ---------------------------------------------------------------- the mission manager
    def _ack(self, to: tuple[int, int], result: int) -> None:
        """send_mission_ack."""
        self.acks.append((result, *to))
        self.send(mavlink.MAVLink_mission_ack_message(to[0], to[1], result, MISSION))

    def _send_mission_request(self, seq: int) -> None:
        """send_mission_request: MISSION_REQUEST_INT in int mode, MISSION_REQUEST otherwise."""
        if seq >= MAX_COUNT:
            return
        self.time_last_sent = self.now_ms
        kind = (
            mavlink.MAVLink_mission_request_int_message
            if self.int_mode
            else mavlink.MAVLink_mission_request_message
        )
        self.send(kind(self.partner[0], self.partner[1], seq, self.transfer_mission_type))

    def handle_mission_count(self, msg: Message) -> None:
        """handle_mission_count."""
        if not self._checked(msg):
            return
        sender = self._sender(msg)
        if self.wpm == IDLE:
            self.time_last_recv = self.now_ms
            if self.transfer_in_progress:
                self._ack(sender, mavlink.MAV_MISSION_ERROR)
                return
            self.transfer_in_progress = True
            self.partner, self.transfer_mission_type = sender, msg.mission_type
            if msg.count > MAX_COUNT:
                self._ack(self.partner, mavlink.MAV_MISSION_NO_SPACE)
                self.transfer_in_progress = False
                return
            if msg.count == 0:
                self.mission, self.current_seq = [], 0
                self._ack(self.partner, mavlink.MAV_MISSION_ACCEPTED)
                self.transfer_in_progress = False
                return
            self.wpm, self.transfer_seq, self.transfer_count = GETLIST, 0, msg.count
            self.transfer = {}
        elif self.wpm == GETLIST:
            self.time_last_recv = self.now_ms
            if sender != self.partner:
                self._ack(sender, mavlink.MAV_MISSION_ERROR)
                return
            if self.transfer_seq != 0:  # busy, already receiving a later item
                self._text("WPM: REJ. CMD: Busy")
                self._ack(self.partner, mavlink.MAV_MISSION_ERROR)
                return
        else:
            self._text("WPM: IGN MISSION_COUNT: Busy")
            self._ack(sender, mavlink.MAV_MISSION_ERROR)
            return
        self._send_mission_request(self.transfer_seq)

    def handle_mission_item(self, msg: Message) -> None:
        self.int_mode = False  # "we should be using the float mode"
        self._item_both(msg)

    def handle_mission_item_int(self, msg: Message) -> None:
        self.int_mode = True
        self._item_both(msg)

    def _item_both(self, msg: Message) -> None:
        """handle_mission_item_both."""
        if not self._checked(msg):
            return
        if self._sender(msg) != self.partner:
            self._text("REJ. MIS ITEM: partner id mismatch")
            return
        if msg.mission_type != self.transfer_mission_type:
            self._ack(self.partner, mavlink.MAV_MISSION_ERROR)
            return
        if self.wpm == GETLIST:
            self.time_last_recv = self.now_ms
            if msg.seq != self.transfer_seq:
                return  # not the expected item: ignored
        elif self.wpm == IDLE:
            if self.transfer_seq == msg.seq + 1:  # the last item again: the ACK was lost
                self._ack(self.partner, mavlink.MAV_MISSION_ACCEPTED)
            else:
                self._text("IGN MISSION_ITEM: No transfer")
                self._ack(self.partner, mavlink.MAV_MISSION_ERROR)
            return
        else:
            self._text("IGN MISSION_ITEM: Busy")
            self._ack(self.partner, mavlink.MAV_MISSION_ERROR)
            return
        result, item = self.parse_mavlink_mission_item(msg)
        if item is None:
            self._text("IGN MISSION_ITEM: Invalid item")
            self._ack(self.partner, result)
            self.wpm, self.transfer_in_progress = IDLE, False
            return
        self.transfer[msg.seq] = item
        self.transfer_seq = msg.seq + 1
        if self.transfer_seq == self.transfer_count:  # the new mission becomes the active one
            self.mission = [self.transfer[k] for k in range(self.transfer_count)]
            self.current_seq = 0
            self.wpm = IDLE
            self._ack(self.partner, mavlink.MAV_MISSION_ACCEPTED)
            self.transfer_in_progress = False
        else:
            self._send_mission_request(self.transfer_seq)

    def handle_mission_request_list(self, msg: Message) -> None:
        """handle_mission_request_list."""
        if not self._checked(msg):
            return
        if self.transfer_seq == len(self.mission):  # maybe completed: the ACK may be lost
            self.wpm = IDLE
        same = (
            self.wpm == SENDLIST
            and msg.mission_type == self.transfer_mission_type
            and self._sender(msg) == self.partner
        )
        if self.wpm != IDLE and not same:
            self._text("Mission download request ignored, already active")
            return
        self.time_last_recv = self.now_ms
        self.wpm, self.transfer_mission_type = SENDLIST, msg.mission_type
        self.transfer_seq, self.transfer_count = 0, len(self.mission)
        self.partner = self._sender(msg)
        self.time_last_sent = self.now_ms
        self.send(
            mavlink.MAVLink_mission_count_message(
                self.partner[0], self.partner[1], self.transfer_count, msg.mission_type
            )
        )

    def handle_mission_request(self, msg: Message) -> None:
        self.int_mode = False  # "the request comes in the old float mode"
        self._request_both(msg)

    def handle_mission_request_int(self, msg: Message) -> None:
        self.int_mode = True
        self._request_both(msg)

    def _request_both(self, msg: Message) -> None:
        """handle_mission_request_both: in a download, only the next item or the one before;
        anything else ends the download with an error."""
        if not self._checked(msg):
            return
        if self._sender(msg) != self.partner:
            self._text("WPM: REJ. CMD: partner id mismatch")
            return
        if self.wpm == SENDLIST:
            if msg.mission_type != self.transfer_mission_type:
                return
            self.time_last_recv = self.now_ms
            if msg.seq == self.transfer_seq and self.transfer_seq < self.transfer_count:
                self.transfer_seq += 1
            elif msg.seq != self.transfer_seq - 1:
                self.wpm = IDLE
                self._ack(self.partner, mavlink.MAV_MISSION_ERROR)
                self._text("WPM: REJ. CMD: Req. WP was unexpected")
                return
            if msg.seq < len(self.mission):
                self._send_mission_item(msg.seq)
            else:
                self.wpm = IDLE
                self._ack(self.partner, mavlink.MAV_MISSION_ERROR)
        elif self.wpm != IDLE:  # idle: silently ignored
            self._text("WPM: REJ. CMD: Busy")

    def handle_mission_ack(self, msg: Message) -> None:
        """handle_mission_ack: ends a download; in an upload, UNSUPPORTED switches the int
        mode and asks again, OPERATION_CANCELLED gives up."""
        if not self._checked(msg):
            return
        if self._sender(msg) != self.partner:
            self._text("REJ. WP CMD: partner id mismatch")
            return
        if self.wpm == SENDLIST and msg.mission_type == self.transfer_mission_type:
            self.time_last_recv = self.now_ms
            self.wpm = IDLE
        elif self.wpm == GETLIST:
            if msg.type == mavlink.MAV_MISSION_UNSUPPORTED:
                self.int_mode = not self.int_mode
                self._send_mission_request(self.transfer_seq)
            elif msg.type == mavlink.MAV_MISSION_OPERATION_CANCELLED:
                self.wpm, self.transfer_in_progress = IDLE, False

    def handle_mission_clear_all(self, msg: Message) -> None:
        """handle_mission_clear_all: only when idle (busy: ignored, no answer)."""
        if not self._checked(msg):
            return
        if self.wpm != IDLE:
            self._text("WPM: IGN CLEAR CMD: Busy")
            return
        self.time_last_recv = self.now_ms
        self.mission, self.current_seq = [], 0
        self._ack(self._sender(msg), mavlink.MAV_MISSION_ACCEPTED)

    def update(self) -> None:
        """MavlinkMissionManager::send: the awaited item asked for again after 250 ms; any
        transfer silent for 5 s given up."""
        if (
            self.wpm == GETLIST
            and self.time_last_sent is not None
            and self.now_ms - self.time_last_sent > RETRY_TIMEOUT_MS
        ):
            self._send_mission_request(self.transfer_seq)
        elif (
            self.wpm != IDLE
            and self.time_last_recv is not None
            and self.now_ms - self.time_last_recv > PROTOCOL_TIMEOUT_MS
        ):
            self._text("Operation timeout")
            self.wpm, self.transfer_in_progress = IDLE, False
        elif self.wpm == IDLE:
            self.time_last_sent = self.time_last_recv = None

    def _telemetry(self) -> None:
        super()._telemetry()
        # send_mission_current, at its slow rate
        total = len(self.mission) if self.mission else 65535
        self.send(mavlink.MAVLink_mission_current_message(self.current_seq, total, 0, 0))

    # ---------------------------------------------------------------- items
    def parse_mavlink_mission_item(self, msg: Message) -> tuple[int, MissionItemS | None]:
        """parse_mavlink_mission_item."""
        is_int = msg.get_type() == "MISSION_ITEM_INT"
        p = [msg.param1, msg.param2, msg.param3, msg.param4]
        if msg.frame in _GLOBAL or (self.int_mode and msg.frame in _GLOBAL_INT):
            if msg.frame in _GLOBAL_INT:
                self.int_mode = True
            item = MissionItemS(msg.command, msg.frame, msg.autocontinue)
            if self.int_mode and is_int:
                item.lat, item.lon = float(msg.x) * 1e-7, float(msg.y) * 1e-7
            else:
                item.lat, item.lon = float(msg.x), float(msg.y)
            item.altitude = _f32(msg.z)
            item.altitude_is_relative = msg.frame in _RELATIVE
            yaw = _wrap_2pi(_radians(p[3]))
            if msg.command == mavlink.MAV_CMD_NAV_WAYPOINT:
                item.time_inside, item.acceptance_radius, item.yaw = _f32(p[0]), _f32(p[1]), yaw
            elif msg.command == mavlink.MAV_CMD_NAV_LOITER_UNLIM:
                item.loiter_radius, item.yaw = _f32(p[2]), yaw
            elif msg.command == mavlink.MAV_CMD_NAV_LAND:
                item.yaw, item.land_precision = yaw, _f32(p[1])
            elif msg.command == mavlink.MAV_CMD_NAV_TAKEOFF:
                item.yaw = yaw
            else:
                return mavlink.MAV_MISSION_UNSUPPORTED, None
            return mavlink.MAV_MISSION_ACCEPTED, item
        if msg.frame == mavlink.MAV_FRAME_MISSION:
            item = MissionItemS(msg.command, mavlink.MAV_FRAME_MISSION, msg.autocontinue)
            item.params = [_f32(v) for v in p] + [float(msg.x), float(msg.y), _f32(msg.z)]
            if msg.command not in _MISSION_FRAME_COMMANDS:
                return mavlink.MAV_MISSION_UNSUPPORTED, None
            return mavlink.MAV_MISSION_ACCEPTED, item
        return mavlink.MAV_MISSION_UNSUPPORTED_FRAME, None

    def _send_mission_item(self, seq: int) -> None:
        """send_mission_item: formatted as the current mode asks (format_mavlink_mission_item;
        its return value is not looked at, so a return to launch, which it does not list,
        still goes)."""
        self.time_last_sent = self.now_ms
        it = self.mission[seq]
        p = [0.0, 0.0, 0.0, 0.0]
        if it.frame == mavlink.MAV_FRAME_MISSION:
            frame, p = mavlink.MAV_FRAME_MISSION, it.params[:4]
            x, y, z = it.params[4], it.params[5], it.params[6]
            if self.int_mode:
                x, y = round(x), round(y)
        else:
            if self.int_mode:
                x, y = round(it.lat * 1e7), round(it.lon * 1e7)
                frame = _GLOBAL_INT[1] if it.altitude_is_relative else _GLOBAL_INT[0]
            else:
                x, y = _f32(it.lat), _f32(it.lon)
                frame = _GLOBAL[1] if it.altitude_is_relative else _GLOBAL[0]
            z = it.altitude
            if it.nav_cmd == mavlink.MAV_CMD_NAV_WAYPOINT:
                p = [it.time_inside, it.acceptance_radius, 0.0, _degrees(it.yaw)]
            elif it.nav_cmd == mavlink.MAV_CMD_NAV_LOITER_UNLIM:
                p = [0.0, 0.0, it.loiter_radius, _degrees(it.yaw)]
            elif it.nav_cmd == mavlink.MAV_CMD_NAV_LAND:
                p = [0.0, it.land_precision, 0.0, _degrees(it.yaw)]
            elif it.nav_cmd == mavlink.MAV_CMD_NAV_TAKEOFF:
                p = [0.0, 0.0, 0.0, _degrees(it.yaw)]
        fields = {
            "target_system": self.partner[0],
            "target_component": self.partner[1],
            "seq": seq,
            "frame": frame,
            "command": it.nav_cmd,
            "current": int(self.current_seq == seq),
            "autocontinue": it.autocontinue,
            "param1": p[0],
            "param2": p[1],
            "param3": p[2],
            "param4": p[3],
            "x": x,
            "y": y,
            "z": z,
            "mission_type": self.transfer_mission_type,
        }
        kind = (
            mavlink.MAVLink_mission_item_int_message
            if self.int_mode
            else mavlink.MAVLink_mission_item_message
        )
        self.send(kind(**fields))
