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
from gpso.vehicle.link import GCS_COMPONENT, GCS_SYSTEM, Codec, MemoryLink, Message, Vehicle
from gpso.vehicle.mission_protocol import Timeouts, UploadResult, upload_mission
from tests.support.plans import load_plan

FAST = Timeouts(heartbeat_s=0.5, reply_s=0.05, retries=3)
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
        self._reply(mavlink.MAVLink_mission_ack_message(GCS_SYSTEM, GCS_COMPONENT, code, MISSION))

    def _request(self, seq: int) -> None:
        self._reply(
            mavlink.MAVLink_mission_request_int_message(GCS_SYSTEM, GCS_COMPONENT, seq, MISSION)
        )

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
            if seq != len(self.stored):
                return  # not the item it waits for (a duplicate, or one pushed ahead): ignored
            self.stored.append(_item_copy(msg))
            if seq + 1 < self.count:
                self._request(seq + 1)
            else:
                self._ack(mavlink.MAV_MISSION_ACCEPTED)
        elif name == "mission_request_list":
            if not f.get("no_readback_count"):
                n = len(self.stored) + f.get("extra_items", 0)
                self._reply(
                    mavlink.MAVLink_mission_count_message(GCS_SYSTEM, GCS_COMPONENT, n, MISSION)
                )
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
    fields |= {"target_system": GCS_SYSTEM, "target_component": GCS_COMPONENT, **changes}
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
    # it is identified (AUTOPILOT_VERSION asked: this one never answers), cleared, then sent
    mission_kinds = [k for k in v.sent if k != "command_long"]
    assert v.sent[0] == "command_long"
    assert mission_kinds[:2] == ["mission_clear_all", "mission_count"]
    assert v.sent[-1] == "mission_ack"  # the readback is acknowledged


def test_no_heartbeat_sends_nothing(mission: Mission) -> None:
    result, v = _upload(mission, silent=True)
    assert result.status == "failed" and "no heartbeat from system 1" in result.message
    assert v.sent == []


def test_a_lost_count_is_sent_again(mission: Mission) -> None:
    result, v = _upload(mission, lose_counts=1)
    assert result.status == "verified" and v.sent.count("mission_count") == 2


def test_a_nack_is_reported_with_its_meaning_and_the_state_is_unknown(mission: Mission) -> None:
    result, _ = _upload(mission, nack_at=3)
    assert result.status == "unknown"
    assert (
        "vehicle rejected the mission at item 3: no space (Mission items exceed storage space)"
        in result.message
    )


def test_a_request_outside_the_mission_is_rejected(mission: Mission) -> None:
    result, _ = _upload(mission, ask_for=len(mission.items) + 5)
    assert result.status == "failed"
    assert f"vehicle asked for item {len(mission.items) + 5}" in result.message


def test_a_vehicle_that_stops_answering_mid_upload_times_out(mission: Mission) -> None:
    result, v = _upload(mission, stall_at=4)
    assert result.status == "unknown" and result.sent == 5  # item 4 went, never acknowledged
    assert "no answer after 4 of" in result.message  # items 0..3 held
    # on each silence item 4 again, and item 5 in case item 5's request was what got lost
    assert v.sent.count("mission_item_int") == 5 + 2 * FAST.retries


def test_a_readback_without_a_count_times_out(mission: Mission) -> None:
    result, v = _upload(mission, no_readback_count=True)
    assert result.status == "unknown"
    passes = FAST.retries + 1
    assert f"no MISSION_COUNT when reading the mission back (in {passes} readbacks)" in (
        result.message
    )
    assert v.sent.count("mission_request_list") == passes * (FAST.retries + 1)


def test_an_item_lost_on_readback_restarts_the_readback_from_item_0_then_times_out(
    mission: Mission,
) -> None:
    result, v = _upload(mission, lose_item_on_readback=2)
    passes = FAST.retries + 1
    assert result.status == "unknown"
    assert f"item 2 did not come back (in {passes} readbacks)" in result.message
    assert v.sent.count("mission_request_list") == passes
    # each pass starts again from item 0 (PX4 answers only the next item or the one before)
    assert v.sent.count("mission_request_int") == passes * (2 + FAST.retries + 1)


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


def test_a_vehicle_that_keeps_re_requesting_is_bounded(mission: Mission) -> None:
    """A vehicle that asks for item 0 again and again: at most sends_per_item answers, then a
    clear reason, not a hang."""
    stuck = _Nagging(Vehicle("leader", "scripted", 1))
    r = upload_mission(
        stuck.vehicle, mission, timeouts=FAST, connect=lambda v: MemoryLink(v, stuck)
    )
    assert r.status == "unknown" and "requested more than 10 times" in r.message
    assert stuck.sent.count("mission_item_int") == FAST.sends_per_item


class _Crowded(ScriptedVehicle):
    """A vehicle also talking to another station (QGroundControl's 255:190) and about its fence:
    before each of its own requests it sends a request and a NACK meant for the other station,
    and a NACK about the fence list."""

    def _request(self, seq: int) -> None:
        self._reply(mavlink.MAVLink_mission_request_int_message(255, 190, seq + 3, MISSION))
        self._reply(
            mavlink.MAVLink_mission_ack_message(255, 190, mavlink.MAV_MISSION_DENIED, MISSION)
        )
        fence = mavlink.MAV_MISSION_TYPE_FENCE
        self._reply(
            mavlink.MAVLink_mission_ack_message(
                GCS_SYSTEM, GCS_COMPONENT, mavlink.MAV_MISSION_NO_SPACE, fence
            )
        )
        super()._request(seq)


def test_messages_for_another_station_or_another_list_are_ignored(mission: Mission) -> None:
    crowded = _Crowded(Vehicle("leader", "scripted", 1))
    r = upload_mission(
        crowded.vehicle, mission, timeouts=FAST, connect=lambda v: MemoryLink(v, crowded)
    )
    assert r.status == "verified", r.message
    assert [m.seq for m in crowded.stored] == list(range(len(mission.items)))


class _Refusing(ScriptedVehicle):
    """A vehicle that refuses to clear its mission (ArduPilot while its mission runs)."""

    def handle(self, msg: Message) -> None:
        if msg.get_type() == "MISSION_CLEAR_ALL":
            self.sent.append("mission_clear_all")
            self._ack(mavlink.MAV_MISSION_ERROR)
            return
        super().handle(msg)


def test_a_refused_clear_ends_the_upload_before_anything_is_sent(mission: Mission) -> None:
    refusing = _Refusing(Vehicle("leader", "scripted", 1))
    r = upload_mission(
        refusing.vehicle, mission, timeouts=FAST, connect=lambda v: MemoryLink(v, refusing)
    )
    assert r.status == "failed" and r.sent == 0
    assert "refused to clear its mission: error" in r.message
    assert "mission_count" not in refusing.sent
