"""Mission upload to the drones over MAVLink (pymavlink), with readback verification.

Per vehicle: open the connection (``udpin:``, ``udpout:``, ``tcp:``, ``/dev/tty…:baud``), send
the ground station's own 1 Hz HEARTBEAT (a vehicle listening with ``udpin`` learns our address
from it), wait for the vehicle's heartbeat (it names the autopilot), optionally clear its
mission, then run the mission protocol: MISSION_COUNT → answer each MISSION_REQUEST_INT (or the
legacy MISSION_REQUEST, with MISSION_ITEM) → MISSION_ACK; and read the mission back
(MISSION_REQUEST_LIST → MISSION_COUNT → one request per item) to compare it as the autopilot
keeps it (gpso.readback: ArduPilot's own home in slot 0, normalised frames, kept parameters).

Made for real links and real autopilots: duplicates and stale messages are answered or skipped
by sequence, never counted as failures; ArduPilot's INVALID_SEQUENCE NACK for a duplicate is
tolerated; silence re-sends the count or the last item; a lost final ACK is resolved by the
readback; a stalled readback starts again from the list and goes on where it stalled; one item
is sent at most ``Timeouts.sends_per_item`` times and one vehicle's whole upload and readback
takes at most ``Timeouts.total_s`` (60 s by default). The ``Link`` seam carries the messages
(``MavlinkLink`` in production; scripted vehicles in the tests).

Errors (``MissionUploadError`` and below):

    MissionUploadError
    ├── HeartbeatTimeout    no heartbeat from the vehicle in time (nothing was sent)
    ├── ProtocolTimeout     the vehicle stopped answering, or the bounds were reached
    ├── Rejected            the vehicle answered MISSION_ACK with an error (the NACK's name)
    └── VerifyMismatch      the mission read back differs from the one sent

A failure after the vehicle accepted the count ("partial") leaves its mission in an unknown
state, and the result says so.
"""

from __future__ import annotations

import re
import threading
import time
from collections.abc import Callable, Iterable
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field
from typing import Any, Protocol

from pymavlink import mavutil
from pymavlink.dialects.v20 import common as mavlink

from gpso.mission import Mission, MissionItem
from gpso.readback import autopilot_of, difference
from gpso.scenario import Plan
from gpso.types import UploadOutcome

__all__ = [
    "HeartbeatTimeout",
    "Link",
    "MavlinkLink",
    "MissionUploadError",
    "ProtocolTimeout",
    "Rejected",
    "Timeouts",
    "UploadResult",
    "Vehicle",
    "VerifyMismatch",
    "heard_note",
    "preflight",
    "upload_all",
    "upload_mission",
]


class MissionUploadError(Exception):
    """An upload that did not end with a verified mission on the vehicle."""

    def __init__(self, message: str, *, partial: bool = False) -> None:
        super().__init__(message)
        self.partial = partial


class HeartbeatTimeout(MissionUploadError):
    """No heartbeat from the vehicle in time; nothing was sent."""


class ProtocolTimeout(MissionUploadError):
    """The vehicle stopped answering during the upload or the readback."""


class Rejected(MissionUploadError):
    """The vehicle answered with a MISSION_ACK error (its name is in the message)."""


class VerifyMismatch(MissionUploadError):
    """The mission read back is not the one sent."""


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


@dataclass
class UploadResult:
    """How one vehicle's upload ended: ``verified``, ``failed`` (nothing accepted) or
    ``unknown`` (it failed after the vehicle had accepted part of the mission)."""

    uav_id: str
    status: UploadOutcome
    sent: int
    total: int
    message: str = ""
    warnings: list[str] = field(default_factory=list)


@dataclass(frozen=True)
class Timeouts:
    """How long to wait for the vehicle's heartbeat and for each reply, how many silent waits a
    stage allows, how often one item may be sent, and the bound on one vehicle's whole upload
    and readback."""

    heartbeat_s: float = 5.0
    reply_s: float = 1.5
    retries: int = 5
    sends_per_item: int = 10
    total_s: float = 60.0


_NACK = {
    v: k.removeprefix("MAV_MISSION_").lower().replace("_", " ")
    for k, v in vars(mavlink).items()
    if k.startswith("MAV_MISSION_") and isinstance(v, int) and "TYPE" not in k
}


def heard_note(system_id: int, heard: Iterable[int]) -> str:
    """`` (heard system 2: is the system id right?)`` when other systems answer on a link where
    ``system_id`` does not; empty otherwise."""
    others = sorted(set(heard) - {system_id})
    if not others:
        return ""
    return f" (heard system {', '.join(map(str, others))}: is the system id right?)"


#: NACKs a vehicle sends for a stray message and then goes on with the transfer: ArduPilot's
#: INVALID_SEQUENCE for a duplicate item; PX4's ERROR for a MISSION_COUNT while it receives, or
#: for an item once the transfer is complete (mavlink_mission.cpp).
_STRAY_NACKS = frozenset({mavlink.MAV_MISSION_INVALID_SEQUENCE, mavlink.MAV_MISSION_ERROR})


def _nack_name(code: int) -> str:
    return _NACK.get(code, f"code {code}")


class Link(Protocol):
    """What the upload needs from a connection to one vehicle: send a message by its pymavlink
    name (``"mission_count"`` → ``mav.mission_count_send``), receive the next message of some
    types from that vehicle (None after the timeout), close. ``MavlinkLink`` in production; the
    unit tests script a vehicle behind it."""

    vehicle: Vehicle
    #: System ids heard on the link (from their heartbeats), for a clear "no heartbeat".
    heard: set[int]

    def send(self, name: str, *args: Any) -> None: ...

    def recv(self, types: list[str], timeout: float) -> Any: ...

    def close(self) -> None: ...


class MavlinkLink:
    """One pymavlink connection with our heartbeat running beside it."""

    def __init__(self, vehicle: Vehicle) -> None:
        self.vehicle = vehicle
        self.conn = mavutil.mavlink_connection(
            vehicle.connection, source_system=255,
            source_component=mavlink.MAV_COMP_ID_MISSIONPLANNER, autoreconnect=False,
            dialect="common",
        )  # fmt: skip
        self.heard: set[int] = set()
        self._stop = threading.Event()
        self._lock = threading.Lock()
        self._beat = threading.Thread(target=self._heartbeat, daemon=True)
        self._beat.start()

    def _heartbeat(self) -> None:
        while not self._stop.is_set():
            with self._lock:
                self.conn.mav.heartbeat_send(mavlink.MAV_TYPE_GCS, mavlink.MAV_AUTOPILOT_INVALID,
                                             0, 0, mavlink.MAV_STATE_ACTIVE)  # fmt: skip
            self._stop.wait(1.0)

    def send(self, name: str, *args: Any) -> None:
        with self._lock:
            getattr(self.conn.mav, f"{name}_send")(*args)

    def recv(self, types: list[str], timeout: float) -> Any:
        """The next message of ``types`` from our vehicle, or None after ``timeout``."""
        deadline = time.monotonic() + timeout
        while (left := deadline - time.monotonic()) > 0:
            msg = self.conn.recv_match(type=types, blocking=True, timeout=min(left, 0.2))
            if msg is None:
                continue
            if msg.get_type() == "HEARTBEAT":
                self.heard.add(msg.get_srcSystem())
            if msg.get_srcSystem() == self.vehicle.system_id:
                return msg
        return None

    def close(self) -> None:
        self._stop.set()
        self._beat.join(timeout=2)
        self.conn.close()


def _item_fields(item: MissionItem, legacy: bool) -> tuple[Any, ...]:
    """MISSION_ITEM_INT's fields (latitude and longitude in 1e-7°), or the legacy
    MISSION_ITEM's (degrees as floats)."""
    lat, lon = (item.lat_deg, item.lon_deg) if legacy else (
        round(item.lat_deg * 1e7), round(item.lon_deg * 1e7))  # fmt: skip
    return (
        item.seq, item.frame, item.command, item.current, item.autocontinue, item.param1,
        item.param2, item.param3, item.param4, lat, lon, item.alt_m,
    )  # fmt: skip


class _Clock:
    """The one bound on a vehicle's whole upload and readback (Timeouts.total_s)."""

    def __init__(self, t: Timeouts) -> None:
        self.total_s = t.total_s
        self.end = time.monotonic() + t.total_s
        self.reply_s = t.reply_s

    def wait(self) -> float:
        """How long the next receive may wait; ProtocolTimeout once the bound is reached."""
        left = self.end - time.monotonic()
        if left <= 0:
            raise ProtocolTimeout(f"no verified mission within {self.total_s:g} s", partial=True)
        return min(self.reply_s, left)


def _send_item(link: Link, item: MissionItem, legacy: bool) -> None:
    v = link.vehicle
    name = "mission_item" if legacy else "mission_item_int"
    link.send(name, v.system_id, v.component_id, *_item_fields(item, legacy),
              mavlink.MAV_MISSION_TYPE_MISSION)  # fmt: skip


def _send_items(
    link: Link,
    items: list[MissionItem],
    t: Timeouts,
    progress: Callable[[int, int], None],
    clock: _Clock,
) -> bool:
    """Run the upload half of the mission protocol; True if the vehicle acknowledged it, False
    if every item went but the final ACK never came (the readback then decides).

    Robust to a lossy, duplicating, reordering link and to the autopilots' ways: a request is
    answered again whenever it comes (a duplicate or a re-request is never a failure), in the
    form it came in (MISSION_REQUEST → MISSION_ITEM for vehicles without the INT messages); the
    NACKs a vehicle sends for a stray message and then goes on (``_STRAY_NACKS``: ArduPilot's
    INVALID_SEQUENCE for a duplicate item, PX4's ERROR for a late duplicate of the count or an
    item after the transfer) are ignored while it keeps requesting, and named if it then falls
    silent; silence re-sends the count or the last item, and only progress (a new item
    requested) resets the count of silent waits, so a vehicle that keeps re-requesting cannot
    hold the upload past ``sends_per_item`` or the clock.
    """
    v = link.vehicle
    n = len(items)

    def send_count() -> None:
        link.send("mission_count", v.system_id, v.component_id, n,
                  mavlink.MAV_MISSION_TYPE_MISSION)  # fmt: skip

    send_count()
    sends = [0] * n
    highest, silent, legacy = -1, 0, False
    stray = ""  # the last NACK ignored, named if the vehicle then falls silent
    while True:
        msg = link.recv(["MISSION_REQUEST_INT", "MISSION_REQUEST", "MISSION_ACK"], clock.wait())
        if msg is None:
            silent += 1
            if silent > t.retries:
                if highest == n - 1:
                    return False
                held = max(highest, 0)
                raise ProtocolTimeout(f"no answer after {held} of {n} items{stray}",
                                      partial=highest >= 0)  # fmt: skip
            if highest < 0:
                send_count()  # the count was lost
            elif sends[highest] < t.sends_per_item:
                _send_item(link, items[highest], legacy)  # the item (or its request) was lost
                sends[highest] += 1
            continue
        if msg.get_type() == "MISSION_ACK":
            if msg.type == mavlink.MAV_MISSION_ACCEPTED:
                if highest == n - 1:
                    return True
                continue  # an ACK of something earlier (the clear, a previous upload)
            if msg.type in _STRAY_NACKS:  # a stray message refused; the vehicle asks again
                stray = f" (last answer: {_nack_name(msg.type)})"
                continue
            raise Rejected(f"vehicle rejected the mission: {_nack_name(msg.type)}",
                           partial=highest >= 0)  # fmt: skip
        seq = msg.seq
        if not 0 <= seq < n:
            raise Rejected(f"vehicle asked for item {seq} of {n}", partial=highest >= 0)
        if sends[seq] >= t.sends_per_item:
            raise ProtocolTimeout(f"item {seq} was requested {sends[seq]} times: the link loses "
                                  "too much", partial=True)  # fmt: skip
        legacy = msg.get_type() == "MISSION_REQUEST"
        _send_item(link, items[seq], legacy)
        sends[seq] += 1
        if seq > highest:
            highest, silent = seq, 0
            progress(seq + 1, n)


class _Stalled(Exception):
    """One readback pass stopped getting answers; it is started again from the list."""

    def __init__(self, seq: int) -> None:
        super().__init__(f"item {seq} did not come back")
        self.seq = seq


def _read_pass(link: Link, t: Timeouts, clock: _Clock, items: list[Any]) -> None:
    """One readback pass: MISSION_REQUEST_LIST, then the items from ``len(items)`` on (a new
    count starts over), appended to ``items``; _Stalled if an item does not come back."""
    v = link.vehicle
    count = None
    for _ in range(t.retries + 1):
        link.send("mission_request_list", v.system_id, v.component_id,
                  mavlink.MAV_MISSION_TYPE_MISSION)  # fmt: skip
        count = link.recv(["MISSION_COUNT"], clock.wait())
        if count is not None:
            break
    if count is None:
        raise ProtocolTimeout("no MISSION_COUNT when reading the mission back", partial=True)
    if len(items) > count.count:
        items.clear()
    legacy = bool(items) and items[0].get_type() == "MISSION_ITEM"
    for seq in range(len(items), count.count):
        for attempt in range(t.retries + 1):
            if seq == 0 and attempt == (t.retries + 1) // 2:
                legacy = True  # no MISSION_ITEM_INT yet: try the vehicle in the legacy form
            name = "mission_request" if legacy else "mission_request_int"
            link.send(name, v.system_id, v.component_id, seq, mavlink.MAV_MISSION_TYPE_MISSION)
            msg = link.recv(["MISSION_ITEM_INT", "MISSION_ITEM"], clock.wait())
            while msg is not None and msg.seq != seq:  # a stale or duplicate answer
                msg = link.recv(["MISSION_ITEM_INT", "MISSION_ITEM"], clock.wait())
            if msg is not None:
                items.append(msg)
                break
        else:
            raise _Stalled(seq)


def _read_back(link: Link, t: Timeouts, clock: _Clock) -> list[Any]:
    """The vehicle's mission, item by item. A stalled pass starts again from
    MISSION_REQUEST_LIST and goes on from the item it stalled at (``retries`` times), all
    within the clock; the readback is acknowledged at the end."""
    items: list[Any] = []
    for restart in range(t.retries + 1):
        try:
            _read_pass(link, t, clock, items)
            break
        except _Stalled as e:
            if restart == t.retries:
                raise ProtocolTimeout(f"{e} (in {t.retries + 1} readbacks)",
                                      partial=True) from None  # fmt: skip
    v = link.vehicle
    link.send("mission_ack", v.system_id, v.component_id, mavlink.MAV_MISSION_ACCEPTED,
              mavlink.MAV_MISSION_TYPE_MISSION)  # fmt: skip
    return items


def upload_mission(
    vehicle: Vehicle,
    mission: Mission,
    *,
    clear: bool = True,
    timeouts: Timeouts | None = None,
    progress: Callable[[int, int], None] | None = None,
    connect: Callable[[Vehicle], Link] = MavlinkLink,
    autopilot: str | None = None,
) -> UploadResult:
    """Upload one mission over ``connect(vehicle)`` and verify it by reading it back, compared
    as ``autopilot`` keeps it (default: the one the vehicle's heartbeat names; gpso.readback);
    never raises, never runs past ``timeouts.total_s``."""
    t = timeouts or Timeouts()
    report = progress or (lambda _sent, _total: None)
    total, sent = len(mission.items), 0

    def counted(done: int, n: int) -> None:
        nonlocal sent
        sent = done
        report(done, n)

    try:
        link = connect(vehicle)
    except Exception as e:  # a bad connection string, a missing serial port
        reason = f"cannot open {vehicle.connection}: {e}"
        return UploadResult(vehicle.uav_id, "failed", 0, total, reason)
    try:
        heartbeat = link.recv(["HEARTBEAT"], t.heartbeat_s)
        if heartbeat is None:
            raise HeartbeatTimeout(
                f"no heartbeat from system {vehicle.system_id} on {vehicle.connection} within "
                f"{t.heartbeat_s:g} s{heard_note(vehicle.system_id, link.heard)}"
            )
        clock = _Clock(t)
        if clear:
            link.send("mission_clear_all", vehicle.system_id, vehicle.component_id,
                      mavlink.MAV_MISSION_TYPE_MISSION)  # fmt: skip
            link.recv(["MISSION_ACK"], clock.wait())
        _send_items(link, mission.items, t, counted, clock)
        kept_by = autopilot or autopilot_of(heartbeat)
        if problem := difference(mission.items, _read_back(link, t, clock), kept_by):
            raise VerifyMismatch(problem, partial=True)
        counted(total, total)
        return UploadResult(vehicle.uav_id, "verified", sent, total, "", mission.warnings)
    except MissionUploadError as e:
        status: UploadOutcome = "unknown" if e.partial else "failed"
        message = str(e) + (" (vehicle mission state unknown)" if e.partial else "")
        return UploadResult(vehicle.uav_id, status, sent, total, message, mission.warnings)
    finally:
        link.close()


def preflight(plan: Plan, vehicles: list[Vehicle]) -> list[str]:
    """Reasons to refuse an upload that are about the fleet: UAVs without a vehicle (or vehicles
    without a UAV), two UAVs on one system id, waypoints outside the altitude band. Whether the
    plan is safe to fly is ``gpso.mission.release_check``'s question."""
    problems = []
    ids = {u.id for u in plan.uavs}
    mapped = [v.uav_id for v in vehicles]
    if missing := sorted(ids - set(mapped)):
        problems.append(f"no vehicle given for UAV(s) {', '.join(missing)}")
    if unknown := sorted(set(mapped) - ids):
        problems.append(f"the plan has no UAV(s) {', '.join(unknown)}")
    if len(set(mapped)) != len(mapped):
        problems.append("a UAV is mapped to two vehicles")
    sysids = [(v.connection, v.system_id) for v in vehicles]
    if len({sid for _, sid in sysids}) != len(sysids):
        problems.append("each vehicle needs its own system id")
    band = plan.scenario.altitude
    for u in plan.uavs:
        for k, (_, _, z) in enumerate(u.waypoints):
            if not band.h_min_m - 1e-9 <= z <= band.h_max_m + 1e-9:
                problems.append(f"{u.id} waypoint {k} at {z:.1f} m AGL is outside the band "
                                f"[{band.h_min_m}, {band.h_max_m}]")  # fmt: skip
                break
    return problems


def upload_all(
    vehicles: list[Vehicle],
    missions: list[Mission],
    *,
    clear: bool = True,
    timeouts: Timeouts | None = None,
    progress: Callable[[str, int, int], None] | None = None,
    connect: Callable[[Vehicle], Link] = MavlinkLink,
) -> list[UploadResult]:
    """Upload every UAV's mission to its vehicle, all at once; results in vehicle order."""
    by_id = {m.uav_id: m for m in missions}
    report = progress or (lambda _uav, _sent, _total: None)

    def one(v: Vehicle) -> UploadResult:
        return upload_mission(v, by_id[v.uav_id], clear=clear, timeouts=timeouts,
                              progress=lambda s, n: report(v.uav_id, s, n),
                              connect=connect)  # fmt: skip

    with ThreadPoolExecutor(max(1, len(vehicles))) as pool:
        return list(pool.map(one, vehicles))
