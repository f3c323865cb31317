"""The mission protocol's paths, one test per error, against a vehicle scripted behind the
``Link`` seam (gpso.mavlink.Link). The scripted vehicle stands for the mission server of the
MAVLink mission protocol as its specification describes it (request each item, ACK, answer a
readback); its faults are injected one at a time. The real MAVSDK vehicles stay in
test_upload.py."""

from __future__ import annotations

from collections import deque
from collections.abc import Callable
from typing import Any

import pytest
from pymavlink.dialects.v20 import common as mavlink

from gpso.catalog import load_scenario
from gpso.mavlink import Timeouts, UploadResult, Vehicle, upload_mission
from gpso.mission import Mission, build_missions
from gpso.planner import plan
from tests.conftest import small_budget

FAST = Timeouts(heartbeat_s=0.5, reply_s=0.05, retries=3)
MISSION = mavlink.MAV_MISSION_TYPE_MISSION


@pytest.fixture(scope="module")
def mission() -> Mission:
    return build_missions(plan(small_budget(load_scenario("triangle")[0], 8, 4), seed=1))[0]


class ScriptedVehicle:
    """A vehicle behind the Link seam: it stores what it is sent and answers as the protocol
    says. ``faults`` change one behaviour each (see the tests)."""

    def __init__(self, vehicle: Vehicle, **faults: Any) -> None:
        self.vehicle, self.faults = vehicle, faults
        self.inbox: deque[Any] = deque()
        self.stored: list[Any] = []
        self.sent: list[str] = []
        self.closed = False
        if not faults.get("silent"):
            self._reply(
                mavlink.MAVLink_heartbeat_message(
                    mavlink.MAV_TYPE_QUADROTOR, mavlink.MAV_AUTOPILOT_ARDUPILOTMEGA, 0, 0, 0, 3
                )
            )

    def _reply(self, msg: Any) -> None:
        self.inbox.append(msg)

    def _ack(self, code: int) -> None:
        self._reply(mavlink.MAVLink_mission_ack_message(255, 190, code, MISSION))

    def _request(self, seq: int) -> None:
        self._reply(mavlink.MAVLink_mission_request_int_message(255, 190, seq, MISSION))

    def send(self, name: str, *args: Any) -> None:
        self.sent.append(name)
        f = self.faults
        if name == "mission_clear_all":
            self._ack(mavlink.MAV_MISSION_ACCEPTED)
        elif name == "mission_count":
            self.count, self.stored = args[2], []
            if self.sent.count("mission_count") > f.get("lose_counts", 0):
                self._request(f.get("ask_for", 0))
        elif name == "mission_item_int":
            seq = args[2]
            if seq == f.get("nack_at"):
                self._ack(mavlink.MAV_MISSION_NO_SPACE)
                return
            if seq == f.get("stall_at"):
                return  # the vehicle stops answering
            self.stored.append(mavlink.MAVLink_mission_item_int_message(*args))
            if seq + 1 < self.count:
                self._request(seq + 1)
            else:
                self._ack(mavlink.MAV_MISSION_ACCEPTED)
        elif name == "mission_request_list":
            if not f.get("no_readback_count"):
                n = len(self.stored) + f.get("extra_items", 0)
                self._reply(mavlink.MAVLink_mission_count_message(255, 190, n, MISSION))
        elif name == "mission_request_int":
            seq = args[2]
            if seq == f.get("lose_item_on_readback"):
                return
            if seq < len(self.stored):
                item = self.stored[seq]
            else:  # an item the vehicle claims beyond those it was sent
                item = _altered("seq", lambda _s: seq)(self.stored[-1])
            self._reply(f.get("alter", lambda m: m)(item))

    def recv(self, types: list[str], timeout: float) -> Any:
        while self.inbox:
            msg = self.inbox.popleft()
            if msg.get_type() in types:
                return msg
        return None

    def close(self) -> None:
        self.closed = True


def _upload(mission: Mission, **faults: Any) -> tuple[UploadResult, ScriptedVehicle]:
    made: list[ScriptedVehicle] = []

    def connect(v: Vehicle) -> ScriptedVehicle:
        made.append(ScriptedVehicle(v, **faults))
        return made[0]

    sent: list[int] = []
    result = upload_mission(Vehicle(mission.uav_id, "scripted", 1), mission, timeouts=FAST,
                            progress=lambda s, _n: sent.append(s), connect=connect)  # fmt: skip
    assert made[0].closed  # every path closes the link
    return result, made[0]


def _altered(field: str, value: Any) -> Callable[[Any], Any]:
    def alter(msg: Any) -> Any:
        copy = mavlink.MAVLink_mission_item_int_message(
            msg.target_system, msg.target_component, msg.seq, msg.frame, msg.command,
            msg.current, msg.autocontinue, msg.param1, msg.param2, msg.param3, msg.param4,
            msg.x, msg.y, msg.z, msg.mission_type)  # fmt: skip
        setattr(copy, field, value(getattr(msg, field)))
        return copy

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
    result, _ = _upload(mission, stall_at=4)
    assert result.status == "unknown" and result.sent == 5
    assert "no answer after 5 of" in result.message


def test_a_readback_without_a_count_times_out(mission: Mission) -> None:
    result, v = _upload(mission, no_readback_count=True)
    assert result.status == "unknown"
    assert "no MISSION_COUNT when reading the mission back" in result.message
    assert v.sent.count("mission_request_list") == FAST.retries + 1


def test_an_item_lost_on_readback_times_out(mission: Mission) -> None:
    result, v = _upload(mission, lose_item_on_readback=2)
    assert result.status == "unknown" and "item 2 did not come back" in result.message
    assert v.sent.count("mission_request_int") == 2 + FAST.retries + 1


@pytest.mark.parametrize(
    ("faults", "words"),
    [
        ({"extra_items": 1}, "read back {n1} items, sent {n}"),
        ({"alter": _altered("frame", lambda f: f + 1)}, "frame"),
        ({"alter": _altered("command", lambda c: c + 1)}, "command"),
        ({"alter": _altered("x", lambda x: x + 100)}, "position differs"),
        ({"alter": _altered("z", lambda z: z + 0.5)}, "position differs"),
        ({"alter": _altered("param2", lambda p: p + 0.1)}, "param2 differs"),
    ],
)
def test_a_mission_read_back_different_is_a_mismatch(
    mission: Mission, faults: dict[str, Any], words: str
) -> None:
    result, _ = _upload(mission, **faults)
    n = len(mission.items)
    assert result.status == "unknown"
    assert words.format(n=n, n1=n + 1) in result.message
