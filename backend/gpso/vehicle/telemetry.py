"""One vehicle's live state from its telemetry, and its telemetry log.

``Track`` keeps the latest of what a flight needs from each message the vehicle sends:
HEARTBEAT (armed, the autopilot's custom mode), GLOBAL_POSITION_INT (the EKF's position and
velocity, with the autopilot's boot time of the sample), SYSTEM_TIME (its UTC against its boot
time, so that every sample has the vehicle's own UTC: the start skew is measured on the
vehicles' clocks, not on when the radio delivered), GPS_RAW_INT (fix and satellites),
SYS_STATUS (sensors present/enabled/healthy with the pre-arm bit, battery), MISSION_CURRENT,
MISSION_ITEM_REACHED and STATUSTEXT (the last ``TEXTS`` kept: bounded, whatever a vehicle
floods).

``Tlog`` writes every message as it came, in the telemetry-log format QGroundControl and
Mission Planner write and pymavlink reads (``mavutil.mavlink_connection(path)``): per message
a big-endian 64-bit UNIX time in microseconds, then the MAVLink frame's bytes.
"""

from __future__ import annotations

import struct
from collections import deque
from dataclasses import dataclass, field
from pathlib import Path
from typing import BinaryIO

from pymavlink.dialects.v20 import common as mavlink

from gpso.vehicle.link import Message

__all__ = ["REQUESTED_RATES_HZ", "TELEMETRY", "TEXTS", "Sample", "Tlog", "Track"]

#: The messages a flight reads.
TELEMETRY = (
    "HEARTBEAT",
    "GLOBAL_POSITION_INT",
    "GPS_RAW_INT",
    "SYS_STATUS",
    "SYSTEM_TIME",
    "ATTITUDE",
    "MISSION_CURRENT",
    "MISSION_ITEM_REACHED",
    "STATUSTEXT",
    "COMMAND_ACK",
)
#: What a flight asks each vehicle for (MAV_CMD_SET_MESSAGE_INTERVAL), in Hz.
REQUESTED_RATES_HZ = {
    mavlink.MAVLINK_MSG_ID_GLOBAL_POSITION_INT: 10.0,
    mavlink.MAVLINK_MSG_ID_ATTITUDE: 4.0,
    mavlink.MAVLINK_MSG_ID_SYS_STATUS: 1.0,
    mavlink.MAVLINK_MSG_ID_GPS_RAW_INT: 1.0,
    mavlink.MAVLINK_MSG_ID_SYSTEM_TIME: 1.0,
    mavlink.MAVLINK_MSG_ID_MISSION_CURRENT: 1.0,
}
#: Status texts kept per vehicle.
TEXTS = 50
#: Position samples kept per vehicle (≈ 2.7 h at 10 Hz; the tlog keeps them all).
TRAIL = 100_000


@dataclass(frozen=True)
class Sample:
    """One position: the vehicle's UTC of it (s; None before its SYSTEM_TIME was heard), when
    the ground station got it (s), latitude, longitude (°), altitude AMSL (m), velocity north,
    east, down (m/s)."""

    utc_s: float | None
    received_s: float
    lat: float
    lon: float
    alt_amsl_m: float
    vel_ned: tuple[float, float, float]


@dataclass
class Track:
    """The latest state of one vehicle (``update`` with each message it sends)."""

    uav_id: str
    heard_s: float | None = None
    armed: bool = False
    custom_mode: int | None = None
    autopilot: int | None = None
    fix_type: int = 0
    satellites: int = 0
    prearm_ok: bool | None = None
    battery_v: float | None = None
    battery_pct: int | None = None
    mission_seq: int | None = None
    reached: list[int] = field(default_factory=list)
    #: boot ms → UTC µs offset, from SYSTEM_TIME
    utc_offset_us: int | None = None
    samples: deque[Sample] = field(default_factory=lambda: deque(maxlen=TRAIL))
    texts: deque[tuple[float, int, str]] = field(default_factory=lambda: deque(maxlen=TEXTS))
    #: (vehicle UTC s, seq) of each change of the current mission item
    seq_changes: list[tuple[float | None, int]] = field(default_factory=list)
    positions_heard: int = 0

    @property
    def last(self) -> Sample | None:
        return self.samples[-1] if self.samples else None

    def update(self, msg: Message, now: float) -> None:
        kind = msg.get_type()
        if kind == "HEARTBEAT":
            self.heard_s = now
            self.armed = bool(msg.base_mode & mavlink.MAV_MODE_FLAG_SAFETY_ARMED)
            self.custom_mode = int(msg.custom_mode)
            self.autopilot = int(msg.autopilot)
        elif kind == "GLOBAL_POSITION_INT":
            self.positions_heard += 1
            utc = (
                None
                if self.utc_offset_us is None
                else (msg.time_boot_ms * 1000 + self.utc_offset_us) / 1e6
            )
            self.samples.append(
                Sample(
                    utc,
                    now,
                    msg.lat / 1e7,
                    msg.lon / 1e7,
                    msg.alt / 1000.0,
                    (msg.vx / 100.0, msg.vy / 100.0, msg.vz / 100.0),
                )
            )
        elif kind == "SYSTEM_TIME" and msg.time_unix_usec > 0:
            self.utc_offset_us = int(msg.time_unix_usec) - int(msg.time_boot_ms) * 1000
        elif kind == "GPS_RAW_INT":
            self.fix_type, self.satellites = int(msg.fix_type), int(msg.satellites_visible)
        elif kind == "SYS_STATUS":
            bit = mavlink.MAV_SYS_STATUS_PREARM_CHECK
            if msg.onboard_control_sensors_present & bit:
                self.prearm_ok = bool(msg.onboard_control_sensors_health & bit)
            self.battery_v = msg.voltage_battery / 1000.0 if msg.voltage_battery != 65535 else None
            self.battery_pct = int(msg.battery_remaining) if msg.battery_remaining >= 0 else None
        elif kind == "MISSION_CURRENT":
            if self.mission_seq != msg.seq:
                self.seq_changes.append((self._utc_now(), int(msg.seq)))
            self.mission_seq = int(msg.seq)
        elif kind == "MISSION_ITEM_REACHED":
            self.reached.append(int(msg.seq))
        elif kind == "STATUSTEXT":
            text = msg.text if isinstance(msg.text, str) else msg.text.decode(errors="replace")
            self.texts.append((now, int(msg.severity), text.rstrip("\x00")))

    def _utc_now(self) -> float | None:
        return None if not self.samples else self.samples[-1].utc_s


class Tlog:
    """A telemetry log being written (one per vehicle and flight)."""

    def __init__(self, path: Path) -> None:
        path.parent.mkdir(parents=True, exist_ok=True)
        self.path = path
        self._file: BinaryIO = path.open("ab")

    def write(self, msg: Message, now: float) -> None:
        buf = msg.get_msgbuf()
        if buf:
            self._file.write(struct.pack(">Q", int(now * 1e6)) + bytes(buf))

    def flush(self) -> None:
        self._file.flush()

    def close(self) -> None:
        self._file.close()
