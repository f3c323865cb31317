"""A vehicle that keeps a mission as ArduCopter does (behind a ``MemoryLink``, or on a real UDP
socket), and links that lose, duplicate and reorder messages.

Written from ArduPilot's documented mission behaviour (``MissionItemProtocol.cpp``,
``AP_Mission.cpp``; ArduPilot's "Mission Protocol" developer page), not from its code:

- it sends a HEARTBEAT every second (autopilot ARDUPILOTMEGA, armed or not), with its GPS
  (GPS_RAW_INT) and battery (SYS_STATUS), and answers MAV_CMD_REQUEST_MESSAGE for HOME_POSITION;
- it asks for items with MISSION_REQUEST_INT (MISSION_REQUEST when ``legacy``), one after
  another, and asks again for the one it waits for about every second of silence;
- an item other than the one it waits for (a duplicate, a stale one) gets an INVALID_SEQUENCE
  NACK, and it goes on waiting;
- it stores items normalised: ``_INT`` frames as their plain frames (6 → 3, 5 → 0), frame 0 for
  commands without a position, only param1 of NAV_WAYPOINT, altitudes to the centimetre;
- slot 0 reads back as its own home, whatever was sent there;
- ``legacy``: it asks for items with MISSION_REQUEST (taking MISSION_ITEM or MISSION_ITEM_INT in
  answer, as ``MissionItemProtocol::handle_mission_item`` does), and when read back it ignores
  MISSION_REQUEST_INT and answers MISSION_REQUEST with MISSION_ITEM (float32 degrees).
"""

from __future__ import annotations

import random
import socket
import threading
import time
from collections import deque
from collections.abc import Sequence
from typing import Any

from pymavlink.dialects.v20 import common as mavlink

from gpso.vehicle.link import Codec, Link, Message, Vehicle

MISSION = mavlink.MAV_MISSION_TYPE_MISSION
#: Where this vehicle's own home is (it reads back in slot 0).
HOME = (-10.4907, 105.6312, 190.0)


def _normalised(
    seq: int, frame: int, command: int, p: list[float], x: int, y: int, z: float
) -> tuple[Any, ...]:
    if command not in range(16, 96):
        frame = 0
    frame = {
        mavlink.MAV_FRAME_GLOBAL_INT: 0,
        mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT: 3,
        mavlink.MAV_FRAME_GLOBAL_TERRAIN_ALT_INT: 10,
    }.get(frame, frame)
    if command == mavlink.MAV_CMD_NAV_WAYPOINT:
        p = [p[0], 0.0, 0.0, 0.0]
    return (seq, frame, command, 0, 1, *p, x, y, round(z * 100) / 100)


class ArduCopter:
    """One vehicle, a ``Peer`` of ``MemoryLink``: it reads the ground station's bytes with
    pymavlink's decoder and answers through its encoder, as system ``vehicle.system_id``.
    ``stored`` is what it holds, as (seq, frame, command, current, autocontinue, p1..p4, x, y,
    z) tuples."""

    #: What its HEARTBEAT says it is (the PX4 vehicle of tests/support/vehicles/px4.py says PX4).
    AUTOPILOT = mavlink.MAV_AUTOPILOT_ARDUPILOTMEGA

    def __init__(
        self, vehicle: Vehicle, legacy: bool = False, armed: bool = False, satellites: int = 12
    ) -> None:
        self.vehicle, self.legacy = vehicle, legacy
        self.armed, self.satellites = armed, satellites
        self.codec = Codec(vehicle.system_id, mavlink.MAV_COMP_ID_AUTOPILOT1)
        self.inbox: deque[Message] = deque()
        self.stored: list[tuple[Any, ...]] = []
        self.receiving: list[tuple[Any, ...]] | None = None
        self.count = 0
        self.lock = threading.Lock()
        beat = mavlink.MAVLink_heartbeat_message(
            mavlink.MAV_TYPE_QUADROTOR, self.AUTOPILOT, 0, 0, 4, 3
        )
        self.inbox.append(beat)

    # ------------------------------------------------------------------ the Peer of a MemoryLink
    def receive(self, data: bytes) -> None:
        """The ground station's bytes: every message addressed to this system is handled."""
        for msg in self.codec.unpack(data):
            if getattr(msg, "target_system", self.vehicle.system_id) in (0, self.vehicle.system_id):
                self.handle(msg)

    def transmit(self) -> bytes:
        """What it has to send, as bytes."""
        return b"".join(self.codec.pack(m) for m in self.outbox())

    def outbox(self) -> list[Message]:
        """Take every message it has to send."""
        with self.lock:
            out = list(self.inbox)
            self.inbox.clear()
            return out

    # ------------------------------------------------------------------ its behaviour
    def _request(self, seq: int) -> None:
        if self.legacy:
            self.inbox.append(mavlink.MAVLink_mission_request_message(255, 190, seq, MISSION))
        else:
            self.inbox.append(mavlink.MAVLink_mission_request_int_message(255, 190, seq, MISSION))

    def _ack(self, code: int) -> None:
        self.inbox.append(mavlink.MAVLink_mission_ack_message(255, 190, code, MISSION))

    def _item(self, row: tuple[Any, ...], legacy: bool) -> Message:
        seq, frame, command, current, auto, p1, p2, p3, p4, x, y, z = row
        fields = {
            "target_system": 255,
            "target_component": 190,
            "seq": seq,
            "frame": frame,
            "command": command,
            "current": current,
            "autocontinue": auto,
            "param1": p1,
            "param2": p2,
            "param3": p3,
            "param4": p4,
            "z": z,
            "mission_type": MISSION,
        }
        if legacy:
            return mavlink.MAVLink_mission_item_message(x=x / 1e7, y=y / 1e7, **fields)
        return mavlink.MAVLink_mission_item_int_message(x=x, y=y, **fields)

    @staticmethod
    def position(msg: Message) -> tuple[int, int]:
        """An item's latitude and longitude in 1e-7° (a MISSION_ITEM's are float32 degrees)."""
        if msg.get_type() == "MISSION_ITEM":
            return round(msg.x * 1e7), round(msg.y * 1e7)
        return int(msg.x), int(msg.y)

    def handle(self, msg: Message) -> None:
        with self.lock:
            self._handle(msg)

    def _handle(self, msg: Message) -> None:
        kind = msg.get_type()
        if kind == "COMMAND_LONG" and msg.command == mavlink.MAV_CMD_REQUEST_MESSAGE:
            if msg.param1 == mavlink.MAVLINK_MSG_ID_HOME_POSITION:
                lat, lon, alt = HOME
                self.inbox.append(
                    mavlink.MAVLink_home_position_message(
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
                )
        elif kind == "MISSION_CLEAR_ALL":
            self.stored = []
            self._ack(mavlink.MAV_MISSION_ACCEPTED)
        elif kind == "MISSION_COUNT":
            self.count, self.receiving = msg.count, []
            self._request(0)
        elif kind in ("MISSION_ITEM_INT", "MISSION_ITEM"):
            if self.receiving is None:
                return
            if msg.seq != len(self.receiving):
                self._ack(mavlink.MAV_MISSION_INVALID_SEQUENCE)
                return
            x, y = self.position(msg)
            params = [msg.param1, msg.param2, msg.param3, msg.param4]
            self.receiving.append(_normalised(msg.seq, msg.frame, msg.command, params, x, y, msg.z))
            if len(self.receiving) < self.count:
                self._request(len(self.receiving))
            else:
                self.stored, self.receiving = self.receiving, None
                self._ack(mavlink.MAV_MISSION_ACCEPTED)
        elif kind == "MISSION_REQUEST_LIST":
            self.inbox.append(
                mavlink.MAVLink_mission_count_message(255, 190, len(self.stored), MISSION)
            )
        elif kind in ("MISSION_REQUEST_INT", "MISSION_REQUEST"):
            seq = msg.seq
            if (kind == "MISSION_REQUEST_INT" and self.legacy) or not 0 <= seq < len(self.stored):
                return
            row = self.stored[seq]
            if seq == 0:  # its own home
                lat, lon, alt = HOME
                row = (
                    0,
                    0,
                    mavlink.MAV_CMD_NAV_WAYPOINT,
                    0,
                    1,
                    0.0,
                    0.0,
                    0.0,
                    0.0,
                    round(lat * 1e7),
                    round(lon * 1e7),
                    alt,
                )
            self.inbox.append(self._item(row, kind == "MISSION_REQUEST"))

    def tick(self) -> None:
        """What it does every second: its heartbeat, and the request for the item it waits
        for."""
        with self.lock:
            mode = mavlink.MAV_MODE_FLAG_SAFETY_ARMED if self.armed else 0
            beat = mavlink.MAVLink_heartbeat_message(
                mavlink.MAV_TYPE_QUADROTOR, self.AUTOPILOT, mode, 0, 4, 3
            )
            fix = (
                mavlink.GPS_FIX_TYPE_3D_FIX if self.satellites >= 6 else mavlink.GPS_FIX_TYPE_NO_FIX
            )
            lat, lon, alt = (round(HOME[0] * 1e7), round(HOME[1] * 1e7), round(HOME[2] * 1000))
            gps = mavlink.MAVLink_gps_raw_int_message(
                0, fix, lat, lon, alt, 80, 120, 0, 0, self.satellites
            )
            battery = mavlink.MAVLink_sys_status_message(
                0, 0, 0, 0, 15800, 120, 87, 0, 0, 0, 0, 0, 0
            )
            self.inbox.extend([beat, gps, battery])
            if self.receiving is not None:
                self._request(len(self.receiving))


class LossyLink:
    """``inner`` behind a link that drops, duplicates and reorders messages both ways (seeded):
    a reordered message arrives after the one sent next."""

    def __init__(
        self, inner: Link, seed: int, drop: float, duplicate: float, reorder: float = 0.0
    ) -> None:
        self.inner, self.vehicle, self.heard = inner, inner.vehicle, inner.heard
        self.rng = random.Random(seed)
        self.drop, self.duplicate, self.reorder = drop, duplicate, reorder
        self.late: deque[Message] = deque()
        self.held: Message | None = None

    def send(self, msg: Message) -> None:
        if self.rng.random() < self.drop:
            return
        if self.held is None and self.rng.random() < self.reorder:
            self.held = msg  # overtaken by the next message
            return
        self.inner.send(msg)
        if self.rng.random() < self.duplicate:
            self.inner.send(msg)
        if self.held is not None:
            late, self.held = self.held, None
            self.inner.send(late)

    def recv(self, types: Sequence[str], timeout: float) -> Message | None:
        while self.late:
            msg = self.late.popleft()
            if msg.get_type() in types:
                return msg
        while (msg := self.inner.recv(types, timeout)) is not None:
            if self.rng.random() < self.drop:
                continue
            if self.rng.random() < self.duplicate:
                self.late.append(msg)
            if self.rng.random() < self.reorder:  # comes after the next one
                self.late.append(msg)
                continue
            return msg
        if self.held is not None:  # nothing followed it: it arrives late, but arrives
            late, self.held = self.held, None
            self.inner.send(late)
        return None

    def close(self) -> None:
        self.inner.close()


class UdpArduCopter:
    """The same vehicle (or another scripted one: ``kind``) on a real UDP socket (pymavlink
    ``udpin``), ticking every second: the peer ``gpso upload`` talks to over loopback, through
    a LossyProxy."""

    def __init__(self, system_id: int, port: int, kind: type[ArduCopter] | None = None) -> None:
        from pymavlink import mavutil

        vehicle = Vehicle(f"v{system_id}", f"udpin:127.0.0.1:{port}", system_id)
        self.copter = (kind or ArduCopter)(vehicle)
        self.conn = mavutil.mavlink_connection(
            f"udpin:127.0.0.1:{port}", source_system=system_id, dialect="common"
        )
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, daemon=True)
        self._thread.start()

    def _run(self) -> None:
        me = self.copter.vehicle.system_id
        next_tick = 0.0
        while not self._stop.is_set():
            now = time.monotonic()
            if now >= next_tick:
                self.copter.tick()
                next_tick = now + 1.0
            msg = self.conn.recv_match(blocking=True, timeout=0.05)
            ours = msg is not None and getattr(msg, "target_system", me) == me
            if ours and msg.get_type() != "BAD_DATA":
                self.copter.handle(msg)
            for out in self.copter.outbox():  # dropped until a station has written to it
                self.conn.mav.send(out)

    def stop(self) -> None:
        self._stop.set()
        self._thread.join(timeout=5)
        self.conn.close()


class LossyProxy:
    """A UDP relay on 127.0.0.1 that drops, duplicates and reorders datagrams both ways
    (seeded), between a ground station sending to ``port`` and a vehicle listening on
    ``vehicle_port``. A reordered datagram is sent after the next one in its direction (or
    after 0.1 s of silence)."""

    def __init__(
        self, vehicle_port: int, seed: int, drop: float, duplicate: float, reorder: float = 0.0
    ) -> None:
        self.rng = random.Random(seed)
        self.lock = threading.Lock()
        self.drop, self.duplicate, self.reorder = drop, duplicate, reorder
        self.outer = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.outer.bind(("127.0.0.1", 0))
        self.port = self.outer.getsockname()[1]
        self.inner = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.inner.bind(("127.0.0.1", 0))
        self.vehicle = ("127.0.0.1", vehicle_port)
        self.station: tuple[str, int] | None = None
        self._stop = threading.Event()
        self._threads = [
            threading.Thread(target=self._pump, args=(up,), daemon=True) for up in (True, False)
        ]
        for t in self._threads:
            t.start()

    def _pump(self, up: bool) -> None:
        source = self.outer if up else self.inner
        sink = self.inner if up else self.outer
        source.settimeout(0.1)
        held: bytes | None = None
        while not self._stop.is_set():
            target = self.vehicle if up else self.station
            try:
                data, addr = source.recvfrom(65536)
            except (TimeoutError, OSError):
                if held is not None and target is not None:
                    sink.sendto(held, target)
                held = None
                continue
            if up:
                self.station = addr
            target = self.vehicle if up else self.station
            with self.lock:
                lost = self.rng.random() < self.drop
                copies = 2 if self.rng.random() < self.duplicate else 1
                late = held is None and self.rng.random() < self.reorder
            if target is None or lost:
                continue
            if late:
                held = data
                continue
            for _ in range(copies):
                sink.sendto(data, target)
            if held is not None:
                sink.sendto(held, target)
                held = None

    def stop(self) -> None:
        self._stop.set()
        for t in self._threads:
            t.join(timeout=2)
        self.outer.close()
        self.inner.close()
