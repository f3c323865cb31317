"""The mission protocol's paths, one test per error, against a vehicle scripted behind the
``Link`` seam (gpso.vehicle.link.Link). The scripted vehicle stands for the mission server of the
MAVLink mission protocol as its specification describes it (request each item, ACK, answer a
readback); its faults are injected one at a time. The real MAVSDK vehicles stay in
test_upload.py."""

from __future__ import annotations

from collections import deque
from collections.abc import Callable
from typing import Any

import pytest
from pymavlink.dialects.v20 import common as mavlink

from gpso.vehicle.layout import Mission, build_missions
from gpso.vehicle.link import Codec, MemoryLink, Message, Peer, Vehicle
from gpso.vehicle.mission_protocol import Timeouts, UploadResult, upload_all, upload_mission
from tests.support.plans import load_plan
from tests.support.vehicles.ardupilot import ArduCopter, LossyLink

FAST = Timeouts(heartbeat_s=0.5, reply_s=0.05, retries=3)
#: The default retries over a lossy link (the scripted vehicles answer at once: short waits).
LOSSY = Timeouts(heartbeat_s=3.0, reply_s=0.05)
MISSION = mavlink.MAV_MISSION_TYPE_MISSION


@pytest.fixture(scope="module")
def mission() -> Mission:
    return build_missions(load_plan())[0]


class ScriptedVehicle:
    """A vehicle behind a ``MemoryLink`` (its ``Peer``): it stores what it is sent and answers as
    the protocol says, every message through pymavlink's encoder and decoder. ``faults`` change
    one behaviour each (see the tests); it never asks again on its own (``tick`` does nothing)."""

    def __init__(self, vehicle: Vehicle, **faults: Any) -> None:
        self.vehicle, self.faults = vehicle, faults
        self.codec = Codec(vehicle.system_id, mavlink.MAV_COMP_ID_AUTOPILOT1)
        self.inbox: deque[Message] = deque()
        self.stored: list[Message] = []
        #: The kinds of message it was sent, in order (``mission_count`` …).
        self.sent: list[str] = []
        if not faults.get("silent"):
            self._reply(
                mavlink.MAVLink_heartbeat_message(
                    mavlink.MAV_TYPE_QUADROTOR, mavlink.MAV_AUTOPILOT_ARDUPILOTMEGA, 0, 0, 0, 3
                )
            )

    def receive(self, data: bytes) -> None:
        for msg in self.codec.unpack(data):
            self.handle(msg)

    def transmit(self) -> bytes:
        out = b"".join(self.codec.pack(m) for m in self.inbox)
        self.inbox.clear()
        return out

    def tick(self) -> None:
        pass

    def _reply(self, msg: Message) -> None:
        self.inbox.append(msg)

    def _ack(self, code: int) -> None:
        self._reply(mavlink.MAVLink_mission_ack_message(255, 190, code, MISSION))

    def _request(self, seq: int) -> None:
        self._reply(mavlink.MAVLink_mission_request_int_message(255, 190, seq, MISSION))

    def handle(self, msg: Message) -> None:
        name = msg.get_type().lower()
        self.sent.append(name)
        f = self.faults
        if name == "mission_clear_all":
            self._ack(mavlink.MAV_MISSION_ACCEPTED)
        elif name == "mission_count":
            self.count, self.stored = msg.count, []
            if self.sent.count("mission_count") > f.get("lose_counts", 0):
                self._request(f.get("ask_for", 0))
        elif name == "mission_item_int":
            seq = msg.seq
            if seq == f.get("nack_at"):
                self._ack(mavlink.MAV_MISSION_NO_SPACE)
                return
            if seq == f.get("stall_at"):
                return  # the vehicle stops answering
            self.stored.append(_item_copy(msg))
            if seq + 1 < self.count:
                self._request(seq + 1)
            else:
                self._ack(mavlink.MAV_MISSION_ACCEPTED)
        elif name == "mission_request_list":
            if not f.get("no_readback_count"):
                n = len(self.stored) + f.get("extra_items", 0)
                self._reply(mavlink.MAVLink_mission_count_message(255, 190, n, MISSION))
        elif name == "mission_request_int":
            seq = msg.seq
            if seq == f.get("lose_item_on_readback"):
                return
            if seq < len(self.stored):
                item = self.stored[seq]
            else:  # an item the vehicle claims beyond those it was sent
                item = _item_copy(self.stored[-1], seq=seq)
            self._reply(f.get("alter", lambda m: m)(item))


class _Nagging(ScriptedVehicle):
    """A vehicle that answers every count and every item by asking for item 0 again."""

    def handle(self, msg: Message) -> None:
        name = msg.get_type().lower()
        self.sent.append(name)
        if name in ("mission_count", "mission_item_int"):
            self._request(0)
        elif name == "mission_clear_all":
            self._ack(mavlink.MAV_MISSION_ACCEPTED)


def _upload(mission: Mission, **faults: Any) -> tuple[UploadResult, ScriptedVehicle]:
    made: list[ScriptedVehicle] = []
    links: list[MemoryLink] = []

    def connect(v: Vehicle) -> MemoryLink:
        made.append(ScriptedVehicle(v, **faults))
        links.append(MemoryLink(v, made[0]))
        return links[0]

    sent: list[int] = []
    result = upload_mission(
        Vehicle(mission.uav_id, "scripted", 1),
        mission,
        timeouts=FAST,
        progress=lambda s, _n: sent.append(s),
        connect=connect,
    )
    assert links[0].closed  # every path closes the link
    return result, made[0]


def _item_copy(msg: Message, **changes: Any) -> Message:
    """A MISSION_ITEM_INT with ``msg``'s fields but ``changes``, addressed to the station."""
    fields = {f: getattr(msg, f) for f in mavlink.MAVLink_mission_item_int_message.fieldnames}
    fields |= {"target_system": 255, "target_component": 190, **changes}
    return mavlink.MAVLink_mission_item_int_message(**fields)


def _altered(field: str, value: Any) -> Callable[[Message], Message]:
    def alter(msg: Message) -> Message:
        return _item_copy(msg, **{field: value(getattr(msg, field))})

    return alter


def test_a_vehicle_that_follows_the_protocol_is_verified(mission: Mission) -> None:
    result, v = _upload(mission)
    n = len(mission.items)
    assert (result.status, result.sent, result.total, result.message) == ("verified", n, n, "")
    assert [m.seq for m in v.stored] == list(range(n))
    assert v.sent[:2] == ["mission_clear_all", "mission_count"]
    assert v.sent[-1] == "mission_ack"  # the readback is acknowledged


def test_no_heartbeat_sends_nothing(mission: Mission) -> None:
    result, v = _upload(mission, silent=True)
    assert result.status == "failed" and "no heartbeat from system 1" in result.message
    assert v.sent == []


def test_a_lost_count_is_sent_again(mission: Mission) -> None:
    result, v = _upload(mission, lose_counts=1)
    assert result.status == "verified" and v.sent.count("mission_count") == 2


def test_a_nack_is_reported_by_name_and_the_state_is_unknown(mission: Mission) -> None:
    result, _ = _upload(mission, nack_at=3)
    assert result.status == "unknown"
    assert "vehicle rejected the mission: no space" in result.message


def test_a_request_outside_the_mission_is_rejected(mission: Mission) -> None:
    result, _ = _upload(mission, ask_for=len(mission.items) + 5)
    assert result.status == "failed"
    assert f"vehicle asked for item {len(mission.items) + 5}" in result.message


def test_a_vehicle_that_stops_answering_mid_upload_times_out(mission: Mission) -> None:
    result, v = _upload(mission, stall_at=4)
    assert result.status == "unknown" and result.sent == 5  # item 4 went, never acknowledged
    assert "no answer after 4 of" in result.message  # items 0..3 held
    assert v.sent.count("mission_item_int") == 5 + FAST.retries  # item 4 re-sent on silence


def test_a_readback_without_a_count_times_out(mission: Mission) -> None:
    result, v = _upload(mission, no_readback_count=True)
    assert result.status == "unknown"
    assert "no MISSION_COUNT when reading the mission back" in result.message
    assert v.sent.count("mission_request_list") == FAST.retries + 1


def test_an_item_lost_on_readback_restarts_the_readback_then_times_out(
    mission: Mission,
) -> None:
    result, v = _upload(mission, lose_item_on_readback=2)
    passes = FAST.retries + 1
    assert result.status == "unknown"
    assert f"item 2 did not come back (in {passes} readbacks)" in result.message
    assert v.sent.count("mission_request_list") == passes
    # each pass goes on from item 2: items 0 and 1 are read once
    assert v.sent.count("mission_request_int") == 2 + passes * (FAST.retries + 1)


@pytest.mark.parametrize(
    ("faults", "words"),
    [
        ({"extra_items": 1}, "read back {n1} items, sent {n}"),
        ({"alter": _altered("frame", lambda f: f + 1)}, "frame"),
        ({"alter": _altered("command", lambda c: c + 1)}, "command"),
        ({"alter": _altered("x", lambda x: x + 100)}, "position differs"),
        ({"alter": _altered("z", lambda z: z + 0.5)}, "position differs"),
        ({"alter": _altered("param2", lambda p: p + 0.1)}, "param2"),  # a speed
        ({"alter": _altered("param1", lambda p: p + 1.0)}, "param1"),  # a hold time
    ],
)
def test_a_mission_read_back_different_is_a_mismatch(
    mission: Mission, faults: dict[str, Any], words: str
) -> None:
    result, _ = _upload(mission, **faults)
    n = len(mission.items)
    assert result.status == "unknown"
    assert words.format(n=n, n1=n + 1) in result.message


# ----------------------------------------------------------------------------- ArduCopter
def _holds(vehicle: ArduCopter, mission: Mission) -> bool:
    """Whether the vehicle holds the mission (checked on what it stored, not on a readback):
    every item's command and position, slot 0 included."""
    if len(vehicle.stored) != len(mission.items):
        return False
    return all(
        (row[0], row[2], row[9], row[10])
        == (it.seq, it.command, round(it.lat_deg * 1e7), round(it.lon_deg * 1e7))
        and abs(row[11] - it.alt_m) <= 0.01
        for row, it in zip(vehicle.stored, mission.items, strict=True)
    )


def _the(vehicle: Peer) -> Callable[[Vehicle], MemoryLink]:
    """``connect`` for one scripted vehicle."""
    return lambda v: MemoryLink(v, vehicle)


def _fleet(
    missions: list[Mission],
    seed: int,
    drop: float,
    duplicate: float,
    legacy: bool = False,
    reorder: float = 0.0,
) -> tuple[list[UploadResult], list[ArduCopter]]:
    vehicles = [Vehicle(m.uav_id, f"scripted-{n}", n + 1) for n, m in enumerate(missions)]
    made: dict[str, ArduCopter] = {}

    def connect(v: Vehicle) -> LossyLink:
        made[v.uav_id] = ArduCopter(v, legacy=legacy)
        link = MemoryLink(v, made[v.uav_id])
        return LossyLink(link, seed * 31 + v.system_id, drop, duplicate, reorder)

    results = upload_all(vehicles, missions, timeouts=LOSSY, connect=connect)
    return results, [made[v.uav_id] for v in vehicles]


@pytest.fixture(scope="module")
def missions() -> list[Mission]:
    return build_missions(load_plan())


def test_an_arducopter_is_verified_as_it_keeps_the_mission(mission: Mission) -> None:
    """Home in slot 0, frames normalised, waypoint param2 dropped: verified; compared item by
    item as sent (as if it were a verbatim store), the same vehicle would never verify."""
    for legacy in (False, True):
        copter = ArduCopter(Vehicle("leader", "scripted", 1), legacy=legacy)
        r = upload_mission(copter.vehicle, mission, timeouts=FAST, connect=_the(copter))
        assert r.status == "verified", (legacy, r.message)
        assert _holds(copter, mission)
    verbatim = ArduCopter(Vehicle("leader", "scripted", 1))
    r = upload_mission(
        verbatim.vehicle, mission, timeouts=FAST, connect=_the(verbatim), autopilot="generic"
    )
    assert r.status == "unknown" and "item 0" in r.message


@pytest.mark.parametrize("seed", range(5))
def test_three_arducopters_behind_lossy_duplicating_reordering_links_all_verify(
    missions: list[Mission], seed: int
) -> None:
    results, copters = _fleet(missions, seed, drop=0.10, duplicate=0.10, reorder=0.10)
    assert [r.status for r in results] == ["verified"] * 3, [r.message for r in results]
    assert all(_holds(c, m) for c, m in zip(copters, missions, strict=True))


def test_at_30_percent_loss_nearly_all_verify_and_none_falsely(missions: list[Mission]) -> None:
    verified = held = 0
    for seed in range(3):  # nine vehicles
        results, copters = _fleet(missions, 100 + seed, drop=0.30, duplicate=0.10)
        for r, c, m in zip(results, copters, missions, strict=True):
            verified += r.status == "verified"
            held += _holds(c, m)
            assert r.status != "verified" or _holds(c, m), r  # never a false "verified"
    assert verified >= 8, (verified, held)


def test_a_legacy_vehicle_and_a_vehicle_that_keeps_re_requesting_are_bounded(
    missions: list[Mission],
) -> None:
    results, copters = _fleet(missions, 7, drop=0.10, duplicate=0.10, legacy=True)
    assert [r.status for r in results] == ["verified"] * 3, [r.message for r in results]
    assert all(_holds(c, m) for c, m in zip(copters, missions, strict=True))
    # A vehicle that asks for item 0 again and again: at most sends_per_item answers, then a
    # clear reason, not a hang.
    stuck = _Nagging(Vehicle("leader", "scripted", 1))
    r = upload_mission(stuck.vehicle, missions[0], timeouts=FAST, connect=_the(stuck))
    assert r.status == "unknown" and "requested 10 times" in r.message
    assert stuck.sent.count("mission_item_int") == FAST.sends_per_item
