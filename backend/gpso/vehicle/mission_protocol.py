"""The MAVLink mission protocol: upload to the drones, with readback verification.

Per vehicle: open its link (``gpso.vehicle.link``), wait for the vehicle's heartbeat (it names
the autopilot), optionally clear its mission, then run the mission protocol: MISSION_COUNT →
answer each MISSION_REQUEST_INT or MISSION_REQUEST with MISSION_ITEM_INT → MISSION_ACK; and read the
mission back (MISSION_REQUEST_LIST → MISSION_COUNT → one request per item) to compare it as the
autopilot keeps it (gpso.vehicle.readback: ArduPilot's own home in slot 0, normalised frames, kept
parameters).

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

import time
from collections.abc import Callable
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field

from pymavlink.dialects.v20 import common as mavlink

from gpso.core.types import UploadOutcome
from gpso.vehicle.layout import Mission, MissionItem
from gpso.vehicle.link import Link, MavlinkLink, Message, Vehicle, heard_note
from gpso.vehicle.readback import autopilot_of, difference

__all__ = [
    "HeartbeatTimeout",
    "MissionUploadError",
    "ProtocolTimeout",
    "Rejected",
    "Timeouts",
    "UploadResult",
    "VerifyMismatch",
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


#: The mission list every message here is about (not the fence, not the rally points).
MISSION = mavlink.MAV_MISSION_TYPE_MISSION
_NACK: dict[int, str] = {
    v: k.removeprefix("MAV_MISSION_").lower().replace("_", " ")
    for k, v in vars(mavlink).items()
    if k.startswith("MAV_MISSION_") and isinstance(v, int) and "TYPE" not in k
}


#: NACKs a vehicle sends for a stray message and then goes on with the transfer: ArduPilot's
#: INVALID_SEQUENCE for a duplicate item; PX4's ERROR for a MISSION_COUNT while it receives, or
#: for an item once the transfer is complete (mavlink_mission.cpp).
_STRAY_NACKS = frozenset({mavlink.MAV_MISSION_INVALID_SEQUENCE, mavlink.MAV_MISSION_ERROR})


def _nack_name(code: int) -> str:
    return _NACK.get(code, f"code {code}")


def _item(link: Link, item: MissionItem) -> Message:
    """The MISSION_ITEM_INT of ``item`` for the link's vehicle: latitude and longitude in 1e-7°,
    whichever request asked for it. A float MISSION_ITEM would carry them as float32 degrees,
    about 1 m at these latitudes, and ArduPilot truncates its conversion back
    (``AP_Mission::convert_MISSION_ITEM_to_MISSION_ITEM_INT``), so the mission would never read
    back as sent; ArduPilot takes MISSION_ITEM_INT in answer to either request, and
    QGroundControl answers both with it (src/MissionManager/PlanManager.cc,
    ``_handleMissionRequest``)."""
    v = link.vehicle
    return mavlink.MAVLink_mission_item_int_message(
        target_system=v.system_id,
        target_component=v.component_id,
        seq=item.seq,
        frame=item.frame,
        command=item.command,
        current=item.current,
        autocontinue=item.autocontinue,
        param1=item.param1,
        param2=item.param2,
        param3=item.param3,
        param4=item.param4,
        x=round(item.lat_deg * 1e7),
        y=round(item.lon_deg * 1e7),
        z=item.alt_m,
        mission_type=MISSION,
    )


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
    answered again whenever it comes (a duplicate or a re-request is never a failure), always
    with MISSION_ITEM_INT (``_item``); the NACKs a vehicle sends for a stray message and then goes
    on (``_STRAY_NACKS``: ArduPilot's INVALID_SEQUENCE for a duplicate item, PX4's ERROR for a late
    duplicate of the count or an item after the transfer) are ignored while it keeps requesting, and
    named if it then falls silent; silence re-sends the count or the last item, and only progress (a
    new item requested) resets the count of silent waits, so a vehicle that keeps re-requesting
    cannot hold the upload past ``sends_per_item`` or the clock.
    """
    v = link.vehicle
    n = len(items)

    def send_count() -> None:
        link.send(mavlink.MAVLink_mission_count_message(v.system_id, v.component_id, n, MISSION))

    send_count()
    sends = [0] * n
    highest, silent = -1, 0
    stray = ""  # the last NACK ignored, named if the vehicle then falls silent
    while True:
        msg = link.recv(["MISSION_REQUEST_INT", "MISSION_REQUEST", "MISSION_ACK"], clock.wait())
        if msg is None:
            silent += 1
            if silent > t.retries:
                if highest == n - 1:
                    return False
                held = max(highest, 0)
                raise ProtocolTimeout(
                    f"no answer after {held} of {n} items{stray}", partial=highest >= 0
                )
            if highest < 0:
                send_count()  # the count was lost
            elif sends[highest] < t.sends_per_item:
                link.send(_item(link, items[highest]))  # the item (or its request) was lost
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
            raise Rejected(
                f"vehicle rejected the mission: {_nack_name(msg.type)}", partial=highest >= 0
            )
        seq = msg.seq
        if not 0 <= seq < n:
            raise Rejected(f"vehicle asked for item {seq} of {n}", partial=highest >= 0)
        if sends[seq] >= t.sends_per_item:
            raise ProtocolTimeout(
                f"item {seq} was requested {sends[seq]} times: the link loses too much",
                partial=True,
            )
        link.send(_item(link, items[seq]))
        sends[seq] += 1
        if seq > highest:
            highest, silent = seq, 0
            progress(seq + 1, n)


class _Stalled(Exception):
    """One readback pass stopped getting answers; it is started again from the list."""

    def __init__(self, seq: int) -> None:
        super().__init__(f"item {seq} did not come back")
        self.seq = seq


def _read_pass(link: Link, t: Timeouts, clock: _Clock, items: list[Message]) -> None:
    """One readback pass: MISSION_REQUEST_LIST, then the items from ``len(items)`` on (a new
    count starts over), appended to ``items``; _Stalled if an item does not come back."""
    v = link.vehicle
    count = None
    for _ in range(t.retries + 1):
        link.send(
            mavlink.MAVLink_mission_request_list_message(v.system_id, v.component_id, MISSION)
        )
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
            kind = (
                mavlink.MAVLink_mission_request_message
                if legacy
                else mavlink.MAVLink_mission_request_int_message
            )
            link.send(kind(v.system_id, v.component_id, seq, MISSION))
            msg = link.recv(["MISSION_ITEM_INT", "MISSION_ITEM"], clock.wait())
            while msg is not None and msg.seq != seq:  # a stale or duplicate answer
                msg = link.recv(["MISSION_ITEM_INT", "MISSION_ITEM"], clock.wait())
            if msg is not None:
                items.append(msg)
                break
        else:
            raise _Stalled(seq)


def _read_back(link: Link, t: Timeouts, clock: _Clock) -> list[Message]:
    """The vehicle's mission, item by item. A stalled pass starts again from
    MISSION_REQUEST_LIST and goes on from the item it stalled at (``retries`` times), all
    within the clock; the readback is acknowledged at the end."""
    items: list[Message] = []
    for restart in range(t.retries + 1):
        try:
            _read_pass(link, t, clock, items)
            break
        except _Stalled as e:
            if restart == t.retries:
                raise ProtocolTimeout(f"{e} (in {t.retries + 1} readbacks)", partial=True) from None
    v = link.vehicle
    link.send(
        mavlink.MAVLink_mission_ack_message(
            v.system_id, v.component_id, mavlink.MAV_MISSION_ACCEPTED, MISSION
        )
    )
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
    as ``autopilot`` keeps it (default: the one the vehicle's heartbeat names;
    gpso.vehicle.readback); never raises, never runs past ``timeouts.total_s``."""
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
            link.send(
                mavlink.MAVLink_mission_clear_all_message(
                    vehicle.system_id, vehicle.component_id, MISSION
                )
            )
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
        return upload_mission(
            v,
            by_id[v.uav_id],
            clear=clear,
            timeouts=timeouts,
            progress=lambda s, n: report(v.uav_id, s, n),
            connect=connect,
        )

    with ThreadPoolExecutor(max(1, len(vehicles))) as pool:
        return list(pool.map(one, vehicles))
