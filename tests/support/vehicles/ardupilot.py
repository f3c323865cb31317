"""A scripted ArduCopter: its mission protocol and mission store, written function by function
from ArduPilot's source (ArduPilot/ardupilot), each behaviour naming what it follows:

- libraries/GCS_MAVLink/MissionItemProtocol.cpp (``handle_mission_count``,
  ``handle_mission_item``, ``handle_mission_request_list``, ``handle_mission_request_int``,
  ``handle_mission_request``, ``handle_mission_clear_all``, ``queued_request_send``,
  ``update``; the 8 s ``upload_timeout_ms`` of MissionItemProtocol.h);
- libraries/GCS_MAVLink/MissionItemProtocol_Waypoints.cpp (``get_item``, ``append_item``,
  ``replace_item``, ``truncate``);
- libraries/GCS_MAVLink/GCS_Common.cpp (``handle_mission_item``: MISSION_ITEM converted, an item
  outside a transfer refused) and MAVLink_routing.cpp (``check_and_forward``: what is processed);
- libraries/AP_Mission/AP_Mission.cpp (``mavlink_int_to_mission_cmd``,
  ``mission_cmd_to_mavlink_int``, ``convert_MISSION_ITEM_to_MISSION_ITEM_INT``,
  ``convert_MISSION_ITEM_INT_to_MISSION_ITEM``, ``sanity_check_params``,
  ``read_cmd_from_storage``, ``stored_in_location``, ``clear``, ``truncate``, ``add_cmd``);
- libraries/AP_Terrain (``ap_terrain``: the terrain it asks the ground station for);
- libraries/GCS_MAVLink/GCS_Param.cpp (``handle_param_request_read``, ``param_io_timer``) and
  ArduCopter/GCS_Mavlink.cpp (``capabilities``).

C's conversions are reproduced: a float parameter stored in a ``uint16_t`` is truncated (a 2.5 s
hold is kept as 2), an altitude in ``int32_t`` centimetres is ``z * 100.0f`` truncated, a
MISSION_ITEM's degrees are multiplied by ``1.0e7f`` in float32. Only the commands a gpso mission
uses are modelled (waypoint, loiter, land, take-off, return to launch, speed change, delay); the
real firmware takes many more, this one answers them MAV_MISSION_UNSUPPORTED. Fence and rally
transfers are not modelled either (answered unsupported).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from pymavlink.dialects.v20 import common as mavlink

from gpso.vehicle.link import Message, Vehicle
from tests.support.vehicles.ap_terrain import ApTerrain
from tests.support.vehicles.autopilot import MISSION, Param, ScriptedAutopilot, State

WP = mavlink.MAV_CMD_NAV_WAYPOINT
LOITER_UNLIM = mavlink.MAV_CMD_NAV_LOITER_UNLIM
RTL = mavlink.MAV_CMD_NAV_RETURN_TO_LAUNCH
LAND = mavlink.MAV_CMD_NAV_LAND
TAKEOFF = mavlink.MAV_CMD_NAV_TAKEOFF
CHANGE_SPEED = mavlink.MAV_CMD_DO_CHANGE_SPEED
NAV_DELAY = mavlink.MAV_CMD_NAV_DELAY
#: AP_Mission::stored_in_location, for the modelled commands.
STORED_IN_LOCATION = frozenset({WP, LOITER_UNLIM, LAND, TAKEOFF})
#: AP_Common/Location.h LOCATION_ALT_MAX_M.
LOCATION_ALT_MAX_M = 83000
#: AP_MISSION_CMD_INDEX_NONE: no nav command running.
CMD_INDEX_NONE = 65535


def _f32(x: float) -> np.float32:
    return np.float32(x)


def _uint16(x: float) -> int:
    """C's float → uint16_t: truncated toward zero (wrapping, as the hardware does, above)."""
    return int(np.trunc(np.float32(x))) & 0xFFFF if bool(np.isfinite(x)) else 0


def _uint8(x: float) -> int:
    return int(np.trunc(np.float32(x))) & 0xFF if bool(np.isfinite(x)) else 0


def _int8(x: float) -> int:
    """C's float → int8_t (truncated, wrapping)."""
    v = _uint8(x)
    return v - 256 if v > 127 else v


@dataclass
class Location:
    """AP_Mission's PackedLocation: lat/lng in 1e-7°, alt in cm (24-bit), its flags."""

    lat: int
    lng: int
    alt_cm: int
    relative_alt: bool = False
    terrain_alt: bool = False
    loiter_ccw: bool = False


@dataclass
class Command:
    """AP_Mission::Mission_Command, for the modelled commands."""

    index: int
    id: int
    p1: int = 0
    location: Location | None = None
    #: DO_CHANGE_SPEED's Change_Speed_Command: speed_type (uint8), target_ms, throttle_pct.
    speed: tuple[int, float, float] | None = None
    #: NAV_DELAY's Nav_Delay_Command: seconds (float), hour_utc, min_utc, sec_utc (int8_t).
    delay: tuple[float, int, int, int] | None = None


class ArduCopter(ScriptedAutopilot):
    """One ArduCopter (a ``Peer``). ``commands`` is its mission storage (index → Command) and
    ``total`` its MIS_TOTAL; slot 0 is always read as its home."""

    AUTOPILOT = mavlink.MAV_AUTOPILOT_ARDUPILOTMEGA
    #: ArduCopter/GCS_Mavlink.cpp ``GCS_MAVLINK_Copter::capabilities`` with GCS_Common's base
    #: (MAVLink 2, C-cast parameters, FTP, fence, rally); TERRAIN when terrain is enabled.
    CAPABILITIES = (
        mavlink.MAV_PROTOCOL_CAPABILITY_MISSION_FLOAT
        | mavlink.MAV_PROTOCOL_CAPABILITY_MISSION_INT
        | mavlink.MAV_PROTOCOL_CAPABILITY_COMMAND_INT
        | mavlink.MAV_PROTOCOL_CAPABILITY_SET_POSITION_TARGET_LOCAL_NED
        | mavlink.MAV_PROTOCOL_CAPABILITY_SET_POSITION_TARGET_GLOBAL_INT
        | mavlink.MAV_PROTOCOL_CAPABILITY_FLIGHT_TERMINATION
        | mavlink.MAV_PROTOCOL_CAPABILITY_SET_ATTITUDE_TARGET
        | mavlink.MAV_PROTOCOL_CAPABILITY_MAVLINK2
        | mavlink.MAV_PROTOCOL_CAPABILITY_PARAM_ENCODE_C_CAST
        | mavlink.MAV_PROTOCOL_CAPABILITY_FTP
        | mavlink.MAV_PROTOCOL_CAPABILITY_MISSION_FENCE
        | mavlink.MAV_PROTOCOL_CAPABILITY_MISSION_RALLY
    )
    #: MissionItemProtocol.h: an upload silent this long is cancelled.
    UPLOAD_TIMEOUT_MS = 8000
    #: MissionItemProtocol::update: the awaited item is asked for again after this (ms).
    RESEND_MS = 1000

    def __init__(
        self, vehicle: Vehicle, state: State | None = None, *, capacity: int = 700
    ) -> None:
        super().__init__(vehicle, state)
        self.capacity = capacity  # AP_Mission::num_commands_max
        self.commands: dict[int, Command] = {}
        self.total = 0
        # MissionItemProtocol's transfer state
        self.receiving = False
        self.request_i = self.request_last = 0
        self.dest: tuple[int, int] = (0, 0)
        self.timelast_receive_ms = self.timelast_request_ms = 0
        #: AP_Mission's running nav command (none: the mission does not run here).
        self.current_nav_index = CMD_INDEX_NONE
        #: Every MISSION_ACK it sent: (result, to system, to component).
        self.acks: list[tuple[int, int, int]] = []
        #: AP_Terrain, where the vehicle is.
        self.terrain = ApTerrain(
            self.send,
            lambda: self.now_ms,
            lambda: self.position()[:2],
            spacing=int(self.state.params["TERRAIN_SPACING"].value),
        )

    def default_params(self) -> dict[str, Param]:
        """AC_WPNav.cpp's defaults (cm, cm/s, cm/s²), Copter's RTL_ALT (cm), AP_Terrain's
        TERRAIN_ENABLE."""
        i32, i8 = mavlink.MAV_PARAM_TYPE_INT32, mavlink.MAV_PARAM_TYPE_INT8
        return {
            "WPNAV_SPEED": Param(1000.0),
            "WPNAV_ACCEL": Param(250.0),
            "WPNAV_RADIUS": Param(200.0),
            "WPNAV_SPEED_UP": Param(250.0),
            "WPNAV_SPEED_DN": Param(150.0),
            "RTL_ALT": Param(1500.0, i32),
            "TERRAIN_ENABLE": Param(1.0, i8),
            "TERRAIN_SPACING": Param(100.0, mavlink.MAV_PARAM_TYPE_INT16),
        }

    @property
    def terrain_enabled(self) -> bool:
        return self.state.params["TERRAIN_ENABLE"].value > 0

    def _telemetry(self) -> None:
        super()._telemetry()
        if self.terrain_enabled:  # GCS_Common.cpp MSG_TERRAIN: AP_Terrain::send_request
            self.terrain.send_request()

    def handle_terrain_data(self, msg: Message) -> None:
        """GCS_Common.cpp ``handle_message`` → AP_Terrain::handle_data."""
        if self.terrain_enabled:
            self.terrain.handle_terrain_data(msg)

    def handle_terrain_check(self, msg: Message) -> None:
        """AP_Terrain::handle_terrain_check (a disabled library answers no terrain: spacing 0)."""
        if self.terrain_enabled:
            self.terrain.handle_terrain_check(msg)
        else:
            self.send(mavlink.MAVLink_terrain_report_message(msg.lat, msg.lon, 0, 0.0, 0.0, 0, 0))

    def autopilot_version(self) -> Message:
        msg = super().autopilot_version()
        if self.terrain_enabled:
            msg.capabilities |= mavlink.MAV_PROTOCOL_CAPABILITY_TERRAIN
        return msg

    # ---------------------------------------------------------------- routing
    def for_me(self, msg: Message) -> bool:
        """MAVLink_routing.cpp ``check_and_forward``: processed when the target system is 0 or
        ours (or absent) and the target component 0 or ours (or absent); a message for another
        component of this system is processed here too when no route to it is known (1e) —
        with a gimbal on board its route is known, so it is not."""
        if (msg.get_srcSystem(), msg.get_srcComponent()) == (self.sysid, self.COMPONENT):
            return True  # a loopback of its own message
        system = getattr(msg, "target_system", -1)
        component = getattr(msg, "target_component", -1)
        if system not in (-1, 0, self.sysid):
            return False
        known = {mavlink.MAV_COMP_ID_GIMBAL} if self.state.gimbal else set()
        return component in (-1, 0, self.COMPONENT) or component not in known

    # ---------------------------------------------------------------- commands and parameters
    def handle_command_long(self, msg: Message) -> None:
        """GCS_Common.cpp ``handle_command_request_message``: the message is queued, the
        command ACCEPTED (HOME_POSITION is only sent once home is set: ``send_home_position``)."""
        if msg.command != mavlink.MAV_CMD_REQUEST_MESSAGE:
            return
        wanted = int(msg.param1)
        if wanted == mavlink.MAVLINK_MSG_ID_AUTOPILOT_VERSION:
            self.send(self.autopilot_version())
        elif wanted == mavlink.MAVLINK_MSG_ID_HOME_POSITION:
            if self.home_set:
                self.send(self.home_position())
        else:
            self._command_ack(msg, mavlink.MAV_RESULT_FAILED)
            return
        self._command_ack(msg, mavlink.MAV_RESULT_ACCEPTED)

    def _command_ack(self, msg: Message, result: int) -> None:
        self.send(
            mavlink.MAVLink_command_ack_message(
                msg.command, result, 0, 0, msg.get_srcSystem(), msg.get_srcComponent()
            )
        )

    def handle_param_request_read(self, msg: Message) -> None:
        """GCS_Param.cpp: queued, answered by name by ``param_io_timer`` (every type as a
        C-cast float); an unknown name gets no answer."""
        name = msg.param_id if isinstance(msg.param_id, str) else msg.param_id.decode()
        if (reply := self.param_reply(name.rstrip("\x00"))) is not None:
            self.send(reply)

    # ---------------------------------------------------------------- MissionItemProtocol
    def _ack(self, result: int, to: tuple[int, int]) -> None:
        """MissionItemProtocol::send_mission_ack."""
        self.acks.append((result, *to))
        self.send(mavlink.MAVLink_mission_ack_message(to[0], to[1], result, MISSION))

    @staticmethod
    def _sender(msg: Message) -> tuple[int, int]:
        return msg.get_srcSystem(), msg.get_srcComponent()

    def handle_mission_count(self, msg: Message) -> None:
        """MissionItemProtocol::handle_mission_count."""
        if msg.mission_type != MISSION:
            self._ack(mavlink.MAV_MISSION_UNSUPPORTED, self._sender(msg))  # not modelled
            return
        if self.receiving and self._sender(msg) != self.dest:
            self._ack(mavlink.MAV_MISSION_DENIED, self._sender(msg))  # someone else uploads
            return
        if msg.count > self.capacity:
            self._ack(mavlink.MAV_MISSION_NO_SPACE, self._sender(msg))
            return
        if self.total > msg.count:  # MissionItemProtocol_Waypoints::truncate
            self.total = msg.count
        if msg.count == 0:
            self._ack(mavlink.MAV_MISSION_ACCEPTED, self._sender(msg))  # transfer_is_complete
            return
        # init_send_requests
        self.timelast_receive_ms = self.timelast_request_ms = self.now_ms
        self.receiving, self.request_i, self.request_last = True, 0, msg.count - 1
        self.dest = self._sender(msg)
        self._queued_request_send()

    def _queued_request_send(self) -> None:
        """MissionItemProtocol::queued_request_send: the non-INT MISSION_REQUEST."""
        if not self.receiving or self.request_i > self.request_last:
            return
        self.send(
            mavlink.MAVLink_mission_request_message(
                self.dest[0], self.dest[1], self.request_i, MISSION
            )
        )
        self.timelast_request_ms = self.now_ms

    def handle_mission_item(self, msg: Message) -> None:
        """GCS_Common.cpp ``handle_mission_item``: a MISSION_ITEM converted to the INT form
        (``convert_MISSION_ITEM_to_MISSION_ITEM_INT``), then as a MISSION_ITEM_INT."""
        x, y = _f32(msg.x), _f32(msg.y)
        if abs(x) > 90:
            self._ack(mavlink.MAV_MISSION_INVALID_PARAM5_X, self._sender(msg))
            return
        if abs(y) > 180:
            self._ack(mavlink.MAV_MISSION_INVALID_PARAM6_Y, self._sender(msg))
            return
        # mav_cmd.x = packet.x * 1.0e7f: a float32 product, truncated into an int32
        item = _Item.of(msg, int(x * np.float32(1.0e7)), int(y * np.float32(1.0e7)))
        self._take_item(msg, item)

    def handle_mission_item_int(self, msg: Message) -> None:
        self._take_item(msg, _Item.of(msg, int(msg.x), int(msg.y)))

    def _take_item(self, msg: Message, item: _Item) -> None:
        """GCS_Common.cpp ``handle_mission_item`` then MissionItemProtocol::handle_mission_item."""
        sender = self._sender(msg)
        if item.mission_type != MISSION:
            self._ack(mavlink.MAV_MISSION_UNSUPPORTED, sender)
            return
        if not self.receiving:
            self._ack(mavlink.MAV_MISSION_ERROR, sender)
            return
        if item.seq != self.request_i:
            self._ack(mavlink.MAV_MISSION_INVALID_SEQUENCE, sender)
            return
        if sender != self.dest:
            self._ack(mavlink.MAV_MISSION_DENIED, sender)
            return
        result, cmd = mavlink_int_to_mission_cmd(item)
        if cmd is not None:
            if item.seq < self.total:  # replace_item
                self.commands[item.seq] = cmd
            elif item.seq == self.total and self.total < self.capacity:  # append_item: add_cmd
                self.commands[item.seq] = cmd
                self.total += 1
            else:
                result = mavlink.MAV_MISSION_ERROR
        if result != mavlink.MAV_MISSION_ACCEPTED:
            self._ack(result, sender)
            self.receiving = False
            return
        self.timelast_receive_ms = self.now_ms
        self.request_i += 1
        if self.request_i > self.request_last:  # transfer_is_complete
            self._ack(mavlink.MAV_MISSION_ACCEPTED, sender)
            self.receiving = False
            return
        self._queued_request_send()

    def handle_mission_request_list(self, msg: Message) -> None:
        """MissionItemProtocol::handle_mission_request_list."""
        if self.receiving:
            self._ack(mavlink.MAV_MISSION_DENIED, self._sender(msg))
            return
        self.send(mavlink.MAVLink_mission_count_message(*self._sender(msg), self.total, MISSION))

    def handle_mission_request_int(self, msg: Message) -> None:
        """MissionItemProtocol::handle_mission_request_int."""
        if self.receiving:
            self._ack(mavlink.MAV_MISSION_DENIED, self._sender(msg))
            return
        result, item = self._get_item(msg)
        if item is None:
            self._ack(result, self._sender(msg))
            return
        self.send(item.int_message(*self._sender(msg)))

    def handle_mission_request(self, msg: Message) -> None:
        """MissionItemProtocol::handle_mission_request: the item as for MISSION_REQUEST_INT,
        converted to a float MISSION_ITEM (``convert_MISSION_ITEM_INT_to_MISSION_ITEM``:
        ``x * 1.0e-7f`` in float32)."""
        result, item = self._get_item(msg)
        if item is None:
            self._ack(result, self._sender(msg))
            return
        self.send(item.float_message(*self._sender(msg)))

    def _get_item(self, msg: Message) -> tuple[int, _Item | None]:
        """MissionItemProtocol_Waypoints::get_item: slot 0 is always readable (home); beyond the
        mission the ground station is told its size and gets an error."""
        seq = msg.seq
        if seq != 0 and seq >= self.total:
            self.send(
                mavlink.MAVLink_mission_count_message(*self._sender(msg), self.total, MISSION)
            )
            return mavlink.MAV_MISSION_ERROR, None
        cmd = self._read_cmd_from_storage(seq)
        item = mission_cmd_to_mavlink_int(cmd) if cmd is not None else None
        if item is None:
            return mavlink.MAV_MISSION_ERROR, None
        # get_item compares the command's *id* with the running nav command's index
        item.current = int(cmd is not None and cmd.id == self.current_nav_index)
        item.seq, item.mission_type = seq, msg.mission_type
        return mavlink.MAV_MISSION_ACCEPTED, item

    def _read_cmd_from_storage(self, index: int) -> Command | None:
        """AP_Mission::read_cmd_from_storage: index 0 is home (a waypoint at AHRS home)."""
        if index == 0:
            lat, lon, alt = self.state.home
            home = Location(round(lat * 1e7), round(lon * 1e7), round(alt * 100))
            return Command(0, WP, 0, home)
        if index >= self.total:
            return None
        return self.commands.get(index)

    def handle_mission_clear_all(self, msg: Message) -> None:
        """MissionItemProtocol::handle_mission_clear_all: refused while receiving, and by
        AP_Mission::clear while the mission runs."""
        if self.receiving or self.state.running:
            self._ack(mavlink.MAV_MISSION_ERROR, self._sender(msg))
            return
        self.total = 0
        self._ack(mavlink.MAV_MISSION_ACCEPTED, self._sender(msg))

    def update(self) -> None:
        """MissionItemProtocol::update: a silent upload cancelled after 8 s, the awaited item
        asked for again every second."""
        if not self.receiving:
            return
        if self.now_ms - self.timelast_receive_ms > self.UPLOAD_TIMEOUT_MS:
            self.receiving = False
            self._ack(mavlink.MAV_MISSION_OPERATION_CANCELLED, self.dest)
            return
        if self.now_ms - self.timelast_request_ms > self.RESEND_MS:
            self._queued_request_send()

    # ---------------------------------------------------------------- what it holds
    @property
    def stored(self) -> list[_Item]:
        """The mission as it would be read back, item by item (slot 0: its home)."""
        items = []
        for seq in range(self.total):
            cmd = self._read_cmd_from_storage(seq)
            item = mission_cmd_to_mavlink_int(cmd) if cmd is not None else None
            if item is not None:
                item.seq = seq
                items.append(item)
        return items


@dataclass
class _Item:
    """mavlink_mission_item_int_t, as the firmware fills it (x, y in 1e-7°; z float32)."""

    seq: int
    frame: int
    command: int
    current: int
    autocontinue: int
    param1: float
    param2: float
    param3: float
    param4: float
    x: int
    y: int
    z: float
    mission_type: int = MISSION

    @classmethod
    def of(cls, msg: Message, x: int, y: int) -> _Item:
        return cls(
            msg.seq,
            msg.frame,
            msg.command,
            msg.current,
            msg.autocontinue,
            msg.param1,
            msg.param2,
            msg.param3,
            msg.param4,
            x,
            y,
            msg.z,
            msg.mission_type,
        )

    def _fields(self, system: int, component: int) -> dict[str, object]:
        return {
            "target_system": system,
            "target_component": component,
            "seq": self.seq,
            "frame": self.frame,
            "command": self.command,
            "current": self.current,
            "autocontinue": self.autocontinue,
            "param1": self.param1,
            "param2": self.param2,
            "param3": self.param3,
            "param4": self.param4,
            "z": self.z,
            "mission_type": self.mission_type,
        }

    def int_message(self, system: int, component: int) -> Message:
        return mavlink.MAVLink_mission_item_int_message(
            x=self.x, y=self.y, **self._fields(system, component)
        )

    def float_message(self, system: int, component: int) -> Message:
        x = float(np.float32(self.x) * np.float32(1.0e-7))
        y = float(np.float32(self.y) * np.float32(1.0e-7))
        return mavlink.MAVLink_mission_item_message(x=x, y=y, **self._fields(system, component))


def sanity_check_params(item: _Item) -> int:
    """AP_Mission::sanity_check_params: NaN only in param4 of a waypoint, a landing or a
    take-off (params 3 and 4 of a VTOL landing); infinity nowhere."""
    nan_ok = {WP: {4}, LAND: {4}, TAKEOFF: {4}, mavlink.MAV_CMD_NAV_VTOL_TAKEOFF: {4}}.get(
        item.command, set()
    )
    if item.command == mavlink.MAV_CMD_NAV_VTOL_LAND:
        nan_ok = {3, 4}
    codes = (
        mavlink.MAV_MISSION_INVALID_PARAM1,
        mavlink.MAV_MISSION_INVALID_PARAM2,
        mavlink.MAV_MISSION_INVALID_PARAM3,
        mavlink.MAV_MISSION_INVALID_PARAM4,
    )
    for k, code in enumerate(codes, start=1):
        v = getattr(item, f"param{k}")
        if np.isinf(v) or (np.isnan(v) and k not in nan_ok):
            return int(code)
    return int(mavlink.MAV_MISSION_ACCEPTED)


def mavlink_int_to_mission_cmd(item: _Item) -> tuple[int, Command | None]:
    """AP_Mission::mavlink_int_to_mission_cmd (ArduCopter's branches)."""
    if (check := sanity_check_params(item)) != mavlink.MAV_MISSION_ACCEPTED:
        return check, None
    cmd = Command(item.seq, item.command)
    loiter_ccw = False
    if item.command == 0:
        return mavlink.MAV_MISSION_INVALID, None
    if item.command == WP:
        cmd.p1 = _uint16(item.param1)  # delay at the waypoint, whole seconds
    elif item.command == LOITER_UNLIM:
        cmd.p1 = _uint16(abs(item.param3))
        loiter_ccw = item.param3 < 0
    elif item.command == RTL:
        pass
    elif item.command == LAND:
        cmd.p1 = _uint16(item.param1)
        loiter_ccw = bool(item.param4 <= -np.finfo(np.float32).eps)  # is_negative (NaN: no)
    elif item.command == TAKEOFF:
        cmd.p1 = _uint16(item.param1)
    elif item.command == CHANGE_SPEED:
        cmd.speed = (_uint8(item.param1), float(_f32(item.param2)), float(_f32(item.param3)))
    elif item.command == NAV_DELAY:
        cmd.delay = (
            float(_f32(item.param1)),
            _int8(item.param2),
            _int8(item.param3),
            _int8(item.param4),
        )
    else:
        return mavlink.MAV_MISSION_UNSUPPORTED, None
    if item.command in STORED_IN_LOCATION:
        if not -900000000 <= item.x <= 900000000:  # check_lat
            return mavlink.MAV_MISSION_INVALID_PARAM5_X, None
        if not -1800000000 <= item.y <= 1800000000:  # check_lng
            return mavlink.MAV_MISSION_INVALID_PARAM6_Y, None
        if np.isnan(item.z) or abs(item.z) >= LOCATION_ALT_MAX_M:
            return mavlink.MAV_MISSION_INVALID_PARAM7, None
        alt_cm = int(_f32(item.z) * np.float32(100.0))  # packet.z * 100.0f, truncated
        loc = Location(item.x, item.y, alt_cm, loiter_ccw=loiter_ccw)
        if item.frame in (
            mavlink.MAV_FRAME_MISSION,
            mavlink.MAV_FRAME_GLOBAL,
            mavlink.MAV_FRAME_GLOBAL_INT,
        ):
            loc.relative_alt = False
        elif item.frame in (
            mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT,
            mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT,
        ):
            loc.relative_alt = True
        elif item.frame in (
            mavlink.MAV_FRAME_GLOBAL_TERRAIN_ALT,
            mavlink.MAV_FRAME_GLOBAL_TERRAIN_ALT_INT,
        ):  # AP_TERRAIN_AVAILABLE in a Copter build
            loc.relative_alt = loc.terrain_alt = True
        else:
            return mavlink.MAV_MISSION_UNSUPPORTED_FRAME, None
        cmd.location = loc
    return mavlink.MAV_MISSION_ACCEPTED, cmd


def mission_cmd_to_mavlink_int(cmd: Command) -> _Item | None:
    """AP_Mission::mission_cmd_to_mavlink_int (ArduCopter's branches): the plain frames (3, 0,
    10), the altitude ``alt / 100.0f``, autocontinue 1; a command without a location in frame 0
    (the packet is zero-initialised)."""
    p = [0.0, 0.0, 0.0, 0.0]
    if cmd.id == WP:
        p[0] = float(cmd.p1)
    elif cmd.id == LOITER_UNLIM:
        p[2] = float(cmd.p1) * (-1 if cmd.location and cmd.location.loiter_ccw else 1)
    elif cmd.id == LAND:
        p[0] = float(cmd.p1)
        p[3] = -1.0 if cmd.location and cmd.location.loiter_ccw else 1.0
    elif cmd.id == TAKEOFF:
        p[0] = float(cmd.p1)
    elif cmd.id == CHANGE_SPEED and cmd.speed is not None:
        p[:3] = [float(cmd.speed[0]), cmd.speed[1], cmd.speed[2]]
    elif cmd.id == NAV_DELAY and cmd.delay is not None:
        p = [cmd.delay[0], float(cmd.delay[1]), float(cmd.delay[2]), float(cmd.delay[3])]
    elif cmd.id != RTL:
        return None
    x = y = 0
    z = 0.0
    frame = mavlink.MAV_FRAME_GLOBAL
    if cmd.id in STORED_IN_LOCATION and cmd.location is not None:
        loc = cmd.location
        x, y = loc.lat, loc.lng
        z = float(np.float32(loc.alt_cm) / np.float32(100.0))
        frame = mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT if loc.relative_alt else frame
        if loc.terrain_alt:
            if not loc.relative_alt:
                return None  # never returns a non-relative terrain item
            z = float(np.float32(loc.alt_cm) * np.float32(0.01))
            frame = mavlink.MAV_FRAME_GLOBAL_TERRAIN_ALT
    return _Item(0, frame, cmd.id, 0, 1, p[0], p[1], p[2], p[3], x, y, z)
