"""Mission upload to the drones over MAVLink (pymavlink), with readback verification.

Per vehicle: open the connection (``udpin:``, ``udpout:``, ``tcp:``, ``/dev/tty…:baud``), send
the ground station's own 1 Hz HEARTBEAT (a vehicle listening with ``udpin`` learns our address
from it), wait for the vehicle's heartbeat, optionally clear its mission, then run the mission
protocol: MISSION_COUNT → answer each MISSION_REQUEST_INT / MISSION_REQUEST with its
MISSION_ITEM_INT → MISSION_ACK; and read the mission back (MISSION_REQUEST_LIST → MISSION_COUNT
→ MISSION_REQUEST_INT per item) to compare it item by item. Every wait has a timeout; lost
messages are sent again a bounded number of times.

Errors (``MissionUploadError`` and below):

    MissionUploadError
    ├── HeartbeatTimeout    no heartbeat from the vehicle in time (nothing was sent)
    ├── ProtocolTimeout     the vehicle stopped answering mid-upload or mid-readback
    ├── Rejected            the vehicle answered MISSION_ACK with an error (the NACK's name)
    └── VerifyMismatch      the mission read back differs from the one sent

A failure after the vehicle accepted the count ("partial") leaves its mission in an unknown
state, and the result says so.
"""

from __future__ import annotations

import threading
import time
from collections.abc import Callable
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field
from typing import Any, Protocol

from pymavlink import mavutil
from pymavlink.dialects.v20 import common as mavlink

from gpso.mission import Mission, MissionItem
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
    """How long to wait for the vehicle's heartbeat and for each reply, and how often to send
    a lost message again."""

    heartbeat_s: float = 5.0
    reply_s: float = 1.5
    retries: int = 5


_NACK = {
    v: k.removeprefix("MAV_MISSION_").lower().replace("_", " ")
    for k, v in vars(mavlink).items()
    if k.startswith("MAV_MISSION_") and isinstance(v, int) and "TYPE" not in k
}


def _nack_name(code: int) -> str:
    return _NACK.get(code, f"code {code}")


class Link(Protocol):
    """What the upload needs from a connection to one vehicle: send a message by its pymavlink
    name (``"mission_count"`` → ``mav.mission_count_send``), receive the next message of some
    types from that vehicle (None after the timeout), close. ``MavlinkLink`` in production; the
    unit tests script a vehicle behind it."""

    vehicle: Vehicle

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
            if msg is not None and msg.get_srcSystem() == self.vehicle.system_id:
                return msg
        return None

    def close(self) -> None:
        self._stop.set()
        self._beat.join(timeout=2)
        self.conn.close()


def _to_msg_fields(item: MissionItem) -> tuple[Any, ...]:
    return (
        item.seq, item.frame, item.command, item.current, item.autocontinue, item.param1,
        item.param2, item.param3, item.param4, round(item.lat_deg * 1e7),
        round(item.lon_deg * 1e7), item.alt_m,
    )  # fmt: skip


def _send_items(
    link: Link, items: list[MissionItem], t: Timeouts, progress: Callable[[int, int], None]
) -> int:
    v = link.vehicle
    n = len(items)
    link.send("mission_count", v.system_id, v.component_id, n, mavlink.MAV_MISSION_TYPE_MISSION)
    sent: set[int] = set()
    misses = 0
    while True:
        msg = link.recv(["MISSION_REQUEST_INT", "MISSION_REQUEST", "MISSION_ACK"], t.reply_s)
        if msg is None:
            misses += 1
            if misses > t.retries:
                raise ProtocolTimeout(
                    f"no answer after {len(sent)} of {n} items", partial=bool(sent)
                )
            if not sent:  # the count was lost: send it again
                link.send("mission_count", v.system_id, v.component_id, n,
                          mavlink.MAV_MISSION_TYPE_MISSION)  # fmt: skip
            continue
        misses = 0
        if msg.get_type() == "MISSION_ACK":
            if msg.type == mavlink.MAV_MISSION_ACCEPTED and len(sent) == n:
                return n
            if msg.type == mavlink.MAV_MISSION_ACCEPTED:
                continue  # an ACK of something earlier (e.g. the clear)
            raise Rejected(f"vehicle rejected the mission: {_nack_name(msg.type)}",
                           partial=bool(sent))  # fmt: skip
        seq = msg.seq
        if not 0 <= seq < n:
            raise Rejected(f"vehicle asked for item {seq} of {n}", partial=bool(sent))
        link.send("mission_item_int", v.system_id, v.component_id, *_to_msg_fields(items[seq]),
                  mavlink.MAV_MISSION_TYPE_MISSION)  # fmt: skip
        sent.add(seq)
        progress(len(sent), n)


def _read_back(link: Link, t: Timeouts) -> list[Any]:
    v = link.vehicle
    count = None
    for _ in range(t.retries + 1):
        link.send("mission_request_list", v.system_id, v.component_id,
                  mavlink.MAV_MISSION_TYPE_MISSION)  # fmt: skip
        count = link.recv(["MISSION_COUNT"], t.reply_s)
        if count is not None:
            break
    if count is None:
        raise ProtocolTimeout("no MISSION_COUNT when reading the mission back", partial=True)
    items = []
    for seq in range(count.count):
        for _ in range(t.retries + 1):
            link.send("mission_request_int", v.system_id, v.component_id, seq,
                      mavlink.MAV_MISSION_TYPE_MISSION)  # fmt: skip
            msg = link.recv(["MISSION_ITEM_INT"], t.reply_s)
            if msg is not None and msg.seq == seq:
                items.append(msg)
                break
        else:
            raise ProtocolTimeout(f"item {seq} did not come back", partial=True)
    link.send("mission_ack", v.system_id, v.component_id, mavlink.MAV_MISSION_ACCEPTED,
              mavlink.MAV_MISSION_TYPE_MISSION)  # fmt: skip
    return items


def _compare(sent: list[MissionItem], got: list[Any]) -> None:
    if len(got) != len(sent):
        raise VerifyMismatch(f"read back {len(got)} items, sent {len(sent)}", partial=True)
    for it, msg in zip(sent, got, strict=True):
        want = _to_msg_fields(it)
        have = (msg.seq, msg.frame, msg.command, msg.current, msg.autocontinue, msg.param1,
                msg.param2, msg.param3, msg.param4, msg.x, msg.y, msg.z)  # fmt: skip
        for name, a, b in zip(("seq", "frame", "command"), want[:3], have[:3], strict=True):
            if a != b:
                message = f"item {it.seq}: {name} {b} read back, {a} sent"
                raise VerifyMismatch(message, partial=True)
        if want[9:11] != have[9:11] or abs(want[11] - have[11]) > 0.01:
            raise VerifyMismatch(f"item {it.seq}: position differs when read back", partial=True)
        if abs(want[6] - have[6]) > 1e-4:
            raise VerifyMismatch(f"item {it.seq}: param2 differs when read back", partial=True)


def upload_mission(
    vehicle: Vehicle,
    mission: Mission,
    *,
    clear: bool = True,
    timeouts: Timeouts | None = None,
    progress: Callable[[int, int], None] | None = None,
    connect: Callable[[Vehicle], Link] = MavlinkLink,
) -> UploadResult:
    """Upload one mission over ``connect(vehicle)`` and verify it by reading it back; never
    raises, never hangs."""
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
        if link.recv(["HEARTBEAT"], t.heartbeat_s) is None:
            raise HeartbeatTimeout(
                f"no heartbeat from system {vehicle.system_id} on {vehicle.connection} within "
                f"{t.heartbeat_s:g} s"
            )
        if clear:
            link.send("mission_clear_all", vehicle.system_id, vehicle.component_id,
                      mavlink.MAV_MISSION_TYPE_MISSION)  # fmt: skip
            link.recv(["MISSION_ACK"], t.reply_s)
        _send_items(link, mission.items, t, counted)
        _compare(mission.items, _read_back(link, t))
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
