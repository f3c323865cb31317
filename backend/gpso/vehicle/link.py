"""The link to one vehicle: which connection strings are accepted, the typed ``Link`` seam the
mission protocol and the probe speak through (pymavlink message objects in, message objects
out), and its two implementations.

- ``MavlinkLink`` opens the connection (``udpin:``, ``udpout:``, ``tcp:``, ``/dev/tty…:baud``)
  and sends the ground station's own 1 Hz HEARTBEAT beside it (a vehicle listening with
  ``udpin`` learns our address from it). One user at a time per vehicle in this process
  (``LEASES``): a vehicle answers the address that wrote to it last (ArduPilot's UDP port, a
  telemetry bridge), so two of our sockets open to one vehicle at once — a check from one
  browser tab while another tab's preflight or flight listens, a REST client's probe — would
  each lose part of its answers. A second user waits for the first to close (a check takes
  seconds), and is told the vehicle is busy after ``LEASE_WAIT_S``.
- ``MemoryLink`` talks to a peer in the same process (a scripted vehicle in the tests) through
  pymavlink's real encoder and decoder (``Codec``), so what the wire does to a value (a float
  field is a float32) happens exactly as on a radio.

What counts as the vehicle's: a message from its system *and* its autopilot component
(``Vehicle.component_id``; a gimbal or companion computer of the same system does not speak for
the autopilot, nor flip "armed"), addressed to us when it has a target (system 0 or ours,
component 0 or ours: MAVLink's routing rule, ArduPilot's MAVLink_routing.cpp
``check_and_forward``). Our identity is system 255, component MAV_COMP_ID_PATHPLANNER: not
QGroundControl's and Mission Planner's 255:190, so a ground station connected to the same
vehicle is another partner to it (a second uploader is refused, not interleaved).
"""

from __future__ import annotations

import os
import re
import threading
import time
from collections import deque
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from typing import Protocol

from pymavlink import mavutil
from pymavlink.dialects.v20 import common as mavlink

# ``Message``: any MAVLink message, pymavlink's generated classes
# (``mavlink.MAVLink_mission_count_message`` …), the objects its encoder packs and its decoder
# returns.
from pymavlink.dialects.v20.common import MAVLink_message as Message

# MAVLink 2 from the first byte: pymavlink's mavutil speaks MAVLink 1 until it hears a MAVLink 2
# frame unless MAVLINK20 is set when its dialect is chosen (mavutil.set_dialect), and MAVLink 1
# drops the extension fields (mission_type among them). Chosen again here, so that whatever
# imported mavutil first, this process speaks MAVLink 2 (pymavlink's mavwp included).
os.environ["MAVLINK20"] = "1"
mavutil.set_dialect("common")

__all__ = [
    "BAUDS",
    "CONNECTION_PATTERN",
    "GCS_COMPONENT",
    "GCS_SYSTEM",
    "LEASES",
    "LEASE_WAIT_S",
    "Codec",
    "Link",
    "LinkInUse",
    "MavlinkLink",
    "MemoryLink",
    "Message",
    "Peer",
    "Vehicle",
    "connection_problem",
    "heard_note",
]


#: Serial baud rates a telemetry radio or autopilot port uses.
BAUDS = (9600, 19200, 38400, 57600, 115200, 230400, 460800, 500000, 921600, 1500000)
_PORT = r"([1-9][0-9]{0,3}|[1-5][0-9]{4}|6[0-4][0-9]{3}|65[0-4][0-9]{2}|655[0-2][0-9]|6553[0-5])"
#: The connection strings a vehicle may have: a network endpoint with a port in 1..65535, or a
#: serial device with an optional baud rate from ``BAUDS``. One rule for the CLI, the API and the
#: web client, which reads it from the API's JSON Schema (``VehicleSpec.connection``); written
#: for both Python's and JavaScript's regular expressions.
CONNECTION_PATTERN = (
    rf"^(udpin|udpout|udp|tcp):[A-Za-z0-9.-]+:{_PORT}$"
    rf"|^/dev/tty[A-Za-z0-9]+(:({'|'.join(map(str, BAUDS))}))?$"
)
_CONNECTION = re.compile(CONNECTION_PATTERN)


def connection_problem(text: str) -> str | None:
    """Why ``text`` is not a connection string ``CONNECTION_PATTERN`` accepts (None if it is)."""
    if _CONNECTION.match(text):
        return None
    number = text.rpartition(":")[2]
    if text.startswith("/dev/tty") and number.isdigit():
        return f"baud rate {number} is not one of {', '.join(map(str, BAUDS))}"
    if re.match(r"^(udpin|udpout|udp|tcp):[A-Za-z0-9.-]+:\d+$", text):
        return f"port {number} is outside 1..65535"
    return "expected udpin:/udpout:/tcp:HOST:PORT or /dev/ttyXXX[:BAUD]"


@dataclass(frozen=True)
class Vehicle:
    """Where one UAV's autopilot is: a pymavlink connection string and its system id."""

    uav_id: str
    connection: str
    system_id: int
    component_id: int = mavlink.MAV_COMP_ID_AUTOPILOT1

    @classmethod
    def parse(cls, spec: str) -> Vehicle:
        """``leader=udpout:127.0.0.1:14551@1`` → Vehicle('leader', 'udpout:…', 1)."""
        uav_id, sep, rest = spec.partition("=")
        conn, at, sysid = rest.rpartition("@")
        if not sep or not at or not uav_id or not conn or not sysid.isdigit():
            raise ValueError(f"vehicle {spec!r}: expected UAV=CONNECTION@SYSID")
        if problem := connection_problem(conn):
            raise ValueError(f"vehicle {spec!r}: {problem}")
        if not 1 <= int(sysid) <= 255:
            raise ValueError(f"vehicle {spec!r}: system id {sysid} is outside 1..255")
        return cls(uav_id, conn, int(sysid))


def heard_note(vehicle: Vehicle, heard: Iterable[tuple[int, int]]) -> str:
    """Why a link where ``vehicle`` does not answer may be misconfigured, from the heartbeats
    heard on it ((system, component) pairs): `` (heard system 2: is the system id right?)``, or
    `` (heard only component 154 of system 1, not its autopilot, component 1)``; empty if
    nothing was heard."""
    heard = set(heard)
    mine = sorted(c for s, c in heard if s == vehicle.system_id and c != vehicle.component_id)
    others = sorted({s for s, _ in heard} - {vehicle.system_id})
    if others:
        return f" (heard system {', '.join(map(str, others))}: is the system id right?)"
    if mine:
        return (
            f" (heard only component {', '.join(map(str, mine))} of system {vehicle.system_id}"
            f", not its autopilot, component {vehicle.component_id})"
        )
    return ""


#: The ground station's own identity on every link: system 255 (a GCS, which ArduPilot's
#: SYSID_MYGCS expects), component MAV_COMP_ID_PATHPLANNER ("a component that supplies a
#: mission"), distinct from QGroundControl's and Mission Planner's MAV_COMP_ID_MISSIONPLANNER.
GCS_SYSTEM = 255
GCS_COMPONENT = mavlink.MAV_COMP_ID_PATHPLANNER


class TerrainServer(Protocol):
    """What answers an autopilot's TERRAIN_REQUEST (``terrain_data.TerrainSource``)."""

    def answer(self, request: Message) -> list[Message]: ...


class Link(Protocol):
    """What the mission protocol and the probe need from a connection to one vehicle: send a
    message, receive the next message of some types from that vehicle (None after the timeout),
    close. ``MavlinkLink`` in production; ``MemoryLink`` to a vehicle scripted in the same
    process, through the same encoder and decoder."""

    vehicle: Vehicle
    #: (system, component) of every heartbeat heard on the link, for a clear "no heartbeat".
    heard: set[tuple[int, int]]
    #: Answers the vehicle's TERRAIN_REQUESTs whenever the link is read (None: not served).
    terrain: TerrainServer | None

    def send(self, msg: Message) -> None: ...

    def recv(self, types: Sequence[str], timeout: float) -> Message | None: ...

    def drain(self, types: Sequence[str]) -> list[Message]: ...

    def close(self) -> None: ...


def _served(link: Link, msg: Message) -> bool:
    """A TERRAIN_REQUEST of the link's vehicle answered from its terrain (ArduPilot asks
    whenever it lacks terrain, whatever else the link is doing)."""
    if link.terrain is None or msg.get_type() != "TERRAIN_REQUEST":
        return False
    for reply in link.terrain.answer(msg):
        link.send(reply)
    return True


def _ours(link: Link, msg: Message) -> bool:
    """Whether a received message is the link's vehicle's (its system and autopilot
    component) and, if it has a target, addressed to us; a heartbeat is noted in ``heard``
    whoever sent it."""
    source = (msg.get_srcSystem(), msg.get_srcComponent())
    if msg.get_type() == "HEARTBEAT":
        link.heard.add(source)
    if source != (link.vehicle.system_id, link.vehicle.component_id):
        return False
    system = getattr(msg, "target_system", 0)
    component = getattr(msg, "target_component", 0)
    return system in (0, GCS_SYSTEM) and component in (0, GCS_COMPONENT)


#: How long a second user of a vehicle waits for the first to close its link: longer than a
#: vehicle check as the web client and the CLI make it (3 s to be heard, as long to answer), a
#: preflight or an upload on a working link; a flight keeps its vehicles until it is over.
LEASE_WAIT_S = 25.0


class LinkInUse(RuntimeError):
    """Another check, upload, preflight or flight of this process has the vehicle's link."""


class Leases:
    """The vehicles this process has a link open to, one user each (see the module's
    docstring); keyed by connection string and system id, so that several vehicles behind one
    router keep their own links."""

    def __init__(self) -> None:
        self._changed = threading.Condition()
        self._held: set[tuple[str, int]] = set()

    @staticmethod
    def _key(vehicle: Vehicle) -> tuple[str, int]:
        return vehicle.connection.strip().lower(), vehicle.system_id

    def take(self, vehicle: Vehicle, wait_s: float) -> None:
        key = self._key(vehicle)
        with self._changed:
            if not self._changed.wait_for(lambda: key not in self._held, timeout=wait_s):
                raise LinkInUse(
                    f"system {vehicle.system_id} on {vehicle.connection} is in use by another "
                    f"check, upload or flight of this ground station (waited {wait_s:g} s)"
                )
            self._held.add(key)

    def give(self, vehicle: Vehicle) -> None:
        with self._changed:
            self._held.discard(self._key(vehicle))
            self._changed.notify_all()


#: This process's leases: every ``MavlinkLink`` takes one.
LEASES = Leases()


class MavlinkLink:
    """One pymavlink connection with our heartbeat running beside it, the vehicle's lease held
    from opening to ``close`` (``LinkInUse`` if another user keeps it past ``wait_s``, by
    default ``LEASE_WAIT_S``)."""

    def __init__(self, vehicle: Vehicle, wait_s: float | None = None) -> None:
        self.vehicle = vehicle
        LEASES.take(vehicle, LEASE_WAIT_S if wait_s is None else wait_s)
        try:
            self.conn = mavutil.mavlink_connection(
                vehicle.connection,
                source_system=GCS_SYSTEM,
                source_component=GCS_COMPONENT,
                autoreconnect=False,
                dialect="common",
            )
        except BaseException:
            LEASES.give(vehicle)
            raise
        self.heard: set[tuple[int, int]] = set()
        self.terrain: TerrainServer | None = None
        self._stop = threading.Event()
        self._lock = threading.Lock()
        self._beat = threading.Thread(target=self._heartbeat, daemon=True)
        self._beat.start()

    def _heartbeat(self) -> None:
        while not self._stop.is_set():
            self.send(_gcs_heartbeat())
            self._stop.wait(1.0)

    def send(self, msg: Message) -> None:
        with self._lock:
            self.conn.mav.send(msg)

    def recv(self, types: Sequence[str], timeout: float) -> Message | None:
        """The next message of ``types`` from our vehicle, or None after ``timeout``."""
        deadline = time.monotonic() + timeout
        wanted = [*types, "TERRAIN_REQUEST"] if self.terrain is not None else list(types)
        while (left := deadline - time.monotonic()) > 0:
            msg = self.conn.recv_match(type=wanted, blocking=True, timeout=min(left, 0.2))
            if (
                msg is not None
                and _ours(self, msg)
                and not _served(self, msg)
                and (msg.get_type() in types)
            ):
                return msg
        return None

    def drain(self, types: Sequence[str]) -> list[Message]:
        """Every message of ``types`` from our vehicle that has arrived, without waiting (what
        a flight's telemetry loop reads)."""
        wanted = [*types, "TERRAIN_REQUEST"] if self.terrain is not None else list(types)
        out = []
        while (msg := self.conn.recv_match(type=wanted, blocking=False)) is not None:
            if _ours(self, msg) and not _served(self, msg) and msg.get_type() in types:
                out.append(msg)
        return out

    def close(self) -> None:
        """Close the connection and give the vehicle's lease back (a second close does
        nothing)."""
        if self._stop.is_set():
            return
        self._stop.set()
        self._beat.join(timeout=2)
        self.conn.close()
        LEASES.give(self.vehicle)


def _gcs_heartbeat() -> Message:
    return mavlink.MAVLink_heartbeat_message(
        mavlink.MAV_TYPE_GCS, mavlink.MAV_AUTOPILOT_INVALID, 0, 0, mavlink.MAV_STATE_ACTIVE, 3
    )


class Codec:
    """One end of a link as MAVLink 2 frames: pymavlink's own encoder (with this end's system
    and component ids and its sequence numbers) and its own decoder (CRC checked, fields
    unpacked as the wire has them: a float field is a float32, an int32 wraps)."""

    def __init__(self, system_id: int, component_id: int) -> None:
        self._encoder = mavlink.MAVLink(None, srcSystem=system_id, srcComponent=component_id)
        self._decoder = mavlink.MAVLink(None)
        self._decoder.robust_parsing = True  # bad bytes are skipped, as on a radio link

    def pack(self, msg: Message) -> bytes:
        """``msg`` as the bytes this end sends."""
        data = bytes(msg.pack(self._encoder))
        self._encoder.seq = (self._encoder.seq + 1) % 256
        return data

    def unpack(self, data: bytes) -> list[Message]:
        """The messages in ``data`` (a frame split over calls is completed by the next)."""
        return [m for m in self._decoder.parse_buffer(data) or [] if m.get_type() != "BAD_DATA"]


class Peer(Protocol):
    """The far end of a ``MemoryLink``, e.g. a scripted vehicle: it takes the bytes the ground
    station sends, gives the bytes it has to send, and lets a second of its own time pass
    (its heartbeat, a re-request) when the ground station waits for it."""

    def receive(self, data: bytes) -> None: ...

    def transmit(self) -> bytes: ...

    def tick(self) -> None: ...


class MemoryLink:
    """A ``Link`` to a peer in the same process, every message through pymavlink's encoder and
    decoder as on a real link, and no waiting: when nothing is there to read, the peer's next
    second passes (``Peer.tick``) instead of the timeout, so the tests of the protocol's
    retries and timeouts run in milliseconds."""

    def __init__(self, vehicle: Vehicle, peer: Peer) -> None:
        self.vehicle, self.peer = vehicle, peer
        self.heard: set[tuple[int, int]] = set()
        self.terrain: TerrainServer | None = None
        self.closed = False
        self._codec = Codec(GCS_SYSTEM, GCS_COMPONENT)
        self._received: deque[Message] = deque()

    def send(self, msg: Message) -> None:
        self.peer.receive(self._codec.pack(msg))

    def _next(self, types: Sequence[str]) -> Message | None:
        """The next message of ``types`` from our vehicle; others are dropped, as a real link's
        ``recv_match`` drops them."""
        self._received.extend(self._codec.unpack(self.peer.transmit()))
        while self._received:
            msg = self._received.popleft()
            if _ours(self, msg) and not _served(self, msg) and msg.get_type() in types:
                return msg
        return None

    def recv(self, types: Sequence[str], timeout: float) -> Message | None:
        """The next message of ``types``; if there is none, one of the peer's seconds passes
        and what it sent then is read (``timeout`` is not waited)."""
        if (msg := self._next(types)) is not None:
            return msg
        self.peer.tick()
        return self._next(types)

    def drain(self, types: Sequence[str]) -> list[Message]:
        """Every message of ``types`` the peer has sent so far (no time passes)."""
        out = []
        while (msg := self._next(types)) is not None:
            out.append(msg)
        return out

    def close(self) -> None:
        self.closed = True
