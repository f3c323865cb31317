"""The MAVLink mission protocol: upload to the drones, with readback verification.

Per vehicle: open its link (``gpso.vehicle.link``), identify it (``gpso.vehicle.identity``: its
autopilot's heartbeat and AUTOPILOT_VERSION), refuse if it is armed (unless the operator
overrode that) or is another autopilot than the mission is laid out for, clear its mission
(the answer honoured: ArduPilot refuses while its mission runs), then run the mission protocol:
MISSION_COUNT → answer each MISSION_REQUEST_INT or MISSION_REQUEST → MISSION_ACK; and read the
mission back (MISSION_REQUEST_LIST → MISSION_COUNT → one request per item) to compare it as the
autopilot keeps it (``gpso.vehicle.readback``).

Items go as MISSION_ITEM_INT in answer to either request (latitude and longitude in 1e-7°, as
QGroundControl does: src/MissionManager/PlanManager.cc ``_handleMissionRequest``; ArduPilot asks
with the non-INT MISSION_REQUEST and takes either item, and converting a float MISSION_ITEM it
truncates the degrees in float32: AP_Mission.cpp ``convert_MISSION_ITEM_to_MISSION_ITEM_INT``).
Only a vehicle whose AUTOPILOT_VERSION says it does not take MISSION_ITEM_INT gets MISSION_ITEM,
with the plain frames, read back with MISSION_REQUEST and compared at float32 resolution; nothing
here switches a vehicle's mode for its next upload.

Made for real links and real autopilots: duplicates and stale messages are answered or skipped
by sequence, never counted as failures; the NACKs a vehicle sends for a stray message while it
goes on (ArduPilot's INVALID_SEQUENCE for a duplicate item, its ERROR for one after the transfer;
PX4's ERROR for a late duplicate of the count) are tolerated while it keeps requesting; silence
re-sends the count or the last item; a lost final ACK is resolved by the readback; a readback
that stalls or is refused starts again from the list and item 0 (PX4 answers only the next item
or the one before: mavlink_mission.cpp ``handle_mission_request_both``); messages addressed to
another station or about another mission type are ignored; one item is sent at most
``Timeouts.sends_per_item`` times and one vehicle's whole upload and readback takes at most
``Timeouts.total_s`` (60 s by default). Every refusal is reported with the firmware's meaning
(MAV_MISSION_RESULT's description).

Errors (``MissionUploadError`` and below):

    MissionUploadError
    ├── HeartbeatTimeout    no heartbeat from the vehicle in time (nothing was sent)
    ├── NotAllowed          armed, or another autopilot than the layout's (nothing was sent)
    ├── ProtocolTimeout     the vehicle stopped answering, or the bounds were reached
    ├── Rejected            the vehicle answered MISSION_ACK with an error (its meaning)
    └── VerifyMismatch      the mission read back differs from the one sent

A failure after the vehicle accepted the count ("partial") leaves its mission in an unknown
state, and the result says so.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field

from pymavlink.dialects.v20 import common as mavlink

from gpso.core.types import UploadOutcome
from gpso.vehicle.identity import Identity, identify
from gpso.vehicle.layout import PLAIN_FRAME, Mission, MissionItem
from gpso.vehicle.link import Link, MavlinkLink, Message, TerrainServer, Vehicle, heard_note
from gpso.vehicle.readback import difference
from gpso.vehicle.terrain_check import TERRAIN_WAIT_S, TerrainNotLoaded, await_terrain

__all__ = [
    "HeartbeatTimeout",
    "MissionUploadError",
    "NotAllowed",
    "ProtocolTimeout",
    "Rejected",
    "Timeouts",
    "UploadResult",
    "VerifyMismatch",
    "clear_mission",
    "meaning",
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


class NotAllowed(MissionUploadError):
    """The vehicle is armed, or runs another autopilot than the mission is for; nothing was
    sent."""


class ProtocolTimeout(MissionUploadError):
    """The vehicle stopped answering during the upload or the readback."""


class Rejected(MissionUploadError):
    """The vehicle answered with a MISSION_ACK error (its meaning is in the message)."""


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
    stage allows (``retries × reply_s`` of silence, however short each wait is on a fast link),
    how often the vehicle may ask for one item, the bound on one vehicle's whole upload and
    readback, and on the wait for its terrain before a terrain-frame mission
    (``terrain_check``)."""

    heartbeat_s: float = 5.0
    reply_s: float = 1.5
    retries: int = 5
    sends_per_item: int = 10
    total_s: float = 60.0
    terrain_s: float = TERRAIN_WAIT_S


#: The mission list every message here is about (not the fence, not the rally points).
MISSION = mavlink.MAV_MISSION_TYPE_MISSION
#: NACKs a vehicle sends for a stray message and then goes on with the transfer: ArduPilot's
#: INVALID_SEQUENCE for a duplicate item and ERROR for one after the transfer is complete
#: (MissionItemProtocol::handle_mission_item, GCS_Common.cpp handle_mission_item); PX4's ERROR
#: for a MISSION_COUNT while it receives (mavlink_mission.cpp handle_mission_count).
_STRAY_NACKS = frozenset({mavlink.MAV_MISSION_INVALID_SEQUENCE, mavlink.MAV_MISSION_ERROR})
_RESULTS = mavlink.enums["MAV_MISSION_RESULT"]
#: How many transfers one upload may start (the vehicle may give one up on a lossy link).
TRANSFERS = 3


def meaning(code: int) -> str:
    """A MISSION_ACK result as the firmware means it: ``invalid param4 (param4 has an invalid
    value.)``."""
    entry = _RESULTS.get(code)
    if entry is None:
        return f"result {code}"
    name = entry.name.removeprefix("MAV_MISSION_").lower().replace("_", " ")
    return f"{name} ({entry.description.rstrip('.')})"


def _about_the_mission(msg: Message) -> bool:
    """Whether a mission-protocol message is about the mission list (not fence, not rally)."""
    return bool(getattr(msg, "mission_type", MISSION) == MISSION)


def _item(link: Link, item: MissionItem, as_int: bool) -> Message:
    """``item`` for the link's vehicle: MISSION_ITEM_INT (1e-7°) — or, for a vehicle that does
    not take it, MISSION_ITEM with float32 degrees and the plain frame."""
    v = link.vehicle
    fields = {
        "target_system": v.system_id,
        "target_component": v.component_id,
        "seq": item.seq,
        "command": item.command,
        "current": item.current,
        "autocontinue": item.autocontinue,
        "param1": item.param1,
        "param2": item.param2,
        "param3": item.param3,
        "param4": item.param4,
        "z": item.alt_m,
        "mission_type": MISSION,
    }
    if as_int:
        return mavlink.MAVLink_mission_item_int_message(
            frame=item.frame, x=round(item.lat_deg * 1e7), y=round(item.lon_deg * 1e7), **fields
        )
    return mavlink.MAVLink_mission_item_message(
        frame=PLAIN_FRAME.get(item.frame, item.frame), x=item.lat_deg, y=item.lon_deg, **fields
    )


class _Clock:
    """The one bound on a vehicle's whole upload and readback (``Timeouts.total_s``), and how
    long one reply is waited for before asking again: four round trips as measured on this link
    (smoothed as TCP does, RFC 6298, and sampled only from first sends: Karn's rule), between
    ``FLOOR_S`` and ``Timeouts.reply_s``. A fast link is asked again sooner; a stage's patience
    stays ``retries × reply_s`` of silence (``patience``), however short each wait."""

    FLOOR_S = 0.2

    def __init__(self, t: Timeouts) -> None:
        self.total_s = t.total_s
        self.end = time.monotonic() + t.total_s
        self.reply_s, self.retries = t.reply_s, t.retries
        self.srtt: float | None = None
        self._asked: float | None = None

    def asked(self, first: bool = True) -> None:
        """Something that expects an answer was just sent (``first``: not a resend)."""
        self._asked = time.monotonic() if first else None

    def answered(self) -> None:
        """An answer came: one round-trip sample, if the question was a first send."""
        if self._asked is not None:
            rtt = time.monotonic() - self._asked
            self.srtt = rtt if self.srtt is None else 0.875 * self.srtt + 0.125 * rtt
            self._asked = None

    def _reply_wait(self) -> float:
        if self.srtt is None:
            return self.reply_s
        return min(self.reply_s, max(self.FLOOR_S, 4.0 * self.srtt))

    def wait(self) -> float:
        """How long the next receive may wait; ProtocolTimeout once the bound is reached."""
        left = self.end - time.monotonic()
        if left <= 0:
            raise ProtocolTimeout(f"no verified mission within {self.total_s:g} s", partial=True)
        return min(self._reply_wait(), left)

    @property
    def patience(self) -> int:
        """How many silent waits in a row a stage allows: ``retries × reply_s`` of silence."""
        return max(self.retries, math.ceil(self.retries * self.reply_s / self._reply_wait() - 1e-9))


def _clear(link: Link, t: Timeouts, clock: _Clock) -> None:
    """MISSION_CLEAR_ALL, sent again on silence, its answer honoured: a refusal ends the upload
    before anything is sent (ArduPilot refuses while its mission runs or another upload is in
    progress: MissionItemProtocol::handle_mission_clear_all, AP_Mission::clear)."""
    v = link.vehicle
    attempt = 0
    while attempt <= clock.patience:
        link.send(mavlink.MAVLink_mission_clear_all_message(v.system_id, v.component_id, MISSION))
        clock.asked(first=attempt == 0)
        attempt += 1
        ack = link.recv(["MISSION_ACK"], clock.wait())
        while ack is not None and not _about_the_mission(ack):
            ack = link.recv(["MISSION_ACK"], clock.wait())
        if ack is None:
            continue
        clock.answered()
        if ack.type == mavlink.MAV_MISSION_ACCEPTED:
            return
        raise Rejected(
            f"the vehicle refused to clear its mission: {meaning(ack.type)} — ArduPilot "
            "refuses while its mission runs or another station uploads"
        )
    raise ProtocolTimeout(
        "no answer to MISSION_CLEAR_ALL (PX4 ignores it during another transfer)", partial=True
    )


class _Restart(Exception):
    """The vehicle ended the transfer on its own (it timed out: OPERATION_CANCELLED, or it no
    longer receives); the upload starts again from MISSION_COUNT."""

    def __init__(self, reason: str) -> None:
        super().__init__(reason)
        self.reason = reason


def _send_items(
    link: Link,
    items: list[MissionItem],
    t: Timeouts,
    progress: Callable[[int, int], None],
    clock: _Clock,
    as_int: bool,
) -> bool:
    """Run the upload half of the mission protocol; True if the vehicle acknowledged it, False
    if every item went but the final ACK never came (the readback then decides).

    Robust to a lossy, duplicating, reordering link and to the autopilots' ways: a request is
    answered again whenever it comes (a duplicate or a re-request is never a failure); the NACKs
    a vehicle sends for a stray message and then goes on (``_STRAY_NACKS``) are ignored while it
    keeps requesting; any other NACK ends the upload, naming the item and the firmware's
    meaning. Silence re-sends the count, or the last item requested *and* the next one (an item
    needs no request: ArduPilot and PX4 take the one they wait for, and ignore or NACK another;
    so a lost request costs one silent wait, not the vehicle's own re-request period). Only
    progress resets the count of silent waits, so a vehicle that keeps re-requesting cannot hold
    the upload past ``sends_per_item`` or the clock. _Restart when the vehicle gave the transfer
    up (OPERATION_CANCELLED, or a stray NACK followed by silence: it no longer receives).
    """
    v = link.vehicle
    n = len(items)

    def send_count(first: bool) -> None:
        link.send(mavlink.MAVLink_mission_count_message(v.system_id, v.component_id, n, MISSION))
        clock.asked(first)

    def send(seq: int) -> None:
        link.send(_item(link, items[seq], as_int))
        clock.asked(first=sends[seq] == 0)
        sends[seq] += 1

    sends = [0] * n  # items sent, per seq
    requested = [0] * n  # the vehicle's requests, per seq
    send_count(first=True)
    highest, silent = -1, 0
    stray = ""  # the last NACK ignored, named if the vehicle then falls silent
    while True:
        msg = link.recv(["MISSION_REQUEST_INT", "MISSION_REQUEST", "MISSION_ACK"], clock.wait())
        if msg is None:
            silent += 1
            if silent > clock.patience:
                if highest == n - 1 or (n and sends[-1]):
                    return False
                if stray and highest >= 0:
                    raise _Restart(f"it stopped receiving{stray}")
                held = max(highest, 0)
                raise ProtocolTimeout(
                    f"no answer after {held} of {n} items{stray}", partial=highest >= 0
                )
            if highest < 0:
                send_count(first=False)  # the count was lost
                continue
            for seq in (highest, highest + 1):  # the item, or the next one's request, was lost
                if seq < n:
                    send(seq)
            continue
        if not _about_the_mission(msg):
            continue
        clock.answered()
        if msg.get_type() == "MISSION_ACK":
            if msg.type == mavlink.MAV_MISSION_ACCEPTED:
                if highest == n - 1 or (n and sends[-1]):
                    return True
                continue  # an ACK of something earlier (the clear, a previous upload)
            if msg.type in _STRAY_NACKS:  # a stray message refused; the vehicle asks again
                stray = f" (last answer: {meaning(msg.type)})"
                continue
            if msg.type == mavlink.MAV_MISSION_OPERATION_CANCELLED:
                raise _Restart(f"it cancelled the transfer: {meaning(msg.type)}")
            at = f" at item {highest}" if highest >= 0 else ""
            raise Rejected(
                f"vehicle rejected the mission{at}: {meaning(msg.type)}", partial=highest >= 0
            )
        seq = msg.seq
        if not 0 <= seq < n:
            raise Rejected(f"vehicle asked for item {seq} of {n}", partial=highest >= 0)
        requested[seq] += 1
        if requested[seq] > t.sends_per_item:
            raise ProtocolTimeout(
                f"item {seq} was requested more than {t.sends_per_item} times: the link loses "
                "too much",
                partial=True,
            )
        send(seq)
        if seq > highest:
            highest, silent = seq, 0
            progress(seq + 1, n)


def _upload_items(
    link: Link,
    items: list[MissionItem],
    t: Timeouts,
    progress: Callable[[int, int], None],
    clock: _Clock,
    as_int: bool,
) -> None:
    """The upload, started again from MISSION_COUNT when the vehicle gives a transfer up
    (at most ``TRANSFERS`` times, all within the clock)."""
    for attempt in range(TRANSFERS):
        try:
            _send_items(link, items, t, progress, clock, as_int)
            return
        except _Restart as e:
            if attempt == TRANSFERS - 1:
                raise ProtocolTimeout(
                    f"the vehicle ended {TRANSFERS} transfers: {e.reason}", partial=True
                ) from None


class _Stalled(Exception):
    """One readback pass stopped getting answers, or was refused; it is started again."""


def _read_pass(link: Link, t: Timeouts, clock: _Clock, as_int: bool) -> list[Message]:
    """One readback pass: MISSION_REQUEST_LIST, then every item from 0 (MISSION_REQUEST_INT,
    or MISSION_REQUEST for a vehicle that does not take the INT form), each asked again on
    silence; _Stalled if an item does not come back or the vehicle refuses the pass."""
    v = link.vehicle
    count = None
    for attempt in range(clock.patience + 1):
        link.send(
            mavlink.MAVLink_mission_request_list_message(v.system_id, v.component_id, MISSION)
        )
        clock.asked(first=attempt == 0)
        count = link.recv(["MISSION_COUNT"], clock.wait())
        while count is not None and not _about_the_mission(count):
            count = link.recv(["MISSION_COUNT"], clock.wait())
        if count is not None:
            clock.answered()
            break
    if count is None:
        raise _Stalled("no MISSION_COUNT when reading the mission back")
    kind = (
        mavlink.MAVLink_mission_request_int_message
        if as_int
        else mavlink.MAVLink_mission_request_message
    )
    answers = ["MISSION_ITEM_INT" if as_int else "MISSION_ITEM", "MISSION_ACK"]
    items: list[Message] = []
    for seq in range(count.count):
        for attempt in range(clock.patience + 1):
            link.send(kind(v.system_id, v.component_id, seq, MISSION))
            clock.asked(first=attempt == 0)
            msg = link.recv(answers, clock.wait())
            while msg is not None and (
                not _about_the_mission(msg)
                or (msg.get_type() != "MISSION_ACK" and msg.seq != seq)  # stale or duplicate
                or (msg.get_type() == "MISSION_ACK" and msg.type == mavlink.MAV_MISSION_ACCEPTED)
            ):
                msg = link.recv(answers, clock.wait())
            if msg is not None and msg.get_type() == "MISSION_ACK":
                raise _Stalled(f"the vehicle refused item {seq}: {meaning(msg.type)}")
            if msg is not None:
                clock.answered()
                items.append(msg)
                break
        else:
            raise _Stalled(f"item {seq} did not come back")
    return items


def _read_back(link: Link, t: Timeouts, clock: _Clock, as_int: bool) -> list[Message]:
    """The vehicle's mission, item by item. A stalled or refused pass starts again from
    MISSION_REQUEST_LIST and item 0 (``retries`` times), all within the clock; the readback is
    acknowledged at the end."""
    for restart in range(t.retries + 1):
        try:
            items = _read_pass(link, t, clock, as_int)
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


def _allowed(who: Identity, mission: Mission, allow_armed: bool) -> None:
    """NotAllowed if the vehicle is armed (unless ``allow_armed``: the operator overrode it
    twice) or runs another autopilot than the mission is laid out for."""
    if who.armed and not allow_armed:
        raise NotAllowed(
            "the vehicle is armed: a mission is not replaced on an armed, possibly flying "
            "vehicle unless the operator overrides that twice"
        )
    if who.autopilot is not None and who.autopilot != mission.autopilot:
        raise NotAllowed(
            f"the mission is laid out for {mission.autopilot}, the vehicle's heartbeat says "
            f"{who.autopilot}"
        )


def upload_mission(
    vehicle: Vehicle,
    mission: Mission,
    *,
    clear: bool = True,
    allow_armed: bool = False,
    timeouts: Timeouts | None = None,
    progress: Callable[[int, int], None] | None = None,
    connect: Callable[[Vehicle], Link] = MavlinkLink,
    terrain: TerrainServer | None = None,
) -> UploadResult:
    """Upload one mission over ``connect(vehicle)`` and verify it by reading it back, compared
    as the vehicle's autopilot keeps it (``gpso.vehicle.readback``); never raises, never runs
    past ``timeouts.total_s``. With ``terrain`` the link answers the vehicle's terrain
    requests from it, and a terrain-frame mission goes to ArduPilot only once the vehicle has
    the terrain of its waypoints (``terrain_check``)."""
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
        who = identify(link, t.heartbeat_s)
        if who is None:
            raise HeartbeatTimeout(
                f"no heartbeat from system {vehicle.system_id} on {vehicle.connection} within "
                f"{t.heartbeat_s:g} s{heard_note(vehicle, link.heard)}"
            )
        _allowed(who, mission, allow_armed)
        if terrain is not None:
            link.terrain = terrain
            if who.autopilot == "ardupilot":
                try:
                    await_terrain(link, mission, t.terrain_s)
                except TerrainNotLoaded as e:
                    raise MissionUploadError(str(e)) from None
        clock = _Clock(t)
        if clear:
            _clear(link, t, clock)
        _upload_items(link, mission.items, t, counted, clock, who.mission_int)
        got = _read_back(link, t, clock, who.mission_int)
        if problem := difference(mission.items, got, who.autopilot):
            raise VerifyMismatch(problem, partial=True)
        counted(total, total)
        return UploadResult(vehicle.uav_id, "verified", sent, total, "", mission.warnings)
    except MissionUploadError as e:
        status: UploadOutcome = "unknown" if e.partial else "failed"
        message = str(e) + (" (vehicle mission state unknown)" if e.partial else "")
        return UploadResult(vehicle.uav_id, status, sent, total, message, mission.warnings)
    finally:
        link.close()


def clear_mission(
    vehicle: Vehicle,
    *,
    allow_armed: bool = False,
    timeouts: Timeouts | None = None,
    connect: Callable[[Vehicle], Link] = MavlinkLink,
) -> str:
    """Clear one vehicle's mission (the fleet panel's "clear mission" on a drone that failed,
    or is not wanted in this flight): MISSION_CLEAR_ALL as an upload sends it first, its
    answer honoured. "" once the vehicle accepted it, else why not; never raises. An armed
    vehicle is left alone unless ``allow_armed`` (its mission may be flying)."""
    t = timeouts or Timeouts()
    try:
        link = connect(vehicle)
    except Exception as e:  # a bad connection string, a missing serial port
        return f"cannot open {vehicle.connection}: {e}"
    try:
        who = identify(link, t.heartbeat_s)
        if who is None:
            return (
                f"no heartbeat from system {vehicle.system_id} on {vehicle.connection} within "
                f"{t.heartbeat_s:g} s{heard_note(vehicle, link.heard)}"
            )
        if who.armed and not allow_armed:
            return "the vehicle is armed: its mission is not cleared while it may be flying"
        _clear(link, t, _Clock(t))
        return ""
    except MissionUploadError as e:
        return str(e)
    finally:
        link.close()


def upload_all(
    vehicles: list[Vehicle],
    missions: list[Mission],
    *,
    clear: bool = True,
    allow_armed: bool = False,
    timeouts: Timeouts | None = None,
    progress: Callable[[str, int, int], None] | None = None,
    connect: Callable[[Vehicle], Link] = MavlinkLink,
    terrain: TerrainServer | None = None,
) -> list[UploadResult]:
    """Upload every UAV's mission to its vehicle, all at once; results in vehicle order."""
    by_id = {m.uav_id: m for m in missions}
    report = progress or (lambda _uav, _sent, _total: None)

    def one(v: Vehicle) -> UploadResult:
        return upload_mission(
            v,
            by_id[v.uav_id],
            clear=clear,
            allow_armed=allow_armed,
            timeouts=timeouts,
            progress=lambda s, n: report(v.uav_id, s, n),
            connect=connect,
            terrain=terrain,
        )

    with ThreadPoolExecutor(max(1, len(vehicles))) as pool:
        return list(pool.map(one, vehicles))
