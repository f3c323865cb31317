"""Uploads to the scripted PX4 (tests/support/vehicles/px4.py, written from PX4's
mavlink_mission.cpp): every PX4 layout accepted, stored exactly and verified; the readback
resumed the way PX4 allows; what PX4 refuses refused before it goes, or with PX4's reason."""

from __future__ import annotations

from collections.abc import Sequence

import pytest
from pymavlink.dialects.v20 import common as mavlink

from gpso.scenario import Plan
from gpso.vehicle.layout import Mission, MissionSettings, build_missions
from gpso.vehicle.link import Codec, Link, MemoryLink, Message, Vehicle
from gpso.vehicle.mission_protocol import Timeouts, upload_mission
from gpso.vehicle.probe import probe
from tests.support.plans import load_plan
from tests.support.vehicles.autopilot import MISSION
from tests.support.vehicles.holding import holds, upload_behind_lossy_links
from tests.support.vehicles.px4 import Px4

FAST = Timeouts(heartbeat_s=0.5, reply_s=0.05, retries=3)


@pytest.fixture(scope="module")
def plan() -> Plan:
    return load_plan()


def _upload(mission: Mission, px4: Px4, link: type | None = None) -> tuple[str, str]:
    def connect(v: Vehicle) -> Link:
        inner = MemoryLink(v, px4)
        return inner if link is None else link(inner)

    r = upload_mission(px4.vehicle, mission, timeouts=FAST, connect=connect)
    return r.status, r.message


def _px4() -> Px4:
    return Px4(Vehicle("f1", "scripted", 2))


@pytest.mark.parametrize("frame", ["relative", "amsl"])
@pytest.mark.parametrize("end", ["hold", "land", "rtl"])
def test_every_px4_layout_is_stored_exactly_and_verified(plan: Plan, frame: str, end: str) -> None:
    mission = build_missions(plan, MissionSettings(autopilot="px4", altitude_frame=frame, end=end))[
        1
    ]
    px4 = _px4()
    status, message = _upload(mission, px4)
    assert status == "verified", message
    assert holds(px4, mission)
    assert px4.mission[0].nav_cmd == mavlink.MAV_CMD_NAV_TAKEOFF  # no home slot
    for kept, it in zip(px4.mission, mission.items, strict=True):
        if it.command in (mavlink.MAV_CMD_DO_CHANGE_SPEED, mavlink.MAV_CMD_NAV_RETURN_TO_LAUNCH):
            assert kept.frame == mavlink.MAV_FRAME_MISSION
        else:
            assert kept.altitude_is_relative == (frame == "relative")
    assert px4.texts == []  # nothing refused or ignored on the way


def test_the_terrain_frame_is_refused_before_anything_is_built(plan: Plan) -> None:
    with pytest.raises(ValueError, match="PX4 has no terrain altitude frame"):
        MissionSettings(autopilot="px4", altitude_frame="terrain")


def test_a_speed_change_in_a_global_frame_is_refused_with_px4s_reason(plan: Plan) -> None:
    mission = build_missions(plan, MissionSettings(autopilot="px4"))[0]
    relative = {"frame": mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT}
    items = [
        it.model_copy(update=relative) if it.command == mavlink.MAV_CMD_DO_CHANGE_SPEED else it
        for it in mission.items
    ]
    px4 = _px4()
    status, message = _upload(mission.model_copy(update={"items": items}), px4)
    assert status == "unknown"
    assert "rejected the mission at item 1: unsupported (Command is not supported)" in message
    assert px4.mission == []  # a refused upload never became the mission


class _LoseFirstReadbackOf:
    """A link that loses PX4's answers to item 3 during the first readback pass only."""

    def __init__(self, inner: Link) -> None:
        self.inner, self.vehicle, self.heard = inner, inner.vehicle, inner.heard
        self.lists = 0

    def send(self, msg: Message) -> None:
        self.lists += msg.get_type() == "MISSION_REQUEST_LIST"
        self.inner.send(msg)

    def recv(self, types: Sequence[str], timeout: float) -> Message | None:
        msg = self.inner.recv(types, timeout)
        if msg is not None and msg.get_type() == "MISSION_ITEM_INT" and msg.seq == 3:
            return None if self.lists == 1 else msg
        return msg

    def close(self) -> None:
        self.inner.close()


def test_a_stalled_readback_starts_again_from_item_0_as_px4_requires(plan: Plan) -> None:
    mission = build_missions(plan, MissionSettings(autopilot="px4"))[0]
    px4 = _px4()
    status, message = _upload(mission, px4, _LoseFirstReadbackOf)
    assert status == "verified", message
    assert px4.received.count("MISSION_REQUEST_LIST") == 2
    assert "WPM: REJ. CMD: Req. WP was unexpected" not in px4.texts


def test_px4_answers_only_the_next_item_or_the_one_before(plan: Plan) -> None:
    """What resuming a readback at the item it stalled on does to PX4
    (handle_mission_request_both): an error, and the download ends."""
    px4 = _px4()
    assert _upload(build_missions(plan, MissionSettings(autopilot="px4"))[0], px4)[0] == "verified"
    station = Codec(255, mavlink.MAV_COMP_ID_PATHPLANNER)
    px4.receive(station.pack(mavlink.MAVLink_mission_request_list_message(2, 1, MISSION)))
    px4.receive(station.pack(mavlink.MAVLink_mission_request_int_message(2, 1, 3, MISSION)))
    assert px4.acks[-1][0] == mavlink.MAV_MISSION_ERROR
    assert px4.wpm == "idle" and "WPM: REJ. CMD: Req. WP was unexpected" in px4.texts


def test_a_px4_left_in_float_mode_by_another_station_still_gets_int_items(plan: Plan) -> None:
    px4 = _px4()
    qgc = Codec(255, mavlink.MAV_COMP_ID_MISSIONPLANNER)
    px4.receive(qgc.pack(mavlink.MAVLink_mission_request_list_message(2, 1, MISSION)))
    px4.receive(qgc.pack(mavlink.MAVLink_mission_request_message(2, 1, 0, MISSION)))
    px4.receive(qgc.pack(mavlink.MAVLink_mission_ack_message(2, 1, 0, MISSION)))
    assert px4.int_mode is False
    mission = build_missions(plan, MissionSettings(autopilot="px4"))[2]
    status, message = _upload(mission, px4)
    assert status == "verified", message
    assert holds(px4, mission) and px4.int_mode is True


def test_the_probe_reads_px4s_parameters() -> None:
    px4 = _px4()
    s = probe(px4.vehicle, listen_s=2.0, connect=lambda v: MemoryLink(v, px4))
    assert s.autopilot == "px4" and s.ready, s.problems
    limits = s.limits
    assert limits is not None
    assert (limits.cruise_mps, limits.max_speed_mps, limits.acceleration_mps2) == (5.0, 12.0, 3.0)
    assert (limits.waypoint_radius_m, limits.rtl_altitude_m, limits.terrain_following) == (
        10.0,
        60.0,
        False,
    )


@pytest.mark.parametrize("seed", range(4))
def test_three_px4s_behind_lossy_duplicating_reordering_links_verify(plan: Plan, seed: int) -> None:
    statuses, held = upload_behind_lossy_links(
        Px4, build_missions(plan, MissionSettings(autopilot="px4")), seed, 0.10, 0.10, 0.10
    )
    assert statuses == ["verified"] * 3 and all(held)


def test_at_30_percent_loss_nearly_all_px4s_verify_and_none_falsely(plan: Plan) -> None:
    verified = 0
    for seed in range(3):
        statuses, held = upload_behind_lossy_links(
            Px4, build_missions(plan, MissionSettings(autopilot="px4")), 200 + seed, 0.30, 0.10
        )
        for status, ok in zip(statuses, held, strict=True):
            verified += status == "verified"
            assert status != "verified" or ok
    assert verified >= 8
