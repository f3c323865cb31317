"""What the scripted ArduCopter (ardupilot.py) and PX4 (px4.py) share: a ``Peer`` of
``gpso.vehicle.link.MemoryLink`` (and of a real UDP socket, links.py) with its own clock, its
telemetry, its parameters and the two commands a ground station sends before an upload.

Each firmware decides what is addressed to it (``for_me``), how its parameters are encoded and
what its AUTOPILOT_VERSION says; the mission protocol is each firmware's own (the subclasses).
Every message goes through pymavlink's encoder and decoder (``Codec``): fields are what the wire
makes of them (float32, int32), as on a radio.

The clock: ``advance(ms)`` lets time pass in 50 ms steps, calling ``update`` (the firmware's
periodic work: re-requests, timeouts) at each and sending the 1 Hz telemetry; ``tick`` (what a
``MemoryLink`` calls when the ground station finds nothing to read) is one second.
"""

from __future__ import annotations

import struct
import threading
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass, field

from pymavlink.dialects.v20 import common as mavlink

from gpso.vehicle.link import Codec, Message, Vehicle

MISSION = mavlink.MAV_MISSION_TYPE_MISSION
#: Where the scripted vehicles' home is: lat, lon (degrees), altitude AMSL (m).
HOME = (-10.4907, 105.6312, 190.0)
#: One step of the vehicles' clock (ms).
STEP_MS = 50


@dataclass
class Param:
    """One parameter as the firmware keeps it: its value and MAV_PARAM_TYPE."""

    value: float
    kind: int = mavlink.MAV_PARAM_TYPE_REAL32


@dataclass
class State:
    """What the vehicle is doing, set by a test: armed, running its mission (ArduPilot's
    MISSION_RUNNING: in AUTO), its GPS and when its home is set (ms on its clock)."""

    armed: bool = False
    running: bool = False
    satellites: int = 12
    home_at_ms: int = 0
    #: Where it stands on the ground and its home: lat, lon (degrees), altitude AMSL (m).
    home: tuple[float, float, float] = HOME
    #: A second component on the same system (a gimbal), with its own heartbeat.
    gimbal: bool = False
    params: dict[str, Param] = field(default_factory=dict)


class ScriptedAutopilot:
    """The common part of a scripted autopilot; ``stored`` and the mission protocol are the
    subclass's."""

    AUTOPILOT: int
    CAPABILITIES: int
    COMPONENT = mavlink.MAV_COMP_ID_AUTOPILOT1

    def __init__(self, vehicle: Vehicle, state: State | None = None) -> None:
        self.vehicle = vehicle
        self.state = state or State()
        self.state.params = {**self.default_params(), **self.state.params}
        self.sysid = vehicle.system_id
        self.codec = Codec(self.sysid, self.COMPONENT)
        self.gimbal_codec = Codec(self.sysid, mavlink.MAV_COMP_ID_GIMBAL)
        self.now_ms = 0
        self._next_telemetry_ms = 0
        self._out: deque[tuple[Codec, Message]] = deque()
        self.lock = threading.RLock()
        #: Every message it handled, by type (what the tests count).
        self.received: list[str] = []

    # ---------------------------------------------------------------- the Peer of a MemoryLink
    def receive(self, data: bytes) -> None:
        """The ground station's bytes: each message that is for this autopilot is handled."""
        for msg in self.codec.unpack(data):
            self.handle(msg)

    def frames(self) -> list[bytes]:
        """What it has to send, one packed MAVLink frame per message."""
        with self.lock:
            out = [codec.pack(msg) for codec, msg in self._out]
            self._out.clear()
            return out

    def transmit(self) -> bytes:
        return b"".join(self.frames())

    def tick(self) -> None:
        """One second of its time passes."""
        self.advance(1000)

    def advance(self, ms: int) -> None:
        """``ms`` of its time pass, in steps of ``STEP_MS``: the firmware's periodic work at each,
        the telemetry once a second."""
        with self.lock:
            for _ in range(max(1, ms // STEP_MS)):
                self.now_ms += STEP_MS
                self.update()
                if self.now_ms >= self._next_telemetry_ms:
                    self._telemetry()

    def handle(self, msg: Message) -> None:
        with self.lock:
            if msg.get_type() == "BAD_DATA" or not self.for_me(msg):
                return
            self.received.append(msg.get_type())
            handler: Callable[[Message], None] | None = getattr(
                self, f"handle_{msg.get_type().lower()}", None
            )
            if handler is not None:
                handler(msg)

    # ---------------------------------------------------------------- for the subclasses
    def send(self, msg: Message) -> None:
        self._out.append((self.codec, msg))

    def for_me(self, msg: Message) -> bool:
        raise NotImplementedError

    def update(self) -> None:
        """The firmware's periodic work (re-requests, timeouts)."""

    def default_params(self) -> dict[str, Param]:
        return {}

    def param_value(self, name: str, p: Param) -> float:
        """PARAM_VALUE's float for ``p`` (the firmware's encoding of integer parameters)."""
        return p.value

    @property
    def home_set(self) -> bool:
        return self.now_ms >= self.state.home_at_ms

    # ---------------------------------------------------------------- telemetry
    def heartbeat(self) -> Message:
        armed = mavlink.MAV_MODE_FLAG_SAFETY_ARMED if self.state.armed else 0
        status = mavlink.MAV_STATE_ACTIVE if self.state.armed else mavlink.MAV_STATE_STANDBY
        return mavlink.MAVLink_heartbeat_message(
            mavlink.MAV_TYPE_QUADROTOR,
            self.AUTOPILOT,
            mavlink.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED | armed,
            0,
            status,
            3,
        )

    def _telemetry(self) -> None:
        self._next_telemetry_ms = self.now_ms + 1000
        self.send(self.heartbeat())
        if self.state.gimbal:  # a gimbal reports itself armed when its motors are on
            gimbal = mavlink.MAVLink_heartbeat_message(
                mavlink.MAV_TYPE_GIMBAL,
                mavlink.MAV_AUTOPILOT_INVALID,
                mavlink.MAV_MODE_FLAG_SAFETY_ARMED,
                0,
                mavlink.MAV_STATE_ACTIVE,
                3,
            )
            self._out.append((self.gimbal_codec, gimbal))
        sats = self.state.satellites
        fix = mavlink.GPS_FIX_TYPE_3D_FIX if sats >= 6 else mavlink.GPS_FIX_TYPE_NO_FIX
        lat, lon, alt = self.position()
        self.send(mavlink.MAVLink_gps_raw_int_message(0, fix, lat, lon, alt, 80, 120, 0, 0, sats))
        self.send(mavlink.MAVLink_sys_status_message(0, 0, 0, 0, 15800, 120, 87, 0, 0, 0, 0, 0, 0))

    def position(self) -> tuple[int, int, int]:
        """Where it is: lat, lon (1e-7°), altitude AMSL (mm); on the ground at home unless it
        flies (``copter_flight``)."""
        lat, lon, alt = self.state.home
        return round(lat * 1e7), round(lon * 1e7), round(alt * 1000)

    def home_position(self) -> Message:
        lat, lon, alt = self.state.home
        return mavlink.MAVLink_home_position_message(
            latitude=round(lat * 1e7),
            longitude=round(lon * 1e7),
            altitude=round(alt * 1000),
            x=0,
            y=0,
            z=0,
            q=[1, 0, 0, 0],
            approach_x=0,
            approach_y=0,
            approach_z=0,
        )

    def autopilot_version(self) -> Message:
        return mavlink.MAVLink_autopilot_version_message(
            capabilities=self.CAPABILITIES,
            flight_sw_version=0x04050600,
            middleware_sw_version=0,
            os_sw_version=0,
            board_version=0,
            flight_custom_version=[0] * 8,
            middleware_custom_version=[0] * 8,
            os_custom_version=[0] * 8,
            vendor_id=0,
            product_id=0,
            uid=self.sysid,
        )

    def param_reply(self, name: str) -> Message | None:
        """PARAM_VALUE for a PARAM_REQUEST_READ by name, or None for a name it does not have
        (neither firmware answers those: GCS_Param.cpp ``param_io_timer``; PX4
        mavlink_parameters.cpp, PARAM_REQUEST_READ)."""
        p = self.state.params.get(name)
        if p is None:
            return None
        names = sorted(self.state.params)
        # param_index: the request's -1 ("by name"), as the uint16_t it is on the wire
        return mavlink.MAVLink_param_value_message(
            name.encode(), self.param_value(name, p), p.kind, len(names), 0xFFFF
        )


def bytewise(value: float, kind: int) -> float:
    """An integer parameter's bits in PARAM_VALUE's float (MAVLink's bytewise encoding, PX4's)."""
    if kind == mavlink.MAV_PARAM_TYPE_REAL32:
        return value
    return float(struct.unpack("<f", struct.pack("<i", int(value)))[0])
