"""A vehicle behind the ``Link`` seam that keeps a mission as ArduCopter does, and links that
lose, duplicate and reorder messages.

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
- ``legacy``: it speaks only MISSION_REQUEST / MISSION_ITEM (float degrees), and ignores the INT
  requests when read back.
"""

from __future__ import annotations

import random
import socket
import threading
import time
from collections import deque
from typing import Any

from pymavlink.dialects.v20 import common as mavlink

from gpso.mavlink import Link, Vehicle

MISSION = mavlink.MAV_MISSION_TYPE_MISSION
#: Where this vehicle's own home is (it reads back in slot 0).
HOME = (-10.4907, 105.6312, 190.0)


def _normalised(seq: int, frame: int, command: int, p: list[float], x: int, y: int,
                z: float) -> tuple[Any, ...]:  # fmt: skip
    if command not in range(16, 96):
        frame = 0
    frame = {mavlink.MAV_FRAME_GLOBAL_INT: 0, mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT: 3,
             mavlink.MAV_FRAME_GLOBAL_TERRAIN_ALT_INT: 10}.get(frame, frame)  # fmt: skip
    if command == mavlink.MAV_CMD_NAV_WAYPOINT:
        p = [p[0], 0.0, 0.0, 0.0]
    return (seq, frame, command, 0, 1, *p, x, y, round(z * 100) / 100)


class ArduCopter:
    """One vehicle; ``stored`` is what it holds, as (seq, frame, command, current,
    autocontinue, p1..p4, x, y, z) tuples."""

    #: What its HEARTBEAT says it is (the PX4 vehicle of tests/mavlink/px4.py says PX4).
    AUTOPILOT = mavlink.MAV_AUTOPILOT_ARDUPILOTMEGA

    def __init__(
        self, vehicle: Vehicle, legacy: bool = False, armed: bool = False, satellites: int = 12
    ) -> None:
        self.vehicle, self.legacy = vehicle, legacy
        self.armed, self.satellites = armed, satellites
        self.inbox: deque[Any] = deque()
        self.heard: set[int] = set()
        self.stored: list[tuple[Any, ...]] = []
        self.receiving: list[tuple[Any, ...]] | None = None
        self.count = 0
        self.closed = False
        self.lock = threading.Lock()
        beat = mavlink.MAVLink_heartbeat_message(mavlink.MAV_TYPE_QUADROTOR, self.AUTOPILOT,
                                                 0, 0, 4, 3)  # fmt: skip
        self.inbox.append(beat)

    def _request(self, seq: int) -> None:
        if self.legacy:
            self.inbox.append(mavlink.MAVLink_mission_request_message(255, 190, seq, MISSION))
        else:
            self.inbox.append(mavlink.MAVLink_mission_request_int_message(255, 190, seq, MISSION))

    def _ack(self, code: int) -> None:
        self.inbox.append(mavlink.MAVLink_mission_ack_message(255, 190, code, MISSION))

    def _item(self, row: tuple[Any, ...], legacy: bool) -> Any:
        seq, frame, command, current, auto, p1, p2, p3, p4, x, y, z = row
        if legacy:
            return mavlink.MAVLink_mission_item_message(255, 190, seq, frame, command, current,
                                                        auto, p1, p2, p3, p4, x / 1e7, y / 1e7,
                                                        z, MISSION)  # fmt: skip
        return mavlink.MAVLink_mission_item_int_message(255, 190, seq, frame, command, current,
                                                        auto, p1, p2, p3, p4, x, y, z,
                                                        MISSION)  # fmt: skip

    def send(self, name: str, *args: Any) -> None:
        with self.lock:
            self._handle(name, args)

    def _handle(self, name: str, args: tuple[Any, ...]) -> None:
        if name == "command_long" and args[2] == mavlink.MAV_CMD_REQUEST_MESSAGE:
            if args[4] == mavlink.MAVLINK_MSG_ID_HOME_POSITION:
                lat, lon, alt = HOME
                self.inbox.append(mavlink.MAVLink_home_position_message(
                    round(lat * 1e7), round(lon * 1e7), round(alt * 1000), 0, 0, 0,
                    [1, 0, 0, 0], 0, 0, 0))  # fmt: skip
        elif name == "mission_clear_all":
            self.stored = []
            self._ack(mavlink.MAV_MISSION_ACCEPTED)
        elif name == "mission_count":
            self.count, self.receiving = args[2], []
            self._request(0)
        elif name in ("mission_item_int", "mission_item"):
            if self.receiving is None or (name == "mission_item_int" and self.legacy):
                return
            seq, frame, command = args[2], args[3], args[4]
            if seq != len(self.receiving):
                self._ack(mavlink.MAV_MISSION_INVALID_SEQUENCE)
                return
            x, y = (round(args[11] * 1e7), round(args[12] * 1e7)) if name == "mission_item" \
                else (args[11], args[12])  # fmt: skip
            self.receiving.append(_normalised(seq, frame, command, list(args[7:11]), x, y,
                                              args[13]))  # fmt: skip
            if len(self.receiving) < self.count:
                self._request(len(self.receiving))
            else:
                self.stored, self.receiving = self.receiving, None
                self._ack(mavlink.MAV_MISSION_ACCEPTED)
        elif name == "mission_request_list":
            self.inbox.append(mavlink.MAVLink_mission_count_message(255, 190, len(self.stored),
                                                                    MISSION))  # fmt: skip
        elif name in ("mission_request_int", "mission_request"):
            seq = args[2]
            if (name == "mission_request_int" and self.legacy) or not 0 <= seq < len(self.stored):
                return
            row = self.stored[seq]
            if seq == 0:  # its own home
                lat, lon, alt = HOME
                row = (0, 0, mavlink.MAV_CMD_NAV_WAYPOINT, 0, 1, 0.0, 0.0, 0.0, 0.0,
                       round(lat * 1e7), round(lon * 1e7), alt)  # fmt: skip
            self.inbox.append(self._item(row, name == "mission_request"))

    def _next(self, types: list[str]) -> Any:
        while self.inbox:
            msg = self.inbox.popleft()
            if msg.get_type() in types:
                return msg
        return None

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
            gps = mavlink.MAVLink_gps_raw_int_message(0, fix, lat, lon, alt, 80, 120, 0, 0,
                                                      self.satellites)  # fmt: skip
            battery = mavlink.MAVLink_sys_status_message(
                0, 0, 0, 0, 15800, 120, 87, 0, 0, 0, 0, 0, 0
            )
            self.inbox.extend([beat, gps, battery])
            if self.receiving is not None:
                self._request(len(self.receiving))

    def recv(self, types: list[str], timeout: float) -> Any:
        """The next message of ``types``; when there is none, a second passes (``tick``)."""
        with self.lock:
            if (msg := self._next(types)) is not None:
                return msg
        self.tick()
        with self.lock:
            return self._next(types)

    def outbox(self) -> list[Any]:
        """Take every message it has to send (the UDP peer sends them)."""
        with self.lock:
            out = list(self.inbox)
            self.inbox.clear()
            return out

    def close(self) -> None:
        self.closed = True


class LossyLink:
    """``inner`` behind a link that drops, duplicates and reorders messages both ways (seeded):
    a reordered message arrives after the one sent next."""

    def __init__(
        self, inner: Link, seed: int, drop: float, duplicate: float, reorder: float = 0.0
    ) -> None:
        self.inner, self.vehicle, self.heard = inner, inner.vehicle, inner.heard
        self.rng = random.Random(seed)
        self.drop, self.duplicate, self.reorder = drop, duplicate, reorder
        self.late: deque[Any] = deque()
        self.held: tuple[str, tuple[Any, ...]] | None = None

    def send(self, name: str, *args: Any) -> None:
        if self.rng.random() < self.drop:
            return
        if self.held is None and self.rng.random() < self.reorder:
            self.held = (name, args)  # overtaken by the next message
            return
        self.inner.send(name, *args)
        if self.rng.random() < self.duplicate:
            self.inner.send(name, *args)
        if self.held is not None:
            late, self.held = self.held, None
            self.inner.send(late[0], *late[1])

    def recv(self, types: list[str], timeout: float) -> Any:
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
            self.inner.send(late[0], *late[1])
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
                args = tuple(getattr(msg, f) for f in msg.fieldnames)
                self.copter.send(msg.get_type().lower(), *args)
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
        self._threads = [threading.Thread(target=self._pump, args=(up,), daemon=True)
                         for up in (True, False)]  # fmt: skip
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
